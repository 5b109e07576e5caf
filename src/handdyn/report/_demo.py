"""A real run to report on: the TriFinger hand moving a cube on MuJoCo (the control demo's task), written as a run
folder. This module is the report package's one access to the built-in MuJoCo scenes."""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np

from .._validation import as_output_path, as_scalar
from ._series import save_grasp_run

__all__ = ["trifinger_cube_run"]


def trifinger_cube_run(out_dir: str | os.PathLike[str], *, duration: float = 2.5, settle: float = 0.3,
                       move_time: float = 2.0, margin: float = 0.3) -> Path:
    """Run the TriFinger box scene on MuJoCo and write its run folder.

    Three TriFinger fingers move a 6 × 8 × 6 cm, 100 g box 2 cm up and 2 cm sideways while turning it 15° about
    (1, 1, 1)/√3 along a minimum-jerk trajectory of ``move_time`` seconds (after ``settle`` seconds of holding
    still), under the grasp controller (K_p = 400, K_v = 40, method 1 with ``margin``), contacts re-estimated every
    1 ms tick (:func:`handdyn.mujoco.run_grasp`).

    Returns
    -------
    pathlib.Path
        The run folder.
    """
    from .. import mujoco as hm
    from ..systems import trifinger_box_scene

    as_output_path(out_dir, "out_dir", directory=True)
    duration, settle = as_scalar(duration, "duration", positive=True), as_scalar(settle, "settle", nonnegative=True)
    move_time, margin = as_scalar(move_time, "move_time", positive=True), as_scalar(margin, "margin", nonnegative=True)

    start = time.perf_counter()
    scene = trifinger_box_scene()
    ctrl = scene.controller(Kp=400.0, Kv=40.0, margin=margin)
    traj = hm.object_trajectory(scene.g_po0, move_time, [0.0, 0.02, 0.02], np.radians(15), np.ones(3) / np.sqrt(3))
    run = hm.run_grasp(scene.plant, ctrl, traj, duration, tips=scene.tips, settle=settle)
    spec = {"name": "trifinger-cube", "hand": {"builtin": "trifinger"},
            "object": {"shape": "box", "size": [0.06, 0.08, 0.06], "mass": scene.hand.body.mass},
            "controller": {"kind": "grasp", "Kp": 400.0, "Kv": 40.0, "margin": margin, "method": 1},
            "trajectory": {"displacement": [0.0, 0.02, 0.02], "angle_deg": 15.0, "axis": [1, 1, 1],
                           "time": move_time, "profile": "minimum jerk"},
            "simulation": {"plant": "mujoco", "step": scene.plant.timestep, "duration": duration, "settle": settle}}
    meta = {"seed": 0, "scene_wall_time": time.perf_counter() - start}
    return save_grasp_run(out_dir, run, scene.hand, scene.tips, scene=spec, meta=meta)

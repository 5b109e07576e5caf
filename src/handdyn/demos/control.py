"""Grasp control (MLS 6.5) on MuJoCo as the plant: three TriFinger fingers move a box 2 cm up and 2 cm sideways
while turning it 15° along a 2 s trajectory, with internal-force regulation (method 1: contact forces chosen every
tick inside friction cones shrunk by a margin), the contacts re-estimated from the measured geometry every tick;
then the same run without regulation."""

from __future__ import annotations

from typing import TextIO

import numpy as np

__all__ = ["TITLE", "run"]

TITLE = "Control: a box moved by three fingers on MuJoCo, object tracking with internal-force regulation"


def run(out: TextIO) -> bool:
    import handdyn as hd

    def once(margin: float):  # type: ignore[no-untyped-def]
        scene = hd.systems.trifinger_box_scene()
        ctrl = scene.controller(Kp=400.0, Kv=40.0, margin=margin)
        traj = hd.object_trajectory(scene.g_po0, 2.0, [0.0, 0.02, 0.02], np.radians(15), np.ones(3) / np.sqrt(3))
        return scene, hd.run_grasp(scene.plant, ctrl, traj, 2.5, tips=scene.tips, settle=0.3)

    scene, r = once(0.3)
    print(f"MuJoCo plant: {scene.plant.model.nv} dofs, real frictional contacts (mu = 1, elliptic cones, 1 ms "
          f"steps); the controller sees joint angles and velocities and the box's pose and twist only.", file=out)
    print(f"  with regulation (margin 0.3): RMS position error {r.rms_position * 1e3:.4f} mm, RMS orientation error "
          f"{np.degrees(r.rms_orientation):.4f} deg", file=out)
    print(f"  smallest friction-cone margin of MuJoCo's contact forces: {r.min_margin:.3f} (1 - |f_t|/(mu f_n)); "
          f"largest slip {r.max_slip.max() * 1e3:.3f} mm; predicted vs MuJoCo contact forces within "
          f"{r.max_force_error:.1e} N; dropped: {r.dropped}", file=out)
    _, r0 = once(0.0)
    drop = f"dropped at t = {r0.drop_time:.2f} s" if r0.dropped else "not dropped"
    print(f"  without regulation (margin 0): largest slip {r0.max_slip.max() * 1e3:.1f} mm, {drop}", file=out)
    return bool(r.rms_position < 5e-4 and np.degrees(r.rms_orientation) < 0.5 and r.max_slip.max() < 1e-3
                and not r.dropped and r.min_margin > 0.29 and r.max_force_error < 0.05
                and (r0.dropped or r0.max_slip.max() > 1e-3))


def __dir__() -> list[str]:
    return list(__all__)

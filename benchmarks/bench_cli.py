"""The command line (issue 12): ``handdyn analyze`` of the Allegro scene, wall time including the interpreter's
start; ``simulate``'s overhead over the bare library loop it drives, on the handdyn plant (GraspController +
step_grasp) and on MuJoCo (run_grasp)."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import handdyn as hd
from _timing import fmt_time, table
from handdyn.scene import load_scene, simulate_scene

TITLE = "Command line: analyze and simulate"
ROOT = Path(__file__).resolve().parents[1]
TARGET_ANALYZE = 1.5  # s, warm, including interpreter start
TARGET_OVERHEAD = 0.10


def _analyze_wall(scene: str, repeats: int = 3) -> float:
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src"), "OPENBLAS_NUM_THREADS": "1"}
    cmd = [sys.executable, "-m", "handdyn", "analyze", scene, "--json"]
    subprocess.run(cmd, capture_output=True, env=env, check=False)  # warm: bytecode, numba's cache, the disk
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        subprocess.run(cmd, capture_output=True, env=env, check=False)
        best = min(best, time.perf_counter() - t0)
    return best


_STAGES = (  # what bounds `handdyn analyze`: each a fresh interpreter that stops after one more stage
    ("interpreter start + NumPy", "import numpy"),
    ("+ Numba", "import numpy, numba"),
    ("+ `import handdyn` (the kernels' modules, not compiled)", "import handdyn"),
    ("+ handdyn.scene (pydantic schema, report layer)", "import handdyn.scene"),
    ("+ load_scene (Pinocchio, the URDF, the first cached kernel: Numba's cache load and LLVM init)",
     "import handdyn.scene as s; s.load_scene('allegro-sphere')"),
    ("+ analyze (two more cached kernels, SciPy's hull, Clarabel)",
     "import handdyn.scene as s; s.analyze(s.load_scene('allegro-sphere'))"),
)


def _stage_walls(repeats: int = 3) -> list[tuple[str, float]]:
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src"), "OPENBLAS_NUM_THREADS": "1"}
    out = []
    for label, code in _STAGES:
        cmd = [sys.executable, "-c", code]
        subprocess.run(cmd, capture_output=True, env=env, check=False)
        best = np.inf
        for _ in range(repeats):
            t0 = time.perf_counter()
            subprocess.run(cmd, capture_output=True, env=env, check=False)
            best = min(best, time.perf_counter() - t0)
        out.append((label, best))
    return out


def _bare_handdyn(scene, duration: float) -> float:
    """The loop of docs/tutorial_control.md for the scene, with nothing logged; like simulate, it builds its
    controller and evaluates the desired trajectory inside the timing."""
    t0 = time.perf_counter()
    c = scene.spec.controller
    hand = scene.hand
    ctrl = hd.GraspController(hand, c.Kp, c.Kv, margin=c.margin, squeeze=c.squeeze)
    th, g, V, dt = scene.theta0.copy(), scene.g_po0.copy(), np.zeros(6), scene.spec.simulation.step
    dth = hd.hand_state_from_object(hand, th, g, V)
    n = round(duration / dt)
    g_d, V_d, dV_d = scene.trajectory(np.arange(n) * dt)
    for k in range(n):
        tau = ctrl.torques(th, dth, g, V, g_d[k], V_d[k], dV_d[k], check=False)
        th, dth, g, V, _ = hd.step_grasp(hand, th, dth, g, V, tau, dt)
    return time.perf_counter() - t0


def _bare_mujoco(scene, duration: float) -> float:
    from handdyn.scene._plants import _plant, grasp_controller

    t0 = time.perf_counter()  # the plant's construction counts on both sides
    plant, tips = _plant(scene, scene.spec.simulation.step)
    ctrl = grasp_controller(scene)
    hd.run_grasp(plant, ctrl, scene.trajectory, duration, tips=tips, settle=scene.spec.simulation.mujoco.settle)
    return time.perf_counter() - t0


def _simulate(scene, plant: str, duration: float, write: bool) -> float:
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        simulate_scene(scene, plant=plant, duration=duration, out=Path(d) / "run" if write else None)
        return time.perf_counter() - t0


def run() -> str:
    wall = _analyze_wall("allegro-sphere")
    rows = [["`handdyn analyze allegro-sphere --json` (interpreter start included, warm)", fmt_time(wall),
             f"< {TARGET_ANALYZE} s", "yes" if wall < TARGET_ANALYZE else "**no**"]]
    out = [table(["command", "wall time", "target", "met"], rows), ""]
    stages = _stage_walls()
    rows = [[label, fmt_time(w), f"{w / wall:.0%}"] for label, w in stages]
    out += ["What bounds it: fresh interpreters that stop after each stage (best of 3, warm caches; "
            "each row includes the ones above it):", "",
            table(["stage", "wall time", "of analyze"], rows), ""]
    rows = []
    for name, plant, duration, bare in (("trifinger-ball", "handdyn", 1.0, _bare_handdyn),
                                        ("trifinger-cube", "mujoco", 2.0, _bare_mujoco)):
        scene = load_scene(name)
        _simulate(scene, plant, 0.05, False)  # warm-up (kernels, MuJoCo)
        b = min(bare(scene, duration) for _ in range(2))
        s = min(_simulate(scene, plant, duration, False) for _ in range(2))
        w = min(_simulate(scene, plant, duration, True) for _ in range(2))
        for label, t in (("simulate", s), ("simulate + run folder", w)):
            ov = t / b - 1.0
            rows.append([f"{name} on {plant}, {duration:g} s: {label}", fmt_time(b), fmt_time(t), f"{ov:+.1%}",
                         "yes" if ov < TARGET_OVERHEAD else "**no**"])
    out.append(table(["run", "bare library loop", "simulate_scene", "overhead", f"< {TARGET_OVERHEAD:.0%}"], rows))
    out.append("")
    out.append("The bare loop is the library's own (GraspController + step_grasp as in docs/tutorial_control.md; "
               "run_grasp for MuJoCo) on the same scene; simulate adds the logging, the post-processed series "
               "(link origins, contact frames, energy) and, with a run folder, writing it. On MuJoCo both "
               "sides include "
               "building the plant.")
    return "\n".join(out)


if __name__ == "__main__":
    print(run())

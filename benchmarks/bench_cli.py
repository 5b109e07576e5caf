"""The command line (issue 12): ``handdyn analyze`` of the Allegro scene, wall time including the interpreter's
start; ``simulate``'s overhead over the bare library loop it drives, on the handdyn plant (GraspController +
step_grasp) and on MuJoCo (run_grasp)."""

from __future__ import annotations

import os
import resource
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


def _child(cmd: list[str], repeats: int = 3) -> tuple[float, float]:
    """Best wall time and best CPU time (user + system of the child) of a command, after one warm-up run."""
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src"), "OPENBLAS_NUM_THREADS": "1"}
    subprocess.run(cmd, capture_output=True, env=env, check=False)  # warm: bytecode, numba's cache, the disk
    wall = cpu = np.inf
    for _ in range(repeats):
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run(cmd, capture_output=True, env=env, check=False)
        wall = min(wall, time.perf_counter() - t0)
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = min(cpu, r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime)
    return wall, cpu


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


class _Clock:
    """Wall and CPU time (this process) of a block."""

    def __enter__(self) -> _Clock:
        self.w, self.c = time.perf_counter(), time.process_time()
        return self

    def __exit__(self, *exc: object) -> None:
        self.wall, self.cpu = time.perf_counter() - self.w, time.process_time() - self.c


def _bare_handdyn(scene, duration: float) -> tuple[float, float]:
    """The loop of docs/tutorial_control.md for the scene, with nothing logged; like simulate, it builds its
    controller and evaluates the desired trajectory inside the timing."""
    with _Clock() as clock:
        _handdyn_loop(scene, duration)
    return clock.wall, clock.cpu


def _handdyn_loop(scene, duration: float) -> None:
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


def _bare_mujoco(scene, duration: float) -> tuple[float, float]:
    from handdyn.scene._plants import _plant, grasp_controller

    with _Clock() as clock:  # the plant's construction counts on both sides
        plant, tips = _plant(scene, scene.spec.simulation.step)
        ctrl = grasp_controller(scene)
        hd.run_grasp(plant, ctrl, scene.trajectory, duration, tips=tips, settle=scene.spec.simulation.mujoco.settle)
    return clock.wall, clock.cpu


def _simulate(scene, plant: str, duration: float, write: bool) -> tuple[float, float]:
    with tempfile.TemporaryDirectory() as d:
        with _Clock() as clock:
            simulate_scene(scene, plant=plant, duration=duration, out=Path(d) / "run" if write else None)
        return clock.wall, clock.cpu


def run() -> str:
    wall, cpu = _child([sys.executable, "-m", "handdyn", "analyze", "allegro-sphere", "--json"])
    rows = [["`handdyn analyze allegro-sphere --json` (interpreter start included, warm)", fmt_time(wall),
             fmt_time(cpu), f"< {TARGET_ANALYZE} s", "yes" if wall < TARGET_ANALYZE else "**no**"]]
    out = [table(["command", "wall time", "CPU time", "target (wall)", "met"], rows), ""]
    rows = []
    for label, code in _STAGES:
        w, c = _child([sys.executable, "-c", code])
        rows.append([label, fmt_time(w), fmt_time(c), f"{c / cpu:.0%}"])
    out += ["What bounds it: fresh interpreters that stop after each stage (best of 3, warm caches; "
            "each row includes the ones above it):", "",
            table(["stage", "wall time", "CPU time", "CPU share of analyze"], rows), ""]
    rows = []
    for name, plant, duration, bare, repeats in (("trifinger-ball", "handdyn", 1.0, _bare_handdyn, 5),
                                                 ("trifinger-cube", "mujoco", 2.0, _bare_mujoco, 2)):
        scene = load_scene(name)
        _simulate(scene, plant, 0.05, True)  # warm-up (kernels, MuJoCo, pyarrow)
        runs: dict[str, list[tuple[float, float]]] = {"bare": [], "simulate": [], "simulate + run folder": []}
        for _ in range(repeats):  # interleaved, so that a load change on the shared machine hits all three
            runs["bare"].append(bare(scene, duration))
            runs["simulate"].append(_simulate(scene, plant, duration, False))
            runs["simulate + run folder"].append(_simulate(scene, plant, duration, True))
        best = {k: (min(w for w, _ in v), min(c for _, c in v)) for k, v in runs.items()}
        (bw, bc) = best["bare"]
        for label in ("simulate", "simulate + run folder"):
            w, c = best[label]
            rows.append([f"{name} on {plant}, {duration:g} s: {label}", f"{fmt_time(bw)} / {fmt_time(bc)}",
                         f"{fmt_time(w)} / {fmt_time(c)}", f"{w / bw - 1:+.1%} / {c / bc - 1:+.1%}",
                         "yes" if c / bc - 1 < TARGET_OVERHEAD else "**no**"])
    out.append(table(["run", "bare library loop (wall / CPU)", "simulate_scene (wall / CPU)",
                      "overhead (wall / CPU)", f"< {TARGET_OVERHEAD:.0%} (CPU)"], rows))
    out.append("")
    out.append("The bare loop is the library's own (GraspController + step_grasp as in docs/tutorial_control.md, "
               "building its controller and evaluating the trajectory inside the timing as simulate does; run_grasp "
               "for MuJoCo, building the plant on both sides) on the same scene; simulate adds the logging, the "
               "post-processed series (tracking errors, cone margins, drift, link origins, contact frames, energy) "
               "and, with a run folder, writing it (NPZ, Parquet, JSON, TOML). Best of interleaved runs. The machine "
               "is shared with other jobs: the wall times are inflated by their load; the CPU time of this process "
               "is what the targets are judged on, the wall time is shown beside it.")
    return "\n".join(out)


if __name__ == "__main__":
    print(run())

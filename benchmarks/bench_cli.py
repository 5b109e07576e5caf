"""The command line (issue 12): ``handdyn analyze`` of the Allegro scene, wall time including the interpreter's
start (it runs the kernels as plain Python: no Numba import, no cache load; the compiled path is shown beside it);
``simulate``'s overhead over the bare library loop it drives, on the handdyn plant (GraspController + step_grasp)
and on MuJoCo (run_grasp): CPU time of this process, repetitions interleaved in rotating order, the median of the
paired ratios."""

from __future__ import annotations

import gc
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


def _child(cmd: list[str], repeats: int = 5, **env: str) -> tuple[float, float]:
    """Best wall time and median CPU time (user + system of the child) of a command, after one warm-up run."""
    e = {**os.environ, "PYTHONPATH": str(ROOT / "src"), "OPENBLAS_NUM_THREADS": "1", **env}
    if "HANDDYN_JIT" not in env:
        e.pop("HANDDYN_JIT", None)
    subprocess.run(cmd, capture_output=True, env=e, check=False)  # warm: bytecode, numba's cache, the disk
    walls, cpus = [], []
    for _ in range(repeats):
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run(cmd, capture_output=True, env=e, check=False)
        walls.append(time.perf_counter() - t0)
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpus.append(r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime)
    return min(walls), float(np.median(cpus))


_NOJIT = "from handdyn import _compiled; _compiled.use_jit(False); "
_STAGES = (  # what bounds `handdyn analyze`: each a fresh interpreter that stops after one more stage
    ("interpreter start + NumPy", "import numpy"),
    ("+ `import handdyn` (kernels recorded, Numba not imported)", "import handdyn"),
    ("+ handdyn.scene (pydantic schema)", "import handdyn.scene"),
    ("+ load_scene (Pinocchio, the URDF, fingertip IK by the kernels as Python)",
     _NOJIT + "import handdyn.scene as s; s.load_scene('allegro-sphere')"),
    ("+ analyze (SciPy's hull, Clarabel, the kernels as Python)",
     _NOJIT + "import handdyn.scene as s; s.analyze(s.load_scene('allegro-sphere'))"),
    ("for comparison: `import numba`", "import numba"),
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


def _overhead(name: str, plant: str, duration: float, bare, repeats: int) -> list[list[str]]:
    """Interleaved repetitions of the bare loop, simulate and simulate + run folder on one scene (one seed), in an
    order that rotates every repetition (so neither a load change nor a warm cache favours one), each after a
    garbage collection; the overhead is the median over repetitions of the paired CPU-time ratios."""
    scene = load_scene(name)
    _simulate(scene, plant, 0.05, True)  # warm-up (kernels, MuJoCo, pyarrow)
    bare(scene, 0.05)
    labels = ("bare", "simulate", "simulate + run folder")
    fns = {"bare": lambda: bare(scene, duration), "simulate": lambda: _simulate(scene, plant, duration, False),
           "simulate + run folder": lambda: _simulate(scene, plant, duration, True)}
    runs: dict[str, list[tuple[float, float]]] = {k: [] for k in labels}
    for r in range(repeats):
        for k in labels[r % 3:] + labels[:r % 3]:
            gc.collect()
            runs[k].append(fns[k]())
    bw, bc = (float(np.median([x[i] for x in runs["bare"]])) for i in (0, 1))
    rows = []
    for label in labels[1:]:
        w, c = (float(np.median([x[i] for x in runs[label]])) for i in (0, 1))
        ratio = [s[1] / b[1] - 1 for s, b in zip(runs[label], runs["bare"], strict=True)]
        med, lo, hi = float(np.median(ratio)), min(ratio), max(ratio)
        rows.append([f"{name} on {plant}, {duration:g} s: {label}", f"{fmt_time(bw)} / {fmt_time(bc)}",
                     f"{fmt_time(w)} / {fmt_time(c)}", f"{med:+.1%} ({lo:+.1%} … {hi:+.1%})",
                     "yes" if med < TARGET_OVERHEAD else "**no**"])
    return rows


def run() -> str:
    cmd = [sys.executable, "-m", "handdyn", "analyze", "allegro-sphere", "--json"]
    wall, cpu = _child(cmd)
    wall_jit, cpu_jit = _child(cmd, HANDDYN_JIT="1")
    rows = [["`handdyn analyze allegro-sphere --json` (interpreter start included, warm)", fmt_time(wall),
             fmt_time(cpu), f"< {TARGET_ANALYZE} s", "yes" if wall < TARGET_ANALYZE else "**no**"],
            ["the same with `HANDDYN_JIT=1` (the kernels compiled: Numba's import and cache load)",
             fmt_time(wall_jit), fmt_time(cpu_jit), "", ""]]
    out = [table(["command", "wall time (best of 5)", "CPU time (median of 5)", "target (wall)", "met"], rows), ""]
    rows = []
    for label, code in _STAGES:
        w, c = _child([sys.executable, "-c", code])
        rows.append([label, fmt_time(w), fmt_time(c), f"{c / cpu:.0%}"])
    out += ["What bounds it: fresh interpreters that stop after each stage (best wall, median CPU of 5, warm caches; "
            "each row includes the ones above it):", "",
            table(["stage", "wall time", "CPU time", "CPU share of analyze"], rows), ""]
    rows = _overhead("trifinger-ball", "handdyn", 1.0, _bare_handdyn, 7)
    rows += _overhead("trifinger-cube", "mujoco", 2.0, _bare_mujoco, 5)
    out.append(table(["run", "bare library loop (wall / CPU, median)", "simulate_scene (wall / CPU, median)",
                      "overhead (CPU: median of paired ratios, range)", f"< {TARGET_OVERHEAD:.0%} (CPU)"], rows))
    out.append("")
    out.append("The bare loop is the library's own (GraspController + step_grasp as in docs/tutorial_control.md, "
               "building its controller and evaluating the trajectory inside the timing as simulate does; run_grasp "
               "for MuJoCo, building the plant on both sides) on the same scene and seed; simulate adds the logging, "
               "the post-processed series (tracking errors, cone margins, drift, link origins, contact frames, "
               "energy) and, with a run folder, writing it (NPZ, Parquet, JSON, TOML). The three are interleaved in "
               "an order rotating every repetition, each after a garbage collection; the overhead is the median of "
               "the per-repetition CPU-time ratios (this process's CPU time: the other jobs on the shared machine "
               "inflate the wall times, shown beside it).")
    return "\n".join(out)


if __name__ == "__main__":
    print(run())

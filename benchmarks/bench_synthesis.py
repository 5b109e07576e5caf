"""Grasp synthesis (issue 14): force-closure grasps per second for the Allegro hand on a box, a sphere, a cylinder
and a mesh, against a naive baseline measured in the same run (random palm poses and joint angles, kept when
force-closure); the step time split; MuJoCo success by the protocol of ``hd.synthesis.validate_grasps``; Ray
with 2 workers against one; the batched quality kernel against a loop of ``force_closure``.

Every kept grasp's verdict is the exact cone program (``force_closure_quality``); the penetration and fingertip
columns are the worst over the kept grasps."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

import handdyn as hd
from _timing import fmt_time, per_call, table
from handdyn import synthesis as sy

TITLE = "Grasp synthesis: Allegro hand, force-closure grasps per second, MuJoCo validation, Ray"
TARGET_RATE = 49.0  # FC grasps/s (BODex on an RTX 3090)
TARGET_SUCCESS = 0.75  # MuJoCo
TARGET_RAY = 1.7
N = 512  # candidates per object
N_VALIDATE = 48  # grasps per object validated on MuJoCo
N_RAY = 12288  # candidates of the Ray job (48 shards of 256: the per-job costs amortised; 3072 gave 1.20x here)
RAY_SHARD = 256
NAIVE = 10  # the naive baseline tries NAIVE times as many candidates


def _load() -> float:
    import os

    return os.getloadavg()[0]


def _objects() -> dict[str, object]:
    import trimesh

    ell = trimesh.creation.icosphere(subdivisions=2, radius=1.0)
    ell.apply_scale([0.035, 0.028, 0.045])  # a convex ellipsoid: MuJoCo collides with its convex hull, the same
    return {
        "box 6×6×8 cm": hd.shapes.Box([0.06, 0.06, 0.08]),
        "sphere r 4 cm": hd.shapes.Sphere(0.04),
        "cylinder r 3 cm, h 10 cm": hd.shapes.Cylinder(0.03, 0.10),
        f"mesh (ellipsoid, {len(ell.faces)} faces)": hd.shapes.Mesh.from_trimesh(ell),
    }


def _naive(hand: sy.SynthesisHand, shape: object, n: int, seed: int = 0) -> tuple[int, float]:
    """Random object poses near the grasp centre and random joint angles, kept when force-closure with penetration
    and fingertip gaps < 1 mm: (kept, seconds)."""
    from handdyn.synthesis import _synthesize as syn

    rng = np.random.default_rng(seed)
    t0 = time.perf_counter()
    proxy = sy.SurfaceProxy(shape) if shape.geometry()["shape"] == "mesh" else None  # as synthesize_grasps does
    kept = 0
    for start in range(0, n, 1024):
        B = min(1024, n - start)
        lo, hi = hand.lower, hand.upper
        theta = lo + (hi - lo) * rng.uniform(size=(B, hand.n))
        c = syn._grasp_centre(hand)
        g_po = hd.make_se3(syn._random_rotations(rng, B), c + 0.3 * shape.bounding_radius * rng.standard_normal((B, 3)))
        _, ok = sy.evaluate_grasps(hand, shape, g_po, theta, mu=0.5, epsilon=False, proxy=proxy)
        kept += int(np.count_nonzero(ok))
    return kept, time.perf_counter() - t0


def _synthesis_rows(hand: sy.SynthesisHand) -> tuple[list[list[object]], list[list[object]], dict[str, sy.GraspSet]]:
    rows, split, sets = [], [], {}
    for name, shape in _objects().items():
        sy.synthesize_grasps(hand, shape, 16, seed=99, epsilon=False)  # warm: kernels, trimesh
        times = sy.StepTimes()
        t0 = time.perf_counter()
        gs = sy.synthesize_grasps(hand, shape, N, seed=1, mu=0.5, epsilon=False, times=times)
        dt = time.perf_counter() - t0
        naive_kept, naive_dt = _naive(hand, shape, NAIVE * N)
        rows.append([name, N, len(gs), f"{len(gs) / N:.0%}", f"{len(gs) / dt:.1f}", f"{gs.penetration.max() * 1e3:.2g}",
                     f"{np.abs(gs.tip_distance).max() * 1e3:.2g}", f"{naive_kept} / {NAIVE * N}",
                     f"{naive_kept / naive_dt:.2f}"])
        tot = times.total()
        split.append([name, fmt_time(dt), *(f"{getattr(times, f) / tot:.0%}" for f in
                                           ("kinematics", "distances", "quality", "updates"))])
        sets[name] = gs
    return rows, split, sets


def _validation_rows(hand: sy.SynthesisHand, sets: dict[str, sy.GraspSet]) -> list[list[object]]:
    rows = []
    for name, gs in sets.items():
        sub = gs[: min(N_VALIDATE, len(gs))]
        t0 = time.perf_counter()
        res = sy.validate_grasps(hand, sub)
        fails = ", ".join(f"{k} {v}" for k, v in sorted(res.failures().items())) or "-"
        rows.append([name, len(sub), f"{res.success_rate:.0%}", fails, fmt_time((time.perf_counter() - t0) / len(sub))])
    return rows


def _uptime() -> str:
    import subprocess

    try:
        return subprocess.run(["uptime"], capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return f"load average {_load():.2f}"


def _ray_row(hand: sy.SynthesisHand) -> tuple[list[object], str]:
    """One warm in-process worker against 2 Ray actors on the same job; the actors' time excludes Ray's start and
    their own (import handdyn, load the kernels, a warm-up shard), both reported apart."""
    shape = hd.shapes.Box([0.06, 0.06, 0.08])
    with tempfile.TemporaryDirectory() as tmp:
        r1 = sy.synthesize_dataset(hand, shape, N_RAY, Path(tmp) / "one", shard_size=RAY_SHARD, progress=False,
                                   epsilon=False)
        load = _uptime()
        r2 = sy.synthesize_dataset(hand, shape, N_RAY, Path(tmp) / "two", shard_size=RAY_SHARD, workers=2,
                                   progress=False, epsilon=False)
        load += "; after the 2-worker run: " + _uptime().split("load average:")[-1].strip()
        a, b = sy.read_dataset(Path(tmp) / "one"), sy.read_dataset(Path(tmp) / "two")
        same = len(a) == len(b) and np.array_equal(a.theta, b.theta) and np.array_equal(a.g_po, b.g_po)
    return [N_RAY, r1.grasps, fmt_time(r1.work), fmt_time(r2.work), f"{r1.work / r2.work:.2f}×",
            fmt_time(r2.ray_start), fmt_time(r2.worker_start), "yes" if same else "NO"], load


def _quality_row() -> list[object]:
    gs = sy.synthesize_grasps(sy.allegro(), hd.shapes.Sphere(0.04), 64, seed=3, epsilon=False)
    g = gs.g_oc
    batched = per_call(lambda: hd.grasp.force_closure_quality(g, "point", 0.5, check=False), min_time=0.5)
    loop = per_call(lambda: [hd.force_closure([hd.Contact(c, "point", mu=0.5) for c in gi]) for gi in g],
                    min_time=0.5, repeats=2)
    return [len(g), fmt_time(batched / len(g)), fmt_time(loop / len(g)), f"{loop / batched:.1f}×"]


def run() -> str:
    hand = sy.allegro()
    rows, split, sets = _synthesis_rows(hand)
    val = _validation_rows(hand, sets)
    ray, ray_load = _ray_row(hand)
    q = _quality_row()
    rates = [float(r[4]) for r in rows]
    succ = [float(str(r[2]).rstrip("%")) / 100 for r in val]
    out = [
        f"Allegro hand (`hd.synthesis.allegro()`: 16 joints, URDF limits, 12 mm fingertip spheres), point contacts "
        f"μ = 0.5, {N} candidates per object in batches of 256, seed 1; a grasp is kept when the exact cone program "
        f"says force-closure and penetration and every fingertip gap are < 1 mm. The naive baseline draws {NAIVE}× as "
        "many random object poses and joint angles and keeps those that pass the same test.",
        "",
        table(["object", "candidates", "kept", "yield", "FC grasps/s", "max penetration (mm)",
               "max |tip gap| (mm)", "naive kept", "naive FC grasps/s"], rows),
        "",
        f"Target ≥ {TARGET_RATE:g} FC grasps/s (BODex, RTX 3090): reached on {sum(r >= TARGET_RATE for r in rates)} "
        f"of {len(rates)} objects (min {min(rates):.1f}/s); load average during the run {_load():.1f} on 2 cores "
        "(other jobs share the machine: every rate here scales with what they leave).",
        "",
        "Time split of a synthesis run (descent steps and the final evaluation):",
        "",
        table(["object", "wall time", "kinematics", "distances", "quality", "updates"], split),
        "",
        f"MuJoCo validation (`validate_grasps`: internal-force squeeze, mean normal force 2 N or more so that the cone "
        f"margins hold twice the weight, gravity ±x, ±y, ±z "
        f"for 1 s each from the settled grasp, success when the object moves < 2 cm and turns < 15°), the first "
        f"{N_VALIDATE} kept grasps per object (fewer where fewer were kept), object 100 g:",
        "",
        table(["object", "grasps", "success", "failures", "time per grasp"], val),
        "",
        f"Target ≥ {TARGET_SUCCESS:.0%}: reached on {sum(s >= TARGET_SUCCESS for s in succ)} of {len(succ)} objects "
        f"({sum(succ) / len(succ):.0%} over all).",
        "",
        f"Ray (`synthesize_dataset`, box, shards of {RAY_SHARD}): one warm worker in-process against a local Ray "
        "with 2 long-lived actors (each loads handdyn, the compiled kernels and a warm-up shard once, then takes "
        "shard after shard); synthesis time with Ray's start and the actors' start-up excluded, both stated apart:",
        "",
        table(["candidates", "kept", "1 worker", "2 Ray actors", "speed-up", "Ray start", "actor start-up",
               "same grasps"], [ray]),
        "",
        f"Target ≥ {TARGET_RAY}×. The machine has 2 cores shared with other jobs: the speed-up is bounded by what "
        f"the other processes leave (`uptime` before the 2-worker run: {ray_load}).",
        "",
        "The batched quality kernel against a loop of `force_closure` (Clarabel) on synthesized Allegro contacts:",
        "",
        table(["grasps", "batched per grasp", "loop per grasp", "ratio"], [q]),
    ]
    return "\n".join(out)


if __name__ == "__main__":
    print(run())

"""Fuzz (issue 11): random Allegro grasps through ``hd.run_grasp``, 0.2 s each (50 ms of settling, 150 ms of a small
random motion), to check that a run never fails silently.

Each case draws: three or four fingers (the thumb always), a ball (radius 3-5 cm, centre moved by up to 1 cm) or a
box (turned 5-35° about x), 50-200 g, soft fingers (3 in 4 cases; square J_h) or point contacts (redundant J_h),
μ in [0.6, 1.2], a start posture for the fingertip inverse kinematics ``ALLEGRO_GRASP_THETA`` + U(±0.15 rad), and a
motion of up to 3 mm and 5° about a random axis. Every case must end in exactly one of: **held** (its summary
finite), **failed** (a ``"failed"`` event with a reason), or **refused** before running, with a handdyn error
saying why (the inverse kinematics cannot reach the object, the controller refuses the grasp). Targets: zero
uncaught exceptions, zero summaries with NaN reported as held, every failed run with a reason.

Run it alone with ``python benchmarks/bench_fuzz.py [N]``; ``python benchmarks/run_all.py fuzz`` writes its section
of ``docs/performance.md``.
"""

from __future__ import annotations

import sys
import time
import traceback
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

import handdyn as hd

TITLE = "Fuzz: random Allegro grasps through run_grasp, 0.2 s each (issue 11)"
CASES = 200
SEED = 11
GAINS = dict(Kp=400.0, Kv=40.0, margin=0.3, squeeze=1.0)


def draw(rng: np.random.Generator) -> dict[str, Any]:
    """One random case (its parameters only; :func:`run_case` builds and runs it)."""
    fingers = ["index", "middle", "ring", "thumb"]
    if rng.random() < 0.5:
        fingers.pop(int(rng.integers(0, 3)))
    k = len(fingers)
    case: dict[str, Any] = {
        "fingers": tuple(fingers), "contact": "soft" if rng.random() < 0.75 else "point",
        "object": "ball" if rng.random() < 0.5 else "box", "mass": float(rng.uniform(0.05, 0.2)),
        "mu": float(rng.uniform(0.6, 1.2)),
        "theta0": (hd.systems.ALLEGRO_GRASP_THETA.reshape(4, 4)[[hd.chains.ALLEGRO_FINGERS.index(f) for f in fingers]]
                   .ravel() + rng.uniform(-0.15, 0.15, 4 * k)).tolist(),
        "move": (rng.uniform(-0.003, 0.003, 3)).tolist(), "angle": float(rng.uniform(0, np.radians(5))),
        "axis": (lambda a: (a / np.linalg.norm(a)).tolist())(rng.normal(size=3)),
    }
    if case["object"] == "ball":
        case["radius"] = float(rng.uniform(0.03, 0.05))
        case["centre"] = (np.array([0.10, 0.01, 0.03]) + rng.uniform(-0.01, 0.01, 3)).tolist()
    else:
        case["tilt_deg"] = float(rng.uniform(5.0, 35.0))
    return case


def run_case(case: dict[str, Any]) -> tuple[str, str, Any]:
    """(outcome, reason, run): outcome ``"held"``, ``"failed"``, ``"refused"``, ``"nan held"`` (a bug) or
    ``"exception"`` (a bug: not a handdyn error)."""
    try:
        opts = dict(fingers=case["fingers"], contact=case["contact"], mass=case["mass"], mu=case["mu"],
                    theta0=case["theta0"])
        if case["object"] == "ball":
            scene = hd.systems.allegro_ball_scene(radius=case["radius"], centre=case["centre"], **opts)
        else:
            scene = hd.systems.allegro_box_scene(tilt_deg=case["tilt_deg"], **opts)
        ctrl = scene.controller(**GAINS)
    except hd.HanddynError as exc:
        return "refused", f"{type(exc).__name__}: {exc}", None
    except Exception:  # counted: the fuzz's target is zero of these
        return "exception", traceback.format_exc(limit=3), None
    try:
        traj = hd.object_trajectory(scene.g_po0, 0.15, case["move"], case["angle"], case["axis"])
        run = hd.run_grasp(scene.plant, ctrl, traj, 0.15, tips=scene.tips, settle=0.05)
    except Exception:  # counted: the fuzz's target is zero of these
        return "exception", traceback.format_exc(limit=3), None
    s = run.summary()
    if run.held:
        # min_margin is -inf by convention when a contact was lost for a moment (< lost_contact_time): not NaN
        numbers = [s["rms_position"], s["rms_orientation"], s["min_margin"], *s["max_slip"]]
        if np.any(np.isnan(numbers)) or not np.all(np.isfinite(numbers[:2] + numbers[3:])):
            return "nan held", f"a held run with a non-finite summary: {numbers}", run
        return "held", "", run
    if run.failure is None:
        return "failed", "", run  # a bug: counted as a failure without a reason
    return "failed", run.failure.message, run


def _reason_kind(reason: str) -> str:
    """The kind of a reason: its head, and for a handdyn error the start of its message."""
    parts = [p.strip() for p in reason.split(":")]
    head = parts[0]
    if head.endswith("Error") and len(parts) > 1:
        head += ": " + " ".join(parts[1].split()[:6])
    return head


def fuzz(n: int = CASES, seed: int = SEED) -> dict[str, Any]:
    """Run n cases; counts by outcome and by reason, and the cases that are bugs."""
    rng = np.random.default_rng(seed)
    outcomes: Counter[str] = Counter()
    reasons: Counter[str] = Counter()
    bugs: list[tuple[dict[str, Any], str]] = []
    sim_time = wall = 0.0
    for _ in range(n):
        case = draw(rng)
        t0 = time.perf_counter()
        outcome, reason, run = run_case(case)
        wall += time.perf_counter() - t0
        outcomes[outcome] += 1
        if outcome in ("failed", "refused"):
            if not reason:
                bugs.append((case, "failed without a reason"))
            reasons[f"{outcome}: {_reason_kind(reason)}"] += 1
        if outcome in ("exception", "nan held"):
            bugs.append((case, reason))
        if run is not None and run.t.size:
            sim_time += float(run.t[-1] - run.t[0])
    return {"n": n, "outcomes": outcomes, "reasons": reasons, "bugs": bugs, "wall": wall, "sim_time": sim_time}


def run(n: int = CASES) -> str:
    r = fuzz(n)
    o = r["outcomes"]
    lines = [
        f"{r['n']} random cases (seed {SEED}; module docstring), {r['wall']:.0f} s wall for {r['sim_time']:.1f} s "
        "simulated (scene building included).",
        "",
        "| outcome | cases |",
        "|---|---|",
    ]
    lines += [f"| {k} | {o.get(k, 0)} |" for k in ("held", "failed", "refused", "nan held", "exception")]
    lines += ["", "| reason | cases |", "|---|---|"]
    lines += [f"| {k} | {v} |" for k, v in r["reasons"].most_common()]
    ok = o.get("exception", 0) == 0 and o.get("nan held", 0) == 0 and not r["bugs"]
    lines += ["", f"Targets (zero uncaught exceptions, zero NaN summaries reported as held, every failure with a "
                  f"reason): **{'met' if ok else 'MISSED'}**."]
    for case, why in r["bugs"][:5]:
        lines += ["", f"- bug: `{case}`: {why.splitlines()[-1] if why else ''}"]
    return "\n".join(lines)


if __name__ == "__main__":
    print(run(int(sys.argv[1]) if len(sys.argv) > 1 else CASES))

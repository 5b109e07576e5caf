"""A few cases of the run_grasp fuzz (``benchmarks/bench_fuzz.py``, issue 11): random Allegro grasps (fingers,
object, contact model, start posture, motion), 0.2 s each. Every case is held with a finite summary, or failed with
a reason, or refused before running with a handdyn error: no uncaught exception, no NaN summary reported as held."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np

_PATH = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_fuzz.py"
_spec = importlib.util.spec_from_file_location("bench_fuzz", _PATH)
assert _spec and _spec.loader
fuzz = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(fuzz)


def test_fuzz_cases_never_fail_silently() -> None:
    rng = np.random.default_rng(3)
    seen = set()
    for _ in range(6):
        case = fuzz.draw(rng)
        outcome, reason, run = fuzz.run_case(case)
        seen.add(outcome)
        assert outcome in ("held", "failed", "refused"), (case, reason)
        if outcome == "held":
            s = run.summary()
            assert run.held and np.isfinite(s["rms_position"]) and np.all(np.isfinite(s["max_slip"]))
            assert not np.isnan(s["min_margin"])  # -inf: a contact lost for a moment (documented)
        else:
            assert reason, case
        if outcome == "failed":
            assert run.failed and run.failure is not None and run.failure.message == reason
            assert not run.summary()["held"]
    assert "held" in seen or "failed" in seen  # at least one case ran

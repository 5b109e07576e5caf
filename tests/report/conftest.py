"""Fixtures of the report tests: a real (short) MuJoCo run of the TriFinger box scene written as a run folder, and
a 2 s, 500 Hz folder resampled from it (the size and speed targets of issue 12)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from handdyn import report


@pytest.fixture(scope="session")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """0.1 s settling, then 0.3 s of motion (the control demo's displacement, faster), 1 ms steps."""
    return report.trifinger_cube_run(tmp_path_factory.mktemp("runs") / "trifinger-cube", duration=0.3, settle=0.1,
                                     move_time=0.3)


def resampled(run: report.Run, T: int, duration: float) -> dict[str, np.ndarray]:
    """The run's series at T samples over ``duration`` seconds (nearest samples of the real run, in order)."""
    idx = np.round(np.linspace(0, run.T - 1, T)).astype(int)
    series = {k: np.asarray(v)[idx] for k, v in run.series.items()}
    series["t"] = np.linspace(0.0, duration, T, endpoint=False)
    return series


@pytest.fixture(scope="session")
def long_run_dir(run_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    run = report.read_run(run_dir)
    meta = {**run.meta, "duration": 2.0, "step": 0.002, "note": "resampled from a 0.4 s run for size and speed"}
    return report.write_run(tmp_path_factory.mktemp("runs") / "long", scene=run.scene, meta=meta,
                            series=resampled(run, 1000, 2.0), events=run.events, summary=run.summary,
                            geometry=run.geometry)

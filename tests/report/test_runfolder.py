"""The run folder format (the contract of /work/tools/runformat.md): written by handdyn, read back by NumPy, the
standard library and pyarrow alone."""

from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from handdyn import report
from handdyn.errors import InputError, ShapeError


def _small(tmp_path: Path, **over: object) -> Path:
    T = 5
    args: dict[str, object] = dict(
        scene={"name": "unit", "hand": {"builtin": "trifinger"}, "maybe": None, "mu": np.float64(0.5)},
        meta={"plant": "handdyn", "seed": 3, "step": 0.001, "duration": 0.005},
        series={"t": np.arange(T) * 1e-3, "theta": np.arange(T * 2.0).reshape(T, 2),
                "g_po": np.tile(np.eye(4), (T, 1, 1)), "cone_margin": np.full((T, 1), np.nan)},
        events=[{"t": 0.002, "kind": "slip", "contact": 0, "message": "finger 0 slips"}],
        summary={"rms_position": 1e-5, "min_margin": -math.inf, "max_slip": [np.nan, 0.1]},
        geometry={"object": {"shape": "sphere", "radius": 0.03}, "tip_radius": [0.01], "mu": [1.0],
                  "contact_models": ["point"], "finger_names": ["f0"], "units": "SI (m, kg, s, N)"},
    )
    args.update(over)
    return report.write_run(tmp_path / "run", **args)  # type: ignore[arg-type]


def test_files_read_without_handdyn(tmp_path: Path) -> None:
    path = _small(tmp_path)
    assert sorted(p.name for p in path.iterdir()) == sorted(report.FILES)
    z = np.load(path / "series.npz")
    assert z["theta"].shape == (5, 2) and z["g_po"].shape == (5, 4, 4)
    table = pq.read_table(path / "series.parquet")
    cols = table.column_names
    assert "t" in cols and "theta_1" in cols and "g_po_0_3" in cols and len(cols) == 1 + 2 + 16 + 1
    np.testing.assert_array_equal(table.column("theta_1").to_numpy(), z["theta"][:, 1])
    np.testing.assert_array_equal(table.column("g_po_2_2").to_numpy(), np.ones(5))
    meta = json.loads((path / "meta.json").read_text())  # strict JSON: no NaN, no Infinity
    assert meta["complete"] is True and meta["plant"] == "handdyn"
    assert set(meta["versions"]) == {"handdyn", "numpy", "mujoco", "pinocchio", "python"}
    summary = json.loads((path / "summary.json").read_text(), parse_constant=lambda c: pytest.fail(c))
    assert summary["min_margin"] == "-inf" and summary["max_slip"] == [None, 0.1]
    scene = tomllib.loads((path / "scene.toml").read_text())
    assert scene == {"name": "unit", "hand": {"builtin": "trifinger"}, "mu": 0.5}  # None left out
    events = json.loads((path / "events.json").read_text())
    assert events == [{"t": 0.002, "kind": "slip", "contact": 0, "message": "finger 0 slips"}]
    assert not list(path.glob(".*"))  # no temporary files left


def test_round_trip(tmp_path: Path) -> None:
    run = report.read_run(_small(tmp_path))
    assert run.T == 5 and run.path == tmp_path / "run"
    assert run.summary["min_margin"] == -math.inf and run.summary["max_slip"][0] is None
    assert np.isnan(run.series["cone_margin"]).all()
    assert run.geometry["object"] == {"shape": "sphere", "radius": 0.03}
    assert run.events[0]["contact"] == 0


def test_partial_run_is_marked(tmp_path: Path) -> None:
    run = report.read_run(_small(tmp_path, meta={"plant": "mujoco", "complete": False}))
    assert run.meta["complete"] is False


def test_flatten_series_names() -> None:
    cols = report.flatten_series({"t": np.zeros(2), "x": np.zeros((2, 2, 3))})
    assert list(cols) == ["t"] + [f"x_{i}_{j}" for i in range(2) for j in range(3)]


def test_bad_input_messages(tmp_path: Path) -> None:
    with pytest.raises(InputError, match=r"series: expected a time axis 't'"):
        _small(tmp_path, series={"theta": np.zeros((3, 2))})
    with pytest.raises(ShapeError, match=r"series\['theta'\]: expected the time axis first, shape \(3, \.\.\.\)"):
        _small(tmp_path, series={"t": np.arange(3.0), "theta": np.zeros((2, 3))})
    with pytest.raises(InputError, match=r"non-decreasing"):
        _small(tmp_path, series={"t": np.array([0.0, 2.0, 1.0])})
    with pytest.raises(InputError, match=r"events\[0\]: expected a dict with 't', 'kind'"):
        _small(tmp_path, events=[{"kind": "slip"}])
    with pytest.raises(InputError, match=r"summary.obj: expected JSON-like data"):
        _small(tmp_path, summary={"obj": object()})
    with pytest.raises(InputError, match=r"is not a directory"):
        report.read_run(tmp_path / "nowhere")
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match=r"is not a run folder \(missing meta.json, series.npz, geometry.json\)"):
        report.read_run(tmp_path / "empty")


def test_a_run_without_samples_is_a_folder_but_not_a_report(tmp_path: Path) -> None:
    """A run that ended before its first tick (the controller refused the grasp) still writes a valid folder whose
    events say why; the report of it is refused by name instead of drawing nothing."""
    events = [{"t": 0.0, "kind": "singular", "contact": None, "message": "J_h is singular"}]
    path = report.write_run(tmp_path / "empty", scene={"name": "x"}, meta={"complete": True},
                            series={"t": np.zeros(0), "theta": np.zeros((0, 4))}, events=events,
                            summary={"ticks": 0}, geometry={})
    run = report.read_run(path)
    assert run.series["t"].shape == (0,) and run.events[0]["kind"] == "singular"
    with pytest.raises(InputError, match=r"run: no samples to report .*singular: J_h is singular"):
        report.write_report(path)

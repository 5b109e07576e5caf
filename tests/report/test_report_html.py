"""The report file: self-contained (no network), small and fast to write (issue 12: a 2 s run at 500 Hz in < 5 s
and < 10 MB), and what it embeds is the run's data."""

from __future__ import annotations

import json
import re
import time
from pathlib import Path

import numpy as np
import pytest

import handdyn as hd
from handdyn import report
from handdyn.cli import main
from handdyn.errors import InputError


def _data(html: str) -> dict:  # type: ignore[type-arg]
    m = re.search(r'<script type="application/json" id="hd-data">(.*?)</script>', html, re.S)
    assert m is not None
    return json.loads(m.group(1))


def _plotly_mentions() -> int:
    from plotly.offline import get_plotlyjs

    return len(re.findall(r"<script[ >]", get_plotlyjs()))


def test_self_contained_small_and_fast(long_run_dir: Path, tmp_path: Path) -> None:
    report.write_report(long_run_dir, tmp_path / "warm.html")  # imports plotly, reads its bundle once
    t0 = time.perf_counter()
    out = report.write_report(long_run_dir, tmp_path / "r.html")
    seconds = time.perf_counter() - t0
    assert seconds < 5.0, seconds
    size = out.stat().st_size
    assert size < 10e6, size
    html = out.read_text()
    # nothing is loaded from elsewhere: no external scripts, styles or images (plotly.js is inlined)
    assert not re.search(r"<(script|link|img|iframe)[^>]+(src|href)=[\"']?(https?:)?//", html, re.I)
    # three script blocks: plotly.js, the data, the page's script (plotly.js itself mentions "<script" once)
    assert len(re.findall(r"<script[ >]", html)) - _plotly_mentions() == 3, re.findall(r".{40}<script[ >]", html)
    d = _data(html)
    run = report.read_run(long_run_dir)
    F = len(d["anim"]["t"])
    assert 150 <= F <= 400  # 2 s at >= 10 ms per frame, at most 400 frames
    assert d["anim"]["t"][-1] == pytest.approx(run.series["t"][-1])
    np.testing.assert_allclose(np.array(d["anim"]["tips"][-1]), run.series["tips"][-1], atol=1e-5)  # 10 µm rounding
    assert d["plots"]["rows"] >= 6 and len(d["plots"]["data"]) > 20


def test_force_vectors_in_the_palm_frame() -> None:
    R = hd.exp_so3([0.0, 0.0, np.pi / 2])
    g = np.tile(np.eye(4), (2, 1, 1))
    g[1, :3, :3] = R
    f = np.array([0.1, 0.2, 1.0, 2.0])  # contact 0 point (f1, f2, f3), contact 1 frictionless (f3)
    v = report.force_vectors(f, g, ["point", "frictionless"])
    np.testing.assert_allclose(v, [[0.1, 0.2, 1.0], [0.0, 0.0, 2.0]], atol=1e-15)
    v = report.force_vectors([0.3, 1.0], g[:1], ["point"], planar=True)  # (f_t, f_n): normal along y
    np.testing.assert_allclose(v, [[0.3, 1.0, 0.0]])
    with pytest.raises(InputError, match=r"f: expected 4 components for contacts"):
        report.force_vectors(np.zeros(3), g, ["point", "frictionless"])


def test_static_grasp_drawing(tmp_path: Path) -> None:
    hand, g_po = hd.systems.trifinger_grasp()
    frame = report.grasp_frame(hand, hd.systems.TRIFINGER_THETA, g_po)
    assert frame["link_origins"].shape == (3, 5, 3) and frame["g_pc"].shape == (3, 4, 4)
    geom = report.geometry_from_hand(hand, {"shape": "sphere", "radius": 0.035}, 0.0)
    f = hd.optimal_contact_forces(hand.contacts, -np.concatenate([hand.body.mass * hand.gravity, np.zeros(3)]))
    out = report.write_grasp_html(tmp_path / "grasp.html", geom, frame, f=f, title="TriFinger ball",
                                  tables=[{"title": "Grasp", "rows": [["force closure", True], ["ε", 0.12]]}])
    d = _data(out.read_text())
    assert len(d["anim"]["t"]) == 1 and d["plots"] is None and d["tables"][0]["rows"][1] == ["ε", 0.12]
    assert np.linalg.norm(np.array(d["anim"]["force"][0]), axis=-1).max() > 0


def test_cli_report(run_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "x" / "report.html"
    assert main(["report", str(run_dir), "-o", str(out)]) == 0
    assert str(out.resolve()) in capsys.readouterr().out and out.stat().st_size > 1e6
    assert main(["report", str(tmp_path)]) == 2
    assert "is not a run folder (missing meta.json" in capsys.readouterr().err

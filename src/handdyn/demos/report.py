"""The main job (``make demo``): the TriFinger hand moves a cube on MuJoCo (real frictional contacts), the run is
written as a run folder and its HTML report (plots and a 3D animation) next to it; the path is printed.

The folder is ``$HANDDYN_RUN_DIR/trifinger-cube`` (default ``runs/trifinger-cube`` under the current directory)."""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import TextIO

__all__ = ["TITLE", "run"]

TITLE = "Report: the TriFinger hand moves a cube on MuJoCo; the run folder and its HTML report"


def run(out: TextIO) -> bool:
    from handdyn import report

    folder = Path(os.environ.get("HANDDYN_RUN_DIR", "runs")) / "trifinger-cube"
    t0 = time.perf_counter()
    print("simulating: 0.3 s settling, then 2 cm up, 2 cm sideways and 15 degrees in 2 s, 0.5 s hold "
          "(MuJoCo, 1 ms steps) ...", file=out, flush=True)
    path = report.trifinger_cube_run(folder)
    t1 = time.perf_counter()
    html = report.write_report(path)
    t2 = time.perf_counter()
    run = report.read_run(path)
    s = run.summary
    print(f"  run folder {path.resolve()} ({t1 - t0:.1f} s): RMS position error {s['rms_position'] * 1e3:.4f} mm, "
          f"smallest cone margin {s['min_margin']:.3f}, dropped: {s['dropped']}", file=out)
    print(f"  report {html.resolve()} ({html.stat().st_size / 1e6:.1f} MB, written in {t2 - t1:.1f} s): "
          f"open it in a browser (no network needed)", file=out)
    return bool(html.is_file() and not s["dropped"] and s["rms_position"] < 5e-4 and s["min_margin"] > 0.29)


def __dir__() -> list[str]:  # dir() lists the API, not the imports
    return sorted(__all__)

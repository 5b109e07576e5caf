"""Reports (issue 12): writing the run folder and the HTML report of a 2 s run at 500 Hz (1,000 samples of the
TriFinger box on MuJoCo: a real 0.4 s run resampled to 1,000 samples over 2 s, so that every series has the
size of a real one). Targets: the report in < 5 s and < 10 MB. The report keeps every sample in the plots and
201 frames (10 ms apart) in the 3D animation; plotly.js (4.8 MB) is inlined and is most of the file.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from _timing import fmt_time, table
from handdyn import report

TITLE = "Reports: the run folder and the HTML report of a 2 s run at 500 Hz (issue 12)"


def _best(fn, repeats: int = 3) -> float:  # type: ignore[no-untyped-def]
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return float(best)


def run() -> str:
    tmp = Path(tempfile.mkdtemp(prefix="handdyn-bench-report-"))
    t0 = time.perf_counter()
    short = report.read_run(report.trifinger_cube_run(tmp / "short", duration=0.3, settle=0.1, move_time=0.3))
    t_sim = time.perf_counter() - t0
    T = 1000
    idx = np.round(np.linspace(0, short.T - 1, T)).astype(int)
    series = {k: np.asarray(v)[idx] for k, v in short.series.items()}
    series["t"] = np.linspace(0.0, 2.0, T, endpoint=False)
    meta = {**short.meta, "duration": 2.0, "step": 0.002}

    def folder() -> Path:
        return report.write_run(tmp / "long", scene=short.scene, meta=meta, series=series, events=short.events,
                                summary=short.summary, geometry=short.geometry)

    t_folder = _best(folder)
    report.write_report(tmp / "long", tmp / "warm.html")  # imports plotly and reads its bundle once
    t_report = _best(lambda: report.write_report(tmp / "long", tmp / "report.html"))
    size = (tmp / "report.html").stat().st_size
    folder_size = sum(p.stat().st_size for p in (tmp / "long").iterdir() if p.name != "report.html")
    rows = [
        ["run folder (7 files, NPZ + Parquet)", fmt_time(t_folder), f"{folder_size / 1e6:.2f} MB", "–"],
        ["HTML report (plots + 3D animation)", fmt_time(t_report), f"{size / 1e6:.2f} MB", "< 5 s, < 10 MB"],
    ]
    ok = t_report < 5.0 and size < 10e6
    return (table(["what (T = 1,000 samples, 3 fingers, 9 joints)", "time (best of 3)", "size", "target"], rows)
            + f"\n\nTargets {'met' if ok else 'NOT met'}. (The 0.4 s MuJoCo run it was resampled from took "
              f"{t_sim:.1f} s, simulation and run folder.)\n")


if __name__ == "__main__":
    print(run())

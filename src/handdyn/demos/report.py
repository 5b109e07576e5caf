"""The main job (``make demo``): the built-in scene ``trifinger-cube`` — the TriFinger hand moves a cube on MuJoCo
(real frictional contacts) — is simulated as ``handdyn simulate`` does, the run folder written and its HTML report
(plots and a 3D animation) next to it; the paths are printed.

The folder is ``$HANDDYN_RUN_DIR/trifinger-cube`` (default ``runs/trifinger-cube`` under the current directory)."""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import TextIO

__all__ = ["TITLE", "run"]

TITLE = "Report: the TriFinger hand moves a cube on MuJoCo; the run folder and its HTML report"


def run(out: TextIO) -> bool:
    import handdyn as hd
    from handdyn import report

    folder = Path(os.environ.get("HANDDYN_RUN_DIR", "runs")) / "trifinger-cube"
    t0 = time.perf_counter()
    scene = hd.load_scene("trifinger-cube")  # the built-in scene file (handdyn new trifinger-cube copies it out)
    print(f"simulating the built-in scene 'trifinger-cube' on MuJoCo ({scene.spec.simulation.duration:g} s, "
          f"{scene.spec.simulation.step * 1e3:g} ms steps) ...", file=out, flush=True)
    result = hd.scene.simulate_scene(scene, plant="mujoco", out=folder)
    t1 = time.perf_counter()
    html = report.write_report(result.path)
    t2 = time.perf_counter()
    s = result.summary
    print(f"  run folder {Path(result.path).resolve()} ({t1 - t0:.1f} s): RMS position error "
          f"{s['rms_position_error'] * 1e3:.4f} mm, smallest cone margin {s['min_cone_margin']:.3f}, "
          f"dropped: {s['dropped']}", file=out)
    print(f"  report {html.resolve()} ({html.stat().st_size / 1e6:.1f} MB, written in {t2 - t1:.1f} s): "
          f"open it in a browser (no network needed)", file=out)
    return bool(html.is_file() and not s["dropped"] and s["rms_position_error"] < 5e-4 and s["min_cone_margin"] > 0)


def __dir__() -> list[str]:  # dir() lists the API, not the imports
    return sorted(__all__)

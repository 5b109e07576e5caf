"""Run folders and reports (issue 12): the layer above :mod:`handdyn.systems` that saves what a simulation did and
draws it.

- The run folder (:func:`write_run`, :func:`read_run`, :class:`Run`): the scene as run, versions, the time series
  (NPZ and Parquet), events, summary and geometry, each readable without handdyn.
- From a logged run to the folder: :func:`series_from_grasp_run`, :func:`save_grasp_run` (MuJoCo runs of
  :func:`handdyn.mujoco.run_grasp`), :func:`finger_points`, :func:`geometry_from_hand`, :func:`hand_energy`.
- The report (:func:`write_report`, :func:`report_html`): one self-contained HTML file with the plots and a 3D
  animation of the hand and the object; :func:`grasp_html` draws a static grasp the same way.

Plotly and pyarrow are imported on first use (``import handdyn`` stays light).
"""

from __future__ import annotations

from ._runfolder import EVENT_KINDS, FILES, SERIES_KEYS, Run, flatten_series, read_run, versions, write_run
from ._series import (
    contact_dimensions,
    events_from_grasp_run,
    finger_points,
    geometry_from_hand,
    hand_energy,
    save_grasp_run,
    series_from_grasp_run,
)
from ._plots import MAX_PLOT_POINTS, PALETTE, contact_force_parts, plots_figure
from ._html import force_vectors, grasp_frame, grasp_html, report_html, write_grasp_html, write_report
from ._demo import trifinger_cube_run

__all__ = [
    "EVENT_KINDS",
    "FILES",
    "MAX_PLOT_POINTS",
    "PALETTE",
    "SERIES_KEYS",
    "Run",
    "contact_dimensions",
    "contact_force_parts",
    "events_from_grasp_run",
    "finger_points",
    "flatten_series",
    "force_vectors",
    "geometry_from_hand",
    "grasp_frame",
    "grasp_html",
    "hand_energy",
    "plots_figure",
    "read_run",
    "report_html",
    "save_grasp_run",
    "series_from_grasp_run",
    "trifinger_cube_run",
    "versions",
    "write_grasp_html",
    "write_report",
    "write_run",
]


def __dir__() -> list[str]:  # dir() lists the API, not the imports (as on main since 2e0f760)
    return sorted(__all__)

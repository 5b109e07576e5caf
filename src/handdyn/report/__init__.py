"""STAND-IN for ``handdyn.report`` (issue 12): only ``write_run`` and ``read_run`` of the run-folder contract
(``tools/runformat.md``), written by the scene/CLI helper so that ``handdyn simulate`` and its tests run before the
report helper's branch is merged. The real subpackage (the Parquet file, ``handdyn report``, the HTML) replaces this
file at merge; nothing here is meant to stay.

A run folder holds ``scene.toml``, ``meta.json``, ``series.npz`` (arrays whose first axis is time), ``events.json``,
``summary.json`` and ``geometry.json``, all readable without handdyn (NumPy, ``json``, ``tomllib``).
"""

from __future__ import annotations

import json
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w

__all__ = ["Run", "read_run", "write_run"]


@dataclass(frozen=True)
class Run:
    """A run folder read back: the six parts of :func:`write_run`."""

    scene: dict[str, Any]
    meta: dict[str, Any]
    series: dict[str, np.ndarray]
    events: list[dict[str, Any]]
    summary: dict[str, Any]
    geometry: dict[str, Any]


def _json(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _json(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_json(v) for v in x]
    if isinstance(x, np.ndarray):
        return _json(x.tolist())
    if isinstance(x, np.generic):
        return _json(x.item())
    if isinstance(x, float) and not np.isfinite(x):
        return None
    return x


def write_run(out_dir: str | Path, *, scene: dict[str, Any], meta: dict[str, Any], series: dict[str, np.ndarray],
              events: list[dict[str, Any]], summary: dict[str, Any], geometry: dict[str, Any]) -> Path:
    """Write a run folder (created if needed) and return its path."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "scene.toml").write_text(tomli_w.dumps(_json(scene)), encoding="utf-8")
    arrays: dict[str, Any] = {k: np.asarray(v) for k, v in series.items()}
    np.savez(out / "series.npz", **arrays)
    for name, obj in (("meta", meta), ("events", events), ("summary", summary), ("geometry", geometry)):
        (out / f"{name}.json").write_text(json.dumps(_json(obj), indent=1), encoding="utf-8")
    return out


def read_run(run_dir: str | Path) -> Run:
    """Read a run folder written by :func:`write_run`."""
    d = Path(run_dir)
    with np.load(d / "series.npz") as z:
        series = {k: z[k] for k in z.files}
    parts = {n: json.loads((d / f"{n}.json").read_text(encoding="utf-8"))
             for n in ("meta", "events", "summary", "geometry")}
    return Run(scene=tomllib.loads((d / "scene.toml").read_text(encoding="utf-8")), series=series, **parts)


def __dir__() -> list[str]:  # dir() lists the API, not the imports
    return sorted(__all__)

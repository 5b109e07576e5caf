r"""The run folder: what ``handdyn simulate`` writes and ``handdyn report`` reads (issue 12).

A run folder holds seven files, each readable without handdyn (the standard library, NumPy, pandas):

=====================  ==========================================================================================
file                   contents
=====================  ==========================================================================================
``scene.toml``         the scene as run (the loader's normalised dict; ``None`` values are left out, TOML has none)
``meta.json``          versions (handdyn, NumPy, MuJoCo, Pinocchio, Python), seed, plant, step, duration, wall
                       time, ``"complete"`` (false for a run interrupted by Ctrl-C)
``series.npz``         :func:`numpy.savez` of arrays whose first axis is time (T): ``t`` (T,) and those of
                       :data:`SERIES_KEYS` that apply
``series.parquet``     the same series flattened to one column per scalar (``theta_0``, ``g_po_0_3``), for pandas
``events.json``        a list of ``{"t", "kind", "contact", "message"}``
``summary.json``       the run's summary numbers
``geometry.json``      what the 3D view needs that does not change in time (object shape, tip radii, μ, ...)
=====================  ==========================================================================================

JSON has no NaN or infinity: NaN is written as ``null`` and ±∞ as the strings ``"inf"`` and ``"-inf"``
(:func:`read_run` turns them back into floats). Every file is written to a temporary name and renamed, and
``meta.json`` last, so that a folder whose ``meta.json`` exists is complete on disk (its ``"complete"`` flag says
whether the *run* finished).
"""

from __future__ import annotations

import functools
import json
import math
import os
import platform
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .._validation import as_output_path, as_path, check_instance
from ..errors import InputError, ShapeError

__all__ = ["EVENT_KINDS", "FILES", "SERIES_KEYS", "Run", "flatten_series", "read_run", "versions", "write_run"]

#: The files of a run folder (:func:`write_run` writes them, :func:`read_run` reads them).
FILES = ("scene.toml", "meta.json", "series.npz", "series.parquet", "events.json", "summary.json", "geometry.json")

#: The standard series and the shape of one row (after the time axis): ``N`` joints, ``m`` force components,
#: ``k`` contacts, ``L`` points per finger, ``p`` tendons. Other keys may be added; their first axis is time too.
SERIES_KEYS: dict[str, str] = {
    "t": "(T,) s",
    "theta": "(T, N) rad or m", "dtheta": "(T, N) rad/s or m/s", "tau": "(T, N) N·m or N",
    "g_po": "(T, 4, 4) object pose in the palm frame", "Vb_po": "(T, 6) object body twist (v, ω)",
    "g_d": "(T, 4, 4) desired object pose", "pos_err": "(T,) m", "rot_err": "(T,) rad",
    "f_model": "(T, m) N, contact forces of handdyn's model", "f_mujoco": "(T, m) N, MuJoCo's (NaN: not measured)",
    "cone_margin": "(T, k) 1 − ‖f_t‖/(μ f_n)", "slip": "(T, k) m", "drift": "(T,) constraint/grasp residual",
    "energy": "(T,) J", "tensions": "(T, p) N", "g_pc": "(T, k, 4, 4) contact frames in the palm frame",
    "link_origins": "(T, k, L, 3) m, base, each joint, tip", "tips": "(T, k, 3) m, fingertip centres",
}

#: The kinds of event a run's ``events.json`` may hold.
EVENT_KINDS = ("contact_lost", "slip", "cone_violation", "singular", "dropped", "failed", "infeasible", "unstable")


@dataclass(frozen=True, eq=False)
class Run:
    """A run folder read back by :func:`read_run` (the six parts :func:`write_run` takes, and the folder)."""

    scene: dict[str, Any]
    meta: dict[str, Any]
    series: dict[str, np.ndarray]
    events: list[dict[str, Any]]
    summary: dict[str, Any]
    geometry: dict[str, Any]
    path: Path | None = None

    @property
    def T(self) -> int:
        """Number of time samples."""
        return int(self.series["t"].shape[0])


def versions() -> dict[str, str]:
    """The versions a run records: handdyn, NumPy, MuJoCo, Pinocchio, Python (``"n/a"`` if not installed).

    Looked up once per process (they do not change while it runs)."""
    return dict(_versions())


@functools.lru_cache(maxsize=1)
def _versions() -> tuple[tuple[str, str], ...]:
    out = {"python": platform.python_version()}
    for key, dist in (("handdyn", "handdyn"), ("numpy", "numpy"), ("mujoco", "mujoco"), ("pinocchio", "pin")):
        out[key] = _dist_version(dist)
    if out["handdyn"] == "n/a":
        import handdyn

        out["handdyn"] = handdyn.__version__
    return tuple(out.items())


def _dist_version(dist: str) -> str:
    """An installed distribution's version from the ``Version:`` line of its metadata (``importlib.metadata.version``
    parses the whole file as an e-mail message, ~5 ms a package), ``"n/a"`` if it is not installed."""
    from importlib import metadata

    try:
        d = metadata.distribution(dist)
    except metadata.PackageNotFoundError:
        return "n/a"
    for line in (d.read_text("METADATA") or d.read_text("PKG-INFO") or "").splitlines():
        if line.startswith("Version:"):
            return line[len("Version:"):].strip()
        if not line:  # the end of the headers
            break
    return str(d.version)


# ------------------------------------------------------------------------------------------ JSON and TOML
def _plain(x: Any, path: str = "") -> Any:
    """Plain JSON values: arrays to lists, numpy scalars to Python, NaN to None, ±inf to "inf"/"-inf"."""
    if isinstance(x, Mapping):
        return {str(k): _plain(v, f"{path}.{k}" if path else str(k)) for k, v in x.items()}
    if isinstance(x, np.ndarray):
        return _plain(x.tolist(), path)
    if isinstance(x, list | tuple):
        return [_plain(v, f"{path}[{i}]") for i, v in enumerate(x)]
    if isinstance(x, np.generic):
        x = x.item()
    if isinstance(x, Path):
        return str(x)
    if isinstance(x, float):
        if math.isnan(x):
            return None
        if math.isinf(x):
            return "inf" if x > 0 else "-inf"
        return x
    if x is None or isinstance(x, bool | int | str):
        return x
    raise InputError(f"{path or 'value'}: expected JSON-like data (numbers, strings, lists, dicts), got {type(x)}")


def _unplain(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _unplain(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_unplain(v) for v in x]
    if x == "inf":
        return math.inf
    if x == "-inf":
        return -math.inf
    return x


def _toml_plain(x: Any) -> Any:
    """TOML values: like :func:`_plain` but without ``None`` (left out) and with non-finite floats kept."""
    if isinstance(x, Mapping):
        return {str(k): _toml_plain(v) for k, v in x.items() if v is not None}
    if isinstance(x, np.ndarray):
        return _toml_plain(x.tolist())
    if isinstance(x, list | tuple):
        return [_toml_plain(v) for v in x if v is not None]
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, Path):
        return str(x)
    return x


def _write_atomic(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def _json_bytes(x: Any, name: str) -> bytes:
    return (json.dumps(_plain(x, name), indent=1, allow_nan=False) + "\n").encode()


# ------------------------------------------------------------------------------------------ series
def _check_series(series: Mapping[str, Any]) -> dict[str, np.ndarray]:
    if "t" not in series:
        raise InputError("series: expected a time axis 't' (T,), got keys " + repr(sorted(series)))
    t = np.asarray(series["t"], dtype=float)
    if t.ndim != 1:  # T = 0 is a run that ended before its first sample (its events say why)
        raise ShapeError(f"series['t']: expected shape (T,), got {t.shape}")
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) < 0):
        raise InputError("series['t']: expected finite, non-decreasing times")
    out: dict[str, np.ndarray] = {}
    for key, val in series.items():
        if not isinstance(key, str) or not key.isidentifier():
            raise InputError(f"series: keys must be identifiers (they name npz arrays and columns), got {key!r}")
        a = np.asarray(val)
        if a.dtype.kind not in "biuf":
            raise InputError(f"series[{key!r}]: expected numbers or booleans, got dtype {a.dtype}")
        if a.ndim == 0 or a.shape[0] != t.size:
            raise ShapeError(f"series[{key!r}]: expected the time axis first, shape ({t.size}, ...), got {a.shape}")
        out[key] = a.astype(float) if a.dtype.kind in "iu" else a
    return out


def flatten_series(series: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """One column per scalar: ``theta`` (T, 9) gives ``theta_0`` … ``theta_8``; ``g_po`` (T, 4, 4) gives
    ``g_po_0_0`` … ``g_po_3_3`` (row-major, index after index); ``t`` stays ``t``."""
    if not isinstance(series, Mapping):
        raise InputError(f"series: expected a mapping of names to arrays, got {type(series).__name__}")
    cols: dict[str, np.ndarray] = {}
    for key, a in series.items():
        a = np.asarray(a)
        if a.dtype.kind in "OcV":  # object, complex, structured: no scalar columns
            raise InputError(f"series[{key!r}]: expected a real numeric array, got dtype {a.dtype}")
        if a.ndim == 1:
            cols[key] = a
            continue
        for idx in np.ndindex(*a.shape[1:]):
            cols[key + "_" + "_".join(map(str, idx))] = np.ascontiguousarray(a[(slice(None), *idx)])
    return cols


def _parquet_bytes(series: Mapping[str, np.ndarray], path: Path) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.table(flatten_series(series))
    tmp = path.with_name(f".{path.name}.tmp")
    # float series: a dictionary page and per-column statistics cost half the write time and save nothing
    pq.write_table(table, tmp, compression="zstd", use_dictionary=False, write_statistics=False)
    os.replace(tmp, path)


def _check_events(events: Any) -> list[dict[str, Any]]:
    out = []
    for i, ev in enumerate(events):
        if not isinstance(ev, Mapping) or "t" not in ev or "kind" not in ev:
            raise InputError(f"events[{i}]: expected a dict with 't', 'kind', 'contact', 'message', got {ev!r}")
        c = ev.get("contact")
        out.append({"t": float(ev["t"]), "kind": str(ev["kind"]), "contact": None if c is None else int(c),
                    "message": str(ev.get("message", "")), **{k: v for k, v in ev.items()
                                                              if k not in ("t", "kind", "contact", "message")}})
    return out


# ------------------------------------------------------------------------------------------ the two functions
def write_run(out_dir: str | os.PathLike[str], *, scene: Mapping[str, Any], meta: Mapping[str, Any],
              series: Mapping[str, Any], events: Sequence[Mapping[str, Any]], summary: Mapping[str, Any],
              geometry: Mapping[str, Any]) -> Path:
    """Write a run folder (module docstring) and return its path.

    Parameters
    ----------
    out_dir : path
        Created if missing; files of an earlier run in it are replaced.
    scene : dict
        The scene as run (written as ``scene.toml``).
    meta : dict
        Seed, plant, step, duration, wall time, ``complete``; the versions (:func:`versions`) are filled in where
        missing, and ``complete`` defaults to True.
    series : dict of str to array
        ``t`` (T,) and arrays with T rows (:data:`SERIES_KEYS`).
    events : list of dict
        ``{"t": float, "kind": str, "contact": int | None, "message": str}``.
    summary, geometry : dict

    Returns
    -------
    pathlib.Path
        The folder.
    """
    import tomli_w

    for name, value in (("scene", scene), ("meta", meta), ("series", series), ("summary", summary),
                        ("geometry", geometry)):
        check_instance(value, Mapping, name)
    if isinstance(events, (str, bytes, Mapping)) or not isinstance(events, Sequence):
        raise InputError(f"events: expected a list of event dicts, got {type(events).__name__}")

    ser = _check_series(series)
    evs = _check_events(events)
    m = dict(meta)
    if "versions" not in m:
        m["versions"] = versions()
    m.setdefault("complete", True)
    m.setdefault("samples", int(ser["t"].size))
    out = as_output_path(out_dir, "out_dir", directory=True)
    out.mkdir(parents=True, exist_ok=True)
    try:
        toml = tomli_w.dumps(_toml_plain(dict(scene))).encode()
    except (TypeError, ValueError) as exc:
        raise InputError(f"scene: cannot be written as TOML: {exc}") from exc
    _write_atomic(out / "scene.toml", toml)
    tmp = out / ".series.npz.tmp.npz"
    np.savez(tmp, **ser)  # type: ignore[arg-type]
    os.replace(tmp, out / "series.npz")
    _parquet_bytes(ser, out / "series.parquet")
    _write_atomic(out / "events.json", _json_bytes(evs, "events"))
    _write_atomic(out / "summary.json", _json_bytes(summary, "summary"))
    _write_atomic(out / "geometry.json", _json_bytes(geometry, "geometry"))
    _write_atomic(out / "meta.json", _json_bytes(m, "meta"))
    return out


def read_run(run_dir: str | os.PathLike[str]) -> Run:
    """Read a run folder written by :func:`write_run`.

    Raises
    ------
    InputError
        If the folder or one of its files is missing or unreadable (the message names it).
    """
    path = as_path(run_dir, "run_dir")
    if not path.is_dir():
        raise InputError(f"run_dir: expected a run folder, {str(path)!r} is not a directory")
    missing = [f for f in ("meta.json", "series.npz", "geometry.json") if not (path / f).is_file()]
    if missing:
        raise InputError(f"run_dir: {str(path)!r} is not a run folder (missing {', '.join(missing)})")

    def js(name: str, default: Any) -> Any:
        f = path / name
        if not f.is_file():
            return default
        try:
            return _unplain(json.loads(f.read_text()))
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise InputError(f"{f}: not valid JSON: {exc}") from exc

    try:
        with np.load(path / "series.npz") as z:
            series = {k: z[k] for k in z.files}
    except (OSError, ValueError) as exc:
        raise InputError(f"{path / 'series.npz'}: not a readable npz file: {exc}") from exc
    scene: dict[str, Any] = {}
    if (path / "scene.toml").is_file():
        try:
            scene = tomllib.loads((path / "scene.toml").read_text())
        except tomllib.TOMLDecodeError as exc:
            raise InputError(f"{path / 'scene.toml'}: not valid TOML: {exc}") from exc
    run = Run(scene=scene, meta=js("meta.json", {}), series=series, events=js("events.json", []),
              summary=js("summary.json", {}), geometry=js("geometry.json", {}), path=path)
    _check_series(run.series)
    return run

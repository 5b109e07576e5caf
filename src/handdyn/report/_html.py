r"""The report: one self-contained HTML file (plotly.js inlined, no network needed) with the run's plots and a 3D
view of the hand and the object, and the static grasp drawing of ``handdyn analyze SCENE --html``.

Drawing: Plotly's offline bundle (``plotly.min.js`` from the ``plotly`` package, inlined). The 2D plots are a
Plotly figure built in Python (:func:`handdyn.report.plots_figure`); the 3D view is built in the page by the
package's ``templates/report.js`` from compact per-frame data (link points, fingertip centres, object pose, contact
frames, force vectors): mesh3d traces for the object, the fingertip spheres, the friction cones and the arrow
heads, scatter3d lines for the links, the arrows and the contact frames. One time cursor (play/pause, a slider,
clicks on the plots) restyles the 3D traces and moves one cursor line over the plots (an overlay placed with the
plots' time axis, so that the plots are not redrawn at every frame). Plotly's own animation frames
were not used: they animate one figure only (the plots' cursor could not follow) and store every trace's full
geometry per frame (a sphere mesh per fingertip and frame), where the page builds it from ~100 numbers per frame.

Size and rate: the 3D animation keeps at most ``max_frames`` frames (default 400) at least ``frame_dt`` (10 ms)
apart, the last sample included; positions are rounded to 10 µm, forces to 0.1 mN. The plots keep every sample up
to :data:`handdyn.report.MAX_PLOT_POINTS` per series and a constant stride beyond. The friction cone of contact i
is drawn with its apex at the contact point, opening away from the object along the inward normal reversed
(half-angle atan μ_i), and the contact force :math:`f` as an arrow that ends at the contact point: the arrow lies
inside the drawn cone exactly when the force is inside its friction cone.
"""

from __future__ import annotations

import html
import json
import os
import re
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._validation import as_array, as_int, as_output_path, as_path, as_scalar, as_se3, check_instance, check_pose
from ..errors import InputError
from ..hand import HandObjectSystem
from ..lie import lift_se2
from ._plots import PALETTE, contact_force_parts, plots_figure
from ._runfolder import Run, read_run
from ._series import contact_dimensions, finger_points

__all__ = ["force_vectors", "grasp_frame", "grasp_html", "report_html", "write_grasp_html", "write_report"]


@lru_cache(maxsize=1)
def _plotly_js() -> str:
    from plotly.offline import get_plotlyjs

    return get_plotlyjs()


def _template(name: str) -> str:
    return (resources.files("handdyn.report") / "templates" / name).read_text(encoding="utf-8")


def _render(title: str, data_json: str) -> str:
    import handdyn

    parts = {"TITLE": html.escape(title), "VERSION": handdyn.__version__, "CSS": _template("report.css"),
             "PLOTLYJS": _plotly_js(), "DATA": data_json, "JS": _template("report.js")}
    return re.sub(r"\{\{([A-Z]+)\}\}", lambda m: parts[m.group(1)], _template("report.html"))


def _dumps(x: Any) -> str:
    """Compact JSON for a <script> block: no NaN (null), and ``<`` escaped so that no ``</script>`` can occur."""
    def clean(v: Any) -> Any:
        if isinstance(v, dict):
            return {k: clean(w) for k, w in v.items()}
        if isinstance(v, list | tuple):
            return [clean(w) for w in v]
        if isinstance(v, float) and not np.isfinite(v):
            return None
        return v
    return json.dumps(clean(x), separators=(",", ":"), allow_nan=False).replace("<", "\\u003c")


# ------------------------------------------------------------------------------------------ geometry
def force_vectors(f: ArrayLike, g_pc: ArrayLike, models: list[str], planar: bool = False) -> np.ndarray:
    """Contact forces as vectors in the palm frame, shape (..., k, 3): the linear part of each contact's force
    (contact-frame components, MLS §5.2) turned by the contact frame's rotation; the torsion of soft fingers is
    drawn apart (an arc about the normal in the 3D view).

    Parameters
    ----------
    f : array-like, shape (..., m)
        Stacked contact forces (m = Σ m_i; planar: (f_t, f_n) per point contact, normal along the frame's y).
    g_pc : array-like, shape (..., k, 4, 4)
        Contact frames in the palm frame (planar ones lifted to SE(3)).
    models : list of str
        The contact models.
    """
    if isinstance(models, str) or not isinstance(models, (list, tuple)):
        raise InputError(f"models: expected a list of contact model names, got {type(models).__name__}")
    dims = contact_dimensions(models, planar)
    fa, g = as_array(f, "f", (None,), finite=True), as_se3(g_pc, "g_pc")
    if g.ndim < 3 or g.shape[-3] != len(dims):
        raise InputError(f"g_pc: expected shape (..., {len(dims)}, 4, 4) (one frame per contact), got {g.shape}")
    if fa.shape[-1] != sum(dims):
        raise InputError(f"f: expected {sum(dims)} components for contacts {models}, got shape {fa.shape}")
    offs = np.concatenate([[0], np.cumsum(dims)]).astype(int)
    local = np.zeros(fa.shape[:-1] + (len(dims), 3))
    normal = 1 if planar else 2
    for i, (model, m) in enumerate(zip(models, dims)):
        seg = fa[..., offs[i] : offs[i] + m]
        if model == "frictionless":
            local[..., i, normal] = seg[..., 0]
        else:
            n = 2 if planar else 3
            local[..., i, :n] = seg[..., :n]
    return np.einsum("...kij,...kj->...ki", g[..., :3, :3], local)


def _torsion_moments(f: ArrayLike, models: list[str], planar: bool = False) -> np.ndarray | None:
    """The torsional moments about the contact normals of soft-finger contacts, shape (..., k) (N·m; 0 for the
    other contacts), from stacked contact forces (..., m) (MLS §5.2: the fourth component of a soft contact);
    None when no contact is a spatial soft finger (planar soft contacts have no moment about their normal)."""
    if planar or "soft" not in models:
        return None
    fa = np.asarray(f, dtype=float)
    dims = contact_dimensions(models, planar)
    offs = np.concatenate([[0], np.cumsum(dims)]).astype(int)
    out = np.zeros(fa.shape[:-1] + (len(dims),))
    for i, model in enumerate(models):
        if model == "soft":
            out[..., i] = fa[..., offs[i] + 3]
    return out


def grasp_frame(hand: HandObjectSystem, theta: ArrayLike, g_po: ArrayLike, *,
                tip_offsets: ArrayLike | None = None) -> dict[str, np.ndarray]:
    """What the 3D view draws of a hand–object system at one state: ``link_origins`` (k, L, 3), ``tips`` (k, 3)
    (tool points plus ``tip_offsets`` in the tool frames) and ``g_pc`` (k, 4, 4) = g_po g_oc of the hand's contacts;
    ``g_po`` lifted to (4, 4)."""
    from ..chains import forward_kinematics

    check_instance(hand, HandObjectSystem, "hand")
    th = as_array(theta, "theta", (hand.n,), batch=False, finite=True)
    g = as_array(g_po, "g_po", (3, 3) if hand.planar else (4, 4), batch=False)
    check_pose(g, "g_po", hand.planar)
    g4 = lift_se2(g) if g.shape == (3, 3) else g
    g_pt = forward_kinematics(hand.fingers, th).reshape(hand.k, 4, 4)
    off = np.zeros((hand.k, 3)) if tip_offsets is None else as_array(tip_offsets, "tip_offsets", (hand.k, 3),
                                                                       batch=False, finite=True)
    tips = np.einsum("kij,kj->ki", g_pt[:, :3, :3], off) + g_pt[:, :3, 3]
    return {"link_origins": finger_points(hand.fingers, th), "tips": tips, "g_pc": g4 @ hand.g_oc, "g_po": g4}


def _char_length(obj: dict[str, Any]) -> float:
    s = obj.get("shape")
    if s == "box":
        return float(max(obj["size"]))
    if s in ("sphere", "cylinder"):
        return float(max(2 * obj["radius"], obj.get("height", 0.0)))
    v = np.asarray(obj.get("vertices", [[0, 0, 0], [0.05, 0.05, 0.05]]), dtype=float)
    return float(np.linalg.norm(v.max(0) - v.min(0)))


def _object_label(obj: dict[str, Any], mass: float | None) -> str:
    s = obj.get("shape", "mesh")
    if s == "box":
        txt = "box " + " × ".join(f"{100 * x:.3g}" for x in obj["size"]) + " cm"
    elif s == "sphere":
        txt = f"sphere r = {100 * obj['radius']:.3g} cm"
    elif s == "cylinder":
        txt = f"cylinder r = {100 * obj['radius']:.3g} cm, h = {100 * obj['height']:.3g} cm"
    else:
        txt = f"mesh ({len(obj.get('faces', []))} faces)"
    return f"object: {txt}" + (f", {1e3 * mass:.4g} g" if mass else "")


def _nice(x: float) -> float:
    e = np.floor(np.log10(x))
    m = x / 10**e
    return float(min((1, 2, 5, 10), key=lambda c: abs(np.log(c / m))) * 10**e)


def _geom(geometry: dict[str, Any], anim: dict[str, Any], force_label: str) -> dict[str, Any]:
    obj = geometry["object"]
    Lc = _char_length(obj)
    k = len(anim["tips"][0])
    forces = [np.asarray(anim[key], dtype=float) for key in ("force", "force_model") if anim.get(key) is not None]
    fmag = np.concatenate([np.linalg.norm(f, axis=-1).ravel() for f in forces]) if forces else np.zeros(1)
    fmag = fmag[np.isfinite(fmag) & (fmag > 1e-9)]
    fref = float(np.percentile(fmag, 95)) if fmag.size else 1.0
    scale = _nice(0.8 * Lc / fref) if fref > 0 else 0.01  # m per N
    pts = [np.asarray(anim["links"], dtype=float).reshape(-1, 3), np.asarray(anim["tips"]).reshape(-1, 3)]
    for key in ("g_po", "g_d"):
        if anim.get(key) is not None:
            c = np.asarray(anim[key], dtype=float)[:, [3, 7, 11]]
            pts += [c - 0.6 * Lc, c + 0.6 * Lc]
    gpc = np.asarray(anim["g_pc"], dtype=float)
    for f in forces:
        ok = np.isfinite(f).all(-1)
        pts.append((gpc[..., [3, 7, 11]] - scale * np.where(ok[..., None], f, 0.0)).reshape(-1, 3))
    P = np.concatenate(pts)
    P = P[np.isfinite(P).all(1)]
    lo, hi = P.min(0), P.max(0)
    pad = 0.08 * float((hi - lo).max()) + 0.01
    tmag = np.abs(np.asarray(anim["torsion"], dtype=float)) if anim.get("torsion") is not None else np.zeros(0)
    tmag = tmag[np.isfinite(tmag) & (tmag > 1e-12)]
    tref = _nice(float(np.percentile(tmag, 95)) / 0.75) if tmag.size else 1.0  # a full turn, N·m
    planar = bool(geometry.get("planar", False))
    mu = [float(m) for m in geometry.get("mu", [1.0] * k)]
    return {
        "object": obj, "object_label": _object_label(obj, geometry.get("mass")), "object_color": "#9fb6cd",
        "tip_radius": geometry.get("tip_radius", [0.0] * k), "mu": mu,
        "mu_text": ("= " + f"{mu[0]:g}") if len(set(mu)) == 1 else "per contact",
        "finger_names": geometry.get("finger_names", [f"finger {i}" for i in range(k)]),
        "colors": [PALETTE[i % len(PALETTE)] for i in range(k)], "planar": planar, "force_scale": scale,
        "head_length": 0.12 * Lc, "cone_height": 0.45 * Lc, "frame_length": 0.3 * Lc,
        "torsion_ref": tref, "torsion_radius": 0.2 * Lc,
        "torsion_label": f"soft-finger torsion: arc about the normal, a full turn = {tref:.3g} N·m",
        "force_label": f"{force_label}, 1 N = {1e3 * scale:.3g} mm", "bounds": [(lo - pad).tolist(),
                                                                               (hi + pad).tolist()],
        "camera": [0.25, 0.15, 1.5] if planar else [0.8, -1.1, 0.38], "up": [0, 1, 0] if planar else [0, 0, 1],
        "view_title": "palm frame p (m); gravity " + " ".join(f"{x:g}" for x in geometry.get("gravity", [])),
        "note": "Friction cones open away from the object (half-angle atan μ); a contact force is drawn as an arrow "
                "ending at its contact point, inside its cone when the force is inside the friction cone. "
                "Drag to turn the view, scroll to zoom, click a legend entry to hide it.",
    }


# ------------------------------------------------------------------------------------------ the run report
def _frame_indices(t: np.ndarray, max_frames: int, frame_dt: float) -> np.ndarray:
    if t.size <= 1:
        return np.zeros(1, dtype=int)
    step = max(frame_dt, (t[-1] - t[0]) / max(max_frames - 1, 1))
    grid = np.arange(t[0], t[-1], step)
    idx = np.unique(np.clip(np.searchsorted(t, grid), 0, t.size - 1))
    return np.unique(np.append(idx, t.size - 1))


def _rows34(g: Any) -> np.ndarray:
    """Poses (..., 4, 4) as their top three rows flattened, (..., 12): [R | p] row-major, as the page reads them."""
    a = np.asarray(g, dtype=float)
    return a[..., :3, :].reshape(a.shape[:-2] + (12,))


def _r(a: Any, d: int) -> Any:
    return np.round(np.asarray(a, dtype=float), d).tolist()


def _anim(run: Run, idx: np.ndarray) -> tuple[dict[str, Any], str]:
    s, g = run.series, run.geometry
    for key in ("link_origins", "tips", "g_pc", "g_po"):
        if key not in s:
            raise InputError(f"run: the 3D view needs the series {key!r}, which {run.path or 'the run'} lacks")
    anim: dict[str, Any] = {"t": _r(s["t"][idx], 6), "links": _r(s["link_origins"][idx], 5),
                            "tips": _r(s["tips"][idx], 5), "g_po": _r(_rows34(s["g_po"][idx]), 5),
                            "g_pc": _r(_rows34(s["g_pc"][idx]), 5),
                            "g_d": _r(_rows34(s["g_d"][idx]), 5) if "g_d" in s else None}
    f, which = contact_force_parts(run)
    planar = bool(g.get("planar", False))
    label = "contact forces"
    if f is not None and "contact_models" in g:
        anim["force"] = _r(force_vectors(f[idx], s["g_pc"][idx], g["contact_models"], planar), 4)
        tors = _torsion_moments(f[idx], g["contact_models"], planar)
        if tors is not None:
            anim["torsion"] = _r(tors, 6)
        label = f"contact forces ({which})"
        if which == "MuJoCo" and "f_model" in s:
            anim["force_model"] = _r(force_vectors(s["f_model"][idx], s["g_pc"][idx], g["contact_models"], planar), 4)
    return anim, label


def _fmt(v: Any) -> Any:
    if isinstance(v, bool) or v is None:
        return str(v)
    if isinstance(v, int | float):
        return v if np.isfinite(v) else str(v)
    if isinstance(v, list):
        return ", ".join(f"{x:.4g}" if isinstance(x, float) else html.escape(str(x)) for x in v)
    if isinstance(v, dict):
        return html.escape(", ".join(f"{a}: {b}" for a, b in v.items()) or "none")
    return html.escape(str(v))


def _tables(run: Run) -> list[dict[str, Any]]:
    rows = [[html.escape(k), _fmt(v)] for k, v in run.summary.items()]
    out = [{"title": "Summary (SI units)", "rows": rows}]
    if run.events:
        ev = [[float(e["t"]), html.escape(e["kind"]), "–" if e.get("contact") is None else int(e["contact"]),
               html.escape(e.get("message", ""))] for e in run.events[:200]]
        more = f" (first 200 of {len(run.events)})" if len(run.events) > 200 else ""
        out.append({"title": "Events" + more, "header": ["t (s)", "kind", "contact", "message"], "rows": ev})
    return out


def _meta_html(run: Run) -> str:
    m = run.meta
    v = m.get("versions", {})
    bits = [f"plant <b>{html.escape(str(m.get('plant', '?')))}</b>"]
    for key, unit in (("duration", "s"), ("step", "s"), ("wall_time", "s")):
        if isinstance(m.get(key), int | float):
            bits.append(f"{key.replace('_', ' ')} {m[key]:.4g} {unit}")
    bits.append(f"{run.T} samples")
    if m.get("seed") is not None:
        bits.append(f"seed {html.escape(str(m['seed']))}")
    bits.append("complete" if m.get("complete", True) else "<span class=bad>incomplete run (interrupted)</span>")
    if v:
        bits.append("versions: " + html.escape(", ".join(f"{a} {b}" for a, b in v.items())))
    if run.path is not None:
        bits.append("run folder " + html.escape(str(run.path)))
    return " · ".join(bits)


def report_html(run: Run | str | os.PathLike[str], *, title: str | None = None, max_frames: int = 400,
                frame_dt: float = 0.01) -> str:
    """The report of a run (module docstring) as one HTML document.

    Parameters
    ----------
    run : Run or path
        A run folder (:func:`handdyn.report.read_run`) or its path.
    title : str, optional
        Default: the scene's name.
    max_frames, frame_dt : int, float
        The 3D animation's largest number of frames and smallest time between frames (s).
    """
    max_frames, frame_dt = as_int(max_frames, "max_frames", minimum=1), as_scalar(frame_dt, "frame_dt", positive=True)
    r = run if isinstance(run, Run) else read_run(as_path(run, "run"))
    name = title or str(r.scene.get("name") or r.meta.get("scene_name") or "handdyn run")
    t = np.asarray(r.series["t"], dtype=float)
    if t.size == 0:
        why = "; ".join(f"{e.get('kind')}: {e.get('message')}" for e in r.events[:3]) or "no event recorded"
        raise InputError(f"run: no samples to report (the run ended before its first tick: {why})")
    anim, label = _anim(r, _frame_indices(t, max_frames, frame_dt))
    fig, rows = plots_figure(r)
    data = {"geom": _geom(r.geometry, anim, label), "anim": anim, "tables": _tables(r), "meta_html": _meta_html(r)}
    plots = fig.to_json().replace("<", "\\u003c")
    text = _dumps(data)[:-1] + ',"plots":' + plots[:-1] + f',"rows":{rows}' + "}}"
    return _render(f"{name} — handdyn report", text)


def write_report(run_dir: str | os.PathLike[str], out: str | os.PathLike[str] | None = None, **options: Any) -> Path:
    """Write the report of a run folder (default ``RUN_DIR/report.html``) and return its path."""
    run_dir = as_path(run_dir, "run_dir")
    out = None if out is None else as_path(out, "out")
    html_text = report_html(run_dir, **options)
    path = Path(out) if out is not None else Path(run_dir) / "report.html"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(html_text, encoding="utf-8")
    return path


# ------------------------------------------------------------------------------------------ the static grasp
def grasp_html(geometry: dict[str, Any], frame: dict[str, Any], *, title: str = "grasp",
               f: ArrayLike | None = None, tables: list[dict[str, Any]] | None = None) -> str:
    """The static drawing of a grasp (``handdyn analyze SCENE --html``): the 3D view of one state, with tables.

    Parameters
    ----------
    geometry : dict
        As the run folder's ``geometry.json`` (:func:`handdyn.report.geometry_from_hand`).
    frame : dict
        ``link_origins`` (k, L, 3), ``tips`` (k, 3), ``g_pc`` (k, 4, 4), ``g_po`` (4, 4) (:func:`grasp_frame`).
    f : array-like (m,), optional
        Contact forces to draw (e.g. the smallest that hold the object), contact-frame components.
    tables : list of dict, optional
        ``{"title": str, "rows": [[name, value], ...], "header": [...]}`` shown under the view (HTML-escaped here).
    """
    f = _check_grasp_inputs(geometry, frame, f)
    g_pc = np.asarray(frame["g_pc"], dtype=float)[None]
    anim: dict[str, Any] = {"t": [0.0], "links": _r(np.asarray(frame["link_origins"])[None], 6),
                            "tips": _r(np.asarray(frame["tips"])[None], 6),
                            "g_po": _r(_rows34(np.asarray(frame["g_po"], dtype=float)[None]), 6),
                            "g_pc": _r(_rows34(g_pc), 6), "g_d": None}
    if f is not None:
        vec = force_vectors(np.asarray(f, dtype=float)[None], g_pc, geometry["contact_models"],
                            bool(geometry.get("planar", False)))
        anim["force"] = _r(vec, 6)
        tors = _torsion_moments(np.asarray(f, dtype=float)[None], geometry["contact_models"],
                               bool(geometry.get("planar", False)))
        if tors is not None:
            anim["torsion"] = _r(tors, 6)
    tabs = [{"title": html.escape(str(t["title"])), "header": [html.escape(str(h)) for h in t.get("header", [])]
             or None, "rows": [[c if isinstance(c, int | float) and not isinstance(c, bool) else html.escape(str(c))
                                for c in row] for row in t["rows"]]} for t in (tables or [])]
    data = {"geom": _geom(geometry, anim, "contact forces"), "anim": anim, "tables": tabs,
            "meta_html": html.escape(title), "plots": None}
    return _render(title, _dumps(data))


def _check_grasp_inputs(geometry: Any, frame: Any, f: Any) -> Any:
    """The checks of :func:`grasp_html`: geometry and frame are the dicts handdyn builds, f has one component per
    contact force coordinate."""
    if not isinstance(geometry, dict) or not isinstance(geometry.get("contact_models"), list):
        raise InputError(f"geometry: expected the dict of geometry_from_hand (with 'contact_models'), got "
                         f"{type(geometry).__name__}")
    keys = ("link_origins", "tips", "g_pc", "g_po")
    if not isinstance(frame, dict) or not all(k in frame for k in keys):
        raise InputError(f"frame: expected the dict of grasp_frame (with {', '.join(keys)}), got "
                         f"{type(frame).__name__}")
    as_se3(frame["g_pc"], "frame['g_pc']")
    check_pose(as_array(frame["g_po"], "frame['g_po']", (None, None), batch=False), "frame['g_po']",
               np.shape(frame["g_po"]) == (3, 3))
    if f is None:
        return None
    m = sum(contact_dimensions(geometry["contact_models"], bool(geometry.get("planar", False))))
    return as_array(f, "f", (m,), batch=False, finite=True)


def write_grasp_html(path: str | os.PathLike[str], geometry: dict[str, Any], frame: dict[str, Any],
                     **options: Any) -> Path:
    """Write :func:`grasp_html` to ``path`` and return it."""
    p = as_output_path(path, "path")
    text = grasp_html(geometry, frame, **options)
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise InputError(f"path: cannot write {str(p)!r} ({type(exc).__name__}: {exc.strerror or exc})") from None
    return p

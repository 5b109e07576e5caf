"""The report's time-series plots: one Plotly figure, one row per quantity, a shared time axis and a time cursor.

Rows (those whose series the run has): tracking (position error in mm, orientation error in degrees), contact
forces against their cone limits (‖f_t‖ solid, μ f_n dashed, per contact, in N: MuJoCo's forces where measured,
else the model's), cone margins, slip (mm), drift, energy (J), joint torques (N·m) and tendon tensions (N). Series
longer than :data:`MAX_PLOT_POINTS` samples are decimated by a constant stride (every sample up to that).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validation import as_int, check_instance
from ._runfolder import Run
from ._series import contact_dimensions

__all__ = ["MAX_PLOT_POINTS", "PALETTE", "contact_force_parts", "plots_figure"]

#: Series longer than this are decimated by a constant stride in the report's plots.
MAX_PLOT_POINTS = 5000
#: The colours of the contacts (one per contact, cycled) in the report's plots and 3D view.
PALETTE = ("#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22")
_DASH = ("solid", "dot", "dashdot", "longdash", "dash", "longdashdot")


def contact_force_parts(run: Run) -> tuple[np.ndarray | None, str]:
    """Forces to show: MuJoCo's where every component is measured, else the model's, (T, m), and which."""
    check_instance(run, Run, "run")
    s = run.series
    f_mj, f_mod = s.get("f_mujoco"), s.get("f_model")
    if f_mj is not None and np.isfinite(f_mj).any():
        f = np.array(f_mj, dtype=float)
        if f_mod is not None:
            bad = ~np.isfinite(f)
            f[bad] = np.asarray(f_mod, dtype=float)[bad]
        return f, "MuJoCo"
    if f_mod is not None:
        return np.asarray(f_mod, dtype=float), "model"
    return None, ""


def _tangent_normal(run: Run, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """‖f_t‖ and f_n per contact, (T, k) each."""
    g = run.geometry
    planar = bool(g.get("planar", False))
    dims = g.get("force_dims") or contact_dimensions(g["contact_models"], planar)
    offs = np.concatenate([[0], np.cumsum(dims)]).astype(int)
    T, k = f.shape[0], len(dims)
    ft, fn = np.zeros((T, k)), np.zeros((T, k))
    for i, (model, m) in enumerate(zip(g["contact_models"], dims)):
        seg = f[:, offs[i] : offs[i] + m]
        if model == "frictionless":
            fn[:, i] = seg[:, 0]
        elif planar:
            ft[:, i], fn[:, i] = np.abs(seg[:, 0]), seg[:, 1]
        else:
            ft[:, i], fn[:, i] = np.hypot(seg[:, 0], seg[:, 1]), seg[:, 2]
    return ft, fn


def _rows(run: Run) -> list[tuple[str, list[dict[str, Any]]]]:
    """(y-axis title, traces) of every row the run has data for."""
    s, g = run.series, run.geometry
    names = g.get("finger_names", [])
    mu = np.asarray(g.get("mu", []), dtype=float)
    color = lambda i: PALETTE[i % len(PALETTE)]  # noqa: E731
    name = lambda i: names[i] if i < len(names) else f"contact {i}"  # noqa: E731
    rows: list[tuple[str, list[dict[str, Any]]]] = []

    def per_contact(key: str, scale: float, title: str, group: str) -> None:
        if key in s:
            a = np.asarray(s[key], dtype=float) * scale
            rows.append((title, [dict(y=a[:, i], name=f"{name(i)}", color=color(i), group=group)
                                 for i in range(a.shape[1])]))

    if "pos_err" in s:
        rows.append(("position error (mm)", [dict(y=np.asarray(s["pos_err"]) * 1e3, name="‖p − p_d‖", color="#333")]))
    if "rot_err" in s:
        rows.append(("orientation error (°)", [dict(y=np.degrees(s["rot_err"]), name="angle of R_dᵀR", color="#333")]))
    f, which = contact_force_parts(run)
    if f is not None and "contact_models" in g:
        ft, fn = _tangent_normal(run, f)
        tr = []
        for i in range(ft.shape[1]):
            tr.append(dict(y=ft[:, i], name=f"{name(i)} ‖f_t‖ ({which})", color=color(i), group=f"c{i}"))
            if g["contact_models"][i] != "frictionless":
                tr.append(dict(y=mu[i] * fn[:, i], name=f"{name(i)} limit μ f_n", color=color(i), dash="dash",
                               group=f"c{i}"))
        rows.append(("contact force (N)", tr))
    per_contact("cone_margin", 1.0, "cone margin 1 − ‖f_t‖/(μ f_n)", "m")
    per_contact("slip", 1e3, "slip (mm)", "s")
    if "drift" in s:
        unit = run.meta.get("drift_units", "m")
        scale, label = (1e3, "mm") if unit == "m" else (1.0, unit)
        rows.append((f"drift ({label})", [dict(y=np.asarray(s["drift"]) * scale, name=run.meta.get(
            "drift_label", "grasp residual"), color="#333")]))
    if "energy" in s:
        rows.append(("energy (J)", [dict(y=np.asarray(s["energy"]), name="mechanical energy", color="#333")]))
    if "tau" in s:
        rows.append(("joint torque (N·m)", _joint_traces(run, np.asarray(s["tau"], dtype=float), "τ")))
    per_contact("tensions", 1.0, "tendon tension (N)", "p")
    return rows


def _joint_traces(run: Run, tau: np.ndarray, sym: str) -> list[dict[str, Any]]:
    dims = run.geometry.get("finger_joints")
    if not dims:
        k = len(run.geometry.get("finger_names", [])) or 1
        dims = [tau.shape[1] // k] * k if tau.shape[1] % k == 0 else [tau.shape[1]]
    out, j = [], 0
    for i, n in enumerate(dims):
        for a in range(n):
            out.append(dict(y=tau[:, j], name=f"{sym}{j} (finger {i}, joint {a})", color=PALETTE[i % len(PALETTE)],
                            dash=_DASH[a % len(_DASH)], group=f"tau{i}"))
            j += 1
    return out


def plots_figure(run: Run, *, max_points: int = MAX_PLOT_POINTS) -> tuple[Any, int]:
    """The plots as a ``plotly.graph_objects.Figure`` (rows with matched time axes; the events as dotted lines) and
    the number of rows."""
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    check_instance(run, Run, "run")
    max_points = as_int(max_points, "max_points", minimum=2)

    t = np.asarray(run.series["t"], dtype=float)
    stride = max(1, int(np.ceil(t.size / max_points)))
    rows = _rows(run)
    n = max(len(rows), 1)
    fig = make_subplots(rows=n, cols=1, shared_xaxes=True, vertical_spacing=min(0.03, 0.25 / n),
                        subplot_titles=[r[0] for r in rows])
    for r, (_title, traces) in enumerate(rows, start=1):
        for tr in traces:
            y = np.asarray(tr["y"], dtype=float)[::stride]
            fig.add_trace(go.Scatter(x=t[::stride], y=np.where(np.isfinite(y), y, np.nan), mode="lines",
                                     name=tr["name"], legendgroup=tr.get("group", tr["name"]),
                                     line=dict(color=tr["color"], width=1.6, dash=tr.get("dash", "solid")),
                                     showlegend=True, legend=f"legend{r}" if r > 1 else "legend",
                                     hovertemplate="%{y:.4g}<extra>" + tr["name"] + "</extra>"), row=r, col=1)
    height = 175 * n + 60
    fig.update_layout(height=height, margin=dict(l=60, r=10, t=30, b=40), template="plotly_white",
                      hovermode="x unified", font=dict(size=11))
    for r in range(1, n + 1):  # one legend per row, at the row's right-hand side
        dom = fig.get_subplot(r, 1).yaxis.domain
        fig.update_layout({f"legend{r if r > 1 else ''}": dict(y=dom[1], yanchor="top", x=1.0, xanchor="left",
                                                               font=dict(size=10), tracegroupgap=0)})
    fig.update_xaxes(title_text="time t (s)", row=n, col=1)
    fig.update_annotations(font_size=12, x=0.0, xanchor="left")
    shapes: list[dict[str, Any]] = []  # events as dotted lines; the page draws the time cursor over every row
    for ev in run.events[:60]:
        shapes += [dict(type="line", xref=f"x{r if r > 1 else ''}", yref=f"y{r if r > 1 else ''} domain",
                        x0=ev["t"], x1=ev["t"], y0=0, y1=1, line=dict(color="#888", width=1, dash="dot"))
                   for r in range(1, n + 1)]
    fig.update_layout(shapes=shapes)
    return fig, n

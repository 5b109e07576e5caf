"""``handdyn analyze``: what MLS chapters 5 and 6 compute about a scene, as a dict (the ``--json`` output) and as a
readable summary. Every number is a library call; infeasible or degenerate cases become findings with reasons."""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import grasp as hg
from .. import hand as hh
from .. import tendons as ht
from .._validation import check_instance
from ..chains import ChainSet, gravity_forces
from ..constrained import constrained_accelerations, multipliers
from ..errors import HanddynError, InputError
from ._scene import Scene

__all__ = ["analyze", "format_analysis", "has_problems"]

PROBLEMS = ("not_force_closure", "infeasible", "degenerate", "not_manipulable", "tendons_not_force_closure")


def _num(x: Any) -> Any:
    """JSON-ready: arrays to lists, NumPy scalars to Python numbers, non-finite floats to None."""
    if isinstance(x, dict):
        return {k: _num(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_num(v) for v in x]
    if isinstance(x, np.ndarray):
        return _num(x.tolist())
    if isinstance(x, np.bool_ | bool):
        return bool(x)
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, float | np.floating):
        return float(x) if np.isfinite(x) else None
    return x


def _finding(out: dict[str, Any], kind: str, message: str) -> None:
    out["findings"].append({"kind": kind, "message": " ".join(str(message).split())})


def _grasp_part(scene: Scene, out: dict[str, Any]) -> dict[str, Any]:
    cs = scene.contacts
    G = hg.grasp_map(cs)
    d = G.shape[0]
    res: dict[str, Any] = {
        "contacts": [{"name": c.name, "model": c.model, "mu": c.mu, "gamma": c.gamma,
                      "position": (c.g_oc[:2, 2] if scene.planar else c.g_oc[:3, 3]),
                      "normal": (c.g_oc[:2, 1] if scene.planar else c.g_oc[:3, 2])} for c in cs],
        "G": {"shape": list(G.shape), "rank": int(np.linalg.matrix_rank(G)), "surjective": None},
        "internal_forces_dim": int(hg.internal_force_basis(G).shape[1]),
    }
    res["G"]["surjective"] = res["G"]["rank"] == d
    fc = hg.force_closure(cs)
    res["force_closure"] = {"is_force_closure": fc.is_force_closure, "quality": fc.quality, "margin": fc.margin,
                            "margins": fc.margins, "internal_force": fc.internal_force, "reason": fc.reason}
    if not fc.is_force_closure:
        _finding(out, "not_force_closure", fc.reason)
    try:
        res["ferrari_canny"] = hg.ferrari_canny(cs)
    except HanddynError as exc:
        res["ferrari_canny"] = None
        _finding(out, "degenerate", f"Ferrari-Canny: {exc}")
    W = scene.gravity_wrench()
    res["gravity_wrench"] = W
    try:
        f = hg.optimal_contact_forces(cs, -W)
        res["min_contact_forces"] = {"f": f, "cone_margins": hg.cone_margins(cs, f),
                                     "residual": float(np.abs(G @ f + W).max())}
    except HanddynError as exc:
        res["min_contact_forces"] = None
        _finding(out, "infeasible", f"no contact forces hold the object against gravity: {exc}")
    return res


def _hand_part(scene: Scene, out: dict[str, Any]) -> dict[str, Any]:
    hand, th, g = scene.hand, scene.theta0, scene.g_po0
    assert hand is not None
    J = hh.hand_jacobian(hand, th, g)
    sv = np.linalg.svd(J, compute_uv=False)
    props = hg.grasp_properties(hand.G, J)
    res: dict[str, Any] = {
        "theta": th, "g_po": g,
        "J_h": {"shape": list(J.shape), "rank": props.rank_J_h,
                "condition": float(sv[0] / sv[-1]) if sv[-1] > 0 else None, "singular_values": sv},
        "K_h_dim": int(hh.hand_null_space(hand, th, g).shape[1]),
        "H_dim": int(hh.allowable_motions(hand, th, g).shape[1]),
        "redundant": props.redundant, "manipulable": props.manipulable,
        "controllable_internal_forces_dim": int(hg.controllable_internal_forces(hand.G, J).shape[1]),
        "structural_forces_dim": int(props.structural_forces.shape[1]),
    }
    if not props.manipulable:
        _finding(out, "not_manipulable", f"R(G^T) is not in R(J_h): {props.unreachable_motions.shape[1]} object "
                                         f"motion direction(s) no finger motion produces (H has dimension "
                                         f"{res['H_dim']} of {hand.dim})")
    try:
        M_t, _, N_t = hh.object_dynamics(hand, th, g, np.zeros(hand.dim))
        res["M_tilde_eigenvalues"] = np.linalg.eigvalsh(0.5 * (M_t + M_t.T))
        res["N_tilde"] = N_t
    except HanddynError as exc:
        res["M_tilde_eigenvalues"] = None
        _finding(out, "degenerate", f"object-space dynamics: {exc}")
    return res


def _tendon_part(scene: Scene, out: dict[str, Any]) -> dict[str, Any]:
    net, th = scene.network, scene.theta0
    assert net is not None
    t = scene.spec.tendons
    assert t is not None
    v = ht.tendon_force_closure(net, th)
    res: dict[str, Any] = {"n_tendons": net.n_tendons, "P": ht.coupling_matrix(net, th),
                           "force_closure": v.is_force_closure, "configuration": v.configuration,
                           "reason": v.reason, "internal_tension": v.internal_tension}
    if not v.is_force_closure:
        _finding(out, "tendons_not_force_closure", v.reason)
    tau = gravity_forces(ChainSet(scene.fingers, gravity=scene.gravity), th)
    res["gravity_torque"] = tau
    try:
        res["tensions"] = ht.tendon_tensions(net, th, tau, t.f_min, f_max=t.f_max)
    except HanddynError as exc:
        res["tensions"] = None
        _finding(out, "infeasible", f"no tensions >= {t.f_min} N hold the posture: {exc}")
    return res


def _system_part(scene: Scene, out: dict[str, Any]) -> dict[str, Any]:
    sys_, q, dq = scene.system, scene.q0, scene.dq0
    A = np.asarray(sys_.constraint(q))
    res: dict[str, Any] = {"n": sys_.n, "k": sys_.k, "constraint_rank": int(np.linalg.matrix_rank(A)),
                           "holonomic_constraints": sys_.holonomic is not None, "q0": q, "dq0": dq}
    try:
        res["multipliers"] = multipliers(sys_, q, dq)
        res["accelerations"] = constrained_accelerations(sys_, q, dq)
    except HanddynError as exc:
        _finding(out, "degenerate", f"constrained dynamics at q0: {exc}")
    if sys_.energy is not None:
        res["energy"] = float(sys_.energy(q, dq))
    return res


def analyze(scene: Scene) -> dict[str, Any]:
    """The scene's analysis, JSON-ready (SI units): grasp map, force closure and quality, Ferrari–Canny ε, the
    minimum contact forces against gravity; J_h, its null spaces K_h and H, manipulability, M̃'s eigenvalues;
    tendon-network verdicts and the posture's tensions; a constrained system's multipliers. ``findings`` lists
    what is infeasible or degenerate, with the reason."""
    check_instance(scene, Scene, "scene")
    out: dict[str, Any] = {"scene": {"name": scene.name, "file": scene.file, "kind": scene.kind,
                                     "planar": scene.planar, "description": scene.description},
                           "units": "SI (m, kg, s, N, rad)", "findings": []}
    if scene.kind in ("grasp", "contacts"):
        out["grasp"] = _grasp_part(scene, out)
    if scene.kind == "grasp":
        out["hand"] = _hand_part(scene, out)
    if scene.network is not None:
        out["tendons"] = _tendon_part(scene, out)
    if scene.kind == "system":
        out["system"] = _system_part(scene, out)
    return _num(out)


def _check_result(result: Any) -> None:
    if not isinstance(result, dict) or not isinstance(result.get("scene"), dict):
        raise InputError(f"result: expected the dict that analyze() returns, got {type(result).__name__}")


def has_problems(result: dict[str, Any]) -> bool:
    """Whether an analysis found something infeasible or degenerate (``handdyn analyze`` then exits with 4)."""
    _check_result(result)
    return any(f["kind"] in PROBLEMS for f in result.get("findings", []))


def _fmt(v: Any, nd: int = 4) -> str:
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return "0" if abs(v) < 1e-12 else f"{v:.{nd}g}"
    if isinstance(v, list):
        return "[" + ", ".join(_fmt(x, nd) for x in v) + "]"
    return str(v)


def _table(rows: list[tuple[str, Any, str]]) -> list[str]:
    w = max(len(r[0]) for r in rows)
    return [f"  {a:<{w}}  {_fmt(b)}{(' ' + u) if u else ''}" for a, b, u in rows]


def format_analysis(result: dict[str, Any]) -> str:
    """The readable summary of :func:`analyze`'s dict: tables with units, verdicts in words."""
    _check_result(result)
    s = result["scene"]
    lines = [f"{s['name']} ({s['kind']}{', planar' if s['planar'] else ''}): {s['description']}", ""]
    if "grasp" in result:
        g = result["grasp"]
        fc = g["force_closure"]
        lines.append("Grasp (MLS ch. 5)")
        lines += _table([("contacts", ", ".join(f"{c['name']} ({c['model']}, mu {_fmt(c['mu'])})"
                                                  for c in g["contacts"]), ""),
                         ("grasp map G", f"{g['G']['shape'][0]}x{g['G']['shape'][1]}, rank {g['G']['rank']}", ""),
                         ("force closure", fc["is_force_closure"], f"(quality {_fmt(fc['quality'])})"),
                         ("Ferrari-Canny epsilon", g["ferrari_canny"], "(L1, unit wrenches)"),
                         ("internal forces N(G)", g["internal_forces_dim"], "dimensions")])
        lines.append(f"  verdict: {fc['reason']}")
        mf = g["min_contact_forces"]
        if mf is not None:
            lines.append(f"  minimum-norm contact forces holding the object against gravity (N): {_fmt(mf['f'], 3)}")
        lines.append("")
    if "hand" in result:
        h = result["hand"]
        lines.append("Hand (MLS 6.2-6.3)")
        lines += _table([("J_h", f"{h['J_h']['shape'][0]}x{h['J_h']['shape'][1]}, rank {h['J_h']['rank']}, "
                                 f"condition {_fmt(h['J_h']['condition'])}", ""),
                         ("redundant", h["redundant"], f"(K_h = N(J_h): {h['K_h_dim']} dimensions)"),
                         ("manipulable", h["manipulable"], f"(H: {h['H_dim']} allowable object motions)"),
                         ("controllable internal forces", h["controllable_internal_forces_dim"], "dimensions"),
                         ("eigenvalues of M~", h["M_tilde_eigenvalues"], "(kg, kg m^2)")])
        lines.append("")
    if "tendons" in result:
        t = result["tendons"]
        lines.append("Tendons (MLS 6.4)")
        lines += _table([("network", f"{t['n_tendons']} tendons, {t['configuration']}", ""),
                         ("tensions holding the posture", t["tensions"], "N")])
        lines.append(f"  verdict: {t['reason']}")
        lines.append("")
    if "system" in result:
        y = result["system"]
        lines.append("Constrained system (MLS 6.1)")
        lines += _table([("coordinates n, constraints k", f"{y['n']}, {y['k']} (rank {y['constraint_rank']})", ""),
                         ("multipliers at q0", y.get("multipliers"), ""),
                         ("accelerations at q0", y.get("accelerations"), ""), ("energy", y.get("energy"), "J")])
        lines.append("")
    fs = result["findings"]
    lines.append("Findings: none" if not fs else "Findings:")
    lines += [f"  - {f['kind']}: {f['message']}" for f in fs]
    return "\n".join(lines)

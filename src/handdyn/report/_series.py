r"""From a model and a logged run to the run folder's series and geometry.

:func:`finger_points` gives the points the 3D view draws for each finger: its base, each joint and its tool
point. A revolute joint's point is the point :math:`q_i` on its axis nearest the previous point (the first: nearest
the first link frame's origin), moved with its link, :math:`g_{sl_i}(\theta)g_{sl_i}(0)^{-1}q_i` (MLS (4.14)); a
prismatic joint's is its link frame's origin. The base is the first joint's point (fixed: it is on the first axis).
Fingers with fewer joints repeat their tool point, so that every finger has L = (most joints) + 2 points.

:func:`series_from_grasp_run` turns a :class:`handdyn.mujoco.GraspRun` (MuJoCo with real contacts) into the
standard series of :data:`handdyn.report.SERIES_KEYS`: the contact frames :math:`g_{pc} = g_{po}g_{oc}` with
:math:`g_{oc}` re-estimated from the logged state by the fingertip geometry, the contact forces of the model (the
controller's prediction) and of MuJoCo, the drift as the largest fingertip–object gap (the position-level grasp
residual: 0 for rigid contacts, MuJoCo's soft contacts let the tips sink in) and the mechanical energy of fingers
and object, :math:`\sum_i(\tfrac12\dot\theta_i^TM_i\dot\theta_i + V_i(\theta_i)) + \tfrac12V^TM_oV - m\,g\cdot p_{po}`.
"""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._validation import as_array, as_output_path, as_se3, check_instance
from ..chains import ChainSet, forward_kinematics, kinetic_energy, kinetic_energy_chain, link_poses, potential_energy
from ..errors import InputError
from ..hand import HandObjectSystem
from ..lie import lift_se2, lift_se2_twist
from ..mujoco import BoxFingertips, GraspRun, SphereFingertips
from ._runfolder import write_run

__all__ = [
    "contact_dimensions",
    "events_from_grasp_run",
    "finger_points",
    "geometry_from_hand",
    "hand_energy",
    "save_grasp_run",
    "series_from_grasp_run",
]

_DIMS = {False: {"frictionless": 1, "point": 3, "soft": 4, "rigid": 6},
         True: {"frictionless": 1, "point": 2, "soft": 3, "rigid": 3}}


def contact_dimensions(models: list[str], planar: bool = False) -> list[int]:
    """Force components m_i of each contact model (spatial: 1, 3, 4, 6; planar: 1, 2, 3, 3)."""
    if isinstance(models, str) or not isinstance(models, (list, tuple)):
        raise InputError(f"models: expected a list of contact model names, got {type(models).__name__}")
    try:
        return [_DIMS[bool(planar)][m] for m in models]
    except (KeyError, TypeError) as exc:
        raise InputError(f"models: expected names in {sorted(_DIMS[False])}, got {models}") from exc


def _axis_points(chain: Any) -> np.ndarray:
    """(n, 3) points q_i on the joint axes at θ = 0 (prismatic: the link frame's origin)."""
    tw, frames = chain.twists, chain.link_frames
    q = np.zeros((chain.n, 3))
    prev = frames[0, :3, 3]
    for i in range(chain.n):
        v, w = tw[i, :3], tw[i, 3:]
        nw = float(np.linalg.norm(w))
        if nw < 1e-12:
            q[i] = frames[i, :3, 3]
        else:
            u = w / nw
            a = np.cross(w, v) / nw**2  # a point on the axis: v = −ω × a (+ pitch ω)
            q[i] = a + u * float(u @ (prev - a))
        prev = q[i]
    return q


def finger_points(fingers: ChainSet, theta: ArrayLike) -> np.ndarray:
    """Base, joint and tool points of every finger in the palm frame (module docstring), shape (..., k, L, 3).

    Parameters
    ----------
    fingers : ChainSet
    theta : array-like, shape (..., N)
    """
    check_instance(fingers, ChainSet, "fingers")
    th = as_array(theta, "theta", (fingers.n,), finite=True)
    parts = [np.ascontiguousarray(th[..., s]) for s in fingers.slices()]  # contiguous: the kernels' cached types
    L = max(c.n for c in fingers.chains) + 2
    out = np.empty(th.shape[:-1] + (fingers.k, L, 3))
    for i, (c, t) in enumerate(zip(fingers.chains, parts)):
        g = link_poses(c, t)  # (..., n, 4, 4)
        rel = g @ np.linalg.inv(c.link_frames)  # g_sl(θ) g_sl(0)^{-1}
        q = _axis_points(c)
        pts = np.einsum("...nij,nj->...ni", rel[..., :3, :3], q) + rel[..., :3, 3]
        tip = forward_kinematics(c, t)[..., :3, 3]
        out[..., i, 0, :] = pts[..., 0, :]
        out[..., i, 1 : c.n + 1, :] = pts
        out[..., i, c.n + 1 :, :] = tip[..., None, :]
    return out


def hand_energy(hand: HandObjectSystem, theta: ArrayLike, dtheta: ArrayLike, g_po: ArrayLike,
                Vb_po: ArrayLike) -> np.ndarray:
    """Mechanical energy of the fingers and the object (module docstring), J, shape (...,); spatial poses."""
    check_instance(hand, HandObjectSystem, "hand")
    th, dth = as_array(theta, "theta", (hand.n,), finite=True), as_array(dtheta, "dtheta", (hand.n,), finite=True)
    g, V = as_se3(g_po, "g_po"), as_array(Vb_po, "Vb_po", (6,), finite=True)
    E = kinetic_energy(hand.body, V) - hand.body.mass * np.einsum("...i,i->...", g[..., :3, 3], hand.gravity)
    for c, s in zip(hand.fingers.chains, hand.fingers.slices()):
        c = c.with_gravity(hand.gravity)
        t, dt = np.ascontiguousarray(th[..., s]), np.ascontiguousarray(dth[..., s])
        E = E + kinetic_energy_chain(c, t, dt) + potential_energy(c, t)
    return np.asarray(E, dtype=float)


def _object_geometry(tips: Any) -> dict[str, Any]:
    if isinstance(tips, BoxFingertips):
        h = np.asarray(tips.half_extents, dtype=float)
        size = (2 * h).tolist() if h.size == 3 else [2 * h[0], 2 * h[1], 0.02]
        return {"shape": "box", "size": size}
    if isinstance(tips, SphereFingertips):
        return {"shape": "sphere", "radius": float(tips.radius)}
    raise InputError(f"tips: expected BoxFingertips or SphereFingertips, got {type(tips).__name__}")


def geometry_from_hand(hand: HandObjectSystem, object_geometry: dict[str, Any], tip_radius: ArrayLike,
                       finger_names: list[str] | None = None) -> dict[str, Any]:
    """The run folder's ``geometry.json`` for a hand–object system.

    Parameters
    ----------
    hand : HandObjectSystem
    object_geometry : dict
        ``{"shape": "box", "size": [a, b, c]}``, ``{"shape": "sphere", "radius": r}``,
        ``{"shape": "cylinder", "radius": r, "height": h}`` (axis z of the object frame) or
        ``{"shape": "mesh", "vertices": [[x, y, z], ...], "faces": [[i, j, k], ...]}``, in the object frame.
    tip_radius : float or array-like (k,)
        Fingertip sphere radii (m); 0 draws a point.
    finger_names : list of str, optional
        Default: the contacts' names.
    """
    check_instance(hand, HandObjectSystem, "hand")
    if not isinstance(object_geometry, dict) or not isinstance(object_geometry.get("shape"), str):
        raise InputError(f"object_geometry: expected a dict with a 'shape' name, got {object_geometry!r}"[:200])
    k = hand.k
    r_in = as_array(tip_radius, "tip_radius", finite=True)
    if r_in.shape not in ((), (k,)) or (r_in < 0).any():
        raise InputError(f"tip_radius: expected a radius >= 0 (m) or {k} of them, got {r_in.tolist()}")
    r = np.broadcast_to(r_in, (k,))
    models = [c.model for c in hand.contacts]
    names = finger_names or [c.name or f"finger {i}" for i, c in enumerate(hand.contacts)]
    return {"object": dict(object_geometry), "tip_radius": r.tolist(), "mu": [float(c.mu) for c in hand.contacts],
            "gamma": [float(getattr(c, "gamma", 0.0)) for c in hand.contacts], "contact_models": models,
            "force_dims": contact_dimensions(models, hand.planar), "planar": bool(hand.planar),
            "finger_names": [str(n) for n in names], "mass": float(hand.body.mass),
            "gravity": np.asarray(hand.gravity, dtype=float).tolist(), "units": "SI (m, kg, s, N)"}


_KINDS = {"lost contact": "contact_lost", "controller error": "failed"}


def _check_grasp_run(run: Any, hand: Any, tips: Any) -> None:
    check_instance(run, GraspRun, "run")
    check_instance(hand, HandObjectSystem, "hand")
    check_instance(tips, (SphereFingertips, BoxFingertips), "tips")


def events_from_grasp_run(run: GraspRun) -> list[dict[str, Any]]:
    """The run folder's events of a :class:`~handdyn.mujoco.GraspRun` (its kinds in the folder's spelling)."""
    check_instance(run, GraspRun, "run")
    out = []
    for ev in run.events:
        m = re.search(r"finger (\d+)", ev.message)
        out.append({"t": float(ev.time), "kind": _KINDS.get(ev.kind, ev.kind.replace(" ", "_")),
                    "contact": int(m.group(1)) if m else None, "message": ev.message})
    return out


def series_from_grasp_run(run: GraspRun, hand: HandObjectSystem, tips: Any) -> dict[str, np.ndarray]:
    """The standard series (module docstring) of a closed-loop MuJoCo run; planar poses and twists lifted to 3D.

    Parameters
    ----------
    run : GraspRun
        With the logged joint states (``run.theta``, ``run.dtheta``, ``run.Vb_po``).
    hand : HandObjectSystem
        The controller's hand (its fingers and object).
    tips : BoxFingertips or SphereFingertips
        The fingertip geometry that re-estimates the contact frames.
    """
    _check_grasp_run(run, hand, tips)
    T = run.t.size
    if run.theta.shape != (T, hand.n):
        raise InputError(f"run: expected logged joint angles of shape ({T}, {hand.n}), got {run.theta.shape}")
    planar = hand.planar
    g_po = lift_se2(run.g_po) if planar else np.asarray(run.g_po)
    g_d = lift_se2(run.g_d) if planar else np.asarray(run.g_d)
    V = lift_se2_twist(run.Vb_po) if planar else np.asarray(run.Vb_po)
    g_pc = np.empty((T, hand.k, 4, 4))
    for j in range(T):
        g_oc, _, _ = tips.frames(hand.fingers, run.theta[j], run.g_po[j])
        if planar:
            g_oc = lift_se2(g_oc)
        g_pc[j] = g_po[j] @ g_oc
    off = np.asarray(tips.tip_offsets, dtype=float)
    g_pt = forward_kinematics(hand.fingers, run.theta).reshape(T, hand.k, 4, 4)
    centres = np.einsum("tkij,kj->tki", g_pt[..., :3, :3], off) + g_pt[..., :3, 3]
    gap = np.asarray(run.gap, dtype=float)
    return {
        "t": np.asarray(run.t, dtype=float), "theta": run.theta, "dtheta": run.dtheta, "tau": run.tau,
        "g_po": g_po, "Vb_po": V, "g_d": g_d, "pos_err": run.position_error, "rot_err": run.orientation_error,
        "f_model": run.f_predicted, "f_mujoco": run.f_mujoco, "cone_margin": run.margin_mujoco,
        "cone_margin_model": run.margin_predicted, "slip": run.slip, "drift": np.max(np.abs(gap), axis=1),
        "gap": gap, "active": np.asarray(run.active, dtype=bool),
        "energy": hand_energy(hand, run.theta, run.dtheta, g_po, V), "g_pc": g_pc,
        "link_origins": finger_points(hand.fingers, run.theta), "tips": centres,
    }


def save_grasp_run(out_dir: str | os.PathLike[str], run: GraspRun, hand: HandObjectSystem, tips: Any, *,
                   scene: dict[str, Any] | None = None, meta: dict[str, Any] | None = None) -> Path:
    """Write a :class:`~handdyn.mujoco.GraspRun` as a run folder (:func:`handdyn.report.write_run`).

    Parameters
    ----------
    out_dir : path
    run : GraspRun
    hand : HandObjectSystem
        The controller's hand.
    tips : BoxFingertips or SphereFingertips
        The scene's fingertip geometry (gives the object's shape and the tip radii too).
    scene : dict, optional
        The scene as run (default: its name).
    meta : dict, optional
        Extra keys for ``meta.json`` (plant ``"mujoco"``, the step, the duration and the wall time are filled in).
    """
    out_dir = as_output_path(out_dir, "out_dir", directory=True)
    _check_grasp_run(run, hand, tips)
    series = series_from_grasp_run(run, hand, tips)
    t = series["t"]
    step = float(np.round(np.median(np.diff(t)), 12)) if t.size > 1 else 0.0
    m = {"plant": "mujoco", "step": step, "duration": float(t[-1] - t[0] + step), "wall_time": float(run.seconds),
         "seed": None, "complete": True, "scene_name": run.scene, **(meta or {})}
    summary = run.summary()
    names = [f"finger {i} on {lab}" for i, lab in enumerate(tips.labels)] if isinstance(tips, BoxFingertips) else None
    geometry = geometry_from_hand(hand, _object_geometry(tips), tips.radii, names)
    geometry["finger_joints"] = [c.n for c in hand.fingers.chains]
    return write_run(out_dir, scene=scene or {"name": run.scene}, meta=m, series=series,
                     events=events_from_grasp_run(run), summary=summary, geometry=geometry)

r"""Validation of synthesized grasps on MuJoCo (issue 14): each grasp is placed in MuJoCo with frictional contacts
between the fingertip spheres and the object (the bridge of :mod:`handdyn.mujoco`), the fingers squeeze, and
gravity pulls along ±x, ±y, ±z of the palm frame in turn.

Protocol, per grasp: the plant of :func:`handdyn.mujoco.mjcf_hand` (fingertip spheres, the object's own geometry:
box and sphere as the bridge writes them, cylinder, capsule and convex meshes by replacing the object geom of its
MJCF), no gravity, the fingers held by joint torques

.. math:: \tau = \textstyle\sum_i J_{c_i}^T(\theta)\,R_{pc_i} f_{c_i} + K_p(\theta_0 - \theta) - K_d\dot\theta
   + b(\theta, \dot\theta)

(the strictly internal force f of :func:`handdyn.force_closure`, mean normal force ``squeeze`` newtons or more,
so that its cone margins hold twice the object's weight (``reserve``), mapped
by the transposed positional Jacobian of each contact point; a soft posture PD about the grasp posture θ₀;
MuJoCo's bias forces b = Cθ̇ + N compensated so that the fingers' own weight plays no part).

After ``settle`` seconds the state is saved; then for each of the six directions the state is restored and
gravity of 9.81 m/s² along that direction acts for ``duration`` seconds (each direction from the same settled
grasp, so that a failure names its direction). The grasp succeeds when, in every direction, the object moves less
than ``max_translation`` (2 cm) and turns less than ``max_rotation`` (15°) from the settled pose. A failure is
reported as ``"penetration"`` (a fingertip sunk deeper than 2 mm into the object when placed), ``"unstable"``
(MuJoCo diverged), ``"lost contact"`` (a fingertip no longer touches the object at the end of the failing
direction) or ``"slip"`` (the object moved with every fingertip on it).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._validation import FloatArray
from ..chains import spatial_jacobian
from ..errors import InputError
from ..grasp import Contact, force_closure
from ..mujoco import MujocoPlant, mjcf_hand, mujoco_plant
from ._graspset import GraspSet
from ._hands import SynthesisHand

__all__ = ["DIRECTIONS", "ValidationResult", "validate_grasps"]

_BADQACC = 5  # int(mujoco.mjtWarning.mjWARN_BADQACC), checked in the tests

#: The six directions of gravity :func:`validate_grasps` applies in turn, in this order.
DIRECTIONS = ("+x", "-x", "+y", "-y", "+z", "-z")


@dataclass(frozen=True)
class ValidationResult:
    """Outcome of :func:`validate_grasps` for n grasps.

    Attributes
    ----------
    success : ndarray (n,) bool
    reason : list of str
        ``""`` for a success, else ``"penetration"``, ``"lost contact"`` or ``"slip"`` with the direction.
    translation, rotation : ndarray (n, 6)
        Largest displacement (m) and rotation (rad) from the settled pose under gravity along each direction.
    """

    success: np.ndarray
    reason: list[str]
    translation: FloatArray
    rotation: FloatArray

    @property
    def success_rate(self) -> float:
        return float(np.mean(self.success)) if self.success.size else float("nan")

    def failures(self) -> dict[str, int]:
        """How many grasps failed for each reason."""
        out: dict[str, int] = {}
        for r in self.reason:
            if r:
                key = r.split(" (")[0]
                out[key] = out.get(key, 0) + 1
        return out


def _object_xml(xml: str, geometry: dict[str, Any]) -> str:
    """The MJCF with the object's geom replaced by the shape of ``geometry`` (cylinder, capsule, mesh)."""
    kind = geometry.get("shape")
    if kind in ("box", "sphere"):
        return xml
    root = ET.fromstring(xml)
    geom = next((g for g in root.iter("geom") if g.get("name") == "object_geom"), None)
    if geom is None:  # pragma: no cover - mjcf_hand always writes it
        raise InputError("the MJCF has no object geom")
    if kind in ("cylinder", "capsule"):
        geom.set("type", kind)
        geom.set("size", f"{float(geometry['radius'])!r} {0.5 * float(geometry['height'])!r}")
    elif kind == "mesh":
        asset = root.find("asset")
        if asset is None:
            asset = ET.Element("asset")
            root.insert(2, asset)
        v = " ".join(repr(float(x)) for x in np.ravel(geometry["vertices"]))
        f = " ".join(str(int(x)) for x in np.ravel(geometry["faces"]))
        ET.SubElement(asset, "mesh", name="object_mesh", vertex=v, face=f)
        geom.set("type", "mesh")
        geom.set("mesh", "object_mesh")
        del geom.attrib["size"]
    else:
        raise InputError(f"shape: MuJoCo validation takes box, sphere, cylinder, capsule and mesh, got {kind!r}")
    return ET.tostring(root, encoding="unicode")


def _plant(hand: SynthesisHand, geometry: dict[str, Any], body: Any, g_po: FloatArray, theta: FloatArray,
           mu: float, options: dict[str, Any]) -> MujocoPlant:
    kind = geometry.get("shape")
    if kind == "sphere":
        shape_args: dict[str, Any] = {"object_shape": "sphere", "object_size": float(geometry["radius"])}
    else:
        shape_args = {"object_shape": "box", "object_size": geometry.get("size", [0.05, 0.05, 0.05])}
    opts = {"damping": 0.05, "armature": 1e-3, **options}  # implicit joint damping, motor inertia: stable at 1 ms
    args = dict(body=body, g_po=g_po, tip_radius=hand.tip_radius, friction=(mu, 0.005, 0.0001),
                gravity=np.zeros(3), link_radius=None, **shape_args, **opts)
    if kind in ("box", "sphere"):
        return mujoco_plant(hand.fingers, theta=theta, **args)
    import mujoco

    xml = _object_xml(mjcf_hand(hand.fingers, **args), geometry)
    model = mujoco.MjModel.from_xml_string(xml)
    plant = MujocoPlant(model, mujoco.MjData(model), xml, hand.fingers, np.eye(4), body, None,
                        tuple(f"f{i}_" for i in range(hand.k)))
    plant.set_state(theta, g_po=g_po)
    return plant


def _squeeze_torques(hand: SynthesisHand, gs: GraspSet, b: int, squeeze: float, weight: float = 0.0,
                     reserve: float = 0.0) -> FloatArray:
    r"""τ = Σ J_{c_i}ᵀ(θ) R_{pc_i} f_{c_i}: the strictly internal force f of :func:`handdyn.force_closure` on the
    grasp's contacts (the one with the largest smallest cone margin t*, normal forces summing to 1), scaled so that
    the mean normal force is ``squeeze`` or, if larger, so that its cone margins (t* times the total normal force)
    are ``reserve`` times the object's ``weight``, applied through the positional Jacobian of each contact point
    (MLS §5.5,
    the internal-force part of a grasp controller)."""
    k = hand.k
    theta, g_po, g_oc = gs.theta[b], gs.g_po[b], gs.g_oc[b]
    cs = [Contact(g_oc[i], gs.contact_model, mu=gs.mu, gamma=gs.gamma or None) for i in range(k)]
    fc = force_closure(cs)
    if fc.internal_force is None:
        raise InputError(f"grasps[{b}]: not force-closure ({fc.reason}); nothing to squeeze with")
    scale = max(k * squeeze, reserve * weight / fc.margin)
    Js = spatial_jacobian(hand.fingers, theta).reshape(k, 6, hand.n)
    g_pc = g_po @ g_oc
    tau = np.zeros(hand.n)
    off = 0
    for i, c in enumerate(cs):
        f_c = fc.internal_force[off: off + 3] * scale
        off += c.m
        p = g_pc[i, :3, 3]
        Jp = Js[i, :3] + np.cross(Js[i, 3:].T, p).T  # v + ω × p per column
        tau += Jp.T @ (g_pc[i, :3, :3] @ f_c)
    return tau


def _rotation_angle(R: FloatArray) -> float:
    return float(np.arccos(np.clip(0.5 * (np.trace(R) - 1.0), -1.0, 1.0)))


def _validate_one(hand: SynthesisHand, gs: GraspSet, b: int, body: Any, cfg: dict[str, Any]) -> tuple[
        bool, str, FloatArray, FloatArray]:
    theta0, g_po = gs.theta[b], gs.g_po[b]
    plant = _plant(hand, gs.shape, body, g_po, theta0, gs.mu, cfg["options"])
    m, d = plant.model, plant.data
    dt = float(m.opt.timestep)
    tau_s = _squeeze_torques(hand, gs, b, cfg["squeeze"], 9.81 * float(body.mass), cfg["reserve"])
    gap = plant.finger_contacts().gap
    if float(np.min(gap)) < -2e-3:
        return False, f"penetration ({-float(np.min(gap)) * 1e3:.1f} mm when placed)", np.full(6, np.nan), \
            np.full(6, np.nan)

    def run(seconds: float) -> bool:
        """Simulate; False when MuJoCo met an unstable state (it then resets the data)."""
        bad0 = int(d.warning[_BADQACC].number)
        for _ in range(round(seconds / dt)):
            th = d.qpos[plant.finger_qpos]
            dth = d.qvel[plant.finger_dof]
            tau = tau_s + cfg["Kp"] * (theta0 - th) - cfg["Kd"] * dth + d.qfrc_bias[plant.finger_dof]
            d.qfrc_applied[plant.finger_dof] = tau
            plant.step()
        return int(d.warning[_BADQACC].number) == bad0

    m.opt.gravity[:] = 0.0
    if not run(cfg["settle"]):
        return False, "unstable (MuJoCo diverged while squeezing)", np.full(6, np.nan), np.full(6, np.nan)
    saved = (d.qpos.copy(), d.qvel.copy(), d.act.copy(), float(d.time))
    g0, _ = plant.object_state()
    trans, rot = np.zeros(6), np.zeros(6)
    reason = ""
    for j, name in enumerate(DIRECTIONS):
        d.qpos[:], d.qvel[:], d.act[:] = saved[0], saved[1], saved[2]
        d.time = saved[3]
        plant.forward()
        axis = np.zeros(3)
        axis["xyz".index(name[1])] = 9.81 if name[0] == "+" else -9.81
        m.opt.gravity[:] = axis
        stable = run(cfg["duration"])
        g1, _ = plant.object_state()
        if not stable:
            trans[j], rot[j] = np.nan, np.nan
            reason = reason or f"unstable (MuJoCo diverged, gravity {name})"
            continue
        trans[j] = float(np.linalg.norm(g1[:3, 3] - g0[:3, 3]))
        rot[j] = _rotation_angle(g0[:3, :3].T @ g1[:3, :3])
        if not reason and (trans[j] >= cfg["max_translation"] or rot[j] >= cfg["max_rotation"]):
            plant.forward()
            touching = plant.finger_contacts().active
            reason = ("lost contact" if not np.all(touching) else "slip") + f" (gravity {name})"
    m.opt.gravity[:] = 0.0
    return not reason, reason, trans, rot


def validate_grasps(
    hand: SynthesisHand,
    grasps: GraspSet,
    *,
    mass: float = 0.1,
    squeeze: float = 2.0,
    reserve: float = 2.0,
    Kp: float = 5.0,
    Kd: float = 0.0,
    settle: float = 0.2,
    duration: float = 1.0,
    max_translation: float = 0.02,
    max_rotation: float = np.radians(15.0),
    **options: Any,
) -> ValidationResult:
    """Validate every grasp of ``grasps`` on MuJoCo by the protocol of the module docstring.

    Parameters
    ----------
    hand : SynthesisHand
        The hand the grasps were synthesized for.
    grasps : GraspSet
        Its ``shape`` (``shape.geometry()``) gives the object's geometry; ``mu`` the friction.
    mass : float
        Object mass (kg); its inertia is the uniform solid's (``handdyn.shapes``).
    squeeze : float
        Mean normal force of the squeeze (N).
    reserve : float
        The squeeze is raised until its cone margins hold ``reserve`` times the object's weight (see
        ``_squeeze_torques``; 0: the plain ``squeeze``).
    Kp, Kd : float
        Posture PD gains (N m/rad, N m s/rad).
    settle, duration : float
        Seconds without gravity before the test, and per gravity direction.
    max_translation, max_rotation : float
        Success thresholds (m, rad).
    **options
        Passed to :func:`handdyn.mujoco.mjcf_hand` (timestep, solref, impratio, ...).

    Returns
    -------
    ValidationResult
    """
    if not isinstance(hand, SynthesisHand):
        raise InputError(f"hand: expected a SynthesisHand, got {type(hand).__name__}")
    if not isinstance(grasps, GraspSet):
        raise InputError(f"grasps: expected a GraspSet, got {type(grasps).__name__}")
    if grasps.theta.shape[1:] != (hand.n,):
        raise InputError(f"grasps: made for a hand of {grasps.theta.shape[1]} joints, this one has {hand.n}")
    if not (np.isfinite(mass) and mass > 0):
        raise InputError(f"mass: expected a mass > 0 in kg, got {mass!r}")
    body = _object_body(grasps.shape, mass)
    cfg = dict(squeeze=float(squeeze), reserve=float(reserve), Kp=float(Kp), Kd=float(Kd), settle=float(settle),
               duration=float(duration),
               max_translation=float(max_translation), max_rotation=float(max_rotation), options=options)
    n = len(grasps)
    ok, why = np.zeros(n, dtype=bool), [""] * n
    T, R = np.zeros((n, 6)), np.zeros((n, 6))
    for b in range(n):
        ok[b], why[b], T[b], R[b] = _validate_one(hand, grasps, b, body, cfg)
    return ValidationResult(ok, why, T, R)


def _object_body(geometry: dict[str, Any], mass: float) -> Any:
    from .. import shapes

    kind = geometry.get("shape")
    makers = {
        "sphere": lambda g: shapes.Sphere(g["radius"]),
        "box": lambda g: shapes.Box(g["size"]),
        "cylinder": lambda g: shapes.Cylinder(g["radius"], g["height"]),
        "capsule": lambda g: shapes.Capsule(g["radius"], g["height"]),
        "mesh": lambda g: shapes.Mesh(g["vertices"], g["faces"]),
    }
    if kind not in makers:
        raise InputError(f"grasps.shape: expected the geometry of a handdyn.shapes shape, got {geometry!r}")
    return makers[kind](geometry).mass_properties(mass=mass)


def __dir__() -> list[str]:
    return list(__all__)

"""The scene's object, its contacts and the hand–object system at a consistent grasp posture."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import chains as hc
from .._validation import FloatArray
from ..errors import HanddynError
from ..grasp import Contact
from ..hand import HandObjectSystem, check_contact_normals, fingertip_ik, grasp_residual
from ._errors import SceneError
from ._geometry import Shape, contact_frame, pose_matrix
from ._hand import check_inertia

__all__ = ["ObjectModel", "build_contacts", "build_hand", "build_object", "lift", "planar_pose"]

REACH_TOL = 1e-6  # m: a fingertip this close to its contact point makes a consistent grasp (HandObjectSystem's atol)
SURFACE_TOL = 1e-6  # m: a contact point this close to the object's surface is on it


@dataclass(frozen=True, eq=False)
class ObjectModel:
    """The object: its shape, mass (kg), rotational inertia about its centre (3, 3) and pose in the palm (4, 4)."""

    shape: Shape
    mass: float
    inertia: FloatArray
    g_po: FloatArray

    def geometry(self) -> dict[str, Any]:
        """The shape as the run folder's ``geometry.json`` describes it (:meth:`handdyn.shapes.Shape.geometry`)."""
        return self.shape.solid.geometry()


def lift(g: FloatArray) -> FloatArray:
    """An SE(2) pose (3, 3) as SE(3) (4, 4); SE(3) poses unchanged."""
    if g.shape == (4, 4):
        return g
    g4 = np.eye(4)
    g4[:2, :2], g4[:2, 3] = g[:2, :2], g[:2, 2]
    return g4


def planar_pose(g4: FloatArray) -> FloatArray:
    """The SE(2) part (3, 3) of a pose in the x-y plane."""
    g = np.eye(3)
    g[:2, :2], g[:2, 2] = g4[:2, :2], g4[:2, 3]
    return g


def build_object(spec: Any, planar: bool, base: Any, file: str, centre: FloatArray | None) -> ObjectModel:
    """Shape, mass (given, or density × volume), inertia (given, or the solid shape's) and pose."""
    shape = Shape(spec, planar, base, file)  # a mesh is checked closed, outward and recentred by handdyn.shapes
    vol = shape.volume()
    mass = float(spec.mass) if spec.mass is not None else float(spec.density) * vol
    if spec.inertia is None:
        I = mass * shape.unit_inertia()
    else:
        I = np.asarray(spec.inertia, dtype=float)
        I = np.diag(I) if I.shape == (3,) else I
    check_inertia(I, file, "object.inertia")
    g_po = pose_matrix(spec.pose)
    if centre is not None and "pose" not in spec.model_fields_set:
        g_po[:3, 3] = centre
    if planar and (abs(g_po[2, 3]) > 0 or not np.allclose(g_po[:3, 2], [0.0, 0.0, 1.0])):
        raise SceneError(file, "object.pose", "a pose in the x-y plane (z = 0, roll = pitch = 0)",
                         f"xyz {list(spec.pose.xyz)}, rpy {list(spec.pose.rpy)}")
    return ObjectModel(shape, mass, I, g_po)


def _surface_point(c: Any, shape: Shape, file: str, field: str) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Contact point, inward normal and default first tangent axis of a contact given on the surface."""
    if c.face is not None:
        return _face_point(c, shape, file, field)
    if c.lat_deg is not None:
        if shape.kind != "sphere":
            raise SceneError(file, f"{field}.lat_deg", "lat_deg/lon_deg on a sphere", f"a {shape.kind}")
        la, lo = np.radians(c.lat_deg), np.radians(c.lon_deg)
        u = np.array([np.cos(la) * np.cos(lo), np.cos(la) * np.sin(lo), np.sin(la)])
        return shape.radius * u, -u, np.array([-np.sin(lo), np.cos(lo), 0.0])
    if c.angle_deg is not None or c.z is not None:
        if shape.kind != "cylinder":
            raise SceneError(file, f"{field}.angle_deg", "angle_deg/z on a cylinder", f"a {shape.kind}")
        a, z = np.radians(c.angle_deg or 0.0), float(c.z or 0.0)
        if abs(z) > shape.height / 2:
            raise SceneError(file, f"{field}.z", f"|z| <= {shape.height / 2:g} m (on the side)", f"{z:g}")
        u = np.array([np.cos(a), np.sin(a), 0.0])
        return shape.radius * u + [0.0, 0.0, z], -u, np.array([0.0, 0.0, 1.0])
    p, n = np.array(c.position, dtype=float), np.array(c.normal, dtype=float)
    if np.linalg.norm(n) < 1e-12:
        raise SceneError(file, f"{field}.normal", "a nonzero direction", str(c.normal))
    _, _n_s, dist = shape.closest(p)
    if abs(dist) > SURFACE_TOL:
        raise SceneError(file, f"{field}.position", "a point on the object's surface",
                         f"{list(c.position)}, {abs(dist) * 1e3:.4g} mm {'outside' if dist > 0 else 'inside'} it")
    return p, n / np.linalg.norm(n), _default_x(n / np.linalg.norm(n))


def _default_x(n: FloatArray) -> FloatArray:
    ref = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    return ref


def _face_point(c: Any, shape: Shape, file: str, field: str) -> tuple[FloatArray, FloatArray, FloatArray]:
    axis, sign = {"+x": (0, 1.0), "-x": (0, -1.0), "+y": (1, 1.0), "-y": (1, -1.0), "+z": (2, 1.0),
                  "-z": (2, -1.0)}[c.face]
    planar = shape.planar
    if shape.kind == "cylinder" and axis == 2:
        x, y = (list(c.point) + [0.0, 0.0])[:2]
        if len(c.point) != 2 or np.hypot(x, y) > shape.radius:
            raise SceneError(file, f"{field}.point", f"2 coordinates within the radius {shape.radius:g} m",
                             str(list(c.point)))
        return np.array([x, y, sign * shape.height / 2]), np.array([0.0, 0.0, -sign]), np.array([1.0, 0.0, 0.0])
    if shape.kind != "box" or (planar and axis == 2):
        raise SceneError(file, f"{field}.face", "a face of a box (±x, ±y; ±z in space) or a cylinder's ±z",
                         f"{c.face!r} on a {shape.kind}")
    half = shape.size / 2
    others = [(axis + 1) % 2] if planar else [(axis + 1) % 3, (axis + 2) % 3]
    if len(c.point) != len(others):
        raise SceneError(file, f"{field}.point", f"{len(others)} coordinate(s) on the face", str(list(c.point)))
    p = np.zeros(3)
    p[axis] = sign * half[axis]
    for j, v in zip(others, c.point):
        if abs(v) > half[j] + 1e-12:
            raise SceneError(file, f"{field}.point", f"|{'xyz'[j]}| <= {half[j]:g} m (on the face {c.face})",
                             str(list(c.point)))
        p[j] = v
    n = np.zeros(3)
    n[axis] = -sign
    x = np.zeros(3)
    x[(axis + 1) % 3] = 1.0
    if planar:
        x = np.array([n[1], -n[0], 0.0])
    return p, n, x


def _contact(c: Any, g_oc4: FloatArray, planar: bool, i: int, file: str) -> Contact:
    try:
        return _make_contact(c, g_oc4, planar, i)
    except HanddynError as exc:
        field = "mu" if "mu" in str(exc).split(":")[0] else "gamma" if "gamma" in str(exc).split(":")[0] else ""
        raise SceneError(file, f"contacts[{i}]" + (f".{field}" if field else ""), "a valid contact",
                         str(exc)) from None


def _make_contact(c: Any, g_oc4: FloatArray, planar: bool, i: int) -> Contact:
    if planar:
        R = g_oc4[:3, :3]
        y = R[:, 2]  # the inward normal becomes the planar frame's y axis
        g = np.eye(3)
        g[:2, 0], g[:2, 1], g[:2, 2] = (y[1], -y[0]), y[:2], g_oc4[:2, 3]
        return Contact(g, c.model, c.mu, c.gamma, name=c.name or f"contact {i}")
    return Contact(g_oc4, c.model, c.mu, c.gamma, name=c.name or f"contact {i}")


def build_contacts(specs: Any, obj: ObjectModel, fingers: list[Any] | None, theta: FloatArray, tips: FloatArray,
                   depth: float, planar: bool, file: str) -> tuple[tuple[Contact, ...], FloatArray, FloatArray]:
    """The contacts, the grasp posture (fingertips on their contacts) and the contact frames in the tool frames.

    Returns contacts, theta (N,), g_tc (k, 4, 4) (identity without fingers).
    """
    g_op = np.linalg.inv(obj.g_po)
    k = len(specs)
    if fingers is not None and len(fingers) != k:
        raise SceneError(file, "contacts", f"one contact per finger ({len(fingers)})", f"{k} contacts")
    offs = np.concatenate([[0], np.cumsum([f.n for f in fingers])]) if fingers else np.zeros(1, dtype=int)
    theta = theta.copy()
    frames = []
    for i, c in enumerate(specs):
        field = f"contacts[{i}]"
        if c.at is not None:
            if fingers is None:
                raise SceneError(file, f"{field}.at", "a hand whose fingertips make the contact", "no hand")
            tip = hc.forward_kinematics(fingers[i], theta[offs[i]:offs[i + 1]])[:3, 3]
            q, n, dist = obj.shape.closest((g_op @ np.append(tip, 1.0))[:3])
            want = tips[i] - depth
            if abs(dist - want) > SURFACE_TOL:
                raise SceneError(file, f"{field}.at", f"finger {i}'s tip {want * 1e3:.4g} mm from the object's surface",
                                 f"{dist * 1e3:.4g} mm ({abs(dist - want) * 1e3:.4g} mm off)")
            p, x = q, _default_x(n)
        else:
            p, n, x = _surface_point(c, obj.shape, file, field)
            if fingers is not None:
                target = (obj.g_po @ np.append(p - (tips[i] - depth) * n, 1.0))[:3]
                # the joint limits of URDF fingers are not imposed here: the built-in allegro-sphere scene's thumb
                # needs joint_12 slightly past its URDF range (hd.hand.place_fingertips imposes them)
                free = np.tile([-np.inf, np.inf], (fingers[i].n, 1))
                th_i, left = fingertip_ik([fingers[i]], target[None], theta[offs[i]:offs[i + 1]], joint_limits=free,
                                          tol=1e-12)
                d = float(left[0])
                if d > REACH_TOL:
                    raise SceneError(file, field, f"a contact finger {i} can reach (unreachable grasp)",
                                     f"its fingertip gets no closer than {d * 1e3:.4g} mm")
                theta[offs[i]:offs[i + 1]] = th_i
        frames.append(contact_frame(p, n, c.x_axis, x, file, field))
    _check_normals(frames, obj, file)
    contacts = tuple(_contact(c, g, planar, i, file) for i, (c, g) in enumerate(zip(specs, frames)))
    g_tc = np.tile(np.eye(4), (k, 1, 1))
    if fingers is not None:
        for i, ch in enumerate(fingers):
            g_pt = hc.forward_kinematics(ch, theta[offs[i]:offs[i + 1]])
            g_tc[i] = np.linalg.inv(g_pt) @ obj.g_po @ frames[i]
    return contacts, theta, g_tc


def _check_normals(frames: list[FloatArray], obj: ObjectModel, file: str) -> None:
    """A contact normal pointing out of the object is refused (see :func:`handdyn.hand.check_contact_normals`)."""
    try:
        check_contact_normals(list(frames), obj.shape.query)
    except HanddynError as exc:
        msg = str(exc)
        i = int(msg.split("]")[0].split("[")[1]) if msg.startswith("contacts[") else 0
        raise SceneError(file, f"contacts[{i}].normal", "a normal pointing into the object (the inward normal)",
                         msg.split(": ", 1)[-1]) from None


def build_hand(fingers: list[Any], contacts: tuple[Contact, ...], obj: ObjectModel, g_tc: FloatArray,
               gravity: FloatArray, theta: FloatArray, planar: bool, name: str, file: str) -> HandObjectSystem:
    """The hand–object system, checked to be a consistent grasp at theta."""
    try:
        hand = HandObjectSystem(fingers, contacts, obj.mass, obj.inertia, g_tc=g_tc, gravity=gravity, name=name)
        g = planar_pose(obj.g_po) if planar else obj.g_po
        res = float(np.abs(grasp_residual(hand, theta, g)).max())
    except HanddynError as exc:
        raise SceneError(file, "hand", "a hand and contacts that make a grasp", str(exc)) from None
    if res > REACH_TOL:
        raise SceneError(file, "contacts", "fingertips on their contacts (a consistent grasp)",
                         f"a residual of {res * 1e3:.4g} mm")
    return hand

r"""Closed-loop grasp control on MuJoCo: a plant with real contacts and friction (MLS §6.5.1, issue 7).

:func:`run_grasp` closes the loop between a :class:`~handdyn.GraspController` and a
:class:`~handdyn.MujocoPlant` at the plant's time step (1 ms). Every tick it

1. reads **only** what a real hand would measure: the joint angles and velocities (θ, θ̇), the object pose and body
   twist (g_po, V^b_po) and, for method 2, the contact forces MuJoCo reports (converted to the MLS contact frames:
   the force the finger applies to the object, z = inward normal, see :meth:`MujocoPlant.finger_contacts`);
2. re-estimates the contact frames from the measured geometry (:class:`BoxFingertips`: a fingertip sphere rolling
   on a face of a box touches it at the point of the face nearest the sphere's centre, with the face's inward
   normal; :class:`SphereFingertips`: on a ball, on the line of centres, with the radial normal, which turns in the
   object frame as the tip rolls; the finger-side frame :math:`g_{t_ic_i} = g_{pt_i}(\theta)^{-1}g_{po}g_{oc_i}`
   has the same orientation) and hands them to :meth:`GraspController.update_contacts`, which keeps the cone
   program's set-up;
3. computes the torques, applies them (as joint torques, plus an optional unmodelled bias) and steps MuJoCo.

It logs the tracking errors, MuJoCo's contact forces in the controller's contact frames with their friction-cone
margins, the forces the controller predicts, the slip at each contact (the tangential displacement of the finger's
material point against the object's at the contact, :class:`~handdyn.SlipMeter`), the torques and the events
(infeasible cone program, lost contact, singular J_h), in a :class:`GraspRun`.

Four scenes are built with the bridge (:func:`handdyn.mujoco_plant`): :func:`planar_box_scene`, two planar 2R
fingers squeezing a box in the plane (the box on slide–slide–hinge joints, since two point contacts leave the
rotation about the line through them free in 3D), and :func:`trifinger_box_scene`, three TriFinger fingers
(``finger_edu``, 3 joints each) holding a box, one finger opposing two; :func:`planar_ball_scene` and
:func:`trifinger_ball_scene` hold a ball instead (the TriFinger's fingers 120° apart). All have fingertip
spheres with point contacts with friction (condim 3), elliptic cones, impratio 10, a contact time constant of
5 ms (solref (0.005, 1)), impedance solimp (0.99, 0.999, 0.001) and 1 ms steps, and gravity. MuJoCo's friction is
a soft constraint: a contact inside its cone still creeps at a speed proportional to the friction force and to
(1 − d)/d (d the impedance) over impratio and the contact's time constant, so MuJoCo's defaults (solref 20 ms,
impratio 1, solimp (0.9, 0.95)) let a perfectly held box creep by millimetres; the scenes' options bring the
creep to hundredths of a millimetre over the runs of the tests.

The cone margin of a contact force is :math:`1 - \|f_t\|/(\mu f_n)`: 1 on the cone's axis, 0 on its boundary,
negative outside (a controller margin m asks for ≥ m). For MuJoCo's forces of a planar scene the tangential part
includes the out-of-plane friction.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array, check_finite
from ..chains import Chain, ChainSet, RigidBody, forward_kinematics, place_chain, planar_chain, spatial_jacobian
from ..control import GraspController
from ..errors import HanddynError, InputError, ShapeError, SingularConfigurationError
from ..hand import HandObjectSystem
from ..lie import exp_so3, hat_so3, inv_se3, make_se3
from ._plant import MujocoPlant, SlipMeter, mujoco_plant

__all__ = [
    "BoxFingertips",
    "GraspRun",
    "GraspScene",
    "RunEvent",
    "SphereFingertips",
    "object_trajectory",
    "planar_ball_scene",
    "planar_box_scene",
    "run_grasp",
    "trifinger_ball_scene",
    "trifinger_box_scene",
]

_AXES = {"x": 0, "y": 1, "z": 2}

Trajectory = Callable[[FloatArray], tuple[FloatArray, FloatArray, FloatArray]]


# ------------------------------------------------------------------------------------------ contact geometry
def _face(face: str, planar: bool) -> tuple[int, float]:
    if not isinstance(face, str) or len(face) != 2 or face[0] not in "+-" or face[1] not in _AXES:
        raise InputError(f"faces: expected names like '+x' or '-y', got {face!r}")
    axis = _AXES[face[1]]
    if planar and axis == 2:
        raise InputError(f"faces: a planar box has no face {face!r} (only ±x, ±y)")
    return axis, 1.0 if face[0] == "+" else -1.0


@dataclass(frozen=True, eq=False, init=False)
class BoxFingertips:
    r"""Fingertip spheres rolling on the faces of a box: contact frames re-estimated from the measured geometry.

    Finger *i*'s sphere (radius ``radii[i]``, centre at ``tip_offsets[i]`` in its tool frame) touches the face
    ``faces[i]`` of the box (``half_extents``, centred at the object frame *o*). With the sphere's centre
    :math:`c_i` in object coordinates and the face's outward normal :math:`n_i` and distance :math:`h_i` from the
    centre, the contact point is the point of the face nearest the centre and the contact frame's z axis (planar:
    y axis) the inward normal:

    .. math:: p_{oc_i} = c_i - (n_i\cdot c_i - h_i)\,n_i, \qquad z_{c_i} = -n_i,

    with fixed tangent axes on each face (for ``+x``/``-x`` the frame's x axis is the object's y axis, for the
    y faces its z axis (planar: x axis), for the z faces its x axis). The finger-side frame is
    :math:`g_{t_ic_i} = g_{pt_i}^{-1}g_{po}g_{oc_i}`, so both sides have the same orientation, as
    :meth:`HandObjectSystem.from_fingertips` makes them. The signed gap between the sphere and the face is
    :math:`n_i\cdot c_i - h_i - r_i` (negative: MuJoCo's soft contact has let the sphere sink in).

    Parameters
    ----------
    half_extents : array-like, shape (3,) or (2,)
        Half side lengths of the box; (2,) makes the contacts planar (SE(2) frames, y = inward normal).
    faces : sequence of str
        Per finger, ``"+x"``, ``"-x"``, ``"+y"``, ``"-y"``, ``"+z"``, ``"-z"`` (planar: no z).
    radii : float or array-like (k,)
    tip_offsets : array-like (k, 3), optional
        Sphere centres in the tool frames (default: at the tool frames).
    """

    half_extents: FloatArray
    faces: tuple[str, ...]
    radii: FloatArray
    tip_offsets: FloatArray
    planar: bool
    _axis: np.ndarray = field(repr=False)
    _sign: FloatArray = field(repr=False)
    _R_oc: FloatArray = field(repr=False)  # (k, 3, 3): contact frame orientations in o (lifted for planar)

    def __init__(self, half_extents: ArrayLike, faces: Sequence[str], radii: ArrayLike,
                 tip_offsets: ArrayLike | None = None) -> None:
        h = np.asarray(half_extents, dtype=float)
        if h.shape not in ((2,), (3,)) or not np.all(np.isfinite(h)) or np.any(h <= 0):
            raise InputError(f"half_extents: expected 2 or 3 positive half side lengths, got {half_extents!r}")
        planar = h.shape == (2,)
        fs = tuple(faces)
        k = len(fs)
        if k == 0:
            raise InputError("faces: expected one face per finger, got none")
        r = np.broadcast_to(np.asarray(radii, dtype=float), (k,)).copy()
        if not np.all(np.isfinite(r)) or np.any(r <= 0):
            raise InputError(f"radii: expected positive sphere radii, got {r}")
        off = np.zeros((k, 3)) if tip_offsets is None else as_array(tip_offsets, "tip_offsets", (k, 3), batch=False)
        check_finite(off, "tip_offsets")
        axis = np.zeros(k, dtype=np.int64)
        sign = np.zeros(k)
        R = np.zeros((k, 3, 3))
        for i, name in enumerate(fs):
            a, s = _face(name, planar)
            axis[i], sign[i] = a, s
            z = np.zeros(3)
            z[a] = -s
            if planar:  # y axis = inward normal, x = y turned by -90° about z
                y = z
                x = np.array([y[1], -y[0], 0.0])
                R[i] = np.column_stack([x, y, [0.0, 0.0, 1.0]])
            else:
                x = np.zeros(3)
                x[(a + 1) % 3] = 1.0
                R[i] = np.column_stack([x, np.cross(z, x), z])
        for key, val in (("half_extents", h), ("radii", r), ("tip_offsets", off), ("_sign", sign), ("_R_oc", R)):
            val.setflags(write=False)
            object.__setattr__(self, key, val)
        axis.setflags(write=False)
        object.__setattr__(self, "_axis", axis)
        object.__setattr__(self, "faces", fs)
        object.__setattr__(self, "planar", planar)

    @property
    def k(self) -> int:
        return len(self.faces)

    @property
    def labels(self) -> tuple[str, ...]:
        """Names of the contacts (the faces)."""
        return self.faces

    def centres(self, fingers: ChainSet, theta: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Tool frames g_pt (k, 4, 4) and sphere centres (k, 3) in the palm frame at the joint angles θ."""
        g_pt = forward_kinematics(fingers, np.asarray(theta, dtype=float)).reshape(-1, 4, 4)
        c = np.einsum("kij,kj->ki", g_pt[:, :3, :3], self.tip_offsets) + g_pt[:, :3, 3]
        return g_pt, c

    def frames(self, fingers: ChainSet, theta: ArrayLike, g_po: ArrayLike
               ) -> tuple[FloatArray, FloatArray, FloatArray]:
        r"""The estimated contact frames at a measured state.

        Parameters
        ----------
        fingers : ChainSet
        theta : array-like, shape (N,)
        g_po : array-like, shape (4, 4) (planar (3, 3))

        Returns
        -------
        g_oc : ndarray, shape (k, 4, 4) (planar (k, 3, 3))
            Contact frames on the object.
        g_tc : ndarray, shape (k, 4, 4)
            Contact frames in the tool frames (same orientation as the object side).
        gap : ndarray, shape (k,)
            Signed distance between each sphere and its face (m).
        """
        g_pt, c = self.centres(fingers, theta)
        g = np.asarray(g_po, dtype=float)
        if self.planar:
            g4 = np.eye(4)
            g4[:2, :2], g4[:2, 3] = g[:2, :2], g[:2, 2]
        else:
            g4 = g
        c_o = (c - g4[:3, 3]) @ g4[:3, :3]  # R^T (c - p) for each centre
        k = self.k
        idx = np.arange(k)
        d = self._sign * c_o[idx, self._axis]  # n · c
        h = self.half_extents[self._axis]
        p = c_o.copy()
        p[idx, self._axis] = self._sign * h  # the face's plane
        gap = d - h - self.radii
        g_oc4 = np.tile(np.eye(4), (k, 1, 1))
        g_oc4[:, :3, :3] = self._R_oc
        g_oc4[:, :3, 3] = p
        g_pc = g4 @ g_oc4
        g_tc = inv_se3(g_pt) @ g_pc
        if self.planar:
            g_oc = np.tile(np.eye(3), (k, 1, 1))
            g_oc[:, :2, :2] = self._R_oc[:, :2, :2]
            g_oc[:, :2, 2] = p[:, :2]
            return g_oc, g_tc, gap
        return g_oc4, g_tc, gap

    def contact_rotations(self, g_po: ArrayLike) -> FloatArray:
        """The contact frames' axes in the palm frame, R_po R_oc (k, 3, 3) (lifted for planar)."""
        g = np.asarray(g_po, dtype=float)
        if self.planar:
            R = np.eye(3)
            R[:2, :2] = g[:2, :2]
        else:
            R = g[:3, :3]
        return R @ self._R_oc


@dataclass(frozen=True, eq=False, init=False)
class SphereFingertips:
    r"""Fingertip spheres rolling on a ball (planar: on a disc, the ball's section in the plane of motion): contact
    frames re-estimated from the measured geometry.

    Finger *i*'s sphere (radius ``radii[i]``, centre at ``tip_offsets[i]`` in its tool frame) touches the ball of
    radius R centred at the object frame *o* on the line of centres. With the sphere's centre :math:`c_i` in object
    coordinates and :math:`u_i = c_i/\|c_i\|`, the contact point on the ball and the contact frame's z axis
    (planar: y axis), the inward normal, are

    .. math:: p_{oc_i} = R\,u_i, \qquad z_{c_i} = -u_i,

    so that, unlike on a box's face, the normal turns in the object frame as the tip rolls. Tangent axes (spatial):
    :math:`x_{c_i}` is ``tangents[i]`` (object coordinates; default the object's z axis) projected onto the tangent
    plane and normalised, :math:`y_{c_i} = z_{c_i}\times x_{c_i}`; planar: :math:`x_{c_i}` is the normal turned by
    −90° about z, as :class:`BoxFingertips` does. The finger-side frame is
    :math:`g_{t_ic_i} = g_{pt_i}^{-1}g_{po}g_{oc_i}` (same orientation as the object side). The signed gap between
    the spheres is :math:`\|c_i\| - R - r_i` (negative: MuJoCo's soft contact has let them overlap). MuJoCo's
    sphere–sphere collision uses the same line of centres, with its contact point midway between the surfaces.

    Parameters
    ----------
    radius : float
        The ball's radius R.
    radii : float or array-like (k,)
        The fingertip spheres' radii.
    k : int, optional
        Number of fingers (default: the length of ``radii``, or of ``tip_offsets``).
    tip_offsets : array-like (k, 3), optional
        Sphere centres in the tool frames (default: at the tool frames).
    planar : bool
        Planar contacts (SE(2) frames, y = inward normal; the object pose is then (3, 3)).
    tangents : array-like (k, 3) or (3,), optional
        Spatial: reference directions for the first tangent axes, in object coordinates (default (0, 0, 1)); a
        contact whose normal comes within 1e-6 rad of its reference raises :class:`~handdyn.SingularConfigurationError`
        (choose a reference far from the contact).

    Examples
    --------
    >>> import numpy as np, handdyn as hd
    >>> tips = hd.mujoco.SphereFingertips(0.03, 0.01, k=2, planar=True)
    >>> fingers = hd.ChainSet([hd.chains.place_chain(hd.planar_chain([0.05], [0.1]), hd.make_se3(np.eye(3), [x, 0, 0]))
    ...                        for x in (-0.1, 0.1)])           # one-link fingers pointing at the disc
    >>> g_oc, g_tc, gap = tips.frames(fingers, [0.0, np.pi], np.eye(3))
    >>> np.round(g_oc[:, :2, 2], 12) + 0.0    # the contact points on the disc, at (∓0.03, 0)
    array([[-0.03,  0.  ],
           [ 0.03,  0.  ]])
    >>> np.round(gap, 12)                     # tip spheres at x = ∓0.05: 1 cm from the disc
    array([0.01, 0.01])
    >>> np.round(g_oc[0, :2, :2], 12) + 0.0   # left contact: y axis (inward normal) = +x, x axis = −y
    array([[ 0.,  1.],
           [-1.,  0.]])
    """

    radius: float
    radii: FloatArray
    tip_offsets: FloatArray
    planar: bool
    tangents: FloatArray

    def __init__(self, radius: float, radii: ArrayLike, *, k: int | None = None, tip_offsets: ArrayLike | None = None,
                 planar: bool = False, tangents: ArrayLike | None = None) -> None:
        R = float(radius) if np.ndim(radius) == 0 else np.nan
        if not (np.isfinite(R) and R > 0):
            raise InputError(f"radius: expected a positive ball radius, got {radius!r}")
        r_in = np.asarray(radii, dtype=float)
        if k is None:
            k = r_in.size if r_in.ndim == 1 else (len(np.asarray(tip_offsets)) if tip_offsets is not None else 0)
        if not isinstance(k, (int, np.integer)) or k < 1:
            raise InputError(f"k: expected the number of fingers (>= 1), got {k!r}")
        k = int(k)
        if r_in.ndim > 1 or (r_in.ndim == 1 and r_in.size != k):
            raise ShapeError(f"radii: expected a number or shape ({k},), got shape {r_in.shape}")
        r = np.broadcast_to(r_in, (k,)).copy()
        if not np.all(np.isfinite(r)) or np.any(r <= 0):
            raise InputError(f"radii: expected positive sphere radii, got {r}")
        off = np.zeros((k, 3)) if tip_offsets is None else as_array(tip_offsets, "tip_offsets", (k, 3), batch=False)
        check_finite(off, "tip_offsets")
        if tangents is None:
            tan = np.tile([0.0, 0.0, 1.0], (k, 1))
        else:
            t_in = np.asarray(tangents, dtype=float)
            tan = np.tile(t_in, (k, 1)) if t_in.shape == (3,) else as_array(t_in, "tangents", (k, 3), batch=False)
            check_finite(tan, "tangents")
            norms = np.linalg.norm(tan, axis=1)
            if np.any(norms == 0):
                raise InputError("tangents: expected nonzero reference directions")
            tan = tan / norms[:, None]
        for key, val in (("radii", r), ("tip_offsets", off), ("tangents", tan)):
            val.setflags(write=False)
            object.__setattr__(self, key, val)
        object.__setattr__(self, "radius", R)
        object.__setattr__(self, "planar", bool(planar))

    @property
    def k(self) -> int:
        return len(self.radii)

    @property
    def labels(self) -> tuple[str, ...]:
        """Names of the contacts ("ball 0", ...)."""
        return tuple(f"{'disc' if self.planar else 'ball'} {i}" for i in range(self.k))

    def centres(self, fingers: ChainSet, theta: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Tool frames g_pt (k, 4, 4) and sphere centres (k, 3) in the palm frame at the joint angles θ."""
        g_pt = forward_kinematics(fingers, np.asarray(theta, dtype=float)).reshape(-1, 4, 4)
        c = np.einsum("kij,kj->ki", g_pt[:, :3, :3], self.tip_offsets) + g_pt[:, :3, 3]
        return g_pt, c

    def frames(self, fingers: ChainSet, theta: ArrayLike, g_po: ArrayLike
               ) -> tuple[FloatArray, FloatArray, FloatArray]:
        r"""The estimated contact frames at a measured state (as :meth:`BoxFingertips.frames`).

        Returns
        -------
        g_oc : ndarray, shape (k, 4, 4) (planar (k, 3, 3))
        g_tc : ndarray, shape (k, 4, 4)
        gap : ndarray, shape (k,)
            Signed distance between each fingertip sphere and the ball (m).
        """
        g_pt, c = self.centres(fingers, theta)
        g4 = _lift(np.asarray(g_po, dtype=float), self.planar)
        c_o = (c - g4[:3, 3]) @ g4[:3, :3]  # R^T (c - p) for each centre
        if self.planar:
            c_o[:, 2] = 0.0  # the line of centres in the plane of motion
        dist = np.linalg.norm(c_o, axis=1)
        if np.any(dist < 1e-9):
            raise SingularConfigurationError("SphereFingertips: a fingertip centre is at the ball's centre")
        u = c_o / dist[:, None]
        z = -u
        k = self.k
        if self.planar:
            x = np.column_stack([z[:, 1], -z[:, 0], np.zeros(k)])
            R = np.stack([x, z, np.tile([0.0, 0.0, 1.0], (k, 1))], axis=-1)
        else:
            x = self.tangents - np.einsum("ki,ki->k", self.tangents, z)[:, None] * z
            nx = np.linalg.norm(x, axis=1)
            if np.any(nx < 1e-6):
                raise SingularConfigurationError(
                    f"SphereFingertips: the normal of contact {int(np.argmin(nx))} is parallel to its tangent "
                    "reference (give other tangents=)")
            x = x / nx[:, None]
            R = np.stack([x, np.cross(z, x), z], axis=-1)
        g_oc4 = np.tile(np.eye(4), (k, 1, 1))
        g_oc4[:, :3, :3] = R
        g_oc4[:, :3, 3] = self.radius * u
        g_tc = inv_se3(g_pt) @ (g4 @ g_oc4)
        gap = dist - self.radius - self.radii
        if self.planar:
            g_oc = np.tile(np.eye(3), (k, 1, 1))
            g_oc[:, :2, :2] = R[:, :2, :2]
            g_oc[:, :2, 2] = g_oc4[:, :2, 3]
            return g_oc, g_tc, gap
        return g_oc4, g_tc, gap


def _lift_frames(g: FloatArray) -> FloatArray:
    out = np.tile(np.eye(4), (len(g), 1, 1))
    out[:, :2, :2], out[:, :2, 3] = g[:, :2, :2], g[:, :2, 2]
    return out


def _lift(g: FloatArray, planar: bool) -> FloatArray:
    if not planar:
        return g
    g4 = np.eye(4)
    g4[:2, :2], g4[:2, 3] = g[:2, :2], g[:2, 2]
    return g4


Fingertips = BoxFingertips | SphereFingertips


# ------------------------------------------------------------------------------------------ trajectories
def object_trajectory(g0: ArrayLike, T: float, displacement: ArrayLike, angle: float = 0.0,
                      axis: ArrayLike = (0.0, 0.0, 1.0), *, screw: bool = False) -> Trajectory:
    r"""A rest-to-rest object motion: translate by ``displacement`` (palm frame) while turning by ``angle`` about
    ``axis`` (palm frame, through the object's origin), along a minimum-jerk time scaling of duration T; held
    before 0 and after T.

    The goal is :math:`g_1 = (\exp(\text{angle}\,\hat a)R_0,\ p_0 + \Delta p)`; the path is
    :func:`handdyn.se3_decoupled_trajectory` (straight line, geodesic rotation), or :func:`handdyn.se3_trajectory`
    (one screw) with ``screw=True``. A planar g0 (3, 3) takes a displacement (2,) and turns about z; the returned
    function then gives planar (3, 3), (3,), (3,) values.

    Returns
    -------
    callable
        ``t`` (array (M,)) ↦ (g_d (M, 4, 4), V^b_d (M, 6), V̇^b_d (M, 6)) (planar (M, 3, 3), (M, 3), (M, 3)).
    """
    from ..lie import se3_decoupled_trajectory, se3_trajectory

    g = np.asarray(g0, dtype=float)
    planar = g.shape == (3, 3)
    if planar:
        g4 = np.eye(4)
        g4[:2, :2], g4[:2, 3] = g[:2, :2], g[:2, 2]
        dp = np.zeros(3)
        dp[:2] = as_array(displacement, "displacement", (2,), batch=False)
        a = np.array([0.0, 0.0, 1.0])
    else:
        g4 = as_array(g, "g0", (4, 4), batch=False)
        dp = as_array(displacement, "displacement", (3,), batch=False)
        a = as_array(axis, "axis", (3,), batch=False)
        if not np.isclose(np.linalg.norm(a), 1.0, atol=1e-9):
            raise InputError(f"axis: expected a unit vector, got {a}")
    check_finite(dp, "displacement")
    g1 = g4.copy()
    g1[:3, :3] = exp_so3(float(angle) * a) @ g4[:3, :3]
    g1[:3, 3] = g4[:3, 3] + dp
    fn = se3_trajectory if screw else se3_decoupled_trajectory

    def trajectory(t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        gd, V, dV = fn(np.asarray(t, dtype=float), T, g4, g1)
        if not planar:
            return gd, V, dV
        out = np.zeros(gd.shape[:-2] + (3, 3))
        out[..., :2, :2], out[..., :2, 2], out[..., 2, 2] = gd[..., :2, :2], gd[..., :2, 3], 1.0
        rows = [0, 1, 5]
        return out, V[..., rows], dV[..., rows]

    return trajectory


# ------------------------------------------------------------------------------------------ scenes
@dataclass(eq=False)
class GraspScene:
    """A MuJoCo plant holding an object (box or ball), the matching handdyn model and the contact geometry.

    Attributes
    ----------
    name : str
    plant : MujocoPlant
    hand : HandObjectSystem
        The model at the initial grasp, with the contact frames ``tips`` estimates there.
    tips : BoxFingertips or SphereFingertips
    theta0 : ndarray (N,)
        The grasp posture.
    g_po0 : ndarray (4, 4) (planar (3, 3))
        The initial object pose.
    """

    name: str
    plant: MujocoPlant
    hand: HandObjectSystem
    tips: Fingertips
    theta0: FloatArray
    g_po0: FloatArray

    def reset(self) -> None:
        """Back to the grasp posture at rest (``qfrc_applied`` zeroed, time 0)."""
        import mujoco

        mujoco.mj_resetData(self.plant.model, self.plant.data)
        self.plant.set_state(self.theta0, None, self.g_po0, None)

    def controller(self, Kp: Any, Kv: Any, **options: Any) -> GraspController:
        """A :class:`GraspController` for this scene's hand (keyword arguments as the controller's)."""
        return GraspController(self.hand, Kp, Kv, **options)


def _contact_options(mu: float, solref: ArrayLike, solimp: ArrayLike, impratio: float, timestep: float,
                     noslip_iterations: int) -> dict[str, Any]:
    return dict(friction=(mu, 0.0, 0.0), condim=3, cone="elliptic", impratio=impratio, solref=solref,
                solimp=solimp, timestep=timestep, noslip_iterations=noslip_iterations)


def _hand_from_tips(fingers: ChainSet, tips: Fingertips, theta: FloatArray, g_po: FloatArray, body: RigidBody,
                    mu: float, gravity: FloatArray, name: str) -> HandObjectSystem:
    from ..grasp import Contact

    g_oc, g_tc, _ = tips.frames(fingers, theta, g_po)
    contacts = [Contact(g, "point", mu, name=f"{tips.labels[i]} {i}") for i, g in enumerate(g_oc)]
    return HandObjectSystem(fingers, contacts, body.mass, body.inertia, g_tc=g_tc, gravity=gravity, name=name)


def _tip_ik(chain: Chain, target: FloatArray, theta0: FloatArray, iterations: int = 50) -> FloatArray:
    """Joint angles putting the tool point of a 3-joint chain at ``target`` (Newton's method)."""
    th = np.array(theta0, dtype=float)
    for _ in range(iterations):
        g = forward_kinematics(chain, th)
        err = target - g[:3, 3]
        if np.linalg.norm(err) < 1e-13:
            return th
        Js = spatial_jacobian(chain, th)
        Jp = Js[:3] - hat_so3(g[:3, 3]) @ Js[3:]  # velocity of the tool point: v + ω × p
        th = th + np.linalg.solve(Jp, err)
    raise SingularConfigurationError(f"_tip_ik: the fingertip cannot reach {target} from {theta0}")


def planar_box_scene(
    *,
    mass: float = 0.1,
    size: ArrayLike = (0.06, 0.04, 0.04),
    mu: float = 1.0,
    tip_radius: float = 0.008,
    lengths: tuple[float, float] = (0.06, 0.05),
    link_masses: tuple[float, float] = (0.05, 0.03),
    depth: float = 1e-5,
    solref: ArrayLike = (0.005, 1.0),
    solimp: ArrayLike = (0.99, 0.999, 0.001, 0.5, 2.0),
    impratio: float = 10.0,
    timestep: float = 1e-3,
    noslip_iterations: int = 0,
) -> GraspScene:
    r"""Two planar 2R fingers squeezing a box in the vertical plane (MLS's planar two-finger grasp).

    The palm frame has gravity along −y. A box of ``size`` (x, y, and a thickness z for its inertia and geometry;
    100 g by default) sits with its centre at (0, 0.05) on planar joints (slide x, slide y, hinge z); the fingers
    (:func:`handdyn.planar_chain` links of 6 and 5 cm, 50 and 30 g, rods) are based at (∓0.06, −0.02) and touch
    the middle of the left and right faces with fingertip spheres of radius ``tip_radius`` at the tool points,
    sunk ``depth`` metres into the faces. Point contacts with friction μ (condim 3, elliptic cone).

    Parameters
    ----------
    solref, solimp, impratio, timestep, noslip_iterations
        MuJoCo's contact options (defaults: a 5 ms critically damped contact, impedance 0.99–0.999, impratio 10,
        1 ms steps, no noslip).
    """
    from ..systems.grasps import _ik_2r

    sz = as_array(size, "size", (3,), batch=False)
    a, b = sz[0] / 2, sz[1] / 2
    body = RigidBody.box(mass, sz)
    g_po = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.05], [0.0, 0.0, 1.0]])
    fingers, thetas = [], []
    for side, base_x, elbow, label in ((-1.0, -0.06, 1.0, "left"), (1.0, 0.06, -1.0, "right")):
        ch = planar_chain(lengths, link_masses, name=f"{label} finger")
        ch = place_chain(ch, make_se3(np.eye(3), [base_x, -0.02, 0.0]))
        target = np.array([side * (a + tip_radius - depth), 0.05]) - np.array([base_x, -0.02])
        thetas.append(np.array(_ik_2r(float(target[0]), float(target[1]), lengths[0], lengths[1], elbow)))
        fingers.append(ch)
    fset = ChainSet(fingers, gravity=np.array([0.0, -9.81, 0.0]))
    theta = np.concatenate(thetas)
    tips = BoxFingertips([a, b], ["-x", "+x"], tip_radius)
    hand = _hand_from_tips(fset, tips, theta, g_po, body, mu, fset.gravity, "planar two-finger box grasp")
    plant = mujoco_plant(fset, theta=theta, body=body, object_size=sz, g_po=g_po, object_joint="planar",
                         tip_radius=tip_radius, link_radius=0.006,
                         **_contact_options(mu, solref, solimp, impratio, timestep, noslip_iterations))
    return GraspScene("planar two-finger box grasp", plant, hand, tips, theta, g_po)


def planar_ball_scene(
    *,
    mass: float = 0.1,
    radius: float = 0.03,
    mu: float = 1.0,
    tip_radius: float = 0.008,
    lengths: tuple[float, float] = (0.06, 0.05),
    link_masses: tuple[float, float] = (0.05, 0.03),
    depth: float = 1e-5,
    solref: ArrayLike = (0.005, 1.0),
    solimp: ArrayLike = (0.99, 0.999, 0.001, 0.5, 2.0),
    impratio: float = 10.0,
    timestep: float = 1e-3,
    noslip_iterations: int = 0,
) -> GraspScene:
    r"""Two planar 2R fingers squeezing a ball in the vertical plane: :func:`planar_box_scene` with the box replaced
    by a solid ball of ``radius`` (3 cm, 100 g by default) on the same planar joints, touched at the ends of its
    horizontal diameter. The contacts are estimated by :class:`SphereFingertips` (planar: the ball's section is a
    disc), whose normals turn in the object frame as the tips roll.
    """
    from ..systems.grasps import _ik_2r

    R = float(radius)
    if not (np.isfinite(R) and R > 0):
        raise InputError(f"radius: expected a positive ball radius, got {radius!r}")
    body = RigidBody.sphere(mass, R)
    g_po = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.05], [0.0, 0.0, 1.0]])
    fingers, thetas = [], []
    for side, base_x, elbow, label in ((-1.0, -0.06, 1.0, "left"), (1.0, 0.06, -1.0, "right")):
        ch = planar_chain(lengths, link_masses, name=f"{label} finger")
        ch = place_chain(ch, make_se3(np.eye(3), [base_x, -0.02, 0.0]))
        target = np.array([side * (R + tip_radius - depth), 0.05]) - np.array([base_x, -0.02])
        thetas.append(np.array(_ik_2r(float(target[0]), float(target[1]), lengths[0], lengths[1], elbow)))
        fingers.append(ch)
    fset = ChainSet(fingers, gravity=np.array([0.0, -9.81, 0.0]))
    theta = np.concatenate(thetas)
    tips = SphereFingertips(R, tip_radius, k=2, planar=True)
    hand = _hand_from_tips(fset, tips, theta, g_po, body, mu, fset.gravity, "planar two-finger ball grasp")
    plant = mujoco_plant(fset, theta=theta, body=body, object_shape="sphere", object_size=R, g_po=g_po,
                         object_joint="planar", tip_radius=tip_radius, link_radius=0.006,
                         **_contact_options(mu, solref, solimp, impratio, timestep, noslip_iterations))
    return GraspScene("planar two-finger ball grasp", plant, hand, tips, theta, g_po)


def trifinger_box_scene(
    *,
    mass: float = 0.1,
    size: ArrayLike = (0.06, 0.08, 0.06),
    mu: float = 1.0,
    tip_radius: float = 0.01,
    spread: float = 0.02,
    height: float = 0.04,
    depth: float = 1e-5,
    solref: ArrayLike = (0.005, 1.0),
    solimp: ArrayLike = (0.99, 0.999, 0.001, 0.5, 2.0),
    impratio: float = 10.0,
    timestep: float = 1e-3,
    noslip_iterations: int = 0,
) -> GraspScene:
    r"""Three TriFinger fingers (``finger_edu``, 3 joints, its URDF's link inertias) holding a box, one opposing two.

    The box (``size``, 100 g) has its centre at (0, 0, ``height``) in the palm frame (gravity −z) on a free joint.
    Finger 0 touches the middle of the +x face; fingers 1 and 2 the −x face at y = ±``spread``; all at the box's
    mid-height. Each finger hangs from above in the vertical plane just outside its face (bases turned by ±90°
    about z, the knees of fingers 1 and 2 pointing apart) and pushes along the face normal with its first joint.
    Fingertip spheres of radius ``tip_radius`` at the tool points, sunk ``depth`` into the faces; point contacts
    with friction μ. J_h is 9 × 9. MuJoCo options as :func:`planar_box_scene`.
    """
    sz = as_array(size, "size", (3,), batch=False)
    half = sz / 2
    body = RigidBody.box(mass, sz)
    g_po = make_se3(np.eye(3), [0.0, 0.0, height])
    f = _finger_edu()
    nominal = np.array([0.0, 0.7, -1.4])
    specs = [  # (base yaw, tip target, knee)
        (np.pi / 2, np.array([half[0] + tip_radius - depth, 0.0, height]), 1.0),
        (-np.pi / 2, np.array([-half[0] - tip_radius + depth, spread, height]), 1.0),
        (-np.pi / 2, np.array([-half[0] - tip_radius + depth, -spread, height]), -1.0),
    ]
    fingers, thetas = [], []
    for yaw, target, knee in specs:
        R = exp_so3([0.0, 0.0, yaw])
        q0 = knee * nominal
        tip0 = forward_kinematics(f, q0)[:3, 3]
        base = target - R @ tip0  # the nominal posture reaches the target; IK polishes nothing but rounding
        ch = place_chain(f, make_se3(R, base))
        thetas.append(_tip_ik(ch, target, q0))
        fingers.append(ch)
    fset = ChainSet(fingers, gravity=np.array([0.0, 0.0, -9.81]))
    theta = np.concatenate(thetas)
    tips = BoxFingertips(half, ["+x", "-x", "-x"], tip_radius)
    hand = _hand_from_tips(fset, tips, theta, g_po, body, mu, fset.gravity, "TriFinger box grasp")
    plant = mujoco_plant(fset, theta=theta, body=body, object_size=sz, g_po=g_po, tip_radius=tip_radius,
                         link_radius=0.008, **_contact_options(mu, solref, solimp, impratio, timestep,
                                                                noslip_iterations))
    return GraspScene("TriFinger box grasp", plant, hand, tips, theta, g_po)


def trifinger_ball_scene(
    *,
    mass: float = 0.1,
    radius: float = 0.035,
    mu: float = 1.0,
    tip_radius: float = 0.01,
    azimuths: ArrayLike = (0.0, 120.0, 240.0),
    height: float = 0.05,
    depth: float = 1e-5,
    solref: ArrayLike = (0.005, 1.0),
    solimp: ArrayLike = (0.99, 0.999, 0.001, 0.5, 2.0),
    impratio: float = 10.0,
    timestep: float = 1e-3,
    noslip_iterations: int = 0,
) -> GraspScene:
    r"""Three TriFinger fingers (``finger_edu``) holding a solid ball (``radius``, ``mass``) on a free joint.

    The ball's centre is at (0, 0, ``height``) in the palm frame (gravity −z); finger *i* touches its equator at
    the azimuth ``azimuths[i]`` (degrees from the palm's x axis; default 120° apart, the TriFinger's own layout).
    Each finger hangs from above in the vertical plane tangent to the ball at its contact (base turned by
    azimuth + 90° about z, so that its first joint pushes along the contact normal, as in
    :func:`trifinger_box_scene`), its knee pointing along the tangent. Fingertip spheres of radius
    ``tip_radius`` at the tool points, sunk ``depth`` into the ball; point contacts with friction μ, re-estimated by
    :class:`SphereFingertips`. MuJoCo options as :func:`planar_box_scene`.
    """
    R = float(radius)
    if not (np.isfinite(R) and R > 0):
        raise InputError(f"radius: expected a positive ball radius, got {radius!r}")
    az = np.radians(as_array(azimuths, "azimuths", (3,), batch=False))
    body = RigidBody.sphere(mass, R)
    g_po = make_se3(np.eye(3), [0.0, 0.0, height])
    f = _finger_edu()
    nominal = np.array([0.0, 0.7, -1.4])
    fingers, thetas = [], []
    for a in az:
        u = np.array([np.cos(a), np.sin(a), 0.0])
        target = np.array([0.0, 0.0, height]) + (R + tip_radius - depth) * u
        Rb = exp_so3([0.0, 0.0, a + np.pi / 2])
        tip0 = forward_kinematics(f, nominal)[:3, 3]
        ch = place_chain(f, make_se3(Rb, target - Rb @ tip0))
        thetas.append(_tip_ik(ch, target, nominal))
        fingers.append(ch)
    fset = ChainSet(fingers, gravity=np.array([0.0, 0.0, -9.81]))
    theta = np.concatenate(thetas)
    tips = SphereFingertips(R, tip_radius, k=3)
    hand = _hand_from_tips(fset, tips, theta, g_po, body, mu, fset.gravity, "TriFinger ball grasp")
    plant = mujoco_plant(fset, theta=theta, body=body, object_shape="sphere", object_size=R, g_po=g_po,
                         tip_radius=tip_radius, link_radius=0.008,
                         **_contact_options(mu, solref, solimp, impratio, timestep, noslip_iterations))
    return GraspScene("TriFinger ball grasp", plant, hand, tips, theta, g_po)


def _finger_edu() -> Chain:
    from ..chains import chain_from_urdf, finger_edu_urdf

    return chain_from_urdf(finger_edu_urdf(), tip="finger_tip_link")


# ------------------------------------------------------------------------------------------ the run
@dataclass(frozen=True)
class RunEvent:
    """Something that happened at one tick of a run: ``kind`` is ``"infeasible"`` (the controller's cone program),
    ``"lost contact"``, ``"singular"`` (J_h) or ``"dropped"``."""

    time: float
    kind: str
    message: str


@dataclass(eq=False)
class GraspRun:
    r"""The log of a closed-loop run (one row per tick, time t < 0 while settling) and its summary.

    Attributes
    ----------
    scene : str
        The controller's hand name (or the ``name`` given to :func:`run_grasp`).
    t : ndarray (T,)
        Time (s); the trajectory starts at 0.
    g_po, g_d : ndarray (T, 4, 4) (planar (T, 3, 3))
        Measured and desired object poses.
    position_error, orientation_error : ndarray (T,)
        ‖p − p_d‖ (m) and the angle of :math:`R_d^TR` (rad).
    f_mujoco : ndarray (T, Σm)
        MuJoCo's contact forces in the MLS contact frames ``tips`` estimates at the tick (force the finger applies
        to the object; planar: the in-plane (f_t, f_n) of each contact): the controller's frames when it
        re-estimates them; with frozen contacts (``update_contacts=False``) still the true frames, so that the
        margins are those of the true cones.
    f_mujoco_3d : ndarray (T, k, 3)
        All three components in the (lifted) contact frames (planar: (f_t, f_n, f_z)).
    f_predicted : ndarray (T, Σm)
        :attr:`GraspController.contact_forces` of the same tick (same state, same torques), in the controller's
        contact frames (with frozen contacts not those of ``f_mujoco``, nor then is ``max_force_error`` a
        comparison of the same components).
    margin_mujoco, margin_predicted : ndarray (T, k)
        Cone margins 1 − ‖f_t‖/(μ f_n) (NaN where a finger has no contact).
    active : ndarray of bool (T, k)
        MuJoCo reports a contact between the finger and the object.
    gap : ndarray (T, k)
        The estimated signed distance between each fingertip sphere and the object (negative: sunk in).
    slip : ndarray (T, k)
        Accumulated slip distance ∫‖v_t‖dt since the trajectory started (0 while settling), m.
    slip_displacement : ndarray (T, k, 3)
        ∫v_t dt since the start of the trajectory (palm frame).
    tau : ndarray (T, N)
        Torques the controller commanded (without the bias).
    internal_force : ndarray (T, Σm)
        The internal part :math:`P_Nf` of MuJoCo's contact forces (:math:`P_N = I - G^+G` of the tick's contacts).
    internal_command : ndarray (T, Σm)
        :attr:`GraspController.commanded_internal_force` (method 2: f_d; method 1: P_N f of the cone program).
    contact_points : ndarray (T, k, 3)
        The estimated contact points in object coordinates (planar: z = 0): they move as the fingertips roll.
    events : list of RunEvent
    dropped : bool
        The position error exceeded ``drop_distance`` (settling included); ``drop_time`` when (else None).
    mu : ndarray (k,)
        The friction coefficients of the margins.
    row_offsets : tuple of int
        Where each contact's components start in the (Σm,) force vectors.
    seconds : float
        Wall-clock time of the run.
    theta, dtheta : ndarray (T, N)
        The measured joint angles and velocities the controller got at each tick (before MuJoCo's step).
    Vb_po : ndarray (T, 6) (planar (T, 3))
        The measured object body twist of each tick (the pose is ``g_po``).
    """

    scene: str
    t: FloatArray
    g_po: FloatArray
    g_d: FloatArray
    position_error: FloatArray
    orientation_error: FloatArray
    f_mujoco: FloatArray
    f_mujoco_3d: FloatArray
    f_predicted: FloatArray
    margin_mujoco: FloatArray
    margin_predicted: FloatArray
    active: np.ndarray
    gap: FloatArray
    slip: FloatArray
    slip_displacement: FloatArray
    tau: FloatArray
    events: list[RunEvent]
    dropped: bool
    drop_time: float | None
    mu: FloatArray
    row_offsets: tuple[int, ...]
    internal_force: FloatArray
    internal_command: FloatArray
    contact_points: FloatArray
    seconds: float = 0.0
    theta: FloatArray = field(default_factory=lambda: np.zeros((0, 0)))
    dtheta: FloatArray = field(default_factory=lambda: np.zeros((0, 0)))
    Vb_po: FloatArray = field(default_factory=lambda: np.zeros((0, 0)))

    @property
    def after(self) -> np.ndarray:
        """Mask of the ticks after settling (t ≥ 0)."""
        return self.t >= 0

    @property
    def rms_position(self) -> float:
        """RMS position error after settling (m)."""
        e = self.position_error[self.after]
        return float(np.sqrt(np.mean(e**2))) if e.size else np.nan

    @property
    def rms_orientation(self) -> float:
        """RMS orientation error after settling (rad)."""
        e = self.orientation_error[self.after]
        return float(np.sqrt(np.mean(e**2))) if e.size else np.nan

    @property
    def max_slip(self) -> FloatArray:
        """Largest accumulated slip distance at each contact after settling (k,), m."""
        s = self.slip[self.after]
        return s.max(axis=0) if s.size else np.full(self.slip.shape[1], np.nan)

    @property
    def max_slip_displacement(self) -> FloatArray:
        """Largest ‖∫v_t dt‖ at each contact after settling (k,), m."""
        s = np.linalg.norm(self.slip_displacement[self.after], axis=-1)
        return s.max(axis=0) if s.size else np.full(self.slip.shape[1], np.nan)

    @property
    def min_margin(self) -> float:
        """Smallest cone margin of MuJoCo's contact forces after settling (−inf if a contact was lost)."""
        m = self.margin_mujoco[self.after]
        return float(np.nanmin(np.where(np.isnan(m), -np.inf, m))) if m.size else np.nan

    @property
    def min_predicted_margin(self) -> float:
        m = self.margin_predicted[self.after]
        return float(np.nanmin(m)) if m.size else np.nan

    @property
    def max_force_error(self) -> float:
        """max over ticks after settling and components of |f_predicted − f_mujoco| (N)."""
        d = np.abs(self.f_predicted - self.f_mujoco)[self.after]
        return float(d.max()) if d.size else np.nan

    def summary(self) -> dict[str, Any]:
        """The summary numbers (SI units; angles also in degrees)."""
        return dict(scene=self.scene, rms_position=self.rms_position, rms_orientation=self.rms_orientation,
                    rms_orientation_deg=np.degrees(self.rms_orientation), max_slip=self.max_slip.tolist(),
                    max_slip_displacement=self.max_slip_displacement.tolist(), min_margin=self.min_margin,
                    min_predicted_margin=self.min_predicted_margin, max_force_error=self.max_force_error,
                    dropped=self.dropped, drop_time=self.drop_time,
                    events={k: sum(e.kind == k for e in self.events) for k in {e.kind for e in self.events}},
                    seconds=self.seconds)


def _margins(f3: FloatArray, mu: FloatArray, planar: bool) -> FloatArray:
    """1 − ‖f_t‖/(μ f_n) of (k, 3) forces in (lifted) contact frames."""
    if planar:
        ft = np.hypot(f3[:, 0], f3[:, 2])
        fn = f3[:, 1]
    else:
        ft = np.hypot(f3[:, 0], f3[:, 1])
        fn = f3[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        m = np.where(fn > 0, 1.0 - ft / (mu * np.where(fn > 0, fn, 1.0)), -np.inf)
    return m


def run_grasp(
    plant: MujocoPlant,
    controller: GraspController,
    trajectory: Trajectory,
    duration: float,
    *,
    tips: Fingertips,
    settle: float = 0.3,
    update_contacts: bool = True,
    measured_forces: bool | None = None,
    torque_bias: ArrayLike | Callable[[float, FloatArray, FloatArray], FloatArray] | None = None,
    drop_distance: float = 5e-3,
    stop_when_dropped: bool = True,
    name: str = "",
) -> GraspRun:
    r"""Run the grasp controller in closed loop on MuJoCo (module docstring) from the plant's current state.

    Parameters
    ----------
    plant : MujocoPlant
        At the initial state (e.g. :meth:`GraspScene.reset`).
    controller : GraspController
        For the plant's hand; its contacts are replaced every tick (``update_contacts``).
    trajectory : callable
        ``t`` (M,) ↦ (g_d, V^b_d, V̇^b_d), vectorised (e.g. :func:`object_trajectory`); evaluated on the whole time
        grid before the run; before t = 0 it should hold the start pose (the minimum-jerk scalings do).
    duration : float
        Seconds after settling.
    tips : BoxFingertips or SphereFingertips
        The contact geometry for re-estimating the contact frames (and for the true contact frames in which
        MuJoCo's forces and their cone margins are logged, also when the controller's are frozen).
    settle : float
        Seconds before t = 0 during which the controller holds trajectory(0) (contacts settle into MuJoCo's soft
        contact); summaries count only t ≥ 0, and the slip meter starts at t = 0.
    update_contacts : bool
        Re-estimate the contact frames every tick (``False``: frozen at the initial ones).
    measured_forces : bool, optional
        Pass MuJoCo's contact forces of the previous tick to the controller (method 2); default: when the
        controller's method is ``"feedback"``.
    torque_bias : array-like (N,) or callable, optional
        A joint torque added to the plant's input, unknown to the controller (e.g. to show that method 2 rejects
        an unmodelled squeeze): constant, or ``torque_bias(t, theta, g_po)`` evaluated every tick at the measured
        state.
    drop_distance : float
        Position error (m) beyond which the object counts as dropped.
    stop_when_dropped : bool
        End the run at the tick it is dropped (the arrays are then shorter).

    Returns
    -------
    GraspRun
    """
    import time as _time

    import mujoco

    hand = controller.hand
    if hand.k != tips.k or hand.planar != tips.planar:
        raise InputError(f"tips: expected {hand.k} {'planar ' if hand.planar else ''}fingertips for the "
                         f"controller's hand, got {tips.k} {'planar' if tips.planar else 'spatial'}")
    if plant.k != hand.k or plant.n != hand.n:
        raise InputError(f"plant: expected {hand.k} fingers with {hand.n} joints, got {plant.k} and {plant.n}")
    if hand.planar != plant.planar_object:
        raise InputError("plant: a planar hand needs a plant built with object_joint='planar' (and vice versa)")
    if not (np.isfinite(duration) and duration > 0):
        raise InputError(f"duration: expected a positive number of seconds, got {duration!r}")
    if not (np.isfinite(settle) and settle >= 0):
        raise InputError(f"settle: expected a number of seconds >= 0, got {settle!r}")
    bias_fn = torque_bias if callable(torque_bias) else None
    bias = np.zeros(hand.n)
    if torque_bias is not None and not callable(torque_bias):
        bias = as_array(torque_bias, "torque_bias", (hand.n,), batch=False)
        check_finite(bias, "torque_bias")
    feedback = controller.method == "feedback" if measured_forces is None else bool(measured_forces)
    dt = plant.timestep
    n_settle = round(settle / dt)
    n_total = n_settle + round(duration / dt)
    t: FloatArray = np.asarray((np.arange(n_total) - n_settle) * dt, dtype=np.float64)
    g_d, V_d, dV_d = trajectory(t)
    k, m, N = hand.k, hand.m, hand.n
    planar = hand.planar
    mu = np.array([c.mu for c in hand.contacts])
    offs = hand.row_offsets
    pose_shape = hand.pose_shape
    log = dict(
        g_po=np.zeros((n_total,) + pose_shape), pos=np.zeros(n_total), rot=np.zeros(n_total),
        f_mj=np.zeros((n_total, m)), f_mj3=np.zeros((n_total, k, 3)), f_pred=np.zeros((n_total, m)),
        m_mj=np.full((n_total, k), np.nan), m_pred=np.full((n_total, k), np.nan),
        active=np.zeros((n_total, k), dtype=bool), gap=np.zeros((n_total, k)), slip=np.zeros((n_total, k)),
        slip_d=np.zeros((n_total, k, 3)), tau=np.zeros((n_total, N)), f_int=np.zeros((n_total, m)),
        f_int_cmd=np.zeros((n_total, m)), points=np.zeros((n_total, k, 3)), theta=np.zeros((n_total, N)),
        dtheta=np.zeros((n_total, N)), V=np.zeros((n_total, hand.dim)),
    )
    events: list[RunEvent] = []
    n_events = len(controller.events)
    meter = SlipMeter(plant)
    model, data = plant.model, plant.data
    fingers = hand.fingers
    f_prev: FloatArray | None = None
    dropped, drop_time = False, None
    lost = np.zeros(k, dtype=bool)
    PN = np.eye(m) - np.linalg.pinv(hand.G) @ hand.G
    start = _time.perf_counter()
    last = n_total
    for j in range(n_total):
        theta = data.qpos[plant.finger_qpos].copy()
        dtheta = data.qvel[plant.finger_dof].copy()
        g_po, V = plant.object_state()
        qvel = data.qvel.copy()
        g_oc, g_tc, gap = tips.frames(fingers, theta, g_po)
        try:
            if update_contacts:
                controller.update_contacts(np.asarray(g_oc), g_tc, check=False)  # a new grasp state, no model
                G = controller.grasp.G
                PN = np.eye(m) - np.linalg.pinv(G) @ G
            tau = controller.torques(theta, dtheta, g_po, V, g_d[j], V_d[j], dV_d[j],
                                     f_measured=f_prev if feedback else None, dt=dt if feedback else None,
                                     check=False)
        except HanddynError as exc:
            kind = "singular" if isinstance(exc, SingularConfigurationError) else "controller error"
            events.append(RunEvent(float(t[j]), kind, f"{type(exc).__name__}: {exc}"))
            last = j
            break
        for ev in controller.events[n_events:]:
            events.append(RunEvent(float(t[j]), ev.kind, ev.message))
        n_events = len(controller.events)
        if bias_fn is not None:
            bias = as_array(bias_fn(float(t[j]), theta, g_po), "torque_bias", (N,), batch=False)
        plant.set_torques(tau + bias)
        mujoco.mj_step(model, data)
        if not np.all(np.isfinite(data.qacc)) or data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number:
            events.append(RunEvent(float(t[j]), "unstable", "MuJoCo reports a bad acceleration (unstable plant)"))
            last = j
            break
        # MuJoCo's forces of this step: computed at the state and torques above
        R_pc = _lift(g_po, planar)[:3, :3] @ (_lift_frames(g_oc) if planar else g_oc)[:, :3, :3]  # true frames
        fc = plant.finger_contacts(frames=R_pc)
        f3 = fc.force_c
        f_mls = np.concatenate([f3[i, :2] if planar else f3[i] for i in range(k)])
        if t[j] >= 0 and j > 0 and t[j - 1] < 0:
            meter = SlipMeter(plant)
        if t[j] >= 0:
            meter.update(dt, qvel)
        fpred = controller.contact_forces
        f_pred3 = np.zeros((k, 3))
        for i in range(k):
            seg = fpred[offs[i]:offs[i + 1]]
            f_pred3[i, : seg.size] = seg
        # tracking errors
        if planar:
            pos = float(np.linalg.norm(g_po[:2, 2] - g_d[j][:2, 2]))
            ang = abs(float(np.arctan2(g_po[1, 0], g_po[0, 0]) - np.arctan2(g_d[j][1, 0], g_d[j][0, 0])))
            ang = min(ang, 2 * np.pi - ang)
        else:
            pos = float(np.linalg.norm(g_po[:3, 3] - g_d[j][:3, 3]))
            Re = g_d[j][:3, :3].T @ g_po[:3, :3]  # angle = atan2(sin, cos): accurate at every angle
            sin = 0.5 * float(np.linalg.norm([Re[2, 1] - Re[1, 2], Re[0, 2] - Re[2, 0], Re[1, 0] - Re[0, 1]]))
            ang = float(np.arctan2(sin, 0.5 * (float(np.trace(Re)) - 1.0)))
        log["g_po"][j] = g_po
        log["pos"][j], log["rot"][j] = pos, ang
        log["f_mj"][j], log["f_mj3"][j], log["f_pred"][j] = f_mls, f3, fpred
        log["m_mj"][j] = np.where(fc.active, _margins(f3, mu, planar), np.nan)
        log["m_pred"][j] = _margins(f_pred3, mu, planar)
        log["active"][j], log["gap"][j] = fc.active, gap
        log["slip"][j], log["slip_d"][j] = meter.distance, meter.displacement
        log["tau"][j] = tau
        log["theta"][j], log["dtheta"][j], log["V"][j] = theta, dtheta, V
        log["f_int"][j] = PN @ f_mls
        log["f_int_cmd"][j] = controller.commanded_internal_force
        if planar:
            log["points"][j, :, :2] = g_oc[:, :2, 2]
        else:
            log["points"][j] = g_oc[:, :3, 3]
        for i in map(int, np.flatnonzero(~fc.active & ~lost)):
            events.append(RunEvent(float(t[j]), "lost contact", f"finger {int(i)} lost contact with the object"))
        lost = ~fc.active
        f_prev = f_mls
        if pos > drop_distance and not dropped:
            dropped, drop_time = True, float(t[j])
            events.append(RunEvent(float(t[j]), "dropped", f"position error {pos * 1e3:.3g} mm > "
                                                           f"{drop_distance * 1e3:.3g} mm"))
            if stop_when_dropped:
                last = j + 1
                break
    seconds = _time.perf_counter() - start
    sl = slice(0, last)
    return GraspRun(
        scene=name or hand.name, t=t[sl], g_po=log["g_po"][sl], g_d=np.asarray(g_d)[sl],
        position_error=log["pos"][sl], orientation_error=log["rot"][sl], f_mujoco=log["f_mj"][sl],
        f_mujoco_3d=log["f_mj3"][sl], f_predicted=log["f_pred"][sl], margin_mujoco=log["m_mj"][sl],
        margin_predicted=log["m_pred"][sl], active=log["active"][sl], gap=log["gap"][sl], slip=log["slip"][sl],
        slip_displacement=log["slip_d"][sl], tau=log["tau"][sl], events=events, dropped=dropped,
        drop_time=drop_time, mu=mu, row_offsets=tuple(offs), internal_force=log["f_int"][sl],
        internal_command=log["f_int_cmd"][sl], contact_points=log["points"][sl], seconds=seconds,
        theta=log["theta"][sl], dtheta=log["dtheta"][sl], Vb_po=log["V"][sl],
    )


r"""Contact estimators: the contact frames of fingertip spheres re-estimated from the measured geometry (the joint
angles and the object pose), as the grasp runner hands them to :meth:`GraspController.update_contacts` every tick.

:class:`BoxFingertips`: a fingertip sphere rolling on a face of a box touches it at the point of the face nearest
the sphere's centre, with the face's inward normal; :class:`SphereFingertips`: on a ball, on the line of centres,
with the radial normal, which turns in the object frame as the tip rolls. The finger-side frame
:math:`g_{t_ic_i} = g_{pt_i}(\theta)^{-1}g_{po}g_{oc_i}` has the same orientation as the object side.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array, as_scalar, check_finite, check_instance, check_pose
from ..chains import ChainSet, forward_kinematics
from ..errors import InputError, ShapeError, SingularConfigurationError
from ..lie import inv_se3

__all__ = ["BoxFingertips", "SphereFingertips"]

_AXES = {"x": 0, "y": 1, "z": 2}


# ------------------------------------------------------------------------------------------ contact geometry
def _face(face: str, planar: bool) -> tuple[int, float]:
    if not isinstance(face, str) or len(face) != 2 or face[0] not in "+-" or face[1] not in _AXES:
        raise InputError(f"faces: expected names like '+x' or '-y', got {face!r}")
    axis = _AXES[face[1]]
    if planar and axis == 2:
        raise InputError(f"faces: a planar box has no face {face!r} (only ±x, ±y)")
    return axis, 1.0 if face[0] == "+" else -1.0


class _Fingertips:
    """What both fingertip models share: spheres whose centres sit at ``tip_offsets`` in the tool frames."""

    tip_offsets: FloatArray

    def centres(self, fingers: ChainSet, theta: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Tool frames g_pt (k, 4, 4) and sphere centres (k, 3) in the palm frame at the joint angles θ."""
        check_instance(fingers, ChainSet, "fingers")
        g_pt = forward_kinematics(fingers, as_array(theta, "theta")).reshape(-1, 4, 4)
        c = np.einsum("kij,kj->ki", g_pt[:, :3, :3], self.tip_offsets) + g_pt[:, :3, 3]
        return g_pt, c


@dataclass(frozen=True, eq=False, init=False)
class BoxFingertips(_Fingertips):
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
        h = as_array(half_extents, "half_extents")
        if h.shape not in ((2,), (3,)) or not np.all(np.isfinite(h)) or np.any(h <= 0):
            raise InputError(f"half_extents: expected 2 or 3 positive half side lengths, got {half_extents!r}")
        planar = h.shape == (2,)
        fs = tuple(faces)
        k = len(fs)
        if k == 0:
            raise InputError("faces: expected one face per finger, got none")
        r_in = as_array(radii, "radii")
        if r_in.shape not in ((), (k,)):
            raise ShapeError(f"radii: expected a number or shape ({k},) (one per face), got shape {r_in.shape}")
        r = np.broadcast_to(r_in, (k,)).copy()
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
        g = _pose(g_po, self.planar)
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
        g = _pose(g_po, self.planar)
        if self.planar:
            R = np.eye(3)
            R[:2, :2] = g[:2, :2]
        else:
            R = g[:3, :3]
        return R @ self._R_oc


@dataclass(frozen=True, eq=False, init=False)
class SphereFingertips(_Fingertips):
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
        R = as_scalar(radius, "radius", finite=False) if np.ndim(radius) == 0 else np.nan
        if not (np.isfinite(R) and R > 0):
            raise InputError(f"radius: expected a positive ball radius, got {radius!r}")
        r_in = as_array(radii, "radii")
        if k is None and r_in.shape == (0,):
            raise InputError("radii: expected one radius per finger, got an empty array")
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
        g4 = _lift(_pose(g_po, self.planar), self.planar)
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


def _pose(g_po: ArrayLike, planar: bool) -> FloatArray:
    """The object pose argument of the fingertip models, checked: (3, 3) in SE(2) if planar, else (4, 4) in SE(3)."""
    g = as_array(g_po, "g_po", (3, 3) if planar else (4, 4), batch=False)
    check_pose(g, "g_po", planar)
    return g


def _lift(g: FloatArray, planar: bool) -> FloatArray:
    if not planar:
        return g
    g4 = np.eye(4)
    g4[:2, :2], g4[:2, 3] = g[:2, :2], g[:2, 2]
    return g4


Fingertips = BoxFingertips | SphereFingertips

r"""MuJoCo as an independent plant for handdyn models: MJCF from POE chains, state and force conventions.

:func:`mjcf_chain` writes the body tree of a :class:`~handdyn.Chain`, :func:`mjcf_hand` a whole hand (chains under
one palm body, a free object, contact geoms and optional contact-as-constraint equalities), and
:func:`mujoco_plant` compiles it into a :class:`MujocoPlant`: the MuJoCo model and data with index maps and the
conversions between MuJoCo's quantities and handdyn's (MLS) ones. Nothing here imports MuJoCo until it is used.

Conventions verified by the tests (``tests/test_mujoco_bridge.py``)
-------------------------------------------------------------------
*Chains.* Link *i* is a body at :math:`g_{l_{i-1}l_i}(0) = g_{sl_{i-1}}(0)^{-1}g_{sl_i}(0)` in its parent (the palm
for i = 1), with its joint axis from :math:`\mathrm{Ad}^{-1}_{g_{sl_i}(0)}\xi_i`. MuJoCo then places the body at
:math:`g_{sl_{i-1}}(\theta)\,g_{l_{i-1}l_i}(0)\,e^{\hat\xi^{l}_i\theta_i}`, which equals MLS (4.14)
:math:`e^{\hat\xi_1\theta_1}\cdots e^{\hat\xi_i\theta_i}g_{sl_i}(0)`. MuJoCo's ``qpos``/``qvel`` of the finger
joints are θ and θ̇ in handdyn's stacked order (index maps ``finger_qpos``, ``finger_dof``); ``mj_fullM`` is M(θ)
and ``qfrc_bias`` is C(θ, θ̇)θ̇ + N(θ) (gravity; damping is in ``qfrc_passive``).

*Free object.* ``qpos`` = (p_wo, quaternion (w, x, y, z) of R_wo) of the body frame *o* (at the centre of mass);
``qvel`` = (ṗ_wo in the world frame, ω in the body frame). The MLS body twist is therefore

.. math:: V^b_{po} = (R_{wo}^T \dot p_{wo},\ \omega^b), \qquad
          \dot V^b_{po} = (R_{wo}^T \ddot p_{wo} - \omega^b\times v^b,\ \dot\omega^b),

the second from :math:`v^b = R^T\dot p` and :math:`\dot R^T = -\hat\omega^b R^T`; ``qacc`` = (p̈_wo, ω̇^b). A
generalised force on the free joint, ``qfrc_*[object_dof]`` = (f_w, τ^b), is the body wrench
:math:`F^b = (R_{wo}^T f_w, \tau^b)` about the body origin (the power is :math:`f_w\cdot\dot p + \tau^b\cdot\omega^b`).
MuJoCo's world *w* and handdyn's palm frame *p* differ by the palm pose ``palm_pose`` = g_wp.

*Planar object* (``object_joint="planar"``, for planar grasps). Slide x, slide y and hinge z in the palm frame:
``qpos`` = (x, y, φ) of :math:`g_{po} = [R(φ), (x, y)]`, ``qvel`` = (ẋ, ẏ, φ̇), so the planar body twist is
:math:`V^b = (R(φ)^T(\dot x, \dot y), \dot φ)` and :math:`\dot v^b = R^T\ddot p + \dot φ\,(v^b_y, -v^b_x)`.

*Connect constraints.* For ``<connect site1="finger contact site" site2="object contact site">`` the constraint
residual is p_1 − p_2 (world), ``efc_J`` its Jacobian and ``qfrc_constraint = efc_Jᵀ efc_force``: the force acting on
body 2 (the object) at the contact point is :math:`-f_{efc}` in world coordinates. The force the finger applies to
the object in the MLS contact frame :math:`c_i` (axes of :math:`g_{po}g_{oc_i}`, z = inward normal) is

.. math:: f_{c_i} = -R_{wc_i}^T f_{efc,i}, \qquad R_{wc_i} = R_{wp}R_{po}R_{oc_i},

(f_1, f_2 tangential, f_3 normal, > 0 when pushing). For a weld the six rows are converted through the object's
columns of ``efc_Jᵀ efc_force`` (the generic path of :meth:`MujocoPlant.equality_wrenches`).

*Real contacts.* ``mj_contactForce`` returns the force in the contact frame, whose rows (``contact.frame``) are the
normal n (pointing from geom1 to geom2) and two tangents, (n, t_1, t_2) right-handed; the force geom1 applies to
geom2 is :math:`\mathrm{frame}^T r_{0:3}` (world). :meth:`MujocoPlant.finger_contacts` turns it into the force the
finger applies to the object, with the MLS frame z = inward normal into the object.

Soft constraints
----------------
MuJoCo's constraints are soft. For the active rows (Jacobian J, :math:`A = JM^{-1}J^T`, unconstrained acceleration
:math:`a_0 = J\ddot q_0 + \dot J\dot q`, reference :math:`a_{ref} = -b\,J\dot q - k\,d\,r` from solref), the
equality forces solve

.. math:: (A + R) f = a_{ref} - a_0, \qquad R = \frac{1 - d}{d}\,\mathrm{diag}(\hat A),

with d the impedance of solimp at the current violation (d = solimp[0] at r = 0, at most 0.9999) and
:math:`\hat A` MuJoCo's approximation of diag(A) (``efc_diagA``, from the bodies' inverse weights at ``qpos0``).
The ideal (hard) constraint has :math:`A f^* = a_{ref} - a_0`, so

.. math:: f - f^* = -(A + R)^{-1} R f^*, \qquad
          \frac{\|f - f^*\|}{\|f^*\|} \le \kappa = \|(A+R)^{-1}R\|_2 \approx \frac{1-d}{d}
          \frac{\max_i \hat A_{ii}}{\lambda_{\min}(A)},

and the accelerations differ by :math:`M^{-1}J^T(f - f^*)`; the constraint itself accelerates apart by
:math:`J\ddot q + \dot J\dot q - a_{ref} = -Rf`. :meth:`MujocoPlant.equality_error` computes κ, f and f* from
MuJoCo's own data, so a comparison with an ideal-constraint model can use ``rtol = κ`` (plus the solver
tolerance). With d = 0.9999, κ is of order 1e-4.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array, check_finite, check_se3
from ..chains import Chain, ChainSet, RigidBody, rigid_body_parameters
from ..errors import InputError, ShapeError, SingularConfigurationError, UnknownFrameError
from ..lie import adjoint, inv_se3

__all__ = [
    "EqualityError",
    "FingerContacts",
    "MujocoPlant",
    "PlantState",
    "SlipMeter",
    "body_acceleration_from_qacc",
    "free_joint_from_pose",
    "mjcf_chain",
    "mjcf_hand",
    "mujoco_plant",
    "pose_from_free_joint",
    "qacc_from_body_acceleration",
    "quat_to_rotation",
    "rotation_to_quat",
]

_AXIS_TOL = 1e-9  # a twist is taken as revolute/prismatic with a unit axis when it is so to this tolerance


def _mujoco() -> Any:
    import mujoco

    return mujoco


# ---------------------------------------------------------------------------------------- quaternions
def quat_to_rotation(q: ArrayLike) -> FloatArray:
    """Rotation matrices of unit quaternions (w, x, y, z), MuJoCo's order; shape (..., 4) → (..., 3, 3).

    The quaternion is normalised first (MuJoCo normalises ``qpos`` quaternions the same way).
    """
    q = as_array(q, "q", (4,))
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    if np.any(n < 1e-12):
        raise InputError("q: a zero quaternion has no rotation")
    w, x, y, z = np.moveaxis(q / n, -1, 0)
    R = np.empty(q.shape[:-1] + (3, 3))
    R[..., 0, 0] = 1 - 2 * (y * y + z * z)
    R[..., 0, 1] = 2 * (x * y - w * z)
    R[..., 0, 2] = 2 * (x * z + w * y)
    R[..., 1, 0] = 2 * (x * y + w * z)
    R[..., 1, 1] = 1 - 2 * (x * x + z * z)
    R[..., 1, 2] = 2 * (y * z - w * x)
    R[..., 2, 0] = 2 * (x * z - w * y)
    R[..., 2, 1] = 2 * (y * z + w * x)
    R[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def rotation_to_quat(R: ArrayLike) -> FloatArray:
    """Unit quaternions (w, x, y, z) with w ≥ 0 of rotation matrices, shape (..., 3, 3) → (..., 4).

    Shepperd's method: the largest of 1 + trace, 1 + 2R_ii − trace decides which component is computed from a
    square root, so the result has full precision for every rotation.
    """
    R = as_array(R, "R", (3, 3))
    batch = R.shape[:-2]
    Rf = R.reshape(-1, 3, 3)
    out = np.empty((Rf.shape[0], 4))
    tr = np.trace(Rf, axis1=1, axis2=2)
    d = np.stack([tr, Rf[:, 0, 0], Rf[:, 1, 1], Rf[:, 2, 2]], axis=1)
    case = np.argmax(np.stack([tr, 2 * Rf[:, 0, 0] - tr, 2 * Rf[:, 1, 1] - tr, 2 * Rf[:, 2, 2] - tr], axis=1), 1)
    for b in range(Rf.shape[0]):
        M = Rf[b]
        c = int(case[b])
        if c == 0:
            s = 2.0 * np.sqrt(1.0 + d[b, 0])
            q = [0.25 * s, (M[2, 1] - M[1, 2]) / s, (M[0, 2] - M[2, 0]) / s, (M[1, 0] - M[0, 1]) / s]
        elif c == 1:
            s = 2.0 * np.sqrt(max(1.0 + 2 * M[0, 0] - d[b, 0], 0.0))
            q = [(M[2, 1] - M[1, 2]) / s, 0.25 * s, (M[0, 1] + M[1, 0]) / s, (M[0, 2] + M[2, 0]) / s]
        elif c == 2:
            s = 2.0 * np.sqrt(max(1.0 + 2 * M[1, 1] - d[b, 0], 0.0))
            q = [(M[0, 2] - M[2, 0]) / s, (M[0, 1] + M[1, 0]) / s, 0.25 * s, (M[1, 2] + M[2, 1]) / s]
        else:
            s = 2.0 * np.sqrt(max(1.0 + 2 * M[2, 2] - d[b, 0], 0.0))
            q = [(M[1, 0] - M[0, 1]) / s, (M[0, 2] + M[2, 0]) / s, (M[1, 2] + M[2, 1]) / s, 0.25 * s]
        qa = np.array(q)
        out[b] = qa if qa[0] >= 0 else -qa
    out /= np.linalg.norm(out, axis=1, keepdims=True)
    return out.reshape(batch + (4,))


# ---------------------------------------------------------------------------------------- free joint
def free_joint_from_pose(g_wo: ArrayLike, Vb: ArrayLike | None = None) -> tuple[FloatArray, FloatArray]:
    r"""MuJoCo free-joint ``qpos`` (7,) and ``qvel`` (6,) of a body pose and MLS body twist.

    ``qpos`` = (p, quat(R)), ``qvel`` = (R v^b, ω^b): MuJoCo's free-joint velocity is the world-frame velocity of
    the body origin and the body-frame angular velocity.

    Parameters
    ----------
    g_wo : array-like, shape (..., 4, 4)
        Pose of the body frame in MuJoCo's world.
    Vb : array-like, shape (..., 6), optional
        :math:`V^b = (v^b, \omega^b)` (default zero).

    Returns
    -------
    qpos : ndarray, shape (..., 7)
    qvel : ndarray, shape (..., 6)
    """
    g = as_array(g_wo, "g_wo", (4, 4))
    check_se3(g, "g_wo")
    V = np.zeros(g.shape[:-2] + (6,)) if Vb is None else as_array(Vb, "Vb", (6,))
    batch = np.broadcast_shapes(g.shape[:-2], V.shape[:-1])
    g = np.broadcast_to(g, batch + (4, 4))
    V = np.broadcast_to(V, batch + (6,))
    qpos = np.concatenate([g[..., :3, 3], rotation_to_quat(g[..., :3, :3])], axis=-1)
    qvel = np.concatenate([np.einsum("...ij,...j->...i", g[..., :3, :3], V[..., :3]), V[..., 3:]], axis=-1)
    return qpos, qvel


def pose_from_free_joint(qpos: ArrayLike, qvel: ArrayLike | None = None) -> tuple[FloatArray, FloatArray]:
    """Body pose g_wo (..., 4, 4) and MLS body twist V^b = (Rᵀ ṗ, ω^b) (..., 6) of free-joint qpos/qvel.

    The inverse of :func:`free_joint_from_pose`.
    """
    qp = as_array(qpos, "qpos", (7,))
    g = np.zeros(qp.shape[:-1] + (4, 4))
    R = quat_to_rotation(qp[..., 3:])
    g[..., :3, :3] = R
    g[..., :3, 3] = qp[..., :3]
    g[..., 3, 3] = 1.0
    if qvel is None:
        return g, np.zeros(qp.shape[:-1] + (6,))
    qv = as_array(qvel, "qvel", (6,))
    V = np.concatenate([np.einsum("...ji,...j->...i", R, qv[..., :3]), qv[..., 3:]], axis=-1)
    return g, V


def body_acceleration_from_qacc(qpos: ArrayLike, qvel: ArrayLike, qacc: ArrayLike) -> FloatArray:
    r"""The MLS body acceleration :math:`\dot V^b` (..., 6) of a free joint's ``qacc`` = (p̈ world, ω̇ body).

    .. math:: \dot v^b = R^T\ddot p - \omega^b\times v^b,\quad v^b = R^T\dot p;\qquad \dot\omega^b = \dot\omega^b.
    """
    qp = as_array(qpos, "qpos", (7,))
    qv = as_array(qvel, "qvel", (6,))
    qa = as_array(qacc, "qacc", (6,))
    R = quat_to_rotation(qp[..., 3:])
    vb = np.einsum("...ji,...j->...i", R, qv[..., :3])
    lin = np.einsum("...ji,...j->...i", R, qa[..., :3]) - np.cross(qv[..., 3:], vb)
    return np.concatenate([lin, np.broadcast_to(qa[..., 3:], lin.shape)], axis=-1)


def qacc_from_body_acceleration(qpos: ArrayLike, Vb: ArrayLike, dVb: ArrayLike) -> FloatArray:
    r"""The free joint's ``qacc`` (..., 6) of a body twist V^b and body acceleration V̇^b:
    :math:`\ddot p = R(\dot v^b + \omega^b\times v^b)`, ω̇ unchanged (inverse of :func:`body_acceleration_from_qacc`)."""
    qp = as_array(qpos, "qpos", (7,))
    V = as_array(Vb, "Vb", (6,))
    dV = as_array(dVb, "dVb", (6,))
    R = quat_to_rotation(qp[..., 3:])
    lin = np.einsum("...ij,...j->...i", R, dV[..., :3] + np.cross(V[..., 3:], V[..., :3]))
    return np.concatenate([lin, np.broadcast_to(dV[..., 3:], lin.shape)], axis=-1)


def _planar_pose(g: ArrayLike, name: str) -> FloatArray:
    """A planar object pose as (4, 4): an SE(2) pose (3, 3), or an SE(3) pose turning about z only."""
    a = np.asarray(g, dtype=float)
    if a.shape == (3, 3):
        from .._validation import check_se2

        check_finite(a, name)
        check_se2(a, name)
        out = np.eye(4)
        out[:2, :2], out[:2, 3] = a[:2, :2], a[:2, 2]
        return out
    a = as_array(a, name, (4, 4), batch=False)
    check_se3(a, name)
    if abs(a[2, 2] - 1.0) > 1e-9:
        raise InputError(f"{name}: a planar object must turn about the palm's z axis only, got R_zz = {a[2, 2]:.6g}")
    return a


def _planar_coordinates(g4: FloatArray) -> tuple[float, float, float]:
    """(x, y, φ) of a planar pose (4, 4)."""
    return float(g4[0, 3]), float(g4[1, 3]), float(np.arctan2(g4[1, 0], g4[0, 0]))


# ------------------------------------------------------------------------------------------- MJCF text
def _f(x: ArrayLike) -> str:
    """Numbers as MJCF text with full round-trip precision."""
    return " ".join(repr(float(v)) for v in np.ravel(x))


def _posquat(g: FloatArray) -> str:
    return f'pos="{_f(g[:3, 3])}" quat="{_f(rotation_to_quat(g[:3, :3]))}"'


def _solattrs(solref: ArrayLike | None, solimp: ArrayLike | None, what: str) -> str:
    out = ""
    if solref is not None:
        r = as_array(solref, f"{what}solref", (2,), batch=False)
        check_finite(r, f"{what}solref")
        out += f' solref="{_f(r)}"'
    if solimp is not None:
        s = np.asarray(solimp, dtype=float).ravel()
        if s.size not in (3, 5) or not np.all(np.isfinite(s)):
            raise ShapeError(f"{what}solimp: expected 3 or 5 finite numbers (d0, dwidth, width[, mid, power]), got {s}")
        if not (0 < s[0] < 1 and 0 < s[1] < 1):
            raise InputError(f"{what}solimp: the impedances d0, dwidth must lie in (0, 1), got {s[:2]}")
        out += f' solimp="{_f(s)}"'
    return out


def _joint_axis(chain: Chain, i: int, g_sl0: FloatArray) -> tuple[str, FloatArray, FloatArray]:
    """Type, axis and position (in the link frame) of joint i; raises for twists MuJoCo cannot represent."""
    xi = adjoint(inv_se3(g_sl0)) @ chain.twists[i]
    v, w = xi[:3], xi[3:]
    nw = float(np.linalg.norm(w))
    if nw > _AXIS_TOL:
        if abs(nw - 1.0) > _AXIS_TOL:
            raise InputError(
                f"chain {chain.name!r}: twists[{i}] has |omega| = {nw:.6g}; a MuJoCo hinge turns by its joint angle, "
                "so the twist must have a unit axis (scale theta instead)"
            )
        pitch = float(w @ v)
        if abs(pitch) > _AXIS_TOL * max(1.0, float(np.linalg.norm(v))):
            raise InputError(
                f"chain {chain.name!r}: twists[{i}] is helical (pitch {pitch:.6g}); MuJoCo joints are revolute or "
                "prismatic only"
            )
        return "hinge", w, np.cross(w, v)  # the point of the axis nearest the link origin
    nv = float(np.linalg.norm(v))
    if abs(nv - 1.0) > _AXIS_TOL:
        raise InputError(f"chain {chain.name!r}: twists[{i}] is prismatic with |v| = {nv:.6g}; expected a unit axis")
    return "slide", v, np.zeros(3)


def mjcf_chain(
    chain: Chain,
    prefix: str,
    *,
    g_tc: ArrayLike | None = None,
    tip_radius: float | None = None,
    tip_offset: ArrayLike | None = None,
    link_radius: float | None = None,
    friction: ArrayLike = (1.0, 0.005, 0.0001),
    condim: int = 3,
    solref: ArrayLike | None = None,
    solimp: ArrayLike | None = None,
    damping: ArrayLike | None = None,
    armature: float = 0.0,
    contype: int = 1,
    conaffinity: int = 2,
    rgba: str = "0.7 0.7 0.75 1",
) -> str:
    r"""The MJCF body tree of an open chain, to be placed inside a body whose frame is the chain's base frame.

    Link *i* becomes the body ``{prefix}link{i+1}`` at :math:`g_{sl_{i-1}}(0)^{-1}g_{sl_i}(0)` in its parent, with
    a hinge (revolute twist, ‖ω‖ = 1, zero pitch) or slide (prismatic twist, ‖v‖ = 1) joint ``{prefix}j{i}`` whose
    axis and position are those of :math:`\mathrm{Ad}^{-1}_{g_{sl_i}(0)}\xi_i`, and an ``inertial`` with the link's
    mass, centre of mass and full inertia about it (:func:`handdyn.rigid_body_parameters`). The last link carries
    the site ``{prefix}tool`` at the tool frame :math:`g_{sl_n}(0)^{-1}g_{st}(0)` and, with ``g_tc``, the site
    ``{prefix}contact`` at the contact frame :math:`g_{st}(0)\,g_{tc}` of the finger side.

    Parameters
    ----------
    chain : Chain
    prefix : str
        Prefix of every name (e.g. ``"f0_"``).
    g_tc : array-like, shape (4, 4), optional
        Contact frame in the tool frame.
    tip_radius : float, optional
        Adds the collision sphere ``{prefix}tip`` of this radius at the tool frame (plus ``tip_offset``, in the
        tool frame), with ``friction`` (sliding, torsional, rolling), ``condim`` and contact ``solref``/``solimp``.
    link_radius : float, optional
        Adds capsules (for looks, no collisions) from each joint to the next, and to the tool frame.
    damping : array-like, shape (n,), optional
        Joint damping (default: the chain's own, ``chain.damping``, so that MuJoCo's dynamics is handdyn's).
    armature : float
        Rotor inertia added to every joint's diagonal of M (default 0, as in handdyn).
    contype, conaffinity : int
        Collision bit masks of the tip sphere (the default 1/2 with an object of 2/1 lets fingers touch the object
        and not each other).

    Returns
    -------
    str
        MJCF text of nested ``<body>`` elements.

    Raises
    ------
    InputError
        A helical or non-unit twist, or a massless link (MuJoCo needs mass and inertia on every moving body).
    """
    if not isinstance(chain, Chain):
        raise InputError(f"chain: expected a handdyn.Chain, got {type(chain).__name__}")
    n = chain.n
    damp = chain.damping if damping is None else as_array(damping, "damping", (n,), batch=False)
    if np.any(damp < 0) or not np.all(np.isfinite(damp)):
        raise InputError(f"damping: expected finite values >= 0, got {damp}")
    if not np.isfinite(armature) or armature < 0:
        raise InputError(f"armature: expected a number >= 0, got {armature!r}")
    fr = as_array(friction, "friction", (3,), batch=False)
    if np.any(fr < 0) or not np.all(np.isfinite(fr)):
        raise InputError(f"friction: expected 3 finite values >= 0 (sliding, torsional, rolling), got {fr}")
    if condim not in (1, 3, 4, 6):
        raise InputError(f"condim: expected 1, 3, 4 or 6, got {condim!r}")
    sol = _solattrs(solref, solimp, "")
    lines: list[str] = []
    parent = np.eye(4)
    for i in range(n):
        g_sl0 = chain.link_frames[i]
        kind, axis, pos = _joint_axis(chain, i, g_sl0)
        m, com, I_c = rigid_body_parameters(chain.link_inertias[i], f"link_inertias[{i}]")
        if m <= 0 or float(np.linalg.eigvalsh(I_c).min()) <= 0:
            raise InputError(
                f"chain {chain.name!r}: link {i + 1} has mass {m:g} and inertia eigenvalues "
                f"{np.linalg.eigvalsh(I_c)}; MuJoCo needs a positive mass and inertia on every moving body"
            )
        ind = "  " * i
        lines.append(f'{ind}<body name="{prefix}link{i + 1}" {_posquat(inv_se3(parent) @ g_sl0)}>')
        lines.append(
            f'{ind}  <joint name="{prefix}j{i}" type="{kind}" axis="{_f(axis)}" pos="{_f(pos)}" '
            f'damping="{_f(damp[i])}" armature="{_f(armature)}" limited="false"/>'
        )
        full = (I_c[0, 0], I_c[1, 1], I_c[2, 2], I_c[0, 1], I_c[0, 2], I_c[1, 2])
        lines.append(f'{ind}  <inertial pos="{_f(com)}" mass="{_f(m)}" fullinertia="{_f(full)}"/>')
        if link_radius is not None:
            start = pos if kind == "hinge" else np.zeros(3)
            if i + 1 < n:
                k2, _, p2 = _joint_axis(chain, i + 1, chain.link_frames[i + 1])
                nxt = inv_se3(g_sl0) @ chain.link_frames[i + 1]
                end = nxt[:3, :3] @ (p2 if k2 == "hinge" else np.zeros(3)) + nxt[:3, 3]
            else:
                end = (inv_se3(g_sl0) @ chain.g_st0)[:3, 3]
            if float(np.linalg.norm(end - start)) > 1e-9:
                lines.append(
                    f'{ind}  <geom name="{prefix}capsule{i + 1}" type="capsule" size="{_f(link_radius)}" '
                    f'fromto="{_f(np.concatenate([start, end]))}" contype="0" conaffinity="0" group="1" '
                    f'rgba="{rgba}"/>'
                )
        parent = g_sl0
    ind = "  " * (n - 1) + "  "
    g_lt = inv_se3(parent) @ chain.g_st0
    lines.append(f'{ind}<site name="{prefix}tool" {_posquat(g_lt)} size="0.002"/>')
    if g_tc is not None:
        tc = as_array(g_tc, "g_tc", (4, 4), batch=False)
        check_se3(tc, "g_tc")
        lines.append(f'{ind}<site name="{prefix}contact" {_posquat(g_lt @ tc)} size="0.002"/>')
    if tip_radius is not None:
        if not np.isfinite(tip_radius) or tip_radius <= 0:
            raise InputError(f"tip_radius: expected a positive number, got {tip_radius!r}")
        off = np.zeros(3) if tip_offset is None else as_array(tip_offset, "tip_offset", (3,), batch=False)
        centre = g_lt[:3, :3] @ off + g_lt[:3, 3]
        lines.append(
            f'{ind}<geom name="{prefix}tip" type="sphere" size="{_f(tip_radius)}" pos="{_f(centre)}" '
            f'friction="{_f(fr)}" condim="{condim}" contype="{contype}" conaffinity="{conaffinity}"{sol} '
            f'rgba="0.9 0.5 0.3 1"/>'
        )
    for i in reversed(range(n)):
        lines.append("  " * i + "</body>")
    return "\n".join(lines)


def _as_chains(fingers: Chain | ChainSet | Sequence[Chain]) -> ChainSet:
    if isinstance(fingers, ChainSet):
        return fingers
    if isinstance(fingers, Chain):
        return ChainSet([fingers])
    return ChainSet(list(fingers))


def _per_finger(x: Any, k: int, name: str) -> list[Any]:
    """``x`` given once for all fingers or as a sequence of k values."""
    if x is None or isinstance(x, int | float):
        return [x] * k
    a = np.asarray(x, dtype=float)
    if a.ndim == 0:
        return [float(a)] * k
    if a.shape[0] != k:
        raise ShapeError(f"{name}: expected one value per finger ({k}), got shape {a.shape}")
    return list(a)


def _body_args(
    body: RigidBody | None, mass: float | None, inertia: ArrayLike | None, shape: str, size: ArrayLike | float | None
) -> tuple[RigidBody, str, FloatArray]:
    if shape not in ("box", "sphere"):
        raise InputError(f"object_shape: expected 'box' or 'sphere', got {shape!r}")
    if size is None:
        raise InputError("object_size: needed with an object (box side lengths (3,), or sphere radius)")
    sz = np.atleast_1d(np.asarray(size, dtype=float))
    if shape == "box" and sz.shape != (3,):
        raise ShapeError(f"object_size: a box needs its three side lengths, got shape {sz.shape}")
    if shape == "sphere" and sz.shape != (1,):
        raise ShapeError(f"object_size: a sphere needs its radius, got shape {sz.shape}")
    if np.any(sz <= 0) or not np.all(np.isfinite(sz)):
        raise InputError(f"object_size: expected positive sizes, got {sz}")
    if body is None:
        if mass is None:
            raise InputError("body: give a RigidBody, or mass= (with inertia=, or the solid shape's inertia)")
        if inertia is not None:
            body = RigidBody(mass, inertia)
        elif shape == "box":
            body = RigidBody.box(mass, sz)
        else:
            body = RigidBody.sphere(mass, float(sz[0]))
    elif not isinstance(body, RigidBody):
        raise InputError(f"body: expected a handdyn.RigidBody, got {type(body).__name__}")
    return body, shape, sz


def mjcf_hand(
    fingers: Chain | ChainSet | Sequence[Chain],
    *,
    palm_pose: ArrayLike | None = None,
    body: RigidBody | None = None,
    mass: float | None = None,
    inertia: ArrayLike | None = None,
    object_shape: str = "box",
    object_size: ArrayLike | float | None = None,
    g_po: ArrayLike | None = None,
    object_joint: str = "free",
    g_oc: ArrayLike | None = None,
    g_tc: ArrayLike | None = None,
    constraint: str | None = None,
    eq_solref: ArrayLike = (0.002, 1.0),
    eq_solimp: ArrayLike = (0.9999, 0.9999, 0.001, 0.5, 2.0),
    weld_torquescale: float = 1.0,
    tip_radius: ArrayLike | float | None = None,
    tip_offset: ArrayLike | None = None,
    link_radius: float | None = None,
    friction: ArrayLike = (1.0, 0.005, 0.0001),
    object_friction: ArrayLike | None = None,
    condim: int = 3,
    solref: ArrayLike | None = (0.005, 1.0),
    solimp: ArrayLike | None = None,
    self_contact: bool = False,
    contact: bool = True,
    damping: ArrayLike | None = None,
    armature: float = 0.0,
    timestep: float = 1e-3,
    integrator: str = "implicitfast",
    gravity: ArrayLike | None = None,
    cone: str = "elliptic",
    impratio: float = 10.0,
    noslip_iterations: int = 0,
    iterations: int = 100,
    tolerance: float = 1e-10,
    prefixes: Sequence[str] | None = None,
) -> str:
    r"""MJCF of a hand (chains under one palm body) with an optional free object and contact constraints.

    Parameters
    ----------
    fingers : Chain, ChainSet or sequence of Chain
        All with the palm *p* as base frame; finger *i*'s bodies are written by :func:`mjcf_chain` with prefix
        ``prefixes[i]`` (default ``"f{i}_"``).
    palm_pose : array-like, shape (4, 4), optional
        g_wp, the palm in MuJoCo's world (default identity).
    body, mass, inertia : optional
        The object (frame at its centre of mass): a :class:`~handdyn.RigidBody`, or ``mass`` with ``inertia`` (about
        the centre of mass, body axes) or with the solid shape's inertia. No object without either.
    object_shape, object_size : str, array-like
        ``"box"`` with side lengths (3,) (full lengths, as :meth:`RigidBody.box`) or ``"sphere"`` with a radius;
        the geom ``object_geom`` (contype 2, conaffinity 1, ``object_friction``, default ``friction``).
    g_po : array-like, shape (4, 4), optional
        Initial object pose in the palm frame (the free joint's ``qpos0``); default identity. With
        ``object_joint="planar"`` also an SE(2) pose (3, 3); a (4, 4) pose must then turn about the palm's z axis
        only (its height is the plane of motion).
    object_joint : {"free", "planar"}
        The object's joints: a free joint, or slide x, slide y and hinge z in the palm frame (``object_x``,
        ``object_y``, ``object_rz``), for planar grasps, whose two point contacts leave the rotation about the line
        through the contacts free in 3D. Planar ``qpos`` = (x, y, φ) of :math:`g_{po} = [R(φ), (x, y)]` (the slides'
        ``ref`` values make the initial pose ``qpos0``), ``qvel`` = (ẋ, ẏ, φ̇) (see :class:`MujocoPlant`).
    g_oc : array-like, shape (k, 4, 4), optional
        Contact frames on the object (z = inward normal): sites ``object_contact{i}``.
    g_tc : array-like, shape (k, 4, 4), optional
        Contact frames in the tool frames (finger side): sites ``f{i}_contact``; default identity when
        ``constraint`` is given.
    constraint : {None, "connect", "weld"}
        Contact as an equality constraint between the finger and object contact sites: ``connect`` makes the two
        points coincide (3 rows), ``weld`` the two frames (6 rows; give g_tc so that the frames coincide at the
        grasp), with ``eq_solref``/``eq_solimp`` (stiff defaults: 2 ms time constant, impedance 0.9999, the
        largest MuJoCo allows).
    tip_radius : float or (k,), optional
        Fingertip collision spheres (see :func:`mjcf_chain`), with ``friction`` (sliding μ, torsional γ in metres,
        rolling), ``condim`` (1 frictionless, 3 point contact with friction, 4 soft finger), and the contact
        ``solref``/``solimp`` (also on the object geom; default solref (0.005, 1): a 5 ms time constant, and
        MuJoCo's solimp). MuJoCo's default 20 ms time constant lets a held object creep by millimetres.
    link_radius : float, optional
        Capsules along the links, for looks.
    self_contact : bool
        Let finger geoms collide with each other (default: only with the object; MuJoCo never collides a body
        with its parent).
    contact : bool
        ``False`` disables all collisions (``<flag contact="disable"/>``), e.g. for contact-as-constraint models.
    damping, armature
        Joint damping (default each chain's own) and armature (default 0).
    timestep, integrator, gravity, cone, impratio, noslip_iterations, iterations, tolerance
        MuJoCo options (defaults: 1 ms, implicitfast, elliptic cones, impratio 10 (stiffer friction than normal
        response, as issue 7's grasps need), no noslip, 100 iterations, tolerance 1e-10); ``gravity`` is in the
        palm frame (default: the fingers' gravity), written rotated into the world frame. Jacobians are dense
        (``efc_J`` is read as a dense matrix).

    Returns
    -------
    str
        A complete MJCF document.
    """
    fset = _as_chains(fingers)
    k = fset.k
    pref = [f"f{i}_" for i in range(k)] if prefixes is None else list(prefixes)
    if len(pref) != k or len(set(pref)) != k:
        raise InputError(f"prefixes: expected {k} distinct prefixes, got {pref!r}")
    g_wp = np.eye(4) if palm_pose is None else as_array(palm_pose, "palm_pose", (4, 4), batch=False)
    check_se3(g_wp, "palm_pose")
    if integrator not in ("Euler", "RK4", "implicit", "implicitfast"):
        raise InputError(f"integrator: expected 'Euler', 'RK4', 'implicit' or 'implicitfast', got {integrator!r}")
    if cone not in ("pyramidal", "elliptic"):
        raise InputError(f"cone: expected 'pyramidal' or 'elliptic', got {cone!r}")
    if not np.isfinite(timestep) or timestep <= 0:
        raise InputError(f"timestep: expected a positive number, got {timestep!r}")
    if not np.isfinite(impratio) or impratio < 1:
        raise InputError(f"impratio: expected a number >= 1, got {impratio!r}")
    if constraint not in (None, "connect", "weld"):
        raise InputError(f"constraint: expected None, 'connect' or 'weld', got {constraint!r}")
    if object_joint not in ("free", "planar"):
        raise InputError(f"object_joint: expected 'free' or 'planar', got {object_joint!r}")
    if object_joint == "planar" and constraint is not None:
        raise InputError("constraint: contact constraints are implemented for a free object only (object_joint='free')")
    grav_p = fset.gravity if gravity is None else as_array(gravity, "gravity", (3,), batch=False)
    check_finite(grav_p, "gravity")
    has_object = body is not None or mass is not None
    if constraint is not None and not has_object:
        raise InputError("constraint: contact constraints need an object (body= or mass=)")
    if g_oc is not None and not has_object:
        raise InputError("g_oc: contact frames on the object need an object (body= or mass=)")
    oc = None if g_oc is None else as_array(g_oc, "g_oc", (k, 4, 4), batch=False)
    if oc is not None:
        check_se3(oc, "g_oc")
    if constraint is not None and oc is None:
        raise InputError("g_oc: a contact constraint needs the contact frames on the object, shape (k, 4, 4)")
    tc = None if g_tc is None else as_array(g_tc, "g_tc", (k, 4, 4), batch=False)
    if tc is not None:
        check_se3(tc, "g_tc")
    if tc is None and constraint is not None:
        tc = np.tile(np.eye(4), (k, 1, 1))
    radii = _per_finger(tip_radius, k, "tip_radius")
    damp_all = None
    if damping is not None:
        damp_all = np.broadcast_to(np.asarray(damping, dtype=float), (fset.n,)) if np.ndim(damping) == 0 else \
            as_array(damping, "damping", (fset.n,), batch=False)
    fr = as_array(friction, "friction", (3,), batch=False)
    ofr = fr if object_friction is None else as_array(object_friction, "object_friction", (3,), batch=False)
    if np.any(ofr < 0) or not np.all(np.isfinite(ofr)):
        raise InputError(f"object_friction: expected 3 finite values >= 0 (sliding, torsional, rolling), got {ofr}")
    lines = [
        '<mujoco model="handdyn">',
        '  <compiler angle="radian" inertiafromgeom="false" boundmass="0" boundinertia="0" autolimits="true"/>',
        f'  <option timestep="{_f(timestep)}" integrator="{integrator}" gravity="{_f(g_wp[:3, :3] @ grav_p)}" '
        f'cone="{cone}" impratio="{_f(impratio)}" noslip_iterations="{int(noslip_iterations)}" '
        f'iterations="{int(iterations)}" tolerance="{_f(tolerance)}" jacobian="dense">',
        f'    <flag contact="{"enable" if contact else "disable"}"/>',
        "  </option>",
        "  <worldbody>",
        f'    <body name="palm" {_posquat(g_wp)}>',
    ]
    for i, c in enumerate(fset.chains):
        text = mjcf_chain(
            c,
            pref[i],
            g_tc=None if tc is None else tc[i],
            tip_radius=radii[i],
            tip_offset=tip_offset,
            link_radius=link_radius,
            friction=fr,
            condim=condim,
            solref=solref,
            solimp=solimp,
            damping=None if damp_all is None else damp_all[fset.slices()[i]],
            armature=armature,
            conaffinity=3 if self_contact else 2,
        )
        lines += ["      " + ln for ln in text.splitlines()]
    lines.append("    </body>")
    if has_object:
        obj, shape, sz = _body_args(body, mass, inertia, object_shape, object_size)
        if object_joint == "planar":
            gpo = _planar_pose(np.eye(3) if g_po is None else g_po, "g_po")
            x0, y0, phi0 = _planar_coordinates(gpo)
            ax, ay = gpo[:3, 0], gpo[:3, 1]  # the palm's x and y axes in the body frame: rows of R0 = R0ᵀ e_x, e_y
            joints = [
                f'      <joint name="object_x" type="slide" axis="{_f([ax[0], ay[0], 0.0])}" ref="{_f(x0)}" '
                'limited="false" damping="0" armature="0"/>',
                f'      <joint name="object_y" type="slide" axis="{_f([ax[1], ay[1], 0.0])}" ref="{_f(y0)}" '
                'limited="false" damping="0" armature="0"/>',
                f'      <joint name="object_rz" type="hinge" axis="0 0 1" pos="0 0 0" ref="{_f(phi0)}" '
                'limited="false" damping="0" armature="0"/>',
            ]
        else:
            gpo = np.eye(4) if g_po is None else as_array(g_po, "g_po", (4, 4), batch=False)
            check_se3(gpo, "g_po")
            joints = ['      <freejoint name="object_free"/>']
        I = obj.inertia
        full = (I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2])
        gsize = _f(sz / 2) if shape == "box" else _f(sz)
        lines += [f'    <body name="object" {_posquat(g_wp @ gpo)}>', *joints]
        lines += [
            f'      <inertial pos="0 0 0" mass="{_f(obj.mass)}" fullinertia="{_f(full)}"/>',
            f'      <geom name="object_geom" type="{shape}" size="{gsize}" friction="{_f(ofr)}" condim="{condim}" '
            f'contype="2" conaffinity="1"{_solattrs(solref, solimp, "")} rgba="0.3 0.5 0.8 0.6"/>',
        ]
        if oc is not None:
            lines += [f'      <site name="object_contact{i}" {_posquat(oc[i])} size="0.002"/>' for i in range(k)]
        lines.append("    </body>")
    lines.append("  </worldbody>")
    if constraint is not None:
        sol = _solattrs(eq_solref, eq_solimp, "eq_")
        lines.append("  <equality>")
        for i in range(k):
            extra = f' torquescale="{_f(weld_torquescale)}"' if constraint == "weld" else ""
            lines.append(
                f'    <{constraint} name="contact{i}" site1="{pref[i]}contact" site2="object_contact{i}"{sol}{extra}/>'
            )
        lines.append("  </equality>")
    lines.append("</mujoco>")
    return "\n".join(lines)


# ------------------------------------------------------------------------------------------- the plant
class PlantState(NamedTuple):
    """A hand–object state in handdyn's coordinates (palm frame *p*)."""

    theta: FloatArray
    dtheta: FloatArray
    g_po: FloatArray | None
    Vb_po: FloatArray | None


class FingerContacts(NamedTuple):
    r"""MuJoCo's contacts between each finger and the object, in the MLS convention, palm-frame coordinates.

    Attributes
    ----------
    active : ndarray of bool, shape (k,)
        Whether finger *i* touches the object.
    n_contacts : ndarray of int, shape (k,)
        Number of MuJoCo contacts of the finger with the object (summed below).
    point : ndarray, shape (k, 3)
        Contact point (normal-force-weighted mean of MuJoCo's contact positions, midway between the surfaces).
    frame : ndarray, shape (k, 3, 3)
        Columns x, y, z of the contact frame: z the inward normal into the object (of the contact with the largest
        normal force), x, y MuJoCo's tangents arranged right-handed; or the frames passed in ``frames=``.
    force : ndarray, shape (k, 3)
        Total force the finger applies to the object (palm coordinates).
    force_c : ndarray, shape (k, 3)
        Its components (f1, f2, f3) in ``frame``: f3 the normal force, > 0 when pushing.
    torsion : ndarray, shape (k,)
        Torque about the normal that the finger applies to the object (condim ≥ 4), the soft-finger f4.
    gap : ndarray, shape (k,)
        Smallest signed distance between the surfaces (negative: penetration).
    """

    active: np.ndarray
    n_contacts: np.ndarray
    point: FloatArray
    frame: FloatArray
    force: FloatArray
    force_c: FloatArray
    torsion: FloatArray
    gap: FloatArray


class EqualityError(NamedTuple):
    r"""The soft-constraint error of MuJoCo's equality forces (see the module docstring).

    Attributes
    ----------
    kappa : float
        :math:`\|(A + R)^{-1}R\|_2`, the bound on :math:`\|f - f^*\|/\|f^*\|`.
    estimate : float
        :math:`\tfrac{1-d}{d}\max_i \hat A_{ii}/\lambda_{\min}(A)`, its first-order estimate.
    force : ndarray, shape (n_eq,)
        MuJoCo's forces on the equality rows, :math:`-(A+R)^{-1}b`, recomputed from its data.
    ideal : ndarray, shape (n_eq,)
        The hard-constraint forces :math:`f^* = -A^{-1}b` with the same reference acceleration,
        :math:`b = J\ddot q_0 - a_{ref}` (MuJoCo's ``efc_b``).
    impedance : ndarray, shape (n_eq,)
        d of each row.
    """

    kappa: float
    estimate: float
    force: FloatArray
    ideal: FloatArray
    impedance: FloatArray


@dataclass(eq=False)
class MujocoPlant:
    r"""A compiled MuJoCo model of a handdyn hand (and object), with index maps and MLS conversions.

    Build it with :func:`mujoco_plant`. The readers (``state``, accelerations, forces) read ``data`` as it is:
    call :meth:`forward` after changing the state; after :meth:`step` (``mj_step``) the accelerations and forces in
    ``data`` belong to the state *before* the step.

    Attributes
    ----------
    model, data : mujoco.MjModel, mujoco.MjData
    xml : str
    fingers : ChainSet
    palm_pose : ndarray, shape (4, 4)
        g_wp.
    body : RigidBody or None
        The object.
    finger_qpos, finger_dof : ndarray of int, shape (N,)
        MuJoCo ``qpos`` / ``qvel`` indices of the finger joints, in handdyn's stacked order.
    object_qpos, object_dof : ndarray of int, shape (7,), (6,)
        The object's free joint (empty without an object); for a planar object (``object_joint="planar"``) the
        (3,), (3,) indices of its slides and hinge.
    planar_object : bool
        The object has the planar joints: :meth:`object_state` and :meth:`set_state` then use SE(2) poses
        g_po (3, 3) and planar body twists :math:`V^b = (R(φ)^T(\dot x, \dot y), \dot φ)` (3,); wrenches
        (f_x, f_y, τ_z) (3,).
    object_body, object_geom : int
    finger_bodies : list of ndarray of int
        Body ids of each finger's links; ``tip_bodies`` (k,) the last links.
    tool_sites, finger_contact_sites, object_contact_sites : ndarray of int, shape (k,)
        Site ids (−1 where absent).
    tip_geoms : ndarray of int, shape (k,)
        The fingertip spheres (−1 where absent).
    constraint : str or None
        The contact constraint, ``"connect"`` or ``"weld"``; ``eq_ids`` (k,) the equality ids, in finger order.
    """

    model: Any
    data: Any
    xml: str
    fingers: ChainSet
    palm_pose: FloatArray
    body: RigidBody | None
    constraint: str | None
    prefixes: tuple[str, ...]

    def __post_init__(self) -> None:
        mj = _mujoco()
        m = self.model

        def idx(kind: Any, name: str, required: bool = True) -> int:
            i = int(mj.mj_name2id(m, kind, name))
            if i < 0 and required:
                raise UnknownFrameError(f"MuJoCo model: no {kind.name[5:].lower()} named {name!r}")
            return i

        jt = mj.mjtObj.mjOBJ_JOINT
        joints = [idx(jt, f"{p}j{j}") for p, c in zip(self.prefixes, self.fingers.chains) for j in range(c.n)]
        self.finger_qpos = np.array([m.jnt_qposadr[j] for j in joints], dtype=np.int64)
        self.finger_dof = np.array([m.jnt_dofadr[j] for j in joints], dtype=np.int64)
        bt = mj.mjtObj.mjOBJ_BODY
        self.finger_bodies = [
            np.array([idx(bt, f"{p}link{j + 1}") for j in range(c.n)], dtype=np.int64)
            for p, c in zip(self.prefixes, self.fingers.chains)
        ]
        self.tip_bodies = np.array([b[-1] for b in self.finger_bodies], dtype=np.int64)
        self._finger_of_body = np.full(m.nbody, -1, dtype=np.int64)
        for i, b in enumerate(self.finger_bodies):
            self._finger_of_body[b] = i
        st, gt = mj.mjtObj.mjOBJ_SITE, mj.mjtObj.mjOBJ_GEOM
        self.tool_sites = np.array([idx(st, f"{p}tool") for p in self.prefixes], dtype=np.int64)
        self.finger_contact_sites = np.array([idx(st, f"{p}contact", False) for p in self.prefixes], dtype=np.int64)
        self.tip_geoms = np.array([idx(gt, f"{p}tip", False) for p in self.prefixes], dtype=np.int64)
        k = self.fingers.k
        self.object_body = idx(bt, "object", self.body is not None)
        self.planar_object = False
        if self.object_body >= 0:
            jo = idx(jt, "object_free", False)
            if jo >= 0:
                a, d = int(m.jnt_qposadr[jo]), int(m.jnt_dofadr[jo])
                self.object_qpos = np.arange(a, a + 7)
                self.object_dof = np.arange(d, d + 6)
            else:
                js = [idx(jt, name) for name in ("object_x", "object_y", "object_rz")]
                self.object_qpos = np.array([m.jnt_qposadr[j] for j in js], dtype=np.int64)
                self.object_dof = np.array([m.jnt_dofadr[j] for j in js], dtype=np.int64)
                self.planar_object = True
            self.object_geom = idx(gt, "object_geom")
            self.object_contact_sites = np.array([idx(st, f"object_contact{i}", False) for i in range(k)])
        else:
            self.object_qpos = np.zeros(0, dtype=np.int64)
            self.object_dof = np.zeros(0, dtype=np.int64)
            self.object_geom = -1
            self.object_contact_sites = np.full(k, -1, dtype=np.int64)
        self.eq_ids = np.array([idx(mj.mjtObj.mjOBJ_EQUALITY, f"contact{i}") for i in range(k)]
                               if self.constraint else [], dtype=np.int64)
        self._g_pw = inv_se3(self.palm_pose)

    # ---------------------------------------------------------------- sizes and stepping
    @property
    def k(self) -> int:
        return self.fingers.k

    @property
    def n(self) -> int:
        return self.fingers.n

    @property
    def timestep(self) -> float:
        return float(self.model.opt.timestep)

    @property
    def time(self) -> float:
        return float(self.data.time)

    def forward(self) -> None:
        """``mj_forward``: positions, velocities, accelerations and constraint forces at the current state."""
        _mujoco().mj_forward(self.model, self.data)

    def step(self, nstep: int = 1) -> None:
        """``mj_step`` ``nstep`` times with the torques and wrenches currently applied."""
        _mujoco().mj_step(self.model, self.data, nstep)

    # ---------------------------------------------------------------- state
    def set_state(
        self,
        theta: ArrayLike,
        dtheta: ArrayLike | None = None,
        g_po: ArrayLike | None = None,
        Vb_po: ArrayLike | None = None,
        *,
        forward: bool = True,
    ) -> None:
        """Write (θ, θ̇, g_po, V^b_po) (palm frame) into ``qpos``/``qvel`` and, by default, run ``mj_forward``.

        A planar object takes g_po (3, 3) (or (4, 4) turning about z) and V^b_po = (v_x, v_y, ω) (3,).
        """
        d = self.data
        d.qpos[self.finger_qpos] = as_array(theta, "theta", (self.n,), batch=False)
        d.qvel[self.finger_dof] = 0.0 if dtheta is None else as_array(dtheta, "dtheta", (self.n,), batch=False)
        if g_po is not None or Vb_po is not None:
            if self.object_body < 0:
                raise InputError("g_po: this plant has no object")
            if g_po is None:
                g_po = self.object_state()[0]
            if self.planar_object:
                x, y, phi = _planar_coordinates(_planar_pose(g_po, "g_po"))
                V = np.zeros(3) if Vb_po is None else as_array(Vb_po, "Vb_po", (3,), batch=False)
                c, s = np.cos(phi), np.sin(phi)
                d.qpos[self.object_qpos] = (x, y, phi)
                d.qvel[self.object_dof] = (c * V[0] - s * V[1], s * V[0] + c * V[1], V[2])
                if forward:
                    self.forward()
                return
            g = as_array(g_po, "g_po", (4, 4), batch=False)
            check_se3(g, "g_po")
            qp, qv = free_joint_from_pose(self.palm_pose @ g, Vb_po)
            d.qpos[self.object_qpos] = qp
            d.qvel[self.object_dof] = qv
        if forward:
            self.forward()

    def object_state(self) -> tuple[FloatArray, FloatArray]:
        """g_po (4, 4) and V^b_po (6,) of the object from ``qpos``/``qvel`` (planar object: (3, 3) and (3,))."""
        if self.object_body < 0:
            raise InputError("this plant has no object")
        if self.planar_object:
            x, y, phi = self.data.qpos[self.object_qpos]
            dx, dy, dphi = self.data.qvel[self.object_dof]
            c, s = np.cos(phi), np.sin(phi)
            g = np.array([[c, -s, x], [s, c, y], [0.0, 0.0, 1.0]])
            return g, np.array([c * dx + s * dy, -s * dx + c * dy, dphi])
        g_wo, V = pose_from_free_joint(self.data.qpos[self.object_qpos], self.data.qvel[self.object_dof])
        return self._g_pw @ g_wo, V

    def state(self) -> PlantState:
        """(θ, θ̇, g_po, V^b_po); g_po and V^b_po are None without an object."""
        th = self.data.qpos[self.finger_qpos].copy()
        dth = self.data.qvel[self.finger_dof].copy()
        if self.object_body < 0:
            return PlantState(th, dth, None, None)
        g, V = self.object_state()
        return PlantState(th, dth, g, V)

    # ---------------------------------------------------------------- inputs
    def set_torques(self, tau: ArrayLike) -> None:
        """Joint torques τ (N,) of the fingers, as ``qfrc_applied`` (no actuator dynamics)."""
        self.data.qfrc_applied[self.finger_dof] = as_array(tau, "tau", (self.n,), batch=False)

    def set_object_wrench(self, F: ArrayLike) -> None:
        """An external wrench on the object, F = (f, τ) in its body frame about its centre of mass (planar object:
        (f_x, f_y, τ_z))."""
        if self.object_body < 0:
            raise InputError("F: this plant has no object")
        if self.planar_object:
            Fp = as_array(F, "F", (3,), batch=False)
            phi = float(self.data.qpos[self.object_qpos[2]])
            c, s = np.cos(phi), np.sin(phi)
            self.data.qfrc_applied[self.object_dof] = (c * Fp[0] - s * Fp[1], s * Fp[0] + c * Fp[1], Fp[2])
            return
        Fb = as_array(F, "F", (6,), batch=False)
        R = quat_to_rotation(self.data.qpos[self.object_qpos[3:]])
        self.data.qfrc_applied[self.object_dof] = np.concatenate([R @ Fb[:3], Fb[3:]])

    # ---------------------------------------------------------------- dynamics readers
    def mass_matrix(self) -> FloatArray:
        """The full MuJoCo inertia matrix (nv, nv) (``mj_fullM``), at the last ``mj_forward``."""
        M = np.zeros((self.model.nv, self.model.nv))
        _mujoco().mj_fullM(self.model, self.data, M)
        return M

    def finger_terms(self) -> tuple[FloatArray, FloatArray]:
        """M(θ) (N, N) and C θ̇ + N (N,) of the fingers from ``mj_fullM`` and ``qfrc_bias``."""
        M = self.mass_matrix()[np.ix_(self.finger_dof, self.finger_dof)]
        return M, self.data.qfrc_bias[self.finger_dof].copy()

    def finger_accelerations(self) -> FloatArray:
        """θ̈ (N,) from ``qacc``."""
        return self.data.qacc[self.finger_dof].copy()

    def object_acceleration(self) -> FloatArray:
        r"""The object's MLS body acceleration :math:`\dot V^b_{po}` (6,) from ``qacc`` (the palm is fixed).

        Planar object: (3,), :math:`\dot v^b = R^T\ddot p - \dot φ\,\hat k\times v^b`, :math:`\ddot φ`.
        """
        if self.object_body < 0:
            raise InputError("this plant has no object")
        d = self.data
        if self.planar_object:
            phi = float(d.qpos[self.object_qpos[2]])
            dphi = float(d.qvel[self.object_dof[2]])
            c, s = np.cos(phi), np.sin(phi)
            vx, vy = d.qvel[self.object_dof[:2]]
            ax, ay, aphi = d.qacc[self.object_dof]
            vb = np.array([c * vx + s * vy, -s * vx + c * vy])
            return np.array([c * ax + s * ay + dphi * vb[1], -s * ax + c * ay - dphi * vb[0], aphi])
        return body_acceleration_from_qacc(d.qpos[self.object_qpos], d.qvel[self.object_dof], d.qacc[self.object_dof])

    # ---------------------------------------------------------------- equality constraints
    def _eq_rows(self) -> list[np.ndarray]:
        """efc rows of each contact equality (in finger order)."""
        d = self.data
        mj = _mujoco()
        ne = int(d.ne)
        types = d.efc_type[:ne]
        ids = d.efc_id[:ne]
        rows = []
        for e in self.eq_ids:
            r = np.flatnonzero((types == mj.mjtConstraint.mjCNSTR_EQUALITY) & (ids == e))
            rows.append(r)
        return rows

    def equality_forces(self) -> FloatArray:
        r"""Forces (k, 3) the fingers apply to the object at the connect points, MLS contact-frame components.

        :math:`f_{c_i} = -R_{wc_i}^T f_{efc,i}` with :math:`R_{wc_i} = R_{wo}R_{oc_i}` (the object-side contact
        frame, z = inward normal): f_3 > 0 when the finger pushes. For a weld these are the force parts of
        :meth:`equality_wrenches`.
        """
        if self.constraint is None:
            raise InputError("this plant has no contact constraints (build it with constraint='connect' or 'weld')")
        if self.constraint == "weld":
            return self.equality_wrenches()[:, :3]
        d, m = self.data, self.model
        R_wo = quat_to_rotation(d.qpos[self.object_qpos[3:]])
        out = np.zeros((self.k, 3))
        for i, rows in enumerate(self._eq_rows()):
            if rows.size == 0:
                continue  # an inactive constraint
            R_wc = R_wo @ quat_to_rotation(m.site_quat[self.object_contact_sites[i]])
            out[i] = -R_wc.T @ d.efc_force[rows]
        return out

    def equality_wrenches(self) -> FloatArray:
        r"""Wrenches (k, 6) the contact equalities apply to the object, in the MLS contact frames.

        From the object's columns of :math:`J_i^T f_i` (rows of equality *i*): the generalised force (f_w, τ^b)
        on the free joint is the body wrench :math:`F^b = (R_{wo}^T f_w, \tau^b)` about the centre of mass, and
        :math:`F_{c_i} = \mathrm{Ad}^T_{g_{oc_i}}F^b` (force first; for a connect the torque about the contact
        point is zero when the sites coincide).
        """
        if self.constraint is None:
            raise InputError("this plant has no contact constraints (build it with constraint='connect' or 'weld')")
        d, m = self.data, self.model
        J = d.efc_J.reshape(-1, m.nv) if d.nefc else np.zeros((0, m.nv))
        R_wo = quat_to_rotation(d.qpos[self.object_qpos[3:]])
        out = np.zeros((self.k, 6))
        for i, rows in enumerate(self._eq_rows()):
            if rows.size == 0:
                continue
            Q = J[rows][:, self.object_dof].T @ d.efc_force[rows]
            Fb = np.concatenate([R_wo.T @ Q[:3], Q[3:]])
            sid = self.object_contact_sites[i]
            g_oc = np.eye(4)
            g_oc[:3, :3] = quat_to_rotation(m.site_quat[sid])
            g_oc[:3, 3] = m.site_pos[sid]
            out[i] = adjoint(g_oc).T @ Fb
        return out

    def site_separation(self) -> FloatArray:
        """p(finger contact site) − p(object contact site), (k, 3) in the palm frame: the drift of a soft connect."""
        d = self.data
        sf, so = self.finger_contact_sites, self.object_contact_sites
        if np.any(sf < 0) or np.any(so < 0):
            raise InputError("this plant has no contact sites on both sides (give g_oc and g_tc)")
        return (self._g_pw[:3, :3] @ (d.site_xpos[sf] - d.site_xpos[so]).T).T

    def equality_error(self) -> EqualityError:
        r"""κ = ‖(A + R)⁻¹R‖₂, the relative error of MuJoCo's equality forces against a hard constraint.

        Recomputed from MuJoCo's data at the last ``mj_forward``: :math:`A = JM^{-1}J^T` over the equality rows,
        R = ``efc_R``, b = ``efc_b``. Valid when the equality rows are the only active constraints (no contacts).
        """
        mj = _mujoco()
        m, d = self.model, self.data
        ne = int(d.ne)
        if ne == 0:
            raise InputError("no active equality constraints")
        if d.nefc != ne:
            raise InputError(
                f"equality_error: {d.nefc - ne} non-equality constraint rows are active (contacts, limits); the "
                "bound holds for equality rows alone"
            )
        J = d.efc_J.reshape(-1, m.nv)[:ne]
        MinvJt = np.zeros((m.nv, ne))
        Jt = np.ascontiguousarray(J.T)
        for c in range(ne):
            col = np.ascontiguousarray(Jt[:, c : c + 1].T)
            out = np.zeros_like(col)
            mj.mj_solveM(m, d, out, col)
            MinvJt[:, c] = out[0]
        A = J @ MinvJt
        A = 0.5 * (A + A.T)
        R = np.diag(d.efc_R[:ne])
        b = d.efc_b[:ne]
        lam_min = float(np.linalg.eigvalsh(A).min())
        if lam_min <= 1e-14 * max(1.0, float(np.abs(A).max())):
            raise SingularConfigurationError(
                "equality_error: the equality rows are dependent (A = J M^-1 J^T is singular)"
            )
        f = -np.linalg.solve(A + R, b)
        f_star = -np.linalg.solve(A, b)
        kappa = float(np.linalg.norm(np.linalg.solve(A + R, R), 2))
        imp = d.efc_KBIP.reshape(-1, 4)[:ne, 2].copy()
        est = float(np.max((1 - imp) / imp * d.efc_diagA[:ne]) / lam_min)
        return EqualityError(kappa, est, f, f_star, imp)

    # ---------------------------------------------------------------- real contacts
    def finger_contacts(self, frames: ArrayLike | None = None) -> FingerContacts:
        r"""MuJoCo's contact forces between each finger and the object, as forces the finger applies to the object.

        For each MuJoCo contact (geom1, geom2) with ``mj_contactForce`` r and frame rows (n, t_1, t_2), the force
        geom1 applies to geom2 is :math:`\mathrm{frame}^T r_{0:3}`; it is negated when the object is geom1, and the
        inward normal is n (object = geom2) or −n.

        Parameters
        ----------
        frames : array-like, shape (k, 3, 3) or (k, 4, 4), optional
            Contact frames in the palm frame (e.g. a controller's g_pc) to take the components ``force_c`` in;
            default: MuJoCo's frame with z the inward normal.
        """
        if self.object_body < 0:
            raise InputError("this plant has no object")
        mj = _mujoco()
        m, d = self.model, self.data
        k = self.k
        Rpw = self._g_pw[:3, :3]
        count = np.zeros(k, dtype=np.int64)
        point = np.zeros((k, 3))
        weight = np.zeros(k)
        force = np.zeros((k, 3))
        torsion = np.zeros(k)
        gap = np.full(k, np.inf)
        best = np.full(k, -np.inf)
        frame = np.tile(np.eye(3), (k, 1, 1))
        r = np.zeros(6)
        for j in range(int(d.ncon)):
            con = d.contact[j]
            b1, b2 = int(m.geom_bodyid[con.geom1]), int(m.geom_bodyid[con.geom2])
            if b2 == self.object_body and self._finger_of_body[b1] >= 0:
                i, s = int(self._finger_of_body[b1]), 1.0
            elif b1 == self.object_body and self._finger_of_body[b2] >= 0:
                i, s = int(self._finger_of_body[b2]), -1.0
            else:
                continue
            mj.mj_contactForce(m, d, j, r)
            F = con.frame.reshape(3, 3)  # rows n, t1, t2 (world)
            n_w = s * F[0]
            f_w = s * (F.T @ r[:3])
            count[i] += 1
            force[i] += Rpw @ f_w
            torsion[i] += float(r[3]) if con.dim >= 4 else 0.0  # same sign for both orders: n and τ both flip
            wgt = max(float(r[0]), 0.0)
            point[i] += wgt * (Rpw @ (con.pos - self.palm_pose[:3, 3]))
            weight[i] += wgt
            gap[i] = min(gap[i], float(con.dist))
            if r[0] > best[i]:
                best[i] = float(r[0])
                tx, ty = (F[1], F[2]) if s > 0 else (F[2], F[1])
                frame[i] = Rpw @ np.column_stack([tx, ty, n_w])
        active = count > 0
        for i in range(k):
            if active[i]:
                if weight[i] > 0:
                    point[i] /= weight[i]
                else:
                    point[i] = np.nan  # pragma: no cover - contacts without force are rare; no point to report
        if frames is not None:
            fr = np.asarray(frames, dtype=float)
            if fr.shape == (k, 4, 4):
                fr = fr[:, :3, :3]
            if fr.shape != (k, 3, 3):
                raise ShapeError(f"frames: expected shape ({k}, 3, 3) or ({k}, 4, 4), got {fr.shape}")
            check_finite(fr, "frames")
            frame = fr.copy()
        force_c = np.einsum("kji,kj->ki", frame, force)
        gap[~active] = np.nan
        point[~active] = np.nan
        return FingerContacts(active, count, point, frame, force, force_c, torsion, gap)

    def slip_velocities(self, qvel: ArrayLike | None = None) -> FloatArray:
        r"""Relative tangential velocity (k, 3) of the object's and the finger's material points at each contact
        (palm frame): :math:`v_t = (I - nn^T)(v_{obj}(p) - v_{finger}(p))`; zero where there is no contact.

        Uses the contact with the largest normal force per finger (``mj_jac`` at its position). ``qvel`` (nv,)
        replaces ``data.qvel``: after ``mj_step`` the contacts and kinematics in ``data`` belong to the state
        before the step but ``qvel`` to the state after it; pass the velocities saved before the step.
        """
        if self.object_body < 0:
            raise InputError("this plant has no object")
        mj = _mujoco()
        m, d = self.model, self.data
        qv = d.qvel if qvel is None else as_array(qvel, "qvel", (m.nv,), batch=False)
        out = np.zeros((self.k, 3))
        best = np.full(self.k, -np.inf)
        jp = np.zeros((3, m.nv))
        r = np.zeros(6)
        Rpw = self._g_pw[:3, :3]
        for j in range(int(d.ncon)):
            con = d.contact[j]
            b1, b2 = int(m.geom_bodyid[con.geom1]), int(m.geom_bodyid[con.geom2])
            if b2 == self.object_body and self._finger_of_body[b1] >= 0:
                i, fb = int(self._finger_of_body[b1]), b1
            elif b1 == self.object_body and self._finger_of_body[b2] >= 0:
                i, fb = int(self._finger_of_body[b2]), b2
            else:
                continue
            mj.mj_contactForce(m, d, j, r)
            if r[0] <= best[i]:
                continue
            best[i] = float(r[0])
            p = np.array(con.pos)
            mj.mj_jac(m, d, jp, None, p, self.object_body)
            v = jp @ qv
            mj.mj_jac(m, d, jp, None, p, fb)
            v = v - jp @ qv
            n = np.array(con.frame[:3])
            out[i] = Rpw @ (v - (v @ n) * n)
        return out


def mujoco_plant(
    fingers: Chain | ChainSet | Sequence[Chain],
    *,
    theta: ArrayLike | None = None,
    **options: Any,
) -> MujocoPlant:
    """Compile :func:`mjcf_hand` (same keyword arguments) into a :class:`MujocoPlant`.

    ``theta`` (N,), if given, is the initial joint vector (the object starts at ``g_po``); the data are then
    forwarded.

    Examples
    --------
    >>> import handdyn as hd
    >>> plant = hd.mujoco_plant(hd.planar_chain([1.0, 1.0], [1.0, 1.0]))
    >>> plant.set_state([0.3, -0.2], [0.1, 0.5])
    >>> M, bias = plant.finger_terms()
    >>> bool(np.allclose(M, hd.mass_matrix(plant.fingers, [0.3, -0.2])))
    True
    """
    fset = _as_chains(fingers)
    xml = mjcf_hand(fset, **options)
    mj = _mujoco()
    try:
        model = mj.MjModel.from_xml_string(xml)
    except ValueError as exc:
        raise InputError(f"MuJoCo could not compile the generated model: {exc}") from exc
    data = mj.MjData(model)
    prefixes = options.get("prefixes") or [f"f{i}_" for i in range(fset.k)]
    body = None
    if options.get("body") is not None or options.get("mass") is not None:
        body = _body_args(options.get("body"), options.get("mass"), options.get("inertia"),
                          options.get("object_shape", "box"), options.get("object_size"))[0]
    palm = options.get("palm_pose")
    plant = MujocoPlant(model, data, xml, fset, np.eye(4) if palm is None else np.asarray(palm, dtype=float), body,
                        options.get("constraint"), tuple(prefixes))
    if theta is not None:
        plant.set_state(theta)
    else:
        plant.forward()
    return plant


class SlipMeter:
    """Accumulated slip at each contact of a plant: call :meth:`update` once per step (after ``forward``).

    ``displacement`` (k, 3) is ∫ v_t dt and ``distance`` (k,) ∫ ‖v_t‖ dt of :meth:`MujocoPlant.slip_velocities`
    (left Riemann sum with the given step, default the model's timestep): zero for rolling without slipping, unlike
    the distance between the material points that touched first.
    """

    def __init__(self, plant: MujocoPlant) -> None:
        self.plant = plant
        self.displacement = np.zeros((plant.k, 3))
        self.distance = np.zeros(plant.k)
        self.peak_speed = np.zeros(plant.k)

    def update(self, dt: float | None = None, qvel: ArrayLike | None = None) -> FloatArray:
        """Add the current slip velocities times ``dt``; returns them (k, 3) (``qvel``: see
        :meth:`MujocoPlant.slip_velocities`)."""
        h = self.plant.timestep if dt is None else float(dt)
        v = self.plant.slip_velocities(qvel)
        s = np.linalg.norm(v, axis=1)
        self.displacement += v * h
        self.distance += s * h
        self.peak_speed = np.maximum(self.peak_speed, s)
        return v


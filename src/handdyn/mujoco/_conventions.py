r"""MuJoCo's quantities in handdyn's (MLS) conventions: quaternions, the free and planar object joints, and the
records the plant returns (:class:`PlantState`, :class:`FingerContacts`, :class:`EqualityError`).

Conventions verified by the tests (``tests/mujoco/test_mujoco_bridge.py``)
--------------------------------------------------------------------------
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
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array, check_finite, check_rotation, check_se2, check_se3
from ..errors import InputError

__all__ = [
    "EqualityError",
    "FingerContacts",
    "PlantState",
    "body_acceleration_from_qacc",
    "free_joint_from_pose",
    "pose_from_free_joint",
    "qacc_from_body_acceleration",
    "quat_to_rotation",
    "rotation_to_quat",
]


# ---------------------------------------------------------------------------------------- quaternions
def quat_to_rotation(q: ArrayLike) -> FloatArray:
    """Rotation matrices of unit quaternions (w, x, y, z), MuJoCo's order; shape (..., 4) → (..., 3, 3).

    The quaternion is normalised first (MuJoCo normalises ``qpos`` quaternions the same way).
    """
    q = as_array(q, "q", (4,), finite=True)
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
    check_rotation(R, "R")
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
    V = np.zeros(g.shape[:-2] + (6,)) if Vb is None else as_array(Vb, "Vb", (6,), finite=True)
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
    qp = as_array(qpos, "qpos", (7,), finite=True)
    g = np.zeros(qp.shape[:-1] + (4, 4))
    R = quat_to_rotation(qp[..., 3:])
    g[..., :3, :3] = R
    g[..., :3, 3] = qp[..., :3]
    g[..., 3, 3] = 1.0
    if qvel is None:
        return g, np.zeros(qp.shape[:-1] + (6,))
    qv = as_array(qvel, "qvel", (6,), finite=True)
    V = np.concatenate([np.einsum("...ji,...j->...i", R, qv[..., :3]), qv[..., 3:]], axis=-1)
    return g, V


def body_acceleration_from_qacc(qpos: ArrayLike, qvel: ArrayLike, qacc: ArrayLike) -> FloatArray:
    r"""The MLS body acceleration :math:`\dot V^b` (..., 6) of a free joint's ``qacc`` = (p̈ world, ω̇ body).

    .. math:: \dot v^b = R^T\ddot p - \omega^b\times v^b,\quad v^b = R^T\dot p;\qquad \dot\omega^b = \dot\omega^b.
    """
    qp = as_array(qpos, "qpos", (7,), finite=True)
    qv = as_array(qvel, "qvel", (6,), finite=True)
    qa = as_array(qacc, "qacc", (6,), finite=True)
    R = quat_to_rotation(qp[..., 3:])
    vb = np.einsum("...ji,...j->...i", R, qv[..., :3])
    lin = np.einsum("...ji,...j->...i", R, qa[..., :3]) - np.cross(qv[..., 3:], vb)
    return np.concatenate([lin, np.broadcast_to(qa[..., 3:], lin.shape)], axis=-1)


def qacc_from_body_acceleration(qpos: ArrayLike, Vb: ArrayLike, dVb: ArrayLike) -> FloatArray:
    r"""The free joint's ``qacc`` (..., 6) of a body twist V^b and body acceleration V̇^b:
    :math:`\ddot p = R(\dot v^b + \omega^b\times v^b)`, ω̇ unchanged (inverse of :func:`body_acceleration_from_qacc`)."""
    qp = as_array(qpos, "qpos", (7,), finite=True)
    V = as_array(Vb, "Vb", (6,), finite=True)
    dV = as_array(dVb, "dVb", (6,), finite=True)
    R = quat_to_rotation(qp[..., 3:])
    lin = np.einsum("...ij,...j->...i", R, dV[..., :3] + np.cross(V[..., 3:], V[..., :3]))
    return np.concatenate([lin, np.broadcast_to(dV[..., 3:], lin.shape)], axis=-1)


def _planar_pose(g: ArrayLike, name: str) -> FloatArray:
    """A planar object pose as (4, 4): an SE(2) pose (3, 3), or an SE(3) pose turning about z only."""
    a = as_array(g, name)
    if a.shape == (3, 3):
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



# ------------------------------------------------------------------------------------------- records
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
    r"""The soft-constraint error of MuJoCo's equality forces (see :meth:`MujocoPlant.equality_error`).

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


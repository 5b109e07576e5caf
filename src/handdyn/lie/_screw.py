r"""Screw calculus on SO(3) and SE(3) (MLS chapter 2).

Conventions (see ``docs/notation.md``):

* a twist is :math:`\xi = (v, \omega)`, linear part first (MLS (2.30)); a wrench is :math:`F = (f, \tau)`,
  force first (MLS (2.54));
* ``g_ab`` is the pose of frame *b* relative to frame *a*, a 4×4 homogeneous matrix, so ``g_ab @ g_bc == g_ac``;
* :math:`\mathrm{Ad}_g = \begin{bmatrix} R & \hat p R \\ 0 & R \end{bmatrix}` (MLS (2.58)).

Every function broadcasts over leading batch axes: a ``(..., 6)`` array of twists gives ``(..., 4, 4)`` matrices.
The exponential and logarithm use series expansions near :math:`\theta = 0` and the symmetric part of *R*
near :math:`\theta = \pi`, so they keep full double precision over the whole range.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array, check_finite, check_rotation, check_se2, check_se3
from ..errors import InputError

__all__ = [
    "ad",
    "adjoint",
    "adjoint_inv",
    "exp_rotation",
    "exp_se3",
    "exp_so3",
    "exp_twist",
    "hat_se3",
    "hat_so3",
    "inv_se3",
    "lift_se2",
    "lift_se2_twist",
    "log_se3",
    "log_so3",
    "make_se3",
    "prismatic_twist",
    "revolute_twist",
    "unlift_se2",
    "vee_se3",
    "vee_so3",
]

_SERIES = 0.1  # below this angle the series expansions are used (truncation error < 1e-19)


# --------------------------------------------------------------------------------------------- hat / vee
def hat_so3(w: ArrayLike) -> FloatArray:
    r"""The skew-symmetric matrix :math:`\hat\omega` with :math:`\hat\omega x = \omega \times x` (MLS (2.4)).

    Parameters
    ----------
    w : array-like, shape (..., 3)

    Returns
    -------
    ndarray, shape (..., 3, 3)

    Examples
    --------
    >>> hat_so3([1.0, 2.0, 3.0]) @ [4.0, 5.0, 6.0]
    array([-3.,  6., -3.])
    """
    w = as_array(w, "w", (3,), finite=True)
    out = np.zeros(w.shape[:-1] + (3, 3))
    out[..., 0, 1] = -w[..., 2]
    out[..., 0, 2] = w[..., 1]
    out[..., 1, 0] = w[..., 2]
    out[..., 1, 2] = -w[..., 0]
    out[..., 2, 0] = -w[..., 1]
    out[..., 2, 1] = w[..., 0]
    return out


def vee_so3(W: ArrayLike) -> FloatArray:
    r"""Inverse of :func:`hat_so3`: the vector of the skew part of ``W``, :math:`(W - W^T)^\vee / 2`.

    Parameters
    ----------
    W : array-like, shape (..., 3, 3)

    Returns
    -------
    ndarray, shape (..., 3)
    """
    W = as_array(W, "W", (3, 3), finite=True)
    return 0.5 * np.stack(
        [W[..., 2, 1] - W[..., 1, 2], W[..., 0, 2] - W[..., 2, 0], W[..., 1, 0] - W[..., 0, 1]], axis=-1
    )


def hat_se3(xi: ArrayLike) -> FloatArray:
    r"""The 4×4 matrix :math:`\hat\xi = \begin{bmatrix}\hat\omega & v\\ 0 & 0\end{bmatrix}` of a twist (MLS (2.30)).

    Parameters
    ----------
    xi : array-like, shape (..., 6)
        Twist (v, ω).

    Returns
    -------
    ndarray, shape (..., 4, 4)
    """
    xi = as_array(xi, "xi", (6,), finite=True)
    out = np.zeros(xi.shape[:-1] + (4, 4))
    out[..., :3, :3] = hat_so3(xi[..., 3:])
    out[..., :3, 3] = xi[..., :3]
    return out


def vee_se3(X: ArrayLike) -> FloatArray:
    r"""Inverse of :func:`hat_se3`: the twist (v, ω) of a 4×4 matrix in se(3).

    Parameters
    ----------
    X : array-like, shape (..., 4, 4)

    Returns
    -------
    ndarray, shape (..., 6)
    """
    X = as_array(X, "X", (4, 4), finite=True)
    return np.concatenate([X[..., :3, 3], vee_so3(X[..., :3, :3])], axis=-1)


# --------------------------------------------------------------------------------------------- helpers
def _sq(w: FloatArray) -> FloatArray:
    return np.einsum("...i,...i->...", w, w)


def _coefficients(theta: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    r"""A = sin θ/θ, B = (1 − cos θ)/θ², C = (θ − sin θ)/θ³, exact to double precision for all θ ≥ 0."""
    A = np.sinc(theta / np.pi)
    B = 0.5 * np.sinc(theta / (2 * np.pi)) ** 2  # (1 - cos θ)/θ² = 2 sin²(θ/2)/θ², no cancellation
    t2 = theta * theta
    small = theta < _SERIES
    ts = np.where(small, 1.0, theta)
    C_direct = (ts - np.sin(ts)) / ts**3
    C_series = 1 / 6 - t2 / 120 + t2**2 / 5040 - t2**3 / 362880 + t2**4 / 39916800
    C = np.where(small, C_series, C_direct)
    return A, B, C


def _rotation_from_coeffs(w: FloatArray, A: FloatArray, B: FloatArray) -> FloatArray:
    W = hat_so3(w)
    return np.eye(3) + A[..., None, None] * W + B[..., None, None] * (W @ W)


# --------------------------------------------------------------------------------------------- SO(3)
def exp_so3(w: ArrayLike) -> FloatArray:
    r"""Rodrigues' formula :math:`e^{\hat\omega}` for a rotation vector ω = axis · θ (MLS (2.14)).

    Parameters
    ----------
    w : array-like, shape (..., 3)
        Rotation vector; its norm is the angle.

    Returns
    -------
    ndarray, shape (..., 3, 3)

    Examples
    --------
    >>> exp_so3([0.0, 0.0, np.pi / 2]).round(12) + 0.0
    array([[ 0., -1.,  0.],
           [ 1.,  0.,  0.],
           [ 0.,  0.,  1.]])
    """
    w = as_array(w, "w", (3,), finite=True)
    theta = np.sqrt(_sq(w))
    A, B, _ = _coefficients(theta)
    return _rotation_from_coeffs(w, A, B)


def exp_rotation(omega: ArrayLike, theta: ArrayLike) -> FloatArray:
    r""":math:`e^{\hat\omega\theta}` for an axis ω (any norm) and an angle θ, broadcast together (MLS (2.14))."""
    omega = as_array(omega, "omega", (3,), finite=True)
    theta = as_array(theta, "theta", finite=True)
    return exp_so3(omega * theta[..., None])


def log_so3(R: ArrayLike, *, check: bool = True) -> FloatArray:
    r"""The rotation vector ω θ with :math:`e^{\hat\omega\theta} = R`, θ ∈ [0, π] (MLS Prop. 2.5).

    Accurate to double precision near θ = 0 (series) and near θ = π (axis from the symmetric part of R,
    sign from its skew part). At exactly θ = π either of the two opposite axes is returned.

    Parameters
    ----------
    R : array-like, shape (..., 3, 3)
        Rotation matrices.
    check : bool
        Check that ``R`` is a rotation (orthonormal, det +1).

    Returns
    -------
    ndarray, shape (..., 3)
    """
    R = as_array(R, "R", (3, 3))
    if check:
        check_rotation(R, "R")
    skew = vee_so3(R)  # = sin θ · n
    s = np.sqrt(_sq(skew))
    c = 0.5 * (np.trace(R, axis1=-2, axis2=-1) - 1.0)
    theta = np.arctan2(s, c)
    # Small and moderate angles: ω θ = skew · θ / sin θ.
    ratio = np.where(theta < np.pi / 2, theta / np.where(s > 0, s, 1.0), 0.0)
    ratio = np.where(s > 0, ratio, 1.0)  # θ = 0: the limit θ/sin θ → 1
    w_small = skew * ratio[..., None]
    # Large angles: n nᵀ = (sym(R) − cos θ I)/(1 − cos θ); take the column of largest diagonal.
    sym = 0.5 * (R + np.swapaxes(R, -1, -2)) - c[..., None, None] * np.eye(3)
    diag = np.diagonal(sym, axis1=-2, axis2=-1)
    k = np.argmax(diag, axis=-1)
    col = np.take_along_axis(sym, k[..., None, None], axis=-1)[..., 0]
    norm = np.sqrt(_sq(col))
    n = col / np.where(norm > 0, norm, 1.0)[..., None]
    sign = np.where(np.einsum("...i,...i->...", n, skew) < 0, -1.0, 1.0)
    w_large = n * (sign * theta)[..., None]
    return np.where((theta < np.pi / 2)[..., None], w_small, w_large)


# --------------------------------------------------------------------------------------------- SE(3)
def make_se3(R: ArrayLike, p: ArrayLike) -> FloatArray:
    """The 4×4 homogeneous matrix of rotation ``R`` (..., 3, 3) and translation ``p`` (..., 3).

    ``R`` must be a rotation to 1e-6 (max ``|RᵀR − I|``): looser than the 1e-9 of the SE(3) checks, because a rotation
    matrix integrated entry by entry by a generic ODE solver (RK4 over a simulation) drifts by ~1e-8 and is meant to
    be assembled here; a scaled, sheared or reflected R is refused."""
    R = as_array(R, "R", (3, 3))
    check_rotation(R, "R", atol=1e-6)
    p = as_array(p, "p", (3,), finite=True)
    shape = np.broadcast_shapes(R.shape[:-2], p.shape[:-1])
    g = np.zeros(shape + (4, 4))
    g[..., :3, :3] = R
    g[..., :3, 3] = p
    g[..., 3, 3] = 1.0
    return g


def exp_se3(xi_theta: ArrayLike) -> FloatArray:
    r"""The exponential :math:`e^{\hat\xi\theta}` of the twist coordinates ξθ = (vθ, ωθ) (MLS (2.36)).

    For ω ≠ 0 this is MLS (2.36) written for a non-unit ω:
    :math:`p = (I + B\hat w + C\hat w^2)\,v\theta` with w = ωθ, B = (1 − cos‖w‖)/‖w‖², C = (‖w‖ − sin‖w‖)/‖w‖³,
    which reduces to the printed :math:`(I - e^{\hat\omega\theta})(\omega\times v) + \omega\omega^T v\theta` for
    ‖ω‖ = 1 and to the pure translation (MLS (2.32)) for ω = 0, without a branch.

    Parameters
    ----------
    xi_theta : array-like, shape (..., 6)

    Returns
    -------
    ndarray, shape (..., 4, 4)
    """
    xt = as_array(xi_theta, "xi_theta", (6,), finite=True)
    v, w = xt[..., :3], xt[..., 3:]
    theta = np.sqrt(_sq(w))
    A, B, C = _coefficients(theta)
    W = hat_so3(w)
    W2 = W @ W
    R = np.eye(3) + A[..., None, None] * W + B[..., None, None] * W2
    V = np.eye(3) + B[..., None, None] * W + C[..., None, None] * W2
    g = np.zeros(xt.shape[:-1] + (4, 4))
    g[..., :3, :3] = R
    g[..., :3, 3] = np.einsum("...ij,...j->...i", V, v)
    g[..., 3, 3] = 1.0
    return g


def exp_twist(xi: ArrayLike, theta: ArrayLike) -> FloatArray:
    r""":math:`e^{\hat\xi\theta}` for a twist ξ (need not be unit) and θ, broadcast together (MLS (2.36)).

    Parameters
    ----------
    xi : array-like, shape (..., 6)
    theta : array-like, shape (...)

    Returns
    -------
    ndarray, shape (..., 4, 4)

    Examples
    --------
    A revolute joint about z through (1, 0, 0), turned by π: the origin goes to (2, 0, 0).

    >>> xi = revolute_twist([0, 0, 1], [1, 0, 0])
    >>> exp_twist(xi, np.pi)[:3, 3].round(12) + 0.0
    array([2., 0., 0.])
    """
    xi = as_array(xi, "xi", (6,), finite=True)
    theta = as_array(theta, "theta", finite=True)
    return exp_se3(xi * theta[..., None])


def log_se3(g: ArrayLike, *, check: bool = True) -> FloatArray:
    r"""The twist coordinates ξθ with :math:`e^{\hat\xi\theta} = g`, θ ∈ [0, π] (MLS Prop. 2.9).

    :math:`v\theta = V^{-1} p` with :math:`V^{-1} = I - \tfrac12\hat w + D\hat w^2`,
    :math:`D = (1 - \tfrac{\theta}{2}\cot\tfrac{\theta}{2})/\theta^2` (series below θ = 0.1).

    Parameters
    ----------
    g : array-like, shape (..., 4, 4)
    check : bool
        Check that ``g`` is in SE(3).

    Returns
    -------
    ndarray, shape (..., 6)
    """
    g = as_array(g, "g", (4, 4))
    if check:
        check_se3(g, "g")
    w = log_so3(g[..., :3, :3], check=False)
    theta = np.sqrt(_sq(w))
    t2 = theta * theta
    small = theta < _SERIES
    ts = np.where(small, 1.0, theta)
    D_direct = (1.0 - 0.5 * ts / np.tan(0.5 * ts)) / ts**2
    D_series = 1 / 12 + t2 / 720 + t2**2 / 30240 + t2**3 / 1209600
    D = np.where(small, D_series, D_direct)
    W = hat_so3(w)
    Vinv = np.eye(3) - 0.5 * W + D[..., None, None] * (W @ W)
    v = np.einsum("...ij,...j->...i", Vinv, g[..., :3, 3])
    return np.concatenate([v, w], axis=-1)


def inv_se3(g: ArrayLike, *, check: bool = True) -> FloatArray:
    r""":math:`g^{-1} = \begin{bmatrix}R^T & -R^T p\\0 & 1\end{bmatrix}` without a matrix inverse (MLS (2.23)).

    ``g`` (..., 4, 4) is checked to be in SE(3) (det +1, orthonormal to 1e-9, last row exact); ``check=False`` skips
    that check: the caller promises a rigid motion (a non-rigid g gives a wrong matrix, not an error).
    """
    g = as_array(g, "g", (4, 4))
    if check:
        check_se3(g, "g")
    Rt = np.swapaxes(g[..., :3, :3], -1, -2)
    out = np.zeros(g.shape)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", Rt, g[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


def adjoint(g: ArrayLike, *, check: bool = True) -> FloatArray:
    r"""The adjoint :math:`\mathrm{Ad}_g = \begin{bmatrix}R & \hat pR\\0 & R\end{bmatrix}` (MLS (2.58)).

    Maps body twists to spatial ones, :math:`V^s = \mathrm{Ad}_g V^b`; its transpose maps wrenches back,
    :math:`F_b = \mathrm{Ad}_g^T F_s` (MLS (2.67)).

    Parameters
    ----------
    g : array-like, shape (..., 4, 4)
        Checked to be in SE(3) (rotation orthonormal to 1e-9 with det +1, last row exactly [0, 0, 0, 1]).
    check : bool
        ``False`` skips the SE(3) check: the caller promises a rigid motion.

    Returns
    -------
    ndarray, shape (..., 6, 6)
    """
    g = as_array(g, "g", (4, 4))
    if check:
        check_se3(g, "g")
    R = g[..., :3, :3]
    out = np.zeros(g.shape[:-2] + (6, 6))
    out[..., :3, :3] = R
    out[..., 3:, 3:] = R
    out[..., :3, 3:] = hat_so3(g[..., :3, 3]) @ R
    return out


def adjoint_inv(g: ArrayLike, *, check: bool = True) -> FloatArray:
    r""":math:`\mathrm{Ad}_g^{-1} = \mathrm{Ad}_{g^{-1}} = \begin{bmatrix}R^T & -R^T\hat p\\0 & R^T\end{bmatrix}`
    without a matrix inverse (MLS (2.59)).

    ``g`` is checked to be in SE(3) as in :func:`adjoint`; ``check=False`` is the caller's promise that it is.
    """
    g = as_array(g, "g", (4, 4))
    if check:
        check_se3(g, "g")
    Rt = np.swapaxes(g[..., :3, :3], -1, -2)
    out = np.zeros(g.shape[:-2] + (6, 6))
    out[..., :3, :3] = Rt
    out[..., 3:, 3:] = Rt
    out[..., :3, 3:] = -Rt @ hat_so3(g[..., :3, 3])
    return out


def ad(xi: ArrayLike) -> FloatArray:
    r"""The Lie bracket matrix
    :math:`\mathrm{ad}_\xi = \begin{bmatrix}\hat\omega & \hat v\\0 & \hat\omega\end{bmatrix}`,
    so that :math:`\mathrm{ad}_{\xi_1}\xi_2 = [\xi_1, \xi_2]` (MLS (2.100) and Exercise 2.16).

    Parameters
    ----------
    xi : array-like, shape (..., 6)

    Returns
    -------
    ndarray, shape (..., 6, 6)
    """
    xi = as_array(xi, "xi", (6,), finite=True)
    out = np.zeros(xi.shape[:-1] + (6, 6))
    W = hat_so3(xi[..., 3:])
    out[..., :3, :3] = W
    out[..., 3:, 3:] = W
    out[..., :3, 3:] = hat_so3(xi[..., :3])
    return out


# --------------------------------------------------------------------------------------------- joint twists
def _unit_axis(axis: ArrayLike, name: str, atol: float = 1e-9) -> FloatArray:
    a = as_array(axis, name, (3,))
    check_finite(a, name)
    norm = np.sqrt(_sq(a))
    bad = np.abs(norm - 1.0) > atol
    if np.any(bad):
        worst = float(np.atleast_1d(norm)[np.atleast_1d(bad)][0])
        raise InputError(f"{name}: expected a unit vector (|{name}| = 1 to {atol:g}), got norm {worst:.6g}")
    return a


def revolute_twist(axis: ArrayLike, point: ArrayLike) -> FloatArray:
    r"""Twist of a revolute joint with unit axis ω through point q: :math:`\xi = (-\omega\times q, \omega)`
    (MLS §2.3 and §3.2).

    Parameters
    ----------
    axis : array-like, shape (..., 3)
        Unit axis ω; a non-unit axis is an error.
    point : array-like, shape (..., 3)
        Any point q on the axis.

    Returns
    -------
    ndarray, shape (..., 6)
    """
    w = _unit_axis(axis, "axis")
    q = as_array(point, "point", (3,), finite=True)
    w, q = np.broadcast_arrays(w, q)
    return np.concatenate([-np.cross(w, q), w], axis=-1)


def prismatic_twist(axis: ArrayLike) -> FloatArray:
    r"""Twist of a prismatic joint along the unit direction v: :math:`\xi = (v, 0)` (MLS §2.3 and §3.2)."""
    v = _unit_axis(axis, "axis")
    return np.concatenate([v, np.zeros_like(v)], axis=-1)


def lift_se2(g: ArrayLike, *, check: bool = True) -> FloatArray:
    """The SE(3) pose of a planar SE(2) pose ``(..., 3, 3)``: rotation about z, translation in the xy plane.

    ``g`` is checked to be in SE(2); ``check=False`` skips that (the caller's promise that it is)."""
    g2 = as_array(g, "g", (3, 3))
    if check:
        check_se2(g2, "g")
    out = np.zeros(g2.shape[:-2] + (4, 4))
    out[..., :2, :2] = g2[..., :2, :2]
    out[..., :2, 3] = g2[..., :2, 2]
    out[..., 2, 2] = 1.0
    out[..., 3, 3] = 1.0
    return out


def lift_se2_twist(V: ArrayLike) -> FloatArray:
    """The spatial twist ``(..., 6)`` of a planar twist ``(..., 3)`` = (v_x, v_y, ω_z): the other components zero."""
    V3 = as_array(V, "V", (3,), finite=True)
    out = np.zeros(V3.shape[:-1] + (6,))
    out[..., [0, 1, 5]] = V3
    return out


def unlift_se2(g: ArrayLike, *, check: bool = True) -> FloatArray:
    """The SE(2) pose ``(..., 3, 3)`` of a lifted planar pose ``(..., 4, 4)``: the inverse of :func:`lift_se2`.

    ``g`` is checked to be in SE(3); ``check=False`` skips that (the caller's promise)."""
    g4 = as_array(g, "g", (4, 4))
    if check:
        check_se3(g4, "g")
    out = np.zeros(g4.shape[:-2] + (3, 3))
    out[..., :2, :2] = g4[..., :2, :2]
    out[..., :2, 2] = g4[..., :2, 3]
    out[..., 2, 2] = 1.0
    return out

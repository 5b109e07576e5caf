r"""Reference trajectories in joint space and on SE(3), and tracking errors on SE(3) (for MLS §6.5).

Joint space
    :func:`quintic` (fifth-order polynomial with position, velocity and acceleration given at both ends),
    :func:`min_jerk` (the rest-to-rest quintic, which minimises the integral of the squared jerk) and
    :func:`via_points` (piecewise quintics through a sequence of points). Each returns (q, q̇, q̈) at a batch of
    times, exact at the boundaries.

SE(3)
    :func:`se3_trajectory`, the screw motion :math:`g_d(t) = g_0\exp(s(t)\hat\xi)` with
    :math:`\hat\xi = \log(g_0^{-1}g_1)`, whose body velocity and acceleration are exactly
    :math:`V^b_d = \dot s\,\xi` and :math:`\dot V^b_d = \ddot s\,\xi`; and :func:`se3_decoupled_trajectory`,
    position on a straight line and rotation on the geodesic, with its exact body velocity and acceleration. Both
    use the minimum-jerk time scaling :func:`min_jerk_scaling` (or any other s(t) given as a callable).

Tracking errors
    :func:`se3_tracking_errors`: :math:`e_g = \log(g_d^{-1}g)^\vee` and
    :math:`e_V = V - \mathrm{Ad}_{g^{-1}g_d}V_d` (both in the body frame of the actual pose), with the exact error
    kinematics :math:`\dot e_g = \mathrm{dlog}(e_g)\,e_V` (:func:`dlog_se3`) and
    :math:`\dot e_V = \dot V - a_d`, where :math:`a_d = \tfrac{d}{dt}(\mathrm{Ad}_{g^{-1}g_d}V_d)` is returned as
    the transported feed-forward acceleration.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array, as_scalar, check_finite, check_se3
from ..errors import InputError, ShapeError, SingularConfigurationError
from ._screw import ad, adjoint_inv, exp_se3, exp_so3, inv_se3, log_se3, log_so3

__all__ = [
    "SE3Errors",
    "dlog_se3",
    "min_jerk",
    "min_jerk_scaling",
    "quintic",
    "se3_decoupled_trajectory",
    "se3_tracking_errors",
    "se3_trajectory",
    "via_points",
]

Scaling = Callable[[FloatArray], tuple[FloatArray, FloatArray, FloatArray]]


def _same_length(a0: FloatArray, q1: ArrayLike) -> FloatArray:
    a1 = as_array(q1, "q1", (None,), batch=False, finite=True)
    if a1.shape != a0.shape:
        raise ShapeError(f"q1: expected shape ({a0.shape[0]},), got {a1.shape} (the length of q0)")
    return a1


def _duration(T: float) -> float:
    T = as_scalar(T, "T", finite=False)
    if not np.isfinite(T) or T <= 0:
        raise InputError(f"T: expected a positive duration, got {T!r}")
    return T


def _times(t: ArrayLike) -> FloatArray:
    a = as_array(t, "t", ())
    check_finite(a, "t")
    return a


# ----------------------------------------------------------------------------------------- joint space
def min_jerk_scaling(t: ArrayLike, T: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    r"""The minimum-jerk time scaling :math:`s(\tau) = 10\tau^3 - 15\tau^4 + 6\tau^5`, τ = t/T, and its rates.

    s goes from 0 to 1 with zero velocity and acceleration at both ends; outside [0, T] it is held (0 or 1, zero
    rates), which keeps it twice continuously differentiable.

    Parameters
    ----------
    t : array-like, shape (...)
    T : float
        Duration, > 0.

    Returns
    -------
    s, ds, dds : ndarray, shape (...)
        s, ṡ (1/s), s̈ (1/s²).

    Examples
    --------
    >>> s, ds, dds = min_jerk_scaling([0.0, 0.5, 1.0], 1.0)
    >>> s.tolist(), ds.tolist()
    ([0.0, 0.5, 1.0], [0.0, 1.875, 0.0])
    """
    T = _duration(T)
    tau = np.clip(_times(t) / T, 0.0, 1.0)
    s = tau**3 * (10 + tau * (-15 + 6 * tau))
    ds = 30 * tau**2 * (1 - tau) ** 2 / T
    dds = 60 * tau * (1 - tau) * (1 - 2 * tau) / T**2
    return s, ds, dds


def quintic(
    t: ArrayLike,
    T: float,
    q0: ArrayLike,
    q1: ArrayLike,
    dq0: ArrayLike = 0.0,
    dq1: ArrayLike = 0.0,
    ddq0: ArrayLike = 0.0,
    ddq1: ArrayLike = 0.0,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    r"""The quintic polynomial from (q0, q̇0, q̈0) at t = 0 to (q1, q̇1, q̈1) at t = T, at times ``t``.

    With τ = t/T, Δ = q1 − q0, :math:`v_i = \dot q_iT`, :math:`a_i = \ddot q_iT^2`:
    :math:`q = q_0 + v_0\tau + \tfrac12 a_0\tau^2 + c_3\tau^3 + c_4\tau^4 + c_5\tau^5` with

    .. math::
        c_3 = 10\Delta - 6v_0 - 4v_1 - \tfrac32 a_0 + \tfrac12 a_1,\quad
        c_4 = -15\Delta + 8v_0 + 7v_1 + \tfrac32 a_0 - a_1,\quad
        c_5 = 6\Delta - 3v_0 - 3v_1 - \tfrac12 a_0 + \tfrac12 a_1.

    Before 0 and after T the end state is held if the velocity and acceleration there are zero; otherwise the
    trajectory is not defined there and times outside [0, T] raise.

    Parameters
    ----------
    t : array-like, shape (...)
    T : float
    q0, q1 : array-like, shape (n,)
    dq0, dq1, ddq0, ddq1 : array-like, shape (n,) or scalar

    Returns
    -------
    q, dq, ddq : ndarray, shape (..., n)
    """
    T = _duration(T)
    tt = _times(t)
    a0 = as_array(q0, "q0", (None,), batch=False, finite=True)
    n = a0.shape[0]
    b = {name: np.broadcast_to(as_array(x, name, ()), (n,)) if np.ndim(x) == 0 else as_array(x, name, (n,), batch=False)
         for name, x in (("dq0", dq0), ("dq1", dq1), ("ddq0", ddq0), ("ddq1", ddq1))}
    b["q1"] = _same_length(a0, q1)
    for name, x in b.items():
        check_finite(x, name)
    check_finite(a0, "q0")
    D = b["q1"] - a0
    v0, v1 = b["dq0"] * T, b["dq1"] * T
    A0, A1 = b["ddq0"] * T**2, b["ddq1"] * T**2
    if (np.any(tt < 0) and (np.any(v0 != 0) or np.any(A0 != 0))) or (
        np.any(tt > T) and (np.any(v1 != 0) or np.any(A1 != 0))
    ):
        raise InputError(
            f"t: a quintic with non-zero end velocity or acceleration is defined on [0, T] = [0, {T:g}] only, "
            f"got t in [{float(tt.min()):g}, {float(tt.max()):g}]"
        )
    c = np.stack([a0, v0, 0.5 * A0, 10 * D - 6 * v0 - 4 * v1 - 1.5 * A0 + 0.5 * A1,
                  -15 * D + 8 * v0 + 7 * v1 + 1.5 * A0 - A1, 6 * D - 3 * v0 - 3 * v1 - 0.5 * A0 + 0.5 * A1])
    tau = np.clip(tt / T, 0.0, 1.0)[..., None]
    return _poly(tau, c, 0), _poly(tau, c, 1) / T, _poly(tau, c, 2) / T**2


def _poly(tau: FloatArray, c: FloatArray, order: int) -> FloatArray:
    """Σ_k c_k d^order/dτ^order τ^k for τ of shape (..., 1) and coefficients c (6, n) → (..., n)."""
    out = np.zeros(tau.shape[:-1] + (c.shape[1],))
    for k in range(order, 6):
        coef = float(np.prod(np.arange(k - order + 1, k + 1))) if order else 1.0
        out = out + coef * c[k] * tau ** (k - order)
    return out


def min_jerk(t: ArrayLike, T: float, q0: ArrayLike, q1: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
    r"""The minimum-jerk rest-to-rest motion :math:`q = q_0 + s(t)(q_1 - q_0)` (:func:`min_jerk_scaling`).

    Returns
    -------
    q, dq, ddq : ndarray, shape (..., n)
    """
    a0 = as_array(q0, "q0", (None,), batch=False, finite=True)
    a1 = _same_length(a0, q1)
    check_finite(a0, "q0")
    check_finite(a1, "q1")
    s, ds, dds = min_jerk_scaling(t, T)
    D = a1 - a0
    return a0 + s[..., None] * D, ds[..., None] * D, dds[..., None] * D


def via_points(
    t: ArrayLike, times: ArrayLike, points: ArrayLike, velocities: ArrayLike | None = None
) -> tuple[FloatArray, FloatArray, FloatArray]:
    r"""Piecewise quintics through via points, twice continuously differentiable.

    Segment j joins (q_j, q̇_j, 0) at ``times[j]`` to (q_{j+1}, q̇_{j+1}, 0) at ``times[j+1]`` (zero acceleration
    at every via point, so q̈ is continuous). The via-point velocities default to zero at both ends and, inside,
    to the mean of the adjacent segments' average slopes where they have the same sign, else zero (no overshoot
    of a via point that is a local extremum). Before the first and after the last time the end points are held.

    Parameters
    ----------
    t : array-like, shape (...)
    times : array-like, shape (p,)
        Strictly increasing, p ≥ 2.
    points : array-like, shape (p, n)
    velocities : array-like, shape (p, n), optional

    Returns
    -------
    q, dq, ddq : ndarray, shape (..., n)
    """
    tk = as_array(times, "times", (None,), batch=False, finite=True)
    P = as_array(points, "points", (None, None), batch=False, finite=True)
    if P.shape[0] != tk.shape[0]:
        raise ShapeError(f"points: expected shape ({tk.shape[0]}, n), got {P.shape} (one point per entry of times)")
    check_finite(tk, "times")
    check_finite(P, "points")
    if tk.shape[0] < 2:
        raise ShapeError(f"times: expected at least 2 via points, got {tk.shape[0]}")
    if np.any(np.diff(tk) <= 0):
        raise InputError(f"times: expected strictly increasing times, got {tk}")
    p, n = P.shape
    if velocities is None:
        slope = np.diff(P, axis=0) / np.diff(tk)[:, None]
        Vk = np.zeros((p, n))
        same = np.sign(slope[:-1]) == np.sign(slope[1:])
        Vk[1:-1] = np.where(same, 0.5 * (slope[:-1] + slope[1:]), 0.0)
    else:
        Vk = as_array(velocities, "velocities", (p, n), batch=False)
        check_finite(Vk, "velocities")
    tt = _times(t)
    if (np.any(tt < tk[0]) and np.any(Vk[0] != 0)) or (np.any(tt > tk[-1]) and np.any(Vk[-1] != 0)):
        raise InputError("t: outside [times[0], times[-1]] the end points are held only when their velocity is zero")
    seg = np.clip(np.searchsorted(tk, tt, side="right") - 1, 0, p - 2)
    T = np.diff(tk)[seg]
    tau = np.clip((tt - tk[seg]) / T, 0.0, 1.0)[..., None]
    T = T[..., None]
    D = P[seg + 1] - P[seg]
    v0, v1 = Vk[seg] * T, Vk[seg + 1] * T
    c = [P[seg], v0, np.zeros_like(v0), 10 * D - 6 * v0 - 4 * v1, -15 * D + 8 * v0 + 7 * v1, 6 * D - 3 * v0 - 3 * v1]
    q = sum(c[k] * tau**k for k in range(6))
    dq = sum(k * c[k] * tau ** (k - 1) for k in range(1, 6)) / T
    ddq = sum(k * (k - 1) * c[k] * tau ** (k - 2) for k in range(2, 6)) / T**2
    return np.asarray(q), np.asarray(dq), np.asarray(ddq)


# ------------------------------------------------------------------------------------------------ SE(3)
def _scaling(t: ArrayLike, T: float, scaling: Scaling | None) -> tuple[FloatArray, FloatArray, FloatArray]:
    if scaling is None:
        return min_jerk_scaling(t, T)
    s, ds, dds = (np.asarray(x, dtype=float) for x in scaling(_times(t)))
    shape = np.shape(_times(t))
    for name, x in (("s", s), ("ds", ds), ("dds", dds)):
        if x.shape != shape:
            raise ShapeError(f"scaling: {name} must have the shape of t, {shape}, got {x.shape}")
        check_finite(x, f"scaling ({name})")
    return s, ds, dds


def _poses(g0: ArrayLike, g1: ArrayLike) -> tuple[FloatArray, FloatArray]:
    a = as_array(g0, "g0", (4, 4), batch=False)
    b = as_array(g1, "g1", (4, 4), batch=False)
    check_se3(a, "g0")
    check_se3(b, "g1")
    return a, b


def se3_trajectory(
    t: ArrayLike, T: float, g0: ArrayLike, g1: ArrayLike, *, scaling: Scaling | None = None
) -> tuple[FloatArray, FloatArray, FloatArray]:
    r"""The screw motion from g0 to g1: :math:`g_d(t) = g_0\exp(s(t)\hat\xi)`, :math:`\xi = \log(g_0^{-1}g_1)^\vee`.

    Since :math:`\exp(s\hat\xi)` commutes with :math:`\hat\xi`, the body velocity is
    :math:`g_d^{-1}\dot g_d = \dot s\,\hat\xi`, so

    .. math:: V^b_d = \dot s\,\xi, \qquad \dot V^b_d = \ddot s\,\xi,

    exactly. The body moves along one screw (constant twist direction in its own frame); its origin follows a
    helix, not a straight line, when it also turns (see :func:`se3_decoupled_trajectory`).

    Parameters
    ----------
    t : array-like, shape (...)
    T : float
        Duration.
    g0, g1 : array-like, shape (4, 4)
        Start and end poses (e.g. g_po of the object in the palm frame).
    scaling : callable, optional
        t ↦ (s, ṡ, s̈) with s(0) = 0, s(T) = 1; default :func:`min_jerk_scaling`.

    Returns
    -------
    g_d : ndarray, shape (..., 4, 4)
    Vb_d, dVb_d : ndarray, shape (..., 6)
    """
    T = _duration(T)
    a, b = _poses(g0, g1)
    xi = log_se3(inv_se3(a) @ b)
    s, ds, dds = _scaling(t, T, scaling)
    g = a @ exp_se3(s[..., None] * xi)
    return g, ds[..., None] * xi, dds[..., None] * xi


def se3_decoupled_trajectory(
    t: ArrayLike, T: float, g0: ArrayLike, g1: ArrayLike, *, scaling: Scaling | None = None
) -> tuple[FloatArray, FloatArray, FloatArray]:
    r"""Position on the straight line and rotation on the geodesic, with one time scaling s(t).

    :math:`p(t) = p_0 + s\,\Delta p` (Δp = p1 − p0, in the base frame), :math:`R(t) = R_0\exp(s\hat\omega)`,
    :math:`\omega = \log(R_0^TR_1)^\vee`. The body velocity :math:`V^b = (R^T\dot p, \omega^b)` and its derivative
    are, with :math:`d = R^T\Delta p`,

    .. math:: v^b = \dot s\,d,\quad \omega^b = \dot s\,\omega,\qquad
              \dot v^b = \ddot s\,d - \dot s^2\,\omega\times d,\quad \dot\omega^b = \ddot s\,\omega,

    from :math:`\tfrac{d}{dt}R^T = -\hat\omega^b R^T`.

    Parameters and returns as :func:`se3_trajectory`.
    """
    T = _duration(T)
    a, b = _poses(g0, g1)
    w = log_so3(a[:3, :3].T @ b[:3, :3])
    dp = b[:3, 3] - a[:3, 3]
    s, ds, dds = _scaling(t, T, scaling)
    R = a[:3, :3] @ exp_so3(s[..., None] * w)
    g = np.zeros(s.shape + (4, 4))
    g[..., :3, :3] = R
    g[..., :3, 3] = a[:3, 3] + s[..., None] * dp
    g[..., 3, 3] = 1.0
    d = np.einsum("...ji,j->...i", R, dp)
    V = np.concatenate([ds[..., None] * d, ds[..., None] * w], axis=-1)
    dV = np.concatenate([dds[..., None] * d - (ds**2)[..., None] * np.cross(w, d), dds[..., None] * w], axis=-1)
    return g, V, dV


# ------------------------------------------------------------------------------------- tracking errors
class SE3Errors(NamedTuple):
    r"""Tracking errors on SE(3), all in the body frame of the actual pose g.

    Attributes
    ----------
    e_g : ndarray, shape (..., 6)
        :math:`\log(g_d^{-1}g)^\vee`, the twist that carries the desired frame to the actual one.
    e_V : ndarray, shape (..., 6)
        :math:`V - \mathrm{Ad}_{g^{-1}g_d}V_d`, the body velocity of :math:`g_e = g_d^{-1}g`.
    a_d : ndarray, shape (..., 6)
        :math:`\tfrac{d}{dt}(\mathrm{Ad}_{g^{-1}g_d}V_d) = \mathrm{Ad}_{g^{-1}g_d}\dot V_d
        - \mathrm{ad}_{e_V}\mathrm{Ad}_{g^{-1}g_d}V_d`, so that :math:`\dot e_V = \dot V - a_d` (zero if
        ``dVb_d`` was not given).
    """

    e_g: FloatArray
    e_V: FloatArray
    a_d: FloatArray


def se3_tracking_errors(
    g: ArrayLike, Vb: ArrayLike, g_d: ArrayLike, Vb_d: ArrayLike, dVb_d: ArrayLike | None = None
) -> SE3Errors:
    r"""Pose and twist errors on SE(3) for an object-space tracking law.

    Choice. With :math:`g_e = g_d^{-1}g` (the actual frame seen from the desired one),

    .. math:: e_g = \log(g_e)^\vee, \qquad e_V = V - \mathrm{Ad}_{g_e^{-1}}V_d,

    V, V_d body velocities. Then :math:`\dot g_e = -\hat V_d g_e + g_e\hat V = g_e\hat e_V`: e_V is exactly the body
    velocity of g_e, and

    .. math:: \dot e_g = \mathrm{dlog}(e_g)\,e_V = e_V + \tfrac12\mathrm{ad}_{e_g}e_V + O(\|e_g\|^2\|e_V\|),
              \qquad \dot e_V = \dot V - a_d,

    with :func:`dlog_se3` and the transported feed-forward :math:`a_d` (see :class:`SE3Errors`). To first order in
    the errors, a law that makes :math:`\dot V = a_d - K_ve_V - K_pe_g` gives
    :math:`\ddot e_g + K_v\dot e_g + K_pe_g = 0`. Using :math:`\dot V_d` in place of :math:`a_d` (the printed
    object-space law) adds :math:`(I - \mathrm{Ad}_{g_e^{-1}})\dot V_d + \mathrm{ad}_{e_V}\mathrm{Ad}_{g_e^{-1}}V_d
    \approx \mathrm{ad}_{e_g}\dot V_d + \mathrm{ad}_{e_V}V_d`, terms linear in the errors whose size is set by the
    desired motion: harmless for slow trajectories and high gains, but not zero.

    Parameters
    ----------
    g, g_d : array-like, shape (..., 4, 4)
        Actual and desired poses (e.g. g_po).
    Vb, Vb_d : array-like, shape (..., 6)
        Actual and desired body velocities.
    dVb_d : array-like, shape (..., 6), optional
        Desired body acceleration, for ``a_d``.

    Returns
    -------
    SE3Errors
    """
    G_ = as_array(g, "g", (4, 4))
    Gd = as_array(g_d, "g_d", (4, 4))
    check_se3(G_, "g")
    check_se3(Gd, "g_d")
    V = as_array(Vb, "Vb", (6,))
    Vd = as_array(Vb_d, "Vb_d", (6,))
    check_finite(V, "Vb")
    check_finite(Vd, "Vb_d")
    ge = inv_se3(Gd, check=False) @ G_
    e_g = log_se3(ge, check=False)
    Ad = adjoint_inv(ge, check=False)
    Vd_t = np.einsum("...ij,...j->...i", Ad, Vd)
    e_V = V - Vd_t
    if dVb_d is None:
        a_d = np.zeros(np.broadcast_shapes(e_V.shape, e_g.shape))
    else:
        dVd = as_array(dVb_d, "dVb_d", (6,))
        check_finite(dVd, "dVb_d")
        a_d = np.einsum("...ij,...j->...i", Ad, dVd) - np.einsum("...ij,...j->...i", ad(e_V), Vd_t)
    shape = np.broadcast_shapes(e_g.shape, e_V.shape, a_d.shape)
    return SE3Errors(*(np.broadcast_to(x, shape).copy() for x in (e_g, e_V, a_d)))


def dlog_se3(xi: ArrayLike) -> FloatArray:
    r"""The matrix :math:`\mathrm{dlog}(\xi)` with :math:`\tfrac{d}{dt}\log(g)^\vee = \mathrm{dlog}(\xi)V^b` for
    :math:`g = \exp(\hat\xi)` (the inverse of the right Jacobian of SE(3)).

    :math:`V^b = J_r(\xi)\dot\xi` with :math:`J_r(\xi) = \int_0^1 \exp(-s\,\mathrm{ad}_\xi)\,ds =
    \sum_k (-\mathrm{ad}_\xi)^k/(k+1)!`, evaluated exactly as the upper-right block of
    :math:`\exp\begin{bmatrix}-\mathrm{ad}_\xi & I\\ 0 & 0\end{bmatrix}`; then
    :math:`\mathrm{dlog} = J_r^{-1} = I + \tfrac12\mathrm{ad}_\xi + \tfrac1{12}\mathrm{ad}_\xi^2 + \cdots`
    (valid for rotation angles below 2π; log_se3 returns angles in [0, π]).

    Parameters
    ----------
    xi : array-like, shape (..., 6)

    Returns
    -------
    ndarray, shape (..., 6, 6)
    """
    x = as_array(xi, "xi", (6,))
    check_finite(x, "xi")
    turns = np.linalg.norm(x[..., 3:], axis=-1) / (2 * np.pi)
    k = np.rint(turns)
    if np.any((k >= 1) & (np.abs(turns - k) < 1e-6)):  # J_r has eigenvalues (1 - e^{±i|ω|})/(∓i|ω|), zero at 2πk
        raise SingularConfigurationError(
            "xi: dlog_se3 is singular at a rotation angle |ω| = 2πk (k >= 1), got |ω| = "
            f"{float(np.max(turns)) * 2 * np.pi:.9g}; use log_se3's angles in [0, π]"
        )
    A = np.zeros(x.shape[:-1] + (12, 12))
    A[..., :6, :6] = -ad(x)
    A[..., :6, 6:] = np.eye(6)
    import scipy.linalg  # deferred: scipy.linalg costs a visible share of import handdyn

    Jr = scipy.linalg.expm(A)[..., :6, 6:]
    return np.linalg.solve(Jr, np.broadcast_to(np.eye(6), Jr.shape))

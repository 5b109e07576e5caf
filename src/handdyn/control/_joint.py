r"""Control of robots and hands (MLS §6.5).

Joint-space control (this part of the module is self-contained):

* :func:`computed_torque` (MLS §4.5, recalled in §6.5):
  :math:`\tau = M(\theta)(\ddot\theta_d - K_v\dot e - K_p e) + C(\theta, \dot\theta)\dot\theta + N(\theta, \dot\theta)`
  with :math:`e = \theta - \theta_d`, which under the exact model gives the linear
  error dynamics :math:`\ddot e + K_v\dot e + K_p e = 0`;
* :func:`pd_gravity_compensation` (MLS §4.5): :math:`\tau = -K_p e - K_v\dot e + G(\theta)`, asymptotically
  stable to a set point by the Lyapunov function :func:`pd_lyapunov`.

Gains are scalars, (n,) diagonals or (n, n) symmetric positive definite matrices (:func:`gain_matrix`); states
broadcast over leading batch axes. Trajectories and SE(3) tracking errors are in :mod:`handdyn.trajectory`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array, as_int, check_finite
from ..chains import AnyChain, as_chain, gravity_forces, inverse_dynamics, mass_matrix
from ..errors import InputError, ShapeError

__all__ = ["computed_torque", "gain_matrix", "pd_gravity_compensation", "pd_lyapunov"]

_SYM_TOL = 1e-12  # relative asymmetry accepted in a gain matrix (rounding of a product like A Aᵀ)


def gain_matrix(K: ArrayLike, n: int, name: str = "K") -> FloatArray:
    r"""A gain as an (n, n) symmetric positive definite matrix.

    Parameters
    ----------
    K : float, array-like of shape (n,) or (n, n)
        A scalar k > 0 (k I), a positive diagonal, or a symmetric positive definite matrix.
    n : int
        Size.
    name : str
        The argument's name, for the error message.

    Returns
    -------
    ndarray, shape (n, n)

    Raises
    ------
    ShapeError
        For any other shape.
    InputError
        If the gain is not finite, symmetric or positive definite (the message names it and gives its smallest
        eigenvalue).

    Examples
    --------
    >>> gain_matrix(4.0, 2, "Kp")
    array([[4., 0.],
           [0., 4.]])
    """
    n = as_int(n, "n", minimum=1)
    if isinstance(K, (str, bytes)):
        raise InputError(f"{name}: expected a number, an ({n},) diagonal or an ({n}, {n}) matrix, got {K!r}")
    a = as_array(K, name)
    check_finite(a, name)
    if a.ndim == 0:
        if a <= 0:
            raise InputError(f"{name}: expected a positive definite gain, got the scalar {float(a):g} <= 0")
        return float(a) * np.eye(n)
    if a.shape == (n,):
        if np.any(a <= 0):
            raise InputError(f"{name}: expected a positive definite gain, got the diagonal {a} with entries <= 0")
        return np.diag(a)
    if a.shape != (n, n):
        raise ShapeError(f"{name}: expected a scalar, shape ({n},) or ({n}, {n}), got shape {a.shape}")
    scale = max(1.0, float(np.abs(a).max()))
    if float(np.abs(a - a.T).max()) > _SYM_TOL * scale:
        raise InputError(f"{name}: expected a symmetric matrix, got max |K - K^T| = {float(np.abs(a - a.T).max()):.3g}")
    lam = float(np.linalg.eigvalsh(0.5 * (a + a.T)).min())
    if lam <= 0:
        raise InputError(f"{name}: expected a positive definite matrix, got smallest eigenvalue {lam:.3g}")
    return 0.5 * (a + a.T)


def _apply(K: FloatArray, x: FloatArray) -> FloatArray:
    return np.einsum("ij,...j->...i", K, x)


def _states(chain: AnyChain, **arrays: ArrayLike) -> list[FloatArray]:
    out = []
    for name, x in arrays.items():
        a = as_array(x, name, (chain.n,))
        check_finite(a, name)
        out.append(a)
    return out


def computed_torque(
    chain: AnyChain,
    theta: ArrayLike,
    dtheta: ArrayLike,
    theta_d: ArrayLike,
    dtheta_d: ArrayLike,
    ddtheta_d: ArrayLike,
    Kp: ArrayLike,
    Kv: ArrayLike,
) -> FloatArray:
    r"""The computed-torque law (MLS §4.5, recalled in §6.5).

    .. math:: \tau = M(\theta)\big(\ddot\theta_d - K_v\dot e - K_p e\big) + C(\theta, \dot\theta)\dot\theta
              + N(\theta, \dot\theta), \qquad e = \theta - \theta_d,

    evaluated as one recursive Newton–Euler pass, :math:`\tau = \mathrm{ID}(\theta, \dot\theta, a)` with
    :math:`a = \ddot\theta_d - K_v\dot e - K_p e` (:func:`handdyn.inverse_dynamics`; N includes the chain's damping).
    Under the exact model :math:`M\ddot\theta + C\dot\theta + N = \tau`, so :math:`\ddot\theta = a`, i.e.

    .. math:: \ddot e + K_v\dot e + K_p e = 0,

    exponentially stable for symmetric positive definite gains; with diagonal gains each joint error obeys
    :math:`\ddot e_i + k_{v,i}\dot e_i + k_{p,i}e_i = 0` (rates: the roots of :math:`s^2 + k_v s + k_p`).

    Sign convention: with :math:`e = \theta - \theta_d` the law carries :math:`-K_v\dot e - K_p e`; texts that
    define :math:`e = \theta_d - \theta` must write :math:`+K_v\dot e + K_p e`. The slides of MLS ch. 6 print
    :math:`e = \theta_d - \theta` together with :math:`-K_v\dot e - K_p e`, which would give
    :math:`\ddot e - K_v\dot e - K_p e = 0`, an unstable loop; handdyn uses :math:`e = \theta - \theta_d`.

    Parameters
    ----------
    chain : Chain or ChainSet
    theta, dtheta : array-like, shape (..., n)
        The measured state.
    theta_d, dtheta_d, ddtheta_d : array-like, shape (..., n)
        The desired trajectory at this time.
    Kp, Kv : float, array-like (n,) or (n, n)
        Symmetric positive definite gains (see :func:`gain_matrix`), in 1/s² and 1/s.

    Returns
    -------
    ndarray, shape (..., n)
        Joint torques.

    Examples
    --------
    On the desired trajectory the law is the inverse dynamics of the desired motion:

    >>> import handdyn as hd
    >>> arm = hd.planar_chain([1.0, 1.0], [1.0, 1.0])
    >>> th, dth, ddth = np.array([0.3, -0.2]), np.array([0.1, 0.4]), np.array([1.0, -1.0])
    >>> tau = hd.computed_torque(arm, th, dth, th, dth, ddth, Kp=25.0, Kv=10.0)
    >>> bool(np.allclose(tau, hd.inverse_dynamics(arm, th, dth, ddth)))
    True
    """
    chain = as_chain(chain)
    n = chain.n
    th, dth, thd, dthd, ddthd = _states(chain, theta=theta, dtheta=dtheta, theta_d=theta_d, dtheta_d=dtheta_d,
                                        ddtheta_d=ddtheta_d)
    P = gain_matrix(Kp, n, "Kp")
    D = gain_matrix(Kv, n, "Kv")
    a = ddthd - _apply(D, dth - dthd) - _apply(P, th - thd)
    return inverse_dynamics(chain, th, dth, a)


def pd_gravity_compensation(
    chain: AnyChain,
    theta: ArrayLike,
    dtheta: ArrayLike,
    theta_d: ArrayLike,
    Kp: ArrayLike,
    Kv: ArrayLike,
    dtheta_d: ArrayLike | None = None,
) -> FloatArray:
    r"""PD control with gravity compensation (MLS §4.5).

    .. math:: \tau = -K_p e - K_v\dot e + G(\theta), \qquad
              e = \theta - \theta_d,\quad \dot e = \dot\theta - \dot\theta_d,

    with G the gravity part of N (:func:`handdyn.gravity_forces`). For a set point (:math:`\dot\theta_d = 0`, the
    default) the closed loop :math:`M\ddot\theta + C\dot\theta + b\dot\theta + K_v\dot\theta + K_p e = 0` has the
    Lyapunov function :func:`pd_lyapunov`, :math:`V = \tfrac12\dot\theta^TM\dot\theta + \tfrac12 e^TK_pe`, with
    :math:`\dot V = -\dot\theta^T(K_v + \mathrm{diag}(b))\dot\theta \le 0` (by the skew-symmetry of Ṁ − 2C); by
    LaSalle the set point is asymptotically stable. It needs no model beyond G.

    Parameters
    ----------
    chain : Chain or ChainSet
    theta, dtheta, theta_d : array-like, shape (..., n)
    Kp, Kv : float, array-like (n,) or (n, n)
        Symmetric positive definite gains.
    dtheta_d : array-like, shape (..., n), optional
        Desired velocity (default 0, a set point).

    Returns
    -------
    ndarray, shape (..., n)
    """
    chain = as_chain(chain)
    n = chain.n
    th, dth, thd = _states(chain, theta=theta, dtheta=dtheta, theta_d=theta_d)
    de = dth if dtheta_d is None else dth - _states(chain, dtheta_d=dtheta_d)[0]
    P = gain_matrix(Kp, n, "Kp")
    D = gain_matrix(Kv, n, "Kv")
    return -_apply(P, th - thd) - _apply(D, de) + gravity_forces(chain, th)


def pd_lyapunov(chain: AnyChain, theta: ArrayLike, dtheta: ArrayLike, theta_d: ArrayLike, Kp: ArrayLike) -> FloatArray:
    r"""The Lyapunov function of PD control with gravity compensation (MLS §4.5):
    :math:`V = \tfrac12\dot\theta^T M(\theta)\dot\theta + \tfrac12 e^T K_p e`, shape (...)."""
    chain = as_chain(chain)
    th, dth, thd = _states(chain, theta=theta, dtheta=dtheta, theta_d=theta_d)
    P = gain_matrix(Kp, chain.n, "Kp")
    e = th - thd
    M = mass_matrix(chain, th)
    return 0.5 * np.einsum("...i,...ij,...j->...", dth, M, dth) + 0.5 * np.einsum("...i,ij,...j->...", e, P, e)

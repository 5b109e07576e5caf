r"""Open-chain dynamics in product-of-exponentials form (MLS chapter 4).

The equations of motion are MLS (4.23),

.. math:: M(\theta)\ddot\theta + C(\theta, \dot\theta)\dot\theta + N(\theta, \dot\theta) = \tau,

with :math:`M = \sum_i J_i^T \mathcal M_i J_i` (MLS (4.19)), *C* from the Christoffel symbols of the exact
:math:`\partial M/\partial\theta` (MLS (4.22)) and *N* gravity plus viscous damping.

How they are computed. With the spatial joint twists :math:`\xi_j'` (columns of :math:`J^s`), the spatial inertia
of link *i*, :math:`\mathcal M^s_i = \mathrm{Ad}^{-T}_{g_{sl_i}}\mathcal M_i\mathrm{Ad}^{-1}_{g_{sl_i}}`, and the
composite inertias :math:`\mathcal K_i = \sum_{k\ge i}\mathcal M^s_k`, the inertia matrix is

.. math:: M_{jk} = \xi_j'^T \mathcal K_{\max(j,k)} \xi_k',

and, since :math:`\partial\xi_j'/\partial\theta_l = [\xi_l', \xi_j']` for l < j and
:math:`\partial\mathcal K_m/\partial\theta_l = -\mathrm{ad}_{\xi_l'}^T\mathcal K_{\max(m,l)} -
\mathcal K_{\max(m,l)}\mathrm{ad}_{\xi_l'}`, for j ≤ k

.. math::
    \frac{\partial M_{jk}}{\partial\theta_l} =
    \begin{cases} 0 & l < j \\
    [\xi_j', \xi_l']^T \mathcal K_k \xi_k' & j \le l < k \\
    [\xi_j', \xi_l']^T \mathcal K_l \xi_k' + \xi_j'^T \mathcal K_l [\xi_k', \xi_l'] & l \ge k,\end{cases}

exact and without finite differences. The inverse dynamics is a separate algorithm, a spatial recursive
Newton–Euler pass, so that :math:`C\dot\theta` can be checked against it.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ._validation import FloatArray
from .chain import Chain, Kinematics, _as_chain, _backend, _spatial_velocities, _theta, kinematics
from .errors import SingularConfigurationError
from .screw import ad, adjoint_inv

__all__ = [
    "coriolis_matrix",
    "damping_forces",
    "dynamics_terms",
    "forward_dynamics",
    "gravity_forces",
    "inverse_dynamics",
    "mass_matrix",
    "mass_matrix_derivatives",
    "mass_matrix_dot",
    "nonlinear_forces",
]


class _Inertia(NamedTuple):
    kin: Kinematics
    K: FloatArray  # composite spatial inertias, (..., n, 6, 6)
    A: FloatArray  # K_i ξ'_i, (..., n, 6)


def _inertia(chain: Chain, theta: FloatArray) -> _Inertia:
    kin = kinematics(chain, theta)
    g_sl = kin.prefix @ chain.link_frames  # (..., n, 4, 4)
    Ai = adjoint_inv(g_sl)  # (..., n, 6, 6)
    Ms = np.swapaxes(Ai, -1, -2) @ chain.link_inertias @ Ai  # spatial inertias
    K = np.flip(np.cumsum(np.flip(Ms, axis=-3), axis=-3), axis=-3)  # suffix sums
    A = np.einsum("...ij,...j->...i", K, kin.xi)
    return _Inertia(kin, K, A)


def _mass_from(inr: _Inertia) -> FloatArray:
    full = np.einsum("...ja,...ka->...jk", inr.kin.xi, inr.A)  # ξ'_j · K_k ξ'_k, valid for j <= k
    return np.triu(full) + np.swapaxes(np.triu(full, 1), -1, -2)


def _dmass_from(inr: _Inertia) -> FloatArray:
    """dM[..., j, k, l] = ∂M_jk/∂θ_l."""
    xi, K, A = inr.kin.xi, inr.K, inr.A
    n = xi.shape[-2]
    B = np.einsum("...jab,...lb->...jla", ad(xi), xi)  # B[j, l] = [ξ'_j, ξ'_l]
    Q = np.einsum("...lab,...kb->...lka", K, xi)  # Q[l, k] = K_l ξ'_k
    T1 = np.einsum("...jla,...ka->...jkl", B, A)  # [ξ_j, ξ_l] · K_k ξ_k
    T2 = np.einsum("...jla,...lka->...jkl", B, Q) + np.einsum("...lja,...kla->...jkl", Q, B)
    j = np.arange(n)[:, None, None]
    k = np.arange(n)[None, :, None]
    l = np.arange(n)[None, None, :]
    mid = (j <= l) & (l < k)
    high = (l >= k) & (j <= k)
    dU = np.where(mid, T1, 0.0) + np.where(high, T2, 0.0)  # valid for j <= k
    strict_lower = np.broadcast_to(j > k, (n, n, n))
    return np.where(strict_lower, np.swapaxes(dU, -3, -2), dU)


def mass_matrix(chain: Chain, theta: ArrayLike, *, backend: str = "poe") -> FloatArray:
    r"""The inertia matrix :math:`M(\theta) = \sum_i J_i^T\mathcal M_i J_i` (MLS (4.19)).

    Equals Pinocchio's ``crba`` (symmetrised).

    Parameters
    ----------
    chain : Chain
    theta : array-like, shape (..., n)
    backend : {"poe", "pinocchio"}

    Returns
    -------
    ndarray, shape (..., n, n)
    """
    chain = _as_chain(chain)
    t = _theta(chain, theta)
    if _backend(chain, backend):
        return chain.pinocchio.batched(t, "mass_matrix", gravity=chain.gravity)  # type: ignore[union-attr]
    return _mass_from(_inertia(chain, t))


def mass_matrix_derivatives(chain: Chain, theta: ArrayLike) -> FloatArray:
    r"""The exact partial derivatives :math:`\partial M_{jk}/\partial\theta_l`, shape (..., n, n, n), index [j, k, l].

    See the module docstring for the closed form.
    """
    chain = _as_chain(chain)
    t = _theta(chain, theta)
    return _dmass_from(_inertia(chain, t))


def mass_matrix_dot(chain: Chain, theta: ArrayLike, dtheta: ArrayLike) -> FloatArray:
    r""":math:`\dot M = \sum_l \partial M/\partial\theta_l\,\dot\theta_l`, shape (..., n, n)."""
    chain = _as_chain(chain)
    t = _theta(chain, theta)
    dt = _theta(chain, dtheta, "dtheta")
    return np.einsum("...jkl,...l->...jk", _dmass_from(_inertia(chain, t)), dt)


def _coriolis_from(dM: FloatArray, dtheta: FloatArray) -> FloatArray:
    # C_ij = ½ Σ_k (∂M_ij/∂θ_k + ∂M_ik/∂θ_j − ∂M_kj/∂θ_i) θ̇_k   (MLS (4.22))
    a = np.einsum("...ijk,...k->...ij", dM, dtheta)
    b = np.einsum("...ikj,...k->...ij", dM, dtheta)
    c = np.einsum("...kji,...k->...ij", dM, dtheta)
    return 0.5 * (a + b - c)


def coriolis_matrix(chain: Chain, theta: ArrayLike, dtheta: ArrayLike, *, backend: str = "poe") -> FloatArray:
    r"""The Coriolis matrix from the Christoffel symbols of M (MLS (4.22)):

    .. math:: C_{ij} = \frac12\sum_k \Big(\frac{\partial M_{ij}}{\partial\theta_k}
              + \frac{\partial M_{ik}}{\partial\theta_j} - \frac{\partial M_{kj}}{\partial\theta_i}\Big)\dot\theta_k,

    so that :math:`\dot M - 2C` is skew-symmetric (MLS Lemma 4.2). Equals Pinocchio's ``computeCoriolisMatrix``.

    Parameters
    ----------
    chain : Chain
    theta, dtheta : array-like, shape (..., n)
    backend : {"poe", "pinocchio"}

    Returns
    -------
    ndarray, shape (..., n, n)
    """
    chain = _as_chain(chain)
    t = _theta(chain, theta)
    dt = _theta(chain, dtheta, "dtheta")
    if _backend(chain, backend):
        return chain.pinocchio.batched(t, "coriolis_matrix", dt, gravity=chain.gravity)  # type: ignore[union-attr]
    return _coriolis_from(_dmass_from(_inertia(chain, t)), dt)


def _gravity_from(chain: Chain, inr: _Inertia) -> FloatArray:
    # The gravity wrench on link i in s is M^s_i (gravity, 0); the generalised gravity force on the
    # left-hand side of (4.23) is N_j = -ξ'_j · Σ_{i≥j} M^s_i (gravity, 0) = -ξ'_j · K_j (gravity, 0).
    a_g = np.concatenate([chain.gravity, np.zeros(3)])
    return -np.einsum("...ja,...jab,b->...j", inr.kin.xi, inr.K, a_g)


def gravity_forces(chain: Chain, theta: ArrayLike, *, backend: str = "poe") -> FloatArray:
    r"""The gravity part of N: :math:`\partial V/\partial\theta` with V the potential energy (MLS (4.23)).

    Equals Pinocchio's ``computeGeneralizedGravity``.

    Parameters
    ----------
    chain : Chain
    theta : array-like, shape (..., n)

    Returns
    -------
    ndarray, shape (..., n)
    """
    chain = _as_chain(chain)
    t = _theta(chain, theta)
    if _backend(chain, backend):
        return chain.pinocchio.batched(t, "gravity_forces", gravity=chain.gravity)  # type: ignore[union-attr]
    return _gravity_from(chain, _inertia(chain, t))


def damping_forces(chain: Chain, dtheta: ArrayLike) -> FloatArray:
    """The viscous damping part of N, :math:`b_i\\dot\\theta_i`, shape (..., n)."""
    chain = _as_chain(chain)
    dt = _theta(chain, dtheta, "dtheta")
    return chain.damping * dt


def nonlinear_forces(chain: Chain, theta: ArrayLike, dtheta: ArrayLike) -> FloatArray:
    r""":math:`N(\theta, \dot\theta)`: gravity plus viscous damping, shape (..., n)."""
    chain = _as_chain(chain)
    return gravity_forces(chain, theta) + damping_forces(chain, dtheta)


def dynamics_terms(
    chain: Chain, theta: ArrayLike, dtheta: ArrayLike, *, backend: str = "poe"
) -> tuple[FloatArray, FloatArray, FloatArray]:
    r"""M, C and N of MLS (4.23) in one pass, sharing the kinematics.

    Parameters
    ----------
    chain : Chain
    theta, dtheta : array-like, shape (..., n)

    Returns
    -------
    M : ndarray, shape (..., n, n)
    C : ndarray, shape (..., n, n)
    N : ndarray, shape (..., n)
        Gravity plus damping.
    """
    chain = _as_chain(chain)
    t = _theta(chain, theta)
    dt = _theta(chain, dtheta, "dtheta")
    if _backend(chain, backend):
        b = chain.pinocchio
        assert b is not None
        N = b.batched(t, "gravity_forces", gravity=chain.gravity) + chain.damping * dt
        return (
            b.batched(t, "mass_matrix", gravity=chain.gravity),
            b.batched(t, "coriolis_matrix", dt, gravity=chain.gravity),
            N,
        )
    inr = _inertia(chain, t)
    M = _mass_from(inr)
    C = _coriolis_from(_dmass_from(inr), dt)
    N = _gravity_from(chain, inr) + chain.damping * dt
    return M, C, N


def inverse_dynamics(
    chain: Chain, theta: ArrayLike, dtheta: ArrayLike, ddtheta: ArrayLike, *, backend: str = "poe"
) -> FloatArray:
    r"""Joint torques :math:`\tau = M\ddot\theta + C\dot\theta + N` by a spatial recursive Newton–Euler pass.

    Independent of the Christoffel construction of *C* (so each checks the other). With the spatial link velocities
    :math:`V_i = \sum_{l\le i}\xi_l'\dot\theta_l` and accelerations
    :math:`\dot V_i = \sum_{l\le i}(\xi_l'\ddot\theta_l + \mathrm{ad}_{V_{l}}\xi_l'\dot\theta_l)`, the wrench link
    *i* needs is :math:`F_i = \mathcal M^s_i(\dot V_i - (g, 0)) - \mathrm{ad}_{V_i}^T\mathcal M^s_i V_i`, and
    :math:`\tau_j = \xi_j'^T\sum_{i\ge j}F_i + b_j\dot\theta_j`. Equals Pinocchio's ``rnea`` plus damping.

    Parameters
    ----------
    chain : Chain
    theta, dtheta, ddtheta : array-like, shape (..., n)

    Returns
    -------
    ndarray, shape (..., n)
    """
    chain = _as_chain(chain)
    t = _theta(chain, theta)
    dt = _theta(chain, dtheta, "dtheta")
    ddt = _theta(chain, ddtheta, "ddtheta")
    if _backend(chain, backend):
        return chain.pinocchio.batched(t, "inverse_dynamics", dt, ddt, gravity=chain.gravity) + chain.damping * dt  # type: ignore[union-attr]
    kin = kinematics(chain, t)
    xi = kin.xi
    g_sl = kin.prefix @ chain.link_frames
    Ai = adjoint_inv(g_sl)
    Ms = np.swapaxes(Ai, -1, -2) @ chain.link_inertias @ Ai
    V = _spatial_velocities(xi, dt)
    terms = xi * ddt[..., None] + np.einsum("...lab,...lb->...la", ad(V), xi) * dt[..., None]
    dV = np.cumsum(terms, axis=-2)
    a_g = np.concatenate([chain.gravity, np.zeros(3)])
    MV = np.einsum("...iab,...ib->...ia", Ms, V)
    F = np.einsum("...iab,...ib->...ia", Ms, dV - a_g) - np.einsum("...iba,...ib->...ia", ad(V), MV)
    Fc = np.flip(np.cumsum(np.flip(F, axis=-2), axis=-2), axis=-2)
    return np.einsum("...ja,...ja->...j", xi, Fc) + chain.damping * dt


def forward_dynamics(
    chain: Chain, theta: ArrayLike, dtheta: ArrayLike, tau: ArrayLike, *, backend: str = "poe"
) -> FloatArray:
    r"""Joint accelerations :math:`\ddot\theta = M^{-1}(\tau - C\dot\theta - N)` (MLS (4.23)).

    Parameters
    ----------
    chain : Chain
    theta, dtheta, tau : array-like, shape (..., n)

    Returns
    -------
    ndarray, shape (..., n)

    Raises
    ------
    SingularConfigurationError
        If M is singular (a link chain with zero inertia somewhere).
    """
    chain = _as_chain(chain)
    tq = _theta(chain, tau, "tau")
    M, C, N = dynamics_terms(chain, theta, dtheta, backend=backend)
    dt = _theta(chain, dtheta, "dtheta")
    rhs = tq - np.einsum("...ij,...j->...i", C, dt) - N
    try:
        L = np.linalg.cholesky(M)
    except np.linalg.LinAlgError as exc:
        raise SingularConfigurationError(
            "forward_dynamics: the inertia matrix M(theta) is not positive definite (a massless joint?)"
        ) from exc
    y = np.linalg.solve(L, rhs[..., None])
    return np.linalg.solve(np.swapaxes(L, -1, -2), y)[..., 0]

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

import math

import numpy as np
from numpy.typing import ArrayLike

from .. import _compiled as _k
from .._compiled.threads import run_chunks
from .._validation import FloatArray, as_array
from ..errors import SingularConfigurationError
from ._chain import AnyChain, ChainSet
from ._kinematics import _args, _broadcast, _flat, _pin, _status, _theta, as_chain, body_jacobian

__all__ = [
    "coriolis_matrix",
    "damping_forces",
    "dynamics_terms",
    "forward_dynamics",
    "gravity_forces",
    "inverse_dynamics",
    "kinetic_energy_chain",
    "mass_matrix",
    "mass_matrix_derivatives",
    "mass_matrix_dot",
    "nonlinear_forces",
    "potential_energy",
]


_E2 = np.empty((0, 0))
_E3 = np.empty((0, 0, 0))
_E4 = np.empty((0, 0, 0, 0))


def _terms(
    chain: AnyChain,
    t: FloatArray,
    dt: FloatArray | None,
    *,
    M: bool = False,
    dM: bool = False,
    C: bool = False,
    G: bool = False,
    threads: int | None = None,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Run the compiled terms kernel over the batch; returns (M, dM, C, G) shaped like the batch (unrequested
    entries are empty arrays)."""
    n = chain.n
    if dt is not None:
        t, dt = _broadcast(t, dt)
    batch = t.shape[:-1]
    B = math.prod(batch)
    out_M = np.empty((B, n, n)) if M else _E3
    out_dM = (np.zeros if isinstance(chain, ChainSet) else np.empty)((B, n, n, n)) if dM else _E4
    out_C = np.empty((B, n, n)) if C else _E3
    out_G = np.empty((B, n)) if G else _E2
    flat_t = t.reshape(B, n)
    flat_dt = dt.reshape(B, n) if dt is not None else flat_t
    p = chain.packed

    def part(sl: slice) -> int:
        return _k.terms_batch(p.rows, p.offsets, p.gravity, flat_t[sl], flat_dt[sl], M, dM, C, G, out_M[sl],
                              out_dM[sl], out_C[sl], out_G[sl])

    _status(run_chunks(part, B, threads), "theta, dtheta")
    return (
        out_M.reshape(batch + (n, n)) if M else out_M,
        out_dM.reshape(batch + (n, n, n)) if dM else out_dM,
        out_C.reshape(batch + (n, n)) if C else out_C,
        out_G.reshape(batch + (n,)) if G else out_G,
    )


def mass_matrix(chain: AnyChain, theta: ArrayLike, *, backend: str = "poe", threads: int | None = None
                ) -> FloatArray:
    r"""The inertia matrix :math:`M(\theta) = \sum_i J_i^T\mathcal M_i J_i` (MLS (4.19)).

    Equals Pinocchio's ``crba`` (symmetrised).

    Parameters
    ----------
    chain : Chain
    theta : array-like, shape (..., n)
    backend : {"poe", "pinocchio"}
    threads : int, optional
        Evaluate the batch in this many threads, the same bit for bit (:func:`forward_kinematics`).

    Returns
    -------
    ndarray, shape (..., n, n)
    """
    chain, pin, t = _args(chain, backend, theta)
    if pin:
        return _pin(chain, "mass_matrix", t)
    return _terms(chain, t, None, M=True, threads=threads)[0]


def mass_matrix_derivatives(chain: AnyChain, theta: ArrayLike, *, threads: int | None = None) -> FloatArray:
    r"""The exact partial derivatives :math:`\partial M_{jk}/\partial\theta_l`, shape (..., n, n, n), index [j, k, l].

    See the module docstring for the closed form; ``threads`` as for :func:`mass_matrix`.
    """
    chain = as_chain(chain)
    t = _theta(chain, theta, finite=False)
    return _terms(chain, t, None, dM=True, threads=threads)[1]


def mass_matrix_dot(chain: AnyChain, theta: ArrayLike, dtheta: ArrayLike) -> FloatArray:
    r""":math:`\dot M = \sum_l \partial M/\partial\theta_l\,\dot\theta_l`, shape (..., n, n)."""
    chain = as_chain(chain)
    t = _theta(chain, theta, finite=False)
    dt = _theta(chain, dtheta, "dtheta")
    return np.einsum("...jkl,...l->...jk", _terms(chain, t, None, dM=True)[1], dt)


def coriolis_matrix(chain: AnyChain, theta: ArrayLike, dtheta: ArrayLike, *, backend: str = "poe",
                    threads: int | None = None) -> FloatArray:
    r"""The Coriolis matrix from the Christoffel symbols of M (MLS (4.22)):

    .. math:: C_{ij} = \frac12\sum_k \Big(\frac{\partial M_{ij}}{\partial\theta_k}
              + \frac{\partial M_{ik}}{\partial\theta_j} - \frac{\partial M_{kj}}{\partial\theta_i}\Big)\dot\theta_k,

    so that :math:`\dot M - 2C` is skew-symmetric (MLS Lemma 4.2). Equals Pinocchio's ``computeCoriolisMatrix``.

    Parameters
    ----------
    chain : Chain
    theta, dtheta : array-like, shape (..., n)
    backend : {"poe", "pinocchio"}
    threads : int, optional
        As for :func:`mass_matrix`.

    Returns
    -------
    ndarray, shape (..., n, n)
    """
    chain, pin, t = _args(chain, backend, theta)
    dt = _theta(chain, dtheta, "dtheta", finite=False)
    if pin:
        return _pin(chain, "coriolis_matrix", t, dt)
    return _terms(chain, t, dt, C=True, threads=threads)[2]


def gravity_forces(chain: AnyChain, theta: ArrayLike, *, backend: str = "poe", threads: int | None = None
                   ) -> FloatArray:
    r"""The gravity part of N: :math:`\partial V/\partial\theta` with V the potential energy (MLS (4.23)),
    shape (..., n); Pinocchio's ``computeGeneralizedGravity``. Arguments as for :func:`mass_matrix`."""
    chain, pin, t = _args(chain, backend, theta)
    if pin:
        return _pin(chain, "gravity_forces", t)
    return _terms(chain, t, None, G=True, threads=threads)[3]


def damping_forces(chain: AnyChain, dtheta: ArrayLike) -> FloatArray:
    """The viscous damping part of N, :math:`b_i\\dot\\theta_i`, shape (..., n)."""
    chain = as_chain(chain)
    dt = _theta(chain, dtheta, "dtheta")
    return chain.damping * dt


def nonlinear_forces(chain: AnyChain, theta: ArrayLike, dtheta: ArrayLike) -> FloatArray:
    r""":math:`N(\theta, \dot\theta)`: gravity plus viscous damping, shape (..., n)."""
    chain = as_chain(chain)
    return gravity_forces(chain, theta) + damping_forces(chain, dtheta)


def dynamics_terms(
    chain: AnyChain, theta: ArrayLike, dtheta: ArrayLike, *, backend: str = "poe", threads: int | None = None
) -> tuple[FloatArray, FloatArray, FloatArray]:
    r"""M, C and N of MLS (4.23) in one pass, sharing the kinematics.

    Parameters
    ----------
    chain : Chain
    theta, dtheta : array-like, shape (..., n)
    backend : {"poe", "pinocchio"}
    threads : int, optional
        As for :func:`mass_matrix`.

    Returns
    -------
    M : ndarray, shape (..., n, n)
    C : ndarray, shape (..., n, n)
    N : ndarray, shape (..., n)
        Gravity plus damping.
    """
    chain, pin, t = _args(chain, backend, theta)
    dt = _theta(chain, dtheta, "dtheta", finite=False)
    if pin:
        N = _pin(chain, "gravity_forces", t) + chain.damping * dt
        return _pin(chain, "mass_matrix", t), _pin(chain, "coriolis_matrix", t, dt), N
    M, _, C, G = _terms(chain, t, dt, M=True, C=True, G=True, threads=threads)
    return M, C, G + chain.damping * dt


def _tip_torques(chain: AnyChain, theta: ArrayLike, wrench_tip: ArrayLike | None) -> FloatArray | float:
    """:math:`J^{bT}_{st}F_t` (MLS (3.63)) of the tools' wrenches ``wrench_tip`` (..., 6k), 0 without them."""
    if wrench_tip is None:
        return 0.0
    Ft = as_array(wrench_tip, "wrench_tip", (6 * len(chain.packed.g_st0),), finite=True)
    return np.einsum("...ai,...a->...i", body_jacobian(chain, theta), Ft)


def inverse_dynamics(
    chain: AnyChain,
    theta: ArrayLike,
    dtheta: ArrayLike,
    ddtheta: ArrayLike,
    *,
    wrench_tip: ArrayLike | None = None,
    backend: str = "poe",
    threads: int | None = None,
) -> FloatArray:
    r"""Joint torques :math:`\tau = M\ddot\theta + C\dot\theta + N` by a spatial recursive Newton–Euler pass.

    Independent of the Christoffel construction of *C* (so each checks the other). With the spatial link velocities
    :math:`V_i = \sum_{l\le i}\xi_l'\dot\theta_l` and accelerations
    :math:`\dot V_i = \sum_{l\le i}(\xi_l'\ddot\theta_l + \mathrm{ad}_{V_{l}}\xi_l'\dot\theta_l)`, the wrench link
    *i* needs is :math:`F_i = \mathcal M^s_i(\dot V_i - (g, 0)) - \mathrm{ad}_{V_i}^T\mathcal M^s_i V_i`, and
    :math:`\tau_j = \xi_j'^T\sum_{i\ge j}F_i + b_j\dot\theta_j`. Equals Pinocchio's ``rnea`` plus damping.

    With ``wrench_tip`` = :math:`F_t`, the wrench that the tool exerts on its environment, in the tool frame
    (Modern Robotics' ``Ftip``, reordered force first), the torques also carry :math:`J^{bT}_{st} F_t` (MLS (3.63)).

    Parameters
    ----------
    chain : Chain
    theta, dtheta, ddtheta : array-like, shape (..., n)
    wrench_tip : array-like, shape (..., 6), optional
        (f, τ) in the tool frame; for a ChainSet, (..., 6k), the tools' wrenches stacked.
    backend : {"poe", "pinocchio"}
    threads : int, optional
        As for :func:`mass_matrix`.

    Returns
    -------
    ndarray, shape (..., n)
    """
    chain, pin, t = _args(chain, backend, theta)
    dt = _theta(chain, dtheta, "dtheta", finite=False)
    ddt = _theta(chain, ddtheta, "ddtheta", finite=False)
    extra = _tip_torques(chain, t, wrench_tip)
    if pin:
        return _pin(chain, "inverse_dynamics", t, dt, ddt) + chain.damping * dt + extra
    t, dt, ddt = _broadcast(t, dt, ddt)
    out = np.empty(t.shape)
    p = chain.packed
    ft, fdt, fddt, view = _flat(t), _flat(dt), _flat(ddt), out.reshape(-1, chain.n)
    _status(run_chunks(lambda sl: _k.rnea_batch(p.rows, p.offsets, p.gravity, ft[sl], fdt[sl], fddt[sl], view[sl]),
                       len(ft), threads), "theta, dtheta, ddtheta")
    return out + chain.damping * dt + extra


def forward_dynamics(
    chain: AnyChain,
    theta: ArrayLike,
    dtheta: ArrayLike,
    tau: ArrayLike,
    *,
    wrench_tip: ArrayLike | None = None,
    backend: str = "poe",
) -> FloatArray:
    r"""Joint accelerations :math:`\ddot\theta = M^{-1}(\tau - C\dot\theta - N - J^{bT}_{st}F_t)` (MLS (4.23)).

    Parameters
    ----------
    chain : Chain
    theta, dtheta, tau : array-like, shape (..., n)
    wrench_tip : array-like, shape (..., 6), optional
        The wrench the tool exerts on its environment, (f, τ) in the tool frame (see :func:`inverse_dynamics`).

    Returns
    -------
    ndarray, shape (..., n)

    Raises
    ------
    SingularConfigurationError
        If M is singular (a link chain with zero inertia somewhere).
    """
    chain = as_chain(chain)
    tq = _theta(chain, tau, "tau")
    M, C, N = dynamics_terms(chain, theta, dtheta, backend=backend)
    dt = _theta(chain, dtheta, "dtheta", finite=False)
    rhs = tq - np.einsum("...ij,...j->...i", C, dt) - N
    if wrench_tip is not None:
        rhs = rhs - _tip_torques(chain, theta, wrench_tip)
    try:
        L = np.linalg.cholesky(M)
    except np.linalg.LinAlgError as exc:
        raise SingularConfigurationError(
            "forward_dynamics: the inertia matrix M(theta) is not positive definite (a massless joint?)"
        ) from exc
    y = np.linalg.solve(L, rhs[..., None])
    return np.linalg.solve(np.swapaxes(L, -1, -2), y)[..., 0]


def kinetic_energy_chain(chain: AnyChain, theta: ArrayLike, dtheta: ArrayLike) -> FloatArray:
    r"""Kinetic energy :math:`\tfrac12\dot\theta^TM(\theta)\dot\theta` (MLS (4.19)), shape (...)."""
    chain = as_chain(chain)
    dt = _theta(chain, dtheta, "dtheta")
    M = mass_matrix(chain, theta)
    # two two-operand contractions: NumPy's three-operand einsum takes its slow generic loop (10x over a batch)
    return 0.5 * np.einsum("...i,...i->...", dt, np.einsum("...ij,...j->...i", M, dt))


def potential_energy(chain: AnyChain, theta: ArrayLike) -> FloatArray:
    r"""Gravitational potential energy :math:`V(\theta) = -\sum_i m_i\,g\cdot p_{c_i}(\theta)`, shape (...),
    zero for centres of mass at the base origin; :func:`gravity_forces` is its gradient."""
    from ._kinematics import link_poses

    chain = as_chain(chain)
    t = _theta(chain, theta)
    g = link_poses(chain, t)  # (..., n, 4, 4)
    data = chain.packed.rows  # rows: mass (6), centre of mass at θ = 0 in the base frame (7:10)
    # the centre of mass moves with e^{ξ1θ1}···e^{ξiθi}; link_poses = prefix @ g_sl(0), so recover it from g_sl(0)
    frames = chain.link_frames
    com_link = np.einsum("nji,nj->ni", frames[:, :3, :3], data[:, 7:10] - frames[:, :3, 3])
    p = np.einsum("...nij,nj->...ni", g[..., :3, :3], com_link) + g[..., :3, 3]
    return -np.einsum("...n,n->...", p @ chain.gravity, data[:, 6])  # -Σ m_i g·p_i, two-operand contractions


r"""Kinematics and statics of inelastic tendons (MLS §6.4.1): extensions h(θ), the coupling matrix
P(θ) = ∂hᵀ/∂θ and its derivative, tendon velocities Pᵀθ̇, joint torques τ = P f and the forward dynamics of a
tendon-driven finger.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array
from ..chains import Chain, forward_dynamics
from ..errors import InputError
from ._network import TendonNetwork, _as_net, _eval, _need_theta, _theta


def tendon_extensions(net: TendonNetwork, theta: ArrayLike) -> FloatArray:
    r"""The tendon extensions :math:`e = h(\theta)`, shape (..., p), metres (actuator-end displacements).

    Parameters
    ----------
    net : TendonNetwork
    theta : array-like, shape (..., n)

    Raises
    ------
    InputError
        If θ is outside the domain of the routing.
    """
    net = _as_net(net)
    return np.array(_h(net, _theta(net, theta)))


def coupling_matrix(net: TendonNetwork, theta: ArrayLike | None) -> FloatArray:
    r"""The coupling matrix :math:`P(\theta) = \partial h^T/\partial\theta`, shape (..., n, p) (MLS §6.4.1).

    Joint torques are :math:`\tau = P f` for tendon tensions *f* (pulls, f ≥ 0) and tendon velocities
    :math:`\dot e = P^T\dot\theta`.

    Parameters
    ----------
    net : TendonNetwork
    theta : array-like, shape (..., n), or None
        None only for pulley networks, whose P is constant (then the result has shape (n, p)).

    Returns
    -------
    ndarray, shape (..., n, p)
    """
    net = _as_net(net)
    return np.array(_P(net, _need_theta(net, theta)))


def _P(net: TendonNetwork, t: FloatArray | None) -> FloatArray:
    """P for an already validated θ (a read-only view for pulley networks)."""
    if net.radii is not None:
        P0 = net.radii.T
        return P0 if t is None else np.broadcast_to(P0, t.shape[:-1] + P0.shape)
    assert t is not None
    Jh = _eval(net, net.jacobian_fn, t, (net.n_tendons, net.n_joints), "jacobian(theta)")
    return np.swapaxes(Jh, -1, -2)


def _h(net: TendonNetwork, t: FloatArray) -> FloatArray:
    return _eval(net, net.h_fn, t, (net.n_tendons,), "h(theta)")


def coupling_matrix_derivative(net: TendonNetwork, theta: ArrayLike) -> FloatArray:
    r""":math:`\partial P/\partial\theta`, shape (..., n, p, n): entry [j, i, k] is
    :math:`\partial P_{ji}/\partial\theta_k = \partial^2 h_i/\partial\theta_j\partial\theta_k`.

    Zero for pulley routings. Raises :class:`~handdyn.errors.InputError` for a network built from callables without
    ``hessian``.
    """
    net = _as_net(net)
    t = _theta(net, theta)
    H = _hessians(net, t)  # (..., p, n, n)
    return np.array(np.moveaxis(H, -3, -2))


def _hessians(net: TendonNetwork, t: FloatArray) -> FloatArray:
    if net.hessian_fn is None:
        raise InputError(
            f"net: tendon network {net.name!r} has no second derivatives of h; pass hessian= to TendonNetwork(...) "
            "(pulley and SymPy networks have them exactly)"
        )
    p, n = net.n_tendons, net.n_joints
    return _eval(net, net.hessian_fn, t, (p, n, n), "hessian(theta)")


def tendon_velocities(net: TendonNetwork, theta: ArrayLike, dtheta: ArrayLike) -> FloatArray:
    r"""Tendon velocities :math:`\dot e = P^T(\theta)\dot\theta`, shape (..., p)."""
    P = coupling_matrix(net, theta)
    dt = as_array(dtheta, "dtheta", (net.n_joints,), finite=True)
    return np.einsum("...ji,...j->...i", P, dt)


def tendon_torques(net: TendonNetwork, theta: ArrayLike | None, f: ArrayLike) -> FloatArray:
    r"""Joint torques :math:`\tau = P(\theta) f` of tendon tensions *f* (N, pulls), shape (..., n), N·m."""
    P = coupling_matrix(net, theta)
    ff = as_array(f, "f", (net.n_tendons,), finite=True)
    return np.einsum("...ji,...i->...j", P, ff)


def _check_pair(chain: Chain, net: TendonNetwork) -> tuple[Chain, TendonNetwork]:
    if not isinstance(chain, Chain):
        raise InputError(f"chain: expected a handdyn.Chain, got {type(chain).__name__}")
    net = _as_net(net)
    if chain.n != net.n_joints:
        raise InputError(f"net: expected a tendon network on the chain's {chain.n} joints, got {net.n_joints} joints")
    return chain, net


def tendon_forward_dynamics(
    chain: Chain, net: TendonNetwork, theta: ArrayLike, dtheta: ArrayLike, f: ArrayLike
) -> FloatArray:
    r"""Joint accelerations of a finger driven by inelastic tendons (MLS §6.4.1),

    .. math:: M(\theta)\ddot\theta + C(\theta, \dot\theta)\dot\theta + N(\theta, \dot\theta) = P(\theta) f.

    Parameters
    ----------
    chain : Chain
        The finger's links (M, C, N from :mod:`handdyn.chains`).
    net : TendonNetwork
    theta, dtheta : array-like, shape (..., n)
    f : array-like, shape (..., p)
        Tendon tensions (N); the model is only physical for f ≥ 0 (tendons cannot push), which is not enforced.

    Returns
    -------
    ndarray, shape (..., n)
    """
    chain, net = _check_pair(chain, net)
    return forward_dynamics(chain, theta, dtheta, tendon_torques(net, theta, f))

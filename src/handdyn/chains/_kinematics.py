r"""Kinematics of open chains and chain sets in product-of-exponentials form (MLS ch. 3): forward kinematics, link
poses, spatial and body Jacobians and their exact time derivatives, in compiled kernels batched over θ, or through
Pinocchio (``backend="pinocchio"``) for chains from URDF. The chain models are in :mod:`handdyn.chains._chain`."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .. import _compiled as _k
from .._compiled.threads import run_chunks
from .._validation import FloatArray, as_array
from ..errors import InputError
from ._chain import (
    AnyChain,
    Chain,
    ChainSet,
)

__all__ = [
    "as_chain",
    "body_jacobian",
    "body_jacobian_dot",
    "forward_kinematics",
    "link_poses",
    "spatial_jacobian",
    "spatial_jacobian_dot",
]


# ------------------------------------------------------------------------------------------ kinematics core
def _theta(chain: AnyChain, theta: ArrayLike, name: str = "theta", *, finite: bool = True) -> FloatArray:
    """``theta`` as a C-contiguous float64 array of shape (..., n); ``finite``: also checked finite (the kernels
    check it themselves, see :func:`_status`)."""
    fast = isinstance(theta, np.ndarray) and theta.dtype.kind in "fiub"  # real: complex and text go to as_array
    t = np.ascontiguousarray(theta, dtype=np.float64) if fast else None
    if t is None or t.ndim == 0 or t.shape[-1] != chain.n:
        t = np.ascontiguousarray(as_array(theta, name, (chain.n,)))
    if finite and not _k.all_finite(t):
        raise InputError(f"{name}: expected finite values, got NaN or inf")
    return t


def _status(code: int, names: str = "theta") -> None:
    """Raise for a kernel's non-zero status."""
    if code:
        raise InputError(f"{names}: expected finite values, got NaN or inf")


def _flat(t: FloatArray) -> FloatArray:
    return t.reshape(-1, t.shape[-1])


def _broadcast(*arrays: FloatArray) -> list[FloatArray]:
    """Broadcast states against each other (C-contiguous results); a no-op when the shapes already agree."""
    shape = arrays[0].shape
    if all(a.shape == shape for a in arrays):
        return list(arrays)
    return [np.ascontiguousarray(a) for a in np.broadcast_arrays(*arrays)]


def _backend(chain: AnyChain, backend: str) -> bool:
    if backend == "poe":
        return False
    if backend == "pinocchio":
        members = chain.chains if isinstance(chain, ChainSet) else (chain,)
        if any(c.pinocchio is None for c in members):
            raise InputError(
                "backend: 'pinocchio' needs a chain built by chain_from_urdf / hand_from_urdf; this chain has "
                "no Pinocchio model"
            )
        return True
    raise InputError(f"backend: expected 'poe' or 'pinocchio', got {backend!r}")


def _args(chain: AnyChain, backend: str, theta: ArrayLike) -> tuple[AnyChain, bool, FloatArray]:
    """The prologue of the public chain functions: the chain checked, whether ``backend`` asks for Pinocchio, and θ
    as a float64 array of shape (..., n) (its finiteness is left to the kernels, :func:`_status`)."""
    chain = as_chain(chain)
    t = _theta(chain, theta, finite=False)
    return chain, backend != "poe" and _backend(chain, backend), t


def forward_kinematics(chain: AnyChain, theta: ArrayLike, *, backend: str = "poe", threads: int | None = None
                       ) -> FloatArray:
    r"""The tool pose :math:`g_{st}(\theta) = e^{\hat\xi_1\theta_1}\cdots e^{\hat\xi_n\theta_n}g_{st}(0)` (MLS (3.3)).

    Parameters
    ----------
    chain : Chain
    theta : array-like, shape (..., n)
    backend : {"poe", "pinocchio"}
    threads : int, optional
        Evaluate the batch in this many threads (contiguous chunks; the kernels release the GIL). Default one.
        The results are the same bit for bit (every state is computed by the same arithmetic); ``backend="poe"``
        only. The other batched chain functions take the same argument.

    Returns
    -------
    ndarray, shape (..., 4, 4)
    """
    chain, pin, t = _args(chain, backend, theta)
    if pin:
        return _pin(chain, "forward_kinematics", t)
    p = chain.packed
    k = len(p.g_st0)
    out = np.empty(t.shape[:-1] + ((k,) if isinstance(chain, ChainSet) else ()) + (4, 4))
    ft, view = _flat(t), out.reshape(-1, k, 4, 4)
    _status(run_chunks(lambda sl: _k.fk_batch(p.rows, p.offsets, p.g_st0, ft[sl], view[sl]), len(ft), threads))
    return out


def link_poses(chain: AnyChain, theta: ArrayLike, *, threads: int | None = None) -> FloatArray:
    r"""The link poses :math:`g_{sl_i}(\theta) = e^{\hat\xi_1\theta_1}\cdots e^{\hat\xi_i\theta_i} g_{sl_i}(0)`
    (MLS (4.14)), shape (..., n, 4, 4)."""
    chain = as_chain(chain)
    t = _theta(chain, theta, finite=False)
    out = np.empty(t.shape + (4, 4))
    p = chain.packed
    ft, view = _flat(t), out.reshape(-1, chain.n, 4, 4)
    _status(run_chunks(lambda sl: _k.link_poses_batch(p.rows, p.offsets, p.link_frames, ft[sl], view[sl]), len(ft),
                       threads))
    return out


def _jac_out(chain: AnyChain, batch: tuple[int, ...]) -> tuple[FloatArray, FloatArray]:
    """Output array of a Jacobian (block diagonal for a ChainSet) and its (B, k, 6, N) kernel view."""
    k = len(chain.packed.g_st0)
    if isinstance(chain, ChainSet):
        out = np.zeros(batch + (6 * k, chain.n))
    else:
        out = np.empty(batch + (6, chain.n))
    return out, out.reshape(-1, k, 6, chain.n)


def _jacobian(chain: AnyChain, theta: ArrayLike, backend: str, body: bool, threads: int | None) -> FloatArray:
    """The spatial or the body Jacobian (``body``), compiled or through Pinocchio."""
    chain, pin, t = _args(chain, backend, theta)
    if pin:
        return _pin(chain, "body_jacobian" if body else "spatial_jacobian", t)
    out, view = _jac_out(chain, t.shape[:-1])
    p = chain.packed
    ft = _flat(t)
    _status(run_chunks(lambda sl: _k.jacobian_batch(p.rows, p.offsets, p.g_st0, ft[sl], body, view[sl]), len(ft),
                       threads))
    return out


def spatial_jacobian(chain: AnyChain, theta: ArrayLike, *, backend: str = "poe", threads: int | None = None
                     ) -> FloatArray:
    r"""The spatial manipulator Jacobian :math:`J^s_{st}(\theta) = [\xi_1\ \xi_2'\ \cdots\ \xi_n']` (MLS (3.54)).

    :math:`V^s_{st} = J^s_{st}\dot\theta`. Equals Pinocchio's frame Jacobian in ``WORLD`` reference when the base
    frame is the URDF world.

    Parameters
    ----------
    chain : Chain
    theta : array-like, shape (..., n)
    backend : {"poe", "pinocchio"}
    threads : int, optional
        As for :func:`forward_kinematics`.

    Returns
    -------
    ndarray, shape (..., 6, n)
        For a ChainSet of k chains, (..., 6k, n), block diagonal.
    """
    return _jacobian(chain, theta, backend, False, threads)


def body_jacobian(chain: AnyChain, theta: ArrayLike, *, backend: str = "poe", threads: int | None = None
                  ) -> FloatArray:
    r"""The body manipulator Jacobian :math:`J^b_{st}(\theta) = \mathrm{Ad}^{-1}_{g_{st}(\theta)} J^s_{st}(\theta)`
    (MLS (3.55)): :math:`V^b_{st} = J^b_{st}\dot\theta`, Pinocchio's frame Jacobian in ``LOCAL`` reference.
    Arguments and result as for :func:`spatial_jacobian`."""
    return _jacobian(chain, theta, backend, True, threads)


def _jacobian_dot(chain: AnyChain, theta: ArrayLike, dtheta: ArrayLike, backend: str, body: bool,
                  threads: int | None) -> FloatArray:
    """The time derivative of the spatial or the body Jacobian (``body``), compiled or through Pinocchio."""
    chain, pin, t = _args(chain, backend, theta)
    dt = _theta(chain, dtheta, "dtheta", finite=False)
    if pin:
        return _pin(chain, "body_jacobian_dot" if body else "spatial_jacobian_dot", t, dt)
    t, dt = _broadcast(t, dt)
    out, view = _jac_out(chain, t.shape[:-1])
    p = chain.packed
    ft, fdt = _flat(t), _flat(dt)
    _status(run_chunks(lambda sl: _k.jacobian_dot_batch(p.rows, p.offsets, p.g_st0, ft[sl], fdt[sl], body, view[sl]),
                       len(ft), threads), "theta, dtheta")
    return out


def spatial_jacobian_dot(chain: AnyChain, theta: ArrayLike, dtheta: ArrayLike, *, backend: str = "poe",
                         threads: int | None = None) -> FloatArray:
    r"""The time derivative of the spatial Jacobian along θ̇, exact.

    Column *j* is :math:`\dot\xi_j' = \sum_{l<j}[\xi_l', \xi_j']\dot\theta_l = [V^s_{j-1}, \xi_j']`, with
    :math:`V^s_{j-1}` the spatial velocity of link *j − 1*. Equals Pinocchio's
    ``getFrameJacobianTimeVariation(..., WORLD)``.

    Parameters
    ----------
    chain : Chain
    theta, dtheta : array-like, shape (..., n)
    backend : {"poe", "pinocchio"}
    threads : int, optional
        As for :func:`forward_kinematics`.

    Returns
    -------
    ndarray, shape (..., 6, n)
    """
    return _jacobian_dot(chain, theta, dtheta, backend, False, threads)


def body_jacobian_dot(chain: AnyChain, theta: ArrayLike, dtheta: ArrayLike, *, backend: str = "poe",
                      threads: int | None = None) -> FloatArray:
    r"""The time derivative of the body Jacobian along θ̇, exact: from :math:`J^b = \mathrm{Ad}^{-1}_{g_{st}} J^s`
    and :math:`\tfrac{d}{dt}\mathrm{Ad}^{-1}_{g} = -\mathrm{Ad}^{-1}_{g}\,\mathrm{ad}_{V^s}`,
    :math:`\dot J^b = \mathrm{Ad}^{-1}_{g_{st}}(\dot J^s - \mathrm{ad}_{V^s_{st}} J^s)`. Equals Pinocchio's
    ``getFrameJacobianTimeVariation(..., LOCAL)``. Arguments and result as for :func:`spatial_jacobian_dot`."""
    return _jacobian_dot(chain, theta, dtheta, backend, True, threads)


def as_chain(obj: Any, name: str = "chain") -> AnyChain:
    """Check that ``obj`` is a :class:`Chain` or :class:`ChainSet` (an :class:`InputError` naming ``name`` if not)."""
    if not isinstance(obj, Chain | ChainSet):
        raise InputError(f"{name}: expected a handdyn.Chain or ChainSet, got {type(obj).__name__}")
    return obj


_STACK = {"forward_kinematics"}
_BLOCK = {"spatial_jacobian", "body_jacobian", "spatial_jacobian_dot", "body_jacobian_dot", "mass_matrix",
          "coriolis_matrix"}


def _pin(chain: AnyChain, what: str, t: FloatArray, *extra: FloatArray) -> FloatArray:
    """Evaluate a quantity with Pinocchio (a loop over the batch), for a chain or a set of chains."""
    if isinstance(chain, Chain):
        assert chain.pinocchio is not None
        return chain.pinocchio.batched(t, what, *extra, gravity=chain.gravity)
    parts = []
    for c, sl in zip(chain.chains, chain.slices()):
        assert c.pinocchio is not None
        parts.append(c.pinocchio.batched(t[..., sl], what, *(e[..., sl] for e in extra), gravity=chain.gravity))
    if what in _STACK:
        return np.stack(parts, axis=-3)
    if what in _BLOCK:
        rows = sum(p.shape[-2] for p in parts)
        out = np.zeros(t.shape[:-1] + (rows, chain.n))
        r = 0
        for p, sl in zip(parts, chain.slices()):
            out[..., r : r + p.shape[-2], sl] = p
            r += p.shape[-2]
        return out
    return np.concatenate(parts, axis=-1)

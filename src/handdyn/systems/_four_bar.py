r"""The planar four-bar linkage of MLS Figure 6.1 (:func:`four_bar`): a planar chain of four rods with its loop closed.

M, C and N are the closed-form dynamics of the open chain (:class:`_PlanarChain`), A, Ȧ and h those of the loop
closure; :func:`four_bar` assembles them into a :class:`FourBar`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .. import _compiled as _k
from .._validation import FloatArray, as_array
from ..constrained import ConstrainedSystem
from ..errors import InputError, SingularConfigurationError
from ._constrained_util import _nonneg, _q

__all__ = ["FourBar", "four_bar"]

Fn = Callable[..., Any]
_ONE = (4,)  # the shape of one state


class _PlanarChain:
    r"""Closed-form dynamics of a planar chain of revolute joints (the chain of :func:`handdyn.planar_chain`).

    With joint positions :math:`p_j`, centres of mass :math:`c_i` and :math:`u_{ij} = c_i - p_j` (j ≤ i, else 0):
    :math:`M_{jk} = \sum_i m_iu_{ij}\cdot u_{ik} + I_i[j, k \le i]`, and since
    :math:`\partial u_{ij}/\partial q_l = \hat z\times u_{i,\max(j,l)}` (l ≤ i),
    :math:`\partial M_{jk}/\partial q_l =
    \sum_i m_i\big(u_{i,\max(j,l)}\times u_{ik} + u_{i,\max(k,l)}\times u_{ij}\big)` (planar cross products);
    C from the Christoffel symbols, gravity :math:`N_j = g\sum_i m_i(u_{ij})_x` for
    gravity along −y. A few vectorized NumPy operations, checked against :func:`handdyn.dynamics_terms`.
    """

    def __init__(self, L: FloatArray, m: FloatArray, r: FloatArray, I: FloatArray, g: float) -> None:
        self.L, self.m, self.r, self.I, self.g = L, m, r, I, g
        n = L.shape[0]
        ar = np.arange(n)
        self.mask = (ar[:, None] >= ar[None, :]).astype(float)  # [i, j]: j <= i
        self.imax = np.maximum.outer(ar, ar)  # [j, l] -> max(j, l)
        self.M_rot = np.einsum("i,ij,ik->jk", I, self.mask, self.mask)

    def _u(self, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        phi = np.cumsum(q, axis=-1)
        e = np.stack([np.cos(phi), np.sin(phi)], axis=-1)
        seg = self.L[:, None] * e
        p = np.cumsum(seg, axis=-2) - seg  # joint positions p_j = sum_{a<j} l_a e_a
        c = p + (self.r * self.L)[:, None] * e
        u = (c[..., :, None, :] - p[..., None, :, :]) * self.mask[:, :, None]
        return u, c

    def mass(self, q: FloatArray, u: FloatArray | None = None) -> FloatArray:
        u = self._u(q)[0] if u is None else u
        return np.einsum("i,...ija,...ika->...jk", self.m, u, u) + self.M_rot

    def coriolis(self, q: FloatArray, dq: FloatArray, u: FloatArray | None = None) -> FloatArray:
        u = self._u(q)[0] if u is None else u
        U = u[..., :, self.imax, :]  # [i, j, l] -> u_{i, max(j, l)}
        X = U[..., None, 0] * u[..., :, None, None, :, 1] - U[..., None, 1] * u[..., :, None, None, :, 0]
        dM = np.einsum("i,...ijlk->...jkl", self.m, X) + np.einsum("i,...iklj->...jkl", self.m, X)
        # C_ij = 1/2 sum_k (dM_ij/dq_k + dM_ik/dq_j - dM_kj/dq_i) dq_k   (MLS (4.22))
        a = np.einsum("...ijk,...k->...ij", dM, dq)
        b = np.einsum("...ikj,...k->...ij", dM, dq)
        c = np.einsum("...kji,...k->...ij", dM, dq)
        return 0.5 * (a + b - c)

    def gravity(self, q: FloatArray, u: FloatArray | None = None) -> FloatArray:
        u = self._u(q)[0] if u is None else u
        return self.g * np.einsum("i,...ij->...j", self.m, u[..., 0])

    def potential(self, q: FloatArray) -> FloatArray:
        _, c = self._u(q)
        return self.g * np.einsum("i,...i->...", self.m, c[..., 1])


# --------------------------------------------------------------------------------------------------------------
# The planar four-bar linkage (MLS Figure 6.1)
# --------------------------------------------------------------------------------------------------------------


@dataclass(frozen=True, repr=False)
class FourBar(ConstrainedSystem):
    """The planar four-bar linkage as a 4-link chain with its loop closed; link 4 is the ground link."""

    lengths: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    masses: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    g: float = 9.81

    def assemble(self, theta1: ArrayLike, branch: int = 1) -> FloatArray:
        r"""A configuration on the loop for a crank angle θ1 (circle intersection; ``branch`` = ±1).

        Joint 1 is at the origin and joint 4 at :math:`(-l_4, 0)`; the angles satisfy all three constraints
        exactly (Σθ = 2π).

        Returns
        -------
        ndarray, shape (..., 4)

        Raises
        ------
        SingularConfigurationError
            If the loop cannot close at this θ1.
        """
        if branch not in (1, -1):
            raise InputError(f"branch: expected +1 or -1, got {branch!r}")
        l1, l2, l3, l4 = self.lengths
        t1 = as_array(theta1, "theta1", finite=True)
        p2 = np.stack([l1 * np.cos(t1), l1 * np.sin(t1)], axis=-1)
        p4 = np.broadcast_to(np.array([-l4, 0.0]), p2.shape)
        d = p4 - p2
        dist = np.linalg.norm(d, axis=-1)
        a = (l2**2 - l3**2 + dist**2) / (2 * dist)
        hh = l2**2 - a**2
        if np.any(hh < 0) or np.any(dist == 0):
            raise SingularConfigurationError(
                f"theta1: the loop does not close at theta1 = {theta1!r} for the lengths {self.lengths}"
            )
        u = d / dist[..., None]
        perp = np.stack([-u[..., 1], u[..., 0]], axis=-1)
        p3 = p2 + a[..., None] * u + branch * np.sqrt(hh)[..., None] * perp
        phi2 = np.arctan2(p3[..., 1] - p2[..., 1], p3[..., 0] - p2[..., 0])
        phi3 = np.arctan2(p4[..., 1] - p3[..., 1], p4[..., 0] - p3[..., 0])
        return np.stack([t1, phi2 - t1, phi3 - phi2, 2 * np.pi - phi3], axis=-1)

    def velocity(self, q: ArrayLike, dtheta1: ArrayLike) -> FloatArray:
        r"""The admissible velocity with crank rate θ̇1: :math:`\dot q_{2:4} = -A_{:,2:4}^{-1}A_{:,1}\dot\theta_1`.

        Returns
        -------
        ndarray, shape (..., 4)
        """
        qa = as_array(q, "q", (4,), finite=True)
        d1 = as_array(dtheta1, "dtheta1", finite=True)
        A = self.constraint(qa)
        try:
            rest = -np.linalg.solve(A[..., 1:], (A[..., 0] * d1[..., None])[..., None])[..., 0]
        except np.linalg.LinAlgError as exc:
            raise SingularConfigurationError(
                "q: the linkage is at a singular (toggle) configuration, the crank rate does not fix the velocity"
            ) from exc
        return np.concatenate([np.broadcast_to(d1[..., None], rest.shape[:-1] + (1,)), rest], axis=-1)


def four_bar(
    lengths: ArrayLike = (0.3, 1.0, 0.8, 1.0), masses: ArrayLike = (1.0, 1.0, 1.0, 1.0), g: float = 9.81
) -> FourBar:
    r"""The planar four-bar linkage (MLS Figure 6.1 and §6.1): q = (θ1, θ2, θ3, θ4), one degree of freedom.

    Four uniform rods form a planar chain (:func:`handdyn.planar_chain`, gravity −y in the plane), whose loop is
    closed by the three holonomic constraints, with :math:`\phi_i = \theta_1 + \dots + \theta_i`,

    .. math::
        h(q) = \Big(\sum_i l_i\cos\phi_i,\ \sum_i l_i\sin\phi_i,\ \theta_1 + \theta_2 + \theta_3 + \theta_4 - 2\pi\Big)
        = 0,\qquad A = \partial h/\partial q:

    the tip of link 4 is back at joint 1 with link 4's orientation fixed, so link 4 is the ground link, from
    (−l4, 0) to the origin. The default lengths make a Grashof crank-rocker (link 1 turns fully). M, C, N are
    those of the open chain :func:`handdyn.planar_chain` (uniform rods; closed-form NumPy, equal to
    :func:`handdyn.dynamics_terms` and so to Pinocchio).

    Parameters
    ----------
    lengths, masses : array-like, shape (4,)
    g : float

    Returns
    -------
    FourBar
        With ``assemble(theta1)`` and ``velocity(q, dtheta1)``.
    """
    L = as_array(lengths, "lengths", (4,), batch=False)
    ms = as_array(masses, "masses", (4,), batch=False)
    if np.any(L <= 0) or np.any(ms <= 0):
        raise InputError(f"lengths, masses: expected positive values, got {L} and {ms}")
    g = _nonneg(g, "g")
    kin = _PlanarChain(L, ms, np.full(4, 0.5), ms * L**2 / 12, g)
    constraint, constraint_dot, h = _loop_callables(L)
    mass, coriolis, forces, energy, terms = _chain_callables(kin, L)
    return FourBar(
        mass=mass,
        coriolis=coriolis,
        forces=forces,
        constraint=constraint,
        constraint_dot=constraint_dot,
        n=4,
        k=3,
        holonomic=h,
        energy=energy,
        vectorized=True,
        coordinates=("theta1", "theta2", "theta3", "theta4"),
        name="four-bar linkage",
        terms=terms,
        lengths=tuple(float(v) for v in L),  # type: ignore[arg-type]
        masses=tuple(float(v) for v in ms),  # type: ignore[arg-type]
        g=g,
    )


_TRI = np.tril(np.ones((4, 4)))


def _suffix(x: FloatArray) -> FloatArray:  # x[..., j] -> sum_{i >= j} x[..., i]
    return x @ _TRI


def _loop_A(c: FloatArray, s: FloatArray) -> FloatArray:  # c, s = l_i cos(phi_i), l_i sin(phi_i)
    A = np.empty(c.shape[:-1] + (3, 4))
    A[..., 0, :] = -_suffix(s)
    A[..., 1, :] = _suffix(c)
    A[..., 2, :] = 1.0
    return A


def _loop_Adot(c: FloatArray, s: FloatArray, dphi: FloatArray) -> FloatArray:
    Ad = np.zeros(c.shape[:-1] + (3, 4))
    Ad[..., 0, :] = -_suffix(c * dphi)
    Ad[..., 1, :] = -_suffix(s * dphi)
    return Ad


def _loop_callables(L: FloatArray) -> tuple[Fn, Fn, Fn]:
    """A(q), Ȧ(q, q̇) and h(q) of the loop closure of :func:`four_bar` with link lengths L."""

    def constraint(q: ArrayLike) -> FloatArray:
        phi = np.cumsum(_q(q), axis=-1)
        return _loop_A(L * np.cos(phi), L * np.sin(phi))

    def constraint_dot(q: ArrayLike, dq: ArrayLike) -> FloatArray:
        qa, da = np.broadcast_arrays(_q(q), _q(dq))
        phi = np.cumsum(qa, axis=-1)
        return _loop_Adot(L * np.cos(phi), L * np.sin(phi), np.cumsum(da, axis=-1))

    def h(q: ArrayLike) -> FloatArray:
        qa = _q(q)
        phi = np.cumsum(qa, axis=-1)
        return np.stack(
            [np.sum(L * np.cos(phi), axis=-1), np.sum(L * np.sin(phi), axis=-1), np.sum(qa, axis=-1) - 2 * np.pi],
            axis=-1,
        )

    return constraint, constraint_dot, h


def _chain_callables(kin: _PlanarChain, L: FloatArray) -> tuple[Fn, Fn, Fn, Fn, Fn]:
    """M(q), C(q, q̇), N(q, q̇), the energy (NumPy, vectorized) and ``terms`` (all five of MLS (6.5) by the
    compiled ``_compiled.loop_terms_*``: the same closed forms, checked against the NumPy ones in the tests)."""

    def mass(q: ArrayLike) -> FloatArray:
        return kin.mass(_q(q))

    def coriolis(q: ArrayLike, dq: ArrayLike) -> FloatArray:
        return kin.coriolis(_q(q), _q(dq))

    def forces(q: ArrayLike, dq: ArrayLike) -> FloatArray:
        return kin.gravity(_q(q))

    def energy(q: ArrayLike, dq: ArrayLike) -> FloatArray:
        qa, da = np.broadcast_arrays(_q(q), _q(dq))
        return 0.5 * np.einsum("...i,...ij,...j->...", da, kin.mass(qa), da) + kin.potential(qa)

    P = np.concatenate([L, kin.m, kin.r, kin.I, [kin.g]])  # the kernel's parameters, packed once

    def terms(q: ArrayLike, dq: ArrayLike) -> tuple[FloatArray, ...]:  # all five: one compiled call
        if type(q) is np.ndarray and type(dq) is np.ndarray and q.shape == _ONE and dq.shape == _ONE and (
                q.dtype == np.float64 and dq.dtype == np.float64):
            MC, N, AA = np.empty((2, 4, 4)), np.empty(4), np.empty((2, 3, 4))
            _k.loop_terms_one(P, q, dq, MC, N, AA)
            return MC[0], MC[1], N, AA[0], AA[1]
        qa, da = np.broadcast_arrays(_q(q), _q(dq))
        batch = qa.shape[:-1]
        Q = np.ascontiguousarray(qa.reshape(-1, 4))
        dQ = np.ascontiguousarray(da.reshape(-1, 4))
        B = Q.shape[0]
        M, C, N, A, Ad = np.empty((B, 4, 4)), np.empty((B, 4, 4)), np.empty((B, 4)), np.empty((B, 3, 4)), np.empty(
            (B, 3, 4))
        _k.loop_terms_batch(P, Q, dQ, M, C, N, A, Ad)
        return tuple(x.reshape(batch + x.shape[1:]) for x in (M, C, N, A, Ad))

    return mass, coriolis, forces, energy, terms

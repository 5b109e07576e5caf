r"""Projection onto the constraint manifold and the numeric Lagrange–d'Alembert reduction (MLS §6.1).

:func:`project` moves a state onto h(q) = 0, A(q)q̇ = 0 (Gauss–Newton steps on h, then the kinetic-energy-metric
projection of the velocity). :func:`reduce_system` eliminates the multipliers for a partition q = (q1, q2): the
result, a :class:`ReducedSystem`, is second order in q1 and first order in q2.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array, as_indices, as_int, as_scalar
from ..errors import ConstraintViolationError, InputError, ShapeError, SingularConfigurationError
from ._kkt import _cholesky
from ._system import (
    ConstrainedSystem,
    Fn,
    _check_system,
    _forces_arg,
    _h_rows,
    _holonomic,
    _out,
    _per_state,
    _states,
    _terms,
)

__all__ = ["ReducedSystem", "project", "reduce_system", "reduced_accelerations"]


def project(
    system: ConstrainedSystem,
    q: ArrayLike,
    dq: ArrayLike,
    *,
    tol: float = 1e-12,
    max_iter: int = 20,
) -> tuple[FloatArray, FloatArray]:
    r"""Project a state onto the constraint manifold: h(q) = 0, then A(q)q̇ = 0.

    Positions: Gauss–Newton steps :math:`q \leftarrow q - J^+h(q)` with :math:`J = \partial h/\partial q`
    (the holonomic rows of A), until :math:`\|h\| \le` ``tol`` (only if the system has a holonomic h).
    Velocities: the kinetic-energy-metric projection
    :math:`\dot q \leftarrow \dot q - M^{-1}A^T(AM^{-1}A^T)^{-1}A\dot q`, the closest admissible velocity in
    the norm :math:`\dot q^TM\dot q`.

    Parameters
    ----------
    system : ConstrainedSystem
    q, dq : array-like, shape (..., n)
    tol : float
        Tolerance on ‖h(q)‖.
    max_iter : int

    Returns
    -------
    q, dq : ndarray, shape (..., n)

    Raises
    ------
    ConstraintViolationError
        If the Newton iteration does not reach ``tol``.
    """
    _check_system(system)
    tol = as_scalar(tol, "tol", positive=True)
    max_iter = as_int(max_iter, "max_iter", minimum=1)
    qa, dqa = _states(system, q, dq)
    qa, dqa = qa.copy(), dqa.copy()
    batch, n = qa.shape[:-1], qa.shape[-1]
    v = system.vectorized
    if system.holonomic is not None:
        h = _holonomic(system, qa)
        for _ in range(max_iter):
            A = _out(_per_state(system.constraint, [qa], batch, v), "constraint(q)", (system.k, n), batch)
            rows = list(_h_rows(system, A.shape[-2], h.shape[-1]))
            J = A[..., rows, :]
            if float(np.max(np.linalg.norm(h, axis=-1), initial=0.0)) <= tol:
                break
            qa = qa - np.einsum("...ij,...j->...i", np.linalg.pinv(J), h)  # minimum-norm Gauss-Newton step
            h = _holonomic(system, qa)
        res = float(np.max(np.linalg.norm(h, axis=-1), initial=0.0))
        if res > tol:
            raise ConstraintViolationError(
                f"q: projection onto h(q) = 0 did not converge in {max_iter} iterations (|h| = {res:.3g} > {tol:g})"
            )
    t = _terms(system, qa, dqa)
    k = t.A.shape[-2]
    if k:
        L = _cholesky(t.M)
        Y = np.linalg.solve(L, np.swapaxes(t.A, -1, -2))  # L^-1 A^T
        Ad = np.einsum("...ki,...i->...k", t.A, dqa)
        S = np.swapaxes(Y, -1, -2) @ Y
        lam = np.linalg.solve(S, Ad[..., None])[..., 0]
        W = np.linalg.solve(np.swapaxes(L, -1, -2), Y)  # M^-1 A^T
        dqa = dqa - np.einsum("...ik,...k->...i", W, lam)
    return qa, dqa


# --------------------------------------------------------------------------------------------------------------
# Lagrange–d'Alembert reduction (numeric)
# --------------------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ReducedSystem:
    r"""The Lagrange–d'Alembert equations for a partition q = (q1, q2) with :math:`A_2` invertible (MLS §6.1).

    With :math:`\dot q_2 = B(q)\dot q_1`, :math:`B = -A_2^{-1}A_1`, every admissible velocity is
    :math:`\dot q = P(q)\dot q_1` with *P* the identity on the rows of q1 and *B* on the rows of q2. The reduced
    equations are second order in q1 and first order in q2,

    .. math::
        \underbrace{P^TMP}_{M_r}\ddot q_1 + \underbrace{P^T\big(M\dot P\dot q_1 + C\dot q + N\big)}_{b}
        = P^TF, \qquad \dot q_2 = B\dot q_1,

    i.e. MLS's :math:`(\frac{d}{dt}\frac{\partial L}{\partial\dot q_1} - \frac{\partial L}{\partial q_1} -
    \Upsilon_1) - A_1^TA_2^{-T}(\frac{d}{dt}\frac{\partial L}{\partial\dot q_2} - \frac{\partial L}{\partial q_2}
    - \Upsilon_2) = 0` with the constraint substituted. No multipliers appear.

    Parameters
    ----------
    mass : callable ``mass(q) -> (..., m, m)``
        :math:`M_r = P^TMP`, m = n − k.
    bias : callable ``bias(q, dq1) -> (..., m)``
        *b* above.
    velocity_map : callable ``velocity_map(q) -> (..., n, m)``
        *P*.
    independent : sequence of int
        Indices of q1 in q.
    n : int
    energy : callable ``energy(q, dq) -> (...)``, optional
        Energy of the full state.
    vectorized : bool
    name : str
    """

    mass: Fn
    bias: Fn
    velocity_map: Fn
    independent: tuple[int, ...]
    n: int
    energy: Fn | None = None
    vectorized: bool = True
    name: str = "reduced system"

    def __post_init__(self) -> None:
        for f in ("mass", "bias", "velocity_map"):
            if not callable(getattr(self, f)):
                raise InputError(f"{f}: expected a callable, got {getattr(self, f)!r}")
        object.__setattr__(self, "n", as_int(self.n, "n", minimum=1))
        object.__setattr__(self, "independent", as_indices(self.independent, "independent", self.n))

    @property
    def m(self) -> int:
        """Number of independent coordinates, n − k."""
        return len(self.independent)

    def __repr__(self) -> str:
        return f"ReducedSystem({self.name!r}, n={self.n}, independent={self.independent})"


def reduced_accelerations(
    system: ReducedSystem, q: ArrayLike, dq1: ArrayLike, F: ArrayLike | None = None
) -> FloatArray:
    r""":math:`\ddot q_1 = M_r^{-1}(P^TF - b)` of the Lagrange–d'Alembert equations.

    Parameters
    ----------
    system : ReducedSystem
    q : array-like, shape (..., n)
    dq1 : array-like, shape (..., m)
        Velocities of the independent coordinates.
    F : array-like, shape (..., n), optional
        Applied generalised forces in the full coordinates.

    Returns
    -------
    ndarray, shape (..., m)
    """
    _check_system(system, ReducedSystem)
    qa = as_array(q, "q", (system.n,), finite=True)
    d1 = as_array(dq1, "dq1", (system.m,), finite=True)
    try:
        batch = np.broadcast_shapes(qa.shape[:-1], d1.shape[:-1])
    except ValueError as exc:
        raise ShapeError(f"q, dq1: batch shapes {qa.shape[:-1]} and {d1.shape[:-1]} do not broadcast") from exc
    qa = np.broadcast_to(qa, batch + (system.n,))
    d1 = np.broadcast_to(d1, batch + (system.m,))
    return _reduced_core(system, qa, d1, _forces_arg(F, batch, system.n))


def _reduced_core(system: ReducedSystem, q: FloatArray, dq1: FloatArray, F: FloatArray) -> FloatArray:
    batch = F.shape[:-1]
    m, n, v = system.m, system.n, system.vectorized
    q = np.broadcast_to(q, batch + (n,))
    dq1 = np.broadcast_to(dq1, batch + (m,))
    Mr = _out(_per_state(system.mass, [q], batch, v), "mass(q)", (m, m), batch)
    b = _out(_per_state(system.bias, [q, dq1], batch, v), "bias(q, dq1)", (m,), batch)
    P = _out(_per_state(system.velocity_map, [q], batch, v), "velocity_map(q)", (n, m), batch)
    rhs = np.einsum("...im,...i->...m", P, F) - b
    L = _cholesky(Mr)
    y = np.linalg.solve(L, rhs[..., None])
    return np.asarray(np.linalg.solve(np.swapaxes(L, -1, -2), y)[..., 0], dtype=np.float64)


def reduce_system(system: ConstrainedSystem, independent: Sequence[int]) -> ReducedSystem:
    r"""The numeric Lagrange–d'Alembert reduction of a constrained system for a partition of q.

    *B* and its rate come from A and Ȧ: :math:`B = -A_2^{-1}A_1` and, differentiating :math:`A_2B = -A_1`,
    :math:`\dot B = -A_2^{-1}(\dot A_1 + \dot A_2B)`, so :math:`\dot P\dot q_1` has :math:`\dot B\dot q_1` on the
    rows of q2 and zero elsewhere.

    Parameters
    ----------
    system : ConstrainedSystem
    independent : sequence of int
        Indices of the n − k independent coordinates q1; the others, q2, must make :math:`A_2` invertible.

    Returns
    -------
    ReducedSystem

    Raises
    ------
    SingularConfigurationError
        When evaluated at a state where :math:`A_2` is singular.
    """
    _check_system(system)
    if system.n is None:
        raise InputError("system: reduce_system needs the dimension n of the system (ConstrainedSystem(n=...))")
    n = system.n
    ind = as_indices(independent, "independent", n)
    dep = tuple(i for i in range(n) if i not in ind)
    m = len(ind)
    if system.k is not None and m != n - system.k:
        raise InputError(f"independent: expected n - k = {n - system.k} indices, got {m}")

    def parts(q: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        batch = q.shape[:-1]
        A = _out(_per_state(system.constraint, [q], batch, system.vectorized), "constraint(q)", (None, n), batch)
        if A.shape[-2] != len(dep):
            raise InputError(f"independent: expected n - k = {n - A.shape[-2]} indices, got {m}")
        A1, A2 = A[..., ind], A[..., dep]
        s = np.linalg.svd(A2, compute_uv=False) if A2.shape[-1] else np.ones(batch + (1,))
        A2 = np.asarray(A2, dtype=np.float64)
        if np.any(s[..., -1] <= 1e-12 * np.maximum(s[..., 0], 1e-300)):
            raise SingularConfigurationError(
                f"independent: A2 (the columns {dep} of A) is singular at this configuration; "
                "choose other dependent coordinates"
            )
        B = np.asarray(-np.linalg.solve(A2, A1), dtype=np.float64)
        P = np.zeros(batch + (n, m))
        P[..., ind, :] = np.eye(m)
        P[..., dep, :] = B
        return A2, B, P

    def velocity_map(q: FloatArray) -> FloatArray:
        return parts(np.asarray(q, dtype=float))[2]

    def mass(q: FloatArray) -> FloatArray:
        q = np.asarray(q, dtype=float)
        P = parts(q)[2]
        M = _out(_per_state(system.mass, [q], q.shape[:-1], system.vectorized), "mass(q)", (n, n), q.shape[:-1])
        return np.swapaxes(P, -1, -2) @ M @ P

    def bias(q: FloatArray, dq1: FloatArray) -> FloatArray:
        q, dq1 = np.asarray(q, dtype=float), np.asarray(dq1, dtype=float)
        A2, B, P = parts(q)
        dq = np.einsum("...im,...m->...i", P, dq1)
        t = _terms(system, q, dq)
        Ad1, Ad2 = t.Adot[..., ind], t.Adot[..., dep]
        Bdot = -np.linalg.solve(A2, Ad1 + Ad2 @ B)
        Pdot_dq1 = np.zeros(q.shape)
        Pdot_dq1[..., dep] = np.einsum("...km,...m->...k", Bdot, dq1)
        f = np.einsum("...ij,...j->...i", t.M, Pdot_dq1) + np.einsum("...ij,...j->...i", t.C, dq) + t.N
        return np.einsum("...im,...i->...m", P, f)

    energy = system.energy
    if energy is not None and not system.vectorized:
        e1 = energy

        def energy(q: FloatArray, dq: FloatArray) -> Any:
            q, dq = np.broadcast_arrays(np.asarray(q, dtype=float), np.asarray(dq, dtype=float))
            return _per_state(e1, [q, dq], q.shape[:-1], False)

    return ReducedSystem(
        mass=mass,
        bias=bias,
        velocity_map=velocity_map,
        independent=ind,
        n=n,
        energy=energy,
        vectorized=True,  # the closures above evaluate batches themselves
        name=f"{system.name} (reduced)",
    )

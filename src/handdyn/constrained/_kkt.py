r"""Mechanical systems with Pfaffian constraints (MLS §6.1): multipliers, constraint forces, accelerations.

A system with configuration :math:`q \in \mathbb R^n` subject to *k* Pfaffian constraints
:math:`A(q)\dot q = 0` moves according to MLS (6.5),

.. math::
    M(q)\ddot q + C(q, \dot q)\dot q + N(q, \dot q) + A^T(q)\lambda = F,
    \qquad A(q)\ddot q + \dot A(q, \dot q)\dot q = 0,

the second equation being the time derivative of the constraint. Eliminating :math:`\ddot q` gives the Lagrange
multipliers of MLS (6.6),

.. math::
    \lambda = (A M^{-1} A^T)^{-1}\big(A M^{-1}(F - C\dot q - N) + \dot A\dot q\big),

and the generalised constraint force of the equation is :math:`A^T\lambda`: the force the constraint *exerts on the
system* is :math:`-A^T\lambda` (it sits on the left-hand side, with the inertial terms). Some slide sets print
:math:`-\dot A\dot q` in (6.6); that is a sign slip: differentiating :math:`A\dot q = 0` gives
:math:`A\ddot q = -\dot A\dot q`, hence the plus sign above (checked against SymPy in the tests).

**Sign convention against SymPy.** ``sympy.physics.mechanics.LagrangesMethod`` writes its equations as
``eom = d/dt(dL/dqd) - dL/dq + A_s^T lam - forcing = 0`` (with ``A_s`` the Jacobian of the constraint
equations with respect to the velocities), so for a constraint given to SymPy as ``hol_coneqs=[h]`` with
:math:`\partial h/\partial q = A`, or as ``nonhol_coneqs=[A q']``, its ``lam`` and ``solve_multipliers()`` equal
handdyn's λ. Its ``mass_matrix`` property, however, is ``[M | -A_s^T]`` (``lam_coeffs = -A_s``), so the
multipliers returned by ``LagrangesMethod.rhs()`` (and any solve of ``mass_matrix_full * x = forcing_full``) are
**-λ**. The tests check both relations.

How the equations are solved (:func:`solve_constrained`, the batched core that the hand-dynamics layer reuses).
With the Cholesky factor :math:`M = LL^T`, :math:`Y = L^{-1}A^T` (n×k) and :math:`z = L^{-1}(F - C\dot q - N)`,
the Schur complement is :math:`AM^{-1}A^T = Y^TY`. With the thin SVD :math:`Y = U\Sigma V^T`,

.. math::
    \lambda = V\big(\Sigma^{-1}U^Tz + \Sigma^{-2}V^T\dot A\dot q\big),\qquad
    \ddot q = L^{-T}(z - Y\lambda),

which never forms :math:`AM^{-1}A^T` explicitly (its condition number is the square of that of *Y*) and reveals
its rank. **Dependent constraints** (``σ_min < rcond · σ_max``) are rejected by default with a
:class:`~handdyn.errors.RankDeficientError`; with ``dependent="lstsq"`` the minimum-norm multipliers are returned
(the accelerations and the constraint force :math:`A^T\lambda` are still unique), a
:class:`RankDeficientWarning` reports it, and ``full_output=True`` returns the rank.
"""

from __future__ import annotations

import warnings
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from .. import _compiled as _k
from .._validation import FloatArray, as_array, check_finite, check_symmetric
from ..errors import InputError, RankDeficientError, ShapeError, SingularConfigurationError
from ._system import (
    _DEPENDENT,
    ConstrainedSystem,
    _check_system,
    _forces_arg,
    _out,
    _per_state,
    _raw_terms,
    _states,
    _terms,
)

__all__ = [
    "KKTSolution",
    "RankDeficientWarning",
    "constrained_accelerations",
    "constrained_dynamics",
    "constraint_forces",
    "multipliers",
    "solve_constrained",
]


class RankDeficientWarning(UserWarning):
    """Dependent constraints were solved in the least-squares sense (``dependent="lstsq"``)."""


class KKTSolution(NamedTuple):
    """Accelerations, multipliers and the numerical rank of the constraints (``full_output=True``)."""

    ddq: FloatArray
    lam: FloatArray
    rank: np.ndarray


# --------------------------------------------------------------------------------------------------------------
# The functional core
# --------------------------------------------------------------------------------------------------------------


def _cholesky(M: FloatArray) -> FloatArray:
    try:
        return np.asarray(np.linalg.cholesky(M), dtype=np.float64)
    except np.linalg.LinAlgError as exc:
        raise SingularConfigurationError(
            "M: the inertia matrix is not symmetric positive definite at this configuration "
            "(Cholesky factorisation failed)"
        ) from exc


def _rank_problem(s: FloatArray, rank: Any, k: int, dependent: str, rcond: float) -> None:
    deficient = np.asarray(rank < k)
    nbad = int(np.count_nonzero(deficient))
    where = "" if deficient.ndim == 0 else f" at {nbad} of {deficient.size} states"
    ratio = float(np.min(s[..., -1] / np.where(s[..., 0] > 0, s[..., 0], 1.0)))
    if dependent == "raise":
        raise RankDeficientError(
            f"A: the {k} constraints are dependent{where} (rank {int(np.min(rank))} < {k}; "
            f"smallest singular value of L^-1 A^T relative to the largest = {ratio:.3g} <= rcond = {rcond:g}); "
            "remove the redundant rows, or pass dependent='lstsq' for minimum-norm multipliers"
        )
    warnings.warn(
        f"A: the {k} constraints are dependent{where} (rank {int(np.min(rank))} < {k}): "
        "returning minimum-norm (least-squares) multipliers",
        RankDeficientWarning,
        stacklevel=4,
    )


def _solve_one(M: FloatArray, A: FloatArray, r: FloatArray, c: FloatArray, dependent: str, rcond: float) -> KKTSolution:
    """One state: compiled (``_compiled.kkt_solve_one``: the same equations with a QR of Y, whose R has the
    singular values of Y) when the constraints are independent for certain; else the SVD with plain matrix
    products."""
    k = A.shape[0]
    ddq, lam = np.empty(M.shape[0]), np.empty(k)
    if _k.kkt_solve_one(np.ascontiguousarray(M, dtype=np.float64), np.ascontiguousarray(A, dtype=np.float64),
                        np.ascontiguousarray(r, dtype=np.float64), np.ascontiguousarray(c, dtype=np.float64),
                        rcond, ddq, lam) == 0:
        return KKTSolution(ddq, lam, np.array(k))
    Li = np.linalg.inv(_cholesky(M))  # L^-1, triangular
    z = Li @ r
    if k == 0:
        return KKTSolution(Li.T @ z, np.zeros(0), np.array(0))
    Y = Li @ A.T
    U, s, Vt = np.linalg.svd(Y, full_matrices=False)
    keep = s > rcond * s[0]
    rank = int(keep.sum())
    if rank < k:
        _rank_problem(s, np.array(rank), k, dependent, rcond)
        s_safe = np.where(keep, s, 1.0)
        w = np.where(keep, (U.T @ z) / s_safe + (Vt @ c) / s_safe**2, 0.0)
    else:
        w = (U.T @ z) / s + (Vt @ c) / s**2
    lam = Vt.T @ w
    return KKTSolution(Li.T @ (z - Y @ lam), lam, np.array(rank))


_F64 = np.dtype(np.float64)
_NO_F = np.zeros(0)  # "F = 0" for the compiled kernel


def _one_state(M: Any, A: Any, r: Any, c: Any, rcond: float) -> tuple[FloatArray, FloatArray] | None:
    """solve_constrained of one state given as float64 arrays of matching shapes, by the compiled kernel, with
    no other check (the kernel returns a status unless every entry is finite, M symmetric positive definite, the
    constraints independent for certain and the result finite); None otherwise: the checked path then decides or
    raises."""
    if not (type(M) is np.ndarray and type(A) is np.ndarray and type(r) is np.ndarray and type(c) is np.ndarray):
        return None
    sm, sa = M.shape, A.shape
    if len(sm) != 2 or len(sa) != 2 or M.dtype is not _F64 or A.dtype is not _F64:
        return None
    n, k = sm[0], sa[0]
    if sm[1] != n or sa[1] != n or r.shape != (n,) or c.shape != (k,) or r.dtype is not _F64 or c.dtype is not _F64:
        return None
    ddq, lam = np.empty(n), np.empty(k)
    if _k.kkt_solve_one(M, A, r, c, rcond, ddq, lam) != 0:
        return None
    return ddq, lam


def _fast_forces(system: ConstrainedSystem, q: Any, dq: Any, F: Any) -> FloatArray | None:
    """F as :func:`_fast_dynamics` takes it when (q, q̇, F) is one state of finite float64 arrays of shape (n,)
    (F None: zero); None otherwise (the checked path)."""
    if type(q) is not np.ndarray or type(dq) is not np.ndarray:
        return None
    shape = q.shape
    if len(shape) != 1 or dq.shape != shape or q.dtype is not _F64 or dq.dtype is not _F64 or shape[0] == 0:
        return None
    if system.n is not None and shape[0] != system.n:
        return None
    if F is None:
        Fa = _NO_F
    elif type(F) is np.ndarray and F.shape == shape and F.dtype is _F64:
        Fa = F
    else:
        return None
    return Fa if _k.states_finite(q, dq, Fa) else None


def _fast_dynamics(system: ConstrainedSystem, raw: Any, dq: FloatArray, F: FloatArray) -> FloatArray | None:
    """(q̈, λ) of one state in one array (n + k,), from the callables' outputs ``raw``, by one compiled call
    (``_compiled.kkt_dynamics_one``: r, c, the finiteness and symmetry checks and the solve); None unless the
    outputs are float64 arrays of the right shapes and the kernel solved (the checked path then names the problem
    or takes the SVD)."""
    M, C, N, A, Ad = raw
    if not (type(M) is np.ndarray and type(C) is np.ndarray and type(N) is np.ndarray and type(A) is np.ndarray
            and type(Ad) is np.ndarray):
        return None
    n = dq.shape[0]
    sa = A.shape
    if M.shape != (n, n) or C.shape != (n, n) or N.shape != (n,) or len(sa) != 2 or sa[1] != n or Ad.shape != sa:
        return None
    if M.dtype is not _F64 or C.dtype is not _F64 or N.dtype is not _F64 or A.dtype is not _F64 or (
            Ad.dtype is not _F64) or (system.k is not None and sa[0] != system.k):
        return None
    out = np.empty(n + sa[0])
    if _k.kkt_dynamics_one(M, C, N, A, Ad, dq, F, system.rcond, out) != 0:
        return None
    return out


def _solve_batch(M: FloatArray, A: FloatArray, rhs: FloatArray, c: FloatArray, rcond: float) -> KKTSolution | None:
    """The batch by the compiled ``kkt_solve_batch`` (a loop of the one-state solve); None unless every state
    solved (then the NumPy path below decides the rank and names the problem)."""
    batch, n, k = M.shape[:-2], M.shape[-1], A.shape[-2]
    if not (M.dtype == A.dtype == rhs.dtype == c.dtype == np.float64):
        return None
    flat = (int(np.prod(batch)),)
    ddq, lam = np.empty(flat + (n,)), np.empty(flat + (k,))
    args = (np.ascontiguousarray(x.reshape(flat + x.shape[len(batch):])) for x in (M, A, rhs, c))
    if _k.kkt_solve_batch(*args, rcond, ddq, lam) != 0:
        return None
    return KKTSolution(ddq.reshape(batch + (n,)), lam.reshape(batch + (k,)), np.full(batch, k))


def _solve_core(
    M: FloatArray, A: FloatArray, rhs: FloatArray, c: FloatArray, dependent: str, rcond: float
) -> KKTSolution:
    """solve_constrained without argument checks; all arrays already broadcast to one batch shape."""
    if M.ndim == 2:
        return _solve_one(M, A, rhs, c, dependent, rcond)
    fast = _solve_batch(M, A, rhs, c, rcond)
    if fast is not None:
        return fast
    L = _cholesky(M)
    k = A.shape[-2]
    At = np.swapaxes(A, -1, -2)
    X = np.linalg.solve(L, np.concatenate([At, rhs[..., None]], axis=-1))  # L^-1 [A^T, rhs]
    Y, z = X[..., :k], X[..., k]
    Lt = np.swapaxes(L, -1, -2)
    batch = M.shape[:-2]
    if k == 0:
        ddq = np.asarray(np.linalg.solve(Lt, z[..., None])[..., 0], dtype=np.float64)
        return KKTSolution(ddq, np.zeros(batch + (0,)), np.zeros(batch, dtype=int))
    U, s, Vt = np.linalg.svd(Y, full_matrices=False)  # Y = U diag(s) Vt, s descending
    keep = s > rcond * s[..., :1]
    rank = keep.sum(axis=-1)
    if np.any(rank < k):
        _rank_problem(s, rank, k, dependent, rcond)
    s_safe = np.where(keep, s, 1.0)
    Utz = np.einsum("...nk,...n->...k", U, z)
    Vtc = np.einsum("...kj,...j->...k", Vt, c)
    w = np.where(keep, Utz / s_safe + Vtc / s_safe**2, 0.0)
    lam = np.einsum("...jk,...j->...k", Vt, w)  # V w
    ddq = np.linalg.solve(Lt, (z - np.einsum("...nk,...k->...n", Y, lam))[..., None])[..., 0]
    return KKTSolution(np.asarray(ddq, dtype=np.float64), lam, rank)


def solve_constrained(
    M: ArrayLike,
    A: ArrayLike,
    rhs: ArrayLike,
    Adot_dq: ArrayLike,
    *,
    dependent: str = "raise",
    rcond: float = 1e-10,
    full_output: bool = False,
) -> tuple[FloatArray, FloatArray] | KKTSolution:
    r"""Solve the constrained equations of motion for the accelerations and the multipliers.

    .. math::
        M\ddot q + A^T\lambda = r, \qquad A\ddot q + c = 0,

    with :math:`r = F - C\dot q - N` (``rhs``) and :math:`c = \dot A\dot q` (``Adot_dq``; a stabilised
    integrator adds its Baumgarte terms to it). This is MLS (6.5)–(6.6); see the module docstring for the
    factorisation (Cholesky of *M*, SVD of :math:`L^{-1}A^T`). Nothing here assumes :math:`q\in\mathbb R^n`:
    it only takes the matrices, so a velocity space of a Lie group (a grasped object's body twist) works too.

    Parameters
    ----------
    M : array-like, shape (..., n, n)
        Symmetric positive-definite inertia matrix.
    A : array-like, shape (..., k, n)
        Constraint matrix (k may be 0).
    rhs : array-like, shape (..., n)
        :math:`F - C\dot q - N`.
    Adot_dq : array-like, shape (..., k)
        :math:`\dot A\dot q` (plus stabilisation terms).
    dependent : {"raise", "lstsq"}
        What to do with dependent constraints: raise :class:`~handdyn.errors.RankDeficientError` (default) or
        return the minimum-norm multipliers with a :class:`RankDeficientWarning`.
    rcond : float
        Relative threshold on the singular values of :math:`L^{-1}A^T` below which a constraint counts as
        dependent.
    full_output : bool
        Also return the numerical rank of the constraints (a :class:`KKTSolution`).

    Returns
    -------
    ddq : ndarray, shape (..., n)
    lam : ndarray, shape (..., k)
    rank : ndarray of int, shape (...)
        Only with ``full_output=True``.

    Raises
    ------
    SingularConfigurationError
        If *M* is not positive definite.
    RankDeficientError
        If the constraints are dependent and ``dependent="raise"``.

    Examples
    --------
    A unit point mass on the line x = y (k = 1), pushed along x:

    >>> ddq, lam = solve_constrained(np.eye(2), [[1.0, -1.0]], [1.0, 0.0], [0.0])
    >>> ddq, lam
    (array([0.5, 0.5]), array([0.5]))
    """
    if dependent not in _DEPENDENT:
        raise InputError(f"dependent: expected one of {_DEPENDENT}, got {dependent!r}")
    if not rcond >= 0:
        raise InputError(f"rcond: expected a non-negative number, got {rcond!r}")
    fast = _one_state(M, A, rhs, Adot_dq, float(rcond))  # one state of float64 arrays: the compiled kernel
    if fast is not None:
        return KKTSolution(fast[0], fast[1], np.array(fast[1].shape[0])) if full_output else fast
    Ma = as_array(M, "M", (None, None))
    n = Ma.shape[-1]
    if Ma.shape[-2] != n:
        raise ShapeError(f"M: expected a square matrix of shape (..., n, n), got {Ma.shape}")
    Aa = as_array(A, "A", (None, n))
    k = Aa.shape[-2]
    r = as_array(rhs, "rhs", (n,))
    c = as_array(Adot_dq, "Adot_dq", (k,))
    for arr, nm in ((Ma, "M"), (Aa, "A"), (r, "rhs"), (c, "Adot_dq")):
        check_finite(arr, nm)
    check_symmetric(Ma, "M")  # positive definiteness is the factorisation's test (SingularConfigurationError)
    try:
        batch = np.broadcast_shapes(Ma.shape[:-2], Aa.shape[:-2], r.shape[:-1], c.shape[:-1])
    except ValueError as exc:
        raise ShapeError(
            f"M, A, rhs, Adot_dq: batch shapes {Ma.shape[:-2]}, {Aa.shape[:-2]}, {r.shape[:-1]}, {c.shape[:-1]} "
            "do not broadcast"
        ) from exc
    sol = _solve_core(
        np.broadcast_to(Ma, batch + (n, n)),
        np.broadcast_to(Aa, batch + (k, n)),
        np.broadcast_to(r, batch + (n,)),
        np.broadcast_to(c, batch + (k,)),
        dependent,
        float(rcond),
    )
    return sol if full_output else (sol.ddq, sol.lam)


# --------------------------------------------------------------------------------------------------------------
# The equations of motion of a ConstrainedSystem
# --------------------------------------------------------------------------------------------------------------


def constrained_dynamics(
    system: ConstrainedSystem, q: ArrayLike, dq: ArrayLike, F: ArrayLike | None = None
) -> tuple[FloatArray, FloatArray]:
    r"""The constrained accelerations and the multipliers together, MLS (6.5)–(6.6).

    Parameters
    ----------
    system : ConstrainedSystem
    q, dq : array-like, shape (..., n)
    F : array-like, shape (..., n), optional
        Applied generalised forces (default zero).

    Returns
    -------
    ddq : ndarray, shape (..., n)
    lam : ndarray, shape (..., k)
    """
    _check_system(system)
    raw = None
    Ff = _fast_forces(system, q, dq, F)
    if Ff is not None:  # one state of float64 arrays: the callables once, then one compiled call
        raw = _raw_terms(system, q, dq)
        out = _fast_dynamics(system, raw, dq, Ff)  # type: ignore[arg-type]
        if out is not None:
            n = q.shape[0]  # type: ignore[union-attr]
            return out[:n], out[n:]
    qa, dqa = _states(system, q, dq)
    t = _terms(system, qa, dqa, raw)
    Fa = _forces_arg(F, qa.shape[:-1], qa.shape[-1])
    batch = Fa.shape[:-1]
    rhs = Fa - np.einsum("...ij,...j->...i", t.C, dqa) - t.N
    c = np.einsum("...ij,...j->...i", t.Adot, dqa)
    if batch != qa.shape[:-1]:  # F has more batch axes than the states
        M, A, c = (np.broadcast_to(x, batch + x.shape[-2:]) for x in (t.M, t.A, c[..., None]))
        c = c[..., 0]
    else:
        M, A = t.M, t.A
    sol = _solve_core(M, A, rhs, c, system.dependent, system.rcond)
    return sol.ddq, sol.lam


def multipliers(system: ConstrainedSystem, q: ArrayLike, dq: ArrayLike, F: ArrayLike | None = None) -> FloatArray:
    r"""The Lagrange multipliers of MLS (6.6),

    .. math:: \lambda = (A M^{-1}A^T)^{-1}\big(A M^{-1}(F - C\dot q - N) + \dot A\dot q\big).

    Same sign as SymPy's ``LagrangesMethod.solve_multipliers()`` (see the module docstring).

    Parameters
    ----------
    system : ConstrainedSystem
    q, dq : array-like, shape (..., n)
    F : array-like, shape (..., n), optional

    Returns
    -------
    ndarray, shape (..., k)
    """
    return constrained_dynamics(system, q, dq, F)[1]


def constrained_accelerations(
    system: ConstrainedSystem, q: ArrayLike, dq: ArrayLike, F: ArrayLike | None = None
) -> FloatArray:
    r""":math:`\ddot q = M^{-1}(F - C\dot q - N - A^T\lambda)` with λ of MLS (6.6).

    Parameters
    ----------
    system : ConstrainedSystem
    q, dq : array-like, shape (..., n)
    F : array-like, shape (..., n), optional

    Returns
    -------
    ndarray, shape (..., n)
    """
    return constrained_dynamics(system, q, dq, F)[0]


def constraint_forces(system: ConstrainedSystem, q: ArrayLike, dq: ArrayLike, F: ArrayLike | None = None) -> FloatArray:
    r"""The generalised constraint force :math:`\Gamma = A^T\lambda` of MLS (6.3)/(6.5).

    It appears on the left-hand side of the equations of motion, so the force the constraint exerts on the
    system is :math:`-A^T\lambda`. It does no work on motions that satisfy the constraints (d'Alembert):
    :math:`\dot q^T A^T\lambda = 0` when :math:`A\dot q = 0`.

    Returns
    -------
    ndarray, shape (..., n)
    """
    _check_system(system)
    qa, dqa = _states(system, q, dq)
    _, lam = constrained_dynamics(system, qa, dqa, F)
    batch = qa.shape[:-1]
    A = _per_state(system.constraint, [qa], batch, system.vectorized)
    A = _out(A, "constraint(q)", (system.k, qa.shape[-1]), batch)
    return np.einsum("...ki,...k->...i", A, lam)

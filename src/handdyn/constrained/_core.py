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
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array, check_finite
from ..errors import ConstraintViolationError, InputError, RankDeficientError, ShapeError, SingularConfigurationError

__all__ = [
    "ConstrainedSystem",
    "ConstrainedTerms",
    "KKTSolution",
    "RankDeficientWarning",
    "ReducedSystem",
    "constrained_accelerations",
    "constrained_dynamics",
    "constrained_terms",
    "constraint_forces",
    "constraint_residuals",
    "mechanical_energy",
    "multipliers",
    "project",
    "reduce_system",
    "reduced_accelerations",
    "solve_constrained",
]

_DEPENDENT = ("raise", "lstsq")


class RankDeficientWarning(UserWarning):
    """Dependent constraints were solved in the least-squares sense (``dependent="lstsq"``)."""


class KKTSolution(NamedTuple):
    """Accelerations, multipliers and the numerical rank of the constraints (``full_output=True``)."""

    ddq: FloatArray
    lam: FloatArray
    rank: np.ndarray


class ConstrainedTerms(NamedTuple):
    """The terms of MLS (6.5) at a state: M, C, N, A and Ȧ."""

    M: FloatArray  # (..., n, n)
    C: FloatArray  # (..., n, n)
    N: FloatArray  # (..., n)
    A: FloatArray  # (..., k, n)
    Adot: FloatArray  # (..., k, n)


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
    """One state: the same algorithm with plain matrix products (a third of the NumPy calls of the batched one)."""
    Li = np.linalg.inv(_cholesky(M))  # L^-1, triangular
    k = A.shape[0]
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


def _solve_core(
    M: FloatArray, A: FloatArray, rhs: FloatArray, c: FloatArray, dependent: str, rcond: float
) -> KKTSolution:
    """solve_constrained without argument checks; all arrays already broadcast to one batch shape."""
    if M.ndim == 2:
        return _solve_one(M, A, rhs, c, dependent, rcond)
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
# The model
# --------------------------------------------------------------------------------------------------------------

Fn = Callable[..., Any]


@dataclass(frozen=True)
class ConstrainedSystem:
    r"""A mechanical system :math:`M\ddot q + C\dot q + N + A^T\lambda = F`, :math:`A\dot q = 0` (MLS (6.5)).

    Parameters
    ----------
    mass : callable ``mass(q) -> (..., n, n)``
        The inertia matrix M(q).
    coriolis : callable ``coriolis(q, dq) -> (..., n, n)``
        The Coriolis matrix C(q, q̇) (any factorisation of the velocity terms works for the accelerations; the
        Christoffel one makes :math:`\dot M - 2C` skew).
    forces : callable ``forces(q, dq) -> (..., n)``
        N(q, q̇): gravity, damping and other forces on the left-hand side.
    constraint : callable ``constraint(q) -> (..., k, n)``
        A(q). Its rows may be scaled arbitrarily; λ scales inversely.
    constraint_dot : callable ``constraint_dot(q, dq) -> (..., k, n)``
        :math:`\dot A = \sum_i \partial A/\partial q_i\,\dot q_i`.
    n, k : int, optional
        Dimensions, checked against the callables' outputs when given.
    holonomic : callable ``holonomic(q) -> (..., k_h)``, optional
        h(q) for the holonomic part of the constraints, with :math:`\partial h/\partial q` equal to the rows
        ``holonomic_rows`` of A. Used for the residual ‖h(q)‖, for projection onto h = 0 and for the position
        term of Baumgarte stabilisation.
    holonomic_rows : sequence of int, optional
        Which rows of A are :math:`\partial h/\partial q` (default: all, which requires k_h = k).
    energy : callable ``energy(q, dq) -> (...)``, optional
        The total energy (kinetic plus potential, or the Jacobi integral), recorded by :func:`handdyn.simulate`.
    vectorized : bool
        Whether the callables accept leading batch axes. If False, batches are evaluated state by state.
    dependent : {"raise", "lstsq"}
        Treatment of dependent constraints, see :func:`solve_constrained`.
    rcond : float
        Rank threshold, see :func:`solve_constrained`.
    coordinates : sequence of str, optional
        Names of the coordinates, for messages and plots.
    name : str
    terms : callable ``terms(q, dq) -> (M, C, N, A, Adot)``, optional
        All five at once, sharing their common work (used in place of the five callables when given; those are
        still needed for A alone, e.g. residuals and projection). Systems generated by
        :func:`handdyn.symbolic.numeric_system` and the four-bar linkage provide it.

    Examples
    --------
    A unit point mass in the plane that must move along x = y:

    >>> sys = ConstrainedSystem(
    ...     mass=lambda q: np.eye(2), coriolis=lambda q, dq: np.zeros((2, 2)),
    ...     forces=lambda q, dq: np.array([0.0, 9.81]),
    ...     constraint=lambda q: np.array([[1.0, -1.0]]), constraint_dot=lambda q, dq: np.zeros((1, 2)))
    >>> constrained_accelerations(sys, [0.0, 0.0], [0.0, 0.0])
    array([-4.905, -4.905])
    """

    mass: Fn
    coriolis: Fn
    forces: Fn
    constraint: Fn
    constraint_dot: Fn
    n: int | None = None
    k: int | None = None
    holonomic: Fn | None = None
    holonomic_rows: tuple[int, ...] | None = None
    energy: Fn | None = None
    vectorized: bool = False
    dependent: str = "raise"
    rcond: float = 1e-10
    coordinates: tuple[str, ...] | None = None
    name: str = "constrained system"
    terms: Fn | None = None

    def __post_init__(self) -> None:
        for f in ("mass", "coriolis", "forces", "constraint", "constraint_dot"):
            if not callable(getattr(self, f)):
                raise InputError(f"{f}: expected a callable, got {getattr(self, f)!r}")
        for f in ("holonomic", "energy", "terms"):
            v = getattr(self, f)
            if v is not None and not callable(v):
                raise InputError(f"{f}: expected a callable or None, got {v!r}")
        for f in ("n", "k"):
            v = getattr(self, f)
            if v is not None and (not isinstance(v, int | np.integer) or v < 0):
                raise InputError(f"{f}: expected a non-negative int or None, got {v!r}")
        if self.dependent not in _DEPENDENT:
            raise InputError(f"dependent: expected one of {_DEPENDENT}, got {self.dependent!r}")
        if self.holonomic_rows is not None:
            rows = tuple(int(i) for i in self.holonomic_rows)
            if self.holonomic is None:
                raise InputError("holonomic_rows: given without a holonomic constraint h(q)")
            if len(set(rows)) != len(rows) or any(i < 0 or (self.k is not None and i >= self.k) for i in rows):
                raise InputError(f"holonomic_rows: expected distinct row indices of A, got {self.holonomic_rows}")
            object.__setattr__(self, "holonomic_rows", rows)
        if self.coordinates is not None:
            object.__setattr__(self, "coordinates", tuple(self.coordinates))
            if self.n is not None and len(self.coordinates) != self.n:
                raise InputError(f"coordinates: expected {self.n} names, got {len(self.coordinates)}")

    def __repr__(self) -> str:
        dims = f"n={self.n}, k={self.k}" if self.n is not None else "n=?, k=?"
        return f"{type(self).__name__}({self.name!r}, {dims})"


def _out(value: Any, name: str, tail: Sequence[int | None], batch: tuple[int, ...]) -> FloatArray:
    a = as_array(value, name, tail)
    check_finite(a, name)
    full = batch + a.shape[a.ndim - len(tail) :]
    if a.shape == full:
        return a
    try:
        return np.broadcast_to(a, full)
    except ValueError as exc:
        raise ShapeError(f"{name}: expected shape {full} for states of batch shape {batch}, got {a.shape}") from exc


def _states(system: Any, q: ArrayLike, dq: ArrayLike, dq_name: str = "dq") -> tuple[FloatArray, FloatArray]:
    n = getattr(system, "n", None)
    qa = as_array(q, "q", (n,))
    n = qa.shape[-1]
    if n == 0:
        raise ShapeError("q: expected at least one coordinate, got shape " + str(qa.shape))
    dqa = as_array(dq, dq_name, (n,))
    check_finite(qa, "q")
    check_finite(dqa, dq_name)
    try:
        batch = np.broadcast_shapes(qa.shape[:-1], dqa.shape[:-1])
    except ValueError as exc:
        raise ShapeError(f"q, {dq_name}: batch shapes {qa.shape[:-1]} and {dqa.shape[:-1]} do not broadcast") from exc
    return np.broadcast_to(qa, batch + (n,)), np.broadcast_to(dqa, batch + (n,))


def _per_state(fn: Fn, args: Sequence[FloatArray], batch: tuple[int, ...], vectorized: bool) -> Any:
    if vectorized or batch == ():
        return fn(*args)
    outs = [np.asarray(fn(*(a[idx] for a in args)), dtype=float) for idx in np.ndindex(*batch)]
    if not outs:
        return np.zeros(batch)
    stacked = np.stack(outs)
    return stacked.reshape(batch + stacked.shape[1:])


def _terms(system: ConstrainedSystem, q: FloatArray, dq: FloatArray) -> ConstrainedTerms:
    batch, n = q.shape[:-1], q.shape[-1]
    v = system.vectorized
    if system.terms is not None:
        if v or batch == ():
            out = system.terms(q, dq)
        else:
            parts = [system.terms(q[idx], dq[idx]) for idx in np.ndindex(*batch)]
            out = [
                np.stack([np.asarray(p[i], dtype=float) for p in parts]).reshape(batch + np.shape(parts[0][i]))
                for i in range(5)
            ]
        try:
            M, C, N, A, Ad = out
        except (TypeError, ValueError) as exc:
            raise ShapeError("terms(q, dq): expected the five arrays (M, C, N, A, Adot)") from exc
        M = _out(M, "terms(q, dq)[0] (M)", (n, n), batch)
        C = _out(C, "terms(q, dq)[1] (C)", (n, n), batch)
        N = _out(N, "terms(q, dq)[2] (N)", (n,), batch)
        A = _out(A, "terms(q, dq)[3] (A)", (system.k, n), batch)
        Ad = _out(Ad, "terms(q, dq)[4] (Adot)", (A.shape[-2], n), batch)
        return ConstrainedTerms(M, C, N, A, Ad)
    M = _out(_per_state(system.mass, [q], batch, v), "mass(q)", (n, n), batch)
    C = _out(_per_state(system.coriolis, [q, dq], batch, v), "coriolis(q, dq)", (n, n), batch)
    N = _out(_per_state(system.forces, [q, dq], batch, v), "forces(q, dq)", (n,), batch)
    A = _out(_per_state(system.constraint, [q], batch, v), "constraint(q)", (system.k, n), batch)
    k = A.shape[-2]
    Ad = _out(_per_state(system.constraint_dot, [q, dq], batch, v), "constraint_dot(q, dq)", (k, n), batch)
    return ConstrainedTerms(M, C, N, A, Ad)


def _forces_arg(F: ArrayLike | None, batch: tuple[int, ...], n: int) -> FloatArray:
    if F is None:
        return np.zeros(batch + (n,))
    Fa = as_array(F, "F", (n,))
    check_finite(Fa, "F")
    try:
        return np.broadcast_to(Fa, np.broadcast_shapes(batch, Fa.shape[:-1]) + (n,))
    except ValueError as exc:
        raise ShapeError(f"F: expected shape {batch + (n,)} (or broadcastable), got {Fa.shape}") from exc


def constrained_terms(system: ConstrainedSystem, q: ArrayLike, dq: ArrayLike) -> ConstrainedTerms:
    """M, C, N, A and Ȧ at the states (q, q̇), with their shapes checked.

    Parameters
    ----------
    system : ConstrainedSystem
    q, dq : array-like, shape (..., n)

    Returns
    -------
    ConstrainedTerms
        ``M (..., n, n)``, ``C (..., n, n)``, ``N (..., n)``, ``A (..., k, n)``, ``Adot (..., k, n)``.
    """
    _check_system(system)
    qa, dqa = _states(system, q, dq)
    return _terms(system, qa, dqa)


def _check_system(system: Any, cls: type | None = None) -> None:
    cls = ConstrainedSystem if cls is None else cls
    if not isinstance(system, cls):
        raise InputError(f"system: expected a {cls.__name__}, got {type(system).__name__}")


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
    qa, dqa = _states(system, q, dq)
    t = _terms(system, qa, dqa)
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


def _h_rows(system: ConstrainedSystem, k: int, kh: int) -> tuple[int, ...]:
    if system.holonomic_rows is not None:
        rows = system.holonomic_rows
        if len(rows) != kh or any(i >= k for i in rows):
            raise InputError(f"holonomic_rows: {rows} does not match h(q) with {kh} components and A with {k} rows")
        return rows
    if kh != k:
        raise InputError(
            f"holonomic: h(q) has {kh} components but A has {k} rows; pass holonomic_rows to say which rows of A "
            "are dh/dq"
        )
    return tuple(range(k))


def _holonomic(system: ConstrainedSystem, q: FloatArray) -> FloatArray:
    assert system.holonomic is not None
    batch = q.shape[:-1]
    return _out(_per_state(system.holonomic, [q], batch, system.vectorized), "holonomic(q)", (None,), batch)


def constraint_residuals(
    system: ConstrainedSystem, q: ArrayLike, dq: ArrayLike
) -> tuple[FloatArray | None, FloatArray]:
    r"""The constraint residuals :math:`\|h(q)\|` (None without a holonomic h) and :math:`\|A(q)\dot q\|`.

    Returns
    -------
    position : ndarray, shape (...), or None
    velocity : ndarray, shape (...)
    """
    _check_system(system)
    qa, dqa = _states(system, q, dq)
    batch, n = qa.shape[:-1], qa.shape[-1]
    A = _out(_per_state(system.constraint, [qa], batch, system.vectorized), "constraint(q)", (system.k, n), batch)
    vel = np.linalg.norm(np.einsum("...ki,...i->...k", A, dqa), axis=-1)
    pos = None if system.holonomic is None else np.linalg.norm(_holonomic(system, qa), axis=-1)
    return pos, vel


def mechanical_energy(system: ConstrainedSystem | ReducedSystem, q: ArrayLike, dq: ArrayLike) -> FloatArray:
    """The system's energy callable at (q, q̇), shape (...).

    Raises
    ------
    InputError
        If the system has no ``energy``.
    """
    if system.energy is None:
        raise InputError(f"system: {system!r} has no energy callable (pass energy=... when building it)")
    qa, dqa = _states(system, q, dq)
    batch = qa.shape[:-1]
    return _out(_per_state(system.energy, [qa, dqa], batch, system.vectorized), "energy(q, dq)", (), batch)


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
        ind = tuple(int(i) for i in self.independent)
        if len(set(ind)) != len(ind) or any(i < 0 or i >= self.n for i in ind):
            raise InputError(f"independent: expected distinct indices in [0, {self.n}), got {self.independent}")
        object.__setattr__(self, "independent", ind)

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
    qa = as_array(q, "q", (system.n,))
    d1 = as_array(dq1, "dq1", (system.m,))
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
    ind = tuple(int(i) for i in independent)
    if len(set(ind)) != len(ind) or any(i < 0 or i >= n for i in ind):
        raise InputError(f"independent: expected distinct indices in [0, {n}), got {tuple(independent)}")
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

r"""Pfaffian constraints in SymPy (MLS §6.1): A(q) from velocity constraints, Ȧ, the multipliers of MLS (6.6) in
closed form, the Frobenius test of holonomy and h(q) for integrable constraints.
"""

from __future__ import annotations

import itertools
import random
from collections.abc import Iterable, Sequence
from typing import Any, NamedTuple

import numpy as np
import sympy as sp
from sympy.matrices.exceptions import NonInvertibleMatrixError

from ...errors import InputError, RankDeficientError, ShapeError, SingularConfigurationError
from ._expressions import _column, _coords, _expr, _matrix, _maybe, _symbols, is_zero
from ._lagrange import lagrange_equations

__all__ = [
    "ConstrainedEquations",
    "constrained_equations",
    "constraint_dot",
    "holonomic_constraint",
    "is_holonomic",
    "multipliers",
    "pfaffian",
]


# --------------------------------------------------------------------------------------------------------------
# Constraints
# --------------------------------------------------------------------------------------------------------------


def pfaffian(constraints: Any, q: Sequence[sp.Symbol], dq: Sequence[sp.Symbol]) -> sp.Matrix:
    r"""The matrix A(q) of velocity constraints given as expressions :math:`A(q)\dot q` (each = 0).

    Parameters
    ----------
    constraints : sympy expression or list of them, each linear and homogeneous in dq
    q, dq : list of n Symbols

    Returns
    -------
    sympy Matrix, k × n

    Raises
    ------
    InputError
        If a constraint is not linear in dq (then it is not a Pfaffian constraint) or has a term without dq.

    Examples
    --------
    >>> import sympy as sp
    >>> x, y, th, dx, dy, dth = sp.symbols("x y theta dx dy dtheta")
    >>> pfaffian([dy - dx * sp.tan(th)], [x, y, th], [dx, dy, dth])
    Matrix([[-tan(theta), 1, 0]])
    """
    qs, dqs = _coords(q, dq)
    if isinstance(constraints, sp.MatrixBase):
        cons = list(constraints)
    elif isinstance(constraints, sp.Basic) or not isinstance(constraints, Iterable):
        cons = [constraints]
    else:
        cons = list(constraints)
    A = sp.zeros(len(cons), len(qs))
    for r, c in enumerate(cons):
        e = _expr(c, f"constraints[{r}]")
        for j, v in enumerate(dqs):
            a = sp.diff(e, v)
            if a.free_symbols & set(dqs):
                raise InputError(
                    f"constraints[{r}]: {e} is not linear in the velocities dq (d/d{v} = {a} depends on dq); "
                    "a Pfaffian constraint has the form A(q) dq = 0"
                )
            A[r, j] = a
        rest = sp.expand(e - sum((A[r, j] * dqs[j] for j in range(len(qs))), sp.Integer(0)))
        if rest != 0 and not is_zero(rest):
            hint = (
                " (to give the matrix A(q) itself, pass a nested list or a sympy Matrix with one column per coordinate)"
                if not e.free_symbols & set(dqs)
                else ""
            )
            raise InputError(
                f"constraints[{r}]: {e} has the term {rest} without velocities; a Pfaffian constraint A(q) dq = 0 "
                f"is homogeneous in dq{hint}"
            )
    if A.free_symbols & set(dqs):  # pragma: no cover - guarded above
        raise InputError("constraints: A depends on dq")
    return A


def _constraint_matrix(A: Any, q: list[sp.Symbol], dq: list[sp.Symbol], name: str = "A") -> sp.Matrix:
    """A as a k × n Matrix from a Matrix/nested list (in q), or from constraint expressions (linear in dq)."""
    n = len(q)
    if A is None:
        return sp.zeros(0, n)
    dqs = set(dq)
    if isinstance(A, sp.MatrixBase):
        if A.shape[1] == n and not (n == 1 and A.free_symbols & dqs):
            nested = True
        elif 1 in A.shape:
            nested = False  # a row or column of constraint expressions
        else:
            raise ShapeError(f"{name}: expected a matrix with n = {n} columns, got shape {A.shape}")
    elif isinstance(A, sp.Basic):
        nested = False
    else:
        try:
            rows = list(A)
        except TypeError:
            rows = [A]
        nested = bool(rows) and all(isinstance(r, list | tuple) for r in rows)
    if nested:
        Am = _matrix(A, name)
        if Am.shape[1] != n:
            raise ShapeError(f"{name}: expected a matrix with n = {n} columns, got shape {Am.shape}")
        if Am.free_symbols & dqs:
            raise InputError(
                f"{name}: the constraint matrix A(q) must not depend on the velocities dq; "
                "give constraint expressions A(q) dq instead"
            )
        return Am
    try:
        return pfaffian(A, q, dq)
    except (InputError, ShapeError) as exc:  # the expressions were given as A: say so in the message
        if name == "constraints":
            raise
        raise type(exc)(f"{name}: {exc}") from None


def constraint_dot(A: Any, q: Sequence[sp.Symbol], dq: Sequence[sp.Symbol]) -> sp.Matrix:
    r""":math:`\dot A = \sum_l \partial A/\partial q_l\,\dot q_l`, k × n."""
    qs, dqs = _coords(q, dq)
    Am = _constraint_matrix(A, qs, dqs)
    out = sp.zeros(*Am.shape)
    for i in range(Am.shape[0]):
        for j in range(Am.shape[1]):
            out[i, j] = sp.Add(*[sp.diff(Am[i, j], v) * w for v, w in zip(qs, dqs)])
    return out


class ConstrainedEquations(NamedTuple):
    """The constrained equations of motion in closed form (:func:`constrained_equations`)."""

    M: sp.Matrix
    C: sp.Matrix
    N: sp.Matrix
    A: sp.Matrix
    Adot: sp.Matrix
    lam: sp.Matrix  # k × 1, MLS (6.6)
    ddq: sp.Matrix  # n × 1, M^-1 (F - C dq - N - A^T lam)


def _forces(F: Any, n: int) -> sp.Matrix:
    return sp.zeros(n, 1) if F is None else _column(F, "F", n)


def constrained_equations(
    L: Any,
    q: Sequence[sp.Symbol],
    dq: Sequence[sp.Symbol],
    A: Any,
    F: Any = None,
    *,
    simplify: bool = False,
) -> ConstrainedEquations:
    r"""The constrained equations of motion: M, C, N, A, Ȧ, λ (MLS (6.6)) and :math:`\ddot q`.

    .. math::
        \lambda = (AM^{-1}A^T)^{-1}\big(AM^{-1}(F - C\dot q - N) + \dot A\dot q\big),\qquad
        \ddot q = M^{-1}(F - C\dot q - N - A^T\lambda).

    Parameters
    ----------
    L : sympy expression
    q, dq : list of n Symbols
    A : sympy Matrix k × n in q, or constraint expressions linear in dq
    F : sympy column n × 1, optional
        Applied generalised forces (symbols for inputs are fine).
    simplify : bool
        Run ``sympy.simplify`` on λ and q̈ (slow on large systems).

    Returns
    -------
    ConstrainedEquations
    """
    qs, dqs = _coords(q, dq)
    M, C, N = lagrange_equations(L, qs, dqs)
    Am = _constraint_matrix(A, qs, dqs)
    Ad = constraint_dot(Am, qs, dqs)
    n, dqv = len(qs), sp.Matrix(dqs)
    r = _forces(F, n) - C * dqv - N
    try:
        Minv_r = M.LUsolve(r)
    except NonInvertibleMatrixError:
        raise SingularConfigurationError("L: its mass matrix M = ∂²L/∂q̇² is singular") from None
    if Am.shape[0] == 0:
        lam, ddq = sp.zeros(0, 1), Minv_r
    else:
        if len(_numeric_rows(Am, qs)) < Am.shape[0]:
            raise RankDeficientError(_DEPENDENT.format(k=Am.shape[0]))
        Minv_At = M.LUsolve(Am.T)
        S = Am * Minv_At
        try:
            lam = S.LUsolve(Am * Minv_r + Ad * dqv)
        except NonInvertibleMatrixError:
            raise RankDeficientError(_DEPENDENT.format(k=Am.shape[0])) from None
        ddq = Minv_r - Minv_At * lam
    if simplify:
        lam = lam.applyfunc(sp.simplify)
        ddq = ddq.applyfunc(sp.simplify)
    return ConstrainedEquations(M, C, N, Am, Ad, lam, ddq)


_DEPENDENT = ("A: its {k} constraint row(s) are dependent or zero at a generic point (A M^-1 A^T is singular), so "
              "the multipliers are not unique; drop the dependent rows")


def multipliers(
    L: Any,
    q: Sequence[sp.Symbol],
    dq: Sequence[sp.Symbol],
    A: Any,
    F: Any = None,
    *,
    simplify: bool | None = None,
) -> sp.Matrix:
    r"""The Lagrange multipliers in closed form, MLS (6.6), a k × 1 Matrix.

    Same convention as :func:`handdyn.multipliers` and as SymPy's ``LagrangesMethod.solve_multipliers``:
    M q̈ + C q̇ + N + Aᵀλ = F. ``simplify``: True runs ``sympy.simplify`` on every entry, None (default) only on
    entries of at most 40 operations (it is superlinear), False never.

    Examples
    --------
    The pendulum in Cartesian coordinates (MLS Example 6.1), A = [x, y]:

    >>> import sympy as sp
    >>> x, y, dx, dy, m, g = sp.symbols("x y dx dy m g")
    >>> L = m * (dx**2 + dy**2) / 2 - m * g * y
    >>> multipliers(L, [x, y], [dx, dy], sp.Matrix([[x, y]]))
    Matrix([[m*(dx**2 + dy**2 - g*y)/(x**2 + y**2)]])
    """
    lam = constrained_equations(L, q, dq, A, F).lam
    return lam.applyfunc(_maybe(lambda e: sp.factor_terms(sp.simplify(e)), simplify))


# --------------------------------------------------------------------------------------------------------------
# Holonomy (Frobenius)
# --------------------------------------------------------------------------------------------------------------


def _numeric_rows(A: sp.Matrix, q: list[sp.Symbol]) -> list[int]:
    """Indices of a maximal set of independent rows of A at a generic point."""
    rng = random.Random(7)
    fs = sorted(A.free_symbols, key=str)
    best: list[int] = []
    for _ in range(3):
        vals = {s: rng.uniform(0.2, 1.3) for s in fs}
        try:
            An = np.array(A.xreplace(vals).evalf(), dtype=float)
        except (TypeError, ValueError):
            continue
        rows: list[int] = []
        for i in range(An.shape[0]):
            if np.linalg.matrix_rank(An[rows + [i]], tol=1e-9 * max(1.0, np.abs(An).max())) == len(rows) + 1:
                rows.append(i)
        if len(rows) > len(best):
            best = rows
    return best


def _perm_sign(seq: Sequence[int]) -> int:
    s = 1
    a = list(seq)
    for i in range(len(a)):
        for j in range(i + 1, len(a)):
            if a[i] > a[j]:
                s = -s
    return s


def is_holonomic(A: Any, q: Sequence[sp.Symbol]) -> bool:
    r"""Frobenius test: is the distribution annihilated by A(q) involutive, i.e. is :math:`A\dot q = 0` integrable?

    Uses the dual form of Frobenius' theorem: with the constraint one-forms :math:`\omega_i = \sum_j A_{ij}dq_j`
    (independent rows), the distribution :math:`\ker A` is involutive iff

    .. math:: d\omega_i\wedge\omega_1\wedge\cdots\wedge\omega_k = 0,\qquad i = 1, \dots, k,

    equivalently :math:`A[g_a, g_b] = 0` for the vector fields :math:`g_a` spanning :math:`\ker A`. The
    (k+2)-form components are sums of :math:`(\partial_aA_{ib} - \partial_bA_{ia})` times k × k minors of A: no
    null-space basis, no division. Dependent rows are dropped first (rank at a generic point); the result is the
    generic verdict (the rank of A is assumed constant).

    Parameters
    ----------
    A : sympy Matrix, k × n, in q
    q : list of n Symbols

    Returns
    -------
    bool

    Examples
    --------
    >>> import sympy as sp
    >>> x, y, th = sp.symbols("x y theta")
    >>> is_holonomic(sp.Matrix([[x, y]]), [x, y])  # the pendulum
    True
    >>> is_holonomic(sp.Matrix([[-sp.sin(th), sp.cos(th), 0]]), [x, y, th])  # the knife edge
    False
    """
    qs = _symbols(q, "q")
    Am = _matrix(A, "A")
    n = len(qs)
    if Am.shape[1] != n:
        raise ShapeError(f"A: expected a matrix with n = {n} columns (one per coordinate of q), got shape "
                         f"{Am.shape}")
    if Am.shape[0] == 0:
        return True
    rows = _numeric_rows(Am, qs)
    if not rows:
        return True  # A = 0: no constraint
    Am = Am[rows, :]
    k = Am.shape[0]
    if k + 2 > n:
        return True  # forms of degree > n vanish: a distribution of dimension <= 1 is always involutive
    minors: dict[tuple[int, ...], sp.Expr] = {}

    def minor(cols: tuple[int, ...]) -> sp.Expr:
        if cols not in minors:
            minors[cols] = Am[:, list(cols)].det()
        return minors[cols]

    for i in range(k):
        dw = {(a, b): sp.diff(Am[i, b], qs[a]) - sp.diff(Am[i, a], qs[b]) for a in range(n) for b in range(a + 1, n)}
        for S in itertools.combinations(range(n), k + 2):
            terms = []
            for a, b in itertools.combinations(S, 2):
                if dw[(a, b)] == 0:
                    continue
                rest = tuple(c for c in S if c not in (a, b))
                terms.append(_perm_sign((a, b, *rest)) * dw[(a, b)] * minor(rest))
            if terms and not is_zero(sp.Add(*terms)):
                return False
    return True


def _potential(w: Sequence[sp.Expr], q: list[sp.Symbol]) -> sp.Expr | None:
    """h with dh/dq = w if the one-form w is exact (closed on a star domain), else None."""
    n = len(q)
    for j in range(n):
        for l in range(j + 1, n):
            if not is_zero(sp.diff(w[j], q[l]) - sp.diff(w[l], q[j])):
                return None
    h: sp.Expr = sp.Integer(0)
    for j in range(n):
        integrand = sp.simplify(w[j] - sp.diff(h, q[j]))
        if integrand == 0:
            continue
        if integrand.free_symbols & set(q[:j]):
            if not is_zero(sp.Add(*[sp.diff(integrand, v) for v in q[:j]])):
                return None
        part = sp.integrate(integrand, q[j])
        if part.has(sp.Integral):
            return None
        h = h + part
    if not all(is_zero(sp.diff(h, q[j]) - w[j]) for j in range(n)):
        return None
    return sp.expand(h)


def holonomic_constraint(A: Any, q: Sequence[sp.Symbol]) -> sp.Matrix | None:
    r"""h(q) with :math:`\partial h/\partial q` spanning the rows of A, for an integrable constraint, if found.

    Each (independent) row :math:`a_i` of A is tried as it is, multiplied by the least common multiple of its
    denominators, and divided by each of its nonzero entries (integrating factors); the first exact one-form
    is integrated along the coordinates. h is determined up to a constant: the constraint manifold through
    :math:`q_0` is :math:`h(q) = h(q_0)`.

    Parameters
    ----------
    A : sympy Matrix, k × n, in q
    q : list of n Symbols

    Returns
    -------
    sympy Matrix (k' × 1, k' the rank of A), or None
        None if the constraint is not integrable (:func:`is_holonomic` is False) or no h was found this way.

    Examples
    --------
    >>> import sympy as sp
    >>> x, y = sp.symbols("x y")
    >>> holonomic_constraint(sp.Matrix([[x, y]]), [x, y])
    Matrix([[x**2/2 + y**2/2]])
    """
    qs = _symbols(q, "q")
    Am = _matrix(A, "A")
    if Am.shape[1] != len(qs):
        raise ShapeError(f"A: expected a matrix with n = {len(qs)} columns (one per coordinate of q), "
                         f"got shape {Am.shape}")
    if not is_holonomic(Am, qs):
        return None
    rows = _numeric_rows(Am, qs)
    hs: list[sp.Expr] = []
    for i in rows:
        row = list(Am[i, :])
        denominators = [sp.fraction(sp.together(e))[1] for e in row]
        lcm = sp.lcm_list(denominators) if any(d != 1 for d in denominators) else sp.Integer(1)
        candidates = [row] + ([[sp.cancel(e * lcm) for e in row]] if lcm != 1 else [])
        candidates += [[sp.cancel(e / p) for e in row] for p in row if p != 0 and not p.is_number]
        candidates += [[e / p for e in row] for p in row if p.is_number and p != 0 and p != 1]
        for cand in candidates:
            h = _potential(cand, qs)
            if h is not None:
                hs.append(h)
                break
        else:
            return None
    return sp.Matrix(hs)

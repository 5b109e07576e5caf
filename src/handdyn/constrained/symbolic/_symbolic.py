r"""Exact constrained Lagrangian mechanics with SymPy (MLS §6.1), and fast NumPy code generated from it.

Import it as ``from handdyn import symbolic as hs`` (``import handdyn`` does not import SymPy). Inputs are plain
SymPy symbols: the coordinates ``q`` and velocities ``dq`` (lists of :class:`sympy.Symbol`) and a Lagrangian
``L`` (an expression in q, dq and parameters). For :math:`L = \tfrac12\dot q^TM(q)\dot q + b(q)^T\dot q - V(q)`,

.. math::
    \frac{d}{dt}\frac{\partial L}{\partial\dot q} - \frac{\partial L}{\partial q}
    = M\ddot q + C\dot q + N,\qquad
    C_{ij} = \tfrac12\sum_k\Big(\frac{\partial M_{ij}}{\partial q_k} + \frac{\partial M_{ik}}{\partial q_j}
    - \frac{\partial M_{kj}}{\partial q_i}\Big)\dot q_k,\qquad
    N = \Big(\frac{\partial b}{\partial q} - \frac{\partial b}{\partial q}^T\Big)\dot q + \frac{\partial V}{\partial q}

(MLS (4.22) for C; the gyroscopic part of N is zero for the book's systems). With Pfaffian constraints
:math:`A(q)\dot q = 0` the multipliers are MLS (6.6), the same convention as :mod:`handdyn.constrained`
(M q̈ + C q̇ + N + Aᵀλ = F). Also here: the Lagrange–d'Alembert equations for a partition q = (q1, q2)
(:func:`lagrange_dalembert`), the spurious terms of substituting a constraint into L (:func:`spurious_terms`),
the Frobenius test (:func:`is_holonomic`) and h(q) for integrable constraints (:func:`holonomic_constraint`).

Code generation (:func:`generate`): common subexpressions are eliminated once (``sympy.cse``) and printed twice,
as straight-line Python on floats (``math``) for a single state, and as NumPy code for batches of states.
:func:`numeric_system` turns a Lagrangian and constraints into a :class:`handdyn.ConstrainedSystem`.

For speed on kinematic chains, :func:`rigid_body_equations` builds M directly as
:math:`\sum_i m_iJ_{p_i}^TJ_{p_i} + J_{\omega_i}^T\mathcal I_iJ_{\omega_i}` from the Jacobians of the bodies'
positions, with products of sines and cosines turned into sums (so that
:math:`\sin a\sin b + \cos a\cos b` becomes :math:`\cos(a-b)` without calling ``simplify``), rather than
differentiating an expanded Lagrangian twice.
"""

from __future__ import annotations

import itertools
import math
import random
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
import sympy as sp
from sympy.printing.numpy import NumPyPrinter
from sympy.printing.pycode import PythonCodePrinter

from ...errors import InputError, RankDeficientError, ShapeError
from .._core import ConstrainedSystem, ReducedSystem

__all__ = [
    "Body",
    "ChainEquations",
    "ConstrainedEquations",
    "LagrangianModel",
    "Reduction",
    "christoffel_coriolis",
    "combine_trig",
    "constrained_equations",
    "constraint_dot",
    "energy_function",
    "generate",
    "holonomic_constraint",
    "is_holonomic",
    "is_zero",
    "lagrange_dalembert",
    "lagrange_equations",
    "multipliers",
    "numeric_system",
    "pfaffian",
    "planar_chain_equations",
    "rigid_body_equations",
    "spurious_terms",
    "system_from_terms",
]


# --------------------------------------------------------------------------------------------------------------
# Input checks and small helpers
# --------------------------------------------------------------------------------------------------------------


def _symbols(x: Any, name: str) -> list[sp.Symbol]:
    if isinstance(x, sp.Symbol):
        x = [x]
    if isinstance(x, sp.MatrixBase):
        x = list(x)
    try:
        out = list(x)
    except TypeError as exc:
        raise InputError(f"{name}: expected a list of sympy Symbols, got {x!r}") from exc
    for s in out:
        if not isinstance(s, sp.Symbol):
            raise InputError(f"{name}: expected a list of sympy Symbols, got the element {s!r} ({type(s).__name__})")
    if len(set(out)) != len(out):
        raise InputError(f"{name}: the symbols must be distinct, got {out}")
    return out


def _coords(q: Any, dq: Any) -> tuple[list[sp.Symbol], list[sp.Symbol]]:
    qs, dqs = _symbols(q, "q"), _symbols(dq, "dq")
    if len(qs) != len(dqs):
        raise ShapeError(f"q, dq: expected as many velocities as coordinates, got {len(qs)} and {len(dqs)}")
    if not qs:
        raise ShapeError("q: expected at least one coordinate")
    if set(qs) & set(dqs):
        raise InputError(f"q, dq: a symbol appears in both: {sorted(set(qs) & set(dqs), key=str)}")
    return qs, dqs


def _expr(x: Any, name: str) -> sp.Expr:
    try:
        e = sp.sympify(x)
    except (sp.SympifyError, TypeError) as exc:
        raise InputError(f"{name}: expected a sympy expression, got {x!r}") from exc
    if not isinstance(e, sp.Expr):
        raise InputError(f"{name}: expected a scalar sympy expression, got {type(e).__name__}")
    return e


def _column(x: Any, name: str, n: int | None = None) -> sp.Matrix:
    m = sp.Matrix(x)
    if m.shape[1] != 1 and m.shape[0] == 1:
        m = m.T
    if m.shape[1] != 1 or (n is not None and m.shape[0] != n):
        want = f"({n}, 1)" if n is not None else "(k, 1)"
        raise ShapeError(f"{name}: expected a column of shape {want}, got {m.shape}")
    return m


_SIMPLIFY_LIMIT = 40  # operations: larger expressions are left alone by simplify=None (trigsimp is very slow)


def _maybe(fn: Callable[[sp.Expr], sp.Expr], simplify: bool | None) -> Callable[[sp.Expr], sp.Expr]:
    """fn for simplify=True, fn on small expressions only for None, identity for False."""
    if simplify is False:
        return lambda e: e
    if simplify is True:
        return fn
    return lambda e: fn(e) if sp.count_ops(e) <= _SIMPLIFY_LIMIT else e


def _zero_dq(dq: Sequence[sp.Symbol]) -> dict[sp.Symbol, sp.Expr]:
    return dict.fromkeys(dq, sp.Integer(0))


def is_zero(expr: Any, *, probes: int = 3, digits: int = 30, seed: int = 20261213) -> bool:
    """Whether an expression vanishes identically.

    Exact expansion first; if that does not give 0, the expression is evaluated at ``probes`` random rational
    points (all free symbols in (0.2, 1.3)) with ``digits`` significant digits: nonzero at any point means
    nonzero; zero at all of them is taken as zero (an analytic function that is not identically zero vanishes
    at a random point with probability zero). ``simplify`` is never called.
    """
    e = sp.sympify(expr)
    if e == 0:
        return True
    if isinstance(e, sp.MatrixBase):
        return all(is_zero(v, probes=probes, digits=digits, seed=seed) for v in e)
    if not e.free_symbols:
        v = complex(e.evalf(digits))
        return abs(v) < 10.0 ** (-digits + 10)
    if sp.expand(e) == 0:
        return True
    rng = random.Random(seed)
    fs = sorted(e.free_symbols, key=str)
    good = 0
    for _ in range(10 * probes):
        vals = {s: sp.Rational(rng.randint(200, 1300), 1000) for s in fs}
        v = e.xreplace(vals).evalf(digits)
        try:
            z = complex(v)
        except TypeError:
            continue
        if not (math.isfinite(z.real) and math.isfinite(z.imag)):
            continue
        if abs(z) > 10.0 ** (-digits + 10):
            return False
        good += 1
        if good >= probes:
            return True
    raise InputError(f"is_zero: could not evaluate {e} at random points (singular or undefined there)")


# --------------------------------------------------------------------------------------------------------------
# Products of sines and cosines into sums
# --------------------------------------------------------------------------------------------------------------

_HALF = sp.Rational(1, 2)


def _mul_trig(f: sp.Expr, g: sp.Expr) -> list[tuple[sp.Expr, sp.Expr]]:
    a, b = f.args[0], g.args[0]
    if isinstance(f, sp.sin) and isinstance(g, sp.sin):
        return [(_HALF, sp.cos(a - b)), (-_HALF, sp.cos(a + b))]
    if isinstance(f, sp.cos) and isinstance(g, sp.cos):
        return [(_HALF, sp.cos(a - b)), (_HALF, sp.cos(a + b))]
    if isinstance(f, sp.sin):  # sin a cos b
        return [(_HALF, sp.sin(a + b)), (_HALF, sp.sin(a - b))]
    return [(_HALF, sp.sin(a + b)), (-_HALF, sp.sin(a - b))]  # cos a sin b


def _p2s_term(t: sp.Expr) -> sp.Expr:
    c, facs = t.as_coeff_mul()
    trig: list[sp.Expr] = []
    rest: list[sp.Expr] = [c]
    for f in facs:
        b, e = f.as_base_exp()
        if isinstance(b, sp.sin | sp.cos) and e.is_Integer and e > 0:
            trig += [b] * int(e)
        else:
            rest.append(f)
    if len(trig) < 2:
        return t
    acc: list[tuple[sp.Expr, sp.Expr]] = [(sp.Integer(1), trig[0])]
    for f in trig[1:]:
        new: list[tuple[sp.Expr, sp.Expr]] = []
        for cf, tr in acc:
            if isinstance(tr, sp.sin | sp.cos):
                new += [(cf * c2, t2) for c2, t2 in _mul_trig(tr, f)]
            else:  # the product collapsed to a constant (cos 0)
                new.append((cf * tr, f))
        acc = new
    r = sp.Mul(*rest)
    return sp.Add(*[r * cf * tr for cf, tr in acc])


def combine_trig(expr: Any) -> sp.Expr:
    r"""Expand, then turn every product of sines and cosines into a sum (product-to-sum formulas).

    Cheap and exact: :math:`l_1l_2(\sin q_1\sin(q_1+q_2) + \cos q_1\cos(q_1+q_2))` becomes
    :math:`l_1l_2\cos q_2`, which is what makes inertia matrices of chains compact.

    >>> import sympy as sp
    >>> a, b = sp.symbols("a b")
    >>> combine_trig(sp.sin(a) * sp.sin(a + b) + sp.cos(a) * sp.cos(a + b))
    cos(b)
    """
    e = sp.expand(sp.sympify(expr))
    return sp.Add(*[_p2s_term(t) for t in sp.Add.make_args(e)])


# --------------------------------------------------------------------------------------------------------------
# Lagrange's equations
# --------------------------------------------------------------------------------------------------------------


def _diff(e: sp.Expr, v: sp.Symbol) -> sp.Expr:
    """d e / d v term by term, with a fast path for ``coefficient * sin(a)`` / ``cos(a)`` terms (chains' M)."""
    out: list[sp.Expr] = []
    for t in sp.Add.make_args(e):
        if not t.has(v):
            continue
        c, fs = t.as_coeff_mul()
        trig = [f for f in fs if isinstance(f, sp.sin | sp.cos)]
        if len(trig) == 1 and not any(f.has(v) for f in fs if f is not trig[0]):
            f = trig[0]
            a = f.args[0]
            rest = sp.Mul(c, *[x for x in fs if x is not f]) * sp.diff(a, v)
            out.append(-rest * sp.sin(a) if isinstance(f, sp.cos) else rest * sp.cos(a))
        else:
            out.append(sp.diff(t, v))
    return sp.Add(*out)


def christoffel_coriolis(M: Any, q: Sequence[sp.Symbol], dq: Sequence[sp.Symbol]) -> sp.Matrix:
    r"""The Coriolis matrix of MLS (4.22) from the Christoffel symbols of M(q).

    .. math:: C_{ij} = \tfrac12\sum_k\Big(\frac{\partial M_{ij}}{\partial q_k}
              + \frac{\partial M_{ik}}{\partial q_j} - \frac{\partial M_{kj}}{\partial q_i}\Big)\dot q_k

    Parameters
    ----------
    M : sympy Matrix, n × n, symmetric, in q
    q, dq : list of n Symbols

    Returns
    -------
    sympy Matrix, n × n
    """
    qs, dqs = _coords(q, dq)
    n = len(qs)
    Mm = sp.Matrix(M)
    if Mm.shape != (n, n):
        raise ShapeError(f"M: expected shape ({n}, {n}), got {Mm.shape}")
    D: dict[tuple[int, int, int], sp.Expr] = {}

    def d(i: int, j: int, k: int) -> sp.Expr:
        key = (min(i, j), max(i, j), k)
        if key not in D:
            D[key] = _diff(Mm[key[0], key[1]], qs[k])
        return D[key]

    C = sp.zeros(n, n)
    for i in range(n):
        for j in range(n):
            terms = []
            for k in range(n):
                g = d(i, j, k) + d(i, k, j) - d(k, j, i)
                if g != 0:
                    terms.append(_HALF * g * dqs[k])
            C[i, j] = sp.Add(*terms)
    return C


def lagrange_equations(
    L: Any, q: Sequence[sp.Symbol], dq: Sequence[sp.Symbol], *, trig: bool = True
) -> tuple[sp.Matrix, sp.Matrix, sp.Matrix]:
    r"""M, C and N of :math:`\frac{d}{dt}\frac{\partial L}{\partial\dot q} - \frac{\partial L}{\partial q}
    = M\ddot q + C\dot q + N` (MLS (4.23); C from the Christoffel symbols).

    Parameters
    ----------
    L : sympy expression
        The Lagrangian, at most quadratic in dq: :math:`\tfrac12\dot q^TM\dot q + b^T\dot q - V`.
    q, dq : list of n Symbols
    trig : bool
        Combine products of sines and cosines in M (:func:`combine_trig`).

    Returns
    -------
    M : sympy Matrix, n × n
        :math:`\partial^2L/\partial\dot q^2`.
    C : sympy Matrix, n × n
    N : sympy Matrix, n × 1
        :math:`(\partial b/\partial q - \partial b/\partial q^T)\dot q + \partial V/\partial q`.

    Raises
    ------
    InputError
        If L is not at most quadratic in dq.

    Examples
    --------
    >>> import sympy as sp
    >>> th, dth, m, l, g = sp.symbols("theta dtheta m l g")
    >>> M, C, N = lagrange_equations(m * l**2 * dth**2 / 2 + m * g * l * sp.cos(th), [th], [dth])
    >>> M, C, N
    (Matrix([[l**2*m]]), Matrix([[0]]), Matrix([[g*l*m*sin(theta)]]))
    """
    qs, dqs = _coords(q, dq)
    Le = _expr(L, "L")
    n = len(qs)
    p = [sp.diff(Le, v) for v in dqs]
    M = sp.zeros(n, n)
    for i in range(n):
        for j in range(i, n):
            e = sp.diff(p[i], dqs[j])
            if e.free_symbols & set(dqs):
                raise InputError(
                    f"L: expected a Lagrangian at most quadratic in the velocities dq (1/2 dq^T M(q) dq + b(q)^T dq "
                    f"- V(q)), but d2L/d{dqs[i]}d{dqs[j]} = {e} depends on dq"
                )
            if trig:
                e = combine_trig(e)
            M[i, j] = M[j, i] = e
    z = _zero_dq(dqs)
    b = [pi.xreplace(z) for pi in p]
    V = -Le.xreplace(z)
    C = christoffel_coriolis(M, qs, dqs)
    N = sp.zeros(n, 1)
    for i in range(n):
        gyro = sp.Add(*[(sp.diff(b[i], qs[j]) - sp.diff(b[j], qs[i])) * dqs[j] for j in range(n)])
        N[i] = gyro + sp.diff(V, qs[i])
    return M, C, N


def energy_function(L: Any, q: Sequence[sp.Symbol], dq: Sequence[sp.Symbol]) -> sp.Expr:
    r"""The energy (Jacobi integral) :math:`E = \dot q^T\partial L/\partial\dot q - L`, = T + V for L = T − V.

    Conserved by the constrained motion when there are no applied forces, since :math:`\dot E = -\dot q^TA^T\lambda
    = 0` on :math:`A\dot q = 0`.
    """
    _, dqs = _coords(q, dq)
    Le = _expr(L, "L")
    return sp.Add(*[v * sp.diff(Le, v) for v in dqs]) - Le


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
        Am = sp.Matrix(A)
        if Am.shape[1] != n:
            raise ShapeError(f"{name}: expected a matrix with n = {n} columns, got shape {Am.shape}")
        if Am.free_symbols & dqs:
            raise InputError(
                f"{name}: the constraint matrix A(q) must not depend on the velocities dq; "
                "give constraint expressions A(q) dq instead"
            )
        return Am
    return pfaffian(A, q, dq)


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
    Minv_r = M.LUsolve(r)
    if Am.shape[0] == 0:
        lam, ddq = sp.zeros(0, 1), Minv_r
    else:
        Minv_At = M.LUsolve(Am.T)
        S = Am * Minv_At
        lam = S.LUsolve(Am * Minv_r + Ad * dqv)
        ddq = Minv_r - Minv_At * lam
    if simplify:
        lam = lam.applyfunc(sp.simplify)
        ddq = ddq.applyfunc(sp.simplify)
    return ConstrainedEquations(M, C, N, Am, Ad, lam, ddq)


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
# Lagrange–d'Alembert reduction and the spurious terms
# --------------------------------------------------------------------------------------------------------------


def _partition(q: list[sp.Symbol], independent: Any, k: int) -> tuple[list[int], list[int]]:
    n = len(q)
    items = [independent] if isinstance(independent, sp.Symbol | int) else list(independent)
    ind: list[int] = []
    for it in items:
        if isinstance(it, sp.Symbol):
            if it not in q:
                raise InputError(f"independent: {it} is not one of the coordinates {q}")
            ind.append(q.index(it))
        elif isinstance(it, int | np.integer) and 0 <= int(it) < n:
            ind.append(int(it))
        else:
            raise InputError(f"independent: expected coordinates (Symbols of q) or indices in [0, {n}), got {it!r}")
    if len(set(ind)) != len(ind):
        raise InputError(f"independent: repeated coordinates {items}")
    if len(ind) != n - k:
        raise InputError(f"independent: expected n - k = {n - k} independent coordinates, got {len(ind)} ({items})")
    dep = [i for i in range(n) if i not in ind]
    return ind, dep


@dataclass(frozen=True)
class Reduction:
    r"""The Lagrange–d'Alembert equations for q = (q1, q2) (MLS §6.1), from :func:`lagrange_dalembert`.

    Second-order equations in q1 and first-order equations in q2:

    .. math:: M_r(q)\ddot q_1 + b(q, \dot q_1) = F_r, \qquad \dot q_2 = B(q)\dot q_1,

    with :math:`B = -A_2^{-1}A_1`, :math:`\dot q = P\dot q_1`, :math:`M_r = P^TMP`,
    :math:`b = P^T(M\dot P\dot q_1 + C\dot q + N)` and :math:`F_r = P^TF`. Everything is a function of q and
    :math:`\dot q_1` (the velocities of q2 are eliminated).
    """

    q: list[sp.Symbol]
    dq: list[sp.Symbol]
    independent: tuple[int, ...]
    q1: list[sp.Symbol]
    q2: list[sp.Symbol]
    dq1: list[sp.Symbol]
    B: sp.Matrix  # k × (n - k)
    P: sp.Matrix  # n × (n - k)
    M_red: sp.Matrix  # (n - k) × (n - k)
    bias: sp.Matrix  # (n - k) × 1
    F_red: sp.Matrix  # (n - k) × 1
    energy: sp.Expr | None = None

    def equations(self, ddq1: Sequence[sp.Symbol] | None = None) -> sp.Matrix:
        """:math:`M_r\\ddot q_1 + b - F_r` (= 0), with symbols ``ddq1`` (default ``dd<name>``) for the accelerations."""
        dd = [sp.Symbol(f"dd{s}") for s in self.q1] if ddq1 is None else _symbols(ddq1, "ddq1")
        return self.M_red * sp.Matrix(dd) + self.bias - self.F_red

    def accelerations(self, *, simplify: bool = False) -> sp.Matrix:
        """:math:`\\ddot q_1 = M_r^{-1}(F_r - b)`."""
        out = self.M_red.LUsolve(self.F_red - self.bias)
        return out.applyfunc(sp.simplify) if simplify else out

    def numeric(
        self, params: Mapping[Any, float] | None = None, *, backend: str = "python", name: str = "reduced system"
    ) -> ReducedSystem:
        """A :class:`handdyn.ReducedSystem` with generated code; applied forces are passed at run time (Pᵀ F)."""
        qs = self.q
        fn_m = generate(self.M_red, [qs], params=params, backend=backend, vector=False)
        fn_b = generate(self.bias, [qs, self.dq1], params=params, backend=backend)
        fn_p = generate(self.P, [qs], params=params, backend=backend, vector=False)
        fn_e = None if self.energy is None else generate(self.energy, [qs, self.dq], params=params, backend=backend)
        return ReducedSystem(
            mass=fn_m,
            bias=fn_b,
            velocity_map=fn_p,
            independent=self.independent,
            n=len(qs),
            energy=fn_e,
            vectorized=True,
            name=name,
        )


def lagrange_dalembert(
    L: Any,
    q: Sequence[sp.Symbol],
    dq: Sequence[sp.Symbol],
    A: Any,
    independent: Any,
    F: Any = None,
    *,
    simplify: bool | None = None,
) -> Reduction:
    r"""The Lagrange–d'Alembert equations for a partition q = (q1, q2) with :math:`A_2` invertible.

    From :math:`(\frac{d}{dt}\frac{\partial L}{\partial\dot q} - \frac{\partial L}{\partial q} - F)\cdot\delta q
    = 0` for all :math:`\delta q` with :math:`A\delta q = 0`, i.e. :math:`\delta q_2 = B\delta q_1`: the n − k
    equations :math:`E_1 + B^TE_2 = 0` (MLS's :math:`E_1 - A_1^TA_2^{-T}E_2 = 0`), with the constraint
    :math:`\dot q_2 = B\dot q_1` and its derivative substituted. See :class:`Reduction`.

    Parameters
    ----------
    L : sympy expression
    q, dq : list of n Symbols
    A : k × n Matrix in q, or constraint expressions linear in dq
    independent : list of Symbols of q (or indices)
        The n − k coordinates q1.
    F : n × 1, optional
    simplify : bool or None
        ``trigsimp``/``cancel`` B, M_r, b and F_r: always (True), only entries of at most 40 operations
        (None, the default; ``trigsimp`` is slow), or never (False).

    Raises
    ------
    RankDeficientError
        If :math:`A_2` (the columns of A for the dependent coordinates) is singular identically.
    """
    qs, dqs = _coords(q, dq)
    Am = _constraint_matrix(A, qs, dqs)
    n, k = len(qs), Am.shape[0]
    ind, dep = _partition(qs, independent, k)
    A1, A2 = Am[:, ind], Am[:, dep]
    det = A2.det() if k else sp.Integer(1)
    if is_zero(det):
        raise RankDeficientError(
            f"independent: with q1 = {[qs[i] for i in ind]}, A2 (the columns of A for {[qs[i] for i in dep]}) "
            f"is singular, det A2 = 0 identically; choose dependent coordinates whose columns of A are independent"
        )
    B = -A2.LUsolve(A1) if k else sp.zeros(0, n)
    B = B.applyfunc(_maybe(lambda e: sp.cancel(sp.trigsimp(e)), simplify))
    m = n - k
    P = sp.zeros(n, m)
    for a, i in enumerate(ind):
        P[i, a] = 1
    for r, i in enumerate(dep):
        for a in range(m):
            P[i, a] = B[r, a]
    dq1 = [dqs[i] for i in ind]
    dq_sub = P * sp.Matrix(dq1)
    sub = {dqs[i]: dq_sub[i] for i in dep}
    M, C, N = lagrange_equations(L, qs, dqs)
    Pdot = sp.zeros(n, m)
    for i in range(n):
        for a in range(m):
            Pdot[i, a] = sp.Add(*[sp.diff(P[i, a], qs[l]) * dq_sub[l] for l in range(n)])
    Mr = P.T * M * P
    b = P.T * (M * Pdot * sp.Matrix(dq1) + C.xreplace(sub) * dq_sub + N.xreplace(sub))
    Fr = P.T * _forces(F, n).xreplace(sub)
    trig = _maybe(lambda e: sp.trigsimp(sp.expand(e)), simplify)
    Mr, b, Fr = Mr.applyfunc(trig), b.applyfunc(trig), Fr.applyfunc(trig)
    return Reduction(
        q=qs,
        dq=dqs,
        independent=tuple(ind),
        q1=[qs[i] for i in ind],
        q2=[qs[i] for i in dep],
        dq1=dq1,
        B=B,
        P=P,
        M_red=Mr,
        bias=b,
        F_red=Fr,
        energy=energy_function(L, qs, dqs),
    )


def spurious_terms(L: Any, q: Sequence[sp.Symbol], dq: Sequence[sp.Symbol], A: Any, independent: Any) -> sp.Matrix:
    r"""The terms that appear when a constraint is (wrongly) substituted into the Lagrangian (MLS §6.1).

    With :math:`\dot q_2 = B(q_1)\dot q_1` substituted into L, :math:`L_c(q_1, \dot q_1) = L(q_1, \dot q_1,
    B\dot q_1)`, Lagrange's equations of :math:`L_c` are equivalent to

    .. math::
        E_1 + B^TE_2 = S,\qquad S_i = \sum_a \frac{\partial L}{\partial\dot q_{2,a}}\sum_j
        \Big(\frac{\partial B_{aj}}{\partial q_{1,i}} - \frac{\partial B_{ai}}{\partial q_{1,j}}\Big)\dot q_{1,j},

    where :math:`E_1 + B^TE_2 = 0` are the correct Lagrange–d'Alembert equations. For MLS's example
    q = (r, s), :math:`\dot s + a(r)^T\dot r = 0` (B = −aᵀ), this is MLS's right-hand side
    :math:`\frac{\partial L}{\partial\dot s}(\dot a_i - \sum_j\frac{\partial a_j}{\partial r_i}\dot r_j)`. S
    vanishes identically exactly when every row of B is a gradient, i.e. when the constraint is integrable
    (:math:`q_2 + h(q_1)` constant). As in MLS, L and A must not depend on q2.

    Parameters
    ----------
    L : sympy expression
    q, dq : list of n Symbols
    A : k × n Matrix in q, or constraint expressions linear in dq
    independent : list of Symbols of q (or indices), the coordinates q1

    Returns
    -------
    sympy Matrix, (n − k) × 1, in q1 and :math:`\dot q_1`
    """
    qs, dqs = _coords(q, dq)
    Le = _expr(L, "L")
    Am = _constraint_matrix(A, qs, dqs)
    k = Am.shape[0]
    ind, dep = _partition(qs, independent, k)
    q2 = {qs[i] for i in dep}
    if Le.free_symbols & q2:
        raise InputError(
            f"L: depends on the dependent coordinates {sorted(Le.free_symbols & q2, key=str)}; MLS's construction of "
            "the spurious terms assumes L(q1, dq1, dq2) (e.g. L independent of s)"
        )
    if Am.free_symbols & q2:
        raise InputError(
            f"A: depends on the dependent coordinates {sorted(Am.free_symbols & q2, key=str)}; the spurious-term "
            "construction assumes A(q1)"
        )
    A1, A2 = Am[:, ind], Am[:, dep]
    if is_zero(A2.det()):
        raise RankDeficientError(f"independent: A2 (the columns of A for {[qs[i] for i in dep]}) is singular")
    B = -A2.LUsolve(A1)
    q1 = [qs[i] for i in ind]
    dq1 = [dqs[i] for i in ind]
    dq2_sub = B * sp.Matrix(dq1)
    sub = {dqs[i]: dq2_sub[r] for r, i in enumerate(dep)}
    p = [sp.diff(Le, dqs[i]).xreplace(sub) for i in dep]
    m = len(ind)
    S = sp.zeros(m, 1)
    for i in range(m):
        S[i] = sp.Add(
            *[p[a] * (sp.diff(B[a, j], q1[i]) - sp.diff(B[a, i], q1[j])) * dq1[j] for a in range(k) for j in range(m)]
        )
    return S.applyfunc(lambda e: sp.factor_terms(sp.cancel(e)))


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
    Am = sp.Matrix(A)
    n = len(qs)
    if Am.shape[1] != n:
        raise ShapeError(f"A: expected a matrix with n = {n} columns (one per coordinate), got shape {Am.shape}")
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
    Am = sp.Matrix(A)
    if Am.shape[1] != len(qs):
        raise ShapeError(f"A: expected a matrix with n = {len(qs)} columns, got shape {Am.shape}")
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


# --------------------------------------------------------------------------------------------------------------
# Kinematic construction of M (fast path for chains)
# --------------------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Body:
    r"""A rigid body for :func:`rigid_body_equations`.

    Planar: ``position`` (x(q), y(q)), ``angle`` θ(q) and the scalar moment of inertia about the centre of mass.
    Spatial: ``position`` (3 expressions), ``omega`` the angular velocity (3 expressions linear in dq, in some
    frame) and ``inertia`` the 3 × 3 inertia tensor about the centre of mass in that same frame.
    The position is that of the centre of mass.
    """

    mass: Any
    position: Sequence[Any]
    inertia: Any = 0
    angle: Any = None
    omega: Sequence[Any] | None = None


def rigid_body_equations(
    q: Sequence[sp.Symbol],
    dq: Sequence[sp.Symbol],
    bodies: Sequence[Body],
    V: Any = 0,
    *,
    trig: bool = True,
) -> tuple[sp.Matrix, sp.Matrix, sp.Matrix]:
    r"""M, C, N of a system of rigid bodies, M built from the kinematics (MLS (4.19)).

    .. math:: M = \sum_i m_iJ_{p_i}^TJ_{p_i} + J_{\omega_i}^T\mathcal I_iJ_{\omega_i},\qquad
              N = \partial V/\partial q,

    with :math:`J_{p_i} = \partial p_i/\partial q` and :math:`J_{\omega_i} = \partial\omega_i/\partial\dot q`
    (planar: :math:`\partial\theta_i/\partial q`), and C from the Christoffel symbols. Products of sines and
    cosines in M are combined into sums (:func:`combine_trig`) when ``trig`` is True.

    Parameters
    ----------
    q, dq : list of n Symbols
    bodies : sequence of Body
    V : sympy expression, the potential energy
    trig : bool

    Returns
    -------
    M, C : sympy Matrix, n × n
    N : sympy Matrix, n × 1
    """
    qs, dqs = _coords(q, dq)
    n = len(qs)
    acc: dict[tuple[int, int], list[sp.Expr]] = {(j, k): [] for j in range(n) for k in range(j, n)}
    for bi, body in enumerate(bodies):
        if not isinstance(body, Body):
            raise InputError(f"bodies[{bi}]: expected a handdyn.symbolic.Body, got {type(body).__name__}")
        pos = [sp.sympify(p) for p in body.position]
        if len(pos) not in (2, 3):
            raise ShapeError(f"bodies[{bi}].position: expected 2 (planar) or 3 (spatial) expressions, got {len(pos)}")
        m = sp.sympify(body.mass)
        # the Jacobian of the position, each entry as its list of (expanded) terms
        Jp = [[sp.Add.make_args(sp.expand(sp.diff(p, v)) if trig else sp.diff(p, v)) for v in qs] for p in pos]
        if body.omega is not None:
            om = [sp.sympify(w) for w in body.omega]
            if len(om) != 3:
                raise ShapeError(f"bodies[{bi}].omega: expected 3 expressions, got {len(om)}")
            Jw = sp.Matrix([[sp.diff(w, v) for v in dqs] for w in om])
            if Jw.free_symbols & set(dqs):
                raise InputError(f"bodies[{bi}].omega: the angular velocity must be linear in dq")
            I3 = sp.Matrix(body.inertia) if not (isinstance(body.inertia, int) and body.inertia == 0) else sp.zeros(3)
            if I3.shape != (3, 3):
                raise ShapeError(f"bodies[{bi}].inertia: expected a 3 x 3 inertia tensor, got shape {I3.shape}")
            rot = Jw.T * I3 * Jw
        elif body.angle is not None:
            th = sp.sympify(body.angle)
            Jt = [sp.diff(th, v) for v in qs]
            Iz = sp.sympify(body.inertia)
            rot = sp.Matrix(n, n, [Iz * Jt[j] * Jt[k] for j in range(n) for k in range(n)])
        else:
            rot = None
        for j in range(n):
            for k in range(j, n):
                terms = acc[(j, k)]
                for r in range(len(pos)):  # m J_j . J_k, products of terms turned into sums right away
                    for t1 in Jp[r][j]:
                        if t1 == 0:
                            continue
                        for t2 in Jp[r][k]:
                            if t2 != 0:
                                terms.append(_p2s_term(m * t1 * t2) if trig else m * t1 * t2)
                if rot is not None and rot[j, k] != 0:
                    terms.append(combine_trig(rot[j, k]) if trig else rot[j, k])
    M = sp.zeros(n, n)
    for (j, k), terms in acc.items():
        M[j, k] = M[k, j] = sp.Add(*terms)
    C = christoffel_coriolis(M, qs, dqs)
    Ve = _expr(V, "V")
    N = sp.Matrix([sp.diff(Ve, v) for v in qs])
    return M, C, N


class ChainEquations(NamedTuple):
    """M, C, N of a planar chain and the symbols they are written in (:func:`planar_chain_equations`)."""

    q: list[sp.Symbol]
    dq: list[sp.Symbol]
    M: sp.Matrix
    C: sp.Matrix
    N: sp.Matrix
    bodies: list[Body]
    V: sp.Expr


def planar_chain_equations(
    lengths: Sequence[Any] | int,
    masses: Sequence[Any] | None = None,
    *,
    com_fractions: Sequence[Any] | None = None,
    inertias: Sequence[Any] | None = None,
    g: Any = None,
    trig: bool = True,
) -> ChainEquations:
    r"""The symbolic M, C, N of the planar n-link chain of :func:`handdyn.planar_chain`.

    Joint i at :math:`\sum_{k<i}l_k(\cos\phi_k, \sin\phi_k)`, :math:`\phi_i = q_1 + \dots + q_i`, link i with
    mass m_i at ``com_fractions[i]`` · l_i along the link (default ½), inertia about its centre of mass
    ``inertias[i]`` (default :math:`m_il_i^2/12`) and gravity g along −y. Built with
    :func:`rigid_body_equations`.

    The derivation always runs on symbols (l_i, m_i, and r_i, I_i when given), so that the cancellations of the
    trigonometric products are exact; values given as numbers are substituted at the end.

    Parameters
    ----------
    lengths : int or sequence
        An int n gives symbols l1..ln (and m1..mn); otherwise numbers or expressions.
    masses : sequence, optional
    com_fractions, inertias : sequence, optional
    g : number or Symbol, optional
        Default: the symbol g.

    Returns
    -------
    ChainEquations
    """
    if isinstance(lengths, int | np.integer):
        n = int(lengths)
        if n < 1:
            raise InputError(f"lengths: expected n >= 1 links, got {n}")
        given_l: list[Any] | None = None
    else:
        given_l = [sp.sympify(v) for v in lengths]
        n = len(given_l)
    ls: list[Any] = list(sp.symbols(f"l1:{n + 1}", positive=True))
    ms: list[Any] = list(sp.symbols(f"m1:{n + 1}", positive=True))
    # the derivation runs on symbols (so that cancellations are exact); given values are substituted at the end
    values: dict[Any, Any] = {}
    for name_, syms, given in (("lengths", ls, given_l), ("masses", ms, masses)):
        if given is None:
            continue
        given = list(given)
        if len(given) != n:
            raise ShapeError(f"{name_}: expected {n} values, got {len(given)}")
        values.update({sym: sp.sympify(v) for sym, v in zip(syms, given)})
    if com_fractions is None:
        rs: list[Any] = [_HALF] * n
    else:
        rs = list(sp.symbols(f"r1:{n + 1}", positive=True))
        if len(list(com_fractions)) != n:
            raise ShapeError(f"com_fractions: expected {n} values, got {len(list(com_fractions))}")
        values.update({sym: sp.sympify(v) for sym, v in zip(rs, com_fractions)})
    if inertias is None:
        Is: list[Any] = [ms[i] * ls[i] ** 2 / 12 for i in range(n)]
    else:
        Is = list(sp.symbols(f"I1:{n + 1}", positive=True))
        if len(list(inertias)) != n:
            raise ShapeError(f"inertias: expected {n} values, got {len(list(inertias))}")
        values.update({sym: sp.sympify(v) for sym, v in zip(Is, inertias)})
    gs = sp.Symbol("g")
    if g is not None:
        values[gs] = sp.sympify(g)
    q = list(sp.symbols(f"q1:{n + 1}"))
    dq = list(sp.symbols(f"dq1:{n + 1}"))
    bodies: list[Body] = []
    px: sp.Expr = sp.Integer(0)
    py: sp.Expr = sp.Integer(0)
    phi: sp.Expr = sp.Integer(0)
    V: sp.Expr = sp.Integer(0)
    for i in range(n):
        phi = phi + q[i]
        c, s = sp.cos(phi), sp.sin(phi)
        cx, cy = px + rs[i] * ls[i] * c, py + rs[i] * ls[i] * s
        bodies.append(Body(ms[i], (cx, cy), Is[i], angle=phi))
        V = V + ms[i] * gs * cy
        px, py = px + ls[i] * c, py + ls[i] * s
    M, C, N = rigid_body_equations(q, dq, bodies, V, trig=trig)
    if values:
        M, C, N = (X.xreplace(values) for X in (M, C, N))
        V = V.xreplace(values)
        bodies = [
            Body(
                sp.sympify(b.mass).xreplace(values),
                tuple(sp.sympify(p).xreplace(values) for p in b.position),
                sp.sympify(b.inertia).xreplace(values),
                angle=b.angle,
            )
            for b in bodies
        ]
    return ChainEquations(q, dq, M, C, N, bodies, V)


# --------------------------------------------------------------------------------------------------------------
# Code generation
# --------------------------------------------------------------------------------------------------------------

_BACKENDS = ("python", "numba")


class _Printer(PythonCodePrinter):
    """Python on floats, math functions by their bare names."""

    def __init__(self) -> None:
        super().__init__({"fully_qualified_modules": False, "standard": "python3"})

    def _print_Float(self, expr: sp.Float) -> str:
        return repr(float(expr))  # round-trips the double exactly (SymPy prints 15 digits)


class _NpPrinter(NumPyPrinter):
    def __init__(self) -> None:
        super().__init__({"fully_qualified_modules": False})

    def _print_Float(self, expr: sp.Float) -> str:
        return repr(float(expr))


def _imports(printer: Any) -> dict[str, Any]:
    ns: dict[str, Any] = {}
    for mod, names in printer.module_imports.items():
        module = {"math": math, "numpy": np}.get(mod.split(".")[0])
        if module is None:  # pragma: no cover - other modules are not printed for the supported functions
            raise InputError(f"generate: the expression needs the module {mod}, which is not supported")
        for nm in names:
            base = nm.split(".")[-1]
            ns[base] = getattr(module, base)
    return ns


def _outputs(expr: Any, vector: bool | Sequence[bool]) -> tuple[list[tuple[list[sp.Expr], tuple[int, ...]]], bool]:
    """[(entries, shape)] of one or several expressions/matrices, and whether several were given."""
    multi = isinstance(expr, list | tuple)
    items = list(expr) if multi else [expr]
    vecs = [vector] * len(items) if isinstance(vector, bool) else list(vector)
    if len(vecs) != len(items):
        raise InputError(f"vector: expected one flag per output ({len(items)}), got {len(vecs)}")
    outs = []
    for i, (it, vec) in enumerate(zip(items, vecs)):
        if isinstance(it, sp.MatrixBase):
            mat = sp.Matrix(it)
            shape: tuple[int, ...] = (mat.shape[0],) if mat.shape[1] == 1 and vec else tuple(mat.shape)
            if 0 in mat.shape:
                raise ShapeError(f"expr[{i}]: an empty matrix of shape {mat.shape} cannot be generated")
            outs.append((list(mat), shape))
        else:
            outs.append(([_expr(it, "expr" if not multi else f"expr[{i}]")], ()))
    return outs, multi


def generate(
    expr: Any,
    args: Sequence[Sequence[sp.Symbol]],
    *,
    params: Mapping[Any, float] | None = None,
    backend: str = "python",
    name: str = "generated",
    vector: bool | Sequence[bool] = True,
) -> Callable[..., Any]:
    r"""Compile SymPy expressions or matrices into a fast function of NumPy arrays.

    Common subexpressions are eliminated once over all outputs (``sympy.cse``) and the result is printed as
    straight-line code twice: on Python floats with ``math`` functions for a single state (every argument a 1-D
    float array of the right length: no NumPy call but the one that builds each output), and on NumPy arrays for
    batches (leading axes broadcast between the arguments). ``backend="numba"`` compiles the single-state code
    with Numba instead (if installed; about 0.5 s per function, on the first call).

    Parameters
    ----------
    expr : sympy expression or Matrix, or a list of them
        A scalar gives outputs of shape (...), an (r, 1) matrix (..., r), an (r, c) matrix (..., r, c). A list
        gives a tuple of outputs, computed together (shared subexpressions are computed once).
    args : sequence of lists of Symbols
        One list per argument of the generated function, e.g. ``[q, dq]``.
    params : mapping Symbol -> number, optional
        Values substituted before code generation. Every other free symbol must be in ``args``.
    backend : {"python", "numba"}
    name : str
    vector : bool or list of bool
        Whether an (r, 1) matrix gives outputs of shape (..., r) (default) or (..., r, 1); pass False for
        matrices that are square by meaning, such as a 1 × 1 inertia matrix. One flag per output for a list.

    Returns
    -------
    callable
        ``f(*arrays) -> ndarray`` (or a tuple of them) of float64, with the attribute ``source``.

    Examples
    --------
    >>> import sympy as sp
    >>> x, y = sp.symbols("x y")
    >>> f = generate(sp.Matrix([[x * y, sp.cos(x)], [sp.cos(x), 2 * y]]), [[x, y]])
    >>> f(np.array([0.0, 3.0]))
    array([[0., 1.],
           [1., 6.]])
    >>> f([[0.0, 3.0], [0.0, 1.0]]).shape
    (2, 2, 2)
    """
    if backend not in _BACKENDS:
        raise InputError(f"backend: expected one of {_BACKENDS}, got {backend!r}")
    groups = [_symbols(a, f"args[{i}]") for i, a in enumerate(args)]
    flat = [s for g in groups for s in g]
    if len(set(flat)) != len(flat):
        raise InputError("args: a symbol appears in more than one argument")
    outs, multi = _outputs(expr, vector)
    entries = [e for ents, _ in outs for e in ents]
    if params:
        sub = {sp.sympify(k): sp.Float(float(v), 17) if not isinstance(v, sp.Basic) else v for k, v in params.items()}
        entries = [e.xreplace(sub) for e in entries]
    free = set().union(*[e.free_symbols for e in entries]) - set(flat)
    if free:
        raise InputError(
            f"expr: free symbols {sorted(free, key=str)} are neither arguments nor parameters; "
            "add them to args or give their values in params"
        )
    # rename the arguments (any symbol names work) and drop duplicate entries (symmetric matrices)
    dummies = [[sp.Symbol(f"_a{i}_{j}") for j in range(len(g))] for i, g in enumerate(groups)]
    ren = {s: d for g, dg in zip(groups, dummies) for s, d in zip(g, dg)}
    entries = [sp.sympify(e).xreplace(ren) for e in entries]
    uniq: dict[sp.Expr, int] = {}
    index = [uniq.setdefault(e, len(uniq)) for e in entries]
    repl, reduced = sp.cse(list(uniq), symbols=sp.numbered_symbols("_x"), order="none")
    sizes = [len(g) for g in groups]
    argn = [f"a{i}" for i in range(len(groups))]
    fname = _ident(name)
    spans: list[tuple[list[int], tuple[int, ...]]] = []
    pos = 0
    for ents, shape in outs:
        spans.append((index[pos : pos + len(ents)], shape))
        pos += len(ents)

    def values(printer: Any, indent: str) -> list[str]:
        lines = [f"{indent}{sym} = {printer.doprint(e)}" for sym, e in repl]
        return lines + [f"{indent}_e{c} = {printer.doprint(e)}" for c, e in enumerate(reduced)]

    # single state, Python floats; the fast path sits in the function itself
    pp = _Printer()
    body = values(pp, "    ")
    fast = " or ".join(f"{a}.__class__ is not _nd or {a}.shape != ({sz},)" for a, sz in zip(argn, sizes)) or "False"
    s_lines = [f"def {fname}({', '.join(argn)}):", f"    if {fast}:", f"        return _general({', '.join(argn)})"]
    s_lines += [
        f"    {', '.join(f'_a{i}_{j}' for j in range(sz))}{',' if sz == 1 else ''} = {argn[i]}.tolist()"
        for i, sz in enumerate(sizes)
        if sz
    ]
    s_lines += body
    results = []
    for k, (idx, shape) in enumerate(spans):
        vals = ", ".join(f"_e{c}" for c in idx)
        if shape:
            s_lines.append(f"    _r{k} = _array([{vals}], _f8)")
            if len(shape) > 1:
                s_lines.append(f"    _r{k}.shape = {shape}")
        else:
            s_lines.append(f"    _r{k} = _float64({vals})")
        results.append(f"_r{k}")
    s_lines.append(f"    return {', '.join(results)}{',' if multi and len(results) == 1 else ''}")
    # the general path: conversion, checks, then single state again or batches
    g_lines = [f"def _general({', '.join(argn)}):"]
    g_lines += [f"    {a} = _asarray({a}, dtype=_f8)" for a in argn]
    g_lines.append("    if " + (" and ".join(f"{a}.shape == ({sz},)" for a, sz in zip(argn, sizes)) or "True") + ":")
    g_lines.append(f"        return _fast({', '.join(argn)})")
    g_lines += [
        f"    if {a}.ndim < 1 or {a}.shape[-1] != {sz}:\n"
        f"        raise _ShapeError('{name}: argument {i} expected shape (..., {sz}), got ' + str({a}.shape))"
        for i, (a, sz) in enumerate(zip(argn, sizes))
    ]
    g_lines.append(f"    return _batch({', '.join(argn)})")
    # batches, NumPy
    npp = _NpPrinter()
    b_lines = [f"def _batch({', '.join(argn)}):"]
    b_lines += [f"    _a{i}_{j} = {argn[i]}[..., {j}]" for i, sz in enumerate(sizes) for j in range(sz)]
    b_lines += values(npp, "    ")
    b_lines.append(f"    _shape = _broadcast_shapes({', '.join(f'{a}.shape[:-1]' for a in argn)})")
    results = []
    for k, (idx, shape) in enumerate(spans):
        size = len(idx)
        b_lines.append(f"    _o{k} = _empty(_shape + {(size,)})")
        b_lines += [f"    _o{k}[..., {c}] = _e{e}" for c, e in enumerate(idx)]
        results.append(f"_o{k}.reshape(_shape + {shape})")
    b_lines.append(f"    return {', '.join(results)}{',' if multi and len(results) == 1 else ''}")
    src = "\n".join(s_lines) + "\n\n\n" + "\n".join(g_lines) + "\n\n\n" + "\n".join(b_lines)
    ns: dict[str, Any] = {
        "_array": np.array,
        "_float64": np.float64,
        "_f8": np.float64,
        "_nd": np.ndarray,
        "_asarray": np.asarray,
        "_empty": np.empty,
        "_broadcast_shapes": np.broadcast_shapes,
        "_ShapeError": ShapeError,
        **_imports(pp),
    }
    np_ns = _imports(npp)
    # the batch function runs on NumPy's functions: give it its own namespace
    exec(compile("\n".join(b_lines), f"<handdyn.symbolic {name} batch>", "exec"), b_ns := {**ns, **np_ns})
    exec(compile("\n".join(s_lines) + "\n\n\n" + "\n".join(g_lines), f"<handdyn.symbolic {name}>", "exec"), ns)
    ns["_batch"] = b_ns["_batch"]
    ns["_fast"] = ns[fname]
    fn = ns[fname]
    if backend == "numba":
        jit = _numba_single(repl, reduced, spans, sizes, argn, name, multi)
        ns["_fast"] = jit

        def fn(*xs: Any) -> Any:  # the compiled single-state code, the NumPy code for batches
            return ns["_general"](*xs)

        src += "\n\n# single states: compiled with numba"
    fn.source = src  # type: ignore[attr-defined]
    return fn


def _ident(name: str) -> str:
    s = "".join(c if c.isalnum() or c == "_" else "_" for c in name)
    return s if s and not s[0].isdigit() else "f_" + s


def _numba_single(
    repl: list[tuple[sp.Symbol, sp.Expr]],
    reduced: list[sp.Expr],
    spans: list[tuple[list[int], tuple[int, ...]]],
    sizes: list[int],
    argn: list[str],
    name: str,
    multi: bool,
) -> Callable[..., Any]:
    try:
        import numba
    except ImportError as exc:
        raise InputError("backend: 'numba' needs the numba package, which is not installed") from exc
    pp = _Printer()
    lines = [f"def _single({', '.join(argn)}):"]
    lines += [f"    _a{i}_{j} = {argn[i]}[{j}]" for i, sz in enumerate(sizes) for j in range(sz)]
    lines += [f"    {s} = {pp.doprint(e)}" for s, e in repl]
    lines += [f"    _e{c} = {pp.doprint(e)}" for c, e in enumerate(reduced)]
    results = []
    for k, (idx, shape) in enumerate(spans):
        lines.append(f"    _r{k} = _np.empty({len(idx)})")
        lines += [f"    _r{k}[{c}] = _e{e}" for c, e in enumerate(idx)]
        results.append(f"_r{k}.reshape({shape})" if shape else f"_r{k}[0]")
    lines.append(f"    return {', '.join(results)}{',' if multi and len(results) == 1 else ''}")
    ns: dict[str, Any] = {"_np": np, **_imports(pp)}
    exec(compile("\n".join(lines), f"<handdyn.symbolic {name} numba>", "exec"), ns)
    return numba.njit(cache=False)(ns["_single"])  # type: ignore[no-any-return]


# --------------------------------------------------------------------------------------------------------------
# Numeric systems from symbolic ones
# --------------------------------------------------------------------------------------------------------------


def system_from_terms(
    M: Any,
    C: Any,
    N: Any,
    q: Sequence[sp.Symbol],
    dq: Sequence[sp.Symbol],
    A: Any = None,
    *,
    h: Any = None,
    energy: Any = None,
    params: Mapping[Any, float] | None = None,
    backend: str = "python",
    name: str = "symbolic system",
) -> ConstrainedSystem:
    r"""A :class:`handdyn.ConstrainedSystem` with generated code for given symbolic M, C, N and constraints.

    Parameters
    ----------
    M, C : n × n; N : n × 1
    q, dq : list of n Symbols
    A : k × n Matrix in q, or constraint expressions linear in dq, optional
        Default: :math:`\partial h/\partial q` if h is given, else no constraint.
    h : k_h × 1, optional
        A holonomic constraint h(q) = 0 whose Jacobian rows are rows of A (checked).
    energy : sympy expression in q, dq, optional
    params : mapping Symbol -> number, optional
    backend : {"python", "numba"}
    name : str

    Returns
    -------
    ConstrainedSystem
        Vectorized; ``energy`` and ``holonomic`` filled in when given.
    """
    qs, dqs = _coords(q, dq)
    n = len(qs)
    Mm, Cm, Nm = sp.Matrix(M), sp.Matrix(C), _column(N, "N", n)
    if Mm.shape != (n, n) or Cm.shape != (n, n):
        raise ShapeError(f"M, C: expected shape ({n}, {n}), got {Mm.shape} and {Cm.shape}")
    hm = None if h is None else _column(h, "h")
    rows: tuple[int, ...] | None = None
    if A is None and hm is not None:
        Am = hm.jacobian(qs)
    else:
        Am = _constraint_matrix(A, qs, dqs)
    if hm is not None:
        Jh = hm.jacobian(qs)
        found = []
        for r in range(Jh.shape[0]):
            match = [i for i in range(Am.shape[0]) if is_zero(Am[i, :] - Jh[r, :])]
            if not match:
                raise InputError(
                    f"h: the gradient of h[{r}] = {hm[r]} is not a row of A; give A = dh/dq for the holonomic rows"
                )
            found.append(match[0])
        rows = tuple(found)
    k = Am.shape[0]
    Ad = constraint_dot(Am, qs, dqs) if k else sp.zeros(0, n)
    kw: dict[str, Any] = {"params": params, "backend": backend}
    mass = generate(Mm, [qs], name=f"{name}_mass", vector=False, **kw)
    cor = generate(Cm, [qs, dqs], name=f"{name}_coriolis", vector=False, **kw)
    forces = generate(Nm, [qs, dqs], name=f"{name}_forces", **kw)
    if k:
        con = generate(Am, [qs], name=f"{name}_constraint", vector=False, **kw)
        cond = generate(Ad, [qs, dqs], name=f"{name}_constraint_dot", vector=False, **kw)
    else:

        def con(q: Any) -> np.ndarray:
            return np.zeros(np.shape(q)[:-1] + (0, n))

        def cond(q: Any, dq: Any) -> np.ndarray:
            return np.zeros(np.broadcast_shapes(np.shape(q)[:-1], np.shape(dq)[:-1]) + (0, n))

    terms = None
    if k:  # all five at once: one call, common subexpressions shared between M, C, N, A and Adot
        terms = generate(
            [Mm, Cm, Nm, Am, Ad], [qs, dqs], name=f"{name}_terms", vector=[False, False, True, False, False], **kw
        )
    hol = None if hm is None else generate(hm, [qs], name=f"{name}_h", **kw)
    en = None if energy is None else generate(energy, [qs, dqs], name=f"{name}_energy", **kw)
    return ConstrainedSystem(
        mass=mass,
        coriolis=cor,
        forces=forces,
        constraint=con,
        constraint_dot=cond,
        n=n,
        k=k,
        holonomic=hol,
        holonomic_rows=rows,
        energy=en,
        vectorized=True,
        coordinates=tuple(str(s) for s in qs),
        name=name,
        terms=terms,
    )


def numeric_system(
    L: Any,
    q: Sequence[sp.Symbol],
    dq: Sequence[sp.Symbol],
    A: Any = None,
    *,
    h: Any = None,
    params: Mapping[Any, float] | None = None,
    backend: str = "python",
    name: str = "symbolic system",
) -> ConstrainedSystem:
    r"""A :class:`handdyn.ConstrainedSystem` from a Lagrangian and Pfaffian constraints, with generated code.

    M, C, N from :func:`lagrange_equations`, Ȧ from :func:`constraint_dot`, the energy
    :math:`\dot q^T\partial L/\partial\dot q - L`; see :func:`system_from_terms` for the arguments.

    Examples
    --------
    >>> import sympy as sp
    >>> import handdyn as hd
    >>> x, y, dx, dy = sp.symbols("x y dx dy")
    >>> L = (dx**2 + dy**2) / 2 - 9.81 * y
    >>> pend = numeric_system(L, [x, y], [dx, dy], h=[(x**2 + y**2 - 1) / 2])
    >>> float(hd.multipliers(pend, [0.0, -1.0], [2.0, 0.0])[0])  # g + v^2/l
    13.81
    """
    qs, dqs = _coords(q, dq)
    M, C, N = lagrange_equations(L, qs, dqs)
    E = energy_function(L, qs, dqs)
    return system_from_terms(M, C, N, qs, dqs, A, h=h, energy=E, params=params, backend=backend, name=name)


class LagrangianModel(NamedTuple):
    """A Lagrangian system with Pfaffian constraints, as SymPy objects (the book systems' ``*_symbolic()``)."""

    L: sp.Expr
    q: list[sp.Symbol]
    dq: list[sp.Symbol]
    A: sp.Matrix
    h: sp.Matrix | None = None
    F: sp.Matrix | None = None

    def numeric(
        self, params: Mapping[Any, float] | None = None, *, backend: str = "python", name: str = "symbolic system"
    ) -> ConstrainedSystem:
        """:func:`numeric_system` of this model (applied forces F are passed at run time, not from ``self.F``)."""
        return numeric_system(self.L, self.q, self.dq, self.A, h=self.h, params=params, backend=backend, name=name)

r"""Input checks of the SymPy layer, the zero test :func:`is_zero` and :func:`combine_trig` (products of sines
and cosines into sums, which keeps the inertia matrices of chains compact without calling ``simplify``).
"""

from __future__ import annotations

import math
import random
from collections.abc import Callable, Sequence
from typing import Any

import sympy as sp

from ..._validation import as_int
from ...errors import InputError, ShapeError

__all__ = ["combine_trig", "is_zero"]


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


def _matrix(x: Any, name: str) -> sp.Matrix:
    """``x`` as a SymPy Matrix; anything SymPy cannot read as one (text, an arbitrary object) is refused by name."""
    if isinstance(x, sp.MatrixBase):
        return sp.Matrix(x)
    if isinstance(x, (str, bytes)):
        raise InputError(f"{name}: expected a sympy Matrix or a nested list of expressions, got {x!r}")
    try:
        return sp.Matrix(x)
    except (TypeError, ValueError, sp.SympifyError) as exc:
        raise InputError(f"{name}: expected a sympy Matrix or a nested list of expressions, got {x!r}") from exc


def _sympified(x: Any, name: str) -> Any:
    """``sympify(x)``, a non-expression refused by name."""
    try:
        return sp.sympify(x)
    except (sp.SympifyError, TypeError) as exc:
        raise InputError(f"{name}: expected a sympy expression, got {x!r}") from exc


def _sequence(x: Any, name: str, what: str) -> list[Any]:
    """``x`` as a list (a sequence of ``what``), a non-sequence refused by name."""
    if isinstance(x, (str, bytes)) or not hasattr(x, "__iter__"):
        raise InputError(f"{name}: expected a sequence of {what}, got {x!r}")
    return list(x)


def _column(x: Any, name: str, n: int | None = None) -> sp.Matrix:
    m = _matrix(x, name)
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
    e = _sympified(expr, "expr")
    probes, digits = as_int(probes, "probes", minimum=1), as_int(digits, "digits", minimum=1)
    seed = as_int(seed, "seed", minimum=0)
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
    e = sp.expand(_sympified(expr, "expr"))
    return sp.Add(*[_p2s_term(t) for t in sp.Add.make_args(e)])

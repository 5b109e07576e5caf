"""SymPy routings (private): the extension functions of :meth:`TendonNetwork.from_sympy`, their exact
derivatives and domain as NumPy functions of θ. SymPy is imported only here, and only when such a network is built.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np

from .._validation import FloatArray
from ..errors import InputError

_Fn = Callable[[FloatArray], FloatArray]
_Domain = Callable[[FloatArray], np.ndarray]


class _SympyRouting(NamedTuple):
    """What :meth:`TendonNetwork.from_sympy` hands to the constructor."""

    exprs: tuple[Any, ...]  # the p extension functions, parameters substituted
    n: int
    p: int
    h: _Fn
    jacobian: _Fn
    hessian: _Fn
    pattern: np.ndarray  # (n, p) structural non-zeros of P
    domain: _Domain | None
    domain_text: str


def _sympy_routing(
    h_exprs: Any, theta_symbols: Sequence[Any], params: Mapping[Any, float] | None, domain: Any
) -> _SympyRouting:
    """Validates the arguments of :meth:`TendonNetwork.from_sympy` and differentiates h exactly."""
    import sympy as sp

    if isinstance(theta_symbols, (str, bytes)) or not hasattr(theta_symbols, "__iter__"):
        raise InputError(f"theta_symbols: expected a sequence of sympy Symbols, got {theta_symbols!r}")
    th = tuple(theta_symbols)
    if not th or not all(isinstance(s, sp.Symbol) for s in th):
        raise InputError(f"theta_symbols: expected a sequence of sympy Symbols, got {theta_symbols!r}")
    exprs, subs = _substitute(h_exprs, params, th)
    n, p = len(th), len(exprs)
    J = [[sp.diff(e, t) for t in th] for e in exprs]
    H = [[[sp.diff(J[i][j], t) for t in th] for j in range(n)] for i in range(p)]
    pattern = np.array([[J[i][j] != 0 for i in range(p)] for j in range(n)], dtype=bool)
    h_fn = _lambdify(th, exprs, (p,))
    j_fn = _lambdify(th, [J[i][j] for i in range(p) for j in range(n)], (p, n))
    h2_fn = _lambdify(th, [H[i][j][k] for i in range(p) for j in range(n) for k in range(n)], (p, n, n))
    dom_fn, dom_text = (None, "") if domain is None else _sympy_domain(domain, subs, th)
    return _SympyRouting(tuple(exprs), n, p, h_fn, j_fn, h2_fn, pattern, dom_fn, dom_text)


def _substitute(
    h_exprs: Any, params: Mapping[Any, float] | None, th: tuple[Any, ...]
) -> tuple[list[Any], dict[Any, float]]:
    """The expressions with the parameters substituted (keys are Symbols or their names), and the substitution;
    every remaining symbol must be a joint variable."""
    import sympy as sp

    if isinstance(h_exprs, sp.MatrixBase):
        exprs = list(h_exprs)
    else:
        try:
            exprs = [sp.sympify(e) for e in h_exprs]
        except (TypeError, sp.SympifyError) as exc:
            raise InputError(f"h_exprs: expected a sequence of sympy expressions, got {h_exprs!r}") from exc
    if not exprs:
        raise InputError("h_exprs: expected at least one extension function")
    free_all: set[Any] = set().union(*(e.free_symbols for e in exprs))
    subs: dict[Any, float] = {}
    for key, val in (params or {}).items():
        if isinstance(key, str):
            matches = [s for s in free_all if s.name == key]
            key = matches[0] if matches else sp.Symbol(key)
        subs[key] = float(val)
    exprs = [e.subs(subs) for e in exprs]
    missing = sorted(str(s) for s in set().union(*(e.free_symbols for e in exprs)) - set(th))
    if missing:
        raise InputError(f"h_exprs: symbols {missing} are neither joint variables nor given in params (the joint "
                         f"variables are theta_symbols = {list(th)})")
    return exprs, subs


def _sympy_domain(domain: Any, subs: dict[Any, float], th: tuple[Any, ...]) -> tuple[_Domain | None, str]:
    """The domain test of θ (..., n) -> bool (...,) and its text from a relational or a sequence of them: a box
    test when every relation bounds one joint variable, else the lambdified condition (None if it is always true)."""
    import sympy as sp

    n = len(th)
    rels = list(domain) if isinstance(domain, list | tuple) else [domain]
    rels = [sp.sympify(r).subs(subs) for r in rels]
    extra = sorted(str(s) for s in set().union(*(r.free_symbols for r in rels)) - set(th))
    if extra:
        raise InputError(f"domain: symbols {extra} are neither joint variables nor given in params")
    cond = sp.And(*rels)
    if cond is sp.false:
        raise InputError(f"domain: {rels} is empty")
    dom_text = " and ".join(str(r) for r in rels)
    box = _box_domain(rels, th)
    if box is not None:
        b_lo, b_hi = box

        def in_box(t: FloatArray) -> np.ndarray:
            return np.asarray(((t >= b_lo) & (t <= b_hi)).all(axis=-1))

        return in_box, dom_text
    if cond is sp.true:
        return None, dom_text
    f_dom = sp.lambdify(th, cond, modules="numpy")

    def in_domain(t: FloatArray) -> np.ndarray:
        return np.broadcast_to(np.asarray(f_dom(*(t[..., j] for j in range(n))), dtype=bool), t.shape[:-1])

    return in_domain, dom_text


def _box_domain(rels: list[Any], th: tuple[Any, ...]) -> tuple[FloatArray, FloatArray] | None:
    """Bounds lo <= theta <= hi when every relation is a bound on one joint variable (theta_j >= c, c < theta_j,
    ...), else None. A strict bound c < theta is the bound nextafter(c, +inf) <= theta, exactly."""
    import sympy as sp

    lo, hi = np.full(len(th), -np.inf), np.full(len(th), np.inf)
    for r in rels:
        if not isinstance(r, sp.core.relational.Relational) or isinstance(r, sp.Eq | sp.Ne):
            return None
        lhs, rhs, op = r.lhs, r.rhs, r.rel_op
        if lhs in th and rhs.is_number:
            sym, c, upper = lhs, float(rhs), op in ("<", "<=")
        elif rhs in th and lhs.is_number:
            sym, c, upper = rhs, float(lhs), op in (">", ">=")
        else:
            return None
        j = th.index(sym)
        if upper:
            hi[j] = min(hi[j], np.nextafter(c, -np.inf) if op in ("<", ">") else c)
        else:
            lo[j] = max(lo[j], np.nextafter(c, np.inf) if op in ("<", ">") else c)
    return lo, hi


def _lambdify(th: tuple[Any, ...], exprs: list[Any], tail: tuple[int, ...]) -> _Fn:
    """A NumPy function of theta (..., n) -> (..., *tail) from a flat list of expressions; structurally zero
    entries (most of a Hessian) are not evaluated, constant entries are filled in without a call."""
    import sympy as sp

    n = len(th)
    var = [k for k, e in enumerate(exprs) if e.free_symbols]
    const = np.array([0.0 if e.free_symbols else float(e) for e in exprs])
    f = sp.lambdify(th, [exprs[k] for k in var], modules="numpy", cse=True) if var else None
    var_idx = np.array(var, dtype=np.intp)

    def fn(t: FloatArray) -> FloatArray:
        shape = t.shape[:-1]
        out = np.empty(shape + (len(exprs),))
        out[...] = const
        if f is not None:
            vals = f(*(t[..., j] for j in range(n)))
            if len(var) <= 16:
                for k, v in zip(var, vals):
                    out[..., k] = v
            else:
                out[..., var_idx] = np.stack(np.broadcast_arrays(*vals, t[..., 0]), axis=-1)[..., :-1]
        return out.reshape(shape + tail)

    return fn

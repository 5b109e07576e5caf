r"""Code generation from SymPy (:func:`generate`: ``sympy.cse`` once, printed as straight-line Python on floats for
one state and as NumPy code for batches) and the numeric :class:`handdyn.ConstrainedSystem` of a Lagrangian with
constraints (:func:`numeric_system`, :func:`system_from_terms`, :class:`LagrangianModel`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np
import sympy as sp
from sympy.printing.numpy import NumPyPrinter
from sympy.printing.pycode import PythonCodePrinter

from ..._validation import as_scalar
from ...errors import InputError, ShapeError
from .._system import ConstrainedSystem
from ._constraints import _constraint_matrix, constraint_dot
from ._expressions import _column, _coords, _expr, _matrix, _sequence, _symbols, _sympified, is_zero
from ._lagrange import energy_function, lagrange_equations

__all__ = ["LagrangianModel", "generate", "numeric_system", "system_from_terms"]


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
    groups = [_symbols(a, f"args[{i}]") for i, a in enumerate(_sequence(args, "args", "lists of Symbols"))]
    flat = [s for g in groups for s in g]
    if len(set(flat)) != len(flat):
        raise InputError("args: a symbol appears in more than one argument")
    outs, multi = _outputs(expr, vector)
    code = _Code(*_eliminate(outs, groups, params), [f"a{i}" for i in range(len(groups))], [len(g) for g in groups],
                 multi)
    fname = _ident(name)
    pp, npp = _Printer(), _NpPrinter()
    s_lines = _single_source(pp, fname, code)
    g_lines = _general_source(name, code.argn, code.sizes)
    b_lines = _batch_source(npp, code)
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
        jit = _numba_single(code, name)
        ns["_fast"] = jit

        def fn(*xs: Any) -> Any:  # the compiled single-state code, the NumPy code for batches
            return ns["_general"](*xs)

        src += "\n\n# single states: compiled with numba"
    fn.source = src  # type: ignore[attr-defined]
    return fn


Spans = list[tuple[list[int], tuple[int, ...]]]  # per output: the indices of its entries among the unique ones, shape


class _Code(NamedTuple):
    """What the generated functions compute: the common subexpressions ``(symbol, expression)`` and the reduced
    unique entries (from :func:`_eliminate`), the outputs' spans, the argument names and sizes, and whether the
    function returns a tuple (``multi``)."""

    repl: list[tuple[sp.Symbol, sp.Expr]]
    reduced: list[sp.Expr]
    spans: Spans
    argn: list[str]
    sizes: list[int]
    multi: bool


def _eliminate(
    outs: list[tuple[list[sp.Expr], tuple[int, ...]]],
    groups: list[list[sp.Symbol]],
    params: Mapping[Any, float] | None,
) -> tuple[list[tuple[sp.Symbol, sp.Expr]], list[sp.Expr], Spans]:
    """Substitute the parameters, rename the arguments, drop duplicate entries and run ``sympy.cse`` once.

    Returns the common subexpressions ``(symbol, expression)``, the reduced unique entries, and the spans.
    """
    flat = [s for g in groups for s in g]
    entries = [e for ents, _ in outs for e in ents]
    if params is not None and not isinstance(params, Mapping):
        raise InputError(f"params: expected a mapping of symbols (or their names) to values, got {params!r}")
    if params:
        sub: dict[Any, Any] = {}
        by_name: dict[str, Any] = {}
        for k, v in params.items():
            val = v if isinstance(v, sp.Basic) else sp.Float(as_scalar(v, f"params[{k!r}]"), 17)
            if isinstance(k, str):  # a name matches the symbol whatever its assumptions (positive=True, ...)
                by_name[k] = val
            else:
                sub[_sympified(k, "params")] = val
        for e in entries:
            sub.update({s: by_name[s.name] for s in e.free_symbols if s.name in by_name and s not in sub})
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
    spans: Spans = []
    pos = 0
    for ents, shape in outs:
        spans.append((index[pos : pos + len(ents)], shape))
        pos += len(ents)
    return repl, reduced, spans


def _values(printer: Any, repl: list[tuple[sp.Symbol, sp.Expr]], reduced: list[sp.Expr], indent: str) -> list[str]:
    """The lines computing the common subexpressions ``_x*`` and the unique entries ``_e*``."""
    lines = [f"{indent}{sym} = {printer.doprint(e)}" for sym, e in repl]
    return lines + [f"{indent}_e{c} = {printer.doprint(e)}" for c, e in enumerate(reduced)]


def _results(spans: Spans, multi: bool, make: Callable[[int, list[int], tuple[int, ...]], tuple[list[str], str]],
             ) -> list[str]:
    """The lines that build each output (``make(k, indices, shape)`` gives its lines and the returned expression)
    and the return statement (a tuple when ``multi``)."""
    lines, results = [], []
    for k, (idx, shape) in enumerate(spans):
        body, result = make(k, idx, shape)
        lines += body
        results.append(result)
    return lines + [f"    return {', '.join(results)}{',' if multi and len(results) == 1 else ''}"]


def _single_source(pp: Any, fname: str, code: _Code) -> list[str]:
    """The single-state function on Python floats; the fast path sits in the function itself."""
    argn, sizes = code.argn, code.sizes
    fast = " or ".join(f"{a}.__class__ is not _nd or {a}.shape != ({sz},)" for a, sz in zip(argn, sizes)) or "False"
    s_lines = [f"def {fname}({', '.join(argn)}):", f"    if {fast}:", f"        return _general({', '.join(argn)})"]
    s_lines += [
        f"    {', '.join(f'_a{i}_{j}' for j in range(sz))}{',' if sz == 1 else ''} = {argn[i]}.tolist()"
        for i, sz in enumerate(sizes)
        if sz
    ]
    s_lines += _values(pp, code.repl, code.reduced, "    ")

    def make(k: int, idx: list[int], shape: tuple[int, ...]) -> tuple[list[str], str]:
        vals = ", ".join(f"_e{c}" for c in idx)
        if not shape:
            return [f"    _r{k} = _float64({vals})"], f"_r{k}"
        reshape = [f"    _r{k}.shape = {shape}"] if len(shape) > 1 else []
        return [f"    _r{k} = _array([{vals}], _f8)", *reshape], f"_r{k}"

    return s_lines + _results(code.spans, code.multi, make)


def _general_source(name: str, argn: list[str], sizes: list[int]) -> list[str]:
    """The general path: conversion, checks, then the single-state code again or the batch code."""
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
    return g_lines


def _batch_source(npp: Any, code: _Code) -> list[str]:
    """The batch function on NumPy arrays (leading axes broadcast between the arguments)."""
    argn = code.argn
    b_lines = [f"def _batch({', '.join(argn)}):"]
    b_lines += [f"    _a{i}_{j} = {argn[i]}[..., {j}]" for i, sz in enumerate(code.sizes) for j in range(sz)]
    b_lines += _values(npp, code.repl, code.reduced, "    ")
    b_lines.append(f"    _shape = _broadcast_shapes({', '.join(f'{a}.shape[:-1]' for a in argn)})")

    def make(k: int, idx: list[int], shape: tuple[int, ...]) -> tuple[list[str], str]:
        fill = [f"    _o{k}[..., {c}] = _e{e}" for c, e in enumerate(idx)]
        return [f"    _o{k} = _empty(_shape + {(len(idx),)})", *fill], f"_o{k}.reshape(_shape + {shape})"

    return b_lines + _results(code.spans, code.multi, make)


def _ident(name: str) -> str:
    s = "".join(c if c.isalnum() or c == "_" else "_" for c in name)
    return s if s and not s[0].isdigit() else "f_" + s


def _numba_single(code: _Code, name: str) -> Callable[..., Any]:
    try:
        import numba
    except ImportError as exc:
        raise InputError("backend: 'numba' needs the numba package, which is not installed") from exc
    pp = _Printer()
    argn = code.argn
    lines = [f"def _single({', '.join(argn)}):"]
    lines += [f"    _a{i}_{j} = {argn[i]}[{j}]" for i, sz in enumerate(code.sizes) for j in range(sz)]
    lines += _values(pp, code.repl, code.reduced, "    ")

    def make(k: int, idx: list[int], shape: tuple[int, ...]) -> tuple[list[str], str]:
        return ([f"    _r{k} = _np.empty({len(idx)})"] + [f"    _r{k}[{c}] = _e{e}" for c, e in enumerate(idx)],
                f"_r{k}.reshape({shape})" if shape else f"_r{k}[0]")

    lines += _results(code.spans, code.multi, make)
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
    Mm, Cm, Nm = _matrix(M, "M"), _matrix(C, "C"), _column(N, "N", n)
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

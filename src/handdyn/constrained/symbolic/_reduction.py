r"""The Lagrange–d'Alembert equations in SymPy for a partition q = (q1, q2) (MLS §6.1), and the spurious terms of
substituting a nonholonomic constraint into the Lagrangian.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import sympy as sp

from ...errors import InputError, RankDeficientError
from .._reduce import ReducedSystem
from ._codegen import generate
from ._constraints import _constraint_matrix, _forces
from ._expressions import _coords, _expr, _maybe, _symbols, is_zero
from ._lagrange import energy_function, lagrange_equations

__all__ = ["Reduction", "lagrange_dalembert", "spurious_terms"]


# --------------------------------------------------------------------------------------------------------------
# Lagrange–d'Alembert reduction and the spurious terms
# --------------------------------------------------------------------------------------------------------------


def _partition(q: list[sp.Symbol], independent: Any, k: int) -> tuple[list[int], list[int]]:
    n = len(q)
    if isinstance(independent, sp.Symbol | int):
        items = [independent]
    elif isinstance(independent, (str, bytes)) or not hasattr(independent, "__iter__"):
        raise InputError(f"independent: expected coordinates (Symbols of q) or indices in [0, {n}), "
                         f"got {independent!r}")
    else:
        items = list(independent)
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
        raise InputError(f"independent: expected n - k = {n - k} independent coordinates, got {len(ind)} ({items}); "
                         f"k = {k} is the number of rows of A")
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

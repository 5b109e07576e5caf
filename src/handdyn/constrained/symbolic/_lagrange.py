r"""Lagrange's equations in SymPy: M, C (Christoffel symbols, MLS (4.22)) and N of a Lagrangian, the energy, and M
built from the kinematics of rigid bodies (MLS (4.19)), with the planar chain of :func:`handdyn.planar_chain`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
import sympy as sp

from ...errors import InputError, ShapeError
from ._expressions import _HALF, _coords, _expr, _matrix, _p2s_term, _sequence, _sympified, _zero_dq, combine_trig

__all__ = [
    "Body",
    "ChainEquations",
    "christoffel_coriolis",
    "energy_function",
    "lagrange_equations",
    "planar_chain_equations",
    "rigid_body_equations",
]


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
    Mm = _matrix(M, "M")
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
    for bi, body in enumerate(_sequence(bodies, "bodies", "handdyn.symbolic.Body")):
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
    if isinstance(lengths, int | np.integer) and not isinstance(lengths, bool):
        n = int(lengths)
        if n < 1:
            raise InputError(f"lengths: expected n >= 1 links, got {n}")
        given_l: list[Any] | None = None
    else:
        given_l = [_sympified(v, "lengths") for v in _sequence(lengths, "lengths", "link lengths, or an integer n")]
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

"""The SymPy layer (handdyn.symbolic): Lagrange's equations, multipliers, Lagrange–d'Alembert, spurious terms,
the Frobenius test, h(q), and the generated NumPy code.

References: SymPy's own ``LagrangesMethod`` (an independent derivation of the equations), Pinocchio's ``crba`` and
handdyn's foundation dynamics for the chain's M, C, N, ``sympy.lambdify`` for the generated code, direct
derivation of the "wrong" substituted-Lagrangian equations for the spurious terms, and hand-derived results.
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
import sympy as sp
from hypothesis import given
from hypothesis import strategies as st
from sympy.physics.mechanics import LagrangesMethod, dynamicsymbols

import handdyn as hd
from handdyn import symbolic as hs
from handdyn.errors import InputError, RankDeficientError, ShapeError

BATCH_SHAPES = [(), (1,), (3, 1, 2, 1)]
t = dynamicsymbols._t


def _to_dynamic(expr, q, dq):  # type: ignore[no-untyped-def]
    """Replace plain symbols q, dq by dynamicsymbols q(t), q(t)' for SymPy's LagrangesMethod."""
    qt = [dynamicsymbols(str(s)) for s in q]
    sub = {**dict(zip(q, qt)), **{v: w.diff(t) for v, w in zip(dq, qt)}}
    return sp.sympify(expr).xreplace(sub), qt


def _lm_solver(LM, qt):  # type: ignore[no-untyped-def]
    """(q, dq) -> (ddq, lam) from LagrangesMethod's mass_matrix_full / forcing_full; lam in handdyn's sign."""
    n = len(qt)
    qd = [v.diff(t) for v in qt]
    f = sp.lambdify([*qt, *qd], [LM.mass_matrix_full, LM.forcing_full], "numpy")

    def solve(q, dq):  # type: ignore[no-untyped-def]
        MM, FF = f(*q, *dq)
        x = np.linalg.solve(np.array(MM, dtype=float), np.array(FF, dtype=float).ravel())
        return x[n : 2 * n], -x[2 * n :]  # LagrangesMethod.rhs() carries -lambda (its mass_matrix is [M | -A^T])

    return solve


# ------------------------------------------------------------------------------------------------- Lagrange


def test_lagrange_equations_against_lagranges_method(rng):  # type: ignore[no-untyped-def]
    """A double pendulum with a sliding pivot (3 dof, gyroscopic-free), from one L: M q'' + C q' + N = forcing."""
    x, a, b, dx, da, db = sp.symbols("x a b dx da db")
    m0, m1, m2, l1, l2, g = 2.0, 1.0, 0.7, 0.8, 0.6, 9.81
    p1 = sp.Matrix([x + l1 * sp.sin(a), -l1 * sp.cos(a)])
    p2 = p1 + sp.Matrix([l2 * sp.sin(b), -l2 * sp.cos(b)])
    q, dq = [x, a, b], [dx, da, db]
    v1, v2 = p1.jacobian(q) * sp.Matrix(dq), p2.jacobian(q) * sp.Matrix(dq)
    L = m0 * dx**2 / 2 + m1 * v1.dot(v1) / 2 + m2 * v2.dot(v2) / 2 - g * (m1 * p1[1] + m2 * p2[1])
    M, C, N = hs.lagrange_equations(L, q, dq)
    Lt, qt = _to_dynamic(L, q, dq)
    LM = LagrangesMethod(Lt, qt)
    LM.form_lagranges_equations()
    fM = sp.lambdify([*qt, *[v.diff(t) for v in qt]], [LM.mass_matrix, LM.forcing], "numpy")
    ours = sp.lambdify([q, dq], [M, C * sp.Matrix(dq) + N], "numpy")
    for _ in range(20):
        qv, dqv = rng.uniform(-2, 2, 3), rng.uniform(-2, 2, 3)
        Ms, fs = fM(*qv, *dqv)
        Mo, bo = ours(qv, dqv)
        np.testing.assert_allclose(Mo, Ms, rtol=0, atol=1e-12)  # double-precision evaluation of the same polynomial
        np.testing.assert_allclose(-np.ravel(bo), np.ravel(fs), rtol=0, atol=1e-11)


def test_christoffel_C_makes_Mdot_minus_2C_skew():
    ce = hs.planar_chain_equations(3)
    Mdot = sp.zeros(3, 3)
    for i in range(3):
        for j in range(3):
            Mdot[i, j] = sum(sp.diff(ce.M[i, j], v) * w for v, w in zip(ce.q, ce.dq))
    S = Mdot - 2 * ce.C
    assert hs.is_zero(S + S.T)


def test_gyroscopic_terms_of_a_charge_in_a_magnetic_field(rng):  # type: ignore[no-untyped-def]
    """L = m v²/2 + (B/2)(x y' − y x'): N = B(−y', x'), i.e. m q'' = B (y', −x') (Lorentz force); and SymPy's."""
    x, y, dx, dy, m, B = sp.symbols("x y dx dy m B")
    L = m * (dx**2 + dy**2) / 2 + B / 2 * (x * dy - y * dx)
    M, C, N = hs.lagrange_equations(L, [x, y], [dx, dy])
    assert M == sp.Matrix([[m, 0], [0, m]]) and C == sp.zeros(2, 2)
    assert sp.simplify(N - sp.Matrix([-B * dy, B * dx])) == sp.zeros(2, 1)
    Lt, qt = _to_dynamic(L.subs({m: 1.3, B: 0.7}), [x, y], [dx, dy])
    LM = LagrangesMethod(Lt, qt)
    LM.form_lagranges_equations()
    fs = sp.lambdify([*qt, *[v.diff(t) for v in qt]], LM.forcing, "numpy")
    for _ in range(5):
        qv, dqv = rng.standard_normal(2), rng.standard_normal(2)
        np.testing.assert_allclose(np.ravel(fs(*qv, *dqv)), [0.7 * dqv[1], -0.7 * dqv[0]], rtol=0, atol=1e-14)


def test_lagrangian_must_be_quadratic_in_dq():
    x, dx = sp.symbols("x dx")
    with pytest.raises(InputError, match=r"L: expected a Lagrangian at most quadratic in the velocities dq"):
        hs.lagrange_equations(dx**4 / 4 - x**2, [x], [dx])


def test_coordinate_errors():
    x, y, dx = sp.symbols("x y dx")
    with pytest.raises(ShapeError, match="q, dq: expected as many velocities as coordinates, got 2 and 1"):
        hs.lagrange_equations(dx**2, [x, y], [dx])
    with pytest.raises(InputError, match="q: expected a list of sympy Symbols, got the element x"):
        hs.lagrange_equations(dx**2, [x + 1], [dx])
    with pytest.raises(InputError, match="q: the symbols must be distinct"):
        hs.lagrange_equations(dx**2, [x, x], [dx, dx])
    with pytest.raises(InputError, match="q, dq: a symbol appears in both"):
        hs.lagrange_equations(dx**2, [x], [x])


def test_energy_function():
    x, dx, m, k = sp.symbols("x dx m k")
    assert sp.expand(hs.energy_function(m * dx**2 / 2 - k * x**2 / 2, [x], [dx]) - (m * dx**2 / 2 + k * x**2 / 2)) == 0


# ------------------------------------------------------------------------------------------------ constraints


def test_pfaffian_errors():
    x, y, dx, dy = sp.symbols("x y dx dy")
    assert hs.pfaffian(x * dx + y * dy, [x, y], [dx, dy]) == sp.Matrix([[x, y]])
    with pytest.raises(InputError, match=r"constraints\[0\]: dx\*\*2 \+ dy is not linear in the velocities dq"):
        hs.pfaffian([dx**2 + dy], [x, y], [dx, dy])
    with pytest.raises(InputError, match=r"constraints\[1\]: .* is not linear in the velocities"):
        hs.pfaffian([dx, sp.sin(dy)], [x, y], [dx, dy])
    with pytest.raises(InputError, match=r"has the term x without velocities"):
        hs.pfaffian([dx + x], [x, y], [dx, dy])
    # the same checks through the high-level functions
    L = (dx**2 + dy**2) / 2
    with pytest.raises(InputError, match="not linear in the velocities"):
        hs.multipliers(L, [x, y], [dx, dy], [dx * dy])
    with pytest.raises(InputError, match="A: the constraint matrix A"):
        hs.multipliers(L, [x, y], [dx, dy], sp.Matrix([[dx, 1]]))
    with pytest.raises(ShapeError, match="A: expected a matrix with n = 2 columns"):
        hs.multipliers(L, [x, y], [dx, dy], [[1, 2, 3]])


def test_pendulum_multiplier_closed_form_and_sympy_sign():
    """λ = m(v² − g y)/(x² + y²) by hand (MLS Example 6.1, with the sign of MLS (6.6)); equals solve_multipliers."""
    mdl = hd.systems.planar_pendulum_symbolic()
    x, y = mdl.q
    dx, dy = mdl.dq
    m, g = sp.Symbol("m", positive=True), sp.Symbol("g", positive=True)
    lam = hs.multipliers(mdl.L, mdl.q, mdl.dq, mdl.A)
    assert sp.simplify(lam[0] - m * (dx**2 + dy**2 - g * y) / (x**2 + y**2)) == 0
    Lt, qt = _to_dynamic(mdl.L, mdl.q, mdl.dq)
    hol, _ = _to_dynamic(mdl.h[0], mdl.q, mdl.dq)
    LM = LagrangesMethod(Lt, qt, hol_coneqs=[hol])
    LM.form_lagranges_equations()
    lam_s = LM.solve_multipliers(sol_type="Matrix")[0]
    back = {**{w: v for v, w in zip(mdl.q, qt)}}
    lam_s = lam_s.xreplace({w.diff(t): v for v, w in zip(mdl.dq, qt)}).xreplace(back)
    assert sp.simplify(lam_s - lam[0]) == 0  # SymPy's solve_multipliers has handdyn's sign


def test_constrained_equations_satisfy_both_equations():
    mdl = hd.systems.rolling_disk_symbolic()
    eq = hs.constrained_equations(mdl.L, mdl.q, mdl.dq, mdl.A, mdl.F)
    dqv = sp.Matrix(mdl.dq)
    res1 = eq.M * eq.ddq + eq.C * dqv + eq.N + eq.A.T * eq.lam - mdl.F
    res2 = eq.A * eq.ddq + eq.Adot * dqv
    assert hs.is_zero(res1) and hs.is_zero(res2)


# --------------------------------------------------------------------------------------------------- Frobenius


@pytest.mark.parametrize(
    ("model", "expected"),
    [
        ("planar_pendulum", True),
        ("four_bar", True),
        ("rolling_disk", False),
        ("knife_edge", False),
        ("rs_integrable", True),
        ("rs_nonintegrable", False),
    ],
)
def test_holonomy_of_the_book_systems(model, expected):  # type: ignore[no-untyped-def]
    S = hd.systems
    mdl = {
        "planar_pendulum": S.planar_pendulum_symbolic,
        "four_bar": S.four_bar_symbolic,
        "rolling_disk": S.rolling_disk_symbolic,
        "knife_edge": S.knife_edge_symbolic,
        "rs_integrable": lambda: S.rs_example_symbolic("integrable"),
        "rs_nonintegrable": S.rs_example_symbolic,
    }[model]()
    assert hs.is_holonomic(mdl.A, mdl.q) is expected


def test_holonomy_more_cases():
    x, y, z, th = sp.symbols("x y z theta")
    # MLS's printed knife-edge form
    assert not hs.is_holonomic(hd.systems.knife_edge_symbolic(form="tan").A, [x, y, th])
    # the nonholonomic integrator dz = y dx (Heisenberg): not integrable; dz = y dx + x dy = d(xy): integrable
    assert not hs.is_holonomic(sp.Matrix([[-y, 0, 1]]), [x, y, z])
    assert hs.is_holonomic(sp.Matrix([[-y, -x, 1]]), [x, y, z])
    # an integrable constraint that needs an integrating factor: (x/y) dx + dy = 0 (circles about the origin)
    assert hs.is_holonomic(sp.Matrix([[x / y, 1]]), [x, y])
    # a dependent (repeated) row does not change the verdict; a 2-row involutive distribution in R^4
    A = sp.Matrix([[-y, 0, 1, 0], [-2 * y, 0, 2, 0]])
    assert not hs.is_holonomic(A, [x, y, z, th])
    assert hs.is_holonomic(sp.Matrix([[1, 0, 0, 0], [0, 1, 0, 0]]), [x, y, z, th])
    with pytest.raises(ShapeError, match="A: expected a matrix with n = 2 columns"):
        hs.is_holonomic(sp.Matrix([[1, 2, 3]]), [x, y])


def test_holonomic_constraint_h():
    S = hd.systems
    pend = S.planar_pendulum_symbolic()
    h = hs.holonomic_constraint(pend.A, pend.q)
    assert h is not None and sp.expand(h[0] - (pend.q[0] ** 2 + pend.q[1] ** 2) / 2) == 0
    fb = S.four_bar_symbolic()
    h = hs.holonomic_constraint(fb.A, fb.q)
    assert h is not None and h.shape == (3, 1)
    assert hs.is_zero(h.jacobian(fb.q) - fb.A)  # dh/dq = A: the same rows
    assert hs.is_zero(h - fb.h - sp.Matrix([0, 0, 2 * sp.pi]))  # = the model's h up to the constant 2 pi
    rs = S.rs_example_symbolic("integrable")
    h = hs.holonomic_constraint(rs.A, rs.q)
    assert h is not None and sp.expand(h[0] - rs.h[0]) == 0
    x, y = sp.symbols("x y")
    h = hs.holonomic_constraint(sp.Matrix([[x / y, 1]]), [x, y])  # needs the integrating factor y
    assert h is not None
    grad = h.jacobian([x, y])
    assert hs.is_zero(grad[0] * 1 - grad[1] * x / y)  # dh is parallel to the row (x/y, 1)
    assert hs.holonomic_constraint(S.rolling_disk_symbolic().A, S.rolling_disk_symbolic().q) is None


def test_is_zero():
    x, y = sp.symbols("x y")
    assert hs.is_zero(sp.sin(x) ** 2 + sp.cos(x) ** 2 - 1)
    assert hs.is_zero(sp.cos(x + y) - sp.cos(x) * sp.cos(y) + sp.sin(x) * sp.sin(y))
    assert not hs.is_zero(sp.sin(x) - x)
    assert not hs.is_zero(x * 1e-12)  # tiny but not zero


# -------------------------------------------------------------------------------------- Lagrange–d'Alembert


def test_rolling_disk_lagrange_dalembert_closed_form():
    """MLS Example 6.2: I_s θ'' = τ_s, (I_r + m ρ²) φ'' = τ_d, ẋ = ρ cos θ φ̇, ẏ = ρ sin θ φ̇."""
    mdl = hd.systems.rolling_disk_symbolic()
    x, y, th, ph = mdl.q
    red = hs.lagrange_dalembert(mdl.L, mdl.q, mdl.dq, mdl.A, [th, ph], mdl.F)
    m, rho, Ir, Is = sp.symbols("m rho I_r I_s", positive=True)
    ts, td = sp.symbols("tau_s tau_d")
    assert sp.simplify(red.M_red - sp.diag(Is, Ir + m * rho**2)) == sp.zeros(2, 2)
    assert red.bias == sp.zeros(2, 1)
    assert red.F_red == sp.Matrix([ts, td])
    assert sp.simplify(red.B - sp.Matrix([[0, rho * sp.cos(th)], [0, rho * sp.sin(th)]])) == sp.zeros(2, 2)
    assert red.q1 == [th, ph] and red.q2 == [x, y]
    acc = red.accelerations(simplify=True)
    assert sp.simplify(acc - sp.Matrix([ts / Is, td / (Ir + m * rho**2)])) == sp.zeros(2, 1)
    eqs = red.equations()
    assert eqs.shape == (2, 1)


def test_lagrange_dalembert_matches_multipliers_on_the_four_bar(rng):  # type: ignore[no-untyped-def]
    """Reduction to the crank angle: its acceleration equals that of the multiplier form (numerically)."""
    fbs = hd.systems.four_bar_symbolic([0.3, 1.0, 0.8, 1.0], [1.0, 1.0, 1.0, 1.0], 9.81)
    red = hs.lagrange_dalembert(fbs.L, fbs.q, fbs.dq, fbs.A, [fbs.q[0]], simplify=False).numeric()
    fb = hd.systems.four_bar()
    q = fb.assemble(rng.uniform(-3, 3, 10))
    dq = fb.velocity(q, rng.standard_normal(10))
    np.testing.assert_allclose(
        hd.constrained.reduced_accelerations(red, q, dq[:, :1]),
        hd.constrained_accelerations(fb, q, dq)[:, :1],
        rtol=1e-9,
    )  # different algebra of the same equations; A2^-1 amplifies round-off ~10x


def test_lagrange_dalembert_errors():
    mdl = hd.systems.rolling_disk_symbolic()
    x, y, th, ph = mdl.q
    with pytest.raises(RankDeficientError, match=r"A2 \(the columns of A for \[theta, phi\]\) is singular"):
        hs.lagrange_dalembert(mdl.L, mdl.q, mdl.dq, mdl.A, [x, y])
    with pytest.raises(RankDeficientError, match=r"det A2 = 0 identically"):
        hs.lagrange_dalembert(mdl.L, mdl.q, mdl.dq, mdl.A, [x, ph])
    with pytest.raises(InputError, match=r"independent: expected n - k = 2 independent coordinates, got 3"):
        hs.lagrange_dalembert(mdl.L, mdl.q, mdl.dq, mdl.A, [x, y, th])
    with pytest.raises(InputError, match="independent: z is not one of the coordinates"):
        hs.lagrange_dalembert(mdl.L, mdl.q, mdl.dq, mdl.A, [th, sp.Symbol("z")])


def test_reduction_numeric_equals_numeric_reduction(rng):  # type: ignore[no-untyped-def]
    mdl = hd.systems.rolling_disk_symbolic(m=1.3, radius=0.4, I_roll=0.11, I_steer=0.05)
    red_s = hs.lagrange_dalembert(mdl.L, mdl.q, mdl.dq, mdl.A, mdl.q[2:]).numeric()
    disk = hd.systems.rolling_disk(m=1.3, radius=0.4, I_roll=0.11, I_steer=0.05)
    red_n = hd.reduce_system(disk, disk.independent)
    q, dq1, F = rng.standard_normal((8, 4)), rng.standard_normal((8, 2)), rng.standard_normal((8, 4))
    np.testing.assert_allclose(
        hd.constrained.reduced_accelerations(red_s, q, dq1, F),
        hd.constrained.reduced_accelerations(red_n, q, dq1, F),
        rtol=0,
        atol=1e-13,
    )
    np.testing.assert_allclose(red_s.velocity_map(q), red_n.velocity_map(q), rtol=0, atol=1e-15)


# ------------------------------------------------------------------------------------------- spurious terms


def _wrong_equations(L, q, dq, A, independent):  # type: ignore[no-untyped-def]
    """Lagrange's equations of L_c = L(q1, dq1, B dq1), derived directly (q2 moves with dq2 = B dq1)."""
    ind = [q.index(s) for s in independent]
    dep = [i for i in range(len(q)) if i not in ind]
    B = -A[:, dep].LUsolve(A[:, ind])
    dq1 = [dq[i] for i in ind]
    dq2 = B * sp.Matrix(dq1)
    Lc = L.xreplace({dq[i]: dq2[r] for r, i in enumerate(dep)})
    dd1 = [sp.Symbol(f"dd{s}") for s in independent]
    qdot = {q[i]: dq[i] for i in ind} | {q[i]: dq2[r] for r, i in enumerate(dep)}

    def ddt(e):  # type: ignore[no-untyped-def]
        return sum(sp.diff(e, v) * w for v, w in qdot.items()) + sum(sp.diff(e, v) * w for v, w in zip(dq1, dd1))

    W = sp.Matrix([ddt(sp.diff(Lc, dq1[i])) - sp.diff(Lc, independent[i]) for i in range(len(ind))])
    return W, dd1


@pytest.mark.parametrize(
    ("a", "vanish"),
    [("integrable", True), ("nonintegrable", False), (("r1**2 * r2", "r1**3 / 3"), True), (("sin(r2)", "r1"), False)],
)
def test_spurious_terms(a, vanish):  # type: ignore[no-untyped-def]
    """S vanishes iff a is a gradient; and (wrong equations) = (Lagrange–d'Alembert) − S, derived independently."""
    mdl = hd.systems.rs_example_symbolic(a if isinstance(a, str) else [sp.sympify(e) for e in a])
    r1, r2, _ = mdl.q
    S = hs.spurious_terms(mdl.L, mdl.q, mdl.dq, mdl.A, [r1, r2])
    assert S.shape == (2, 1)
    assert hs.is_zero(S) is vanish
    W, dd1 = _wrong_equations(mdl.L, mdl.q, mdl.dq, mdl.A, [r1, r2])
    red = hs.lagrange_dalembert(mdl.L, mdl.q, mdl.dq, mdl.A, [r1, r2], simplify=False)
    correct = red.equations(dd1)
    assert hs.is_zero(W - (correct - S))


def test_spurious_terms_mls_formula():
    """MLS: S_i = ∂L/∂ṡ (ȧ_i − Σ_j ∂a_j/∂r_i ṙ_j); for a = (0, r1) this is m3 ṡ (−ṙ2, ṙ1) with ṡ = −r1 ṙ2."""
    mdl = hd.systems.rs_example_symbolic()
    r1, r2, _ = mdl.q
    dr1, dr2, _ = mdl.dq
    m3 = sp.Symbol("m3", positive=True)
    S = hs.spurious_terms(mdl.L, mdl.q, mdl.dq, mdl.A, [r1, r2])
    sdot = -r1 * dr2
    assert sp.expand(S - sp.Matrix([m3 * sdot * (0 - dr2), m3 * sdot * (dr1 - 0)])) == sp.zeros(2, 1)


def test_spurious_terms_errors():
    mdl = hd.systems.rs_example_symbolic()
    r1, r2, s = mdl.q
    with pytest.raises(InputError, match=r"L: depends on the dependent coordinates \[s\]"):
        hs.spurious_terms(mdl.L + s**2, mdl.q, mdl.dq, mdl.A, [r1, r2])
    with pytest.raises(InputError, match=r"A: depends on the dependent coordinates \[s\]"):
        hs.spurious_terms(mdl.L, mdl.q, mdl.dq, sp.Matrix([[s, 0, 1]]), [r1, r2])


# ------------------------------------------------------------------------------------------ planar chains


@pytest.fixture(scope="module")
def chain3() -> tuple[hs.ChainEquations, hd.Chain]:
    L, m, r, I = [0.3, 0.45, 0.25], [1.1, 0.8, 0.6], [0.4, 0.5, 0.6], [0.01, 0.02, 0.005]
    ce = hs.planar_chain_equations(L, m, com_fractions=r, inertias=I, g=9.81)
    return ce, hd.planar_chain(L, m, com_fractions=r, inertias=I)


def test_planar_chain_equations_match_foundation_dynamics(chain3, rng):  # type: ignore[no-untyped-def]
    ce, ch = chain3
    fM, fC, fN = (hs.generate(X, args) for X, args in ((ce.M, [ce.q]), (ce.C, [ce.q, ce.dq]), (ce.N, [ce.q, ce.dq])))
    q, dq = rng.uniform(-3, 3, (10, 3)), rng.uniform(-3, 3, (10, 3))
    M, C, N = hd.dynamics_terms(ch, q, dq)
    np.testing.assert_allclose(fM(q), M, rtol=0, atol=1e-14)  # double precision, entries ~0.5
    np.testing.assert_allclose(fC(q, dq), C, rtol=0, atol=1e-13)
    np.testing.assert_allclose(fN(q, dq), N, rtol=0, atol=1e-13)
    for i in range(3):  # the single-state path
        np.testing.assert_allclose(fM(q[i]), M[i], rtol=0, atol=1e-14)


def test_planar_chain_mass_matrix_against_pinocchio(rng):  # type: ignore[no-untyped-def]
    """The generated M of a 5-link chain equals Pinocchio's crba on the same chain, built programmatically."""
    import pinocchio as pin

    L, m = [0.3, 0.4, 0.5, 0.35, 0.25], [1.0, 1.2, 1.4, 0.9, 0.5]
    ce = hs.planar_chain_equations(L, m, g=9.81)
    fM = hs.generate(ce.M, [ce.q])
    model = pin.Model()
    parent = 0
    for i in range(5):
        placement = pin.SE3(np.eye(3), np.array([L[i - 1] if i else 0.0, 0.0, 0.0]))
        jid = model.addJoint(parent, pin.JointModelRZ(), placement, f"j{i}")
        Iz = m[i] * L[i] ** 2 / 12
        inertia = pin.Inertia(m[i], np.array([L[i] / 2, 0, 0]), np.diag([Iz, Iz, Iz]))
        model.appendBodyToJoint(jid, inertia, pin.SE3.Identity())
        parent = jid
    data = model.createData()
    for _ in range(10):
        q = rng.uniform(-3, 3, 5)
        Mp = pin.crba(model, data, q)
        Mp = np.triu(Mp) + np.triu(Mp, 1).T
        np.testing.assert_allclose(fM(q), Mp, rtol=0, atol=1e-14)


def test_planar_chain_symbolic_lengths_compact():
    """With symbols, M's entries are sums of cos of relative angles only (no absolute angle q1 left)."""
    ce = hs.planar_chain_equations(4)
    assert ce.q[0] not in ce.M.free_symbols
    assert sp.expand(ce.M[3, 3] - sp.Symbol("m4", positive=True) * sp.Symbol("l4", positive=True) ** 2 / 3) == 0


def test_rigid_body_equations_spatial_body(rng):  # type: ignore[no-untyped-def]
    """A spinning top-like body: a rotor about z on a turntable, spatial path (omega, 3x3 inertia) vs by hand."""
    a, b, da, db = sp.symbols("a b da db")
    I1, I3 = 0.2, 0.5
    omega = [0, 0, da + db]  # two coaxial rotations: the body sees a' + b'
    body = hs.Body(1.0, (sp.cos(a), sp.sin(a), 0), sp.diag(I1, I1, I3), omega=omega)
    M, C, _ = hs.rigid_body_equations([a, b], [da, db], [body])
    assert C == sp.zeros(2, 2)  # M is constant
    assert sp.simplify(M - sp.Matrix([[1 + I3, I3], [I3, I3]])) == sp.zeros(2, 2)
    with pytest.raises(InputError, match=r"bodies\[0\]: expected a handdyn.symbolic.Body"):
        hs.rigid_body_equations([a, b], [da, db], ["body"])  # type: ignore[list-item]
    with pytest.raises(InputError, match=r"bodies\[0\].omega: the angular velocity must be linear in dq"):
        hs.rigid_body_equations([a, b], [da, db], [hs.Body(1.0, (a, b, 0), sp.eye(3), omega=[da**2, 0, 0])])


def test_combine_trig():
    a, b = sp.symbols("a b")
    assert hs.combine_trig(sp.sin(a) * sp.sin(a + b) + sp.cos(a) * sp.cos(a + b)) == sp.cos(b)
    e = sp.sin(a) ** 2 * sp.cos(b) + sp.sin(a) * sp.cos(a) * sp.sin(b)
    assert hs.is_zero(hs.combine_trig(e) - e)


# ------------------------------------------------------------------------------------------- code generation


@given(batch=st.sampled_from(BATCH_SHAPES), seed=st.integers(0, 2**31))
def test_generate_matches_lambdify(batch, seed):  # type: ignore[no-untyped-def]
    x, y, z = sp.symbols("x y z")
    E = sp.Matrix([[sp.cos(x) * y + sp.exp(z), sp.sqrt(1 + y**2)], [x**3 / 7, 4]])
    rng = np.random.default_rng(seed)
    f = _GEN["E"]
    ref = sp.lambdify([x, y, z], E, "numpy")
    X = rng.uniform(-2, 2, batch + (3,))
    out = f(X)
    assert out.shape == batch + (2, 2) and out.dtype == np.float64
    for idx in np.ndindex(*batch):
        np.testing.assert_allclose(out[idx], np.array(ref(*X[idx]), dtype=float), rtol=1e-14)


_x, _y, _z = sp.symbols("x y z")
_E = sp.Matrix([[sp.cos(_x) * _y + sp.exp(_z), sp.sqrt(1 + _y**2)], [_x**3 / 7, 4]])
_GEN = {"E": hs.generate(_E, [[_x, _y, _z]])}  # generated once for all hypothesis examples


def test_generate_shapes_params_and_errors():
    x, y, a = sp.symbols("x y a")
    f = hs.generate(a * x * y, [[x], [y]], params={a: 2.0})
    assert f([3.0], [4.0]) == 24.0 and np.shape(f([3.0], [4.0])) == ()
    np.testing.assert_allclose(f(np.ones((2, 1)), np.full((3, 1, 1), 2.0)), np.full((3, 2), 4.0))
    v = hs.generate(sp.Matrix([x, 2 * x]), [[x]])
    np.testing.assert_allclose(v([1.5]), [1.5, 3.0])
    assert "def _batch" in v.source and "_a0_0, = a0.tolist()" in v.source  # type: ignore[attr-defined]
    with pytest.raises(InputError, match=r"expr: free symbols \[a\] are neither arguments nor parameters"):
        hs.generate(a * x, [[x]])
    with pytest.raises(ShapeError, match=r"argument 0 expected shape \(\.\.\., 1\), got \(2, 2\)"):
        v(np.ones((2, 2)))
    with pytest.raises(InputError, match="backend: expected one of"):
        hs.generate(x, [[x]], backend="fortran")
    with pytest.raises(InputError, match="args: a symbol appears in more than one argument"):
        hs.generate(x, [[x], [x]])


def test_generate_several_outputs_share_subexpressions(rng):  # type: ignore[no-untyped-def]
    x, y = sp.symbols("x y")
    A, b = sp.Matrix([[sp.cos(x + y), 1], [0, 2]]), sp.Matrix([sp.cos(x + y) * y])
    f = hs.generate([A, b, x * y], [[x, y]])
    assert f.source.count("cos(") == 2  # type: ignore[attr-defined]  # once per path (single state, batch)
    Am, bm, s = f(np.array([0.3, 0.4]))
    np.testing.assert_allclose(Am, [[np.cos(0.7), 1.0], [0.0, 2.0]], rtol=0, atol=1e-16)
    np.testing.assert_allclose(bm, [np.cos(0.7) * 0.4], rtol=0, atol=1e-16)
    assert s == pytest.approx(0.12, abs=1e-16)
    X = rng.standard_normal((4, 2))
    Ab, bb, sb = f(X)
    assert Ab.shape == (4, 2, 2) and bb.shape == (4, 1) and sb.shape == (4,)
    np.testing.assert_allclose(bb[:, 0], np.cos(X.sum(1)) * X[:, 1], rtol=0, atol=1e-15)


def test_generate_numba_backend():
    pytest.importorskip("numba")
    x, y = sp.symbols("x y")
    f = hs.generate(sp.Matrix([[sp.cos(x), y], [y, x * y]]), [[x, y]], backend="numba")
    np.testing.assert_allclose(f([0.0, 2.0]), [[1.0, 2.0], [2.0, 0.0]], rtol=0, atol=1e-15)
    np.testing.assert_allclose(f(np.zeros((3, 2)))[1], [[1.0, 0.0], [0.0, 0.0]], rtol=0, atol=1e-15)  # batches: NumPy


# -------------------------------------------------------------------------------------------- numeric systems


def test_numeric_system_equals_the_book_pendulum(rng):  # type: ignore[no-untyped-def]
    mdl = hd.systems.planar_pendulum_symbolic(m=1.4, l=0.7, g=9.81)
    sym = mdl.numeric()
    num = hd.systems.planar_pendulum(m=1.4, l=0.7, g=9.81)
    ang = rng.uniform(-3, 3, 20)
    q = 0.7 * np.stack([np.sin(ang), -np.cos(ang)], -1)
    dq = rng.standard_normal(20)[:, None] * np.stack([np.cos(ang), np.sin(ang)], -1)
    for f in (hd.multipliers, hd.constrained_accelerations):
        np.testing.assert_allclose(f(sym, q, dq), f(num, q, dq), rtol=0, atol=1e-12)
    np.testing.assert_allclose(sym.energy(q, dq), num.energy(q, dq), rtol=0, atol=1e-12)
    np.testing.assert_allclose(sym.holonomic(q), num.holonomic(q), rtol=0, atol=1e-15)
    assert sym.holonomic_rows == (0,) and sym.coordinates == ("x", "y") and sym.k == 1


def test_numeric_system_checks_h_against_A():
    x, y, dx, dy = sp.symbols("x y dx dy")
    L = (dx**2 + dy**2) / 2
    with pytest.raises(InputError, match=r"h: the gradient of h\[0\] = .* is not a row of A"):
        hs.numeric_system(L, [x, y], [dx, dy], sp.Matrix([[2 * x, 2 * y]]), h=[(x**2 + y**2 - 1) / 2])
    free = hs.numeric_system(L, [x, y], [dx, dy])  # no constraint: k = 0
    np.testing.assert_allclose(hd.constrained_accelerations(free, [0.0, 0.0], [1.0, 0.0], F=[1.0, 2.0]), [1.0, 2.0])


def test_importing_handdyn_does_not_import_sympy():
    code = "import sys, handdyn, handdyn.systems; assert 'sympy' not in sys.modules; print('ok')"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env)
    assert out.stdout.strip() == "ok"

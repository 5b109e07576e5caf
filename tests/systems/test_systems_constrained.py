"""The book's constrained systems (MLS §6.1) against SymPy mechanics, physics and each other.

Each system is rebuilt with ``sympy.physics.mechanics`` from frames, points and bodies (an independent derivation
of its kinematics, energies and constraints) and solved by ``LagrangesMethod`` with ``hol_coneqs`` /
``nonhol_coneqs`` at 50 random admissible states with random inputs: same accelerations and multipliers.

Sign convention: SymPy's ``eom`` and ``solve_multipliers`` use ``... + A_s^T lam = forcing`` with ``A_s`` the
velocity Jacobian of the constraint equations, as handdyn does; its ``mass_matrix`` is ``[M | -A_s^T]``, so the
multipliers in the solution of ``mass_matrix_full x = forcing_full`` (what ``rhs()`` returns) are ``-lam``. The
tests build the constraints with the same rows as handdyn (checked: ``-LM.lam_coeffs == A``), so λ is compared
one to one.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from sympy.physics.mechanics import (
    LagrangesMethod,
    Lagrangian,
    Particle,
    Point,
    ReferenceFrame,
    RigidBody,
    dynamicsymbols,
    inertia,
)

import handdyn as hd
from handdyn import symbolic as hs
from handdyn.errors import InputError, ShapeError, SingularConfigurationError

S = hd.systems
t = dynamicsymbols._t
NSTATES = 50


class _LM:
    """LagrangesMethod, compiled: (q, dq, inputs) -> (ddq, lam in handdyn's sign, A_s)."""

    def __init__(self, LM: LagrangesMethod, q: list, inputs: list) -> None:  # type: ignore[type-arg]
        LM.form_lagranges_equations()
        self.n = len(q)
        qd = [v.diff(t) for v in q]
        args = [*q, *qd, *inputs]
        self.f = sp.lambdify(args, [LM.mass_matrix_full, LM.forcing_full, -LM.lam_coeffs], "numpy")
        self.LM = LM

    def __call__(self, q, dq, u=()):  # type: ignore[no-untyped-def]
        MM, FF, A = self.f(*q, *dq, *u)
        x = np.linalg.solve(np.array(MM, dtype=float), np.array(FF, dtype=float).ravel())
        n = self.n
        return x[n : 2 * n], -x[2 * n :], np.array(A, dtype=float)


def _compare(system, lm, states, inputs, force):  # type: ignore[no-untyped-def]
    """Accelerations and multipliers of handdyn and SymPy at every state; relative tolerance 1e-9."""
    q, dq = states
    F = np.array([force(qi, ui) for qi, ui in zip(q, inputs)])
    ddq, lam = hd.constrained_dynamics(system, q, dq, F)
    A = system.constraint(q)
    for i in range(q.shape[0]):
        ddq_s, lam_s, A_s = lm(q[i], dq[i], inputs[i])
        np.testing.assert_allclose(A_s, A[i], rtol=0, atol=1e-12)  # the same constraint rows, hence the same lambda
        # two independent derivations evaluated in double precision; the four-bar's KKT matrix has cond ~1e3
        scale = 1.0 + np.abs(ddq_s).max()
        np.testing.assert_allclose(ddq[i], ddq_s, rtol=0, atol=1e-9 * scale)
        np.testing.assert_allclose(lam[i], lam_s, rtol=0, atol=1e-9 * (1.0 + np.abs(lam_s).max()))


# -------------------------------------------------------------------------------------------------- pendulum


def test_pendulum_against_sympy(rng):  # type: ignore[no-untyped-def]
    m, l, g = 1.3, 0.9, 9.81
    pend = S.planar_pendulum(m=m, l=l, g=g)
    x, y = dynamicsymbols("x y")
    fx, fy = sp.symbols("f_x f_y")
    N = ReferenceFrame("N")
    O = Point("O")
    O.set_vel(N, 0)
    P = O.locatenew("P", x * N.x + y * N.y)
    P.set_vel(N, P.pos_from(O).dt(N))
    bob = Particle("bob", P, m)
    bob.potential_energy = m * g * P.pos_from(O).dot(N.y)
    LM = LagrangesMethod(
        Lagrangian(N, bob), [x, y], hol_coneqs=[(x**2 + y**2 - l**2) / 2], forcelist=[(P, fx * N.x + fy * N.y)], frame=N
    )
    lm = _LM(LM, [x, y], [fx, fy])
    ang = rng.uniform(-np.pi, np.pi, NSTATES)
    q = l * np.stack([np.sin(ang), -np.cos(ang)], axis=-1)
    dq = rng.uniform(-3, 3, NSTATES)[:, None] * np.stack([np.cos(ang), np.sin(ang)], axis=-1)
    u = rng.standard_normal((NSTATES, 2))
    _compare(pend, lm, (q, dq), u, lambda q, u: u)
    # SymPy's solve_multipliers (symbolic, at one state) has handdyn's sign; rhs() has the opposite
    op = {x: q[0, 0], y: q[0, 1], x.diff(t): dq[0, 0], y.diff(t): dq[0, 1], fx: 0.0, fy: 0.0}
    lam_sm = float(next(iter(LM.solve_multipliers(op_point=op).values())))
    assert abs(lam_sm - float(hd.multipliers(pend, q[0], dq[0])[0])) < 1e-10
    rhs = LM.rhs().subs(op)
    assert abs(float(rhs[-1]) + lam_sm) < 1e-10


def test_pendulum_tension_physics():
    m, l, g = 2.0, 0.75, 9.81
    pend = S.planar_pendulum(m=m, l=l, g=g)
    assert abs(float(pend.tension([0.0, -l], [0.0, 0.0])) - m * g) < 1e-12  # hanging at rest
    for v in (0.5, 2.0, -3.0):  # bottom of a swing with speed v
        assert abs(float(pend.tension([0.0, -l], [v, 0.0])) - (m * g + m * v**2 / l)) < 1e-12
    assert abs(float(pend.tension([0.0, l], [0.0, 0.0])) + m * g) < 1e-12  # balanced on top: the rod pushes
    assert abs(float(pend.tension([l, 0.0], [0.0, 0.0]))) < 1e-12  # horizontal, at rest: gravity ⊥ rod
    # at the top with speed v the rod pulls only if v^2 / l > g
    assert float(pend.tension([0.0, l], [np.sqrt(2 * g * l), 0.0])) > 0
    # a force pulling the bob outward along the rod adds to the tension
    assert abs(float(pend.tension([0.0, -l], [0.0, 0.0], F=[0.0, -5.0])) - (m * g + 5.0)) < 1e-12
    T = pend.tension(np.zeros((3, 1, 2)) + [0.0, -l], np.zeros((4, 2)))
    assert T.shape == (3, 4)


# ------------------------------------------------------------------------------------------------ rolling disk


def _disk_lm(m, rho, I_roll, I_steer):  # type: ignore[no-untyped-def]
    x, y, th, ph = dynamicsymbols("x y theta phi")
    ts, td = sp.symbols("tau_s tau_d")
    N = ReferenceFrame("N")
    Y = N.orientnew("Y", "Axis", [th, N.z])  # heading
    R = Y.orientnew("R", "Axis", [ph, Y.y])  # rolling about the axle Y.y
    R.set_ang_vel(N, th.diff(t) * N.z + ph.diff(t) * Y.y)
    O = Point("O")
    O.set_vel(N, 0)
    Dc = O.locatenew("Dc", x * N.x + y * N.y + rho * N.z)
    Dc.set_vel(N, x.diff(t) * N.x + y.diff(t) * N.y)
    C = Dc.locatenew("C", -rho * N.z)  # the disk's material point in contact with the ground
    C.v2pt_theory(Dc, N, R)
    disk = RigidBody("disk", Dc, R, m, (inertia(R, I_steer, I_roll, I_steer), Dc))
    cons = [C.vel(N).dot(N.x), C.vel(N).dot(N.y)]  # no slip: ẋ − ρ cos θ φ̇, ẏ − ρ sin θ φ̇
    LM = LagrangesMethod(
        Lagrangian(N, disk), [x, y, th, ph], nonhol_coneqs=cons, forcelist=[(R, ts * N.z + td * Y.y)], frame=N
    )
    return _LM(LM, [x, y, th, ph], [ts, td])


def test_rolling_disk_against_sympy(rng):  # type: ignore[no-untyped-def]
    m, rho = 1.3, 0.45
    disk = S.rolling_disk(m=m, radius=rho)  # uniform disk: I_roll = m rho^2 / 2, I_steer = m rho^2 / 4
    lm = _disk_lm(m, rho, m * rho**2 / 2, m * rho**2 / 4)
    q = rng.uniform(-3, 3, (NSTATES, 4))
    d = rng.uniform(-3, 3, (NSTATES, 2))
    dq = np.stack([rho * np.cos(q[:, 2]) * d[:, 1], rho * np.sin(q[:, 2]) * d[:, 1], d[:, 0], d[:, 1]], axis=-1)
    u = rng.standard_normal((NSTATES, 2))
    _compare(disk, lm, (q, dq), u, lambda q, u: disk.generalized_force(*u))


# ---------------------------------------------------------------------------------------------------- four-bar


def test_four_bar_against_sympy(rng):  # type: ignore[no-untyped-def]
    Ls, ms, g = (0.3, 1.0, 0.8, 1.0), (1.0, 1.4, 0.9, 1.2), 9.81
    fb = S.four_bar(Ls, ms, g)
    qs = dynamicsymbols("theta1:5")
    taus = sp.symbols("tau1:5")
    N = ReferenceFrame("N")
    O = Point("O")
    O.set_vel(N, 0)
    prev, P, bodies, forces = N, O, [], []
    for i in range(4):
        A = prev.orientnew(f"A{i}", "Axis", [qs[i], prev.z])
        A.set_ang_vel(prev, qs[i].diff(t) * prev.z)
        G = P.locatenew(f"G{i}", Ls[i] / 2 * A.x)
        G.v2pt_theory(P, N, A)
        Pn = P.locatenew(f"P{i}", Ls[i] * A.x)
        Pn.v2pt_theory(P, N, A)
        Iz = ms[i] * Ls[i] ** 2 / 12
        body = RigidBody(f"B{i}", G, A, ms[i], (inertia(A, Iz, Iz, Iz), G))
        body.potential_energy = ms[i] * g * G.pos_from(O).dot(N.y)
        bodies.append(body)
        forces += [(A, taus[i] * N.z), (prev, -taus[i] * N.z)]  # joint torque between link i and its parent
        prev, P = A, Pn
    tip = P.pos_from(O)
    hol = [tip.dot(N.x), tip.dot(N.y), sum(qs) - 2 * sp.pi]
    LM = LagrangesMethod(Lagrangian(N, *bodies), list(qs), hol_coneqs=hol, forcelist=forces, frame=N)
    lm = _LM(LM, list(qs), list(taus))
    q = np.concatenate([fb.assemble(rng.uniform(-np.pi, np.pi, NSTATES // 2), b) for b in (1, -1)])
    dq = fb.velocity(q, rng.uniform(-3, 3, q.shape[0]))
    u = rng.standard_normal((q.shape[0], 4))
    _compare(fb, lm, (q, dq), u, lambda q, u: u)


def test_four_bar_against_pinocchio_constrained_dynamics(rng):  # type: ignore[no-untyped-def]
    """Pinocchio's forwardDynamics(model, data, q, v, tau, J, gamma) with its own M and nle, on the same chain.

    Pinocchio takes the constraint drift gamma = Ȧ q̇ and stores lambda_c = −λ (its force is on the right-hand side).
    """
    import pinocchio as pin

    Ls, ms, g = (0.3, 1.0, 0.8, 1.0), (1.0, 1.4, 0.9, 1.2), 9.81
    fb = S.four_bar(Ls, ms, g)
    model = pin.Model()
    parent = 0
    for i in range(4):
        placement = pin.SE3(np.eye(3), np.array([Ls[i - 1] if i else 0.0, 0.0, 0.0]))
        jid = model.addJoint(parent, pin.JointModelRZ(), placement, f"j{i}")
        Iz = ms[i] * Ls[i] ** 2 / 12
        model.appendBodyToJoint(
            jid, pin.Inertia(ms[i], np.array([Ls[i] / 2, 0, 0]), np.diag([Iz] * 3)), pin.SE3.Identity()
        )
        parent = jid
    model.gravity.linear = np.array([0.0, -g, 0.0])
    data = model.createData()
    q = fb.assemble(rng.uniform(-np.pi, np.pi, NSTATES))
    dq = fb.velocity(q, rng.uniform(-3, 3, NSTATES))
    tau = rng.standard_normal((NSTATES, 4))
    ddq, lam = hd.constrained_dynamics(fb, q, dq, tau)
    A, Ad = fb.constraint(q), fb.constraint_dot(q, dq)
    for i in range(NSTATES):
        a = pin.forwardDynamics(model, data, q[i], dq[i], tau[i], A[i], Ad[i] @ dq[i])
        # KKT matrices of condition ~1e3 solved by two different factorisations: 1e-9 relative
        np.testing.assert_allclose(a, ddq[i], rtol=0, atol=1e-9 * (1 + np.abs(a).max()))
        np.testing.assert_allclose(-data.lambda_c, lam[i], rtol=0, atol=1e-9 * (1 + np.abs(lam[i]).max()))


def test_four_bar_dynamics_equal_the_open_chain(rng):  # type: ignore[no-untyped-def]
    """M, C, N of the four-bar are those of hd.planar_chain (foundation, equal to Pinocchio), batched."""
    Ls, ms = (0.3, 1.0, 0.8, 1.0), (1.0, 1.4, 0.9, 1.2)
    fb = S.four_bar(Ls, ms)
    chain = hd.planar_chain(Ls, ms)
    q, dq = rng.uniform(-3, 3, (3, 1, 2, 1, 4)), rng.uniform(-3, 3, (3, 1, 2, 1, 4))
    M, C, N = hd.dynamics_terms(chain, q, dq)
    np.testing.assert_allclose(fb.mass(q), M, rtol=0, atol=1e-13)
    np.testing.assert_allclose(fb.coriolis(q, dq), C, rtol=0, atol=1e-13)
    np.testing.assert_allclose(fb.forces(q, dq), N, rtol=0, atol=1e-13)
    E = fb.energy(q, dq)
    com = hd.chains.link_poses(chain, q)[..., :3, 3]
    V = 9.81 * np.einsum("i,...i->...", np.array(ms), com[..., 1])
    np.testing.assert_allclose(E, 0.5 * np.einsum("...i,...ij,...j->...", dq, M, dq) + V, rtol=0, atol=1e-12)


def test_four_bar_assembly(rng):  # type: ignore[no-untyped-def]
    fb = S.four_bar()
    for branch in (1, -1):
        q = fb.assemble(rng.uniform(-np.pi, np.pi, 20), branch)
        np.testing.assert_allclose(fb.holonomic(q), 0.0, rtol=0, atol=1e-14)
        dq = fb.velocity(q, rng.standard_normal(20))
        np.testing.assert_allclose(np.einsum("tki,ti->tk", fb.constraint(q), dq), 0.0, rtol=0, atol=1e-13)
    with pytest.raises(SingularConfigurationError, match="the loop does not close"):
        S.four_bar((1.0, 0.2, 0.2, 1.0)).assemble(0.0)  # the coupler and rocker cannot reach across 2 m
    with pytest.raises(InputError, match="branch: expected"):
        fb.assemble(0.0, branch=0)


# -------------------------------------------------------------------------------------------------- knife edge


def test_knife_edge_against_sympy(rng):  # type: ignore[no-untyped-def]
    m, I = 1.7, 0.23
    ke = S.knife_edge(m=m, inertia=I)
    x, y, th = dynamicsymbols("x y theta")
    push, tau = sp.symbols("push tau")
    N = ReferenceFrame("N")
    B = N.orientnew("B", "Axis", [th, N.z])
    B.set_ang_vel(N, th.diff(t) * N.z)
    O = Point("O")
    O.set_vel(N, 0)
    P = O.locatenew("P", x * N.x + y * N.y)
    P.set_vel(N, x.diff(t) * N.x + y.diff(t) * N.y)
    blade = RigidBody("blade", P, B, m, (inertia(B, 0, 0, I), P))
    LM = LagrangesMethod(
        Lagrangian(N, blade),
        [x, y, th],
        nonhol_coneqs=[P.vel(N).dot(B.y)],  # no velocity across the blade
        forcelist=[(P, push * B.x), (B, tau * N.z)],
        frame=N,
    )
    lm = _LM(LM, [x, y, th], [push, tau])
    q = rng.uniform(-3, 3, (NSTATES, 3))
    s = rng.uniform(-2, 2, NSTATES)
    dq = np.stack([s * np.cos(q[:, 2]), s * np.sin(q[:, 2]), rng.uniform(-2, 2, NSTATES)], axis=-1)
    u = rng.standard_normal((NSTATES, 2))
    _compare(ke, lm, (q, dq), u, lambda q, u: ke.generalized_force(q, *u))


def test_knife_edge_printed_tan_form(rng):  # type: ignore[no-untyped-def]
    """MLS's ẏ − ẋ tan θ = 0 gives the same motion where cos θ ≠ 0; its multiplier is cos θ times ours."""
    ke = S.knife_edge(m=1.2, inertia=0.4)
    tan = S.knife_edge_symbolic(m=1.2, inertia=0.4, form="tan").numeric()
    q = rng.uniform(-1.2, 1.2, (20, 3))
    s = rng.uniform(-2, 2, 20)
    dq = np.stack([s * np.cos(q[:, 2]), s * np.sin(q[:, 2]), rng.uniform(-2, 2, 20)], axis=-1)
    a, la = hd.constrained_dynamics(ke, q, dq)
    b, lb = hd.constrained_dynamics(tan, q, dq)
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)
    np.testing.assert_allclose(lb[:, 0], np.cos(q[:, 2]) * la[:, 0], rtol=0, atol=1e-12)


# ------------------------------------------------------------------------------------------ the (r, s) example


@pytest.mark.parametrize("preset", ["nonintegrable", "integrable"])
def test_rs_example_against_sympy(preset, rng):  # type: ignore[no-untyped-def]
    ms = (1.1, 0.7, 1.9)
    rs = S.rs_example(preset, ms)
    r1, r2, s = dynamicsymbols("r1 r2 s")
    f1, f2, f3 = sp.symbols("f1:4")
    a = (0, r1) if preset == "nonintegrable" else (r2, r1)
    qd = [v.diff(t) for v in (r1, r2, s)]
    L = sum(mi * v**2 for mi, v in zip(ms, qd)) / 2
    N = ReferenceFrame("N")
    # generalised forces (f1, f2, f3) through a point whose velocity is (r1', r2', s')
    P = Point("P")
    P.set_vel(N, qd[0] * N.x + qd[1] * N.y + qd[2] * N.z)
    LM = LagrangesMethod(
        L,
        [r1, r2, s],
        nonhol_coneqs=[qd[2] + a[0] * qd[0] + a[1] * qd[1]],
        forcelist=[(P, f1 * N.x + f2 * N.y + f3 * N.z)],
        frame=N,
    )
    lm = _LM(LM, [r1, r2, s], [f1, f2, f3])
    q = rng.uniform(-2, 2, (NSTATES, 3))
    dr = rng.uniform(-2, 2, (NSTATES, 2))
    av = np.stack([np.zeros(NSTATES), q[:, 0]] if preset == "nonintegrable" else [q[:, 1], q[:, 0]], axis=-1)
    dq = np.concatenate([dr, -np.sum(av * dr, axis=-1, keepdims=True)], axis=-1)
    u = rng.standard_normal((NSTATES, 3))
    _compare(rs, lm, (q, dq), u, lambda q, u: u)


def test_rs_example_custom_a_and_errors(rng):  # type: ignore[no-untyped-def]
    """Callables (a, da) equal the preset they describe."""
    custom = S.rs_example(
        (
            lambda r: np.stack([r[..., 1], r[..., 0]], -1),
            lambda r: np.broadcast_to([[0.0, 1.0], [1.0, 0.0]], r.shape[:-1] + (2, 2)),
        )
    )
    preset = S.rs_example("integrable")
    q, dq = rng.standard_normal((5, 3)), rng.standard_normal((5, 3))
    np.testing.assert_allclose(hd.constrained_accelerations(custom, q, dq), hd.constrained_accelerations(preset, q, dq))
    with pytest.raises(InputError, match="a: expected one of"):
        S.rs_example("curly")
    with pytest.raises(InputError, match="a: expected a pair of callables"):
        S.rs_example((1, 2))
    with pytest.raises(InputError, match="a: expected one of"):
        S.rs_example_symbolic("curly")


# --------------------------------------------------------------------------------------- symbolic <-> numeric


@pytest.mark.parametrize(
    ("numeric", "symbolic", "states"),
    [
        (lambda: S.rolling_disk(1.2, 0.3, 0.07, 0.03), lambda: S.rolling_disk_symbolic(1.2, 0.3, 0.07, 0.03), "free"),
        (lambda: S.knife_edge(0.9, 0.2), lambda: S.knife_edge_symbolic(0.9, 0.2), "free"),
        (lambda: S.rs_example("nonintegrable", (1, 2, 3)), lambda: S.rs_example_symbolic(masses=(1, 2, 3)), "free"),
        (lambda: S.four_bar(), lambda: S.four_bar_symbolic((0.3, 1.0, 0.8, 1.0), (1, 1, 1, 1), 9.81), "four_bar"),
    ],
    ids=["disk", "knife", "rs", "four-bar"],
)
def test_symbolic_models_equal_the_numeric_systems(numeric, symbolic, states, rng):  # type: ignore[no-untyped-def]
    """The book systems' hand-written NumPy code equals the code generated from their SymPy models."""
    num = numeric()
    sym = symbolic().numeric()
    if states == "four_bar":
        q = num.assemble(rng.uniform(-3, 3, 10))
        dq = num.velocity(q, rng.standard_normal(10))
    else:
        q, dq = rng.uniform(-2, 2, (10, num.n)), rng.uniform(-2, 2, (10, num.n))  # the formulas hold off-manifold
    F = rng.standard_normal((10, num.n))
    for f in (hd.multipliers, hd.constrained_accelerations):
        np.testing.assert_allclose(f(sym, q, dq, F), f(num, q, dq, F), rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(sym.energy(q, dq), num.energy(q, dq), rtol=0, atol=1e-12)


def test_symbolic_h_equals_numeric_h(rng):  # type: ignore[no-untyped-def]
    for num, mdl in [
        (S.planar_pendulum(l=0.8), S.planar_pendulum_symbolic(l=0.8)),
        (S.four_bar(), S.four_bar_symbolic((0.3, 1.0, 0.8, 1.0))),
        (S.rs_example("integrable"), S.rs_example_symbolic("integrable")),
    ]:
        f = hs.generate(mdl.h, [mdl.q])
        q = rng.uniform(-2, 2, (5, num.n))
        np.testing.assert_allclose(f(q), num.holonomic(q), rtol=0, atol=1e-13)


def test_system_parameter_errors():
    with pytest.raises(InputError, match="m: expected a positive number, got -1"):
        S.planar_pendulum(m=-1.0)
    with pytest.raises(InputError, match="g: expected a non-negative number"):
        S.planar_pendulum(g=float("nan"))
    with pytest.raises(InputError, match="radius: expected a positive number"):
        S.rolling_disk(radius=0.0)
    with pytest.raises(ShapeError, match=r"lengths: expected shape \(4,\)"):
        S.four_bar(lengths=(1.0, 1.0, 1.0))
    with pytest.raises(InputError, match="lengths, masses: expected positive values"):
        S.four_bar(masses=(1.0, -1.0, 1.0, 1.0))
    with pytest.raises(InputError, match="inertia: expected a positive number"):
        S.knife_edge(inertia=-0.1)
    with pytest.raises(InputError, match="form: expected 'regular' or 'tan'"):
        S.knife_edge_symbolic(form="cot")
    assert "RollingDisk('rolling disk', n=4, k=2)" == repr(S.rolling_disk())


def test_systems_constrained_public_module_exports_every_system() -> None:
    from handdyn.systems import constrained as C

    names = {"FourBar", "KnifeEdge", "PlanarPendulum", "RollingDisk"}
    for base in ("four_bar", "knife_edge", "planar_pendulum", "rolling_disk", "rs_example"):
        names |= {base, f"{base}_symbolic"}
    assert set(C.__all__) == names
    for name in names:
        assert getattr(S, name) is getattr(C, name)

"""Simulation of constrained systems: conservation laws, stabilisation, integrator order, the pendulum's tension.

References are physical laws (energy conservation of passive systems; the tension of a pendulum from energy
conservation and the centripetal acceleration, not from the multiplier formula), the order of the classical
Runge–Kutta method, and the equivalence of the multiplier and Lagrange–d'Alembert forms of the rolling disk.
"""

from __future__ import annotations

import numpy as np
import pytest

import handdyn as hd
from handdyn.errors import ConstraintViolationError, InputError

TIGHT = {"rtol": 1e-10, "atol": 1e-12}


@pytest.fixture(scope="module")
def swing() -> tuple[hd.systems.PlanarPendulum, hd.constrained.SimulationResult, float]:
    m, l, g, a0 = 1.7, 0.9, 9.81, 1.2
    pend = hd.systems.planar_pendulum(m=m, l=l, g=g)
    q0 = np.array([l * np.sin(a0), -l * np.cos(a0)])
    return pend, hd.simulate(pend, q0, np.zeros(2), 10.0, **TIGHT), a0


def test_pendulum_energy_is_conserved(swing):  # type: ignore[no-untyped-def]
    _, res, _ = swing
    assert res.energy_drift < 1e-8  # the bound for a tight integrator
    assert res.t.shape == (501,) and res.q.shape == (501, 2) and res.lam.shape == (501, 1)


def test_pendulum_tension_over_a_swing_is_physical(swing):  # type: ignore[no-untyped-def]
    """T = m v²/l + m g cos α, with v² = 2 g (y0 − y) from energy conservation (y0 the release height)."""
    pend, res, a0 = swing
    m, l, g = pend.m, pend.l, pend.g
    y0 = -l * np.cos(a0)
    y = res.q[:, 1]
    T_phys = m * 2 * g * (y0 - y) / l - m * g * y / l  # cos α = −y/l
    T = pend.tension(res.q, res.dq)
    np.testing.assert_allclose(T, T_phys, rtol=0, atol=1e-6)  # integration error ~1e-9 in q and dq, times m g / l ~ 20
    np.testing.assert_allclose(T, res.lam[:, 0] * l, rtol=0, atol=1e-6)
    # the swing passes through the bottom at the largest tension, m g (3 - 2 cos a0)
    assert abs(T.max() - m * g * (3 - 2 * np.cos(a0))) < 1e-3 * m * g  # sampled at 50 Hz: near, not at, the bottom


def test_four_bar_energy_and_drift():
    fb = hd.systems.four_bar()
    q0 = fb.assemble(0.3)
    res = hd.simulate(fb, q0, fb.velocity(q0, 2.0), 10.0, **TIGHT)
    assert res.energy_drift < 1e-8
    # unstabilised, the constraints drift only by the integration error
    assert res.max_position_residual < 1e-7 and res.max_velocity_residual < 1e-7


def test_passive_rolling_disk_and_knife_edge_conserve_energy():
    disk = hd.systems.rolling_disk(m=1.2, radius=0.4)
    q0 = np.array([0.0, 0.0, 0.3, 0.0])
    dq0 = np.array([0.4 * np.cos(0.3) * 2.0, 0.4 * np.sin(0.3) * 2.0, 0.7, 2.0])
    res = hd.simulate(disk, q0, dq0, 10.0, **TIGHT)
    assert res.energy_drift < 1e-8
    assert res.position_residual is None and res.max_velocity_residual < 1e-9
    # a passive disk spins at constant rates and rolls on a circle of radius rho phi' / theta'
    np.testing.assert_allclose(res.dq[:, 2:], np.broadcast_to(dq0[2:], (501, 2)), rtol=0, atol=1e-9)
    R = 0.4 * 2.0 / 0.7
    centre = np.array([-R * np.sin(0.3), R * np.cos(0.3)])
    np.testing.assert_allclose(np.linalg.norm(res.q[:, :2] - centre, axis=1), R, rtol=0, atol=1e-8)
    ke = hd.systems.knife_edge(m=2.0, inertia=0.3)
    res = hd.simulate(ke, [0.0, 0.0, 0.5], [np.cos(0.5), np.sin(0.5), 1.1], 10.0, **TIGHT)
    assert res.energy_drift < 1e-8


@pytest.mark.parametrize(
    ("stabilization", "extra"),
    [("projection", {}), ("baumgarte", {"baumgarte": (20.0, 20.0)}), ("baumgarte+projection", {})],
)
def test_stabilised_residuals_stay_below_1e_9(stabilization, extra):  # type: ignore[no-untyped-def]
    pend = hd.systems.planar_pendulum(m=1.0, l=1.0)
    q0 = np.array([np.sin(1.0), -np.cos(1.0)])
    res = hd.simulate(pend, q0, np.zeros(2), 10.0, stabilization=stabilization, **TIGHT, **extra)
    assert res.max_position_residual < 1e-9
    assert res.max_velocity_residual < 1e-9
    assert res.energy_drift < 1e-8


def test_four_bar_projection_fixed_step():
    fb = hd.systems.four_bar()
    q0 = fb.assemble(-0.5)
    res = hd.simulate(fb, q0, fb.velocity(q0, 1.0), 1.0, method="rk4", dt=2e-3, stabilization="projection")
    assert res.t.shape == (501,)
    assert res.max_position_residual < 1e-9 and res.max_velocity_residual < 1e-9


def test_baumgarte_suppresses_drift_of_a_loose_integrator():
    """With rtol = 1e-5 the drift of h grows; Baumgarte's feedback keeps it orders of magnitude smaller."""
    pend = hd.systems.planar_pendulum()
    q0 = np.array([np.sin(1.0), -np.cos(1.0)])
    loose = {"rtol": 1e-5, "atol": 1e-7, "method": "RK45"}
    free = hd.simulate(pend, q0, np.zeros(2), 20.0, **loose)
    stab = hd.simulate(pend, q0, np.zeros(2), 20.0, stabilization="baumgarte", **loose)
    assert free.max_position_residual > 1e-5  # the drift is real
    assert stab.max_position_residual < 1e-2 * free.max_position_residual


def test_rk4_is_fourth_order():
    """Halving the step divides the error at t = 2 s by ~2⁴ = 16 (reference: DOP853 at rtol 1e-12)."""
    pend = hd.systems.planar_pendulum()
    q0 = np.array([np.sin(1.0), -np.cos(1.0)])
    ref = hd.simulate(pend, q0, np.zeros(2), 2.0, rtol=1e-12, atol=1e-14, samples=2)
    errs = []
    for dt in (0.02, 0.01):
        r = hd.simulate(pend, q0, np.zeros(2), 2.0, method="rk4", dt=dt)
        errs.append(np.abs(r.q[-1] - ref.q[-1]).max())
    assert 12 < errs[0] / errs[1] < 20


def test_rolling_disk_reduction_gives_the_same_motion():
    """Lagrange–d'Alembert (numeric reduction) and multipliers integrate to the same trajectory, with torques."""
    disk = hd.systems.rolling_disk(m=1.0, radius=0.5)
    q0 = np.array([0.1, -0.2, 0.3, 0.0])
    dq0 = np.array([0.5 * np.cos(0.3) * 2.0, 0.5 * np.sin(0.3) * 2.0, 0.5, 2.0])

    def torques(t, q, dq):  # type: ignore[no-untyped-def]
        return disk.generalized_force(steer=0.1 * np.sin(2 * t), drive=0.2 - 0.05 * t)

    full = hd.simulate(disk, q0, dq0, 5.0, F=torques, **TIGHT)
    red = hd.simulate(hd.reduce_system(disk, disk.independent), q0, dq0, 5.0, F=torques, **TIGHT)
    np.testing.assert_allclose(red.q, full.q, rtol=0, atol=1e-8)  # two integrations of 1e-10 accuracy
    np.testing.assert_allclose(red.dq, full.dq, rtol=0, atol=1e-8)
    assert red.lam is None and red.velocity_residual is None
    # the symbolic Lagrange-d'Alembert equations, compiled, integrate to the same motion too
    from handdyn import symbolic as hs

    mdl = hd.systems.rolling_disk_symbolic(disk.m, disk.radius, disk.I_roll, disk.I_steer)
    sym = hs.lagrange_dalembert(mdl.L, mdl.q, mdl.dq, mdl.A, mdl.q[2:]).numeric()
    red_s = hd.simulate(sym, q0, dq0[2:], 5.0, F=torques, **TIGHT)  # dq0 may also be given as q1'
    np.testing.assert_allclose(red_s.q, full.q, rtol=0, atol=1e-8)
    np.testing.assert_allclose(red_s.energy, full.energy, rtol=0, atol=1e-8)
    # closed form of the reduced equations: I_s theta'' = tau_s, (I_r + m rho^2) phi'' = tau_d
    t = full.t
    phi_dot = 2.0 + (0.2 * t - 0.025 * t**2) / (disk.I_roll + disk.m * disk.radius**2)
    np.testing.assert_allclose(full.dq[:, 3], phi_dot, rtol=0, atol=1e-8)


def test_result_object_and_reprs(swing):  # type: ignore[no-untyped-def]
    _, res, _ = swing
    assert "SimulationResult(T=501" in repr(res)
    assert res.method == "DOP853" and res.stabilization is None and res.nfev > 0
    disk = hd.systems.rolling_disk()
    r = hd.simulate(disk, np.zeros(4), np.zeros(4), 0.1, samples=3)
    with pytest.raises(InputError, match="has no holonomic constraint"):
        r.max_position_residual
    with pytest.raises(InputError, match=r"E\(0\) = 0"):
        r.energy_drift


def test_simulate_bad_inputs():
    pend = hd.systems.planar_pendulum()
    q0, dq0 = np.array([0.0, -1.0]), np.zeros(2)
    with pytest.raises(ConstraintViolationError, match=r"q0: violates the holonomic constraint, \|h\(q0\)\|"):
        hd.simulate(pend, [0.0, -1.1], dq0, 1.0)
    with pytest.raises(ConstraintViolationError, match=r"dq0: violates the velocity constraint"):
        hd.simulate(pend, q0, [0.0, 1.0], 1.0)
    with pytest.raises(InputError, match="stabilization: expected one of"):
        hd.simulate(pend, q0, dq0, 1.0, stabilization="magic")
    with pytest.raises(InputError, match="dt: method 'rk4' is fixed-step and needs a positive step"):
        hd.simulate(pend, q0, dq0, 1.0, method="rk4")
    with pytest.raises(InputError, match="dt: only used by the fixed-step methods"):
        hd.simulate(pend, q0, dq0, 1.0, dt=0.1)
    with pytest.raises(InputError, match="t_final: expected a positive time"):
        hd.simulate(pend, q0, dq0, -1.0)
    with pytest.raises(InputError, match="t_eval: expected increasing times"):
        hd.simulate(pend, q0, dq0, 1.0, t_eval=[0.0, 0.5, 0.4, 1.0])
    with pytest.raises(InputError, match=r"q0, dq0: expected one initial state"):
        hd.simulate(pend, np.zeros((2, 2)), np.zeros((2, 2)), 1.0)
    with pytest.raises(InputError, match=r"F: expected shape \(2,\)"):
        hd.simulate(pend, q0, dq0, 1.0, F=[1.0, 2.0, 3.0])
    with pytest.raises(InputError, match=r"F\(t, q, dq\): expected shape \(2,\)"):
        hd.simulate(pend, q0, dq0, 1.0, F=lambda t, q, dq: np.zeros(3))
    with pytest.raises(InputError, match="system: expected a ConstrainedSystem or ReducedSystem"):
        hd.simulate("pendulum", q0, dq0, 1.0)  # type: ignore[arg-type]
    disk = hd.systems.rolling_disk()
    red = hd.reduce_system(disk, disk.independent)
    with pytest.raises(ConstraintViolationError, match="not an admissible velocity"):
        hd.simulate(red, np.zeros(4), [1.0, 0.0, 0.0, 0.0], 1.0)
    with pytest.raises(InputError, match=r"dq0: expected shape \(4,\) \(full velocity\) or \(2,\)"):
        hd.simulate(red, np.zeros(4), [1.0, 0.0, 0.0], 1.0)
    with pytest.raises(InputError, match="a reduced system satisfies its constraints"):
        hd.simulate(red, np.zeros(4), np.zeros(2), 1.0, stabilization="projection")


def test_constant_force_and_t_eval():
    """A pendulum pushed by a constant horizontal force settles about atan(F/(m g)); t_eval is honoured."""
    pend = hd.systems.planar_pendulum()
    te = np.linspace(0.0, 1.0, 11)
    res = hd.simulate(pend, [0.0, -1.0], [0.0, 0.0], 1.0, F=[1.0, 0.0], t_eval=te, **TIGHT)
    np.testing.assert_array_equal(res.t, te)
    # the initial acceleration is F/m horizontally (the rod is vertical): x(t) ~ t²/2 for small t
    assert abs(res.q[1, 0] - 0.5 * 0.1**2) < 1e-4

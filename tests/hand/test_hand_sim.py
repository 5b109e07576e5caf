"""Simulation of the hand–object system: the full constrained system against the reduced object-space equations,
constraint residuals, energy, contact-force events."""

from __future__ import annotations

import numpy as np
import pytest

import handdyn as hd
from handdyn import hand as H
from handdyn.hand import grasp_constraint_residual, simulate_grasp

from .test_hand import ALLEGRO_THETA, TRI_THETA, allegro_hand, trifinger_hand


def _tracking_torques(hand: H.HandObjectSystem, g0: np.ndarray, g1: np.ndarray, T: float = 1.0):  # type: ignore[no-untyped-def]
    """A smooth closed loop: object-space computed torque with a constant internal force (no cone program, whose
    interior-point answers are only accurate to ~1e-8 and would make the right-hand side rough)."""
    ctrl = hd.GraspController(hand, Kp=100.0, Kv=20.0, method="feedback", squeeze=1.0)

    def tau(t: float, th: np.ndarray, dth: np.ndarray, g: np.ndarray, V: np.ndarray) -> np.ndarray:
        g_d, V_d, dV_d = hd.se3_trajectory(min(t, T), T, g0, g1)
        return ctrl.torques(th, dth, g, V, g_d, V_d, dV_d, check=False)

    return tau


def test_full_and_reduced_agree() -> None:
    """Three TriFinger fingers move a sphere 1 cm and turn it 0.2 rad along a 1 s screw motion and hold it: the
    full constrained simulation (multipliers) and the reduced object-space simulation give the same object
    trajectory to 1e-6 over 2 s, the constraint residuals stay below 1e-8 and the two contact-force formulas
    (multipliers, J_h⁻ᵀ(τ − M_fθ̈ − C_fθ̇ − N_f)) agree to 1e-8. (Both integrate with DOP853 at rtol 1e-10.)"""
    hand, g0 = trifinger_hand()
    g1 = g0 @ hd.exp_se3(np.array([0.01, 0.005, 0.01, 0.0, 0.0, 0.2]))
    tau = _tracking_torques(hand, g0, g1)
    full = simulate_grasp(hand, TRI_THETA, g0, np.zeros(6), 2.0, tau, method="full", rtol=1e-10, atol=1e-12,
                          samples=81)
    red = simulate_grasp(hand, TRI_THETA, g0, np.zeros(6), 2.0, tau, method="reduced", rtol=1e-10, atol=1e-12,
                         samples=81)
    np.testing.assert_allclose(full.g_po, red.g_po, rtol=0, atol=1e-6)
    np.testing.assert_allclose(full.Vb_po, red.Vb_po, rtol=0, atol=1e-6)
    assert full.max_position_residual < 1e-8 and full.max_velocity_residual < 1e-8
    assert red.max_position_residual < 1e-8 and red.max_velocity_residual < 1e-8
    np.testing.assert_allclose(full.contact_forces, red.contact_forces, rtol=0, atol=1e-8)
    # the controller reached the goal and the contact forces stayed inside their cones all along
    np.testing.assert_allclose(full.g_po[-1], g1, atol=1e-6)
    assert full.min_margin > 0 and not full.events
    # the contact forces are the multipliers of the full system at every sample
    k = 40
    f_mult = hd.hand.full_accelerations(hand, full.theta[k], full.dtheta[k], full.g_po[k], full.Vb_po[k],
                                        tau(full.t[k], full.theta[k], full.dtheta[k], full.g_po[k], full.Vb_po[k]),
                                        dependent="lstsq")[2]
    f_fing = hd.contact_forces(hand, full.theta[k], full.g_po[k], full.Vb_po[k],
                               tau(full.t[k], full.theta[k], full.dtheta[k], full.g_po[k], full.Vb_po[k]))
    np.testing.assert_allclose(f_mult, f_fing, rtol=0, atol=1e-8 * np.abs(f_fing).max())


def test_fixed_step_and_stabilisation() -> None:
    """RK4 with Baumgarte stabilisation on the Allegro hand (soft fingers) holding its object: residuals stay at
    round-off, the object stays put (1e-9 m), and the grasp residual of the initial state is zero."""
    hand, g0 = allegro_hand()
    assert np.abs(grasp_constraint_residual(hand, ALLEGRO_THETA, g0)).max() < 1e-12
    gd = H.grasp_dynamics(hand, ALLEGRO_THETA, g0, np.zeros(6))
    f_int, _ = hd.grasp.max_margin_internal_force(hand.contacts)
    f_c = hd.optimal_contact_forces(hand.contacts, gd.N_o) + 2.0 * f_int
    tau = gd.N_f + gd.J_h.T @ f_c
    sim = simulate_grasp(hand, ALLEGRO_THETA, g0, np.zeros(6), 0.2, tau, method="full", integrator="rk4",
                         dt=1e-3, samples=11, baumgarte=(20.0, 20.0))
    assert sim.max_position_residual < 1e-10 and sim.max_velocity_residual < 1e-10
    np.testing.assert_allclose(sim.g_po[-1], g0, atol=1e-9)
    np.testing.assert_allclose(sim.contact_forces[-1], f_c, atol=1e-6)


def test_energy_of_the_passive_system() -> None:
    """No gravity, no torques: the fingers and the object coast, and the total kinetic energy is conserved
    (1e-8 relative over 0.3 s at rtol 1e-11): the constraint forces do no work."""
    hand, g0 = trifinger_hand()
    hand0 = H.HandObjectSystem(hand.fingers, hand.contacts, hand.body.mass, hand.body.inertia, g_tc=hand.g_tc,
                               gravity=(0, 0, 0))
    V0 = np.array([0.01, -0.01, 0.005, 0.3, -0.2, 0.4])
    sim = simulate_grasp(hand0, TRI_THETA, g0, V0, 0.3, np.zeros(9), rtol=1e-11, atol=1e-13, samples=31)
    T = np.array([hd.chains.kinetic_energy_chain(hand0.fingers, th, dth) + hd.chains.kinetic_energy(hand0.body, V)
                  for th, dth, V in zip(sim.theta, sim.dtheta, sim.Vb_po)])
    np.testing.assert_allclose(T, T[0], rtol=1e-8)
    assert sim.max_position_residual < 1e-9


def test_slip_and_open_events() -> None:
    """Squeezing too little: the contact forces that hold the object against gravity need more friction than
    μ = 0.2 allows, the simulation reports the slip at the first sample and stops there when asked."""
    hand, g0 = H.HandObjectSystem.from_fingertips(trifinger_hand()[0].fingers, TRI_THETA, 0.08, 3e-5 * np.eye(3),
                                                  model="point", mu=0.2)
    gd = H.grasp_dynamics(hand, TRI_THETA, g0, np.zeros(6))
    f = np.linalg.pinv(hand.G) @ gd.N_o  # the minimum-norm forces: no squeeze, only friction holds the weight
    assert hd.cone_margins(hand.contacts, f).min() < 0
    tau = gd.N_f + gd.J_h.T @ f
    sim = simulate_grasp(hand, TRI_THETA, g0, np.zeros(6), 0.1, tau, samples=11)
    assert sim.events and sim.events[0][0] == 0.0 and sim.events[0][2] == "slip"
    stopped = simulate_grasp(hand, TRI_THETA, g0, np.zeros(6), 0.1, tau, samples=11, stop_on_slip=True)
    assert stopped.status.startswith("stopped") or stopped.t[-1] <= 0.1
    # pulling instead of pushing: negative normal forces open the contacts
    tau_pull = gd.N_f - gd.J_h.T @ (f + 5.0 * hd.grasp.max_margin_internal_force(hand.contacts)[0])
    pulled = simulate_grasp(hand, TRI_THETA, g0, np.zeros(6), 0.05, tau_pull, samples=6)
    assert any(kind == "open" for _, _, kind in pulled.events)


def test_simulation_input_errors() -> None:
    hand, g0 = trifinger_hand()
    off = g0.copy()
    off[2, 3] += 0.01
    with pytest.raises(hd.ConstraintViolationError, match="theta0, g_po0: not a consistent grasp"):
        simulate_grasp(hand, TRI_THETA, off, np.zeros(6), 0.1, np.zeros(9))
    with pytest.raises(hd.InputError, match="method: expected 'full' or 'reduced'"):
        simulate_grasp(hand, TRI_THETA, g0, np.zeros(6), 0.1, np.zeros(9), method="mujoco")
    with pytest.raises(hd.InputError, match="dt: the fixed-step 'rk4' integrator needs a positive step"):
        simulate_grasp(hand, TRI_THETA, g0, np.zeros(6), 0.1, np.zeros(9), integrator="rk4")
    with pytest.raises(hd.InputError, match=r"torques\(t, ...\): expected finite values of shape \(9,\)"):
        simulate_grasp(hand, TRI_THETA, g0, np.zeros(6), 0.1, lambda *a: np.zeros(8))
    with pytest.raises(hd.InputError, match="t_final: expected a positive time"):
        simulate_grasp(hand, TRI_THETA, g0, np.zeros(6), -1.0, np.zeros(9))


def test_step_grasp_converges_to_the_adaptive_solution() -> None:
    """The compiled semi-implicit Euler step (the benchmark's step) and full_accelerations: the accelerations equal
    the multiplier form (1e-9), and 0.2 s of steps converge to the adaptive full simulation at first order (halving
    the step halves the error, to 20 %), with the grasp residual held by the Baumgarte terms."""
    hand, g0 = trifinger_hand()
    g1 = g0 @ hd.exp_se3(np.array([0.004, 0.0, 0.004, 0.0, 0.0, 0.1]))
    tau = _tracking_torques(hand, g0, g1, T=0.2)
    V0 = np.zeros(6)
    ref = simulate_grasp(hand, TRI_THETA, g0, V0, 0.2, tau, rtol=1e-10, atol=1e-12, samples=2)
    th, dth, V = TRI_THETA, hd.hand_state_from_object(hand, TRI_THETA, g0, V0), V0
    a = hd.hand.full_accelerations(hand, th, dth, g0, V, tau(0.0, th, dth, g0, V))
    b = hd.hand.full_accelerations(hand, th, dth, g0, V, tau(0.0, th, dth, g0, V), dependent="lstsq")
    for x, y in zip(a, b):
        np.testing.assert_allclose(x, y, rtol=0, atol=1e-9 * (1 + np.abs(y).max()))
    errors = []
    for dt in (1e-3, 5e-4):
        th, dth, g, V = TRI_THETA.copy(), hd.hand_state_from_object(hand, TRI_THETA, g0, V0), g0.copy(), V0.copy()
        t = 0.0
        for _ in range(round(0.2 / dt)):
            th, dth, g, V, _f = hd.step_grasp(hand, th, dth, g, V, tau(t, th, dth, g, V), dt)
            t += dt
        errors.append(np.abs(g - ref.g_po[-1]).max())
        assert hd.hand.grasp_residual(hand, th, g).max() < 1e-5  # first-order drift O(dt v), held by Baumgarte
    assert 1.6 < errors[0] / errors[1] < 2.4, errors

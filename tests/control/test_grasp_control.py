"""Object-trajectory tracking with internal-force regulation (MLS 6.5.1) on the handdyn hand–object model."""

from __future__ import annotations

import numpy as np
import pytest

import handdyn as hd
from handdyn import hand as H
from handdyn.hand import simulate_grasp

from ..hand.test_hand import ALLEGRO_THETA, TRI_THETA, allegro_hand, trifinger_hand


def _within_cones(hand: H.HandObjectSystem, f: np.ndarray, margin: float, tol: float = 1e-7) -> bool:
    """‖(f1, f2)‖ ≤ (1 − margin) μ f3 and, for soft fingers, |f4| ≤ (1 − margin) γ f3, for every contact."""
    ok = True
    for i, c in enumerate(hand.contacts):
        fi = f[hand.row_offsets[i]:hand.row_offsets[i + 1]]
        fn = fi[2]
        ok &= bool(np.linalg.norm(fi[:2]) <= (1 - margin) * c.mu * fn + tol)
        if c.model == "soft":
            ok &= bool(abs(fi[3]) <= (1 - margin) * c.gamma * fn + tol)
    return ok


@pytest.mark.parametrize("which", ["trifinger", "allegro"])
def test_on_the_trajectory(which: str) -> None:
    """With zero errors, the object's acceleration under ctrl.torques equals dVb_d (1e-9) and every predicted
    contact force lies inside its cone with the margin; ctrl.contact_forces is what the model predicts."""
    hand, g = trifinger_hand() if which == "trifinger" else allegro_hand()
    theta = TRI_THETA if which == "trifinger" else ALLEGRO_THETA
    rng = np.random.default_rng(0)
    ctrl = hd.GraspController(hand, Kp=100.0, Kv=20.0, margin=0.1, squeeze=1.0)
    for _ in range(5):
        V = rng.normal(size=6) * np.array([0.01, 0.01, 0.01, 0.1, 0.1, 0.1])
        dV_d = rng.normal(size=6) * np.array([0.1, 0.1, 0.1, 1.0, 1.0, 1.0])
        dtheta = H.hand_state_from_object(hand, theta, g, V)
        tau = ctrl.torques(theta, dtheta, g, V, g, V, dV_d)
        np.testing.assert_allclose(H.object_acceleration(hand, theta, g, V, tau), dV_d, rtol=0, atol=1e-9)
        f = H.contact_forces(hand, theta, g, V, tau)
        np.testing.assert_allclose(ctrl.contact_forces, f, rtol=0, atol=1e-9 * (1 + np.abs(f).max()))
        assert _within_cones(hand, f, 0.1)
    assert not ctrl.events


def test_error_decays_at_the_rate_the_gains_set() -> None:
    """From a 5 mm / 0.1 rad offset, the object error decays like the roots of s² + 25 s + 100 (−5 and −20): the
    fitted exponential rate of ‖e‖ over its tail is 5 to 5 %, and the contact forces stay inside their cones with
    the commanded margin at every sample (fixed-step RK4, 1 ms)."""
    hand, g = trifinger_hand()
    g_d = g @ hd.exp_se3(np.array([0.005, -0.003, 0.002, 0.05, -0.05, 0.1]))
    ctrl = hd.GraspController(hand, Kp=100.0, Kv=25.0, margin=0.2, squeeze=0.5)

    def tau(t: float, th: np.ndarray, dth: np.ndarray, gp: np.ndarray, V: np.ndarray) -> np.ndarray:
        return ctrl.torques(th, dth, gp, V, g_d, np.zeros(6), np.zeros(6), check=False)

    sim = simulate_grasp(hand, TRI_THETA, g, np.zeros(6), 1.2, tau, integrator="rk4", dt=1e-3, samples=61,
                         baumgarte=(10.0, 10.0))
    err = np.array([np.linalg.norm(hd.log_se3(hd.inv_se3(g_d) @ gk)) for gk in sim.g_po])
    tail = (sim.t > 0.5) & (sim.t < 1.1)
    rate = -np.polyfit(sim.t[tail], np.log(err[tail]), 1)[0]
    assert abs(rate - 5.0) < 0.25, rate
    assert err[-1] < 1e-2 * err[0]
    assert all(_within_cones(hand, f, 0.2, tol=1e-6) for f in sim.contact_forces)
    assert not ctrl.events


def test_integral_force_feedback_converges() -> None:
    """Method 2 with an unmodelled internal squeeze in the plant (a torque bias J_hᵀ f_b, f_b ∈ N(G)): the measured
    internal force converges to the commanded f_d at the rate α (sampled at 1 kHz, object held still)."""
    hand, g = trifinger_hand()
    V = np.zeros(6)
    dtheta = np.zeros(hand.n)
    f_int, _ = hd.grasp.max_margin_internal_force(hand.contacts)
    f_d = 3.0 * f_int
    ctrl = hd.GraspController(hand, Kp=100.0, Kv=20.0, method="feedback", f_d=f_d, alpha=30.0)
    gd = H.grasp_dynamics(hand, TRI_THETA, g, V)
    f_b = -1.5 * f_int
    PN = np.eye(hand.m) - np.linalg.pinv(hand.G) @ hand.G
    f_meas = None
    dt = 1e-3
    errors = []
    for _ in range(300):
        tau = ctrl.torques(TRI_THETA, dtheta, g, V, g, V, np.zeros(6), f_measured=f_meas, dt=dt)
        f_meas = H.contact_forces(hand, TRI_THETA, g, V, tau + gd.J_h.T @ f_b)
        errors.append(np.linalg.norm(PN @ f_meas - f_d))
        np.testing.assert_allclose(H.object_acceleration(hand, TRI_THETA, g, V, tau + gd.J_h.T @ f_b), 0.0,
                                   atol=1e-9)
    errors = np.array(errors)
    assert errors[0] > 0.5 * np.linalg.norm(f_b)
    assert errors[-1] < 1e-3 * errors[0]
    # discrete-time integral loop: e_{k+1} = (1 − α dt) e_k
    np.testing.assert_allclose(errors[101] / errors[100], 1 - 30.0 * dt, rtol=1e-6)


def test_infeasible_request_is_reported_and_the_last_force_kept() -> None:
    """An acceleration the cones cannot produce within the normal-force limits (2 N per finger): the cone program
    is infeasible; the controller reports it and falls back to the last feasible internal force instead of
    returning NaN."""
    hand, g = trifinger_hand()
    ctrl = hd.GraspController(hand, Kp=100.0, Kv=20.0, margin=0.1, squeeze=1.0, max_normal=2.0)
    V = np.zeros(6)
    ok = ctrl.torques(TRI_THETA, np.zeros(9), g, V, g, V, np.zeros(6))
    wild = np.array([0.0, 0.0, -200.0, 0.0, 0.0, 0.0])  # pull the sphere down at 20 g: more than friction allows
    tau = ctrl.torques(TRI_THETA, np.zeros(9), g, V, g, V, wild)
    assert np.all(np.isfinite(tau)) and np.all(np.isfinite(ok))
    assert ctrl.events and ctrl.events[-1].kind == "infeasible"
    assert "kept the last feasible internal force" in ctrl.events[-1].message


def test_update_contacts_and_bad_input() -> None:
    hand, g = trifinger_hand()
    ctrl = hd.GraspController(hand, Kp=100.0, Kv=20.0)
    moved = [c.with_frame(c.g_oc @ hd.make_se3(np.eye(3), [1e-4, 0, 0])) for c in hand.contacts]
    ctrl.update_contacts(moved)
    assert ctrl.grasp.g_oc[0, 0, 3] != hand.contacts[0].g_oc[0, 3]
    assert ctrl.hand is hand  # the model is kept: only the grasp state changed
    with pytest.raises(hd.ShapeError, match=r"g_oc: expected shape \(\.\.\., 3, 4, 4\)"):
        ctrl.update_contacts(np.stack([c.g_oc for c in moved])[:2])
    with pytest.raises(hd.InputError, match=r"g_oc: not in SE\(3\)"):
        ctrl.update_contacts(2.0 * np.stack([c.g_oc for c in moved]))
    with pytest.raises(hd.InputError, match="contacts: expected the same number and models"):
        ctrl.update_contacts(moved[:2])
    with pytest.raises(hd.InputError, match="Kp: expected a positive definite gain, got the scalar -1"):
        hd.GraspController(hand, Kp=-1.0, Kv=20.0)
    with pytest.raises(hd.InputError, match="Kv: expected a positive definite matrix"):
        hd.GraspController(hand, Kp=1.0, Kv=np.diag([1, 1, 1, 1, 1, -1.0]) + 0.0)
    with pytest.raises(hd.InputError, match=r"margin: expected 0 <= margin < 1, got 1.5"):
        hd.GraspController(hand, Kp=1.0, Kv=1.0, margin=1.5)
    with pytest.raises(hd.InputError, match="method: expected 'optimize' or 'feedback'"):
        hd.GraspController(hand, Kp=1.0, Kv=1.0, method="magic")
    fb = hd.GraspController(hand, Kp=1.0, Kv=1.0, method="feedback")
    with pytest.raises(hd.InputError, match="dt: method 2 needs the positive time since the last call"):
        fb.torques(TRI_THETA, np.zeros(9), g, np.zeros(6), g, np.zeros(6), np.zeros(6), f_measured=np.zeros(9))


def test_singular_posture_is_an_error_not_nan() -> None:
    """A desired motion that drives the fingers into a singular posture: at the singular state the controller
    raises SingularConfigurationError (naming the condition number) instead of returning NaN or huge torques."""
    straight = np.tile([0.0, 0.0, 0.0], 3)  # every finger stretched out: its Jacobian loses rank
    hand, g = trifinger_hand(straight)
    ctrl = hd.GraspController(hand, Kp=100.0, Kv=20.0)
    with pytest.raises(hd.SingularConfigurationError, match="J_h is singular at this configuration"):
        ctrl.torques(straight, np.zeros(9), g, np.zeros(6), g, np.zeros(6), np.zeros(6))


def test_update_contacts_equals_a_fresh_controller() -> None:
    """update_contacts keeps the controller's model and set-up and replaces only the grasp state: the new state
    equals a freshly built hand's nominal one (g_oc, g_tc, G exactly, whether given as contacts or as frames), the
    model is the same object, and the torques at the new grasp equal a fresh controller's (1e-9: the cone program
    is re-solved, interior-point tolerance 1e-9 relative) without a squeeze reference; with
    refresh_reference=True also with one."""
    hand1, g1 = trifinger_hand()
    theta2 = TRI_THETA + np.array([0.05, -0.04, 0.03, -0.02, 0.06, -0.05, 0.01, 0.02, -0.03])
    hand2, g2 = trifinger_hand(theta2)
    V = np.array([0.01, -0.02, 0.005, 0.1, -0.2, 0.3])
    dtheta = H.hand_state_from_object(hand2, theta2, g2, V)
    dV = np.array([0.1, 0.0, -0.2, 1.0, 0.5, -0.5])
    for squeeze, refresh in ((0.0, False), (1.0, True)):
        ctrl = hd.GraspController(hand1, Kp=100.0, Kv=20.0, margin=0.1, squeeze=squeeze)
        ctrl.torques(TRI_THETA, np.zeros(9), g1, np.zeros(6), g1, np.zeros(6), np.zeros(6))
        if refresh:
            ctrl.update_contacts(hand2.contacts, hand2.g_tc, refresh_reference=refresh)
        else:
            ctrl.update_contacts(hand2.g_oc, hand2.g_tc)  # frames as an array: the per-tick fast path
        assert ctrl.hand is hand1  # no model was built
        for key in ("g_oc", "g_tc", "G"):
            np.testing.assert_array_equal(getattr(ctrl.grasp, key), getattr(hand2.nominal, key), err_msg=key)
        fresh = hd.GraspController(hand2, Kp=100.0, Kv=20.0, margin=0.1, squeeze=squeeze)
        tau = ctrl.torques(theta2, dtheta, g2, V, g2, V, dV)
        tau_fresh = fresh.torques(theta2, dtheta, g2, V, g2, V, dV)
        np.testing.assert_allclose(tau, tau_fresh, rtol=0, atol=1e-9 * np.abs(tau_fresh).max())
        np.testing.assert_allclose(H.object_acceleration(hand2, theta2, g2, V, tau), dV, atol=1e-9)


def test_update_contacts_carries_the_internal_forces() -> None:
    """After the contacts move, the carried internal forces lie in the new N(G) (1e-12), a scalar squeeze keeps
    its mean normal force (1e-12), and method 2 with an explicit f_d commands its projection on the new N(G), so
    the object wrench the controller produces is still the commanded one (object acceleration = dVb_d, 1e-9)."""
    hand1, _ = trifinger_hand()
    theta2 = TRI_THETA + np.array([0.05, -0.04, 0.03, -0.02, 0.06, -0.05, 0.01, 0.02, -0.03])
    hand2, g2 = trifinger_hand(theta2)
    normals = [hand2.row_offsets[i] + 2 for i in range(3)]
    ctrl = hd.GraspController(hand1, Kp=100.0, Kv=20.0, margin=0.1, squeeze=1.5)
    ctrl.update_contacts(hand2.contacts, hand2.g_tc)
    np.testing.assert_allclose(hand2.G @ ctrl._f_ref, 0.0, atol=1e-12)
    np.testing.assert_array_equal(ctrl.grasp.G, hand2.G)
    np.testing.assert_allclose(ctrl._f_ref[normals].mean(), 1.5, rtol=1e-12)
    f_d = 2.0 * hd.grasp.max_margin_internal_force(hand1.contacts)[0]
    fb = hd.GraspController(hand1, Kp=100.0, Kv=20.0, method="feedback", f_d=f_d)
    np.testing.assert_allclose(fb.commanded_internal_force, f_d, atol=1e-12)  # already internal
    fb.update_contacts(hand2.contacts, hand2.g_tc)
    fN = fb.commanded_internal_force
    np.testing.assert_allclose(hand2.G @ fN, 0.0, atol=1e-12)
    assert np.linalg.norm(fN - f_d) < 0.1 * np.linalg.norm(f_d)  # the same squeeze, nearly
    V = np.zeros(6)
    dV = np.array([0.0, 0.1, 0.2, 0.0, -1.0, 0.5])
    tau = fb.torques(theta2, np.zeros(9), g2, V, g2, V, dV)
    np.testing.assert_allclose(H.object_acceleration(hand2, theta2, g2, V, tau), dV, atol=1e-9)
    with pytest.raises(hd.ShapeError, match=r"g_tc: expected shape \(\.\.\., 3, 4, 4\), got \(4, 4\)"):
        fb.update_contacts(hand2.contacts, np.eye(4))
    # new friction coefficients: the cone program is rebuilt for the new cones
    slippery = [hd.Contact(c.g_oc, "point", 0.5) for c in hand2.contacts]
    ctrl.update_contacts(slippery, hand2.g_tc)
    ctrl.torques(theta2, np.zeros(9), g2, V, g2, V, dV)
    assert _within_cones(ctrl.hand, ctrl.contact_forces, 0.1, tol=1e-7)
    assert all(c.mu == 0.5 for c in ctrl.hand.contacts)


def test_update_contacts_of_a_planar_hand() -> None:
    """The planar book grasp with its contacts moved along the faces: update_contacts gives the same hand as a
    fresh HandObjectSystem (G, lifted g_oc, g_tc exactly) and the same torques as a fresh controller (1e-9)."""
    bg = hd.systems.planar_two_finger_grasp()
    theta = np.concatenate(bg.theta)
    hand = H.HandObjectSystem(list(bg.fingers), bg.contacts, bg.mass, bg.inertia[3:, 3:], gravity=(0, -9.81, 0))
    shift = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    moved = []
    for c, dy in zip(bg.contacts, (0.002, -0.001)):
        g = c.g_oc @ shift
        g[1, 2] += dy
        moved.append(c.with_frame(g))
    g_tc = np.tile(np.eye(4), (2, 1, 1))
    g_tc[0, 1, 3], g_tc[1, 1, 3] = 0.002, -0.001
    fresh_hand = H.HandObjectSystem(list(bg.fingers), moved, bg.mass, bg.inertia[3:, 3:], g_tc=g_tc,
                                    gravity=(0, -9.81, 0))
    ctrl = hd.GraspController(hand, Kp=100.0, Kv=20.0, margin=0.2)
    ctrl.update_contacts(moved, g_tc)
    for key in ("G", "g_oc", "g_tc"):
        np.testing.assert_array_equal(getattr(ctrl.grasp, key), getattr(fresh_hand.nominal, key), err_msg=key)
    assert ctrl.hand is hand and ctrl.hand.rows == fresh_hand.rows
    fresh = hd.GraspController(fresh_hand, Kp=100.0, Kv=20.0, margin=0.2)
    V = np.array([0.01, -0.02, 0.3])
    args = (theta, np.zeros(4), bg.g_po, V, bg.g_po, V, np.array([0.1, 0.2, -1.0]))
    tau, tau_fresh = ctrl.torques(*args, check=False), fresh.torques(*args, check=False)
    np.testing.assert_allclose(tau, tau_fresh, rtol=0, atol=1e-9 * np.abs(tau_fresh).max())

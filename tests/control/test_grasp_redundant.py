"""The grasp controller on redundant hands (MLS 6.3 with 6.5.1) and the controller's checks (issue 11 items 1 and 4).

The plant is what nobody in the controller wrote: the full constrained dynamics of hd.hand.full_accelerations (the
compiled KKT solve, tested against Pinocchio and a least-squares KKT in tests/hand) for single ticks, and
hd.simulate_redundant (the reduced equations of MLS 6.3, tested against the full system in tests/hand) for closed
loops. The hand: the Allegro hand's index, middle and thumb with point contacts on a ball-like object (J_h 9x12,
three internal motions).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import handdyn as hd
from handdyn.control import _grasp_redundant as R

from ..hand.test_hand import TRI_THETA, trifinger_hand
from .test_grasp_control import _within_cones

FINGERS = [0, 1, 3]  # index, middle, thumb
THETA = np.concatenate([hd.systems.ALLEGRO_GRASP_THETA[4 * i:4 * i + 4] for i in FINGERS])


def allegro3(theta: np.ndarray = THETA, atol: float = 1e-6) -> tuple[hd.HandObjectSystem, np.ndarray]:
    """The hand; ``atol`` the grasp-consistency tolerance (the closed loops below drift by RK4's error, ~1e-6 m)."""
    f = hd.allegro_hand()
    return hd.HandObjectSystem.from_fingertips([f[i] for i in FINGERS], theta, 0.1, np.diag([1e-4, 1.2e-4, 0.8e-4]),
                                               model="point", mu=1.0, atol=atol)


def _consistent_velocities(hand: hd.HandObjectSystem, th: np.ndarray, g: np.ndarray, V: np.ndarray,
                           vN: np.ndarray) -> np.ndarray:
    J = hd.hand_jacobian(hand, th, g)
    return np.linalg.pinv(J) @ hand.G.T @ V + hd.hand.hand_null_space(hand, th, g) @ vN


@pytest.mark.parametrize("method", ["optimize", "feedback"])
def test_redundant_tick_against_the_full_constrained_system(method: str) -> None:
    """At random velocities (internal motions included), the full constrained dynamics under ctrl.torques give the
    commanded object acceleration dVb_d (zero errors) and the predicted contact forces (1e-9: a 27x27 KKT solve at
    cond ~1e4), inside the cones with the margin; removing the null-space torque changes θ̈ only in N(J_h) and
    leaves V̇ and the contact forces as they are (it does no work on the object)."""
    hand, g = allegro3()
    rng = np.random.default_rng(3)
    ctrl = hd.GraspController(hand, Kp=100.0, Kv=20.0, margin=0.1, squeeze=1.0, method=method, theta0=THETA,
                              theta_nominal=THETA + 0.1)
    for _ in range(4):
        V = rng.normal(size=6) * np.array([0.01, 0.01, 0.01, 0.1, 0.1, 0.1])
        dth = _consistent_velocities(hand, THETA, g, V, rng.normal(size=3) * 0.3)
        dV_d = rng.normal(size=6) * np.array([0.1, 0.1, 0.1, 1.0, 1.0, 1.0])
        tau = ctrl.torques(THETA, dth, g, V, g, V, dV_d)
        dd, dV, f = hd.hand.full_accelerations(hand, THETA, dth, g, V, tau)
        np.testing.assert_allclose(dV, dV_d, rtol=0, atol=1e-9)
        np.testing.assert_allclose(ctrl.contact_forces, f, rtol=0, atol=1e-9 * (1 + np.abs(f).max()))
        assert np.abs(ctrl.null_space_torque).max() > 1e-4  # the posture task is active
        dd0, dV0, f0 = hd.hand.full_accelerations(hand, THETA, dth, g, V, tau - ctrl.null_space_torque)
        np.testing.assert_allclose(dV0, dV, rtol=0, atol=1e-9)
        np.testing.assert_allclose(f0, f, rtol=0, atol=1e-9 * (1 + np.abs(f).max()))
        J = hd.hand_jacobian(hand, THETA, g)
        assert np.abs(J @ (dd - dd0)).max() < 1e-9 and np.abs(dd - dd0).max() > 1e-3
        if method == "optimize":
            assert _within_cones(hand, f, 0.1)
    assert not ctrl.events


def test_compiled_terms_equal_the_numpy_path() -> None:
    """The compiled tick terms (J_h, J_h⁺, consistent θ̇, J̇_hθ̇, finger and object terms, manipulability gradient,
    singular values) equal the NumPy path built from the public functions (1e-12 relative: rounding of
    different summation orders), and the manipulability gradient equals central differences of Σ log √det(J_cJ_cᵀ)
    at a fixed object pose (1e-6: step 1e-6, rounding ~1e-10 / 1e-6)."""
    hand, g = allegro3()
    rng = np.random.default_rng(5)
    st = R.contact_structure(hand)
    for _ in range(3):
        V = rng.normal(size=6) * 0.05
        dth = rng.normal(size=12) * 0.3  # not consistent: the terms make it so
        a = R.redundant_terms(hand, st, hand.nominal, THETA, dth, g, V, True)
        b = R.redundant_terms_numpy(hand, hand.nominal, THETA, dth, g, V)
        assert a.status == 0
        for name in a._fields[:-1]:
            x, y = getattr(a, name), getattr(b, name)
            assert np.abs(x - y).max() <= 1e-12 * max(1.0, np.abs(y).max()), name

    def logw(th: np.ndarray) -> float:
        J = hd.hand_jacobian(hand, th, g)
        return sum(0.5 * np.log(np.linalg.det(J[r0:r1, sl] @ J[r0:r1, sl].T)) for sl, r0, r1 in
                   zip(hand.fingers.slices(), hand.row_offsets[:-1], hand.row_offsets[1:]))

    h = 1e-6
    num = np.array([(logw(THETA + h * e) - logw(THETA - h * e)) / (2 * h) for e in np.eye(12)])
    a = R.redundant_terms(hand, st, hand.nominal, THETA, np.zeros(12), g, np.zeros(6), True)
    np.testing.assert_allclose(a.grad_log_w, num, rtol=0, atol=1e-6)


def _closed_loop(ctrl: hd.GraspController, hand: hd.HandObjectSystem, th0: np.ndarray, g0: np.ndarray,
                 g_d: np.ndarray, t_final: float) -> hd.hand.RedundantTrajectory:
    cs = hd.grasp_coordinates(hand, th0, g0, H0=np.eye(6))  # w = V

    def tau(t: float, th: np.ndarray, gp: np.ndarray, w: np.ndarray, vN: np.ndarray) -> np.ndarray:
        dth, V = hd.hand.redundant_velocities(hand, th, gp, w, vN, coords=cs)
        return ctrl.torques(th, dth, gp, V, g_d, np.zeros(6), np.zeros(6), check=False)

    return hd.simulate_redundant(hand, th0, g0, np.zeros(6), np.zeros(cs.r), t_final, 2e-3, tau=tau, coords=cs)


def _object_law(g0: np.ndarray, g_d: np.ndarray, Kp: float, Kv: float, t: np.ndarray) -> np.ndarray:
    """The closed loop the square law predicts for the object alone: ġ = g V̂, V̇ = −K_v V − K_p log(g_d⁻¹g)∨
    (V_d = 0, so the transported feed-forward is 0), integrated by DOP853 to 1e-12."""
    def rhs(_t: float, y: np.ndarray) -> np.ndarray:
        gk = y[:16].reshape(4, 4)
        V = y[16:]
        e = hd.log_se3(hd.inv_se3(g_d) @ gk, check=False)
        return np.concatenate([(gk @ hd.hat_se3(V)).ravel(), -Kv * V - Kp * e])

    sol = solve_ivp(rhs, (0.0, t[-1]), np.concatenate([g0.ravel(), np.zeros(6)]), method="DOP853", t_eval=t,
                    rtol=1e-12, atol=1e-14)
    return sol.y[:16].T.reshape(-1, 4, 4)


def test_object_error_decays_as_the_square_law_predicts() -> None:
    """From a 2.4 mm / 0.027 rad offset, with the posture task pulling the fingers 0.15 rad away at the same time, the
    object of the redundant hand (exact model: the reduced equations of MLS 6.3, RK4 at 2 ms) follows the object-only
    closed loop of the square law, V̇ = −K_vV − K_p e_g, within 1e-9 m and 1e-8 rad over 0.6 s (reached: 5e-12 m;
    RK4's local error on these smooth motions is far below the bound); the fingers did move in the null space
    (> 0.02 rad). (Larger offsets drive this grasp's thumb towards a singular posture: cond J_h 11 -> 50 for 5 mm
    and 0.07 rad.)"""
    hand, g0 = allegro3(atol=1e-4)
    g_d = g0 @ hd.exp_se3(np.array([0.002, -0.001, 0.001, 0.02, -0.01, 0.015]))
    ctrl = hd.GraspController(hand, Kp=100.0, Kv=25.0, margin=0.2, squeeze=0.5, theta0=THETA,
                              theta_nominal=THETA + 0.15)
    sim = _closed_loop(ctrl, hand, THETA, g0, g_d, 0.6)
    ref = _object_law(g0, g_d, 100.0, 25.0, sim.t)
    assert np.abs(sim.g_po[:, :3, 3] - ref[:, :3, 3]).max() < 1e-9
    rot = [np.linalg.norm(hd.lie.log_so3(a[:3, :3].T @ b[:3, :3], check=False)) for a, b in zip(sim.g_po, ref)]
    assert max(rot) < 1e-8
    e_end = np.linalg.norm(hd.log_se3(hd.inv_se3(g_d) @ sim.g_po[-1]))
    assert e_end < 0.1 * np.linalg.norm(hd.log_se3(hd.inv_se3(g_d) @ g0))
    internal = np.abs(hd.hand.hand_null_space(hand, THETA, g0).T @ (sim.theta[-1] - THETA)).max()
    assert internal > 0.02, internal
    assert sim.grasp_residual.max() < 1e-9  # the contacts stay together (velocity-level constraint exact)
    assert not [e for e in ctrl.events if e.kind != "ill-conditioned"]


def test_null_space_motion_leaves_the_object_still() -> None:
    """Holding the object where it is (g_d = g_po, V_d = 0) while the posture task moves the fingers towards a
    nominal posture 0.2 rad away: the object stays within 1e-9 m and 1e-8 rad (integration tolerance of RK4 at
    2 ms on a motion that starts at rest) while the fingers move by more than 0.05 rad. The same posture
    acceleration added without its projection onto N(J_h) moves the object by more than 1e-4 m (so the test can
    fail)."""
    hand, g0 = allegro3(atol=1e-4)
    ctrl = hd.GraspController(hand, Kp=100.0, Kv=20.0, squeeze=0.5, theta0=THETA, theta_nominal=THETA + 0.2)
    sim = _closed_loop(ctrl, hand, THETA, g0, g0, 0.5)
    drift = np.abs(sim.g_po[:, :3, 3] - g0[:3, 3]).max()
    turn = max(np.linalg.norm(hd.lie.log_so3(g0[:3, :3].T @ gk[:3, :3], check=False)) for gk in sim.g_po)
    assert drift < 1e-9 and turn < 1e-8, (drift, turn)
    assert np.abs(sim.theta[-1] - THETA).max() > 0.05

    class Unprojected(hd.GraspController):  # the posture torque M_f θ̈_N without the projection
        def torques(self, th, dth, *args, **kw):  # type: ignore[no-untyped-def, override]
            tau = super().torques(th, dth, *args, **kw)
            M = hd.dynamics_terms(self.hand.fingers, th, dth)[0]
            return tau - self.null_space_torque + M @ (-self.null_Kv * dth - self.null_Kp * (th - THETA - 0.2))

    bad = Unprojected(hand, Kp=100.0, Kv=20.0, squeeze=0.5, theta0=THETA, theta_nominal=THETA + 0.2,
                      manipulability_gain=0.0)
    sim2 = _closed_loop(bad, hand, THETA, g0, g0, 0.5)
    assert np.abs(sim2.g_po[:, :3, 3] - g0[:3, 3]).max() > 1e-4


def test_posture_task_terms() -> None:
    """The joint-limit barrier's gradient is zero at the middle of the range and pushes inwards near the limits;
    the gains are validated; the null-space acceleration is the documented sum."""
    lo, hi = np.array([-1.0, 0.0]), np.array([1.0, 2.0])
    np.testing.assert_allclose(R.limit_gradient(np.array([0.0, 1.0]), lo, hi), 0.0, atol=1e-15)
    gr = R.limit_gradient(np.array([0.9, 0.1]), lo, hi)
    assert gr[0] > 0 and gr[1] < 0  # −∇φ points back to the middle
    th, dth, nom = np.array([0.9, 0.1]), np.array([0.5, -0.5]), np.zeros(2)
    acc = R.null_space_acceleration(th, dth, nom, 4.0, 2.0, np.array([lo, hi]), 0.5, np.array([1.0, 2.0]), 3.0)
    np.testing.assert_allclose(acc, -2.0 * dth - 4.0 * th - 0.5 * gr + 3.0 * np.array([1.0, 2.0]))
    hand, _ = allegro3()
    with pytest.raises(hd.InputError, match="null_Kp: expected a finite gain >= 0"):
        hd.GraspController(hand, Kp=1.0, Kv=1.0, null_Kp=-1.0)
    with pytest.raises(hd.InputError, match="joint_limits: expected lower < upper"):
        hd.GraspController(hand, Kp=1.0, Kv=1.0, joint_limits=np.array([np.ones(12), np.zeros(12)]))
    with pytest.raises(hd.InputError, match="cond_warn, cond_max"):
        hd.GraspController(hand, Kp=1.0, Kv=1.0, cond_warn=1e6, cond_max=1e3)


# ------------------------------------------------------------------------------------------ refusals and checks
def test_nonmanipulable_grasps_are_refused_with_the_motions_they_cannot_produce() -> None:
    """The book's two-fingered SCARA grasp cannot rotate the box about the line through the contacts (MLS 6.3):
    the message names that rotation (axis along x through the object origin) and the finger block that limits it
    (the SCARA fingers' vertical axes cannot turn the fingertips about the horizontal normals); the Allegro hand
    with a welded thumb (J_h 15x16 of rank 13) is refused too."""
    bg = hd.systems.scara_two_finger_grasp()
    hand = hd.HandObjectSystem(list(bg.fingers), bg.contacts, bg.mass, bg.rotational_inertia)
    with pytest.raises(hd.SingularConfigurationError,
                       match=r"not manipulable .*cannot produce these object motions .*rotation about the axis along "
                             r"\(-?1, 0, 0\) through \(0, 0, 0\).*cannot turn about the contact normal"):
        hd.GraspController(hand, Kp=1.0, Kv=1.0, theta0=np.concatenate(bg.theta), g_po0=bg.g_po)
    ctrl = hd.GraspController(hand, Kp=1.0, Kv=1.0)  # without theta0 the first tick refuses it
    with pytest.raises(hd.SingularConfigurationError, match="not manipulable"):
        ctrl.torques(np.concatenate(bg.theta), np.zeros(8), bg.g_po, np.zeros(6), bg.g_po, np.zeros(6), np.zeros(6))
    th16 = hd.systems.ALLEGRO_GRASP_THETA
    h4, g4 = hd.HandObjectSystem.from_fingertips(hd.allegro_hand(), th16, 0.2, np.diag([1e-4, 1.2e-4, 0.8e-4]),
                                                 model="point", mu=1.0)
    cs = list(h4.contacts)
    cs[3] = hd.Contact(cs[3].g_oc, "rigid", name="thumb")
    mixed = hd.HandObjectSystem(h4.fingers, cs, 0.2, np.diag([1e-4, 1.2e-4, 0.8e-4]), g_tc=h4.g_tc)
    with pytest.raises(hd.SingularConfigurationError, match=r"rank 13 of 15.*over-constrains the finger"):
        hd.GraspController(mixed, Kp=1.0, Kv=1.0, theta0=th16, g_po0=g4)


def test_singular_and_not_force_closure_grasps_are_refused_unless_opted_in() -> None:
    """Straight TriFinger fingers: refused at construction, the message naming finger 0 and a straight finger;
    ``allow_singular=True`` builds it (the tick still refuses, as test_grasp_control checks). Two point contacts
    cannot resist a torque about the line through them: refused as not force-closure, the message saying why;
    ``allow_not_force_closure=True`` builds it."""
    straight = np.zeros(9)
    hand, _ = trifinger_hand(straight)
    with pytest.raises(hd.SingularConfigurationError, match=r"finger 0 .*straight\) finger"):
        hd.GraspController(hand, Kp=1.0, Kv=1.0, theta0=straight)
    hd.GraspController(hand, Kp=1.0, Kv=1.0, theta0=straight, allow_singular=True)
    fingers = hd.systems.trifinger_fingers()[:2]
    two, _ = hd.HandObjectSystem.from_fingertips(fingers, TRI_THETA[:6], 0.08, 3e-5 * np.eye(3), model="point",
                                                 mu=1.0)
    with pytest.raises(hd.NotForceClosureError, match=r"not force-closure.*on one line.*allow_not_force_closure"):
        hd.GraspController(two, Kp=1.0, Kv=1.0)
    hd.GraspController(two, Kp=1.0, Kv=1.0, allow_not_force_closure=True)


def test_condition_number_warning_then_failure() -> None:
    """cond(J_h) (exact: it equals numpy's 2-norm condition number to 1e-9) past cond_warn logs one
    "ill-conditioned" event; past cond_max a "singular" event is logged and the tick raises, naming the finger;
    a non-finite state is refused by name."""
    hand, g = trifinger_hand()
    J = hd.hand_jacobian(hand, TRI_THETA, g)
    c0 = np.linalg.cond(J)
    z = np.zeros(6)
    ctrl = hd.GraspController(hand, Kp=1.0, Kv=1.0, cond_warn=0.5 * c0, cond_max=2.0 * c0)
    for _ in range(3):
        ctrl.torques(TRI_THETA, np.zeros(9), g, z, g, z, z)
    assert abs(ctrl.condition_number - c0) < 1e-9 * c0
    assert [e.kind for e in ctrl.events] == ["ill-conditioned"] and "finger" in ctrl.events[0].message
    strict = hd.GraspController(hand, Kp=1.0, Kv=1.0, cond_warn=1.0, cond_max=0.5 * c0, allow_singular=True)
    with pytest.raises(hd.SingularConfigurationError, match=r"condition number .* > cond_max .*finger \d"):
        strict.torques(TRI_THETA, np.zeros(9), g, z, g, z, z)
    assert strict.events[-1].kind == "singular"
    bad = g.copy()
    bad[0, 3] = np.nan
    with pytest.raises(hd.InputError, match="g_po, Vb_po: expected finite values"):
        ctrl.torques(TRI_THETA, np.zeros(9), bad, z, g, z, z)
    r_hand, r_g = allegro3()
    rc = hd.GraspController(r_hand, Kp=1.0, Kv=1.0, cond_warn=1.0, cond_max=1.5)
    with pytest.raises(hd.SingularConfigurationError, match="cond_max"):
        rc.torques(THETA, np.zeros(12), r_g, z, r_g, z, z)

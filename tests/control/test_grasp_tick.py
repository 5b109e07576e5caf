"""The grasp controller's compiled tick (issue 15, handdyn.control._grasp_tick) against its checked path: the same
torques, predicted contact forces, errors and cond J_h, the same events, warnings and refusals. The checked path
(the code the tick replaced, kept for every case the tick hands back) is the reference; it is forced by marking the
controller as not square (``_square = False``)."""

from __future__ import annotations

import numpy as np
import pytest

import handdyn as hd

THETA = hd.systems.ALLEGRO_GRASP_THETA


def _setup() -> tuple[hd.HandObjectSystem, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    hand, g = hd.systems.allegro_grasp()
    rng = np.random.default_rng(1)
    V = rng.normal(size=6) * np.array([0.01, 0.01, 0.01, 0.1, 0.1, 0.1])
    dth = np.linalg.solve(hd.hand_jacobian(hand, THETA, g), hand.G.T @ V)
    g_d = g @ hd.exp_se3(np.array([0.001, 0.0, 0.001, 0.0, 0.0, 0.01]))
    return hand, g, V, dth, g_d


@pytest.mark.parametrize("method", ["optimize", "feedback"])
@pytest.mark.parametrize("measured", [True, False])
def test_compiled_tick_equals_the_checked_path(method: str, measured: bool) -> None:
    """Three ticks along a changing state: τ, the predicted contact forces, the SE(3) errors and cond J_h agree
    to 1e-12 relative (the same arithmetic in another order: rounding only)."""
    hand, g, V, dth, g_d = _setup()
    dV_d = np.array([0.01, 0.0, 0.02, 0.1, 0.0, -0.1])
    runs = []
    for fast in (True, False):
        ctrl = hd.GraspController(hand, Kp=100.0, Kv=20.0, margin=0.1, squeeze=1.0, theta0=THETA, g_po0=g,
                                  method=method, use_measured_dtheta=measured)
        ctrl._square = fast
        out = []
        for i in range(3):
            tau = ctrl.torques(THETA, dth * (1.0 + 0.1 * i), g, V, g_d, 0.5 * V, dV_d, check=False,
                               f_measured=np.full(16, 0.1) if method == "feedback" else None, dt=1e-3)
            out.append((tau, ctrl.contact_forces.copy(), *ctrl.last_errors, ctrl.condition_number))
        assert (ctrl._tick_buffers is not None) == fast
        runs.append(out)
    for a, b in zip(*runs):
        for x, y in zip(a, b):
            np.testing.assert_allclose(x, y, rtol=1e-12, atol=1e-12 * (1.0 + float(np.max(np.abs(y)))))


def test_compiled_tick_keeps_the_refusals_and_events() -> None:
    """A non-finite state, a target pose that is not a rigid motion, an inconsistent grasp with check=True, and a
    cond J_h past cond_warn / cond_max go through the checked path's messages and events."""
    hand, g, V, dth, g_d = _setup()
    z = np.zeros(6)
    ctrl = hd.GraspController(hand, Kp=1.0, Kv=1.0, theta0=THETA, g_po0=g)
    ctrl.torques(THETA, dth, g, V, g_d, z, z)
    bad = THETA.copy()
    bad[3] = np.nan
    with pytest.raises(hd.InputError, match="theta, dtheta: expected finite values"):
        ctrl.torques(bad, dth, g, V, g_d, z, z)
    skew = g_d.copy()
    skew[0, 0] += 1e-6
    with pytest.raises(hd.InputError, match="g_d: rotation part is not orthonormal"):
        ctrl.torques(THETA, dth, g, V, skew, z, z)
    with pytest.raises(hd.InputError, match="g_d, Vb_d, dVb_d: expected finite values"):
        ctrl.torques(THETA, dth, g, V, g_d, np.full(6, np.inf), z)
    moved = g.copy()
    moved[0, 3] += 0.01
    with pytest.raises(hd.ConstraintViolationError):
        ctrl.torques(THETA, dth, moved, V, g_d, z, z, check=True)
    c0 = hd.hand.hand_jacobian_condition(hand, THETA, g).cond
    warn = hd.GraspController(hand, Kp=1.0, Kv=1.0, theta0=THETA, g_po0=g, cond_warn=0.5 * c0, cond_max=2.0 * c0)
    for _ in range(3):
        warn.torques(THETA, dth, g, V, g_d, z, z, check=False)
    assert [e.kind for e in warn.events] == ["ill-conditioned"] and "finger 3 (thumb)" in warn.events[0].message
    assert warn.condition_number == pytest.approx(c0, rel=1e-12)
    strict = hd.GraspController(hand, Kp=1.0, Kv=1.0, theta0=THETA, g_po0=g, cond_warn=1.0, cond_max=0.5 * c0,
                                allow_singular=True)
    with pytest.raises(hd.SingularConfigurationError, match=r"condition number .* > cond_max .*finger 3 \(thumb\)"):
        strict.torques(THETA, dth, g, V, g_d, z, z, check=False)
    assert strict.events[-1].kind == "singular"


def test_compiled_tick_follows_update_contacts() -> None:
    """After update_contacts (a new grasp state, same model) the tick uses the new frames: it agrees with the
    checked path of a controller given the same contacts."""
    hand, g, V, dth, g_d = _setup()
    z = np.zeros(6)
    turn = hd.exp_se3(np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.02]))
    new = np.array([turn @ f for f in hand.g_oc])
    taus = []
    for fast in (True, False):
        ctrl = hd.GraspController(hand, Kp=10.0, Kv=5.0, theta0=THETA, g_po0=g)
        ctrl._square = fast
        ctrl.torques(THETA, dth, g, V, g_d, z, z, check=False)
        ctrl.update_contacts(new)
        taus.append(ctrl.torques(THETA, dth, g, V, g_d, z, z, check=False))
    np.testing.assert_allclose(taus[0], taus[1], rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("method", ["optimize", "feedback"])
@pytest.mark.parametrize("posture", [True, False])
@pytest.mark.parametrize("measured", [True, False])
def test_compiled_redundant_tick_equals_the_checked_path(method: str, posture: bool, measured: bool) -> None:
    """The redundant hand (the Allegro hand's index, middle and thumb, point contacts, J_h 9x12): three ticks of the
    compiled tick (handdyn._compiled.redundant_tick_prepare / _torques) against the checked path (NumPy around
    redundant_tick_terms) at velocities with an internal part: τ, the predicted contact forces, the null-space
    torque, the SE(3) errors and cond J_h agree to 1e-12 relative (rounding only), with the posture task (nominal
    posture, joint-limit barrier, manipulability gradient) and with it off."""
    from .test_grasp_redundant import THETA as TH3
    from .test_grasp_redundant import allegro3

    hand, g = allegro3()
    rng = np.random.default_rng(5)
    V = rng.normal(size=6) * np.array([0.01, 0.01, 0.01, 0.1, 0.1, 0.1])
    J = hd.hand_jacobian(hand, TH3, g)
    dth = np.linalg.pinv(J) @ hand.G.T @ V + hd.hand.hand_null_space(hand, TH3, g) @ (rng.normal(size=3) * 0.3)
    g_d = g @ hd.exp_se3(np.array([0.001, 0.0, 0.001, 0.0, 0.0, 0.01]))
    dV_d = np.array([0.01, 0.0, 0.02, 0.1, 0.0, -0.1])
    kw = ({"joint_limits": np.array([TH3 - 0.5, TH3 + 0.6]), "theta_nominal": TH3 + 0.1, "null_Kp": 30.0,
           "null_Kv": 8.0, "limit_gain": 2.0, "manipulability_gain": 0.5} if posture
          else {"null_Kp": 0.0, "null_Kv": 0.0, "limit_gain": 0.0, "manipulability_gain": 0.0})
    runs = []
    for fast in (True, False):
        ctrl = hd.GraspController(hand, Kp=100.0, Kv=20.0, margin=0.1, squeeze=1.0, theta0=TH3, g_po0=g,
                                  method=method, use_measured_dtheta=measured, **kw)
        ctrl._square = fast
        out = []
        for i in range(3):
            tau = ctrl.torques(TH3 + 0.01 * i, dth * (1.0 + 0.1 * i), g, V, g_d, 0.5 * V, dV_d, check=False,
                               f_measured=np.full(9, 0.1) if method == "feedback" else None, dt=1e-3)
            out.append((tau, ctrl.contact_forces.copy(), ctrl.null_space_torque.copy(), *ctrl.last_errors,
                        ctrl.condition_number))
        assert (ctrl._tick_buffers is not None) == fast
        assert (np.abs(ctrl.null_space_torque).max() > 1e-4) == posture  # the posture task is on or off
        runs.append(out)
    for a, b in zip(*runs):
        for x, y in zip(a, b):
            np.testing.assert_allclose(x, y, rtol=1e-12, atol=1e-12 * (1.0 + float(np.max(np.abs(y)))))


def test_compiled_redundant_tick_keeps_the_refusals() -> None:
    """The redundant tick hands a non-finite state, a target that is not a rigid motion and an inconsistent grasp
    (check=True) to the checked path and its messages."""
    from .test_grasp_redundant import THETA as TH3
    from .test_grasp_redundant import allegro3

    hand, g = allegro3()
    z = np.zeros(6)
    dth = np.zeros(12)
    ctrl = hd.GraspController(hand, Kp=1.0, Kv=1.0, theta0=TH3, g_po0=g)
    ctrl.torques(TH3, dth, g, z, g, z, z)
    assert ctrl._tick_buffers is not None
    bad = TH3.copy()
    bad[3] = np.nan
    with pytest.raises(hd.InputError, match="theta, dtheta: expected finite values"):
        ctrl.torques(bad, dth, g, z, g, z, z)
    skew = g.copy()
    skew[0, 0] += 1e-6
    with pytest.raises(hd.InputError, match="g_d: rotation part is not orthonormal"):
        ctrl.torques(TH3, dth, g, z, skew, z, z)
    moved = g.copy()
    moved[0, 3] += 0.01
    with pytest.raises(hd.ConstraintViolationError):
        ctrl.torques(TH3, dth, moved, z, g, z, z, check=True)

"""Simulations of a grasp never fail silently (issue 11, item 4): ``step_grasp`` raises with the cause, and
``simulate_grasp`` ends the run as failed with the reason, the time and the last good state.

The grasp is ``hd.systems.allegro_grasp()`` (four soft fingers, J_h 16 × 16, cond J_h ≈ 454, limited by the thumb)
and the TriFinger ball grasp (point contacts, J_h 9 × 9).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import handdyn as hd

from .test_hand import trifinger_hand

THETA = hd.systems.ALLEGRO_GRASP_THETA


def _allegro() -> tuple[hd.HandObjectSystem, np.ndarray]:
    return hd.systems.allegro_grasp()


def test_hand_jacobian_condition_against_numpy() -> None:
    """cond J_h from the finger blocks equals NumPy's 2-norm condition number of the whole J_h (1e-9 relative:
    the same singular values), and the limiting finger is the one whose block has the smallest one."""
    hand, g = _allegro()
    c = hd.hand.hand_jacobian_condition(hand, THETA, g)
    J = hd.hand.hand_jacobian(hand, THETA, g)
    assert c.cond == pytest.approx(np.linalg.cond(J), rel=1e-9)
    s = np.linalg.svd(J, compute_uv=False)
    assert c.sigma_max == pytest.approx(s[0], rel=1e-12) and c.sigma_min.min() == pytest.approx(s[-1], rel=1e-9)
    assert c.finger == int(np.argmin(c.sigma_min)) == 3
    assert "finger 3 (thumb) is near a singular posture" in c.describe(hand)


def test_step_grasp_names_what_went_wrong() -> None:
    hand, g = _allegro()
    dth, V, tau = np.zeros(16), np.zeros(6), np.zeros(16)
    bad = THETA.copy()
    bad[2] = np.nan
    with pytest.raises(hd.InputError, match=r"^theta: expected finite values"):
        hd.step_grasp(hand, bad, dth, g, V, tau, 1e-3)
    with pytest.raises(hd.SingularConfigurationError, match=r"cond J_h = 454 > 100: finger 3 \(thumb\)"):
        hd.step_grasp(hand, THETA, dth, g, V, tau, 1e-3, cond_limit=100.0)
    with pytest.warns(hd.hand.IllConditionedWarning, match="cond J_h = 454 > 100"):
        hd.step_grasp(hand, THETA, dth, g, V, tau, 1e-3, cond_warning=100.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        hd.step_grasp(hand, THETA, dth, g, V, tau, 1e-3, cond_warning=1e4, cond_limit=1e6)  # no warning
    with pytest.raises(hd.SingularConfigurationError,
                       match=r"the step produced a non-finite state .*cond J_h = 454, not singular"):
        hd.step_grasp(hand, THETA, dth, g, V, np.full(16, 1e305), 1e-3)


def test_simulate_grasp_fails_with_reason_time_and_last_good_state() -> None:
    """Torques that grow without bound after 0.02 s: the run ends as failed (not an exception) at the last good
    output sample, whose state is finite; a limit below the grasp's cond J_h fails it at t = 0 as singular, and a
    warning level below it logs an "ill-conditioned" event and goes on."""
    hand, g = hd.systems.trifinger_grasp()
    th = hd.systems.TRIFINGER_THETA

    def tau(t: float, *_: object) -> np.ndarray:
        return np.full(9, 0.0 if t < 0.02 else 1e300)

    sim = hd.simulate_grasp(hand, th, g, np.zeros(6), 0.05, tau, integrator="rk4", dt=1e-3, samples=11)
    assert sim.failed and sim.status.startswith("failed: between t = 0.015 and 0.02 s, non-finite state: the state "
                                                "diverged")
    # RK4's last stage of the step to 0.02 s already sees the torques of t = 0.02 s
    assert sim.failure_time == pytest.approx(0.015) and sim.t[-1] == pytest.approx(0.015)
    assert sim.events[-1] == (pytest.approx(0.015), -1, "failed")
    assert sim.last_good_state is not None and np.all(np.isfinite(sim.last_good_state["theta"]))
    c0 = hd.hand.hand_jacobian_condition(hand, th, g).cond
    sim = hd.simulate_grasp(hand, th, g, np.zeros(6), 0.01, np.zeros(9), samples=3, cond_limit=0.5 * c0)
    assert sim.failed and sim.t.size == 0 and sim.failure.startswith("singular: cond J_h")
    assert sim.failure_time == 0.0 and sim.last_good_state is None
    sim = hd.simulate_grasp(hand, th, g, np.zeros(6), 0.01, np.zeros(9), samples=3, cond_warning=0.5 * c0)
    assert not sim.failed and sim.status == "ok" and sim.events == [(0.0, -1, "ill-conditioned")]
    np.testing.assert_allclose(sim.cond, c0, rtol=1e-2)  # the ball falls for 10 ms: cond J_h changes by 0.5 %


def test_step_grasp_unchecked_fast_path() -> None:
    """check=False (the caller's promise) gives the checked step bit for bit, and both are the semi-implicit Euler
    step of hd.hand.full_accelerations with the pose by hd.exp_se3 (1e-12: the same accelerations, another exponential);
    a non-finite state is still refused by name."""
    hand, g = _allegro()
    rng = np.random.default_rng(3)
    V = rng.normal(size=6) * 0.01
    dth = hd.hand_state_from_object(hand, THETA, g, V)
    tau = rng.normal(size=16) * 0.02
    h = 1e-3
    a = hd.step_grasp(hand, THETA, dth, g, V, tau, h)
    b = hd.step_grasp(hand, THETA, dth, g, V, tau, h, check=False)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)
    ddth, dV, f = hd.hand.full_accelerations(hand, THETA, dth, g, V, tau, baumgarte=(10.0, 10.0))
    dth1, V1 = dth + h * ddth, V + h * dV
    for x, y in zip(a, (THETA + h * dth1, dth1, g @ hd.exp_se3(V1 * h), V1, f)):
        np.testing.assert_allclose(x, y, rtol=1e-12, atol=1e-12)
    state = a[:4]
    for _ in range(3):  # an inner loop feeding the step its own outputs
        state = hd.step_grasp(hand, *state, tau, h, check=False)[:4]
    assert np.all(np.isfinite(np.concatenate([s.ravel() for s in state])))
    bad = dth.copy()
    bad[0] = np.inf
    with pytest.raises(hd.InputError, match=r"^dtheta: expected finite values"):
        hd.step_grasp(hand, THETA, bad, g, V, tau, h, check=False)


def test_jacobian_condition_of_a_given_J_h_and_its_causes() -> None:
    """jacobian_condition(hand, J_h) equals hand_jacobian_condition at the state (the same kernel) and NumPy's
    condition number (1e-9: the blocks' singular values from the eigenvalues of J_cJ_cᵀ lose ~cond² eps); a
    straight finger is named with the translational cause, in the object-space dynamics' refusal too."""
    hand, g = _allegro()
    J = hd.hand.hand_jacobian(hand, THETA, g)
    c = hd.hand.jacobian_condition(hand, J)
    assert c.cond == pytest.approx(np.linalg.cond(J), rel=1e-9)
    assert c.cond == pytest.approx(hd.hand.hand_jacobian_condition(hand, THETA, g).cond, rel=1e-12)
    assert c.finger == 3 and c.J_h is not None
    straight = np.zeros(9)
    hs, gs = trifinger_hand(straight)
    cs = hd.hand.hand_jacobian_condition(hs, straight, gs)
    assert cs.cond > 1e12 and "stretched-out (straight) finger" in cs.describe(hs)
    with pytest.raises(hd.SingularConfigurationError, match=r"J_h is singular at this configuration \(cond J_h = .*"
                                                            r"finger \d.*straight"):
        hd.object_dynamics(hs, straight, gs, np.zeros(6))

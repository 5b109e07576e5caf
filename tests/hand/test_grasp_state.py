"""The grasp state apart from the model (issue 10): contact frames travel as a GraspState with θ and g_po.

References: a HandObjectSystem built afresh with the moved contacts (nothing shared with the state path), and a
loop over single states for the batched functions.
"""

from __future__ import annotations

import numpy as np
import pytest

import handdyn as hd
from handdyn import hand as H

from .test_hand import TRI_THETA, trifinger_hand


def _moved(seed: int) -> tuple[H.HandObjectSystem, H.HandObjectSystem, np.ndarray]:
    """The TriFinger grasp and the same fingers at another posture (other contact frames), and that posture."""
    hand1, _ = trifinger_hand()
    theta2 = TRI_THETA + np.random.default_rng(seed).uniform(-0.05, 0.05, 9)
    hand2, _ = trifinger_hand(theta2)
    return hand1, hand2, theta2


def test_a_state_gives_the_numbers_of_a_fresh_model() -> None:
    """Every function that takes contacts= gives, with hand1 and the state of hand2's frames, what hand2 gives
    (exactly: the same arrays enter the same kernels)."""
    hand1, hand2, th = _moved(1)
    g2 = trifinger_hand(th)[1]
    state = hand1.grasp_state(hand2.g_oc, hand2.g_tc)
    V = np.array([0.01, -0.02, 0.005, 0.1, -0.2, 0.3])
    tau = np.linspace(-0.1, 0.1, 9)
    a = H.grasp_dynamics(hand1, th, g2, V, contacts=state)
    b = H.grasp_dynamics(hand2, th, g2, V)
    for x, y, name in zip(a, b, a._fields):
        if isinstance(y, np.ndarray):
            np.testing.assert_array_equal(x, y, err_msg=name)
    pairs = [
        (H.hand_jacobian(hand1, th, g2, contacts=state), H.hand_jacobian(hand2, th, g2)),
        (H.contact_forces(hand1, th, g2, V, tau, contacts=state), H.contact_forces(hand2, th, g2, V, tau)),
        (H.object_wrench(hand1, th, tau, g2, contacts=state), H.object_wrench(hand2, th, tau, g2)),
        (H.hand_state_from_object(hand1, th, g2, V, contacts=state), H.hand_state_from_object(hand2, th, g2, V)),
        (H.grasp_residual(hand1, th, g2, contacts=state), H.grasp_residual(hand2, th, g2)),
    ]
    dth = H.hand_state_from_object(hand2, th, g2, V)
    pairs += list(zip(H.full_accelerations(hand1, th, dth, g2, V, tau, contacts=state),
                      H.full_accelerations(hand2, th, dth, g2, V, tau)))
    for x, y in pairs:
        np.testing.assert_array_equal(x, y)


def test_batched_states_broadcast_like_a_loop() -> None:
    """A batch of 4 contact placements for one hand: the grasp map, J_h and the residuals equal those of 4 single
    states (1e-15: the same products, batched)."""
    hand1 = trifinger_hand()[0]
    hands = [_moved(s)[1] for s in range(4)]
    g_oc = np.stack([h.g_oc for h in hands])
    g_tc = np.stack([h.g_tc for h in hands])
    state = hand1.grasp_state(g_oc, g_tc)
    assert state.batch_shape == (4,) and state.G.shape == (4, 6, 9)
    g_po = trifinger_hand()[1]
    J = H.hand_jacobian(hand1, TRI_THETA, g_po, contacts=state)
    r = H.grasp_residual(hand1, TRI_THETA, g_po, contacts=state)
    assert J.shape == (4, 9, 9) and r.shape == (4, 3)
    for i, h in enumerate(hands):
        np.testing.assert_allclose(state.G[i], h.G, rtol=0, atol=1e-15)
        np.testing.assert_allclose(J[i], H.hand_jacobian(h, TRI_THETA, g_po), rtol=0, atol=1e-15)
        np.testing.assert_allclose(r[i], H.grasp_residual(h, TRI_THETA, g_po), rtol=0, atol=1e-15)
    thetas = TRI_THETA + np.zeros((4, 9))
    np.testing.assert_allclose(H.hand_jacobian(hand1, thetas, g_po, contacts=state), J, rtol=0, atol=1e-15)


def test_bad_states_are_rejected_by_name() -> None:
    hand, g = trifinger_hand()
    other = hd.systems.three_soft_finger_grasp()
    soft = H.HandObjectSystem(hand.fingers, [hd.Contact(c.g_oc, "soft", 0.5, 0.01) for c in hand.contacts], 0.1,
                              np.eye(3) * 1e-5, g_tc=hand.g_tc)
    with pytest.raises(hd.ShapeError, match=r"contacts: a grasp state of 3 contacts and 12 force components, for a "
                                            r"hand of 3 contacts and 9"):
        H.grasp_dynamics(hand, TRI_THETA, g, np.zeros(6), contacts=soft.nominal)
    with pytest.raises(hd.InputError, match=r"contacts: expected a handdyn\.hand\.GraspState"):
        H.hand_jacobian(hand, TRI_THETA, g, contacts=other.contacts)  # type: ignore[arg-type]
    batch = hand.grasp_state(np.stack([hand.g_oc] * 2))
    with pytest.raises(hd.ShapeError, match=r"contacts: expected one grasp state here, got a batch of shape \(2,\)"):
        H.grasp_dynamics(hand, TRI_THETA, g, np.zeros(6), contacts=batch)
    with pytest.raises(hd.InputError, match="g_oc: expected finite values"):
        hand.grasp_state(np.full((3, 4, 4), np.nan), check=False)
    assert hand.grasp_state() is hand.nominal or np.array_equal(hand.grasp_state().G, hand.G)

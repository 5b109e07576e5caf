"""Hand dynamics (MLS 6.2): object-space dynamics and contact forces, against an independent KKT solve built from
Pinocchio's finger models and a Newton–Euler object written here, plus structural properties and physical checks.

Hands: three TriFinger fingers (example-robot-data's finger_edu) with point contacts (J_h 9x9), the Allegro hand
with four soft-finger contacts (16x16), and the planar two-finger grasp of the book (planar contacts, 4x4).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import handdyn as hd
from handdyn import hand as H

# ----------------------------------------------------------------------------------------------- hands


def trifinger_fingers() -> list[hd.Chain]:
    """Three TriFinger fingers around the vertical axis, 120° apart, from example-robot-data's finger_edu."""
    f = hd.chain_from_urdf(hd.chains.finger_edu_urdf(), tip="finger_tip_link")
    return [hd.chains.place_chain(f, hd.make_se3(hd.exp_so3([0, 0, 2 * np.pi * i / 3]), [0, 0, 0])) for i in range(3)]


TRI_THETA = np.tile([0.0, 0.7, -1.4], 3)
ALLEGRO_THETA = np.array([0.1, 0.6, 0.6, 0.6, 0.0, 0.6, 0.6, 0.6, -0.1, 0.6, 0.6, 0.6, 1.2, 0.3, 0.4, 0.6])


def trifinger_hand(theta: np.ndarray = TRI_THETA) -> tuple[H.HandObjectSystem, np.ndarray]:
    return H.HandObjectSystem.from_fingertips(trifinger_fingers(), theta, 0.08, 3e-5 * np.eye(3), model="point",
                                              mu=1.0)


def allegro_hand(theta: np.ndarray = ALLEGRO_THETA) -> tuple[H.HandObjectSystem, np.ndarray]:
    return H.HandObjectSystem.from_fingertips(hd.allegro_hand(), theta, 0.2, np.diag([1e-4, 1.2e-4, 0.8e-4]),
                                              model="soft", mu=1.0, gamma=0.01)


def _random_state(rng: np.random.Generator, which: str) -> tuple[H.HandObjectSystem, np.ndarray, np.ndarray,
                                                                np.ndarray]:
    if which == "trifinger":
        theta = TRI_THETA + rng.uniform(-0.25, 0.25, 9)
        hand, g = trifinger_hand(theta)
    else:
        theta = ALLEGRO_THETA + rng.uniform(-0.2, 0.2, 16)
        hand, g = allegro_hand(theta)
    # turn and move the whole grasp: the object pose is then arbitrary (the contacts move with it)
    return hand, theta, g, rng.normal(size=6) * np.array([0.05, 0.05, 0.05, 1.0, 1.0, 1.0])


# ----------------------------------------------------------------------------------------------- properties
@pytest.mark.parametrize("which", ["trifinger", "allegro"])
def test_object_space_properties(which: str) -> None:
    """M̃ is symmetric positive definite and dM̃/dt − 2C̃ is skew (MLS Prop. 6.2) at 100 random consistent states,
    with dM̃/dt = Ẋᵀ M_f X + Xᵀ Ṁ_f X + Xᵀ M_f Ẋ from the exact Ẋ and Ṁ_f."""
    rng = np.random.default_rng(1)
    for _ in range(100):
        hand, theta, g, V = _random_state(rng, which)
        gd = H.grasp_dynamics(hand, theta, g, V)
        np.testing.assert_allclose(gd.M_t, gd.M_t.T, atol=1e-14)
        assert np.linalg.eigvalsh(gd.M_t).min() > 0
        dMf = hd.chains.mass_matrix_dot(hand.fingers, theta, gd.dtheta)
        dMt = gd.dX.T @ gd.M_f @ gd.X + gd.X.T @ dMf @ gd.X + gd.X.T @ gd.M_f @ gd.dX
        S = dMt - 2 * gd.C_t
        scale = np.abs(dMt).max() + np.abs(gd.C_t).max()
        np.testing.assert_allclose(S + S.T, 0.0, atol=1e-12 * scale)


def _flow(hand: H.HandObjectSystem, theta: np.ndarray, g: np.ndarray, V: np.ndarray, h: float, steps: int = 20
          ) -> tuple[np.ndarray, np.ndarray]:
    """Move the grasp along a constant body twist V for time h (RK4 on θ̇ = J_h⁻¹GᵀV, exact pose steps)."""
    dt = h / steps
    th = theta.copy()
    gk = g.copy()
    for _ in range(steps):
        def f(t_: np.ndarray, g_: np.ndarray) -> np.ndarray:
            return H.hand_state_from_object(hand, t_, g_, V)
        g_half = hd.chains.integrate_pose(gk, V, dt / 2)
        k1 = f(th, gk)
        k2 = f(th + dt / 2 * k1, g_half)
        k3 = f(th + dt / 2 * k2, g_half)
        k4 = f(th + dt * k3, hd.chains.integrate_pose(gk, V, dt))
        th = th + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        gk = hd.chains.integrate_pose(gk, V, dt)
    return th, gk


@pytest.mark.parametrize("which", ["trifinger", "allegro"])
def test_time_derivatives_along_the_constrained_motion(which: str) -> None:
    """Exact J̇_h, Ẋ and dM̃/dt against central differences along a motion that keeps the grasp (1e-6 relative:
    step 1e-5, RK4 sub-steps keep the motion on the constraint to ~1e-15)."""
    rng = np.random.default_rng(2)
    hand, theta, g, V = _random_state(rng, which)
    gd = H.grasp_dynamics(hand, theta, g, V)
    h = 1e-5
    plus, minus = _flow(hand, theta, g, V, h), _flow(hand, theta, g, V, -h)
    assert H.grasp_residual(hand, *plus).max() < 1e-12
    gp, gm = H.grasp_dynamics(hand, *plus, V), H.grasp_dynamics(hand, *minus, V)
    for key in ("J_h", "X", "M_t"):
        num = (getattr(gp, key) - getattr(gm, key)) / (2 * h)
        exact = {"J_h": gd.dJ_h, "X": gd.dX}.get(key)
        if key == "M_t":
            dMf = hd.chains.mass_matrix_dot(hand.fingers, theta, gd.dtheta)
            exact = gd.dX.T @ gd.M_f @ gd.X + gd.X.T @ dMf @ gd.X + gd.X.T @ gd.M_f @ gd.dX
        np.testing.assert_allclose(exact, num, atol=1e-6 * np.abs(num).max())


# ----------------------------------------------------------------------------------------------- independent KKT
def _pinocchio_fingers(hand: H.HandObjectSystem) -> list[tuple[pin.Model, pin.Data, int, np.ndarray]]:
    out = []
    for c in hand.fingers.chains:
        b = c.pinocchio
        assert b is not None
        model = b.model.copy()
        model.gravity.linear = b.g_bw[:3, :3].T @ hand.gravity  # gravity in the Pinocchio world
        out.append((model, model.createData(), b.tip_frame, b.g_bw))
    return out


def _independent_kkt(hand: H.HandObjectSystem, theta: np.ndarray, dtheta: np.ndarray, g_po: np.ndarray,
                     V: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Fingers: Pinocchio (crba, rnea, LOCAL_WORLD_ALIGNED frame Jacobians and classical accelerations). Object:
    Newton–Euler in body coordinates written here. Constraints: the finger's material point at each contact has
    the object point's velocity (world coordinates), and for soft fingers the two angular velocities agree about
    the normal. Returns (ddtheta, dV, contact forces in MLS contact coordinates)."""
    n, m_obj = hand.n, hand.body.mass
    I_o = hand.body.inertia
    R, _p = g_po[:3, :3], g_po[:3, 3]
    v, w = V[:3], V[3:]
    Mf = np.zeros((n, n))
    hf = np.zeros(n)
    rows: list[np.ndarray] = []
    drift: list[float] = []
    for i, ((model, data, fid, g_bw), sl) in enumerate(zip(_pinocchio_fingers(hand), hand.fingers.slices())):
        q, dq = theta[sl], dtheta[sl]
        M = pin.crba(model, data, q)
        Mf[sl, sl] = np.triu(M) + np.triu(M, 1).T
        hf[sl] = pin.rnea(model, data, q, dq, np.zeros_like(q))  # C dq + gravity
        pin.forwardKinematics(model, data, q, dq, np.zeros_like(q))
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        vel = pin.getFrameVelocity(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        acc = pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        g_wt = data.oMf[fid].homogeneous
        Rwp = g_bw[:3, :3].T  # palm axes in the Pinocchio world (the palm is the chain base)
        # everything below in palm coordinates
        Jv, Jw = Rwp.T @ J[:3], Rwp.T @ J[3:]
        vf, wf = Rwp.T @ vel.linear, Rwp.T @ vel.angular
        af, alf = Rwp.T @ acc.linear, Rwp.T @ acc.angular
        p_tip = (g_bw @ g_wt)[:3, 3]
        g_pc = g_po @ hand.g_oc[i]
        r_f = g_pc[:3, 3] - p_tip
        r_o = R @ hand.g_oc[i][:3, 3]
        # point velocity rows: J_pt θ̇ − (R v + ω_w × r_o) = 0
        J_pt = Jv - hd.hat_so3(r_f) @ Jw
        w_w = R @ w
        drift_f = af + np.cross(alf, r_f) + np.cross(wf, np.cross(wf, r_f))
        drift_o = R @ np.cross(w, v + np.cross(w, hand.g_oc[i][:3, 3]))
        Rc = g_pc[:3, :3]
        cols = hand.contacts[i].columns
        for a in range(3):
            if a not in cols:
                continue
            d = Rc[:, a]  # constraint direction in palm coordinates
            row = np.zeros(n + 6)
            row[sl] = d @ J_pt
            row[n:n + 3] = -d @ R
            row[n + 3:] = -d @ (-R @ hd.hat_so3(hand.g_oc[i][:3, 3]))
            rows.append(row)
            # d/dt (d·(v_f − v_o)) with d fixed in the object: ḋ = ω_w × d
            rel_v = (vf + np.cross(wf, r_f)) - (R @ v + np.cross(w_w, r_o))
            drift.append(d @ (drift_f - drift_o) + np.cross(w_w, d) @ rel_v)
        if 5 in cols:  # soft finger: torsion about the normal
            nrm = Rc[:, 2]
            row = np.zeros(n + 6)
            row[sl] = nrm @ Jw
            row[n + 3:] = -nrm @ R
            rows.append(row)
            drift.append(nrm @ alf + np.cross(w_w, nrm) @ (wf - w_w))
    A = np.array(rows)
    M = np.zeros((n + 6, n + 6))
    M[:n, :n] = Mf
    M[n:n + 3, n:n + 3] = m_obj * np.eye(3)
    M[n + 3:, n + 3:] = I_o
    h_o = np.concatenate([m_obj * np.cross(w, v) - m_obj * R.T @ hand.gravity, np.cross(w, I_o @ w)])
    rhs = np.concatenate([tau - hf, -h_o])
    K = np.block([[M, A.T], [A, np.zeros((len(rows), len(rows)))]])
    sol = np.linalg.solve(K, np.concatenate([rhs, -np.array(drift)]))
    acc_all, lam = sol[: n + 6], sol[n + 6:]
    # λ is the force of the constraint on the fingers' side (fingers feel −Aᵀλ, object +λ along the rows):
    # the object receives −(−d)·λ = +λ along d, i.e. the contact force component along d is λ.
    return acc_all[:n], acc_all[n:], lam


@pytest.mark.parametrize("which", ["trifinger", "allegro"])
def test_against_independent_kkt(which: str) -> None:
    """Object accelerations and contact forces equal those of an independent KKT solve (1e-8 relative)."""
    rng = np.random.default_rng(3)
    for _ in range(10):
        hand, theta, g, V = _random_state(rng, which)
        tau = rng.normal(size=hand.n) * 0.05
        dtheta = H.hand_state_from_object(hand, theta, g, V)
        ddth_ref, dV_ref, f_ref = _independent_kkt(hand, theta, dtheta, g, V, tau)
        dV = H.object_acceleration(hand, theta, g, V, tau)
        f = H.contact_forces(hand, theta, g, V, tau)
        np.testing.assert_allclose(dV, dV_ref, rtol=0, atol=1e-8 * np.abs(dV_ref).max())
        np.testing.assert_allclose(f, f_ref, rtol=0, atol=1e-8 * np.abs(f_ref).max())
        # the multiplier form through handdyn's own constrained solver agrees as well
        ddth, dV2, f2 = H.full_accelerations(hand, theta, dtheta, g, V, tau, dependent="lstsq")
        np.testing.assert_allclose(dV2, dV_ref, rtol=0, atol=1e-8 * np.abs(dV_ref).max())
        np.testing.assert_allclose(ddth, ddth_ref, rtol=0, atol=1e-8 * np.abs(ddth_ref).max())
        np.testing.assert_allclose(f2, f_ref, rtol=0, atol=1e-8 * np.abs(f_ref).max())


# ----------------------------------------------------------------------------------------------- statics
@pytest.mark.parametrize("which", ["trifinger", "allegro"])
def test_holding_still(which: str) -> None:
    """τ = N_f + J_hᵀ f_c with G f_c = N_o inside the cones holds the object still, and contact_forces returns f_c;
    adding J_hᵀ f_N for an internal force changes the contact forces by f_N and the motion not at all."""
    hand, theta, g, _ = _random_state(np.random.default_rng(4), which)
    V0 = np.zeros(6)
    gd = H.grasp_dynamics(hand, theta, g, V0)
    f_c = hd.optimal_contact_forces(hand.contacts, gd.N_o)
    np.testing.assert_allclose(hand.G @ f_c, gd.N_o, atol=1e-9)
    assert np.all(hd.cone_margins(hand.contacts, f_c) > -1e-9)
    tau = gd.N_f + gd.J_h.T @ f_c
    np.testing.assert_allclose(H.object_acceleration(hand, theta, g, V0, tau), 0.0, atol=1e-9)
    np.testing.assert_allclose(H.contact_forces(hand, theta, g, V0, tau), f_c, atol=1e-9)
    f_N = hd.internal_force_basis(hand.G) @ np.linspace(0.5, 1.5, hd.internal_force_basis(hand.G).shape[1])
    np.testing.assert_allclose(hand.G @ f_N, 0.0, atol=1e-12)
    tau2 = tau + gd.J_h.T @ f_N
    np.testing.assert_allclose(H.object_acceleration(hand, theta, g, V0, tau2), 0.0, atol=1e-9)
    np.testing.assert_allclose(H.contact_forces(hand, theta, g, V0, tau2), f_c + f_N, atol=1e-9)
    moving, internal = H.split_contact_forces(hand, f_c + f_N)
    np.testing.assert_allclose(hand.G @ internal, 0.0, atol=1e-9)
    np.testing.assert_allclose(moving + internal, f_c + f_N, atol=1e-12)
    # F = G J_h^-T tau balances N_t = N_o + Xᵀ N_f at rest (the fingers carry their own weight)
    np.testing.assert_allclose(H.object_wrench(hand, theta, tau2, g), gd.N_t, atol=1e-9)


def test_planar_two_finger_grasp() -> None:
    """The book's planar grasp: square 4x4 J_h, planar object coordinates (v_x, v_y, ω); the object-space terms
    agree with the spatial KKT form restricted to the plane."""
    bg = hd.systems.planar_two_finger_grasp()
    fingers = list(bg.fingers)
    theta = np.concatenate(bg.theta)
    hand = H.HandObjectSystem(fingers, bg.contacts, bg.mass, bg.inertia[3:, 3:], gravity=(0, -9.81, 0))
    g = bg.g_po
    rng = np.random.default_rng(5)
    V = rng.normal(size=3) * 0.1
    M, _C, _N = H.object_dynamics(hand, theta, g, V)
    assert M.shape == (3, 3) and np.all(np.linalg.eigvalsh(M) > 0)
    tau = rng.normal(size=4) * 0.05
    dtheta = H.hand_state_from_object(hand, theta, g, V)
    _ddth, dV, f = H.full_accelerations(hand, theta, dtheta, g, V, tau, dependent="lstsq")
    np.testing.assert_allclose(H.object_acceleration(hand, theta, g, V, tau), dV, atol=1e-9)
    np.testing.assert_allclose(H.contact_forces(hand, theta, g, V, tau), f, atol=1e-9)


# ----------------------------------------------------------------------------------------------- bad input
def test_bad_states_and_models() -> None:
    hand, g = trifinger_hand()
    V = np.zeros(6)
    g_off = g.copy()
    g_off[0, 3] += 1e-3
    with pytest.raises(hd.ConstraintViolationError, match=r"not a consistent grasp: the contact point of finger 0 is "
                                                          r"0.001 m from its contact on the object"):
        H.object_dynamics(hand, TRI_THETA, g_off, V)
    with pytest.raises(hd.ConstraintViolationError, match="not a consistent grasp"):
        H.contact_forces(hand, TRI_THETA, g_off, V, np.zeros(9))
    with pytest.raises(hd.ShapeError, match=r"fingers, contacts: expected one contact per finger, got 3 fingers and 2"):
        H.HandObjectSystem(trifinger_fingers(), hand.contacts[:2], 0.1, np.eye(3) * 1e-5)
    with pytest.raises(hd.ShapeError, match=r"theta: expected shape \(9,\), got \(8,\)"):
        H.object_dynamics(hand, TRI_THETA[:8], g, V)
    # A straight finger is singular: J_h loses rank.
    straight = np.tile([0.0, 0.0, 0.0], 3)
    hs, gs = trifinger_hand(straight)
    with pytest.raises(hd.SingularConfigurationError, match="J_h is singular at this configuration"):
        H.object_dynamics(hs, straight, gs, V)
    # A redundant hand (more joints than constraints): soft contacts on the TriFinger give 12 rows > 9 joints,
    # frictionless ones 3 < 9.
    hr, gr = H.HandObjectSystem.from_fingertips(trifinger_fingers(), TRI_THETA, 0.1, np.eye(3) * 1e-5,
                                                model="frictionless")
    with pytest.raises(hd.SingularConfigurationError, match=r"J_h is 3x9, not square: the hand is redundant .*"
                                                            r"MLS 6.3"):
        H.object_dynamics(hr, TRI_THETA, gr, V)


def test_welded_contacts_check_the_orientation() -> None:
    """A weld fixes the relative orientation: a rotated object is not a consistent welded grasp."""
    arm = hd.chain_from_urdf(hd.chains.ur5_urdf(), tip="tool0")
    theta = np.array([0.3, -1.2, 1.5, -1.6, -1.5, 0.2])
    g_tool = hd.forward_kinematics(arm, theta)
    g_obj = g_tool @ hd.make_se3(np.eye(3), [0.0, 0.0, 0.05])  # a tool 5 cm beyond the flange
    hand, g = H.HandObjectSystem.from_fingertips([arm], theta, 1.0, 1e-3 * np.eye(3), model="rigid", g_po=g_obj)
    H.object_dynamics(hand, theta, g, np.zeros(6))
    turned = g @ hd.make_se3(hd.exp_so3([0.0, 0.0, 0.5]), [0.0, 0.0, 0.0])
    with pytest.raises(hd.ConstraintViolationError, match=r"welded frames of finger 0 differ by a rotation of 0\.5"):
        H.object_dynamics(hand, theta, turned, np.zeros(6))

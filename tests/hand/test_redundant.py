"""Redundant and nonmanipulable hand-object systems (MLS 6.3): the reduced equations in (w, v_N) against the full
constrained system solved independently (Pinocchio fingers, a Newton–Euler object written in the test, least-squares
KKT: tests/_kkt_reference.py), at random states and over short simulations; exact derivatives against finite
differences along the constrained motion; the MLS extended-Jacobian form against the general Lagrange–d'Alembert
form; the square case against hd.object_dynamics; the two-fingered SCARA grasp of the book worked through.

Hands: the SCARA grasp (J_h 8x8 of rank 6: redundant and nonmanipulable, structure only on the set where the
contact normals are horizontal); the Allegro hand with point contacts on three fingers and a weld on the thumb
(J_h 15x16 of rank 13: redundant and nonmanipulable with constant ranks); the Allegro hand with four point contacts
(12x16: redundant, manipulable, square extended Jacobian); the Allegro hand with soft contacts (16x16, square).
"""

from __future__ import annotations

import numpy as np
import pytest

import handdyn as hd
from handdyn import hand as R

from .. import _kkt_reference as ref

ALLEGRO_THETA = np.array([0.1, 0.6, 0.6, 0.6, 0.0, 0.6, 0.6, 0.6, -0.1, 0.6, 0.6, 0.6, 1.2, 0.3, 0.4, 0.6])
ALLEGRO_INERTIA = np.diag([1e-4, 1.2e-4, 0.8e-4])
SCARA_H0 = np.eye(6)[:, [0, 1, 2, 4, 5]]  # every body twist but ω_x (the rotation about the contact line)


def scara_hand(shift_y: float = 0.0) -> tuple[hd.HandObjectSystem, np.ndarray, np.ndarray]:
    """The book's SCARA grasp; with ``shift_y`` the box's centre of mass is that far (m) off the contact line."""
    bg = hd.systems.scara_two_finger_grasp()
    contacts = [c.with_frame(hd.make_se3(c.g_oc[:3, :3], c.g_oc[:3, 3] - [0.0, shift_y, 0.0])) for c in bg.contacts]
    g = bg.g_po.copy()
    g[1, 3] += shift_y
    hand = hd.HandObjectSystem(list(bg.fingers), contacts, bg.mass, bg.rotational_inertia)
    return hand, np.concatenate(bg.theta), g


def allegro_hand(theta: np.ndarray, model: str) -> tuple[hd.HandObjectSystem, np.ndarray]:
    """Allegro with point / soft contacts, or "mixed": point contacts on three fingers, a weld on the thumb."""
    kw = {"mu": 1.0, "gamma": 0.01} if model == "soft" else {"mu": 1.0}
    hand, g = hd.HandObjectSystem.from_fingertips(hd.allegro_hand(), theta, 0.2, ALLEGRO_INERTIA,
                                                  model="soft" if model == "soft" else "point", **kw)
    if model == "mixed":
        cs = list(hand.contacts)
        cs[3] = hd.Contact(cs[3].g_oc, "rigid", name="thumb")
        hand = hd.HandObjectSystem(hand.fingers, cs, 0.2, ALLEGRO_INERTIA, g_tc=hand.g_tc)
    return hand, g


def random_state(which: str, rng: np.random.Generator
                 ) -> tuple[hd.HandObjectSystem, np.ndarray, np.ndarray, list[ref.FingerModel], np.ndarray | None]:
    """A random consistent grasp state, its Pinocchio finger models and the extra velocity constraint the grasp's
    structure needs (SCARA: no tilt ω_y, which would change the rank of J_h)."""
    if which == "scara":
        hand, th0, g0 = scara_hand()
        g = hd.make_se3(hd.exp_so3([0.0, 0.0, rng.uniform(-0.3, 0.3)]), g0[:3, 3] + rng.uniform(-0.01, 0.01, 3))
        theta = ref.solve_ik(hand, th0 + rng.uniform(-0.2, 0.2, 8), g)
        extra = np.zeros((1, 14))
        extra[0, 8 + 4] = 1.0  # ω_y of the body twist
    else:
        theta = ALLEGRO_THETA + rng.uniform(-0.2, 0.2, 16)
        hand, g = allegro_hand(theta, which)
        extra = None
    assert hd.hand.grasp_residual(hand, theta, g).max() < 1e-12
    return hand, theta, g, ref.finger_models(hand), extra


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))


# ----------------------------------------------------------------------------------------------- linear algebra
def test_pinv_dot_against_finite_differences(rng: np.random.Generator) -> None:
    """Golub–Pereyra's derivative of A⁺ for A(t) = U(t) diag(s(t), 0) V(t)ᵀ of constant rank, against central
    differences of numpy's pinv (1e-7 relative: step 1e-5, truncation h² ≈ 1e-10 times the curvature)."""
    for m, n, r in ((5, 4, 2), (3, 7, 3), (6, 6, 4)):
        U0, _ = np.linalg.qr(rng.normal(size=(m, m)))
        V0, _ = np.linalg.qr(rng.normal(size=(n, n)))
        Wu, Wv = rng.normal(size=(m, m)), rng.normal(size=(n, n))
        Wu, Wv = Wu - Wu.T, Wv - Wv.T
        s0, ds = rng.uniform(0.5, 2.0, r), rng.normal(size=r)

        def A(t: float, U0: np.ndarray = U0, V0: np.ndarray = V0, Wu: np.ndarray = Wu, Wv: np.ndarray = Wv,
              s: np.ndarray = s0, ds: np.ndarray = ds, m: int = m, n: int = n, r: int = r) -> np.ndarray:
            S = np.zeros((m, n))
            S[range(r), range(r)] = s + t * ds
            return U0 @ _expm(t * Wu) @ S @ (V0 @ _expm(t * Wv)).T

        h = 1e-5
        dA = (A(h) - A(-h)) / (2 * h)  # A is smooth: its own derivative to 1e-10
        num = (np.linalg.pinv(A(h)) - np.linalg.pinv(A(-h))) / (2 * h)
        np.testing.assert_allclose(R.pinv_dot(A(0.0), dA), num, atol=1e-7 * np.abs(num).max())


def _expm(W: np.ndarray) -> np.ndarray:
    import scipy.linalg

    return np.asarray(scipy.linalg.expm(W))


# ----------------------------------------------------------------------------------------------- the SCARA grasp
def test_scara_grasp_structure() -> None:
    """The book's worked example: J_h 8x8 of rank 6 (no torsion about the horizontal normals), N(J_h) of dimension
    2 (one redundant joint per finger, the prismatic joints not involved), five allowable object twists (no rotation
    about the contact line, the body x axis), the indeterminate forces: equal torsions."""
    hand, theta, g = scara_hand()
    J = hd.hand_jacobian(hand, theta, g)
    assert J.shape == (8, 8) and np.linalg.matrix_rank(J) == 6
    np.testing.assert_array_equal(J[[3, 7]], 0.0)  # the torsion rows
    with pytest.raises(hd.SingularConfigurationError, match=r"handdyn\.redundant_dynamics"):
        hd.object_dynamics(hand, theta, g, np.zeros(6))
    K = R.hand_null_space(hand, theta, g)
    assert K.shape == (8, 2)
    np.testing.assert_allclose(J @ K, 0.0, atol=1e-15)
    np.testing.assert_allclose(K.T @ K, np.eye(2), atol=1e-14)
    np.testing.assert_allclose(K[[3, 7]], 0.0, atol=1e-15)  # the prismatic joints
    assert np.linalg.matrix_rank(K[:4], tol=1e-12) == 1 and np.linalg.matrix_rank(K[4:], tol=1e-12) == 1
    H = R.allowable_motions(hand, theta, g)
    assert H.shape == (6, 5)
    np.testing.assert_allclose(H[3], 0.0, atol=1e-15)  # ω_x
    props = hd.grasp_properties(hand.G, J)
    assert props.unreachable_motions.shape[1] == 1 and not props.manipulable and props.redundant
    np.testing.assert_allclose(np.abs(props.unreachable_motions[:, 0]), np.eye(6)[3], atol=1e-12)
    cs = R.grasp_coordinates(hand, theta, g, H0=SCARA_H0)
    assert (cs.p, cs.r, cs.rank_J, cs.rank_B) == (5, 2, 6, 1)
    Jb, Gb = R.extended_hand_jacobian(hand, theta, g, coords=cs)
    assert Jb.shape == (10, 8) and np.linalg.matrix_rank(Jb) == 8 and Gb.shape == (7, 10)
    f = R.redundant_contact_forces(hand, theta, g, np.zeros(5), np.zeros(2), np.zeros(8), coords=cs)
    assert f.indeterminate.shape == (8, 1)
    np.testing.assert_allclose(np.abs(f.indeterminate[:, 0]), (np.eye(8)[3] + np.eye(8)[7]) / np.sqrt(2),
                               atol=1e-14)
    assert f.indeterminate[3, 0] * f.indeterminate[7, 0] > 0  # equal torsions (twisting from both sides)


def test_scara_holding_still_and_the_torsion_that_balances_gravity() -> None:
    """With the box's centre of mass 1 cm off the contact line, the fingers' torsions must carry the gravity moment
    about that line: f4_1 − f4_2 = m g d (the structural part; no joint torque produces it), and the minimum-norm
    forces split it equally. With τ = N_f + J_hᵀ f_c nothing accelerates and f = f_c."""
    d = 0.01
    hand, theta, g = scara_hand(shift_y=d)
    cs = R.grasp_coordinates(hand, theta, g, H0=SCARA_H0)
    rd = R.redundant_dynamics(hand, theta, g, np.zeros(5), np.zeros(2), coords=cs)
    f_c = hd.optimal_contact_forces(hand.contacts, rd.N_o)
    tau = rd.N_f + rd.J_h.T @ f_c
    out = R.redundant_contact_forces(hand, theta, g, np.zeros(5), np.zeros(2), tau, coords=cs)
    np.testing.assert_allclose(out.dw, 0.0, atol=1e-12)
    np.testing.assert_allclose(out.dv_N, 0.0, atol=1e-9)  # light distal links: 1e-9 rad/s² from rounding
    np.testing.assert_allclose(out.f, f_c, atol=1e-10)
    m_g_d = hand.body.mass * 9.81 * d
    # gravity at the centre of mass, d along +y from the contact line, has the moment -m g d about x; contact 1's
    # torsion f4 acts about +x, contact 2's about -x (their normals), so f4_1 - f4_2 = +m g d
    np.testing.assert_allclose(out.f[3] - out.f[7], m_g_d, rtol=1e-9)
    np.testing.assert_allclose(out.structural, np.where(np.isin(np.arange(8), [3, 7]), out.f, 0.0), atol=1e-15)
    np.testing.assert_allclose(out.f[3] + out.f[7], 0.0, atol=1e-12)  # minimum norm: no indeterminate part


def test_scara_rank_changes_are_reported() -> None:
    """Tilting the box about its y axis is allowable at the nominal state but changes the rank of J_h at first order;
    a tilted state has an invertible J_h (rank 8, not 6)."""
    hand, theta, g = scara_hand()
    cs = R.grasp_coordinates(hand, theta, g, H0=SCARA_H0)
    w = np.array([0.0, 0.0, 0.0, 0.1, 0.0])  # ω_y
    with pytest.raises(hd.SingularConfigurationError, match=r"this motion changes the rank of J_h"):
        R.redundant_dynamics(hand, theta, g, w, np.zeros(2), coords=cs)
    g_t = g @ hd.make_se3(hd.exp_so3([0.0, 0.05, 0.0]), [0.0, 0.0, 0.0])
    th_t = ref.solve_ik(hand, theta, g_t)
    assert hd.hand.grasp_residual(hand, th_t, g_t).max() < 1e-12
    with pytest.raises(hd.SingularConfigurationError, match=r"J_h has rank 8 here but 6 at the reference state"):
        R.redundant_dynamics(hand, th_t, g_t, np.zeros(5), np.zeros(2), coords=cs)


# ----------------------------------------------------------------------------------------------- against the KKT
@pytest.mark.parametrize("which", ["scara", "mixed", "point"])
def test_reduced_equations_equal_the_full_constrained_system(which: str) -> None:
    """At random states, admissible velocities and torques, (θ̈, V̇) = Tν̇ + Ṫν and the minimum-norm contact forces
    equal the least-squares KKT solution of the independent full system (1e-9 relative: both are direct solves of
    systems with condition numbers up to ~1e5); f is orthogonal to the indeterminate forces and f + E c solves the
    equations as well."""
    rng = np.random.default_rng({"scara": 1, "mixed": 2, "point": 3}[which])
    for _ in range(8):
        hand, theta, g, fm, extra = random_state(which, rng)
        dtheta, V = ref.admissible_velocity(hand, fm, theta, g, rng, extra=extra)
        tau = rng.normal(size=hand.n) * 0.05
        cs = R.grasp_coordinates(hand, theta, g)
        w, v_N = R.redundant_coordinates(hand, theta, g, dtheta, V, coords=cs)
        dth2, V2 = R.redundant_velocities(hand, theta, g, w, v_N, coords=cs)
        np.testing.assert_allclose(dth2, dtheta, atol=1e-13)
        np.testing.assert_allclose(V2, V, atol=1e-13)
        out = R.redundant_contact_forces(hand, theta, g, w, v_N, tau, coords=cs)
        dd_ref, dV_ref, f_ref = ref.kkt(hand, fm, theta, dtheta, g, V, tau)
        assert _rel(out.ddtheta, dd_ref) < 1e-9
        assert _rel(out.dVb_po, dV_ref) < 1e-9
        assert _rel(out.f, f_ref) < 1e-9
        dw, dvN = R.redundant_acceleration(hand, theta, g, w, v_N, tau, coords=cs)
        np.testing.assert_array_equal(np.concatenate([dw, dvN]), np.concatenate([out.dw, out.dv_N]))
        E = out.indeterminate
        np.testing.assert_allclose(E.T @ out.f, 0.0, atol=1e-12 * np.abs(out.f).max())
        if E.shape[1]:
            f2 = out.f + E @ rng.normal(size=E.shape[1])
            J = hd.hand_jacobian(hand, theta, g)
            np.testing.assert_allclose(J.T @ f2, J.T @ out.f, atol=1e-12)
            np.testing.assert_allclose(hand.G @ f2, hand.G @ out.f, atol=1e-12)
        J = hd.hand_jacobian(hand, theta, g)
        Q = np.eye(hand.m) - J @ np.linalg.pinv(J)
        np.testing.assert_allclose(out.structural, Q @ out.f, atol=1e-9 * np.abs(out.f).max())


@pytest.mark.parametrize("which", ["scara", "mixed", "point"])
def test_mls_extended_form_equals_the_general_form(which: str) -> None:
    """MLS's X̄ = J̄_h⁺Ḡᵀ with the derivative of J̄_h's inverse (square, redundant manipulable case) or left inverse
    (tall, nonmanipulable) against the general form's separate derivatives of J_h⁺ and K̄_h (1e-10 relative)."""
    rng = np.random.default_rng(7)
    for _ in range(3):
        hand, theta, g, fm, extra = random_state(which, rng)
        dtheta, V = ref.admissible_velocity(hand, fm, theta, g, rng, extra=extra)
        cs = R.grasp_coordinates(hand, theta, g)
        w, v_N = R.redundant_coordinates(hand, theta, g, dtheta, V, coords=cs)
        a = R.redundant_dynamics(hand, theta, g, w, v_N, coords=cs)
        b = R.redundant_dynamics(hand, theta, g, w, v_N, coords=cs, method="mls")
        for key in ("M_t", "C_t", "N_t", "X", "dX"):
            assert _rel(getattr(b, key), getattr(a, key)) < 1e-10, key
        Jb, _ = R.extended_hand_jacobian(hand, theta, g, coords=cs)
        assert (Jb.shape[0] == hand.n) == (which == "point")  # square only for the manipulable hand


def test_square_hand_is_object_dynamics() -> None:
    """Allegro with soft contacts (16x16): no internal motion, H = I: the reduced terms are hd.grasp_dynamics's."""
    rng = np.random.default_rng(8)
    theta = ALLEGRO_THETA + rng.uniform(-0.2, 0.2, 16)
    hand, g = allegro_hand(theta, "soft")
    cs = R.grasp_coordinates(hand, theta, g, H0=np.eye(6))
    assert (cs.p, cs.r) == (6, 0)
    V = rng.normal(size=6) * np.array([0.05, 0.05, 0.05, 1.0, 1.0, 1.0])
    a = R.redundant_dynamics(hand, theta, g, V, np.zeros(0), coords=cs)
    gd = hd.grasp_dynamics(hand, theta, g, V)
    for key in ("M_t", "C_t", "N_t", "X", "dX"):
        assert _rel(getattr(a, key), getattr(gd, key)) < 1e-10, key  # J_h⁺ by SVD vs LU: cond(J_h) ~ 1e2


# ----------------------------------------------------------------------------------------------- structure
@pytest.mark.parametrize("which", ["scara", "mixed"])
def test_reduced_inertia_and_skew_symmetry(which: str) -> None:
    """M̃ = TᵀMT is symmetric positive definite and dM̃/dt − 2C̃ is skew, with the exact
    dM̃/dt = ṪᵀMT + TᵀṀT + TᵀMṪ (Ṁ_f from hd.chains.mass_matrix_dot), at 20 random states (1e-12 of the terms)."""
    rng = np.random.default_rng(9)
    for _ in range(20):
        hand, theta, g, fm, extra = random_state(which, rng)
        dtheta, V = ref.admissible_velocity(hand, fm, theta, g, rng, extra=extra)
        cs = R.grasp_coordinates(hand, theta, g)
        w, v_N = R.redundant_coordinates(hand, theta, g, dtheta, V, coords=cs)
        rd = R.redundant_dynamics(hand, theta, g, w, v_N, coords=cs)
        np.testing.assert_allclose(rd.M_t, rd.M_t.T, atol=1e-15 * np.abs(rd.M_t).max())
        assert np.linalg.eigvalsh(rd.M_t).min() > 0
        n = hand.n
        M = np.zeros((n + 6, n + 6))
        M[:n, :n], M[n:, n:] = rd.M_f, rd.M_o
        dM = np.zeros_like(M)
        dM[:n, :n] = hd.chains.mass_matrix_dot(hand.fingers, theta, rd.dtheta)
        dMt = rd.dT.T @ M @ rd.T + rd.T.T @ dM @ rd.T + rd.T.T @ M @ rd.dT
        S = dMt - 2 * rd.C_t
        np.testing.assert_allclose(S + S.T, 0.0, atol=1e-12 * (np.abs(dMt).max() + np.abs(rd.C_t).max()))


def _flow(hand: hd.HandObjectSystem, theta: np.ndarray, g: np.ndarray, nu: np.ndarray, cs: R.GraspCoordinates,
          h: float, steps: int = 20) -> tuple[np.ndarray, np.ndarray]:
    """Move the grasp for time h along a constant ν (RK4, pose steps by the exponential of the stage twists)."""
    dt = h / steps
    th, gk = theta.copy(), g.copy()

    def f(t_: np.ndarray, g_: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return R.redundant_velocities(hand, t_, g_, nu[:cs.p], nu[cs.p:], coords=cs)

    for _ in range(steps):
        d1, V1 = f(th, gk)
        d2, V2 = f(th + dt / 2 * d1, gk @ hd.exp_se3(dt / 2 * V1))
        d3, V3 = f(th + dt / 2 * d2, gk @ hd.exp_se3(dt / 2 * V2))
        d4, V4 = f(th + dt * d3, gk @ hd.exp_se3(dt * V3))
        th = th + dt / 6 * (d1 + 2 * d2 + 2 * d3 + d4)
        gk = gk @ hd.exp_se3(dt / 6 * (V1 + 2 * V2 + 2 * V3 + V4))
    return th, gk


@pytest.mark.parametrize("which", ["scara", "mixed"])
def test_exact_derivatives_along_the_constrained_motion(which: str) -> None:
    """Ṫ, Ḣ, K̇_h, J̇_h against central differences of the fields T, H, K_h, J_h (fixed reference bases) along the
    motion with constant ν (1e-7 relative: step 1e-5, truncation ~h²; the RK4 sub-steps keep the grasp to 1e-15)."""
    rng = np.random.default_rng(10)
    hand, theta, g, _, _ = random_state(which, rng)
    cs = R.grasp_coordinates(hand, theta, g, H0=SCARA_H0 if which == "scara" else None)
    nu = rng.normal(size=cs.size) * 0.3
    if which == "scara":
        nu[3] = 0.0  # no tilt: the motion keeps the structure
    rd = R.redundant_dynamics(hand, theta, g, nu[:cs.p], nu[cs.p:], coords=cs)
    h = 1e-5
    plus, minus = _flow(hand, theta, g, nu, cs, h), _flow(hand, theta, g, nu, cs, -h)
    assert hd.hand.grasp_residual(hand, *plus).max() < 1e-13
    rp = R.redundant_dynamics(hand, *plus, nu[:cs.p], nu[cs.p:], coords=cs)
    rm = R.redundant_dynamics(hand, *minus, nu[:cs.p], nu[cs.p:], coords=cs)
    for field, deriv in (("T", "dT"), ("H", "dH"), ("K_h", "dK_h"), ("J_h", "dJ_h")):
        num = (getattr(rp, field) - getattr(rm, field)) / (2 * h)
        # plus 1e-10: rounding of the fields (1e-16) over the step (SCARA: H is constant where J_h has rank 6)
        np.testing.assert_allclose(getattr(rd, deriv), num, atol=1e-7 * np.abs(num).max() + 1e-10, err_msg=field)


# ----------------------------------------------------------------------------------------------- simulation
def test_simulation_matches_the_full_system_mixed_allegro() -> None:
    """0.1 s of the reduced equations (RK4 on (θ, g, w, v_N)) against the independent full system (RK4 on
    (θ, g, θ̇, V) with KKT accelerations), both at dt = 1 ms: object poses to 1e-9, joints to 1e-8, contact forces to
    1e-7 relative (the difference of two 4th-order integrations of different state variables, measured ~16x smaller
    per halving of dt); the reduced motion keeps the grasp to 1e-10 m."""
    rng = np.random.default_rng(11)
    hand, g = allegro_hand(ALLEGRO_THETA, "mixed")
    fm = ref.finger_models(hand)
    dtheta, V = ref.admissible_velocity(hand, fm, ALLEGRO_THETA, g, rng, scale=0.3)
    tau = hd.gravity_forces(hand.fingers, ALLEGRO_THETA) + rng.normal(size=16) * 0.002
    cs = R.grasp_coordinates(hand, ALLEGRO_THETA, g)
    w, v_N = R.redundant_coordinates(hand, ALLEGRO_THETA, g, dtheta, V, coords=cs)
    tr = R.simulate_redundant(hand, ALLEGRO_THETA, g, w, v_N, 0.1, 1e-3, tau=tau, coords=cs, forces=True)
    ths, gs, fs = ref.rk4_full(hand, fm, ALLEGRO_THETA, dtheta, g, V, tau, 0.1, 1e-3)
    assert np.abs(gs[-1] - gs[0]).max() > 1e-2  # the object does move
    assert np.abs(tr.g_po - gs).max() < 1e-9
    assert np.abs(tr.theta - ths).max() < 1e-8
    assert tr.f is not None and np.abs(tr.f - fs).max() < 1e-7 * np.abs(fs).max()
    assert tr.grasp_residual.max() < 1e-10


def test_simulation_matches_the_full_system_scara() -> None:
    """The SCARA grasp under holding torques plus a symmetric disturbance, from a symmetric velocity (turning and
    rising box): the motion stays where J_h has rank 6 (point symmetry keeps the tilt zero), and 0.1 s of the reduced
    equations match the full system (tolerances as above)."""
    rng = np.random.default_rng(12)
    hand, theta, g = scara_hand()
    fm = ref.finger_models(hand)
    E = np.zeros((8, 14))
    E[range(4), [8, 9, 11, 12]] = 1.0  # v_x, v_y, ω_x, ω_y = 0
    E[range(4, 8), range(4)] = 1.0
    E[range(4, 8), range(4, 8)] = -1.0  # both fingers alike
    dtheta, V = ref.admissible_velocity(hand, fm, theta, g, rng, scale=0.2, extra=E)
    N_o = hand.object_terms(g, np.zeros(6))[2]
    f_c = hd.optimal_contact_forces(hand.contacts, N_o)
    t1 = rng.normal(size=4) * 1e-4
    tau = hd.gravity_forces(hand.fingers, theta) + hd.hand_jacobian(hand, theta, g).T @ f_c + np.tile(t1, 2)
    cs = R.grasp_coordinates(hand, theta, g, H0=SCARA_H0)
    w, v_N = R.redundant_coordinates(hand, theta, g, dtheta, V, coords=cs)
    tr = R.simulate_redundant(hand, theta, g, w, v_N, 0.1, 1e-3, tau=tau, coords=cs, forces=True)
    ths, gs, fs = ref.rk4_full(hand, fm, theta, dtheta, g, V, tau, 0.1, 1e-3)
    assert np.abs(gs[-1] - gs[0]).max() > 1e-3
    assert np.abs(tr.g_po - gs).max() < 1e-9
    assert np.abs(tr.theta - ths).max() < 1e-8
    assert tr.f is not None and np.abs(tr.f - fs).max() < 1e-7 * np.abs(fs).max()
    assert tr.grasp_residual.max() < 1e-10


def test_planar_redundant_grasp() -> None:
    """Two planar 3R fingers with planar point contacts on a box (J_h 4x6, two internal motions): the reduced
    accelerations and forces equal handdyn's full KKT (hd.hand.full_accelerations, NumPy path; 1e-9)."""
    fingers = [hd.chains.place_chain(hd.planar_chain([0.05, 0.04, 0.03], [0.05, 0.04, 0.02]),
                              hd.make_se3(np.eye(3), [s * 0.08, -0.02, 0.0])) for s in (-1.0, 1.0)]
    theta = np.array([1.2, 0.6, 0.5, np.pi - 1.2, -0.6, -0.5])
    tips = hd.forward_kinematics(hd.ChainSet(fingers), theta)[:, :2, 3]
    mid = tips.mean(axis=0)
    g = np.array([[1.0, 0.0, mid[0]], [0.0, 1.0, mid[1]], [0.0, 0.0, 1.0]])

    def se2(a: float, p: np.ndarray) -> np.ndarray:
        return np.array([[np.cos(a), -np.sin(a), p[0]], [np.sin(a), np.cos(a), p[1]], [0.0, 0.0, 1.0]])

    contacts = [hd.Contact(se2(-np.pi / 2, tips[0] - mid), "point", mu=0.8),
                hd.Contact(se2(np.pi / 2, tips[1] - mid), "point", mu=0.8)]
    hand = hd.HandObjectSystem(fingers, contacts, 0.1, 2e-5, gravity=(0.0, -9.81, 0.0))
    cs = R.grasp_coordinates(hand, theta, g, H0=np.eye(3))
    assert (cs.p, cs.r) == (3, 2)
    rng = np.random.default_rng(13)
    for _ in range(5):
        w, v_N = rng.normal(size=3) * 0.1, rng.normal(size=2) * 0.5
        tau = rng.normal(size=6) * 0.01
        out = R.redundant_contact_forces(hand, theta, g, w, v_N, tau, coords=cs)
        dtheta, V = R.redundant_velocities(hand, theta, g, w, v_N, coords=cs)
        dd, dV, f = hd.hand.full_accelerations(hand, theta, dtheta, g, V, tau, dependent="lstsq")
        assert _rel(out.ddtheta, dd) < 1e-9 and _rel(out.dVb_po, dV) < 1e-9 and _rel(out.f, f) < 1e-9
    tr = R.simulate_redundant(hand, theta, g, np.array([0.0, 0.01, 0.1]), np.zeros(2), 0.05, 1e-3, coords=cs)
    assert tr.g_po.shape == (51, 3, 3) and tr.grasp_residual.max() < 1e-10


# ----------------------------------------------------------------------------------------------- bad input
def test_bad_input() -> None:
    hand, theta, g = scara_hand()
    cs = R.grasp_coordinates(hand, theta, g, H0=SCARA_H0)
    with pytest.raises(hd.ShapeError, match=r"w: expected shape \(5,\), got \(6,\)"):
        R.redundant_dynamics(hand, theta, g, np.zeros(6), np.zeros(2), coords=cs)
    with pytest.raises(hd.ShapeError, match=r"v_N: expected shape \(2,\), got \(1,\)"):
        R.redundant_dynamics(hand, theta, g, np.zeros(5), np.zeros(1), coords=cs)
    other, g2 = allegro_hand(ALLEGRO_THETA, "point")
    with pytest.raises(hd.InputError, match="coords: built for another hand"):
        R.redundant_dynamics(other, ALLEGRO_THETA, g2, np.zeros(5), np.zeros(2), coords=cs)
    with pytest.raises(hd.InputError, match=r"coords: expected a GraspCoordinates"):
        R.redundant_dynamics(hand, theta, g, np.zeros(5), np.zeros(2), coords="axes")  # type: ignore[arg-type]
    with pytest.raises(hd.InputError, match="method: expected one of"):
        R.redundant_dynamics(hand, theta, g, np.zeros(5), np.zeros(2), coords=cs, method="fast")
    g_off = g.copy()
    g_off[0, 3] += 1e-3
    with pytest.raises(hd.ConstraintViolationError, match="not a consistent grasp"):
        R.redundant_dynamics(hand, theta, g_off, np.zeros(5), np.zeros(2), coords=cs)
    with pytest.raises(hd.ConstraintViolationError, match=r"violate the grasp constraint"):
        R.redundant_coordinates(hand, theta, g, np.ones(8), np.zeros(6), coords=cs)
    with pytest.raises(hd.InputError, match=r"H0: expected a basis of the allowable object twists \(dimension 5\)"):
        R.grasp_coordinates(hand, theta, g, H0=np.eye(6)[:, :5])
    with pytest.raises(hd.InputError, match=r"K0: expected a basis of N\(J_h\) \(dimension 2\)"):
        R.grasp_coordinates(hand, theta, g, K0=np.eye(8)[:, :2])
    with pytest.raises(hd.InputError, match="t_final, dt: expected positive times"):
        R.simulate_redundant(hand, theta, g, np.zeros(5), np.zeros(2), 0.1, 0.0, coords=cs)

"""Grasp map and hand Jacobian: G against finite differences of a moving object, J_h against finite differences of
the finger motion on the Allegro hand, the grasp constraint J_h θ̇ = Gᵀ V along an integrated motion that keeps the
contacts, batching, manipulability and redundancy of the book's grasps, and input checks."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

import handdyn as hd

BATCH_SHAPES = [(), (1,), (3, 1, 2, 1)]
MODELS = ("frictionless", "point", "soft")


def _contact(model: str, g: np.ndarray) -> hd.Contact:
    kw = {"frictionless": {}, "point": {"mu": 0.5}, "soft": {"mu": 0.5, "gamma": 0.01}}[model]
    return hd.Contact(g, model, **kw)


def _se2(angle: float, p: np.ndarray) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, p[0]], [s, c, p[1]], [0.0, 0.0, 1.0]])


# ------------------------------------------------------------------------------------------- grasp map
def _contact_velocity_fd(g_po: np.ndarray, g_oc: np.ndarray, xi: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """(v, ω) of the object at the contact frame, in contact axes, by central differences of the moving object
    g_po(t) = g_po exp(ξ̂ t): v = R_pcᵀ d/dt(g_po(t) p_oc), ω = R_pcᵀ vee(Ṙ_po R_poᵀ)."""
    gp = g_po @ hd.exp_se3(xi * h)
    gm = g_po @ hd.exp_se3(-xi * h)
    p = g_oc[:3, 3]
    v_p = (gp[:3, :3] @ p + gp[:3, 3] - gm[:3, :3] @ p - gm[:3, 3]) / (2 * h)
    w_hat = (gp[:3, :3] - gm[:3, :3]) / (2 * h) @ g_po[:3, :3].T
    w_p = hd.lie.vee_so3(w_hat)
    R_pc = g_po[:3, :3] @ g_oc[:3, :3]
    return np.concatenate([R_pc.T @ v_p, R_pc.T @ w_p])


def test_grasp_map_against_finite_differences(rng: np.random.Generator) -> None:
    """Gᵀ V^b_po equals the contact-frame velocities of the moving object, restricted by B_c (MLS §5.2)."""
    for _ in range(10):
        g_po = hd.exp_se3(rng.normal(size=6))
        frames = hd.exp_se3(0.1 * rng.normal(size=(3, 6)))
        models = rng.choice(MODELS, size=3)
        cs = [_contact(m, g) for m, g in zip(models, frames)]
        G = hd.grasp_map(cs)
        xi = rng.normal(size=6)
        fd = np.concatenate([c.B.T @ _contact_velocity_fd(g_po, c.g_oc, xi) for c in cs])
        np.testing.assert_allclose(G.T @ xi, fd, atol=1e-8)  # central differences, h = 1e-6: error ~ h² |ξ|³


def test_planar_grasp_map_against_finite_differences(rng: np.random.Generator) -> None:
    for _ in range(10):
        th, x, y = rng.normal(size=3)
        g_po = _se2(th, np.array([x, y]))
        cs = [
            hd.Contact(_se2(a, rng.normal(size=2) * 0.1), m, **({"mu": 0.4} if m == "point" else {}))
            for a, m in zip(rng.uniform(-3, 3, 3), ("point", "frictionless", "point"))
        ]
        G = hd.grasp_map(cs)
        assert G.shape == (3, 5)
        v = rng.normal(size=3)  # planar body twist (vx, vy, ωz)
        xi = np.array([v[0], v[1], 0.0, 0.0, 0.0, v[2]])
        g3 = np.eye(4)
        g3[:2, :2], g3[:2, 3] = g_po[:2, :2], g_po[:2, 2]
        fd = []
        for c in cs:
            g_oc3 = np.eye(4)
            g_oc3[:2, :2], g_oc3[:2, 3] = c.g_oc[:2, :2], c.g_oc[:2, 2]
            vel = _contact_velocity_fd(g3, g_oc3, xi)
            fd.append(vel[[0, 1]] if c.model == "point" else vel[[1]])
        np.testing.assert_allclose(G.T @ v, np.concatenate(fd), atol=1e-8)


@given(shape=st.sampled_from(BATCH_SHAPES), seed=st.integers(0, 2**32 - 1))
def test_grasp_map_batched_equals_single(shape: tuple[int, ...], seed: int) -> None:
    rng = np.random.default_rng(seed)
    frames = hd.exp_se3(rng.normal(size=shape + (3, 6)))
    models = ["soft", "point", "frictionless"]
    G = hd.grasp_map(frames, models)
    assert G.shape == shape + (6, 8)
    for idx in np.ndindex(*shape):
        ref = hd.grasp_map([_contact(m, frames[idx][i]) for i, m in enumerate(models)])
        np.testing.assert_allclose(G[idx], ref, atol=0, rtol=0)  # the same arithmetic


def test_grasp_map_errors() -> None:
    with pytest.raises(hd.InputError, match="contacts: expected at least one contact, got an empty list"):
        hd.grasp_map([])
    with pytest.raises(hd.InputError, match="model: needed with an array of contact frames"):
        hd.grasp_map(np.tile(np.eye(4), (2, 1, 1)))
    with pytest.raises(hd.ShapeError, match="model: expected one model or 2"):
        hd.grasp_map(np.tile(np.eye(4), (2, 1, 1)), ["point"] * 3)
    with pytest.raises(hd.InputError, match="cannot mix planar"):
        hd.grasp_map([hd.Contact(np.eye(4), "point", mu=0.5), hd.Contact(np.eye(3), "point", mu=0.5)])
    bad = np.tile(np.eye(4), (2, 1, 1))
    bad[1, 0, 0] = 2.0
    with pytest.raises(hd.InputError, match="contacts: rotation part is not orthonormal"):
        hd.grasp_map(bad, "point")


# ------------------------------------------------------------------------------------------- hand Jacobian
def _allegro_grasp(allegro: list[hd.Chain], model: str = "point") -> tuple[list, list, np.ndarray, list]:
    """A consistent grasp with the Allegro hand: fingertip points are the contact points, the object frame at
    their centroid, normals from the fingertips towards the centroid."""
    thetas = [np.array([0.1, 0.6, 0.6, 0.5]) for _ in allegro[:3]] + [np.array([1.2, 0.6, 0.7, 0.9])]
    tips = np.array([hd.forward_kinematics(ch, th)[:3, 3] for ch, th in zip(allegro, thetas)])
    c = tips.mean(axis=0)
    g_po = hd.make_se3(np.eye(3), c)
    contacts = []
    for p in tips:
        n = (c - p) / np.linalg.norm(c - p)
        t = np.cross(n, [0.3, 0.2, 0.9])
        t /= np.linalg.norm(t)
        contacts.append(_contact(model, hd.make_se3(np.stack([t, np.cross(n, t), n], axis=1), p - c)))
    return list(allegro), thetas, g_po, contacts


@pytest.mark.parametrize("model", ["point", "soft"])
def test_contact_jacobian_against_finite_differences(allegro: list[hd.Chain], model: str) -> None:
    """Rows of J_h: velocity of the fingertip material point at the contact (contact axes) and, for soft
    fingers, the angular velocity about the normal, by central differences of the finger's forward kinematics."""
    chains, thetas, g_po, cs = _allegro_grasp(allegro, model)
    g_pcs = hd.grasp.contact_frames(g_po, cs)
    J = hd.grasp.hand_jacobian_from_chains(chains, thetas, g_pcs, cs)
    m = cs[0].m
    assert J.shape == (4 * m, 16)
    rng = np.random.default_rng(3)
    h = 1e-6
    for i, (ch, th, gpc) in enumerate(zip(chains, thetas, g_pcs)):
        g0 = hd.forward_kinematics(ch, th)
        p_t = hd.inv_se3(g0) @ np.append(gpc[:3, 3], 1.0)  # the material point, in tool coordinates
        for _ in range(3):
            dth = rng.normal(size=4)
            gp, gm = hd.forward_kinematics(ch, th + h * dth), hd.forward_kinematics(ch, th - h * dth)
            v = ((gp @ p_t) - (gm @ p_t))[:3] / (2 * h)
            w = hd.lie.vee_so3((gp[:3, :3] - gm[:3, :3]) / (2 * h) @ g0[:3, :3].T)
            R = gpc[:3, :3]
            fd = np.concatenate([R.T @ v, R.T @ w])[list(cs[i].columns)]
            Ji = hd.grasp.contact_jacobian(ch, th, gpc, cs[i])
            np.testing.assert_allclose(Ji @ dth, fd, atol=1e-8)  # central differences, h = 1e-6
            np.testing.assert_allclose(J[m * i : m * (i + 1), 4 * i : 4 * (i + 1)], Ji, atol=0)


def test_grasp_constraint_along_a_motion_that_keeps_the_contacts(allegro: list[hd.Chain]) -> None:
    """Move the object with a constant body twist, drive the fingers with θ̇ = J_h⁺ Gᵀ V^b (the Allegro grasp is
    manipulable and redundant), integrate, and check that the fingertip material points stay on the object's
    contact points and that J_h θ̇ = Gᵀ V^b holds throughout."""
    chains, thetas, g_po0, cs = _allegro_grasp(allegro, "point")
    G = hd.grasp_map(cs)
    xi = np.array([0.02, -0.01, 0.015, 0.3, -0.2, 0.25])  # m/s and rad/s, body twist of the object
    g_oc = np.stack([c.g_oc for c in cs])
    tool_pts = [
        hd.inv_se3(hd.forward_kinematics(ch, th)) @ np.append((g_po0 @ c.g_oc)[:3, 3], 1.0)
        for ch, th, c in zip(chains, thetas, cs)
    ]

    def g_po(t: float) -> np.ndarray:
        return g_po0 @ hd.exp_se3(xi * t)

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        ths = np.split(y, 4)
        J = hd.grasp.hand_jacobian_from_chains(chains, ths, g_po(t) @ g_oc, cs, check=False)
        return np.linalg.lstsq(J, G.T @ xi, rcond=None)[0]

    T = 0.25  # the fingers stay well away from singular postures (smallest singular value of J_h > 0.015)
    sol = solve_ivp(rhs, (0.0, T), np.concatenate(thetas), rtol=1e-10, atol=1e-12, dense_output=True)
    assert sol.success
    worst = 0.0
    for t in np.linspace(0.0, T, 9):
        ths = np.split(sol.sol(t), 4)
        for ch, th, c, pt in zip(chains, ths, cs, tool_pts):
            finger_point = (hd.forward_kinematics(ch, th) @ pt)[:3]
            object_point = (g_po(t) @ c.g_oc)[:3, 3]
            worst = max(worst, float(np.linalg.norm(finger_point - object_point)))
        J = hd.grasp.hand_jacobian_from_chains(chains, ths, g_po(t) @ g_oc, cs)
        np.testing.assert_allclose(J @ rhs(t, sol.sol(t)), G.T @ xi, atol=1e-12)  # the fingers keep up exactly
    assert worst < 1e-8  # integration tolerance (rtol 1e-10 over 0.25 s of a ~5 mm, 6° motion)


def test_planar_grasp_constraint_and_square_hand_jacobian() -> None:
    grasp = hd.systems.planar_two_finger_grasp()
    J = grasp.J_h()
    assert J.shape == (4, 4) and np.linalg.matrix_rank(J) == 4
    v = np.array([0.01, 0.02, 0.3])  # planar body twist of the box

    def g_po(t: float) -> np.ndarray:
        xi = np.array([v[0], v[1], 0.0, 0.0, 0.0, v[2]]) * t
        g = hd.exp_se3(xi)
        g2 = np.eye(3)
        g2[:2, :2], g2[:2, 2] = g[:2, :2], g[:2, 3]
        return grasp.g_po @ g2

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        frames = hd.grasp.contact_frames(g_po(t), grasp.contacts)
        Jt = hd.grasp.hand_jacobian_from_chains(grasp.fingers, np.split(y, 2), frames, grasp.contacts)
        return np.linalg.solve(Jt, grasp.G.T @ v)

    sol = solve_ivp(rhs, (0.0, 0.3), np.concatenate(grasp.theta), rtol=1e-10, atol=1e-12)
    ths = np.split(sol.y[:, -1], 2)
    frames = hd.grasp.contact_frames(g_po(0.3), grasp.contacts)
    for ch, th, gpc in zip(grasp.fingers, ths, frames):
        # a planar point contact with friction keeps the fingertip (the tool point) on the contact point
        np.testing.assert_allclose(hd.forward_kinematics(ch, th)[:2, 3], gpc[:2, 2], atol=1e-8)


def test_hand_jacobian_errors(allegro: list[hd.Chain]) -> None:
    chains, thetas, g_po, cs = _allegro_grasp(allegro)
    with pytest.raises(hd.ShapeError, match="chains, thetas: expected one finger per contact"):
        hd.grasp.hand_jacobian_from_chains(chains[:3], thetas, hd.grasp.contact_frames(g_po, cs), cs)
    with pytest.raises(hd.ShapeError, match=r"g_pc: expected shape \(\.\.\., 4, 4\)"):
        hd.grasp.contact_jacobian(chains[0], thetas[0], np.eye(3), cs[0])
    with pytest.raises(hd.InputError, match=r"chain: expected a handdyn\.Chain"):
        hd.grasp.contact_jacobian("finger", thetas[0], np.eye(4), cs[0])  # type: ignore[arg-type]


# ------------------------------------------------------------------------------------------- properties
def test_scara_grasp_is_redundant_and_not_manipulable() -> None:
    """MLS §5.5: two SCARA fingers with soft contacts, each finger 4 joints for 3 transmissible directions."""
    grasp = hd.systems.scara_two_finger_grasp()
    G, J = grasp.G, grasp.J_h()
    props = hd.grasp_properties(G, J)
    assert (props.rank_G, props.rank_J_h) == (6, 6)
    assert props.redundant and props.internal_motions.shape == (8, 2)
    assert not props.manipulable and props.structural_forces.shape == (8, 2)
    np.testing.assert_allclose(J @ props.internal_motions, 0, atol=1e-15)
    np.testing.assert_allclose(props.structural_forces.T @ J, 0, atol=1e-15)
    # the unreachable object motion is the rotation about the line through the contacts (the x axis)
    u = props.unreachable_motions
    assert u.shape == (6, 1)
    np.testing.assert_allclose(np.abs(u[:, 0]), [0, 0, 0, 1, 0, 0], atol=1e-12)
    # the structural forces are the torsions about the horizontal normals (f_4 of each contact): the basis spans
    # exactly {e_4, e_8} (the two singular values are equal, so the basis is defined only up to a rotation)
    S = props.structural_forces
    expected = np.zeros((8, 8))
    expected[3, 3] = expected[7, 7] = 1.0
    np.testing.assert_allclose(S @ S.T, expected, atol=1e-12)
    assert props.controllable_internal_forces.shape == (8, 1)  # the squeeze; the opposed torsions are structural
    assert "redundant: yes" in props.describe() and "manipulable: no" in str(props)
    assert hd.force_closure(grasp.contacts).is_force_closure


def test_allegro_point_grasp_is_manipulable_and_redundant(allegro: list[hd.Chain]) -> None:
    chains, thetas, g_po, cs = _allegro_grasp(allegro)
    J = hd.grasp.hand_jacobian_from_chains(chains, thetas, hd.grasp.contact_frames(g_po, cs), cs)
    props = hd.grasp_properties(hd.grasp_map(cs), J)
    assert props.manipulable and props.redundant and props.internal_motions.shape == (16, 4)
    assert props.structural_forces.shape == (12, 0) and props.internal_forces.shape == (12, 6)
    assert "manipulable: yes" in props.describe()


def test_book_grasps_are_consistent() -> None:
    for grasp in (hd.systems.planar_two_finger_grasp(), hd.systems.scara_two_finger_grasp()):
        assert grasp.fingertip_error() < 1e-12
        for ch in grasp.fingers:
            assert np.all(np.linalg.eigvalsh(ch.link_inertias) > 0)  # realistic, positive definite inertias
            assert 0.001 < np.trace(ch.link_inertias[0][:3, :3]) / 3 < 1.0  # link masses of grams to a kilogram
    three = hd.systems.three_soft_finger_grasp()
    assert three.fingers == () and three.G.shape == (6, 12)
    with pytest.raises(hd.InputError, match="has no finger chains"):
        three.J_h()
    # gravity wrench: weight along −z of the palm, in object coordinates
    np.testing.assert_allclose(three.gravity_wrench(), [0, 0, -0.2 * 9.81, 0, 0, 0])


def test_scara_finger_kinematics_closed_form() -> None:
    """Forward kinematics of the SCARA finger against its closed form (the SCARA example of MLS §3.2, links along x)."""
    ch = hd.systems.scara_finger()
    l1, l2, l3, h = 0.05, 0.04, 0.02, 0.02
    rng = np.random.default_rng(1)
    for th in rng.uniform(-2, 2, size=(10, 4)):
        g = hd.forward_kinematics(ch, th)
        s1, s12, s123 = th[0], th[0] + th[1], th[0] + th[1] + th[2]
        p = [
            l1 * np.cos(s1) + l2 * np.cos(s12) + l3 * np.cos(s123),
            l1 * np.sin(s1) + l2 * np.sin(s12) + l3 * np.sin(s123),
            h + th[3],
        ]
        np.testing.assert_allclose(g[:3, 3], p, atol=1e-15)
        np.testing.assert_allclose(g[:3, :3], hd.lie.exp_rotation([0, 0, 1], s123), atol=1e-15)

"""Hierarchical control structures (MLS 6.5.2): robots, attach, state up / forces down, controllers at nodes.

References: the direct hand–object formulas of hand.py (``hd.object_dynamics``, ``hd.object_wrench``,
``hd.contact_forces``, ``hd.object_acceleration``), themselves checked against an independent KKT solve in
test_hand.py (reused here for the two-level tree: Pinocchio fingers, Newton–Euler object written there); a merged
rigid body computed here by the parallel-axis theorem; SE(2) errors written here in closed form; finite
differences along the constrained motion; the linear error dynamics of computed torque.

Hands: the book's planar two-finger grasp (4 joints, planar point contacts), two Allegro fingers (index and thumb)
with soft contacts (8 x 8 J_h), three TriFinger fingers with point contacts (9 x 9).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import handdyn as hd

# 1e-10 relative to the largest entry: the tree and hand.py evaluate the same products in another order, so they
# agree to rounding (~1e-15); 1e-10 is the bar.
TOL = 1e-10


def close(a: np.ndarray, b: np.ndarray, tol: float = TOL) -> None:
    a, b = np.asarray(a), np.asarray(b)
    np.testing.assert_allclose(a, b, rtol=0, atol=tol * max(np.abs(b).max(), 1e-300))


# ----------------------------------------------------------------------------------------------- hands
BG = hd.systems.planar_two_finger_grasp()
BASES = np.array([[-0.06, -0.02], [0.06, -0.02]])
ELBOWS = (1.0, -1.0)
LINKS = (0.06, 0.05)


def planar_hand() -> hd.HandObjectSystem:
    return hd.HandObjectSystem(list(BG.fingers), BG.contacts, BG.mass, BG.inertia[3:, 3:], gravity=(0, -9.81, 0))


def se2(angle: float, p: np.ndarray) -> np.ndarray:
    g = np.eye(3)
    g[:2, :2] = [[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]]
    g[:2, 2] = p
    return g


def planar_ik(g_po: np.ndarray) -> np.ndarray:
    """Finger joints that put both fingertips on the box's contact points (2R inverse kinematics written here)."""
    l1, l2 = LINKS
    out = []
    for c, base, elbow in zip(BG.contacts, BASES, ELBOWS):
        x, y = g_po[:2, :2] @ c.g_oc[:2, 2] + g_po[:2, 2] - base
        c2 = (x * x + y * y - l1 * l1 - l2 * l2) / (2 * l1 * l2)
        t2 = elbow * np.arccos(c2)
        out += [np.arctan2(y, x) - np.arctan2(l2 * np.sin(t2), l1 + l2 * np.cos(t2)), t2]
    return np.array(out)


def planar_state(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    g = se2(rng.uniform(-0.2, 0.2), BG.g_po[:2, 2] + rng.uniform(-0.008, 0.008, 2))
    return planar_ik(g), g, rng.normal(size=3) * np.array([0.05, 0.05, 1.0])


def trifinger_fingers() -> list[hd.Chain]:
    f = hd.chain_from_urdf(hd.chains.finger_edu_urdf(), tip="finger_tip_link")
    return [hd.chains.place_chain(f, hd.make_se3(hd.exp_so3([0, 0, 2 * np.pi * i / 3]), [0, 0, 0])) for i in range(3)]


TRI = trifinger_fingers()
TRI_THETA = np.tile([0.0, 0.7, -1.4], 3)
ALLEGRO = hd.allegro_hand()
ALLEGRO2_THETA = np.array([0.1, 0.6, 0.6, 0.6, 1.2, 0.3, 0.4, 0.6])  # index, thumb


def random_rotation(rng: np.random.Generator, size: float = 1.0) -> np.ndarray:
    return hd.exp_so3(rng.normal(size=3) * size)


def spatial_hand(
    which: str, rng: np.random.Generator
) -> tuple[hd.HandObjectSystem, np.ndarray, np.ndarray, np.ndarray]:
    """A consistent grasp at a random posture with the object frame turned at random, and a random twist."""
    if which == "trifinger":
        theta = TRI_THETA + rng.uniform(-0.25, 0.25, 9)
        fingers, kw = TRI, dict(mass=0.08, inertia=3e-5 * np.eye(3), model="point", mu=1.0)
    else:
        theta = ALLEGRO2_THETA + rng.uniform(-0.15, 0.15, 8)
        fingers, kw = (
            [ALLEGRO[0], ALLEGRO[3]],
            dict(mass=0.1, inertia=np.diag([1e-4, 1.2e-4, 0.8e-4]), model="soft", mu=1.0, gamma=0.01),
        )
    pts = (hd.forward_kinematics(hd.ChainSet(fingers), theta))[:, :3, 3]
    g0 = hd.make_se3(random_rotation(rng), pts.mean(axis=0))
    hand, g = hd.HandObjectSystem.from_fingertips(fingers, theta, kw.pop("mass"), kw.pop("inertia"), g_po=g0, **kw)
    V = rng.normal(size=6) * np.array([0.05, 0.05, 0.05, 1.0, 1.0, 1.0])
    return hand, theta, g, V


def any_state(which: str, rng: np.random.Generator) -> tuple[hd.HandObjectSystem, np.ndarray, np.ndarray, np.ndarray]:
    if which == "planar":
        th, g, V = planar_state(rng)
        return planar_hand(), th, g, V
    return spatial_hand(which, rng)


def attach_hand(hand: hd.HandObjectSystem, per_finger: bool = False) -> hd.control.hierarchy.Attached:
    """The hand–object system built with attach in the test: fingers + object + (G, J_h)."""
    if per_finger:
        fingers = [hd.ChainRobot(c.with_gravity(hand.gravity)) for c in hand.fingers.chains]
    else:
        fingers = [hd.ChainRobot(hand.fingers)]
    body = hd.BodyRobot(hand.body, hand.gravity, planar=hand.planar, name="box")
    return hd.attach(
        [*fingers, body],
        hand.G,
        J=lambda fs, ps: hd.hand_jacobian(hand, fs.flat_x, ps.x),
        dJ=lambda fs, ps: hd.hand.hand_jacobian_dot(hand, fs.flat_x, fs.v, ps.x, ps.v),
        name="hand",
    )


HANDS = ["planar", "allegro2", "trifinger"]


# ----------------------------------------------------------------------------------------------- attach = hand.py
@pytest.mark.parametrize("which", HANDS)
@pytest.mark.parametrize("per_finger", [False, True])
def test_attach_gives_the_hand_object_dynamics(which: str, per_finger: bool) -> None:
    """M~, C~, N~ of the attach-built hand equal hd.object_dynamics at 20 random consistent states (1e-10), with
    the state coming down (object twist given) and coming up (finger velocities measured, V = G^+T J_h dθ)."""
    rng = np.random.default_rng(10)
    for _ in range(20):
        hand, th, g, V = any_state(which, rng)
        robot = attach_hand(hand, per_finger)
        M, C, N = hd.object_dynamics(hand, th, g, V)
        configs = [th[sl] for sl in hand.fingers.slices()] if per_finger else [th]
        down = robot.state_down([*configs, g], V)
        dth = hd.hand_state_from_object(hand, th, g, V)
        meas = [(th[sl], dth[sl]) for sl in hand.fingers.slices()] if per_finger else [(th, dth)]
        up = robot.state_up([*meas, g])
        close(up.v, V)  # the object twist recovered from the fingers
        # consistent measurements satisfy the constraint (velocities ~0.1 m/s: rounding ~1e-17)
        np.testing.assert_allclose(up.residual, 0.0, atol=1e-14)
        for s in (down, up):
            close(s.M, M)
            close(s.C, C)
            close(s.N, N)
            close(s.fingers.v, dth)


@pytest.mark.parametrize("which", HANDS)
def test_forces_down_give_the_hand_torques(which: str) -> None:
    """A wrench at the object node goes down as tau = J_h^T (G^+ F + f_N): equal to the direct formula, and
    hd.object_wrench(tau) = F; the internal force changes hd.contact_forces by f_N and the motion not at all."""
    rng = np.random.default_rng(11)
    for _ in range(10):
        hand, th, g, V = any_state(which, rng)
        robot = attach_hand(hand)
        s = robot.state_down([th, g], V)
        F = rng.normal(size=hand.dim)
        J_h = hd.hand_jacobian(hand, th, g)
        tau_ref = J_h.T @ np.linalg.pinv(hand.G) @ F
        out = robot.forces_down(s, F)
        close(out.torques, tau_ref)
        close(hd.object_wrench(hand, th, out.torques, g), F)
        close(out.f_c, np.linalg.pinv(hand.G) @ F)
        assert out.node("box").F.tolist() == [0.0] * hand.dim  # the payload is passive
        # internal forces
        E = hd.internal_force_basis(hand.G)
        fN = E @ rng.normal(size=E.shape[1])
        out2 = robot.forces_down(s, F, internal={"hand": fN})
        close(out2.torques, tau_ref + J_h.T @ fN)
        f1 = hd.contact_forces(hand, th, g, V, out.torques)
        f2 = hd.contact_forces(hand, th, g, V, out2.torques)
        close(f2 - f1, fN, 1e-9)  # differences of forces of size ~|F|: 1e-9 of |f_N|
        close(
            hd.object_acceleration(hand, th, g, V, out2.torques),
            hd.object_acceleration(hand, th, g, V, out.torques),
            1e-9,
        )
        # the tree's own contact-force query is hd.contact_forces
        close(robot.constraint_forces(s, out2.torques), f2)


@pytest.mark.parametrize("which", ["planar", "trifinger"])
@pytest.mark.parametrize("fast", [False, True])
def test_hand_robot_builder_and_pose_map(which: str, fast: bool) -> None:
    """hd.hand_robot(hand) gives the same terms, through the tree's attach formula (fast_terms=False) or through
    one hd.grasp_dynamics call (fast_terms=True, which must also agree with the generic X, dX and children's
    terms); its pose map recovers g_po from the finger-side contact points (state goes up: x_b = g(x_f)), exactly
    at a consistent grasp."""
    rng = np.random.default_rng(12)
    for _ in range(5):
        hand, th, g, V = any_state(which, rng)
        robot = hd.hand_robot(hand, fast_terms=fast)
        dth = hd.hand_state_from_object(hand, th, g, V)
        s = robot.state_up([(th, dth), None])
        close(s.x, g, 1e-12)
        M, C, N = hd.object_dynamics(hand, th, g, V)
        close(s.M, M)
        close(s.C, C)
        close(s.N, N)
        assert robot.leaves[0].name == "fingers" and robot.leaves[1].name == "object"
        if fast:
            generic = attach_hand(hand).state_up([(th, dth), g])
            close(s.X, generic.X)
            close(s.dX, generic.dX)
            for a, b in zip(s.fingers.terms + s.payload.terms, generic.fingers.terms + generic.payload.terms):
                close(a, b)


def test_hand_robot_with_one_robot_per_finger() -> None:
    hand, th, g, V = any_state("allegro2", np.random.default_rng(13))
    fingers = [hd.ChainRobot(c.with_gravity(hand.gravity)) for c in hand.fingers.chains]
    robot = hd.hand_robot(hand, fingers)
    s = robot.state_down([th[:4], th[4:], g], V)
    M, C, N = hd.object_dynamics(hand, th, g, V)
    close(s.M, M)
    close(s.C, C)
    close(s.N, N)
    # two soft contacts on a line: the points do not fix the rotation about that line
    with pytest.raises(hd.SingularConfigurationError, match="contact points are collinear"):
        robot.state_up([(th[:4], np.zeros(4)), (th[4:], np.zeros(4)), None])


# ----------------------------------------------------------------------------------------------- trees
def point_rows(p: np.ndarray) -> np.ndarray:
    """[I, -p^]: the velocity of the point p from a spatial twist (v, w): v + w x p."""
    return np.hstack([np.eye(3), -hd.hat_so3(p)])


def finger_node(hand: hd.HandObjectSystem) -> hd.control.hierarchy.Attached:
    """MLS's "finger" robot: the fingers in the coordinates of their contact points' velocities (palm frame;
    planar: x, y), a massless payload, G = I, J(θ) = [I, -p^] J^s per finger, exact dJ."""
    rows = [0, 1] if hand.planar else [0, 1, 2]
    r = len(rows)
    k, n = hand.k, hand.n

    def points(t: np.ndarray) -> np.ndarray:
        return hd.hand.contact_frames_finger(hand, t)[:, :3, 3]

    def J(fs: hd.control.hierarchy.RobotState, ps: hd.control.hierarchy.RobotState) -> np.ndarray:
        t = fs.x
        Js, p = hd.spatial_jacobian(hand.fingers, t), points(t)
        out = np.zeros((r * k, n))
        for i, sl in enumerate(hand.fingers.slices()):
            out[r * i : r * i + r, sl] = (point_rows(p[i]) @ Js[6 * i : 6 * i + 6, sl])[rows]
        return out

    def dJ(fs: hd.control.hierarchy.RobotState, ps: hd.control.hierarchy.RobotState) -> np.ndarray:
        t, dt = fs.x, fs.v
        Js, dJs, p = (
            hd.spatial_jacobian(hand.fingers, t),
            hd.chains.spatial_jacobian_dot(hand.fingers, t, dt),
            points(t),
        )
        out = np.zeros((r * k, n))
        for i, sl in enumerate(hand.fingers.slices()):
            Ji, dJi = Js[6 * i : 6 * i + 6, sl], dJs[6 * i : 6 * i + 6, sl]
            dp = point_rows(p[i]) @ Ji @ dt[sl]
            out[r * i : r * i + r, sl] = (np.hstack([np.zeros((3, 3)), -hd.hat_so3(dp)]) @ Ji + point_rows(p[i]) @ dJi)[
                rows
            ]
        return out

    return hd.attach(
        [hd.ChainRobot(hand.fingers, name="fingers"), hd.control.hierarchy.Coordinates(r * k, "tips")],
        np.eye(r * k),
        J,
        dJ=dJ,
        pose=lambda fs: points(fs.x)[:, rows].ravel(),
        name="finger",
    )


def object_G(hand: hd.HandObjectSystem, which: str) -> tuple[object, object]:
    """G(g_po) with G^T rows R [I, -q^] (the velocity of the object's contact point q_i, palm frame) and dG."""
    q = hand.g_oc[:, :3, 3]
    if hand.planar:
        blocks = [np.array([[1.0, 0.0, -qi[1]], [0.0, 1.0, qi[0]]]) for qi in q]

        def G(fs: hd.control.hierarchy.RobotState, ps: hd.control.hierarchy.RobotState) -> np.ndarray:
            R = ps.x[:2, :2]
            return np.vstack([R @ b for b in blocks]).T

        def dG(fs: hd.control.hierarchy.RobotState, ps: hd.control.hierarchy.RobotState) -> np.ndarray:
            R, w = ps.x[:2, :2], ps.v[2]
            dR = R @ np.array([[0.0, -w], [w, 0.0]])
            return np.vstack([dR @ b for b in blocks]).T
    else:
        blocks = [point_rows(qi) for qi in q]

        def G(fs: hd.control.hierarchy.RobotState, ps: hd.control.hierarchy.RobotState) -> np.ndarray:
            R = ps.x[:3, :3]
            return np.vstack([R @ b for b in blocks]).T

        def dG(fs: hd.control.hierarchy.RobotState, ps: hd.control.hierarchy.RobotState) -> np.ndarray:
            R = ps.x[:3, :3]
            return np.vstack([R @ hd.hat_so3(ps.v[3:]) @ b for b in blocks]).T

    return G, (dG if which == "exact" else "complex-step")


@pytest.mark.parametrize("which", ["planar", "trifinger"])
@pytest.mark.parametrize("deriv", ["exact", "complex-step"])
def test_two_level_tree_of_mls_figure(which: str, deriv: str) -> None:
    """The tree of MLS §6.5.2's grasping controller: fingers -> "finger" robot (contact-point coordinates,
    massless) -> object with a state-dependent G(g_po): the same M~, C~, N~ and torques as the direct formulas
    (1e-10). With dG by complex step the same to 1e-10 as well."""
    rng = np.random.default_rng(14)
    for _ in range(8):
        hand, th, g, V = any_state(which, rng)
        G, dG = object_G(hand, deriv)
        finger = finger_node(hand)
        body = hd.BodyRobot(hand.body, hand.gravity, planar=hand.planar, name="box")
        robot = hd.attach([finger, body], G, np.eye(finger.dim), dG=dG, name="hand")
        assert [n.name for n in robot.nodes] == ["hand", "finger", "fingers", "tips", "box"]
        dth = hd.hand_state_from_object(hand, th, g, V)
        s = robot.state_up([(th, dth), None, g])
        close(s.v, V)
        M, C, N = hd.object_dynamics(hand, th, g, V)
        close(s.M, M)
        close(s.C, C)
        close(s.N, N)
        # the finger node's own coordinates: the contact points, their velocities J θ̇
        tips = s.node("finger")
        close(tips.x, hd.hand.contact_frames_finger(hand, th)[:, : (2 if hand.planar else 3), 3].ravel())
        F = rng.normal(size=hand.dim)
        out = robot.forces_down(s, F)
        close(out.torques, hd.hand_jacobian(hand, th, g).T @ np.linalg.pinv(hand.G) @ F)


def test_two_level_tree_against_independent_kkt() -> None:
    """Object accelerations of the two-level tree under random torques against test_hand's independent KKT
    solve (Pinocchio fingers, Newton–Euler object), 1e-8 as there."""
    from tests.hand.test_hand import _independent_kkt

    rng = np.random.default_rng(15)
    for _ in range(5):
        hand, th, g, V = any_state("trifinger", rng)
        G, dG = object_G(hand, "exact")
        finger = finger_node(hand)
        robot = hd.attach([finger, hd.BodyRobot(hand.body, hand.gravity)], G, np.eye(9), dG=dG)
        dth = hd.hand_state_from_object(hand, th, g, V)
        s = robot.state_up([(th, dth), None, g])
        tau = rng.normal(size=9) * 0.05
        # F = X^T τ through the two levels: the finger node's force is J^-T τ, the object's G of that
        F = s.X.T @ s.fingers.X.T @ tau
        dV = robot.forward_dynamics(s, F)
        _, dV_ref, _ = _independent_kkt(hand, th, dth, g, V, tau)
        close(dV, dV_ref, 1e-8)


def _flow(
    hand: hd.HandObjectSystem, theta: np.ndarray, g: np.ndarray, V: np.ndarray, h: float, steps: int = 20
) -> tuple[np.ndarray, np.ndarray]:
    """The grasp moved along a constant body twist for time h (RK4 on θ̇ = J_h^-1 G^T V, exact pose steps)."""
    dt = h / steps
    th, gk = theta.copy(), g.copy()
    for _ in range(steps):
        g_half, g_full = hd.chains.integrate_pose(gk, V, dt / 2), hd.chains.integrate_pose(gk, V, dt)
        k1 = hd.hand_state_from_object(hand, th, gk, V)
        k2 = hd.hand_state_from_object(hand, th + dt / 2 * k1, g_half, V)
        k3 = hd.hand_state_from_object(hand, th + dt / 2 * k2, g_half, V)
        k4 = hd.hand_state_from_object(hand, th + dt * k3, g_full, V)
        th, gk = th + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4), g_full
    return th, gk


def test_tree_passivity_by_finite_differences() -> None:
    """dM~/dt - 2C~ is skew (MLS Prop. 6.2, for the tree's C~ with the state-dependent G), dM~/dt by central
    differences along the constrained motion (1e-6 relative: step 1e-5)."""
    hand, th, g, V = any_state("trifinger", np.random.default_rng(16))
    G, dG = object_G(hand, "exact")
    robot = hd.attach([finger_node(hand), hd.BodyRobot(hand.body, hand.gravity)], G, np.eye(9), dG=dG)
    s = robot.state_down([th, None, g], V)
    assert np.linalg.eigvalsh(s.M).min() > 0
    h = 1e-5
    (tp, gp), (tm, gm) = _flow(hand, th, g, V, h), _flow(hand, th, g, V, -h)
    dM = (robot.state_down([tp, None, gp], V).M - robot.state_down([tm, None, gm], V).M) / (2 * h)
    S = dM - 2 * s.C
    np.testing.assert_allclose(S + S.T, 0.0, atol=1e-6 * np.abs(dM).max())


def test_hand_holding_a_tool_as_a_tree() -> None:
    """A tree with an attached robot as the fingers: the TriFinger hand holding a box (hand_robot) to which a tool
    is rigidly attached (J = I, G = Ad_g_ob^T). Against a hand holding the merged body (parallel-axis theorem,
    written here): M~ and N~ equal after the change of frame Ad_g_cb, the products C~V equal (C~ itself is not
    unique), and the torques of a wrench at the tool equal."""
    rng = np.random.default_rng(17)
    hand, th, g, V_o = any_state("trifinger", rng)
    m_b, I_b = 0.05, np.diag([2e-5, 1e-5, 3e-5])
    g_ob = hd.make_se3(random_rotation(rng, 0.5), [0.02, -0.01, 0.03])
    tool = hd.BodyRobot(hd.RigidBody(m_b, I_b), hand.gravity, name="tool")
    inner = hd.hand_robot(hand, name="grasp")
    robot = hd.attach([inner, tool], hd.adjoint(g_ob).T, np.eye(6), name="hand+tool")
    assert robot.tree().splitlines()[1].strip().startswith("grasp")
    V_b = hd.adjoint_inv(g_ob) @ V_o
    dth = hd.hand_state_from_object(hand, th, g, V_o)
    s = robot.state_up([(th, dth), None, g @ g_ob])
    close(s.v, V_b)
    # merged body: frame c at the common centre of mass, axes of o
    m_o, I_o = hand.body.mass, hand.body.inertia
    m = m_o + m_b
    c = m_b * g_ob[:3, 3] / m
    d = g_ob[:3, 3] - c
    R = g_ob[:3, :3]
    I_c = I_o + m_o * (c @ c * np.eye(3) - np.outer(c, c)) + R @ I_b @ R.T + m_b * (d @ d * np.eye(3) - np.outer(d, d))
    g_oc = hd.make_se3(np.eye(3), c)
    contacts = [hd.Contact(hd.inv_se3(g_oc) @ ct.g_oc, ct.model, ct.mu, name=ct.name) for ct in hand.contacts]
    merged = hd.HandObjectSystem(hand.fingers, contacts, m, I_c, g_tc=hand.g_tc, gravity=hand.gravity)
    g_cb = hd.inv_se3(g_oc) @ g_ob
    A = hd.adjoint(g_cb)
    V_c = A @ V_b
    M, C, N = hd.object_dynamics(merged, th, g @ g_oc, V_c)
    close(s.M, A.T @ M @ A)
    close(s.N, A.T @ N)
    close(s.C @ V_b, A.T @ C @ V_c)
    F_b = rng.normal(size=6)
    out = robot.forces_down(s, F_b)
    F_c = np.linalg.solve(A.T, F_b)
    close(out.torques, hd.hand_jacobian(merged, th, g @ g_oc).T @ np.linalg.pinv(merged.G) @ F_c)
    # forces can start at any node: the inner grasp node asked for the box wrench the tool's wrench needs
    F_o = np.linalg.solve(hd.adjoint(g_ob).T, F_b)
    close(out.node("grasp").F, F_o)
    close(inner.forces_down(s.node("grasp"), F_o).torques, out.torques)


def test_joint_space_law_at_a_stack_node() -> None:
    """Computed torque at a Stack of two finger robots (x_d a tuple) equals hd.computed_torque of each chain
    (recursive Newton–Euler, not the tree's M, C, N), 1e-10."""
    rng = np.random.default_rng(18)
    chains = [c.with_gravity((0, -9.81, 0)) for c in BG.fingers]
    stack = hd.Stack([hd.ChainRobot(c, name=f"f{i}") for i, c in enumerate(chains)], name="pair")
    th, dth = rng.normal(size=4), rng.normal(size=4)
    s = stack.state_up([(th[:2], dth[:2]), (th[2:], dth[2:])])
    thd, dthd, ddthd = rng.normal(size=4), rng.normal(size=4), rng.normal(size=4)
    F = hd.control.hierarchy.node_computed_torque(s, (thd[:2], thd[2:]), dthd, ddthd, 25.0, 10.0)
    ref = np.concatenate(
        [
            hd.computed_torque(c, th[sl], dth[sl], thd[sl], dthd[sl], ddthd[sl], 25.0, 10.0)
            for c, sl in zip(chains, (slice(0, 2), slice(2, 4)))
        ]
    )
    close(F, ref)
    out = hd.HierarchicalController(
        stack, {"pair": hd.ComputedTorqueLaw((tuple(np.split(thd, 2)), dthd, ddthd), 25.0, 10.0)}
    )([(th[:2], dth[:2]), (th[2:], dth[2:])])
    close(out.torques, ref)
    with pytest.raises(hd.InputError, match="stack 'pair' expects a tuple of 2 desired configurations"):
        hd.control.hierarchy.node_computed_torque(s, thd, dthd, ddthd, 25.0, 10.0)


@pytest.mark.parametrize("which", HANDS)
def test_attach_formula_is_grasp_dynamics_formula(which: str) -> None:
    """hierarchy.attach_terms on hand.py's intermediate terms reproduces its M~, C~, N~, and
    hierarchy.constraint_map(J_h, G, dJ_h) its X and dX, to rounding (1e-13 relative: the same products in
    another order): one formula serves both."""
    hand, th, g, V = any_state(which, np.random.default_rng(19))
    gd = hd.grasp_dynamics(hand, th, g, V)
    t = hd.control.hierarchy.attach_terms((gd.M_f, gd.C_f, gd.N_f), (gd.M_o, gd.C_o, gd.N_o), gd.X, gd.dX)
    for a, b in zip(t, (gd.M_t, gd.C_t, gd.N_t)):
        close(a, b, 1e-13)
    X, dX = hd.control.hierarchy.constraint_map(gd.J_h, hand.G, gd.dJ_h)
    close(X, gd.X, 1e-13)  # an inverse against an LU solve: cond(J_h) eps
    close(dX, gd.dX, 1e-13)


@settings(max_examples=30, deadline=None)
@given(st.integers(1, 4), st.integers(1, 4), st.integers(0, 2**31 - 1))
def test_attach_formula_composes(n: int, d: int, seed: int) -> None:
    """Attaching twice (fingers -> massless coordinates by X1, then -> payload by X2) is attaching once by
    X = X1 X2 with dX = dX1 X2 + X1 dX2: the chain rule of the tree (exact up to rounding)."""
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, n))
    fingers = (A @ A.T + np.eye(n), rng.normal(size=(n, n)), rng.normal(size=n))
    B = rng.normal(size=(d, d))
    payload = (B @ B.T + np.eye(d), rng.normal(size=(d, d)), rng.normal(size=d))
    zero = (np.zeros((n, n)), np.zeros((n, n)), np.zeros(n))
    X1, dX1 = rng.normal(size=(n, n)), rng.normal(size=(n, n))
    X2, dX2 = rng.normal(size=(n, d)), rng.normal(size=(n, d))
    mid = hd.control.hierarchy.attach_terms(fingers, zero, X1, dX1)
    two = hd.control.hierarchy.attach_terms(mid, payload, X2, dX2)
    one = hd.control.hierarchy.attach_terms(fingers, payload, X1 @ X2, dX1 @ X2 + X1 @ dX2)
    for a, b in zip(two, one):
        scale = max(np.abs(b).max(), 1.0)
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12 * scale)  # rounding of products of O(1) matrices


def test_constraint_map_against_finite_differences() -> None:
    """X = J^-1 G^T and its exact derivative for J(t), G(t) given in closed form (central differences, 1e-7)."""

    def JG(t: float) -> tuple[np.ndarray, np.ndarray]:
        return (np.array([[2 + np.sin(t), t], [np.cos(t), 3.0]]), np.array([[1.0, t**2]]))

    def dJG(t: float) -> tuple[np.ndarray, np.ndarray]:
        return (np.array([[np.cos(t), 1.0], [-np.sin(t), 0.0]]), np.array([[0.0, 2 * t]]))

    t, h = 0.4, 1e-6
    X, dX = hd.control.hierarchy.constraint_map(*JG(t), *dJG(t))
    num = (hd.control.hierarchy.constraint_map(*JG(t + h))[0] - hd.control.hierarchy.constraint_map(*JG(t - h))[0]) / (
        2 * h
    )
    np.testing.assert_allclose(dX, num, atol=1e-7)  # central differences, h = 1e-6: O(h^2) + rounding/h ~ 1e-10
    np.testing.assert_allclose(JG(t)[0] @ X, JG(t)[1].T, atol=1e-15)


# ----------------------------------------------------------------------------------------------- controllers
def se2_log(g: np.ndarray) -> np.ndarray:
    """log of SE(2) in closed form (written here): (v, ω) with p = A(ω) v."""
    w = np.arctan2(g[1, 0], g[0, 0])
    if abs(w) < 1e-12:
        return np.array([g[0, 2], g[1, 2], 0.0])
    A = np.array([[np.sin(w), -(1 - np.cos(w))], [1 - np.cos(w), np.sin(w)]]) / w
    return np.concatenate([np.linalg.solve(A, g[:2, 2]), [w]])


def se2_adjoint(g: np.ndarray) -> np.ndarray:
    """Ad_g on (v_x, v_y, ω): v' = R v + ω (p_y, -p_x)."""
    A = np.eye(3)
    A[:2, :2] = g[:2, :2]
    A[:2, 2] = [g[1, 2], -g[0, 2]]
    return A


def se2_ad(x: np.ndarray) -> np.ndarray:
    """ad_x on (v, ω): [x, y] = (ω_x J v_y - ω_y J v_x, 0), J the rotation by 90°."""
    Jm = np.array([[0.0, -1.0], [1.0, 0.0]])
    A = np.zeros((3, 3))
    A[:2, :2] = x[2] * Jm
    A[:2, 2] = -Jm @ x[:2]
    return A


def inv_se2(g: np.ndarray) -> np.ndarray:
    out = np.eye(3)
    out[:2, :2] = g[:2, :2].T
    out[:2, 2] = -g[:2, :2].T @ g[:2, 2]
    return out


def test_computed_torque_at_the_object_node_planar() -> None:
    """The computed-torque law at the object node equals the direct law of the issue (hd.object_dynamics, SE(2)
    errors written here) to 1e-10, and under the exact model (hd.object_acceleration) the object obeys
    dV = a_d - Kv e_V - Kp e_g (1e-9 relative)."""
    rng = np.random.default_rng(20)
    hand = planar_hand()
    robot = hd.hand_robot(hand)
    Kp, Kv = np.diag([400.0, 300.0, 200.0]), np.array([40.0, 35.0, 30.0])
    for _ in range(10):
        th, g, V = planar_state(rng)
        g_d = g @ se2(rng.uniform(-0.3, 0.3), rng.uniform(-0.01, 0.01, 2))
        V_d, dV_d = rng.normal(size=3), rng.normal(size=3)
        law = hd.ComputedTorqueLaw((g_d, V_d, dV_d), Kp, Kv)
        ctrl = hd.HierarchicalController(robot, {robot: law})
        dth = hd.hand_state_from_object(hand, th, g, V)
        out = ctrl([(th, dth), g])
        # direct: errors in the actual body frame, g_e = g_d^-1 g
        ge = inv_se2(g_d) @ g
        e_g = se2_log(ge)
        Ad = se2_adjoint(inv_se2(ge))
        e_V = V - Ad @ V_d
        a_d = Ad @ dV_d - se2_ad(e_V) @ Ad @ V_d
        M, C, N = hd.object_dynamics(hand, th, g, V)
        a = a_d - np.diag(Kv) @ e_V - Kp @ e_g
        F = M @ a + C @ V + N
        close(out.F, F)
        close(out.torques, hd.hand_jacobian(hand, th, g).T @ np.linalg.pinv(hand.G) @ F)
        close(hd.object_acceleration(hand, th, g, V, out.torques), a, 1e-9)


@pytest.mark.parametrize("which", ["allegro2", "trifinger"])
def test_computed_torque_at_the_object_node_spatial(which: str) -> None:
    """Spatial grasps: the law's torques equal the direct ones (hd.object_dynamics, hd.se3_tracking_errors),
    1e-10, and the exact model follows dV = a_d - Kv e_V - Kp e_g."""
    rng = np.random.default_rng(21)
    for _ in range(5):
        hand, th, g, V = spatial_hand(which, rng)
        robot = attach_hand(hand)
        g_d = g @ hd.exp_se3(rng.normal(size=6) * 0.05)
        V_d, dV_d = rng.normal(size=6), rng.normal(size=6)
        dth = hd.hand_state_from_object(hand, th, g, V)
        s = robot.state_up([(th, dth), g])
        F = hd.control.hierarchy.node_computed_torque(s, g_d, V_d, dV_d, 100.0, 20.0)
        err = hd.se3_tracking_errors(g, V, g_d, V_d, dV_d)
        M, C, N = hd.object_dynamics(hand, th, g, V)
        a = err.a_d - 20.0 * err.e_V - 100.0 * err.e_g
        close(F, M @ a + C @ V + N)
        tau = robot.forces_down(s, F).torques
        close(tau, hd.hand_jacobian(hand, th, g).T @ np.linalg.pinv(hand.G) @ F)
        close(hd.object_acceleration(hand, th, g, V, tau), a, 1e-9)


def test_laws_at_several_nodes_add() -> None:
    """A law at the object node and one at the fingers' node: the leaf torques are the sum of each law's torques
    sent down from its node; internal forces add at the attach node."""
    rng = np.random.default_rng(22)
    hand = planar_hand()
    robot = hd.hand_robot(hand)
    th, g, V = planar_state(rng)
    dth = hd.hand_state_from_object(hand, th, g, V)
    obj = hd.ComputedTorqueLaw((g, np.zeros(3), np.zeros(3)), 100.0, 20.0)

    def damping(s: hd.control.hierarchy.RobotState, t: float) -> np.ndarray:
        return -0.01 * s.v

    fN = hd.internal_force_basis(hand.G)[:, 0]
    both = hd.HierarchicalController(robot, {robot: obj, "fingers": damping}, internal={robot: fN})(
        [(th, dth), g]
    ).torques
    s = robot.state_up([(th, dth), g])
    only_obj = robot.forces_down(s, obj(s, 0.0)).torques
    J_h = hd.hand_jacobian(hand, th, g)
    close(both, only_obj - 0.01 * dth + J_h.T @ fN)


def _se2_exp(x: np.ndarray) -> np.ndarray:
    w = x[2]
    if abs(w) < 1e-12:
        return se2(0.0, x[:2])
    A = np.array([[np.sin(w), -(1 - np.cos(w))], [1 - np.cos(w), np.sin(w)]]) / w
    return se2(w, A @ x[:2])


def simulate_planar(
    ctrl_torques, g0: np.ndarray, T: float, h: float = 2e-3
) -> tuple[np.ndarray, list[np.ndarray], list[np.ndarray]]:
    """The planar hand–object system (hand.py's full constrained system, contact forces as multipliers, as the
    plant; the fingers follow the box by inverse kinematics, so every state is a consistent grasp), RK4 on
    SE(2) x R^3 with the controller evaluated at every stage (the continuous-time loop). Returns times, poses,
    twists."""
    hand = planar_hand()

    def f(t: float, g: np.ndarray, V: np.ndarray) -> np.ndarray:
        th = planar_ik(g)
        dth = hd.hand_state_from_object(hand, th, g, V)
        return hd.hand.full_accelerations(hand, th, dth, g, V, ctrl_torques(t, th, dth, g), dependent="lstsq")[1]

    g, V = g0.copy(), np.zeros(3)
    ts, gs, Vs = [0.0], [g.copy()], [V.copy()]
    t = 0.0
    for _ in range(round(T / h)):
        a1 = f(t, g, V)
        v1 = V
        v2 = V + h / 2 * a1
        a2 = f(t + h / 2, g @ _se2_exp(h / 2 * v1), v2)
        v3 = V + h / 2 * a2
        a3 = f(t + h / 2, g @ _se2_exp(h / 2 * v2), v3)
        v4 = V + h * a3
        a4 = f(t + h, g @ _se2_exp(h * v3), v4)
        g = g @ _se2_exp(h / 6 * (v1 + 2 * v2 + 2 * v3 + v4))
        V = V + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
        t += h
        ts.append(t)
        gs.append(g.copy())
        Vs.append(V.copy())
    return np.array(ts), gs, Vs


def test_closed_loop_object_regulation_decays_at_the_gains_rate() -> None:
    """From a 2 mm / 0.02 rad offset the hierarchical computed-torque loop (law at the object node, torques of
    both fingers) brings the box back as e(t) of e'' + Kv e' + Kp e = 0 (critically damped, ω = 20 rad/s): within
    2% of |e0| (the SE(2) error kinematics de_g = dlog(e_g) e_V differ from e_V by O(|e|^2))."""
    hand = planar_hand()
    robot = hd.hand_robot(hand)
    w = 20.0
    law = hd.ComputedTorqueLaw((BG.g_po, np.zeros(3), np.zeros(3)), w * w, 2 * w)
    ctrl = hd.HierarchicalController(robot, {robot: law})
    g0 = BG.g_po @ se2(0.02, [0.002, -0.001])
    ts, gs, _ = simulate_planar(lambda t, th, dth, g: ctrl([(th, dth), g], t).torques, g0, 0.5)
    e0 = se2_log(inv_se2(BG.g_po) @ g0)
    for t, g in zip(ts[::25], gs[::25]):
        e = se2_log(inv_se2(BG.g_po) @ g)
        lin = e0 * (1 + w * t) * np.exp(-w * t)
        assert np.abs(e - lin).max() < 0.02 * np.abs(e0).max()
    assert np.abs(se2_log(inv_se2(BG.g_po) @ gs[-1])).max() < 1e-3 * np.abs(e0).max()


def test_pd_gravity_at_the_object_node_holds_the_box() -> None:
    """PD with gravity compensation at the object node (N~ at zero velocity, fingers' weight included) regulates
    the box to its set point from an offset (gains Kp = ω² M~(g_d), Kv = 2ω M~(g_d), ω = 10 rad/s: about
    critically damped near the set point, so after 1.5 s the error is below 1e-3 of the offset)."""
    hand = planar_hand()
    robot = hd.hand_robot(hand)
    s = robot.state_down([planar_ik(BG.g_po), BG.g_po], np.zeros(3))
    close(s.gravity, s.N)  # at rest N~ is gravity only (no joint damping here)
    w = 10.0
    law = hd.PDGravityLaw((BG.g_po, np.zeros(3), None), w * w * s.M, 2 * w * s.M)
    ctrl = hd.HierarchicalController(robot, {"hand": law})
    g0 = BG.g_po @ se2(0.05, [0.003, 0.002])
    _, gs, Vs = simulate_planar(lambda t, th, dth, g: ctrl([(th, dth), g], t).torques, g0, 1.5, h=2.5e-3)
    e_end = se2_log(inv_se2(BG.g_po) @ gs[-1])
    assert np.abs(e_end).max() < 1e-3 * np.abs(se2_log(inv_se2(BG.g_po) @ g0)).max()
    assert np.abs(Vs[-1]).max() < 1e-3


# ----------------------------------------------------------------------------------------------- bad input
def test_bad_attach() -> None:
    hand = planar_hand()
    fingers = hd.ChainRobot(hand.fingers)
    box = hd.BodyRobot(hand.body, hand.gravity, planar=True)
    with pytest.raises(hd.ShapeError, match=r"J: expected a square \(4, 4\) matrix .* got shape \(3, 4\)"):
        hd.attach([fingers, box], np.zeros((3, 4)), np.zeros((3, 4)))
    with pytest.raises(hd.ShapeError, match=r"G: expected shape \(3, 4\) .* got \(6, 4\)"):
        hd.attach([fingers, box], np.zeros((6, 4)), np.eye(4))
    with pytest.raises(hd.SingularConfigurationError, match="J of 'attached' is singular"):
        hd.attach([fingers, box], hand.G, np.diag([1.0, 1.0, 1.0, 0.0]))
    with pytest.raises(hd.SingularConfigurationError, match="G of 'attached' is not of full row rank"):
        hd.attach([fingers, box], np.vstack([hand.G[:2], hand.G[:1]]), np.eye(4))
    with pytest.raises(hd.InputError, match=r"dJ: J is a callable, so its time derivative is needed"):
        hd.attach([fingers, box], hand.G, lambda fs, ps: np.eye(4))
    with pytest.raises(hd.InputError, match=r"dG: G is constant, its derivative is zero"):
        hd.attach([fingers, box], hand.G, np.eye(4), dG=lambda fs, ps: 0)
    with pytest.raises(hd.InputError, match="the robot 'object' appears twice in the tree"):
        hd.attach([box, box], np.eye(3), np.eye(3))
    with pytest.raises(hd.InputError, match="expected the fingers followed by the payload"):
        hd.attach([fingers], hand.G, np.eye(4))
    with pytest.raises(hd.InputError, match="expected a handdyn robot, Chain"):
        hd.attach([fingers, "box"], hand.G, np.eye(4))
    # a callable J of the wrong shape is caught when evaluated
    bad = hd.attach([fingers, box], hand.G, lambda fs, ps: np.eye(3), dJ=lambda fs, ps: np.zeros((4, 4)))
    th = planar_ik(BG.g_po)
    with pytest.raises(hd.ShapeError, match=r"J\(fingers, payload\) of 'attached': expected shape \(4, 4\)"):
        bad.state_down([th, BG.g_po], np.zeros(3))
    # complex step through compiled kernels is refused, clearly
    cs = hd.attach([fingers, box], hand.G, lambda fs, ps: hd.hand_jacobian(hand, fs.x, ps.x), dJ="complex-step")
    s = cs.state_down([th, BG.g_po], np.ones(3))
    with pytest.raises(hd.InputError, match="complex-step derivative needs a J callable written in NumPy"):
        _ = s.C


def test_bad_states() -> None:
    hand = planar_hand()
    robot = hd.hand_robot(hand)
    th = planar_ik(BG.g_po)
    with pytest.raises(hd.ShapeError, match=r"leaves: expected 2 entries, one per leaf \['fingers', 'object'\]"):
        robot.state_up([(th, np.zeros(4))])
    with pytest.raises(hd.InputError, match="chain 'fingers' measures its velocity: expected \\(theta, dtheta\\)"):
        robot.state_up([th, BG.g_po])
    with pytest.raises(hd.InputError, match="body 'object' is a payload, its velocity follows from its fingers"):
        robot.state_up([(th, np.zeros(4)), (BG.g_po, np.zeros(3))])
    with pytest.raises(hd.ShapeError, match=r"theta: expected shape \(4,\), got \(3,\)"):
        robot.state_up([(th[:3], np.zeros(3)), BG.g_po])
    g_off = BG.g_po.copy()
    g_off[0, 2] += 1e-3
    with pytest.raises(hd.ConstraintViolationError, match="not a consistent grasp: the contact point of finger 0"):
        robot.state_up([(th, np.zeros(4)), g_off])
    with pytest.raises(hd.ConstraintViolationError, match="violate its constraint"):
        robot.state_up([(th, np.array([1.0, 0.0, 0.0, 0.0])), BG.g_po], vtol=1e-9)
    s = robot.state_up([(th, np.zeros(4)), BG.g_po])
    with pytest.raises(hd.InputError, match="the force given for 'hand' is not internal"):
        robot.forces_down(s, np.zeros(3), internal={"hand": np.ones(4)})
    with pytest.raises(hd.InputError, match="expected an attached robot"):
        robot.forces_down(s, np.zeros(3), internal={"fingers": np.ones(4)})
    with pytest.raises(hd.InputError, match="'object' is the payload of 'hand' and is passive"):
        hd.HierarchicalController(robot, {"object": lambda s, t: np.zeros(3)})
    with pytest.raises(hd.InputError, match="no node 'thumb' in robot 'hand'"):
        hd.HierarchicalController(robot, {"thumb": lambda s, t: np.zeros(3)})
    with pytest.raises(hd.InputError, match="expected a state of robot 'hand'"):
        robot.forces_down(s.node("fingers"), np.zeros(3))
    with pytest.raises(hd.InputError, match="expected a positive definite gain"):
        hd.control.hierarchy.node_computed_torque(s, BG.g_po, np.zeros(3), None, -1.0, 1.0)
    # a law's gains are refused when it is built (issue 13), before any tick
    with pytest.raises(hd.InputError, match=r"Kp: expected a positive definite matrix, got smallest eigenvalue -1"):
        hd.ComputedTorqueLaw((BG.g_po, np.zeros(3), np.zeros(3)), np.diag([1.0, -1.0, 1.0]), 1.0)
    with pytest.raises(hd.InputError, match="not in SE\\(2\\)"):
        hd.control.hierarchy.node_computed_torque(s, np.eye(3) * 2, np.zeros(3), None, 1.0, 1.0)
    # a singular finger posture: J_h loses rank
    tri, g = hd.HandObjectSystem.from_fingertips(TRI, np.zeros(9), 0.1, 1e-5 * np.eye(3), model="point", mu=1.0)
    with pytest.raises(hd.SingularConfigurationError, match="J of 'hand' is singular at this configuration"):
        hd.hand_robot(tri).state_down([np.zeros(9), g], np.zeros(6))


def test_tree_text_and_lookup() -> None:
    hand = planar_hand()
    robot = hd.hand_robot(hand)
    assert robot.tree() == "hand [Attached, dim 3]\n  fingers [ChainRobot, dim 4]\n  object [BodyRobot, dim 3]"
    assert robot.node("object") is robot.payload
    s = robot.state_down([planar_ik(BG.g_po), BG.g_po], np.zeros(3))
    assert s.node("object").x is s.x
    assert [n.robot.name for n in s.walk()] == ["hand", "fingers", "object"]


@pytest.mark.parametrize("which", ["planar", "trifinger"])
def test_hand_robot_state_down_is_one_grasp_dynamics_call(which: str) -> None:
    """Going down (state_down) hand_robot's node takes J, X, Ẋ and every term from one hd.grasp_dynamics call;
    they equal the generic attach formula's (attach_hand, J⁻¹ by LAPACK) to rounding, and the queries that need
    J⁻¹ (constraint_forces) or X before the terms (going up) still work."""
    rng = np.random.default_rng(31)
    for _ in range(3):
        hand, th, g, V = any_state(which, rng)
        robot = hd.hand_robot(hand)
        s = robot.state_down([th, g], V)
        ref = attach_hand(hand)
        generic = ref.state_down([th, g], V)
        gd = hd.grasp_dynamics(hand, th, g, V)
        close(s.M, gd.M_t)
        close(s.C, gd.C_t)
        close(s.N, gd.N_t)
        close(s.J, generic.J)
        close(s.X, generic.X)
        close(s.dX, generic.dX)
        close(s.fingers.v, generic.fingers.v)
        for a, b in zip(s.fingers.terms + s.payload.terms, generic.fingers.terms + generic.payload.terms):
            close(a, b)
        tau = rng.normal(size=hand.n) * 0.1
        close(robot.constraint_forces(s, tau), ref.constraint_forces(generic, tau))
        dth = hd.hand_state_from_object(hand, th, g, V)
        up = robot.state_up([(th, dth), g])
        close(up.X, generic.X)  # before the terms: the kernel's X at rest
        close(up.dX, generic.dX)
        close(up.M, gd.M_t)

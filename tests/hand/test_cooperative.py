"""The other systems of MLS 6.2: two UR5s lifting a box (welds, J_h 12x12), a UR5 holding a tool, and a planar
arm writing on a table (hybrid position/force).

References: the independent full-system KKT of tests/_kkt_reference.py (Pinocchio arms, Newton–Euler object);
Pinocchio's operational-space quantities (Λ = (J M⁻¹ Jᵀ)⁻¹ with its LOCAL frame Jacobian, J⁻ᵀ g(q), the frame's
spatial acceleration); statics (the weight of a held tool, a pen pushed with a known force); energy conservation of
the passive arm sliding on the frictionless table; a KKT of the writing arm built from Pinocchio here.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import handdyn as hd

from .. import _kkt_reference as ref


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(np.asarray(a) - b).max() / max(np.abs(b).max(), 1e-300))


# ----------------------------------------------------------------------------------------------- two arms
@pytest.fixture(scope="module")
def lift() -> hd.systems.CooperativeSystem:
    return hd.systems.two_arm_lift()


def _lift_state(lift: hd.systems.CooperativeSystem, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A random consistent state: arm 1 moved at random, the box follows its flange, arm 2 by inverse kinematics."""
    hand = lift.hand
    th = lift.theta + np.concatenate([rng.uniform(-0.15, 0.15, 6), np.zeros(6)])
    g_pt1 = hd.forward_kinematics(hand.fingers, th)[0]
    g = g_pt1 @ hd.inv_se3(hand.g_oc[0])
    th = ref.solve_ik(hand, th, g)
    return th, g


def test_two_arm_lift_structure(lift: hd.systems.CooperativeSystem) -> None:
    """J_h 12x12 and invertible; G (6x12) of rank 6; the six internal wrenches are all controllable; the squeeze
    and twist forces are internal and act along / about the line through the grasp points."""
    hand = lift.hand
    J = hd.hand_jacobian(hand, lift.theta, lift.g_po)
    assert J.shape == (12, 12) and np.linalg.matrix_rank(J) == 12
    np.testing.assert_allclose(hand.G[:, :6], hd.adjoint_inv(hand.g_oc[0]).T, atol=1e-15)  # B = I_6
    N_G = hd.internal_force_basis(hand.G)
    assert N_G.shape == (12, 6) and hd.controllable_internal_forces(hand.G, J).shape == (12, 6)
    f = hd.squeeze_forces(hand, squeeze=10.0, twist=0.5)
    np.testing.assert_allclose(hand.G @ f, 0.0, atol=1e-12)
    u = hand.contacts[1].position - hand.contacts[0].position
    u /= np.linalg.norm(u)
    W1 = hand.contacts[0].G @ f[:6]  # the wrench arm 1 applies, at the object origin, object coordinates
    np.testing.assert_allclose(W1[:3], 10.0 * u, atol=1e-12)
    np.testing.assert_allclose(W1[3:], np.cross(hand.contacts[0].position, 10.0 * u) + 0.5 * u, atol=1e-12)
    W = np.array([1.0, -2.0, 0.5, 0.1, 0.2, -0.3])
    fw = hd.hand.internal_wrench_forces(hand, W)
    np.testing.assert_allclose(hand.contacts[0].G @ fw[:6], W, atol=1e-13)
    np.testing.assert_allclose(hand.G @ fw, 0.0, atol=1e-13)


def test_two_arm_lift_against_the_independent_kkt(lift: hd.systems.CooperativeSystem) -> None:
    """Object accelerations and contact forces of hd.object_acceleration / hd.contact_forces (square welded
    grasp) equal the independent KKT solve (1e-8 relative), and internal forces J_hᵀ f_N leave the motion unchanged
    while adding f_N to the contact forces."""
    hand = lift.hand
    fm = ref.finger_models(hand)
    rng = np.random.default_rng(21)
    for _ in range(5):
        th, g = _lift_state(lift, rng)
        assert hd.hand.grasp_residual(hand, th, g).max() < 1e-12
        V = rng.normal(size=6) * np.array([0.1, 0.1, 0.1, 0.5, 0.5, 0.5])
        tau = hd.gravity_forces(hand.fingers, th) + rng.normal(size=12) * 2.0
        dth = hd.hand_state_from_object(hand, th, g, V)
        dd_ref, dV_ref, f_ref = ref.kkt(hand, fm, th, dth, g, V, tau)
        dV = hd.object_acceleration(hand, th, g, V, tau)
        f = hd.contact_forces(hand, th, g, V, tau)
        assert _rel(dV, dV_ref) < 1e-8 and _rel(f, f_ref) < 1e-8
        ddth, _, _ = hd.hand.full_accelerations(hand, th, dth, g, V, tau, dependent="lstsq")
        assert _rel(ddth, dd_ref) < 1e-8
        f_N = hd.squeeze_forces(hand, squeeze=20.0, twist=-1.0)
        tau2 = tau + hd.hand_jacobian(hand, th, g).T @ f_N
        np.testing.assert_allclose(hd.object_acceleration(hand, th, g, V, tau2), dV, atol=1e-9 * np.abs(dV).max())
        np.testing.assert_allclose(hd.contact_forces(hand, th, g, V, tau2), f + f_N, atol=1e-9 * np.abs(f).max())


def test_two_arms_hold_the_box_still(lift: hd.systems.CooperativeSystem) -> None:
    """τ = N_f + J_hᵀ f_c with G f_c = N_o (each arm carrying half the weight, minimum norm) holds the box still,
    and the contact forces are f_c: each flange pushes up with m g / 2 (in palm coordinates)."""
    hand, th, g = lift.hand, lift.theta, lift.g_po
    gd = hd.grasp_dynamics(hand, th, g, np.zeros(6))
    f_c = hd.optimal_contact_forces(hand.contacts, gd.N_o)
    tau = gd.N_f + gd.J_h.T @ f_c
    np.testing.assert_allclose(hd.object_acceleration(hand, th, g, np.zeros(6), tau), 0.0, atol=1e-10)
    f = hd.contact_forces(hand, th, g, np.zeros(6), tau)
    np.testing.assert_allclose(f, f_c, atol=1e-9)
    for i in range(2):
        force_palm = (g @ hand.g_oc[i])[:3, :3] @ f[6 * i:6 * i + 3]
        np.testing.assert_allclose(force_palm, [0.0, 0.0, hand.body.mass * 9.81 / 2], atol=1e-9)


# ----------------------------------------------------------------------------------------------- a tool
def test_robot_with_tool_is_the_operational_space_dynamics_plus_the_tool() -> None:
    """M̃ − M_o = Λ = (J M⁻¹ Jᵀ)⁻¹, Ñ − N_o = J⁻ᵀ g(q) and (C̃ − C_o)V = Λ(J M⁻¹ b − J̇q̇), with Pinocchio's LOCAL
    Jacobian, generalized gravity, nonlinear effects and frame acceleration of a frame added at the tool's centre
    of mass (1e-9 relative)."""
    sysm = hd.systems.robot_with_tool()
    hand, th, g = sysm.hand, sysm.theta, sysm.g_po
    arm = hand.fingers.chains[0]
    b = arm.pinocchio
    assert b is not None
    model = b.model.copy()
    model.gravity.linear = b.g_bw[:3, :3].T @ hand.gravity
    tip = model.frames[b.tip_frame]
    g_to = hd.inv_se3(hd.forward_kinematics(arm, th)) @ g
    fid = model.addFrame(pin.Frame("tool_com", tip.parentJoint, tip.placement * pin.SE3(g_to), pin.FrameType.OP_FRAME))
    data = model.createData()
    rng = np.random.default_rng(22)
    for _ in range(3):
        V = rng.normal(size=6) * 0.3
        q = b.q_of_theta(th)
        M_t, C_t, N_t = hd.object_dynamics(hand, th, g, V)
        M_o, C_o, N_o = hand.object_terms(g, V)
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        J = pin.getFrameJacobian(model, data, fid, pin.LOCAL)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        Lam = np.linalg.inv(J @ np.linalg.solve(M, J.T))
        assert _rel(M_t - M_o, Lam) < 1e-9
        grav = pin.computeGeneralizedGravity(model, data, q)
        assert _rel(N_t - N_o, np.linalg.solve(J.T, grav)) < 1e-9
        v = np.linalg.solve(J, V)  # the joint velocities of the tool twist
        bias = pin.nonLinearEffects(model, data, q, v) - grav
        pin.forwardKinematics(model, data, q, v, np.zeros(6))
        pin.updateFramePlacements(model, data)
        Jdv = pin.getFrameAcceleration(model, data, fid, pin.LOCAL).vector  # J̇ q̇ (spatial acceleration, LOCAL)
        expect = Lam @ (J @ np.linalg.solve(M, bias) - Jdv)
        assert _rel((C_t - C_o) @ V, expect) < 1e-9


def test_tool_held_still_under_gravity() -> None:
    """τ = g(θ) + J_hᵀ f_c with f_c = G⁻¹ N_o: the tool does not accelerate and the flange carries its weight: the
    force m g upwards and the moment c × (m g up) about the flange origin (statics, flange coordinates)."""
    sysm = hd.systems.robot_with_tool()
    hand, th, g = sysm.hand, sysm.theta, sysm.g_po
    gd = hd.grasp_dynamics(hand, th, g, np.zeros(6))
    f_c = np.linalg.solve(hand.G, gd.N_o)
    tau = gd.N_f + gd.J_h.T @ f_c
    np.testing.assert_allclose(hd.object_acceleration(hand, th, g, np.zeros(6), tau), 0.0, atol=1e-10)
    f = hd.contact_forces(hand, th, g, np.zeros(6), tau)
    g_pt = hd.forward_kinematics(hand.fingers.chains[0], th)
    up = g_pt[:3, :3].T @ np.array([0.0, 0.0, hand.body.mass * 9.81])
    com = (hd.inv_se3(g_pt) @ g)[:3, 3]
    np.testing.assert_allclose(f[:3], up, atol=1e-10)
    np.testing.assert_allclose(f[3:], np.cross(com, up), atol=1e-10)


# ----------------------------------------------------------------------------------------------- hybrid
@pytest.fixture(scope="module")
def writer() -> hd.systems.WritingArm:
    return hd.systems.planar_writer()


def _writer_state(w: hd.systems.WritingArm, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A random posture with the tip on the table and a random velocity along it."""
    sysm = hd.hand.plane_constraint_system(w.chain, w.surface)
    th, _ = hd.project(sysm, w.theta + rng.uniform(-0.2, 0.2, 3), np.zeros(3))
    A = sysm.constraint(th)
    _, _, Vt = np.linalg.svd(A)
    return th, Vt[1:].T @ rng.normal(size=2)


def _pinocchio_writer_kkt(w: hd.systems.WritingArm, th: np.ndarray, dth: np.ndarray, tau: np.ndarray
                          ) -> tuple[np.ndarray, float]:
    """The writing arm's KKT from Pinocchio: rows −nᵀJ_v (tip, LOCAL_WORLD_ALIGNED), drift −nᵀ(classical acc.)."""
    model, fid = ref.pinocchio_from_chain(w.chain)
    model.gravity.linear = np.asarray(w.chain.gravity)
    data = model.createData()
    M = pin.crba(model, data, th)
    M = np.triu(M) + np.triu(M, 1).T
    b = pin.rnea(model, data, th, dth, np.zeros(3))
    pin.forwardKinematics(model, data, th, dth, np.zeros(3))
    pin.computeJointJacobians(model, data, th)
    pin.updateFramePlacements(model, data)
    n = w.surface.normal
    A = -(n @ pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:3])[None, :]
    c = -(n @ pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED).linear)
    K = np.block([[M, A.T], [A, np.zeros((1, 1))]])
    sol = np.linalg.solve(K, np.concatenate([tau - b, [-c]]))
    return sol[:3], float(sol[3])


def test_writing_arm_constrained_system_against_pinocchio(writer: hd.systems.WritingArm) -> None:
    """hd.hand.plane_constraint_system's accelerations and multiplier equal a KKT built from Pinocchio (1e-10), and the
    split task-space form (hd.hand.hybrid_accelerations) gives the same motion and force; on the surface ẍ_n = 0."""
    sysm = hd.hand.plane_constraint_system(writer.chain, writer.surface)
    rng = np.random.default_rng(23)
    for _ in range(5):
        th, dth = _writer_state(writer, rng)
        tau = rng.normal(size=3) * 2.0
        ddq, lam = hd.constrained_dynamics(sysm, th, dth, tau)
        dd_ref, lam_ref = _pinocchio_writer_kkt(writer, th, dth, tau)
        assert _rel(ddq, dd_ref) < 1e-10 and abs(lam[0] - lam_ref) < 1e-10 * max(1.0, abs(lam_ref))
        a_f, force, ddth = hd.hand.hybrid_accelerations(writer.chain, th, dth, writer.surface, tau)
        assert _rel(ddth, dd_ref) < 1e-10 and abs(force - lam_ref) < 1e-10 * max(1.0, abs(lam_ref))
        hyb = hd.hybrid_dynamics(writer.chain, th, dth, writer.surface)
        ddx = hyb.J @ ddth + hyb.dJ_dtheta
        assert abs(ddx[hyb.normal]) < 1e-10 * np.abs(ddx).max()
        np.testing.assert_allclose(ddx[list(hyb.free)], a_f, atol=1e-10 * np.abs(ddx).max())


def test_pushing_with_a_known_torque_gives_the_known_force(writer: hd.systems.WritingArm) -> None:
    """At rest, τ = N(θ) + J_pᵀ(−f n) (the arm pushes on the table with f = 7 N): nothing moves and the multiplier,
    the normal force, is 7 N; adding a 2 N push along the table accelerates the pen and couples into the normal
    force through the task inertia."""
    sysm = hd.hand.plane_constraint_system(writer.chain, writer.surface)
    th = writer.theta
    p = hd.forward_kinematics(writer.chain, th)[:3, 3]
    Js = hd.spatial_jacobian(writer.chain, th)
    Jp = Js[:3] - hd.hat_so3(p) @ Js[3:]
    N = hd.gravity_forces(writer.chain, th)
    n, t = writer.surface.normal, writer.surface.R_s[:, 0]
    ddq, lam = hd.constrained_dynamics(sysm, th, np.zeros(3), N + Jp.T @ (-7.0 * n))
    np.testing.assert_allclose(ddq, 0.0, atol=1e-12)
    np.testing.assert_allclose(lam, [7.0], rtol=1e-12)
    _, force, _ = hd.hand.hybrid_accelerations(writer.chain, th, np.zeros(3), writer.surface, N + Jp.T @ (-7.0 * n))
    assert abs(force - 7.0) < 1e-12
    ddq, lam = hd.constrained_dynamics(sysm, th, np.zeros(3), N + Jp.T @ (-7.0 * n + 2.0 * t))
    # the tangential push F_f = 2 e_t accelerates the free directions, ẍ_f = Λ_ff⁻¹ F_f, and through the coupling
    # Λ_nf of the task inertia the normal force becomes λ = 7 + Λ_nf Λ_ff⁻¹ F_f
    hyb = hd.hybrid_dynamics(writer.chain, th, np.zeros(3), writer.surface)
    f, nn = list(hyb.free), hyb.normal
    a_f = np.linalg.solve(hyb.Lambda[np.ix_(f, f)], [2.0, 0.0])
    np.testing.assert_allclose(lam[0], 7.0 + hyb.Lambda[nn, f] @ a_f, rtol=1e-10)


def test_hybrid_torques_realise_the_wanted_motion_and_force(writer: hd.systems.WritingArm) -> None:
    """τ = hybrid_torques(a_f, λ_d): the constrained system (independent KKT from Pinocchio) then has the free task
    accelerations a_f and the normal force λ_d (1e-9)."""
    rng = np.random.default_rng(24)
    for _ in range(5):
        th, dth = _writer_state(writer, rng)
        a_f = rng.normal(size=2)
        tau = hd.hybrid_torques(writer.chain, th, dth, writer.surface, a_f, 5.0)
        dd, lam = _pinocchio_writer_kkt(writer, th, dth, tau)
        hyb = hd.hybrid_dynamics(writer.chain, th, dth, writer.surface)
        np.testing.assert_allclose((hyb.J @ dd + hyb.dJ_dtheta)[list(hyb.free)], a_f, atol=1e-9)
        assert abs(lam - 5.0) < 1e-9


def test_writing_along_the_table(writer: hd.systems.WritingArm) -> None:
    """A hybrid position/force controller built on hd.hybrid_torques (PD on the tangential position and the pen
    angle, the wanted normal force 5 N) simulated as the constrained system: the pen stays on the table, its
    tangential error follows the closed-loop law exactly (e = −v t e^{−10t} from rest, to 1e-8 m) and it presses
    with 5 N all along (1e-6: Baumgarte-stabilised adaptive integration). Without torques the arm slides on the
    frictionless table conserving energy (1e-8)."""
    chain, surface = writer.chain, writer.surface
    sysm = hd.hand.plane_constraint_system(chain, surface)
    th0 = writer.theta
    x0 = hd.forward_kinematics(chain, th0)[0, 3]

    def phi(th: np.ndarray) -> float:
        return float(np.sum(th))

    def ctrl(t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        p = hd.forward_kinematics(chain, q)[:3, 3]
        hyb = hd.hybrid_dynamics(chain, q, dq, surface)
        xd = hyb.J @ dq
        x_ref, v_ref = x0 + 0.05 * t, 0.05
        a_t = -100.0 * (p @ surface.R_s[:, 0] - x_ref) - 20.0 * (xd[0] - v_ref)  # t = (1, 0, 0)
        a_w = -100.0 * (phi(q) - phi(th0)) - 20.0 * xd[2]
        return hd.hybrid_torques(chain, q, dq, surface, [a_t, a_w], 5.0)

    res = hd.simulate(sysm, th0, np.zeros(3), 0.5, F=ctrl, stabilization="baumgarte", samples=11, rtol=1e-10,
                      atol=1e-12)
    assert res.lam is not None
    np.testing.assert_allclose(res.lam[:, 0], 5.0, atol=1e-6)
    assert res.max_position_residual < 1e-8
    tip_x = np.array([hd.forward_kinematics(chain, q)[0, 3] for q in res.q])
    # the hybrid torques make ẍ_t exactly the PD law, so the tracking error from rest is e = −v t e^{−10 t}
    np.testing.assert_allclose(tip_x - x0 - 0.05 * res.t, -0.05 * res.t * np.exp(-10.0 * res.t), atol=1e-8)
    free = hd.simulate(sysm, th0, np.zeros(3), 0.5, samples=11, rtol=1e-11, atol=1e-12)
    assert free.energy_drift < 1e-8


def test_spatial_arm_on_a_table() -> None:
    """A UR5 whose flange point must stay on the plane z = 0.3: the 6-row task form (square J_x) agrees with the
    constrained system (1e-9)."""
    arm = hd.chain_from_urdf(hd.chains.ur5_urdf(), tip="tool0")
    th = hd.systems.UR5_TOOL_THETA
    z = hd.forward_kinematics(arm, th)[2, 3]
    surface = hd.hand.PlaneConstraint([0.0, 0.0, z], [0.0, 0.0, 1.0])
    sysm = hd.hand.plane_constraint_system(arm, surface)
    rng = np.random.default_rng(25)
    A = sysm.constraint(th)
    dth = np.linalg.svd(A)[2][1:].T @ rng.normal(size=5) * 0.3
    tau = hd.gravity_forces(arm, th) + rng.normal(size=6)
    ddq, lam = hd.constrained_dynamics(sysm, th, dth, tau)
    a_f, force, ddth = hd.hand.hybrid_accelerations(arm, th, dth, surface, tau)
    assert _rel(ddth, ddq) < 1e-9 and abs(force - lam[0]) < 1e-9 * max(1.0, abs(lam[0]))
    hyb = hd.hybrid_dynamics(arm, th, dth, surface)
    assert hyb.Lambda.shape == (6, 6) and hyb.free == (0, 1, 3, 4, 5) and hyb.normal == 2
    ddx = hyb.J @ ddq + hyb.dJ_dtheta
    np.testing.assert_allclose(ddx[list(hyb.free)], a_f, atol=1e-9 * np.abs(ddx).max())
    assert abs(ddx[2]) < 1e-9 * np.abs(ddx).max()


def test_bad_input(writer: hd.systems.WritingArm, lift: hd.systems.CooperativeSystem) -> None:
    with pytest.raises(hd.InputError, match="normal: expected a nonzero vector"):
        hd.hand.PlaneConstraint([0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    two = hd.planar_chain([0.3, 0.3], [1.0, 1.0])
    surf = hd.hand.PlaneConstraint([0.0, -0.2, 0.0], [0.0, 1.0, 0.0])
    with pytest.raises(hd.SingularConfigurationError, match="2 joints cannot move the tool point along all 3"):
        hd.hybrid_dynamics(two, [0.1, 0.2], [0.0, 0.0], surf)
    with pytest.raises(hd.InputError, match=r"surface: expected a handdyn\.PlaneConstraint"):
        hd.hybrid_dynamics(writer.chain, writer.theta, np.zeros(3), "table")  # type: ignore[arg-type]
    with pytest.raises(hd.ShapeError, match=r"ddx_free: expected shape \(2,\), got \(3,\)"):
        hd.hybrid_torques(writer.chain, writer.theta, np.zeros(3), writer.surface, np.zeros(3), 1.0)
    with pytest.raises(hd.InputError, match="pair: expected two different contacts"):
        hd.squeeze_forces(lift.hand, 1.0, pair=(1, 1))
    soft, _ = hd.HandObjectSystem.from_fingertips(hd.allegro_hand(), np.full(16, 0.5), 0.1, 1e-4 * np.eye(3),
                                                  model="soft", mu=1.0, gamma=0.01)
    with pytest.raises(hd.InputError, match=r"contact 0 is a 'soft' contact; internal wrenches between arms need"):
        hd.hand.internal_wrench_forces(soft, np.zeros(6))
    with pytest.raises(hd.InputError, match="arms: expected a non-empty sequence"):
        hd.rigid_grasp([], [], 1.0, np.eye(3))


def test_redundant_writer_null_space_torques() -> None:
    """A planar 4R arm on the table (3 task coordinates, 4 joints): any null-space torque τ₀ leaves the free-direction
    accelerations and the normal force of hd.hybrid_torques unchanged (constrained system, 1e-9)."""
    arm = hd.planar_chain([0.3, 0.3, 0.2, 0.1], [1.5, 1.2, 0.6, 0.3])
    surface = hd.hand.PlaneConstraint([0.0, -0.3, 0.0], [0.0, 1.0, 0.0])
    sysm = hd.hand.plane_constraint_system(arm, surface)
    th, _ = hd.project(sysm, np.array([-0.4, -0.9, -0.8, -0.5]), np.zeros(4))
    rng = np.random.default_rng(26)
    dth = np.linalg.svd(sysm.constraint(th))[2][1:].T @ rng.normal(size=3) * 0.5
    a_f = np.array([0.3, -0.2])
    hyb = hd.hybrid_dynamics(arm, th, dth, surface)
    for tau0 in (None, rng.normal(size=4), 10 * rng.normal(size=4)):
        tau = hd.hybrid_torques(arm, th, dth, surface, a_f, 4.0, tau_null=tau0)
        ddq, lam = hd.constrained_dynamics(sysm, th, dth, tau)
        np.testing.assert_allclose((hyb.J @ ddq + hyb.dJ_dtheta)[list(hyb.free)], a_f, atol=1e-9)
        np.testing.assert_allclose(lam, [4.0], atol=1e-9)

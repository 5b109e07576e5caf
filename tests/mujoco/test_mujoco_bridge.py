"""The MuJoCo bridge: MJCF from POE chains against handdyn's dynamics, MuJoCo's state, acceleration and force
conventions against finite differences of MuJoCo's own integration and against physics (hanging and resting
objects), contact-as-constraint forces against an independent hard-constraint (KKT) solve."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

import handdyn as hd
from handdyn import mujoco as mb

G = 9.81


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(np.asarray(a) - np.asarray(b)).max() / max(1e-300, float(np.abs(b).max())))


def _random_inertia(rng: np.random.Generator) -> np.ndarray:
    """A physical rotational inertia (a cloud of point masses, so the triangle inequality holds)."""
    r = rng.normal(scale=0.1, size=(5, 3))
    w = rng.uniform(0.1, 1.0, size=5)
    return sum(wi * (ri @ ri * np.eye(3) - np.outer(ri, ri)) for wi, ri in zip(w, r)) + 1e-3 * np.eye(3)


def _random_chain(rng: np.random.Generator, n: int = 5) -> hd.Chain:
    """Revolute and prismatic joints with random axes and points, random link frames, masses and inertias."""
    twists = []
    for i in range(n):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        twists.append(hd.lie.prismatic_twist(axis) if i == 2 else hd.revolute_twist(axis, rng.normal(size=3)))
    frames = hd.exp_se3(rng.normal(size=(n, 6)))
    inert = [
        hd.chains.generalized_inertia(rng.uniform(0.2, 2.0), _random_inertia(rng), rng.normal(scale=0.1, size=3))
        for _ in range(n)
    ]
    return hd.Chain(
        twists, hd.exp_se3(rng.normal(size=6)), frames, inert, gravity=rng.normal(size=3) * 3, name="random"
    )


@pytest.fixture(scope="module")
def ur5_chain() -> hd.Chain:
    return hd.chain_from_urdf(hd.chains.ur5_urdf(), tip="tool0")


# ------------------------------------------------------------------------------------------ quaternions
@pytest.mark.parametrize("shape", [(), (1,), (3, 1, 2, 1)])
def test_quaternions_match_mujoco(rng: np.random.Generator, shape: tuple[int, ...]) -> None:
    """quat_to_rotation / rotation_to_quat against mju_quat2Mat / mju_mat2Quat, over batch shapes (1e-15: one
    rounding per entry)."""
    R = hd.exp_so3(rng.normal(size=shape + (3,)) * 2)
    q = mb.rotation_to_quat(R)
    assert q.shape == shape + (4,)
    np.testing.assert_allclose(mb.quat_to_rotation(q), R, atol=1e-15)
    for Ri, qi in zip(R.reshape(-1, 3, 3), q.reshape(-1, 4)):
        qm = np.zeros(4)
        mujoco.mju_mat2Quat(qm, Ri.flatten())
        np.testing.assert_allclose(qi, qm * np.sign(qm[0]), atol=2e-15)
        Rm = np.zeros(9)
        mujoco.mju_quat2Mat(Rm, qi)
        np.testing.assert_allclose(Rm.reshape(3, 3), Ri, atol=1e-15)
    # rotations by pi about each axis: the branches of Shepperd's method
    for axis in np.eye(3):
        Rpi = hd.exp_so3(np.pi * axis)
        np.testing.assert_allclose(mb.quat_to_rotation(mb.rotation_to_quat(Rpi)), Rpi, atol=1e-15)


# ------------------------------------------------------------------------------------ chain dynamics
def _check_chain_dynamics(plant: mb.MujocoPlant, rng: np.random.Generator, n_states: int = 4) -> None:
    fs = plant.fingers
    for _ in range(n_states):
        th = rng.uniform(-1.5, 1.5, fs.n)
        dth = rng.normal(size=fs.n)
        tau = rng.normal(size=fs.n)
        plant.set_state(th, dth, forward=False)
        plant.set_torques(tau)
        plant.forward()
        M, bias = plant.finger_terms()
        Mh, Ch, Nh = hd.dynamics_terms(fs, th, dth)
        # 1e-9 relative: both sides are double-precision evaluations of the same model; MuJoCo's only extra
        # step is the eigen-decomposition of each fullinertia (~1e-15).
        assert _rel(M, Mh) < 1e-9
        assert _rel(bias, Ch @ dth + Nh) < 1e-9
        assert _rel(plant.finger_accelerations(), hd.forward_dynamics(fs, th, dth, tau)) < 1e-9
        d = plant.data
        g_tool = plant.palm_pose @ hd.forward_kinematics(fs, th).reshape(-1, 4, 4)  # MuJoCo's world frame
        np.testing.assert_allclose(d.site_xpos[plant.tool_sites], g_tool[:, :3, 3], atol=1e-12)
        np.testing.assert_allclose(d.site_xmat[plant.tool_sites].reshape(-1, 3, 3), g_tool[:, :3, :3], atol=1e-12)


def test_allegro_hand_dynamics_equal_handdyn(allegro: list[hd.Chain], rng: np.random.Generator) -> None:
    plant = mb.mujoco_plant(allegro, palm_pose=hd.exp_se3(rng.normal(size=6)), link_radius=0.005, tip_radius=0.012)
    assert plant.k == 4 and plant.n == 16
    assert list(plant.finger_dof) == list(range(16))  # the fingers' joints come first, in stacked order
    _check_chain_dynamics(plant, rng)


def test_ur5_dynamics_equal_handdyn(ur5_chain: hd.Chain, rng: np.random.Generator) -> None:
    _check_chain_dynamics(mb.mujoco_plant(ur5_chain), rng)


def test_random_chain_with_prismatic_joint(rng: np.random.Generator) -> None:
    chain = _random_chain(rng)
    g_tc = hd.exp_se3(rng.normal(size=6) * 0.3)
    xml = mb.mjcf_chain(chain, "r_", g_tc=g_tc)
    assert 'type="slide"' in xml and xml.count("<body") == chain.n
    plant = mb.mujoco_plant([chain], g_tc=[g_tc], link_radius=0.01)
    _check_chain_dynamics(plant, rng)
    th = rng.normal(size=chain.n)
    plant.set_state(th)
    g = hd.forward_kinematics(chain, th) @ g_tc
    np.testing.assert_allclose(plant.data.site_xpos[plant.finger_contact_sites[0]], g[:3, 3], atol=1e-12)


def test_joint_damping_and_armature(rng: np.random.Generator) -> None:
    """Chain damping is copied by default (MuJoCo's qfrc_passive = −b θ̇, handdyn's N has +b θ̇); armature adds to
    the diagonal of M."""
    chain = hd.planar_chain([0.5, 0.4], [1.0, 0.7], damping=[0.3, 0.2])
    th, dth, tau = rng.normal(size=2), rng.normal(size=2), rng.normal(size=2)
    plant = mb.mujoco_plant(chain, theta=th)
    plant.set_state(th, dth, forward=False)
    plant.set_torques(tau)
    plant.forward()
    assert _rel(plant.finger_accelerations(), hd.forward_dynamics(chain, th, dth, tau)) < 1e-9
    plant = mb.mujoco_plant(chain, theta=th, damping=0.0, armature=0.05)
    M, _ = plant.finger_terms()
    np.testing.assert_allclose(M, hd.mass_matrix(chain, th) + 0.05 * np.eye(2), rtol=1e-12)
    np.testing.assert_allclose(plant.model.dof_damping, 0.0)


def test_unrepresentable_chains_raise(rng: np.random.Generator) -> None:
    chain = hd.planar_chain([1.0, 1.0], [1.0, 1.0])
    helical = hd.revolute_twist([0, 0, 1], [0, 0, 0]) + np.array([0, 0, 0.1, 0, 0, 0])
    bad = hd.Chain([helical, chain.twists[1]], chain.g_st0, chain.link_frames, chain.link_inertias)
    with pytest.raises(hd.InputError, match=r"twists\[0\] is helical \(pitch 0.1\)"):
        mb.mjcf_chain(bad, "x_")
    scaled = hd.Chain([2 * chain.twists[0], chain.twists[1]], chain.g_st0, chain.link_frames, chain.link_inertias)
    with pytest.raises(hd.InputError, match=r"twists\[0\] has \|omega\| = 2; a MuJoCo hinge"):
        mb.mjcf_chain(scaled, "x_")
    massless = hd.Chain(chain.twists, chain.g_st0, chain.link_frames, [chain.link_inertias[0], np.zeros((6, 6))])
    with pytest.raises(hd.InputError, match=r"link 2 has mass 0 .* MuJoCo needs a positive mass"):
        mb.mjcf_chain(massless, "x_")
    with pytest.raises(hd.InputError, match="cone: expected 'pyramidal' or 'elliptic', got 'round'"):
        mb.mjcf_hand(chain, cone="round")
    with pytest.raises(hd.InputError, match="integrator: expected"):
        mb.mjcf_hand(chain, integrator="leapfrog")
    with pytest.raises(hd.InputError, match="constraint: contact constraints need an object"):
        mb.mjcf_hand(chain, constraint="connect")
    with pytest.raises(hd.InputError, match="g_oc: a contact constraint needs the contact frames"):
        mb.mjcf_hand(chain, constraint="connect", mass=1.0, object_size=[0.1, 0.1, 0.1])
    with pytest.raises(hd.ShapeError, match=r"g_oc: expected shape \(1, 4, 4\), got \(4, 4\)"):
        mb.mjcf_hand(chain, mass=1.0, object_size=[0.1, 0.1, 0.1], g_oc=np.eye(4))
    with pytest.raises(hd.ShapeError, match="object_size: a box needs its three side lengths"):
        mb.mjcf_hand(chain, mass=1.0, object_size=0.1)
    with pytest.raises(hd.InputError, match=r"eq_solimp: the impedances d0, dwidth must lie in \(0, 1\)"):
        mb.mjcf_hand(chain, mass=1.0, object_size=[0.1] * 3, g_oc=[np.eye(4)], constraint="weld", eq_solimp=[1, 1, 0])
    with pytest.raises(hd.InputError, match="prefixes: expected 2 distinct prefixes"):
        mb.mjcf_hand([chain, chain], prefixes=["a", "a"])


# ------------------------------------------------------------------------------------------ free object
def _object_plant(rng: np.random.Generator, **kw: object) -> mb.MujocoPlant:
    finger = hd.planar_chain([0.1], [0.1], gravity=(0, 0, -G))
    body = hd.RigidBody(1.3, _random_inertia(rng))
    return mb.mujoco_plant(
        [finger], body=body, object_size=[0.1, 0.2, 0.3], contact=False, palm_pose=hd.exp_se3(rng.normal(size=6)), **kw
    )  # type: ignore[arg-type]


def test_free_joint_velocity_against_mujoco_integration(rng: np.random.Generator) -> None:
    """qvel = (world velocity of the body origin, body angular velocity): stepping MuJoCo's own mj_integratePos by
    ±h, (log(g0⁻¹g₊) − log(g0⁻¹g₋))/2h is the MLS body twist V^b = (Rᵀv_w, ω_b) (central difference, O(h²) ≈ 1e-10)."""
    plant = _object_plant(rng)
    m, d = plant.model, plant.data
    for _ in range(5):
        g_po, V = hd.exp_se3(rng.normal(size=6)), rng.normal(size=6)
        plant.set_state([0.0], [0.0], g_po, V)
        g_wo = plant.palm_pose @ g_po
        ob = plant.object_body
        np.testing.assert_allclose(d.xpos[ob], g_wo[:3, 3], atol=1e-14)
        np.testing.assert_allclose(d.xmat[ob].reshape(3, 3), g_wo[:3, :3], atol=1e-14)
        g_back, V_back = plant.object_state()
        np.testing.assert_allclose(g_back, g_po, atol=1e-14)
        np.testing.assert_allclose(V_back, V, atol=1e-14)
        h = 1e-5
        poses = []
        for s in (h, -h):
            q = d.qpos.copy()
            mujoco.mj_integratePos(m, q, d.qvel, s)
            poses.append(mb.pose_from_free_joint(q[plant.object_qpos])[0])
        g0inv = hd.inv_se3(g_wo)
        V_fd = (hd.log_se3(g0inv @ poses[0]) - hd.log_se3(g0inv @ poses[1])) / (2 * h)
        np.testing.assert_allclose(V_fd, V, atol=1e-8)


def test_object_acceleration_against_fd_and_newton_euler(rng: np.random.Generator) -> None:
    """V̇^b from qacc (v̇_b = Rᵀa_w − ω × v_b) equals hd.chains.body_forward_dynamics under gravity (palm frame) and an
    applied body wrench (1e-10: same equations in double precision), and the central difference of V^b along
    MuJoCo's RK4 integration (h = 1e-4, O(h²) truncation: 1e-6 relative)."""
    plant = _object_plant(rng, integrator="RK4", timestep=1e-4)
    for _ in range(3):
        g_po, V, F = hd.exp_se3(rng.normal(size=6)), rng.normal(size=6), rng.normal(size=6)
        plant.set_state([0.0], [0.0], g_po, V, forward=False)
        plant.set_object_wrench(F)
        plant.forward()
        dV = plant.object_acceleration()
        assert plant.body is not None
        ref = hd.chains.body_forward_dynamics(plant.body, g_po, V, F, gravity=plant.fingers.gravity)
        np.testing.assert_allclose(dV, ref, rtol=1e-10, atol=1e-10)
        # qacc back from the body acceleration
        d = plant.data
        np.testing.assert_allclose(
            mb.qacc_from_body_acceleration(d.qpos[plant.object_qpos], V, dV), d.qacc[plant.object_dof], atol=1e-10
        )
        # along MuJoCo's own RK4 integration, under gravity alone (a body-fixed wrench would be held constant in
        # the world frame over each step by qfrc_applied, an O(h) modelling error of its own)
        plant.set_object_wrench(np.zeros(6))
        d = plant.data
        states, Vs = [], []
        for _ in range(3):
            states.append((d.qpos.copy(), d.qvel.copy()))
            Vs.append(plant.object_state()[1])
            plant.step()
        d.qpos[:], d.qvel[:] = states[1]
        plant.forward()
        dV_mid = plant.object_acceleration()
        np.testing.assert_allclose(
            (Vs[2] - Vs[0]) / (2 * plant.timestep), dV_mid, rtol=1e-6, atol=1e-6 * float(np.abs(dV_mid).max())
        )


# ------------------------------------------------------------------------------- connect / weld forces
def _slider(m_link: float = 0.5) -> hd.Chain:
    """A one-joint vertical slider (z) whose tool frame is 0.3 m above the palm."""
    g_l = np.eye(4)
    g_l[2, 3] = 0.3
    return hd.Chain(
        [hd.lie.prismatic_twist([0, 0, 1])],
        g_l,
        [g_l],
        [hd.chains.generalized_inertia(m_link, 0.01 * np.eye(3))],
        gravity=(0, 0, -G),
        name="slider",
    )


def _hanging(constraint: str, solimp: tuple[float, ...] = (0.9999, 0.9999, 0.001, 0.5, 2.0)) -> mb.MujocoPlant:
    """A box of 2 kg hanging from the slider by a contact constraint at its top face (contact z axis down, into
    the box), the slider torque holding the whole system still."""
    m_obj = 2.0
    g_po = np.eye(4)
    g_po[2, 3] = 0.2
    flip = np.diag([1.0, -1.0, -1.0])
    g_oc = np.eye(4)
    g_oc[:3, :3], g_oc[2, 3] = flip, 0.05
    g_tc = np.eye(4)
    g_tc[:3, :3], g_tc[2, 3] = flip, -0.05
    plant = mb.mujoco_plant(
        [_slider()],
        body=hd.RigidBody.box(m_obj, [0.1] * 3),
        object_size=[0.1] * 3,
        g_po=g_po,
        g_oc=[g_oc],
        g_tc=[g_tc],
        constraint=constraint,
        eq_solimp=solimp,
        theta=[0.0],
    )
    plant.set_torques([(0.5 + m_obj) * G])
    plant.forward()
    return plant


@pytest.mark.parametrize("constraint", ["connect", "weld"])
def test_connect_force_of_a_hanging_object(constraint: str) -> None:
    """The finger holds the object up with m g: MuJoCo's efc_force of the equality is −(force on the object, world),
    so the force on the object is +m g along world z and, in the contact frame whose z points down into the box,
    f3 = −m g (pulling). MuJoCo's value differs from m g by the soft-constraint error, within κ."""
    plant = _hanging(constraint)
    np.testing.assert_allclose(plant.site_separation(), 0.0, atol=1e-15)
    d = plant.data
    rows = np.flatnonzero(d.efc_type[: d.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY)
    assert d.efc_force[rows[2]] < 0  # world z of body1 (finger) minus body2 (object): pulls the object up
    err = plant.equality_error()
    mg = 2.0 * G
    f = plant.equality_forces()[0]
    assert abs(f[2] + mg) <= err.kappa * mg
    np.testing.assert_allclose(f[:2], 0.0, atol=1e-12)
    np.testing.assert_allclose(err.ideal[2], -mg, rtol=1e-12)  # the hard constraint carries exactly m g
    np.testing.assert_allclose(err.force, d.efc_force[rows], rtol=1e-9)  # MuJoCo's solver reached -(A+R)⁻¹b
    W = plant.equality_wrenches()[0]
    np.testing.assert_allclose(W[:3], f, rtol=1e-12)
    np.testing.assert_allclose(W[3:], 0.0, atol=1e-12)
    assert 0.9 < err.estimate / err.kappa < 1.1 if constraint == "connect" else err.estimate >= err.kappa


@pytest.mark.parametrize("d0", [0.9, 0.99, 0.9999])
def test_soft_constraint_error_scales_with_impedance(d0: float) -> None:
    """The connect's rows decouple here (A = J M⁻¹ Jᵀ is diagonal): along gravity A_zz = 1/m_slider + 1/m_box =
    2.5 (worked out by hand), R_zz = (1−d)/d · Â_zz with MuJoCo's approximation Â (efc_diagA), and the force is
    f* A/(A + R), i.e. the relative error R/(A + R), to 1e-9 (the solver's tolerance is 1e-10)."""
    plant = _hanging("connect", (d0, d0, 0.001, 0.5, 2.0))
    d = plant.data
    J = d.efc_J.reshape(-1, plant.model.nv)[: d.ne]
    Minv = np.linalg.inv(plant.mass_matrix())
    np.testing.assert_allclose((J @ Minv @ J.T)[2, 2], 1 / 0.5 + 1 / 2.0, rtol=1e-12)
    R = d.efc_R[2]
    np.testing.assert_allclose(R, (1 - d0) / d0 * d.efc_diagA[2], rtol=1e-12)
    f = plant.equality_forces()[0][2]
    np.testing.assert_allclose((f + 2 * G) / (2 * G), R / (2.5 + R), rtol=1e-9)
    err = plant.equality_error()
    assert R / (2.5 + R) <= err.kappa  # κ bounds the worst row, here the x/y rows with A = 1/m_box


def _point_kinematics(chain: hd.Chain, th: np.ndarray, dth: np.ndarray) -> tuple[np.ndarray, ...]:
    """Tool point p, its Jacobian J_p = [I, −p̂] J^s and the velocity-product term of its acceleration."""
    p = hd.forward_kinematics(chain, th)[:3, 3]
    Js = hd.spatial_jacobian(chain, th)
    dJs = hd.chains.spatial_jacobian_dot(chain, th, dth)
    P = np.hstack([np.eye(3), -hd.hat_so3(p)])
    Vs = Js @ dth
    vp = P @ Vs
    return p, P @ Js, P @ dJs @ dth + np.cross(Vs[3:], vp)


def test_connect_forces_and_accelerations_against_kkt(allegro: list[hd.Chain], rng: np.random.Generator) -> None:
    """Two Allegro fingers holding a box by connects, at a random consistent state with velocities: the hard-
    constraint solve of handdyn's finger dynamics + Newton–Euler object (written here) gives f*, θ̈*, V̇*.
    MuJoCo's A, b reproduce f* exactly (1e-8), its forces are within κ‖f*‖, and its accelerations are
    q̈* + M⁻¹Jᵀ(f − f*) (1e-8): the soft-constraint error is all there is."""
    fingers = [allegro[0], allegro[3]]
    fs = hd.ChainSet(fingers)
    th = np.array([0.1, 0.6, 0.5, 0.4, 1.2, 0.3, 0.4, 0.5])
    tool = hd.forward_kinematics(fs, th)
    g_po = hd.make_se3(hd.exp_so3(rng.normal(size=3)), tool[:, :3, 3].mean(axis=0) + [0.0, 0.0, 0.02])
    g_oc = hd.inv_se3(g_po) @ tool  # contact frames = tool frames (g_tc = I): a consistent grasp
    body = hd.RigidBody.box(0.15, [0.05, 0.06, 0.04])
    palm = hd.exp_se3(rng.normal(size=6))
    plant = mb.mujoco_plant(
        fingers,
        body=body,
        object_size=[0.05, 0.06, 0.04],
        g_po=g_po,
        g_oc=g_oc,
        constraint="connect",
        contact=False,
        palm_pose=palm,
    )
    R, V = g_po[:3, :3], rng.normal(size=6) * 0.3
    r = g_oc[:, :3, 3]
    dth = np.zeros(8)
    kin = []
    for i, (c, sl) in enumerate(zip(fingers, fs.slices())):
        _, Jp, _ = _point_kinematics(c, th[sl], np.zeros(c.n))
        v_obj = R @ (V[:3] + np.cross(V[3:], r[i]))
        dth[sl] = np.linalg.lstsq(Jp, v_obj, rcond=None)[0]
        kin.append(_point_kinematics(c, th[sl], dth[sl]))
        np.testing.assert_allclose(kin[i][1] @ dth[sl], v_obj, atol=1e-12)
    tau = rng.normal(size=8) * 0.05
    plant.set_state(th, dth, g_po, V, forward=False)
    plant.set_torques(tau)
    plant.forward()
    # KKT: x = (θ̈ (8), V̇ (6), f (6): forces on the object at the contacts, palm coordinates)
    Mf, Cf, Nf = hd.dynamics_terms(fs, th, dth)
    Mo, Co, No = hd.chains.body_dynamics(body, g_po, V, fs.gravity)
    K = np.zeros((20, 20))
    rhs = np.zeros(20)
    K[:8, :8], rhs[:8] = Mf, tau - Cf @ dth - Nf
    K[8:14, 8:14], rhs[8:14] = Mo, -Co @ V - No
    for i, sl in enumerate(fs.slices()):
        _, Jp, acc = kin[i]
        cols = slice(14 + 3 * i, 17 + 3 * i)
        K[sl, cols] = Jp.T  # the reaction −f acts on the finger: M θ̈ + J_pᵀ f = τ − C θ̇ − N
        K[8:11, cols] = -R.T
        K[11:14, cols] = -hd.hat_so3(r[i]) @ R.T
        rows = slice(14 + 3 * i, 17 + 3 * i)
        K[rows, sl] = Jp
        K[rows, 8:11] = -R
        K[rows, 11:14] = R @ hd.hat_so3(r[i])  # −R(ω̇ × r) = R r̂ ω̇
        rhs[rows] = -acc + R @ np.cross(V[3:], V[:3] + np.cross(V[3:], r[i]))
    x = np.linalg.solve(K, rhs)
    ddth_s, dV_s, f_s = x[:8], x[8:14], x[14:].reshape(2, 3)
    err = plant.equality_error()
    Rwp = palm[:3, :3]
    np.testing.assert_allclose(-err.ideal.reshape(2, 3), f_s @ Rwp.T, rtol=1e-8, atol=1e-8 * np.abs(f_s).max())
    # the forces in the MLS contact frames (axes of g_po g_oc)
    f_c_star = np.einsum("kji,kj->ki", (g_po @ g_oc)[:, :3, :3], f_s)
    f_c = plant.equality_forces()
    assert np.linalg.norm(f_c - f_c_star) <= 1.01 * err.kappa * np.linalg.norm(f_c_star)  # 1 %: solver tolerance
    # accelerations: MuJoCo's = hard-constraint ones + M⁻¹ Jᵀ (f − f*)
    m, d = plant.model, plant.data
    J = d.efc_J.reshape(-1, m.nv)[: d.ne]
    dq = np.zeros(m.nv)
    mujoco.mj_solveM(m, d, dq[None], (J.T @ (err.force - err.ideal))[None])
    qacc_star = np.zeros(m.nv)
    qacc_star[plant.finger_dof] = ddth_s
    qacc_star[plant.object_dof] = mb.qacc_from_body_acceleration(d.qpos[plant.object_qpos], V, dV_s)
    np.testing.assert_allclose(d.qacc, qacc_star + dq, rtol=1e-8, atol=1e-8 * np.abs(qacc_star).max())
    np.testing.assert_allclose(plant.finger_accelerations(), ddth_s, rtol=1e-2, atol=1e-2 * np.abs(ddth_s).max())


# ------------------------------------------------------------------------------------------ real contacts
def _resting(
    object_shape: str = "box",
    tip_capsule: bool = False,
    friction: float = 1.0,
    inertia: float | None = None,
    condim: int = 3,
    torque: float = 0.0,
) -> mb.MujocoPlant:
    """An object resting on the fingertip sphere (radius 2 cm) of the vertical slider, which carries the total
    weight, after 0.3 s of settling."""
    m_obj = 0.4
    size: list[float] | float = [0.1, 0.1, 0.1] if object_shape == "box" else 0.05
    g_po = np.eye(4)
    g_po[2, 3] = 0.3 + 0.02 + 0.05
    if inertia is not None:
        body = hd.RigidBody(m_obj, inertia * np.eye(3))
    else:
        body = hd.RigidBody.box(m_obj, [0.1] * 3) if object_shape == "box" else hd.RigidBody.sphere(m_obj, 0.05)
    options = dict(
        body=body,
        object_shape=object_shape,
        object_size=size,
        g_po=g_po,
        tip_radius=0.02,
        friction=(friction, 0.005, 0.0001),
        condim=condim if friction > 0 else 1,
        cone="elliptic",
        solref=(0.005, 1.0),
    )
    if not tip_capsule:
        plant = mb.mujoco_plant([_slider()], theta=[0.0], **options)  # type: ignore[arg-type]
    else:
        # the finger geom as a capsule (MuJoCo type 3) under a sphere object (type 2): MuJoCo makes the object geom1
        xml = mb.mjcf_hand(_slider(), **options)  # type: ignore[arg-type]
        xml = xml.replace('type="sphere" size="0.02"', 'type="capsule" size="0.02 1e-06"', 1)
        model = mujoco.MjModel.from_xml_string(xml)
        plant = mb.MujocoPlant(
            model, mujoco.MjData(model), xml, hd.ChainSet([_slider()]), np.eye(4), options["body"], None, ("f0_",)
        )  # type: ignore[arg-type]
    plant.set_torques([(0.5 + m_obj) * G])
    for _ in range(300):
        plant.set_object_wrench([0.0, 0.0, 0.0, 0.0, 0.0, torque])  # body frame: re-applied as the object turns
        plant.step()
    plant.forward()
    return plant


@pytest.mark.parametrize("capsule", [False, True])
def test_soft_finger_torsion(capsule: bool) -> None:
    """condim 4 (soft finger): a torque of 5 mN·m about the vertical on the resting object, within the torsional
    limit γ f_n = 0.005 m · 3.9 N, is held by the finger, whose torque on the object about the inward normal is
    f4 = −5 mN·m, whichever geom MuJoCo calls geom1 (1e-4: under MuJoCo's soft torsional friction the object
    creeps at a steady 0.02 rad/s, but it does not accelerate, so the torques balance)."""
    plant = _resting("sphere", tip_capsule=capsule, condim=4, torque=0.005)
    c = plant.finger_contacts()
    np.testing.assert_allclose(c.torsion[0], -0.005, rtol=1e-4)
    np.testing.assert_allclose(c.force_c[0], [0, 0, 0.4 * G], rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize(("shape", "capsule"), [("box", False), ("sphere", False), ("sphere", True)])
def test_contact_force_of_a_resting_object(shape: str, capsule: bool) -> None:
    """The finger pushes the resting object up with its weight, whichever geom MuJoCo calls geom1: MLS frame
    z = world up (inward normal into the object), force_c = (0, 0, m g) (1e-6: settled to e^(−60) of the 5 ms
    contact time constant, the rest is the solver's tolerance)."""
    plant = _resting(shape, capsule)
    d = plant.data
    assert d.ncon == 1
    obj_is_geom1 = int(plant.model.geom_bodyid[d.contact[0].geom1]) == plant.object_body
    assert obj_is_geom1 == capsule
    c = plant.finger_contacts()
    mg = 0.4 * G
    assert c.active[0] and c.n_contacts[0] == 1
    np.testing.assert_allclose(c.frame[0][:, 2], [0, 0, 1], atol=1e-9)
    np.testing.assert_allclose(np.linalg.det(c.frame[0]), 1.0, atol=1e-12)
    np.testing.assert_allclose(c.force_c[0], [0, 0, mg], rtol=1e-6, atol=1e-6 * mg)
    np.testing.assert_allclose(c.force[0], [0, 0, mg], rtol=1e-6, atol=1e-6 * mg)
    assert -1e-3 < c.gap[0] < 0  # a slight penetration (soft contact)
    np.testing.assert_allclose(c.point[0][:2], 0.0, atol=1e-9)
    # the components in a given frame (a rotated one): the same force, projected
    Rz = hd.exp_so3([0.3, 0.0, 0.0])
    c2 = plant.finger_contacts(frames=Rz[None])
    np.testing.assert_allclose(c2.force_c[0], Rz.T @ c.force[0], atol=1e-12)
    with pytest.raises(hd.ShapeError, match=r"frames: expected shape \(1, 3, 3\) or \(1, 4, 4\), got \(3, 3\)"):
        plant.finger_contacts(frames=Rz)


def test_slip_velocity_against_kinematics(rng: np.random.Generator) -> None:
    """v_t = (I − nnᵀ)(v_obj(p) − v_finger(p)) at the contact point, the material point velocities computed here
    from the object's body twist and the finger's spatial Jacobian (1e-12: the same rigid-body kinematics)."""
    plant = _resting()
    th, _, g_po, _ = plant.state()
    V, dth = rng.normal(size=6), rng.normal(size=1)
    plant.set_state(th, dth, g_po, V)
    c = plant.finger_contacts()
    p, n = c.point[0], c.frame[0][:, 2]
    R, po = g_po[:3, :3], g_po[:3, 3]
    v_obj = R @ (V[:3] + np.cross(V[3:], R.T @ (p - po)))
    Vs = hd.spatial_jacobian(plant.fingers, th) @ dth
    v_fin = Vs[:3] + np.cross(Vs[3:], p)
    v = v_obj - v_fin
    np.testing.assert_allclose(plant.slip_velocities()[0], v - (v @ n) * n, atol=1e-12)


def test_slip_meter_on_a_frictionless_slide() -> None:
    """A box sliding without friction over the fingertip at 5 cm/s slips u·t (1e-3: the box is given a large
    rotational inertia so that its weight, acting off the contact point, does not tip it within 0.2 s)."""
    plant = _resting(friction=0.0, inertia=100.0)
    th, dth, g_po, _ = plant.state()
    u = 0.05
    plant.set_state(th, dth, g_po, np.array([u, 0.0, 0.0, 0.0, 0.0, 0.0]))
    meter = mb.SlipMeter(plant)
    for _ in range(200):
        meter.update()
        plant.step()
        plant.forward()
    t = 200 * plant.timestep
    np.testing.assert_allclose(meter.displacement[0], [u * t, 0, 0], rtol=1e-3, atol=1e-3 * u * t)
    np.testing.assert_allclose(meter.distance[0], u * t, rtol=1e-3)
    np.testing.assert_allclose(plant.object_state()[0][0, 3], u * t, rtol=1e-3)


# ------------------------------------------------------------------------------------------ planar object
def _planar_plant(rng: np.random.Generator, **kw: object) -> mb.MujocoPlant:
    finger = hd.planar_chain([0.1], [0.1])
    body = hd.RigidBody(0.7, _random_inertia(rng))
    g0 = np.array([[np.cos(0.4), -np.sin(0.4), 0.02], [np.sin(0.4), np.cos(0.4), -0.03], [0.0, 0.0, 1.0]])
    return mb.mujoco_plant(
        [finger],
        body=body,
        object_size=[0.1, 0.2, 0.3],
        contact=False,
        g_po=g0,
        object_joint="planar",
        palm_pose=hd.exp_se3(rng.normal(size=6)),
        **kw,
    )  # type: ignore[arg-type]


def _se2(phi: float, x: float, y: float) -> np.ndarray:
    return np.array([[np.cos(phi), -np.sin(phi), x], [np.sin(phi), np.cos(phi), y], [0.0, 0.0, 1.0]])


def test_planar_object_joint_kinematics(rng: np.random.Generator) -> None:
    """object_joint='planar': qpos = (x, y, φ) of g_po = [R(φ), (x, y)] in the palm frame (the slides' ref values
    make the initial pose qpos0); MuJoCo's body pose is g_wp g_po (1e-14), and stepping MuJoCo's own
    mj_integratePos by ±h gives the body twist V^b = (R(φ)ᵀ(ẋ, ẏ), φ̇) (central difference, 1e-8)."""
    plant = _planar_plant(rng)
    m, d = plant.model, plant.data
    assert plant.planar_object and plant.object_qpos.shape == (3,) and plant.object_dof.shape == (3,)
    g_start, V_start = plant.object_state()
    np.testing.assert_allclose(g_start, _se2(0.4, 0.02, -0.03), atol=1e-15)
    np.testing.assert_allclose(V_start, 0.0)
    np.testing.assert_allclose(m.qpos0[plant.object_qpos], [0.02, -0.03, 0.4], atol=1e-15)
    for _ in range(5):
        g_po = _se2(rng.uniform(-3, 3), *rng.normal(scale=0.1, size=2))
        V = rng.normal(size=3)
        plant.set_state([0.0], [0.0], g_po, V)
        g_wo = plant.palm_pose @ hd.make_se3(
            hd.exp_so3([0.0, 0.0, np.arctan2(g_po[1, 0], g_po[0, 0])]), [g_po[0, 2], g_po[1, 2], 0.0]
        )
        ob = plant.object_body
        np.testing.assert_allclose(d.xpos[ob], g_wo[:3, 3], atol=1e-14)
        np.testing.assert_allclose(d.xmat[ob].reshape(3, 3), g_wo[:3, :3], atol=1e-14)
        g_back, V_back = plant.object_state()
        np.testing.assert_allclose(g_back, g_po, atol=1e-14)
        np.testing.assert_allclose(V_back, V, atol=1e-14)
        h = 1e-5
        poses = []
        q0 = d.qpos.copy()
        for s in (h, -h):
            q = q0.copy()
            mujoco.mj_integratePos(m, q, d.qvel, s)
            d.qpos[:] = q
            mujoco.mj_kinematics(m, d)
            poses.append(hd.make_se3(d.xmat[ob].reshape(3, 3).copy(), d.xpos[ob].copy()))
        plant.set_state([0.0], [0.0], g_po, V)
        g0inv = hd.inv_se3(g_wo)
        V_fd = (hd.log_se3(g0inv @ poses[0]) - hd.log_se3(g0inv @ poses[1])) / (2 * h)
        np.testing.assert_allclose(V_fd, [V[0], V[1], 0.0, 0.0, 0.0, V[2]], atol=1e-8)


def test_planar_object_acceleration_against_newton_euler(rng: np.random.Generator) -> None:
    """The planar body acceleration from qacc, v̇ = Rᵀp̈ + φ̇(v_y, −v_x), equals the planar Newton–Euler equations
    under gravity (palm frame) and an applied body wrench (f_x, f_y, τ_z): m(v̇ − φ̇(v_y, −v_x)) = f + m Rᵀg,
    I_zz φ̈ = τ (1e-10: the same equations in double precision); and the central difference of V^b along MuJoCo's
    RK4 integration (h = 1e-4: O(h²), 1e-6 relative)."""
    plant = _planar_plant(rng, integrator="RK4", timestep=1e-4, gravity=(0.0, -G, 0.0))
    assert plant.body is not None
    m_obj, Izz = plant.body.mass, plant.body.inertia[2, 2]
    for _ in range(3):
        g_po = _se2(rng.uniform(-3, 3), *rng.normal(scale=0.1, size=2))
        V, F = rng.normal(size=3), rng.normal(size=3)
        plant.set_state([0.0], [0.0], g_po, V, forward=False)
        plant.set_object_wrench(F)
        plant.forward()
        dV = plant.object_acceleration()
        R = g_po[:2, :2]
        lin = F[:2] / m_obj + R.T @ np.array([0.0, -G]) + V[2] * np.array([V[1], -V[0]])
        np.testing.assert_allclose(dV, [lin[0], lin[1], F[2] / Izz], rtol=1e-10, atol=1e-10)
        plant.set_object_wrench(np.zeros(3))
        d = plant.data
        states, Vs = [], []
        for _ in range(3):
            states.append((d.qpos.copy(), d.qvel.copy()))
            Vs.append(plant.object_state()[1])
            plant.step()
        d.qpos[:], d.qvel[:] = states[1]
        plant.forward()
        dV_mid = plant.object_acceleration()
        np.testing.assert_allclose(
            (Vs[2] - Vs[0]) / (2 * plant.timestep), dV_mid, rtol=1e-6, atol=1e-6 * float(np.abs(dV_mid).max())
        )


def test_planar_object_bad_input(rng: np.random.Generator) -> None:
    chain = hd.planar_chain([0.1], [0.1])
    box = dict(mass=1.0, object_size=[0.1, 0.1, 0.1])
    with pytest.raises(hd.InputError, match="object_joint: expected 'free' or 'planar', got 'ball'"):
        mb.mjcf_hand(chain, object_joint="ball", **box)  # type: ignore[arg-type]
    with pytest.raises(hd.InputError, match="constraint: contact constraints are implemented for a free object"):
        mb.mjcf_hand(chain, object_joint="planar", constraint="connect", g_oc=[np.eye(4)], **box)  # type: ignore[arg-type]
    with pytest.raises(hd.InputError, match="g_po: a planar object must turn about the palm's z axis only"):
        mb.mjcf_hand(chain, object_joint="planar", g_po=hd.exp_se3([0, 0, 0, 0.3, 0, 0]), **box)  # type: ignore[arg-type]
    plant = _planar_plant(rng)
    with pytest.raises(hd.ShapeError, match=r"Vb_po: expected shape \(3,\), got \(6,\)"):
        plant.set_state([0.0], [0.0], _se2(0.0, 0.0, 0.0), np.zeros(6))
    with pytest.raises(hd.ShapeError, match=r"F: expected shape \(3,\), got \(6,\)"):
        plant.set_object_wrench(np.zeros(6))


def test_slip_velocity_with_saved_qvel(rng: np.random.Generator) -> None:
    """slip_velocities(qvel) uses the given velocities with the contacts and kinematics in data: equal to writing
    them into data.qvel (1e-15), which is what a runner needs after mj_step (contacts of the old state)."""
    plant = _resting()
    qv = rng.normal(size=plant.model.nv)
    v_given = plant.slip_velocities(qv)
    plant.data.qvel[:] = qv
    np.testing.assert_allclose(v_given, plant.slip_velocities(), atol=1e-15)
    assert np.abs(v_given).max() > 0

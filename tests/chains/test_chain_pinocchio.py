"""The POE model of real robots against Pinocchio's own, full URDF model (not the reduced model handdyn builds):
every Allegro finger, the UR5 arm, the TriFinger finger and the Panda arm with a prismatic finger joint, at 100
random states each.

Tolerance: 1e-9 relative to the largest entry of each quantity. Both sides are double-precision evaluations of the
same rigid-body model by different algorithms (POE/composite-inertia vs Featherstone), so they agree to ~1e-15; the
1e-9 the issue asks for leaves room for URDF round-off without hiding a real error, which would be O(1).
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
import pytest

import handdyn as hd

N_STATES = 100
RTOL = 1e-9


@dataclass
class Case:
    name: str
    urdf: str
    tip: str
    chain: hd.Chain
    model: pin.Model
    idx_q: list[int]
    idx_v: list[int]


def _case(name: str, urdf: str, tip: str) -> Case:
    chain = hd.chain_from_urdf(urdf, tip=tip)
    model = pin.buildModelFromUrdf(urdf)
    ids = [model.getJointId(nm) for nm in chain.joint_names]
    return Case(name, urdf, tip, chain, model, [model.joints[j].idx_q for j in ids],
                [model.joints[j].idx_v for j in ids])


def _cases() -> list[Case]:
    allegro = str(hd.chains.allegro_hand_urdf())
    cases = [_case(f"allegro-{tip}", allegro, tip) for tip in hd.chains.ALLEGRO_RIGHT_TIPS]
    cases.append(_case("ur5", str(hd.chains.ur5_urdf()), "tool0"))
    cases.append(_case("finger_edu", str(hd.chains.finger_edu_urdf()), "finger_tip_link"))
    cases.append(_case("panda-leftfinger", str(hd.chains.robot_urdf("panda_description/urdf/panda.urdf")),
                       "panda_leftfinger"))
    return cases


CASES = _cases()


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))


@pytest.fixture(params=CASES, ids=[c.name for c in CASES], scope="module")
def case_states(request: pytest.FixtureRequest) -> tuple[Case, np.ndarray, np.ndarray, np.ndarray]:
    case: Case = request.param
    rng = np.random.default_rng(zlib.crc32(case.name.encode()))
    n = case.chain.n
    theta = rng.uniform(-1.5, 1.5, (N_STATES, n))
    dtheta = rng.uniform(-2.0, 2.0, (N_STATES, n))
    ddtheta = rng.uniform(-3.0, 3.0, (N_STATES, n))
    return case, theta, dtheta, ddtheta


def _pin_eval(case: Case, theta: np.ndarray, dtheta: np.ndarray, ddtheta: np.ndarray) -> dict[str, np.ndarray]:
    m = case.model
    d = m.createData()
    fid = m.getFrameId(case.tip)
    out: dict[str, list[np.ndarray]] = {k: [] for k in ("g", "Js", "Jb", "dJs", "dJb", "M", "C", "G", "tau")}
    iv = case.idx_v
    for t, dt, ddt in zip(theta, dtheta, ddtheta):
        q = pin.neutral(m)
        v = np.zeros(m.nv)
        a = np.zeros(m.nv)
        q[case.idx_q] = t
        v[iv] = dt
        a[iv] = ddt
        pin.framesForwardKinematics(m, d, q)
        out["g"].append(d.oMf[fid].homogeneous.copy())
        pin.computeJointJacobians(m, d, q)
        out["Js"].append(pin.getFrameJacobian(m, d, fid, pin.WORLD)[:, iv])
        out["Jb"].append(pin.getFrameJacobian(m, d, fid, pin.LOCAL)[:, iv])
        pin.computeJointJacobiansTimeVariation(m, d, q, v)
        pin.updateFramePlacements(m, d)
        out["dJs"].append(pin.getFrameJacobianTimeVariation(m, d, fid, pin.WORLD)[:, iv])
        out["dJb"].append(pin.getFrameJacobianTimeVariation(m, d, fid, pin.LOCAL)[:, iv])
        M = pin.crba(m, d, q)
        M = np.triu(M) + np.triu(M, 1).T
        out["M"].append(M[np.ix_(iv, iv)])
        out["C"].append(pin.computeCoriolisMatrix(m, d, q, v)[np.ix_(iv, iv)])
        out["G"].append(pin.computeGeneralizedGravity(m, d, q)[iv])
        out["tau"].append(pin.rnea(m, d, q, v, a)[iv])
    return {k: np.array(v) for k, v in out.items()}


def test_against_pinocchio(case_states: tuple[Case, np.ndarray, np.ndarray, np.ndarray]) -> None:
    case, theta, dtheta, ddtheta = case_states
    ch = case.chain
    ref = _pin_eval(case, theta, dtheta, ddtheta)
    ours = {
        "g": hd.forward_kinematics(ch, theta),
        "Js": hd.spatial_jacobian(ch, theta),
        "Jb": hd.body_jacobian(ch, theta),
        "dJs": hd.chains.spatial_jacobian_dot(ch, theta, dtheta),
        "dJb": hd.chains.body_jacobian_dot(ch, theta, dtheta),
        "M": hd.mass_matrix(ch, theta),
        "C": hd.coriolis_matrix(ch, theta, dtheta),
        "G": hd.gravity_forces(ch, theta),
        "tau": hd.inverse_dynamics(ch, theta, dtheta, ddtheta),
    }
    for key, value in ours.items():
        assert value.shape == ref[key].shape, key
        for i in range(N_STATES):
            err = _rel(value[i], ref[key][i])
            assert err < RTOL, f"{case.name}: {key} differs from Pinocchio by {err:.2e} (relative) at state {i}"


def test_pinocchio_backend_matches_poe(case_states: tuple[Case, np.ndarray, np.ndarray, np.ndarray]) -> None:
    case, theta, dtheta, ddtheta = case_states
    ch = case.chain
    th, dth, ddth = theta[:7].reshape(7, ch.n), dtheta[:7], ddtheta[:7]
    for fn, args in [
        (hd.forward_kinematics, (th,)),
        (hd.spatial_jacobian, (th,)),
        (hd.body_jacobian, (th,)),
        (hd.chains.spatial_jacobian_dot, (th, dth)),
        (hd.chains.body_jacobian_dot, (th, dth)),
        (hd.mass_matrix, (th,)),
        (hd.coriolis_matrix, (th, dth)),
        (hd.gravity_forces, (th,)),
        (hd.inverse_dynamics, (th, dth, ddth)),
        (hd.forward_dynamics, (th, dth, ddth)),
    ]:
        a = fn(ch, *args)  # type: ignore[operator]
        b = fn(ch, *args, backend="pinocchio")  # type: ignore[operator]
        assert a.shape == b.shape
        assert _rel(a, b) < RTOL, fn.__name__


def test_allegro_fingers_share_the_palm(allegro: list[hd.Chain]) -> None:
    """hand_from_urdf splits the hand into four 4-joint fingers with the URDF's joint names, all from the palm."""
    assert [c.name for c in allegro] == ["index", "middle", "ring", "thumb"]
    assert [c.n for c in allegro] == [4, 4, 4, 4]
    assert allegro[3].joint_names == ("joint_12.0", "joint_13.0", "joint_14.0", "joint_15.0")
    tips = np.array([hd.forward_kinematics(c, np.zeros(4))[:3, 3] for c in allegro])
    assert np.all(np.linalg.norm(tips, axis=1) > 0.05)  # fingertips are away from the palm origin


def test_place_chain_and_base_frame() -> None:
    """A chain from a non-root base equals the chain from the root moved by the inverse base pose."""
    urdf = str(hd.chains.ur5_urdf())
    full = hd.chain_from_urdf(urdf, tip="tool0")
    sub = hd.chain_from_urdf(urdf, tip="tool0", base="shoulder_link")
    assert sub.n == full.n - 1  # the shoulder pan joint is above the base and is locked
    theta = np.random.default_rng(2).uniform(-1, 1, (5, sub.n))
    theta_full = np.concatenate([np.zeros((5, 1)), theta], axis=1)
    model = pin.buildModelFromUrdf(urdf)
    d = model.createData()
    pin.framesForwardKinematics(model, d, pin.neutral(model))
    g_wb = d.oMf[model.getFrameId("shoulder_link")].homogeneous
    np.testing.assert_allclose(g_wb @ hd.forward_kinematics(sub, theta), hd.forward_kinematics(full, theta_full),
                               atol=1e-12)
    # place_chain moves the base: the same world poses, Jacobians related by the adjoint, same M and gravity.
    placed = hd.chains.place_chain(sub, g_wb)
    np.testing.assert_allclose(hd.forward_kinematics(placed, theta), hd.forward_kinematics(full, theta_full),
                               atol=1e-12)
    np.testing.assert_allclose(hd.spatial_jacobian(placed, theta), hd.spatial_jacobian(full, theta_full)[..., 1:],
                               atol=1e-12)
    np.testing.assert_allclose(hd.mass_matrix(placed, theta), hd.mass_matrix(full, theta_full)[..., 1:, 1:],
                               atol=1e-12)
    np.testing.assert_allclose(hd.gravity_forces(placed, theta), hd.gravity_forces(full, theta_full)[..., 1:],
                               atol=1e-12)
    np.testing.assert_allclose(hd.mass_matrix(placed, theta, backend="pinocchio"), hd.mass_matrix(placed, theta),
                               atol=1e-12)
    np.testing.assert_allclose(hd.spatial_jacobian(placed, theta, backend="pinocchio"),
                               hd.spatial_jacobian(placed, theta), atol=1e-12)


def test_urdf_damping_is_read() -> None:
    fingers = hd.allegro_hand(damping=True)
    np.testing.assert_array_equal(fingers[0].damping, [3.0, 3.0, 8.0, 10.0])  # the URDF's <dynamics damping>
    dtheta = np.array([0.1, -0.2, 0.3, 0.4])
    N = hd.chains.nonlinear_forces(fingers[0], np.zeros(4), dtheta)
    np.testing.assert_allclose(N - hd.gravity_forces(fingers[0], np.zeros(4)), fingers[0].damping * dtheta)


def test_bad_urdf_input(tmp_path: object) -> None:
    urdf = str(hd.chains.allegro_hand_urdf())
    with pytest.raises(hd.errors.UnknownFrameError, match=r"tip: frame 'link_3.0_tipp' does not exist in the URDF"):
        hd.chain_from_urdf(urdf, tip="link_3.0_tipp")
    with pytest.raises(KeyError):  # UnknownFrameError is also a KeyError
        hd.chain_from_urdf(urdf, tip="link_3.0_tip", base="nope")
    with pytest.raises(hd.InputError, match=r"base: frame 'link_7.0' is not on the path"):
        hd.chain_from_urdf(urdf, tip="link_3.0_tip", base="link_7.0")
    with pytest.raises(hd.InputError, match="urdf_path: no such file"):
        hd.chain_from_urdf("/no/such/robot.urdf", tip="x")
    with pytest.raises(hd.InputError, match="tips: expected a non-empty list"):
        hd.hand_from_urdf(urdf, tips=[])
    with pytest.raises(hd.InputError, match="backend: 'pinocchio' needs a chain built by chain_from_urdf"):
        hd.mass_matrix(hd.planar_chain([1.0], [1.0]), [0.0], backend="pinocchio")
    with pytest.raises(hd.InputError, match="backend: expected 'poe' or 'pinocchio', got 'mujoco'"):
        hd.mass_matrix(hd.planar_chain([1.0], [1.0]), [0.0], backend="mujoco")


def test_whole_hand_chainset_against_pinocchio(allegro: list[hd.Chain]) -> None:
    """The four fingers as one ChainSet: block-diagonal M and C, stacked N, block-diagonal Jacobians — equal to
    Pinocchio's full 16-joint model (rows and columns permuted from Pinocchio's joint order to the finger order)."""
    hand = hd.ChainSet(allegro)
    model = pin.buildModelFromUrdf(str(hd.chains.allegro_hand_urdf()))
    d = model.createData()
    perm = [model.joints[model.getJointId(nm)].idx_v for nm in hand.joint_names]
    rng = np.random.default_rng(9)
    theta, dtheta = rng.uniform(-1, 1, (20, 16)), rng.uniform(-1, 1, (20, 16))
    M, C, N = hd.dynamics_terms(hand, theta, dtheta)
    Jb = hd.body_jacobian(hand, theta)
    assert M.shape == (20, 16, 16) and Jb.shape == (20, 24, 16)
    for i in range(20):
        q = np.zeros(16)
        v = np.zeros(16)
        q[perm], v[perm] = theta[i], dtheta[i]
        Mp = pin.crba(model, d, q)
        Mp = np.triu(Mp) + np.triu(Mp, 1).T
        assert _rel(M[i], Mp[np.ix_(perm, perm)]) < RTOL
        assert _rel(C[i], pin.computeCoriolisMatrix(model, d, q, v)[np.ix_(perm, perm)]) < RTOL
        assert _rel(N[i], pin.computeGeneralizedGravity(model, d, q)[perm]) < RTOL
        pin.computeJointJacobians(model, d, q)
        pin.updateFramePlacements(model, d)
        J_ref = np.vstack([pin.getFrameJacobian(model, d, model.getFrameId(t), pin.LOCAL)[:, perm]
                           for t in hd.chains.ALLEGRO_RIGHT_TIPS])
        assert _rel(Jb[i], J_ref) < RTOL
    # Same through the Pinocchio backend, and the set equals its members one by one.
    np.testing.assert_allclose(hd.mass_matrix(hand, theta[:3], backend="pinocchio"), M[:3], atol=1e-14)
    np.testing.assert_allclose(hd.body_jacobian(hand, theta[:3], backend="pinocchio"), Jb[:3], atol=1e-14)
    g = hd.forward_kinematics(hand, theta)
    for c, sl, f in zip(hand.chains, hand.slices(), range(4)):
        np.testing.assert_array_equal(g[:, f], hd.forward_kinematics(c, theta[:, sl]))
        np.testing.assert_array_equal(hd.chains.mass_matrix_derivatives(hand, theta[0])[sl, sl, sl],
                                      hd.chains.mass_matrix_derivatives(c, theta[0, sl]))
    tau = hd.inverse_dynamics(hand, theta, dtheta, dtheta)
    np.testing.assert_allclose(tau, np.einsum("...ij,...j->...i", M, dtheta) + np.einsum("...ij,...j->...i", C, dtheta)
                               + N, atol=1e-12)
    with pytest.raises(hd.InputError, match=r"gravity: chains\[1\] has gravity"):
        hd.ChainSet([allegro[0], allegro[1].with_gravity([0, 0, 9.81])])
    with pytest.raises(hd.InputError, match="chains: expected at least one Chain"):
        hd.ChainSet([])

"""Identities of open-chain kinematics and dynamics over batch shapes (hypothesis), and derivatives against finite
differences, on random spatial chains (revolute, prismatic and helical joints, link frames off the centre of
mass), the planar arm and the UR5.

Finite differences: central differences with step h = 1e-6 have truncation error O(h²) ~ 1e-12 and round-off
O(ε/h) ~ 1e-10 relative, hence the 1e-7 relative tolerance on derivatives below.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import handdyn as hd

from ..conftest import BATCH_SHAPES

H = 1e-6
FD_RTOL = 1e-7


def random_chain(rng: np.random.Generator, n: int) -> hd.Chain:
    twists = []
    for _ in range(n):
        kind = rng.choice(["revolute", "prismatic", "helical"])
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        if kind == "prismatic":
            twists.append(hd.lie.prismatic_twist(axis))
        else:
            xi = hd.revolute_twist(axis, rng.normal(size=3))
            if kind == "helical":
                xi[:3] += 0.3 * axis  # pitch 0.3 m/rad
            twists.append(xi)
    frames = hd.exp_se3(rng.normal(size=(n, 6)))
    inertias = []
    for _ in range(n):
        A = rng.normal(size=(3, 3))
        inertias.append(
            hd.chains.generalized_inertia(rng.uniform(0.5, 2.0), A @ A.T + 0.1 * np.eye(3), rng.normal(size=3))
        )
    return hd.Chain(
        np.array(twists),
        hd.exp_se3(rng.normal(size=6)),
        frames,
        np.array(inertias),
        gravity=rng.normal(size=3) * 5,
        damping=rng.uniform(0, 1, n),
    )


CHAINS = {
    "random4": random_chain(np.random.default_rng(11), 4),
    "random6": random_chain(np.random.default_rng(12), 6),
    "planar3": hd.planar_chain([0.5, 0.4, 0.3], [1.0, 0.8, 0.5]),
}

shapes = st.sampled_from(BATCH_SHAPES)
names = st.sampled_from(sorted(CHAINS))
seeds = st.integers(0, 2**32 - 1)


def _state(name: str, shape: tuple[int, ...], seed: int) -> tuple[hd.Chain, np.ndarray, np.ndarray]:
    ch = CHAINS[name]
    rng = np.random.default_rng(seed)
    return ch, rng.uniform(-2, 2, shape + (ch.n,)), rng.uniform(-2, 2, shape + (ch.n,))


def _skew_part(A: np.ndarray) -> np.ndarray:
    return A + np.swapaxes(A, -1, -2)


@given(names, shapes, seeds)
def test_mass_matrix_spd(name: str, shape: tuple[int, ...], seed: int) -> None:
    ch, theta, _ = _state(name, shape, seed)
    M = hd.mass_matrix(ch, theta)
    assert M.shape == shape + (ch.n, ch.n)
    np.testing.assert_allclose(M, np.swapaxes(M, -1, -2), atol=1e-12)
    assert np.all(np.linalg.eigvalsh(M) > 0)


@given(names, shapes, seeds)
def test_mdot_minus_2c_is_skew(name: str, shape: tuple[int, ...], seed: int) -> None:
    """MLS Lemma 4.2: Ṁ − 2C is skew-symmetric for the Christoffel C."""
    ch, theta, dtheta = _state(name, shape, seed)
    S = hd.chains.mass_matrix_dot(ch, theta, dtheta) - 2 * hd.coriolis_matrix(ch, theta, dtheta)
    scale = np.abs(hd.chains.mass_matrix_dot(ch, theta, dtheta)).max() + 1.0
    np.testing.assert_allclose(_skew_part(S), 0.0, atol=1e-12 * scale)


@given(names, shapes, seeds)
def test_c_dtheta_equals_newton_euler(name: str, shape: tuple[int, ...], seed: int) -> None:
    """C θ̇ (Christoffel) equals the Coriolis and centrifugal torques of the Newton–Euler pass (another algorithm)."""
    ch, theta, dtheta = _state(name, shape, seed)
    zero = np.zeros_like(theta)
    ne = hd.inverse_dynamics(ch, theta, dtheta, zero) - hd.inverse_dynamics(ch, theta, zero, zero)
    ne -= hd.chains.damping_forces(ch, dtheta)
    Cq = np.einsum("...ij,...j->...i", hd.coriolis_matrix(ch, theta, dtheta), dtheta)
    np.testing.assert_allclose(Cq, ne, atol=1e-11 * (np.abs(ne).max() + 1))


@given(names, shapes, seeds)
def test_inverse_and_forward_dynamics_agree(name: str, shape: tuple[int, ...], seed: int) -> None:
    ch, theta, dtheta = _state(name, shape, seed)
    ddtheta = np.random.default_rng(seed + 1).normal(size=theta.shape)
    tau = hd.inverse_dynamics(ch, theta, dtheta, ddtheta)
    M, C, N = hd.dynamics_terms(ch, theta, dtheta)
    np.testing.assert_allclose(
        tau,
        np.einsum("...ij,...j->...i", M, ddtheta) + np.einsum("...ij,...j->...i", C, dtheta) + N,
        atol=1e-10 * (np.abs(tau).max() + 1),
    )
    np.testing.assert_allclose(hd.forward_dynamics(ch, theta, dtheta, tau), ddtheta, atol=1e-8)


def _fd(f, x: np.ndarray, direction: np.ndarray) -> np.ndarray:  # type: ignore[no-untyped-def]
    return (f(x + H * direction) - f(x - H * direction)) / (2 * H)


@pytest.mark.parametrize("name", sorted(CHAINS))
def test_jacobians_against_finite_differences(name: str) -> None:
    ch = CHAINS[name]
    rng = np.random.default_rng(5)
    theta = rng.uniform(-2, 2, ch.n)
    g = hd.forward_kinematics(ch, theta)
    Js, Jb = hd.spatial_jacobian(ch, theta), hd.body_jacobian(ch, theta)
    for i in range(ch.n):
        e = np.eye(ch.n)[i]
        dg = _fd(lambda t: hd.forward_kinematics(ch, t), theta, e)
        np.testing.assert_allclose(hd.lie.vee_se3(dg @ hd.inv_se3(g)), Js[:, i], rtol=FD_RTOL, atol=FD_RTOL)
        np.testing.assert_allclose(hd.lie.vee_se3(hd.inv_se3(g) @ dg), Jb[:, i], rtol=FD_RTOL, atol=FD_RTOL)


@pytest.mark.parametrize("name", sorted(CHAINS))
def test_time_derivatives_against_finite_differences(name: str) -> None:
    ch = CHAINS[name]
    rng = np.random.default_rng(6)
    theta, dtheta = rng.uniform(-2, 2, ch.n), rng.uniform(-2, 2, ch.n)
    for fn, dfn in [
        (hd.spatial_jacobian, hd.chains.spatial_jacobian_dot),
        (hd.body_jacobian, hd.chains.body_jacobian_dot),
        (hd.mass_matrix, hd.chains.mass_matrix_dot),
    ]:
        num = _fd(lambda t, fn=fn: fn(ch, t), theta, dtheta)
        np.testing.assert_allclose(dfn(ch, theta, dtheta), num, rtol=FD_RTOL, atol=FD_RTOL * np.abs(num).max())
    dM = hd.chains.mass_matrix_derivatives(ch, theta)
    for l in range(ch.n):
        num = _fd(lambda t: hd.mass_matrix(ch, t), theta, np.eye(ch.n)[l])
        np.testing.assert_allclose(dM[..., l], num, atol=FD_RTOL * (np.abs(num).max() + 1))


def _kinetic_and_potential(ch: hd.Chain, theta: np.ndarray, dtheta: np.ndarray) -> tuple[float, float]:
    """Energy from the link motions alone (finite-difference body velocities of the link poses)."""
    g = hd.chains.link_poses(ch, theta)
    dg = _fd(lambda t: hd.chains.link_poses(ch, t), theta, dtheta)
    T = 0.0
    V = 0.0
    for i in range(ch.n):
        Vb = hd.lie.vee_se3(hd.inv_se3(g[i]) @ dg[i])
        Mi = ch.link_inertias[i]
        T += 0.5 * Vb @ Mi @ Vb
        m = Mi[0, 0]
        if m > 0:
            com = hd.lie.vee_so3(Mi[3:, :3] / m)  # M[3:, :3] = m ĉ
            p = g[i][:3, :3] @ com + g[i][:3, 3]
            V -= m * ch.gravity @ p
    return T, V


@pytest.mark.parametrize("name", sorted(CHAINS))
def test_energy_from_link_motion(name: str) -> None:
    """½ θ̇ᵀ M θ̇ is the links' kinetic energy, and the gravity forces are ∂V/∂θ of the links' potential energy."""
    ch = CHAINS[name]
    rng = np.random.default_rng(7)
    theta, dtheta = rng.uniform(-2, 2, ch.n), rng.uniform(-2, 2, ch.n)
    T, _ = _kinetic_and_potential(ch, theta, dtheta)
    np.testing.assert_allclose(0.5 * dtheta @ hd.mass_matrix(ch, theta) @ dtheta, T, rtol=FD_RTOL)
    grad = np.array(
        [_fd(lambda t: np.array(_kinetic_and_potential(ch, t, dtheta)[1]), theta, np.eye(ch.n)[i]) for i in range(ch.n)]
    )
    np.testing.assert_allclose(hd.gravity_forces(ch, theta), grad, rtol=1e-6, atol=1e-6)


def test_ur5_properties(ur5: hd.Chain) -> None:
    rng = np.random.default_rng(8)
    theta, dtheta = rng.uniform(-3, 3, (200, 6)), rng.uniform(-3, 3, (200, 6))
    S = hd.chains.mass_matrix_dot(ur5, theta, dtheta) - 2 * hd.coriolis_matrix(ur5, theta, dtheta)
    np.testing.assert_allclose(_skew_part(S), 0.0, atol=1e-12)
    assert np.all(np.linalg.eigvalsh(hd.mass_matrix(ur5, theta)) > 0)


def test_chain_input_errors() -> None:
    ch = CHAINS["planar3"]
    with pytest.raises(hd.ShapeError, match=r"theta: expected shape \(\.\.\., 3\), got \(2,\)"):
        hd.mass_matrix(ch, [0.0, 0.0])
    with pytest.raises(hd.ShapeError, match=r"dtheta: expected shape \(\.\.\., 3\), got \(4,\)"):
        hd.coriolis_matrix(ch, np.zeros(3), np.zeros(4))
    with pytest.raises(hd.InputError, match="theta: expected finite values"):
        hd.forward_kinematics(ch, [0.0, np.nan, 0.0])
    with pytest.raises(hd.InputError, match=r"chain: expected a handdyn\.Chain or ChainSet, got list"):
        hd.mass_matrix([1, 2], [0.0])  # type: ignore[arg-type]
    good = dict(twists=ch.twists, g_st0=ch.g_st0, link_frames=ch.link_frames, link_inertias=ch.link_inertias)
    with pytest.raises(hd.ShapeError, match=r"link_frames: expected shape \(3, 4, 4\), got \(2, 4, 4\)"):
        hd.Chain(**{**good, "link_frames": ch.link_frames[:2]})
    bad = ch.g_st0.copy()
    bad[:3, :3] *= 2
    with pytest.raises(hd.InputError, match="g_st0: rotation part is not orthonormal"):
        hd.Chain(**{**good, "g_st0": bad})
    with pytest.raises(hd.InputError, match=r"twists\[1\]: a joint twist must not be zero"):
        hd.Chain(**{**good, "twists": np.vstack([ch.twists[0], np.zeros(6), ch.twists[2]])})
    neg = ch.link_inertias.copy()
    neg[0] = -neg[0]
    with pytest.raises(hd.InputError, match="link_inertias: expected positive semi-definite"):
        hd.Chain(**{**good, "link_inertias": neg})
    with pytest.raises(hd.InputError, match=r"damping: expected finite values >= 0"):
        hd.Chain(**good, damping=[-1.0, 0.0, 0.0])
    with pytest.raises(hd.InputError, match="mass: expected a positive number, got -1"):
        hd.chains.generalized_inertia(-1.0, np.eye(3))
    with pytest.raises(hd.InputError, match="inertia: expected a symmetric"):
        hd.chains.generalized_inertia(1.0, [[1, 2, 0], [0, 1, 0], [0, 0, 1]])
    with pytest.raises(ValueError, match="read-only"):
        ch.twists[0, 0] = 1.0  # the model's arrays are read-only
    with pytest.raises(AttributeError):
        ch.gravity = np.zeros(3)  # type: ignore[misc]  # and the model is frozen

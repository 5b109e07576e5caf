"""The free rigid body: Newton–Euler in body coordinates against MuJoCo's free joint, skew C_o, and energy."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

import handdyn as hd


def _random_body(rng: np.random.Generator) -> hd.RigidBody:
    """A box of random size and mass, its principal axes turned at random (a physical inertia: the principal
    moments satisfy the triangle inequality, as MuJoCo checks)."""
    box = hd.RigidBody.box(rng.uniform(0.2, 2.0), rng.uniform(0.05, 0.4, 3))
    R = hd.exp_so3(rng.normal(size=3))
    return hd.RigidBody(box.mass, R @ box.inertia @ R.T)


def test_against_mujoco_free_body() -> None:
    """MuJoCo's free joint: qvel = (world linear velocity of the centre of mass, body angular velocity), qacc
    likewise; the MLS body twist is (Rᵀ v_world, ω_body) and its derivative maps to world acceleration by
    a_world = R (v̇ + ω × v). Agreement to 1e-10 (MuJoCo solves with the same double-precision inertia)."""
    rng = np.random.default_rng(0)
    for _ in range(10):
        body = _random_body(rng)
        evals, evecs = np.linalg.eigh(body.inertia)
        if np.linalg.det(evecs) < 0:
            evecs[:, 0] *= -1
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, evecs.flatten())
        xml = f"""<mujoco><option gravity="0 0 -9.81" integrator="RK4"/><worldbody><body name="b">
            <freejoint/><inertial pos="0 0 0" mass="{body.mass}" diaginertia="{evals[0]} {evals[1]} {evals[2]}"
            quat="{quat[0]} {quat[1]} {quat[2]} {quat[3]}"/></body></worldbody></mujoco>"""
        m = mujoco.MjModel.from_xml_string(xml)
        d = mujoco.MjData(m)
        g = hd.exp_se3(rng.normal(size=6))
        V = rng.normal(size=6)
        F = rng.normal(size=6)
        R = g[:3, :3]
        q = np.zeros(4)
        mujoco.mju_mat2Quat(q, R.flatten())
        d.qpos[:3], d.qpos[3:] = g[:3, 3], q
        d.qvel[:3], d.qvel[3:] = R @ V[:3], V[3:]
        d.qfrc_applied[:3], d.qfrc_applied[3:] = R @ F[:3], F[3:]  # world force, body torque
        mujoco.mj_forward(m, d)
        dV = hd.chains.body_forward_dynamics(body, g, V, F, gravity=(0, 0, -9.81))
        np.testing.assert_allclose(d.qacc[3:], dV[3:], rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(d.qacc[:3], R @ (dV[:3] + np.cross(V[3:], V[:3])), rtol=1e-10, atol=1e-10)


def test_coriolis_is_skew_and_energy_is_conserved() -> None:
    rng = np.random.default_rng(1)
    body = _random_body(rng)
    g, V = hd.exp_se3(rng.normal(size=(5, 6))), rng.normal(size=(5, 6))
    M, C, N = hd.chains.body_dynamics(body, g, V, gravity=(0, 0, 0))
    np.testing.assert_allclose(C + np.swapaxes(C, -1, -2), 0.0, atol=1e-15)
    np.testing.assert_allclose(np.einsum("...ij,...j->...i", C, V)[..., 3:],
                               np.cross(V[..., 3:], V[..., 3:] @ body.inertia), atol=1e-13)
    assert M.shape == (5, 6, 6) and np.all(N == 0)
    # Torque-free tumbling with RK4 on the body velocity and exact pose steps: energy and the spatial angular
    # momentum R I ω are conserved (to the integrator's 4th-order error, 1e-9 at this step).
    g0, V0 = g[0], V[0]
    h, steps = 1e-3, 2000

    def f(Vk: np.ndarray) -> np.ndarray:
        return hd.chains.body_forward_dynamics(body, g0, Vk, np.zeros(6), gravity=(0, 0, 0))

    gk, Vk = g0, V0
    for _ in range(steps):
        k1 = f(Vk)
        k2 = f(Vk + 0.5 * h * k1)
        k3 = f(Vk + 0.5 * h * k2)
        k4 = f(Vk + h * k3)
        Vn = Vk + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        gk = hd.chains.integrate_pose(gk, 0.5 * (Vk + Vn), h)
        Vk = Vn
    np.testing.assert_allclose(hd.chains.kinetic_energy(body, Vk), hd.chains.kinetic_energy(body, V0), rtol=1e-9)
    L0 = g0[:3, :3] @ body.inertia @ V0[3:]
    L1 = gk[:3, :3] @ body.inertia @ Vk[3:]
    np.testing.assert_allclose(L1, L0, rtol=1e-5)  # the midpoint pose update is 2nd order in the rotation
    np.testing.assert_allclose(gk[:3, :3].T @ gk[:3, :3], np.eye(3), atol=1e-13)


def test_bad_bodies() -> None:
    with pytest.raises(hd.InputError, match="mass: expected a positive number, got 0"):
        hd.RigidBody(0, np.eye(3))
    with pytest.raises(hd.InputError, match="inertia: expected a positive definite matrix"):
        hd.RigidBody(1.0, np.diag([1.0, 1.0, 0.0]))
    with pytest.raises(hd.InputError, match="size: expected positive side lengths"):
        hd.RigidBody.box(1.0, [0.1, -0.1, 0.1])
    box = hd.RigidBody.box(1.2, [0.1, 0.2, 0.3])
    np.testing.assert_allclose(np.diag(box.inertia), 0.1 * np.array([0.13, 0.10, 0.05]))

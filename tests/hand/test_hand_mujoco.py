"""Hand dynamics against MuJoCo: the TriFinger hand (three finger_edu fingers) holding a box, each contact a MuJoCo
``connect`` equality (the point contact as a constraint), at random consistent states and torques.

MuJoCo's equality constraints are soft: it solves (A + R) f = a_ref − a₀ with the regularisation
R = (1 − d)/d · Â (solimp's impedance d = 0.9999 here). Against the hard constraint f* (which is what handdyn
computes), its forces are off by at most κ = ‖(A + R)⁻¹R‖₂ relative (computed from MuJoCo's own data by
``MujocoPlant.equality_error``), and its accelerations by M⁻¹Jᵀ(f − f*). Those are the tolerances below, with 1 %
on top for MuJoCo's solver tolerance.
"""

from __future__ import annotations

import mujoco
import numpy as np

import handdyn as hd
from handdyn import hand as H

from .test_hand import TRI_THETA, trifinger_hand


def test_trifinger_connects_against_mujoco() -> None:
    rng = np.random.default_rng(7)
    for _ in range(5):
        theta = TRI_THETA + rng.uniform(-0.2, 0.2, 9)
        hand, g = trifinger_hand(theta)
        plant = hd.mujoco_plant(hand.fingers, body=hand.body, object_size=[0.06, 0.06, 0.06], g_po=g,
                                g_oc=hand.g_oc, g_tc=hand.g_tc, constraint="connect", contact=False,
                                gravity=hand.gravity)
        V = rng.normal(size=6) * np.array([0.02, 0.02, 0.02, 0.5, 0.5, 0.5])
        dtheta = H.hand_state_from_object(hand, theta, g, V)
        tau = rng.normal(size=9) * 0.05
        plant.set_state(theta, dtheta, g, V, forward=False)
        plant.set_torques(tau)
        plant.forward()
        err = plant.equality_error()
        f = H.contact_forces(hand, theta, g, V, tau).reshape(3, 3)
        f_mj = plant.equality_forces()
        assert np.linalg.norm(f_mj - f) <= 1.01 * err.kappa * np.linalg.norm(f) + 1e-9
        # accelerations: MuJoCo's = the hard-constraint ones + M⁻¹Jᵀ(f − f*)
        m, d = plant.model, plant.data
        J = d.efc_J.reshape(-1, m.nv)[: d.ne]
        dq = np.zeros(m.nv)
        mujoco.mj_solveM(m, d, dq[None], (J.T @ (err.force - err.ideal))[None])
        qacc = np.zeros(m.nv)
        dV = H.object_acceleration(hand, theta, g, V, tau)
        ddtheta = H.full_accelerations(hand, theta, dtheta, g, V, tau, dependent="lstsq")[0]
        qacc[plant.object_dof] = hd.mujoco.qacc_from_body_acceleration(d.qpos[plant.object_qpos], V, dV)
        qacc[plant.finger_dof] = ddtheta
        np.testing.assert_allclose(d.qacc, qacc + dq, rtol=0, atol=1e-6 * np.abs(qacc).max())
        # the object's body acceleration MuJoCo reports is handdyn's plus that correction, which κ bounds
        corrected = hd.mujoco.body_acceleration_from_qacc(d.qpos[plant.object_qpos], d.qvel[plant.object_dof],
                                                   (qacc + dq)[plant.object_dof])
        np.testing.assert_allclose(plant.object_acceleration(), corrected, rtol=0, atol=1e-6 * np.abs(dV).max())
        assert np.linalg.norm(err.force - err.ideal) <= 1.01 * err.kappa * np.linalg.norm(err.ideal)

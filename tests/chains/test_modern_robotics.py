"""Published numbers: the worked examples in the docstrings of Modern Robotics' ``core.py`` (Lynch and Park,
NxRLab/ModernRobotics, MassMatrix, VelQuadraticForces, GravityForces, EndEffectorForces, InverseDynamics,
ForwardDynamics), all on the same 3-link (UR5-like) robot.

Converting from Modern Robotics' conventions to MLS:

* MR twists and screw axes are (ω, v), angular first; MLS twists are (v, ω): ``xi = S[[3, 4, 5, 0, 1, 2]]``.
* MR spatial inertias G_i = diag(𝓘_i, m_i I) are in (ω, v) order at the link's centre of mass; the MLS
  generalised inertia in (v, ω) order swaps the blocks: diag(m_i I, 𝓘_i).
* MR's ``Mlist`` holds M_{i-1,i}, the centre-of-mass frame of link i relative to that of link i-1 at home; the MLS
  link frames are the products g_sl_i(0) = M_01 ··· M_{i-1,i}, and the tool frame is M_01 M_12 M_23 M_34.
* MR's ``Ftip`` is the wrench the end effector applies to the environment in the tool frame, (m, f) order;
  handdyn's ``wrench_tip`` is the same wrench in (f, m) order (the example's all-ones wrench is its own permutation).

The docstrings print eight decimals (or nine significant digits in exponent form), so the comparison allows half a
unit in the last printed place: 5e-9 absolute, 1e-8 relative.
"""

from __future__ import annotations

import numpy as np
import pytest

import handdyn as hd

THETA = np.array([0.1, 0.1, 0.1])
DTHETA = np.array([0.1, 0.2, 0.3])
GRAVITY = np.array([0.0, 0.0, -9.8])


def _mr_robot(gravity: np.ndarray = GRAVITY) -> hd.Chain:
    M01 = np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0.089159], [0, 0, 0, 1]], dtype=float)
    M12 = np.array([[0, 0, 1, 0.28], [0, 1, 0, 0.13585], [-1, 0, 0, 0], [0, 0, 0, 1]], dtype=float)
    M23 = np.array([[1, 0, 0, 0], [0, 1, 0, -0.1197], [0, 0, 1, 0.395], [0, 0, 0, 1]], dtype=float)
    M34 = np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0.14225], [0, 0, 0, 1]], dtype=float)
    G_mr = [
        np.diag([0.010267, 0.010267, 0.00666, 3.7, 3.7, 3.7]),
        np.diag([0.22689, 0.22689, 0.0151074, 8.393, 8.393, 8.393]),
        np.diag([0.0494433, 0.0494433, 0.004095, 2.275, 2.275, 2.275]),
    ]
    S_mr = np.array([[1, 0, 1, 0, 1, 0], [0, 1, 0, -0.089, 0, 0], [0, 1, 0, -0.089, 0, 0.425]], dtype=float)
    perm = [3, 4, 5, 0, 1, 2]
    twists = S_mr[:, perm]
    inertias = np.array([G[np.ix_(perm, perm)] for G in G_mr])  # diag(I, mI) -> diag(mI, I)
    frames = np.array([M01, M01 @ M12, M01 @ M12 @ M23])
    g_st0 = M01 @ M12 @ M23 @ M34
    return hd.Chain(twists, g_st0, frames, inertias, gravity=gravity)


def _close(a: np.ndarray, b: np.ndarray) -> None:
    np.testing.assert_allclose(a, b, rtol=1e-8, atol=5e-9)  # half a unit in the 8th printed decimal


def test_mass_matrix() -> None:
    expected = np.array(
        [
            [2.25433380e01, -3.07146754e-01, -7.18426391e-03],
            [-3.07146754e-01, 1.96850717e00, 4.32157368e-01],
            [-7.18426391e-03, 4.32157368e-01, 1.91630858e-01],
        ]
    )
    _close(hd.mass_matrix(_mr_robot(), THETA), expected)


def test_velocity_quadratic_forces() -> None:
    robot = _mr_robot()
    expected = np.array([0.26453118, -0.05505157, -0.00689132])
    _close(hd.coriolis_matrix(robot, THETA, DTHETA) @ DTHETA, expected)
    # The same vector from the Newton-Euler pass with no gravity and no acceleration.
    _close(hd.inverse_dynamics(robot.with_gravity([0, 0, 0]), THETA, DTHETA, np.zeros(3)), expected)


def test_gravity_forces() -> None:
    _close(hd.gravity_forces(_mr_robot(), THETA), np.array([28.40331262, -37.64094817, -5.4415892]))


def test_end_effector_forces() -> None:
    robot = _mr_robot(np.zeros(3))
    tau = hd.inverse_dynamics(robot, THETA, np.zeros(3), np.zeros(3), wrench_tip=np.ones(6))
    _close(tau, np.array([1.40954608, 1.85771497, 1.392409]))


def test_inverse_dynamics() -> None:
    tau = hd.inverse_dynamics(_mr_robot(), THETA, DTHETA, np.array([2.0, 1.5, 1.0]), wrench_tip=np.ones(6))
    _close(tau, np.array([74.69616155, -33.06766016, -3.23057314]))


def test_forward_dynamics() -> None:
    ddtheta = hd.forward_dynamics(_mr_robot(), THETA, DTHETA, np.array([0.5, 0.6, 0.7]), wrench_tip=np.ones(6))
    _close(ddtheta, np.array([-0.97392907, 25.58466784, -32.91499212]))


@pytest.mark.parametrize("fn", ["mass_matrix", "gravity_forces"])
def test_batched_equals_single(fn: str) -> None:
    robot = _mr_robot()
    thetas = np.random.default_rng(1).uniform(-2, 2, (5, 3))
    batched = getattr(hd, fn)(robot, thetas)
    for t, b in zip(thetas, batched):
        np.testing.assert_allclose(getattr(hd, fn)(robot, t), b, rtol=0, atol=1e-13)  # same arithmetic

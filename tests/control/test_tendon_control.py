"""Tendon-driven fingers under control (MLS 6.4.3 with 6.5): joint torques of a controller realised as tendon
tensions with every tendon pulling, alone and inside a hierarchical grasp controller.

References: the ideal loop with joint torques (same controller, same integrator), the closed-form solution of the
error dynamics e'' + Kv e' + Kp e = 0, an independent LP (scipy's HiGHS) for the infeasibility certificate, and
hand.py's reduced hand–object dynamics as the plant of the grasp.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
import scipy.optimize

import handdyn as hd
from tests.control.test_hierarchy import BG, _se2_exp, inv_se2, planar_hand, se2_log, simulate_planar

W = 12.0  # rad/s: computed-torque gains Kp = W^2, Kv = 2W (critically damped)
KP, KV = W * W, 2 * W
F_MIN = 1.0  # N


def reference(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A rest-to-rest joint move of 1 s from (0.4, 0.2) to (1.2, 0.9), held afterwards (inside tendon 1's
    routing domain 0 <= θ1 <= 2.06)."""
    q, dq, ddq = hd.min_jerk(t, 1.0, [0.4, 0.2], [1.2, 0.9])
    return np.asarray(q), np.asarray(dq), np.asarray(ddq)


def rk4(accel: Callable[[float, np.ndarray, np.ndarray], np.ndarray], x0: np.ndarray, T: float, h: float
        ) -> tuple[np.ndarray, np.ndarray]:
    """RK4 on (θ, θ̇) with the controller inside ``accel`` (evaluated at every stage: the continuous loop)."""
    n = x0.size // 2
    x = x0.copy()
    ts, xs = [0.0], [x.copy()]
    for i in range(round(T / h)):
        t = i * h

        def f(tt: float, y: np.ndarray) -> np.ndarray:
            return np.concatenate([y[n:], accel(tt, y[:n], y[n:])])

        k1 = f(t, x)
        k2 = f(t + h / 2, x + h / 2 * k1)
        k3 = f(t + h / 2, x + h / 2 * k2)
        k4 = f(t + h, x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        ts.append(t + h)
        xs.append(x.copy())
    return np.array(ts), np.array(xs)


def test_computed_torque_as_tensions_tracks_like_the_ideal_loop() -> None:
    """The book's tendon finger (MLS 6.4.1, one nonlinear tendon) under joint-space computed torque realised as
    tensions: every tension >= f_min at every evaluation, P f = τ, the trajectory equal to the ideal torque loop,
    and the tracking error the closed-form e(t) = (e0 + (de0 + W e0) t) exp(-W t)."""
    finger = hd.systems.planar_tendon_finger()
    chain, net = finger.chain, finger.network
    drive = hd.TendonDrive(net, F_MIN)
    tensions: list[np.ndarray] = []

    def control(t: float, th: np.ndarray, dth: np.ndarray) -> np.ndarray:
        q, dq, ddq = reference(t)
        return hd.computed_torque(chain, th, dth, q, dq, ddq, KP, KV)

    def tendon_plant(t: float, th: np.ndarray, dth: np.ndarray) -> np.ndarray:
        tau = control(t, th, dth)
        f = drive.tensions(th, tau)
        tensions.append(f)
        np.testing.assert_allclose(hd.tendon_torques(net, th, f), tau, rtol=0, atol=1e-10 * np.abs(tau).max())
        return hd.tendons.tendon_forward_dynamics(chain, net, th, dth, f)

    def ideal_plant(t: float, th: np.ndarray, dth: np.ndarray) -> np.ndarray:
        return hd.forward_dynamics(chain, th, dth, control(t, th, dth))

    e0 = np.array([0.05, -0.04])
    x0 = np.concatenate([reference(0.0)[0] + e0, np.zeros(2)])
    ts, xs = rk4(tendon_plant, x0, 1.5, 1e-3)
    _, xi = rk4(ideal_plant, x0, 1.5, 1e-3)
    F = np.array(tensions)
    assert F.min() >= F_MIN  # exactly: tendon_tensions clips to the bounds
    assert not drive.events and drive.feasible
    # P f = τ to ~1e-12 N·m (the solvers' relative 1e-11 of the tension scale): trajectories agree to 1e-9 rad
    np.testing.assert_allclose(xs, xi, rtol=0, atol=1e-9)
    ref = np.array([reference(t)[0] for t in ts])
    e = xs[:, :2] - ref
    exact = (e0[None] + W * e0[None] * ts[:, None]) * np.exp(-W * ts[:, None])
    np.testing.assert_allclose(e, exact, rtol=0, atol=1e-7)  # RK4 at h = 1 ms: global error ~1e-9
    assert np.abs(e[-1]).max() < 1e-6


def test_elastic_tendons_commanded_extensions() -> None:
    """The book's elastic finger (MLS 6.4.2): commanded extensions make the joints feel the computed torque; the
    spring tensions stay >= f_min; the loop equals the ideal one."""
    finger = hd.systems.elastic_tendon_finger()
    chain, net = finger.chain, finger.network
    drive = hd.TendonDrive(net, F_MIN, method="internal")
    lowest = [np.inf]

    def control(t: float, th: np.ndarray, dth: np.ndarray) -> np.ndarray:
        q, dq, ddq = reference(t)
        return hd.computed_torque(chain, th, dth, q, dq, ddq, KP, KV)

    def elastic_plant(t: float, th: np.ndarray, dth: np.ndarray) -> np.ndarray:
        e = drive.extensions(th, control(t, th, dth))
        lowest[0] = min(lowest[0], float(drive.elastic_tensions(th, e).min()))
        return hd.tendons.elastic_forward_dynamics(chain, net, th, dth, e)

    def ideal_plant(t: float, th: np.ndarray, dth: np.ndarray) -> np.ndarray:
        return hd.forward_dynamics(chain, th, dth, control(t, th, dth))

    x0 = np.concatenate([reference(0.0)[0] + [0.03, 0.02], np.zeros(2)])
    _, xs = rk4(elastic_plant, x0, 1.2, 1e-3)
    _, xi = rk4(ideal_plant, x0, 1.2, 1e-3)
    assert lowest[0] >= F_MIN * (1 - 1e-9)  # f = K(e + h0 - h) recomputed from e: rounding of K e (~1e-12 N)
    np.testing.assert_allclose(xs, xi, rtol=0, atol=1e-9)


def test_infeasible_raise_and_hold() -> None:
    """With actuator limits a large torque has no admissible tensions: the default drive raises with the
    certificate (checked by an independent LP); the holding drive returns the last feasible tensions and records
    the event; with nothing to hold it raises."""
    finger = hd.systems.planar_tendon_finger()
    net = finger.network
    th = np.array([0.5, 0.3])
    big = np.array([1.0, 0.0])
    raising = hd.TendonDrive(net, F_MIN, f_max=5.0)
    with pytest.raises(hd.InfeasibleError, match=r"tendon drive 'MLS 6.4 tendon finger', tick 0: tendon_tensions: "
                                                 r"no tensions with f_min <= f <= f_max") as info:
        raising.tensions(th, big)
    d = np.asarray(info.value.direction)
    P = hd.coupling_matrix(net, th)
    lp = scipy.optimize.linprog(-(P.T @ d), bounds=[(F_MIN, 5.0)] * 4, method="highs")
    assert lp.status == 0 and -lp.fun < d @ big  # no admissible tension reaches τ along d
    holding = hd.TendonDrive(net, F_MIN, f_max=5.0, on_infeasible="hold")
    with pytest.raises(hd.InfeasibleError, match="no feasible tensions yet to hold"):
        holding.tensions(th, big)
    small = np.array([0.01, -0.005])
    f_ok = holding.tensions(th, small)
    assert holding.feasible
    f_held = holding.tensions(th, big)
    np.testing.assert_array_equal(f_held, f_ok)
    assert not holding.feasible
    (ev,) = holding.events
    assert ev.tick == 2 and ev.kind == "tensions"
    np.testing.assert_array_equal(ev.tau, big)
    np.testing.assert_array_equal(ev.held, f_ok)
    assert "no tensions with f_min <= f <= f_max" in ev.message and ev.direction is not None
    holding.tensions(th, small)
    assert holding.feasible and len(holding.events) == 1
    holding.reset()
    assert holding.events == [] and holding.last_tensions is None and holding.ticks == 0


def test_saturating_loop_reports_events_and_recovers() -> None:
    """A fast move (0.2 s) asks for more than f_max = 4 N while it accelerates: the holding drive keeps every
    tension within [f_min, f_max] at every tick, reports the ticks it held the last feasible tensions, and the
    finger still reaches the goal once the demand is feasible again (a sampled loop at 1 kHz, tensions held over
    each sample; the unlimited demand peaks at 4.76 N)."""
    finger = hd.systems.planar_tendon_finger()
    chain, net = finger.chain, finger.network
    drive = hd.TendonDrive(net, F_MIN, f_max=4.0, on_infeasible="hold")
    th, dth = np.array([0.6, 0.4]), np.zeros(2)
    goal = np.array([1.0, 0.7])
    h = 1e-3
    applied = []
    for i in range(800):
        q, dq, ddq = hd.min_jerk(i * h, 0.2, [0.6, 0.4], goal)
        f = drive.tensions(th, hd.computed_torque(chain, th, dth, q, dq, ddq, 400.0, 40.0))
        applied.append(f)
        for _sub in range(4):  # the tensions held over the sample (Euler sub-steps of the plant)
            dd = hd.tendons.tendon_forward_dynamics(chain, net, th, dth, f)
            th, dth = th + h / 4 * dth, dth + h / 4 * dd
    A = np.array(applied)
    assert A.min() >= F_MIN and A.max() <= 4.0
    ticks = [ev.tick for ev in drive.events]
    assert len(ticks) > 20 and max(ticks) < 200  # only while the move accelerates
    for ev in drive.events:
        assert ev.held.max() <= 4.0 and ev.direction is not None
    assert drive.feasible
    np.testing.assert_allclose(th, goal, atol=1e-4)


def test_drive_input_checks_and_batches() -> None:
    net = hd.systems.planar_tendon_finger().network
    with pytest.raises(hd.InputError, match="method: expected one of"):
        hd.TendonDrive(net, 1.0, method="fastest")
    with pytest.raises(hd.InputError, match="on_infeasible: expected one of"):
        hd.TendonDrive(net, 1.0, on_infeasible="ignore")
    with pytest.raises(hd.InputError, match="f_min: expected finite minimum tensions >= 0"):
        hd.TendonDrive(net, -1.0)
    with pytest.raises(hd.InputError, match=r"network: expected a handdyn\.TendonNetwork"):
        hd.TendonDrive("net")
    with pytest.raises(hd.InputError, match="outside the domain of tendon network"):
        hd.TendonDrive(net, 1.0).tensions([-0.2, 0.0], [0.0, 0.0])
    th = np.array([[0.5, 0.3], [1.0, -0.2], [0.2, 0.8]])
    tau = np.array([[0.01, 0.02], [-0.03, 0.0], [0.0, 0.01]])
    drive = hd.TendonDrive(net, 1.0)
    F = drive.tensions(th, tau)
    assert F.shape == (3, 4)
    for i in range(3):
        np.testing.assert_allclose(F[i], hd.TendonDrive(net, 1.0).tensions(th[i], tau[i]), atol=1e-12)
    with pytest.raises(hd.InputError, match="on_infeasible='hold' works one tick at a time"):
        hd.TendonDrive(net, 1.0, on_infeasible="hold").tensions(th, tau)
    # not force-closure for the 'internal' form: a modelling error, raised even when holding
    two = hd.TendonNetwork.from_pulleys([[0.01, 0.0], [0.0, 0.01]], [0.1, 0.1])
    with pytest.raises(hd.NotForceClosureError):
        hd.TendonDrive(two, 1.0, method="internal", on_infeasible="hold").tensions(None, [0.0, 0.0])


# ----------------------------------------------------------------------------------------------- in a tree
def tendon_grasp(f_min: float = F_MIN) -> tuple[hd.control.hierarchy.Attached, hd.TendonRobot]:
    """The planar two-finger grasp with the left finger driven by the book's tendon network."""
    hand = planar_hand()
    net = hd.systems.planar_tendon_finger().network
    left = hd.TendonRobot(hd.TendonFinger(BG.fingers[0], net, name="left"), f_min=f_min)
    right = hd.ChainRobot(BG.fingers[1], name="right")
    return hd.hand_robot(hand, [left, right]), left


def test_tendon_finger_node_forces_down() -> None:
    """A tendon finger as a node: the force that comes down to it (its share of J_h^T G^+ F) is realised as
    tensions >= f_min with P f equal to it; the other finger gets plain torques."""
    robot, _ = tendon_grasp()
    hand = planar_hand()
    th = np.concatenate(BG.theta)
    s = robot.state_down([th[:2], th[2:], BG.g_po], np.zeros(3))
    rng = np.random.default_rng(30)
    for _ in range(10):
        F = rng.normal(size=3) * np.array([1.0, 1.0, 0.02])
        fN = hd.internal_force_basis(hand.G)[:, 0] * rng.uniform(1, 5)
        out = robot.forces_down(s, F, internal={robot: fN})
        want = hd.hand_jacobian(hand, th, BG.g_po).T @ (np.linalg.pinv(hand.G) @ F + fN)
        leaf = out.node("left")
        assert leaf.input is not None and leaf.input.shape == (4,) and leaf.input.min() >= F_MIN
        np.testing.assert_allclose(leaf.F, want[:2], atol=1e-12)
        np.testing.assert_allclose(leaf.realised, want[:2], atol=1e-10 * np.abs(want).max())
        np.testing.assert_allclose(out.torques, want, atol=1e-10 * np.abs(want).max())
        np.testing.assert_allclose(out.inputs[1], want[2:], atol=1e-12)


def planar_reference(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The box lifted 1 cm and turned 0.1 rad along a screw motion with a minimum-jerk time scaling (0.8 s)."""
    xi = np.array([0.0, 0.01, 0.1])
    s, ds, dds = hd.lie.min_jerk_scaling(t, 0.8)
    return BG.g_po @ _se2_exp(float(s) * xi), float(ds) * xi, float(dds) * xi


def test_hierarchical_grasp_with_a_tendon_finger() -> None:
    """A computed-torque law at the object node of a two-finger grasp whose left finger is tendon-driven: at every
    evaluation of the closed loop the realised torques (P f for the tendon finger) equal those of the same law on
    two torque-driven fingers (1e-10) and every tension is >= f_min; the box follows the trajectory from an initial
    offset, the error decaying to below 1e-3 of the offset."""
    robot, left = tendon_grasp()
    ideal = hd.hand_robot(planar_hand())
    law = hd.ComputedTorqueLaw(planar_reference, Kp=400.0, Kv=40.0)
    ctrl = hd.HierarchicalController(robot, {robot: law})
    ctrl_ideal = hd.HierarchicalController(ideal, {ideal: law})
    lowest, worst = [np.inf], [0.0]

    def tendon(t: float, th: np.ndarray, dth: np.ndarray, g: np.ndarray) -> np.ndarray:
        out = ctrl([(th[:2], dth[:2]), (th[2:], dth[2:]), g], t)
        ref = ctrl_ideal([(th, dth), g], t).torques
        lowest[0] = min(lowest[0], float(out.node("left").input.min()))
        worst[0] = max(worst[0], float(np.abs(out.torques - ref).max() / np.abs(ref).max()))
        return out.torques

    g0 = BG.g_po @ _se2_exp(np.array([0.001, -0.001, 0.01]))
    ts, gs, _ = simulate_planar(tendon, g0, 1.0, h=4e-3)
    assert lowest[0] >= F_MIN and not left.drive.events
    assert worst[0] < 1e-10  # P f = τ to the tension solvers' relative 1e-11
    errs = [np.abs(se2_log(inv_se2(planar_reference(t)[0]) @ g)).max() for t, g in zip(ts, gs)]
    assert errs[0] > 0.009 and max(errs[-25:]) < 1e-3 * errs[0]  # the last 0.1 s

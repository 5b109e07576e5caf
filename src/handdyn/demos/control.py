"""Grasp control (MLS 6.5): the TriFinger hand moves a ball along a screw trajectory with internal-force regulation
(method 1: the contact forces chosen every tick inside friction cones shrunk by a margin), on the handdyn model
stepped at 1 kHz like a real control loop; then the same motion with the squeeze turned off."""

from __future__ import annotations

import time
from typing import TextIO

import numpy as np

TITLE = "Control: object tracking with internal-force regulation (TriFinger hand, 1 kHz loop)"


def _run(hand, theta0, g0, g1, squeeze: float, margin: float, T: float = 1.0, t_end: float = 1.5):  # type: ignore[no-untyped-def]
    import handdyn as hd

    ctrl = hd.GraspController(hand, Kp=400.0, Kv=40.0, margin=margin, squeeze=squeeze)
    dt = 1e-3
    th, g, V = theta0.copy(), g0.copy(), np.zeros(6)
    dth = hd.hand_state_from_object(hand, th, g, V)
    pos_err, ang_err, margins, ticks = [], [], [], []
    for k in range(round(t_end / dt)):
        t = k * dt
        g_d, V_d, dV_d = hd.se3_decoupled_trajectory(min(t, T), T, g0, g1)
        t0 = time.perf_counter()
        tau = ctrl.torques(th, dth, g, V, g_d, V_d, dV_d, check=False)
        ticks.append(time.perf_counter() - t0)
        th, dth, g, V, f = hd.step_grasp(hand, th, dth, g, V, tau, dt)
        pos_err.append(np.linalg.norm(g[:3, 3] - g_d[:3, 3]))
        ang_err.append(np.linalg.norm(hd.log_so3(g_d[:3, :3].T @ g[:3, :3])))
        # margin of the actual contact forces relative to the cone: 1 - |f_t| / (mu f_n)
        m = [1.0 - np.linalg.norm(fi[:2]) / (c.mu * fi[2]) if fi[2] > 0 else -np.inf
             for c, fi in zip(hand.contacts, f.reshape(-1, 3))]
        margins.append(min(m))
    return np.array(pos_err), np.array(ang_err), np.array(margins), np.array(ticks), ctrl


def run(out: TextIO) -> bool:
    import handdyn as hd

    hand, g0 = hd.systems.trifinger_grasp(mu=0.8)
    theta = hd.systems.TRIFINGER_THETA
    g1 = hd.make_se3(g0[:3, :3] @ hd.exp_so3([0.0, 0.0, np.radians(15)]), g0[:3, 3] + [0.01, 0.005, 0.01])
    print(f"{hand}; the ball goes 1 cm up, 1.1 cm sideways and turns 15 deg in 1 s (minimum jerk), then holds.",
          file=out)
    pe, ae, mg, ticks, ctrl = _run(hand, theta, g0, g1, squeeze=0.5, margin=0.2)
    rms_p, rms_a = np.sqrt(np.mean(pe**2)), np.degrees(np.sqrt(np.mean(ae**2)))
    print(f"  with regulation (margin 0.2, squeeze 0.5 N): RMS position error {rms_p * 1e3:.4f} mm, RMS orientation "
          f"error {rms_a:.4f} deg, final {pe[-1] * 1e3:.2e} mm", file=out)
    print(f"  smallest friction-cone margin of the contact forces over the run: {mg.min():.3f} "
          f"(1 - |f_t|/(mu f_n); the controller keeps >= 0.2 for its predicted forces)", file=out)
    print(f"  control tick (hand dynamics, object-space law, warm-started cone program): median "
          f"{np.median(ticks) * 1e6:.0f} us; cone programs solved cold: {ctrl._qp.cold_solves} of "
          f"{ctrl._qp.solves}", file=out)
    _pe0, _ae0, mg0, _, _ = _run(hand, theta, g0, g1, squeeze=0.0, margin=0.0)
    print(f"  without regulation (margin 0, no squeeze: the minimum-norm contact forces): smallest margin "
          f"{mg0.min():.3f} — the forces ride the cone boundary, any model error makes the ball slip", file=out)
    return bool(rms_p < 5e-4 and rms_a < 0.5 and mg.min() > 0.19 and mg0.min() < 0.01)

"""Closed-loop simulations of the book's tendon-driven fingers (MLS 6.4.3): computed torque mapped to tendon
tensions (inelastic tendons) or to commanded extensions (elastic tendons), integrated with scipy's solve_ivp.

The checks: the joint trajectory is tracked (the closed loop is e'' + Kv e' + Kp e = 0, so an initial error decays
as (1 + w t) exp(-w t) with w = 20 rad/s), every tension is at least f_min at every evaluation of the dynamics, and
the tendons produce exactly the computed torque.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

import handdyn as hd

KP, KV = 400.0, 40.0  # critically damped, w = 20 rad/s
F_MIN = 1.0


def desired(t):
    """A smooth posture trajectory inside the off-axis tendon's domain (theta_1 in [0.3, 0.9])."""
    w1, w2 = 2 * np.pi * 0.8, 2 * np.pi * 0.6
    th = np.array([0.6 + 0.3 * np.sin(w1 * t), 0.3 + 0.4 * np.sin(w2 * t + 0.5)])
    dth = np.array([0.3 * w1 * np.cos(w1 * t), 0.4 * w2 * np.cos(w2 * t + 0.5)])
    ddth = np.array([-0.3 * w1**2 * np.sin(w1 * t), -0.4 * w2**2 * np.sin(w2 * t + 0.5)])
    return th, dth, ddth


def computed_torque(chain, t, th, dth):
    th_d, dth_d, ddth_d = desired(t)
    M, C, N = hd.dynamics_terms(chain, th, dth)
    e, de = th - th_d, dth - dth_d
    return M @ (ddth_d - KV * de - KP * e) + C @ dth + N


def _run(rhs, y0, T=1.5):
    sol = solve_ivp(rhs, (0.0, T), y0, rtol=1e-8, atol=1e-10, dense_output=True)
    assert sol.success
    ts = np.linspace(0.0, T, 151)
    err = np.array([sol.sol(t)[:2] - desired(t)[0] for t in ts])
    return ts, err


def test_inelastic_tendon_finger_tracks_under_computed_torque():
    fing = hd.systems.planar_tendon_finger(damping=(1e-4, 1e-4))
    chain, net = fing.chain, fing.network
    seen = []

    def rhs(t, y):
        th, dth = y[:2], y[2:]
        tau = computed_torque(chain, t, th, dth)
        f = hd.tendon_tensions(net, th, tau, f_min=F_MIN)
        seen.append((f, tau, th.copy()))
        return np.concatenate([dth, hd.tendons.tendon_forward_dynamics(chain, net, th, dth, f)])

    th0 = desired(0.0)[0] + np.array([0.05, -0.05])
    ts, err = _run(rhs, np.concatenate([th0, desired(0.0)[1]]))
    fs = np.array([s[0] for s in seen])
    assert fs.min() >= F_MIN  # every tension at every evaluation
    for f, tau, th in seen[::25]:
        np.testing.assert_allclose(hd.tendon_torques(net, th, f), tau, rtol=0, atol=1e-12)
    e0 = np.abs(err[0]).max()
    decay = e0 * (1 + 20 * ts) * np.exp(-20 * ts)  # the ideal closed loop's envelope
    # integration tolerance 1e-8: the error follows the linear closed loop to ~1e-6 rad
    assert np.all(np.abs(err).max(axis=1) <= decay + 1e-6)
    assert np.abs(err[ts >= 0.8]).max() < 1e-6
    assert fs.max() > 3 * F_MIN  # the tendons really work (not all at the minimum)


def test_elastic_tendon_finger_tracks_with_taut_tendons():
    fing = hd.systems.elastic_tendon_finger(damping=(1e-4, 1e-4))
    chain, net = fing.chain, fing.network
    tensions = []

    def rhs(t, y):
        th, dth = y[:2], y[2:]
        tau = computed_torque(chain, t, th, dth)
        e = hd.tendons.elastic_extensions(net, th, tau, f_min=F_MIN)
        tensions.append(hd.tendons.elastic_tensions(net, th, e))
        return np.concatenate([dth, hd.tendons.elastic_forward_dynamics(chain, net, th, dth, e)])

    th0 = desired(0.0)[0] + np.array([-0.04, 0.06])
    ts, err = _run(rhs, np.concatenate([th0, desired(0.0)[1]]))
    fs = np.array(tensions)
    # every tendon stays taut: f >= f_min up to the rounding of K (e + h(0) - h) (5e3 N/m x 1e-16 m)
    assert fs.min() >= F_MIN - 1e-10
    assert np.abs(err[ts >= 0.8]).max() < 1e-6

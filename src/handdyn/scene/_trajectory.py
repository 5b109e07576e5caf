"""The desired motion of a scene: rest-to-rest minimum-jerk segments between waypoints (object poses on SE(3) or
SE(2), or joint angles), held before the first and after the last."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from .._validation import FloatArray
from ..lie import exp_so3, min_jerk, se3_decoupled_trajectory, se3_trajectory

__all__ = ["joint_trajectory", "object_trajectory"]

Trajectory = Callable[[FloatArray], tuple[FloatArray, FloatArray, FloatArray]]


def _segments(times: list[float], t: FloatArray) -> tuple[np.ndarray, FloatArray, FloatArray]:
    """For each t: the segment index, the time into it (clipped to [0, T_j]) and its duration T_j."""
    edges = np.array([0.0, *times])
    j = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, len(times) - 1)
    T = np.diff(edges)[j]
    return j, np.clip(t - edges[j], 0.0, T), T


def object_trajectory(spec: Any, g0: FloatArray, planar: bool) -> Trajectory:
    """``t`` (M,) ↦ (g_d (M, 4, 4), V^b_d (M, 6), V̇^b_d (M, 6)) (planar: (M, 3, 3), (M, 3), (M, 3)).

    Waypoint j's pose is :math:`(\\exp(\\hat r_j)R_0,\\ p_0 + \\Delta p_j)` from the start pose g0 (4, 4).
    """
    poses = [g0]
    for w in spec.waypoints:
        g = g0.copy()
        r = np.array(w.rotate, dtype=float)
        dp = np.array(w.translate, dtype=float)
        if planar:
            r, dp = np.array([0.0, 0.0, r[2]]), np.array([dp[0], dp[1], 0.0])
        g[:3, :3] = exp_so3(r) @ g0[:3, :3]
        g[:3, 3] = g0[:3, 3] + dp
        poses.append(g)
    times = [w.t for w in spec.waypoints]
    fn = se3_trajectory if spec.path == "screw" else se3_decoupled_trajectory

    def trajectory(t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        gd = np.tile(g0, (t.size, 1, 1))
        V, dV = np.zeros((t.size, 6)), np.zeros((t.size, 6))
        if times:
            j, s, T = _segments(times, t)
            for seg in np.unique(j):
                m = j == seg
                gd[m], V[m], dV[m] = fn(s[m], float(T[m][0]), poses[seg], poses[seg + 1])
        if not planar:
            return gd, V, dV
        g2 = np.tile(np.eye(3), (t.size, 1, 1))
        g2[:, :2, :2], g2[:, :2, 2] = gd[:, :2, :2], gd[:, :2, 3]
        rows = [0, 1, 5]
        return g2, V[:, rows], dV[:, rows]

    return trajectory


def joint_trajectory(spec: Any, theta0: FloatArray) -> Trajectory:
    """``t`` (M,) ↦ (θ_d, θ̇_d, θ̈_d), each (M, N), through the waypoints' ``theta`` (min-jerk segments)."""
    targets = [theta0] + [np.array(w.theta if w.theta is not None else theta0, dtype=float)
                          for w in spec.waypoints]
    times = [w.t for w in spec.waypoints]

    def trajectory(t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        q = np.tile(theta0, (t.size, 1))
        dq, ddq = np.zeros_like(q), np.zeros_like(q)
        if times:
            j, s, T = _segments(times, t)
            for i in range(t.size):
                q[i], dq[i], ddq[i] = min_jerk(float(s[i]), float(T[i]), targets[j[i]], targets[j[i] + 1])
        return q, dq, ddq

    return trajectory

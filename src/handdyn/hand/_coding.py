"""Pose coding for the grasp simulators: (θ, θ̇, g, V) packed into one flat state vector (spatial: position and a
unit quaternion; planar: x, y, φ) and back, and the pose's rate from the body twist."""

from __future__ import annotations

import numpy as np

from .._validation import FloatArray
from ._system import HandObjectSystem

__all__: list[str] = []


# ---------------------------------------------------------------------------------------------- pose coding
def _quat_from_R(R: FloatArray) -> FloatArray:
    w = np.sqrt(max(0.0, 1.0 + R[0, 0] + R[1, 1] + R[2, 2])) / 2
    x = np.sqrt(max(0.0, 1.0 + R[0, 0] - R[1, 1] - R[2, 2])) / 2
    y = np.sqrt(max(0.0, 1.0 - R[0, 0] + R[1, 1] - R[2, 2])) / 2
    z = np.sqrt(max(0.0, 1.0 - R[0, 0] - R[1, 1] + R[2, 2])) / 2
    x = np.copysign(x, R[2, 1] - R[1, 2])
    y = np.copysign(y, R[0, 2] - R[2, 0])
    z = np.copysign(z, R[1, 0] - R[0, 1])
    q = np.array([w, x, y, z])
    return q / np.linalg.norm(q)


def _R_from_quat(q: FloatArray) -> FloatArray:
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


class _Coder:
    """Packs (θ, θ̇, g, V) into a flat state vector and back (spatial: position + quaternion; planar: x, y, φ)."""

    def __init__(self, hand: HandObjectSystem, full: bool) -> None:
        self.n, self.d, self.planar, self.full = hand.n, hand.dim, hand.planar, full
        self.np_ = 3 if self.planar else 7

    def pack(self, theta: FloatArray, dtheta: FloatArray | None, g: FloatArray, V: FloatArray) -> FloatArray:
        if self.planar:
            pose = np.array([g[0, 2], g[1, 2], np.arctan2(g[1, 0], g[0, 0])])
        else:
            pose = np.concatenate([g[:3, 3], _quat_from_R(g[:3, :3])])
        parts = [theta] + ([dtheta] if self.full else []) + [pose, V]
        return np.concatenate([np.asarray(p, dtype=float) for p in parts])

    def unpack(self, y: FloatArray) -> tuple[FloatArray, FloatArray | None, FloatArray, FloatArray]:
        n = self.n
        theta = y[:n]
        off = n
        dtheta = None
        if self.full:
            dtheta = y[n:2 * n]
            off = 2 * n
        pose = y[off:off + self.np_]
        V = y[off + self.np_:]
        if self.planar:
            c, s = np.cos(pose[2]), np.sin(pose[2])
            g = np.array([[c, -s, pose[0]], [s, c, pose[1]], [0.0, 0.0, 1.0]])
        else:
            g = np.eye(4)
            g[:3, :3] = _R_from_quat(pose[3:])
            g[:3, 3] = pose[:3]
        return theta, dtheta, g, V

    def pose_rate(self, y: FloatArray, g: FloatArray, V: FloatArray) -> FloatArray:
        if self.planar:
            R = g[:2, :2]
            return np.concatenate([R @ V[:2], [V[2]]])
        off = self.n * (2 if self.full else 1)
        q = y[off + 3:off + 7]
        q = q / np.linalg.norm(q)
        w, x, yy, z = q
        ox, oy, oz = V[3:]
        dq = 0.5 * np.array([-x * ox - yy * oy - z * oz, w * ox + yy * oz - z * oy, w * oy + z * ox - x * oz,
                             w * oz + x * oy - yy * ox])
        # keep |q| = 1 to first order: pull the norm back to 1
        dq -= 10.0 * (q @ q - 1.0) * q
        return np.concatenate([g[:3, :3] @ V[:3], dq])

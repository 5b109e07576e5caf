r"""The points of a hand that touch or must avoid the object, their positions in the object frame and their
Jacobians with respect to the synthesis variables: the object's body twist ξ (its pose is updated
:math:`g_{po} \leftarrow g_{po}\,e^{\hat\xi}`) and the joint angles θ.

A point *y* of finger *i* moved by its joints :math:`1..j` has palm-frame velocity
:math:`\dot y = \sum_{l \le j} (v_l + \omega_l \times y)\,\dot\theta_l` with :math:`(v_l, \omega_l)` the columns of
the spatial Jacobian :math:`J^s_{pf_i}(\theta)` (MLS (3.54)); in the object frame :math:`y_o = g_{op} y`, so
:math:`\partial y_o/\partial\theta = R_{op}\,\partial y/\partial\theta` and, for the object's twist,
:math:`\partial y_o/\partial\xi = [-I,\ \hat y_o]` (a body twist of the object moves a fixed palm point by
:math:`-(v + \omega \times y_o)` in the object frame).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import FloatArray
from ..chains import forward_kinematics, link_poses, spatial_jacobian
from ..lie import inv_se3
from ._hands import SynthesisHand

__all__ = ["HandPoints", "PointLayout", "cross", "distance_jacobian", "hand_points", "point_layout", "tip_jacobian"]


@dataclass(frozen=True)
class PointLayout:
    """Which points of the hand are evaluated: k tips, then one point per link (its frame origin, at the joint)
    plus the middle of every link, then the palm points.

    Attributes
    ----------
    finger : ndarray (M,) int
        The finger of each point (−1 for the palm).
    moved : ndarray (M, N) bool
        Which joints move each point.
    radius : ndarray (M,)
        The clearance each point keeps from the surface (tip radius; for links and palm the hand's values).
    k : int
        The first k points are the fingertip-sphere centres.
    link_ends : ndarray (L, 2) int
        Link points built as the middle of two link indices (−1 = tip of that finger).
    """

    finger: np.ndarray
    moved: np.ndarray
    radius: FloatArray
    k: int
    link_index: np.ndarray
    link_next: np.ndarray


def point_layout(hand: SynthesisHand, link_radius: float | None = None) -> PointLayout:
    """The points of ``hand``: tips, links (joint origins and link middles), palm."""
    fs = hand.fingers
    N, k = fs.n, fs.k
    r_link = float(np.min(hand.tip_radius)) * 0.8 if link_radius is None else float(link_radius)
    finger, moved, radius, link_index, link_next = [], [], [], [], []
    for i, sl in enumerate(fs.slices()):
        m = np.zeros(N, dtype=bool)
        m[sl] = True
        finger.append(i)
        moved.append(m)
        radius.append(hand.tip_radius[i])
    for i, sl in enumerate(fs.slices()):
        idx = list(range(sl.start, sl.stop))
        for a, j in enumerate(idx[1:], start=1):  # joint origins beyond the first (the first never moves)
            for mid in (False, True):
                m = np.zeros(N, dtype=bool)
                m[sl.start: j + (1 if mid else 0)] = True
                finger.append(i)
                moved.append(m)
                radius.append(r_link)
                link_index.append(j)
                link_next.append(-1 if not mid else (idx[a + 1] if a + 1 < len(idx) else -(i + 2)))
    for _ in range(hand.palm_points.shape[0]):
        finger.append(-1)
        moved.append(np.zeros(N, dtype=bool))
        radius.append(hand.palm_radius)
    return PointLayout(np.array(finger), np.array(moved), np.array(radius, dtype=float), k,
                       np.array(link_index, dtype=int), np.array(link_next, dtype=int))


def cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """a × b over the last axis (numpy's ``cross`` is slow for many small vectors)."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


@dataclass(frozen=True)
class HandPoints:
    """The layout's points at (g_po, θ): in the object frame ``y_o`` (B, M, 3) and the palm frame ``y``; the
    palm-frame tool poses ``g_pt`` (B, k, 4, 4), ``R_op`` (B, 3, 3) and the block-diagonal spatial Jacobian ``Js``
    (B, 6k, N) of the fingers (empty when not asked for)."""

    y_o: FloatArray
    y: FloatArray
    g_pt: FloatArray
    R_op: FloatArray
    Js: FloatArray


def hand_points(hand: SynthesisHand, layout: PointLayout, g_po: FloatArray, theta: FloatArray,
                with_jacobian: bool = True) -> HandPoints:
    """Evaluate the layout's points at (g_po, θ), batched over the leading axis B."""
    fs = hand.fingers
    B = theta.shape[0]
    g_pt = forward_kinematics(fs, theta)  # (B, k, 4, 4)
    tips = g_pt[:, :, :3, 3]
    pts = [tips]
    if layout.link_index.size:
        gl = link_poses(fs, theta)[:, :, :3, 3]  # (B, N, 3)
        start = gl[:, layout.link_index]
        nxt = np.where(layout.link_next[None, :, None] >= 0, gl[:, np.maximum(layout.link_next, 0)],
                       tips[:, np.maximum(-layout.link_next - 2, 0)])
        pts.append(np.where((layout.link_next == -1)[None, :, None], start, 0.5 * (start + nxt)))
    P = hand.palm_points.shape[0]
    if P:
        pts.append(np.broadcast_to(hand.palm_points, (B, P, 3)))
    y = np.concatenate(pts, axis=1)  # (B, M, 3) palm frame
    g_op = inv_se3(g_po)
    R_op = g_op[:, :3, :3]
    y_o = y @ np.swapaxes(R_op, 1, 2) + g_op[:, None, :3, 3]
    Js = spatial_jacobian(fs, theta) if with_jacobian else np.zeros((0,))
    return HandPoints(y_o, y, g_pt, R_op, Js)


def distance_jacobian(layout: PointLayout, hp: HandPoints, n_o: FloatArray) -> FloatArray:
    r"""The gradient (B, M, 6 + N) of :math:`n^T y_o` for every point with respect to (ξ, θ), for the unit outward
    normals ``n_o`` (B, M, 3) (the gradient of the signed distance): :math:`n^T\partial y_o/\partial\xi =
    [-n_o^T,\ (n_o \times y_o)^T]` and :math:`n^T\partial y/\partial\theta_l = n_p^T v_l + (y \times n_p)^T \omega_l`
    with :math:`n_p = R_{po} n_o`."""
    B, M, _ = n_o.shape
    k = layout.k
    N = hp.Js.shape[-1]
    n_p = n_o @ hp.R_op  # R_po n_o, row-wise
    u = np.concatenate([n_p, cross(hp.y, n_p)], axis=2)  # (B, M, 6)
    out = np.zeros((B, M, 6 + N))
    f = layout.finger
    for i in range(k):  # finger i's rows times its own block of the Jacobian (the palm's rows stay zero)
        rows = np.flatnonzero(f == i)
        cols = np.flatnonzero(layout.moved[rows].any(axis=0))
        out[:, rows[:, None], 6 + cols] = (u[:, rows] @ hp.Js[:, 6 * i: 6 * i + 6, cols]) * layout.moved[rows][:, cols]
    out[..., :3] = -n_o
    out[..., 3:6] = cross(n_o, hp.y_o)
    return out


def tip_jacobian(layout: PointLayout, hp: HandPoints) -> FloatArray:
    """∂y_o/∂(ξ, θ) (B, k, 3, 6 + N) of the k fingertip centres."""
    B = hp.y.shape[0]
    k = layout.k
    N = hp.Js.shape[-1]
    Js = hp.Js.reshape(B, k, 6, N)
    y = hp.y[:, :k]
    dy = Js[:, :, :3, :] + cross(np.swapaxes(Js[:, :, 3:, :], 2, 3), y[:, :, None, :]).swapaxes(2, 3)
    J = np.zeros((B, k, 3, 6 + N))
    J[..., 6:] = (hp.R_op[:, None] @ dy) * layout.moved[:k, None, :]
    J[..., :3] = -np.eye(3)
    yo = hp.y_o[:, :k]
    J[..., 0, 4], J[..., 0, 5] = -yo[..., 2], yo[..., 1]
    J[..., 1, 3], J[..., 1, 5] = yo[..., 2], -yo[..., 0]
    J[..., 2, 3], J[..., 2, 4] = -yo[..., 1], yo[..., 0]
    return J


def __dir__() -> list[str]:
    return list(__all__)

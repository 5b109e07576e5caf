r"""Open-chain kinematics in POE form (MLS chapter 3): joint exponentials, forward kinematics, link poses and the
spatial / body Jacobians and their time derivatives, for every chain of a :class:`~.packs.ChainPack` at once.

The ``*_batch`` drivers loop over states (rows of ``thetas``) and chains and write into preallocated arrays; they
return a status: 0 ok, 1 a non-finite joint value. They take the few :class:`~.packs.ChainPack` fields they need
as separate arrays (``data`` = its rows), not the pack: a single state takes a few µs, and the dispatcher's typing
of each array of a tuple argument would add a tenth of a µs each.
"""

from __future__ import annotations

import math

import numpy as np

from .linalg import row_finite
from .options import INLINE, OPTS, nb
from .se3 import adjoint_apply, adjoint_inv_apply, bracket, exp_twist, matmul4


@nb.njit(**INLINE)
def exp_joint(data, i, t, out):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """out = e^{ξ̂_i t} for row i: MLS (2.36) with sin and cos only for a unit-axis revolute joint
    (R = I + sin t ŵ + (1 − cos t) ŵ², p = (I − R)(ω × v)), a translation for a unit prismatic one, else
    :func:`exp_twist`."""
    kind = data[i, 19]
    if kind == 1.0:
        w0, w1, w2 = data[i, 3], data[i, 4], data[i, 5]
        v0, v1, v2 = data[i, 0], data[i, 1], data[i, 2]
        s = math.sin(t)
        c1 = 1.0 - math.cos(t)
        out[0, 0] = 1.0 + c1 * (w0 * w0 - 1.0)
        out[0, 1] = -s * w2 + c1 * w0 * w1
        out[0, 2] = s * w1 + c1 * w0 * w2
        out[1, 0] = s * w2 + c1 * w1 * w0
        out[1, 1] = 1.0 + c1 * (w1 * w1 - 1.0)
        out[1, 2] = -s * w0 + c1 * w1 * w2
        out[2, 0] = -s * w1 + c1 * w2 * w0
        out[2, 1] = s * w0 + c1 * w2 * w1
        out[2, 2] = 1.0 + c1 * (w2 * w2 - 1.0)
        q0 = w1 * v2 - w2 * v1
        q1 = w2 * v0 - w0 * v2
        q2 = w0 * v1 - w1 * v0
        out[0, 3] = q0 - (out[0, 0] * q0 + out[0, 1] * q1 + out[0, 2] * q2)
        out[1, 3] = q1 - (out[1, 0] * q0 + out[1, 1] * q1 + out[1, 2] * q2)
        out[2, 3] = q2 - (out[2, 0] * q0 + out[2, 1] * q1 + out[2, 2] * q2)
        out[3, 0] = 0.0
        out[3, 1] = 0.0
        out[3, 2] = 0.0
        out[3, 3] = 1.0
    elif kind == 2.0:
        for a in range(4):
            for b in range(4):
                out[a, b] = 1.0 if a == b else 0.0
        out[0, 3] = data[i, 0] * t
        out[1, 3] = data[i, 1] * t
        out[2, 3] = data[i, 2] * t
    else:
        exp_twist(data[i, 0:6], t, out)


@nb.njit(**INLINE)
def kin(data: np.ndarray, r0: int, r1: int, theta: np.ndarray, prefix: np.ndarray, xi: np.ndarray,
        E: np.ndarray) -> None:  # pragma: no cover - compiled
    """For rows r0:r1 (one chain) and its joint values theta[r0:r1]: prefix[i] = e^{ξ1θ1}···e^{ξiθi};
    xi[i] = Ad_{prefix[i-1]} ξ_i, the spatial joint twists (columns of J^s)."""
    exp_joint(data, r0, theta[r0], prefix[r0])
    for k in range(6):
        xi[r0, k] = data[r0, k]
    for i in range(r0 + 1, r1):
        adjoint_apply(prefix[i - 1], data[i, 0:6], xi[i])
        exp_joint(data, i, theta[i], E)
        matmul4(prefix[i - 1], E, prefix[i])


@nb.njit(**INLINE)
def kin_scratch(N):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """Scratch for :func:`kin` over N rows: prefix (N, 4, 4), xi (N, 6), E (4, 4)."""
    return np.empty((N, 4, 4)), np.empty((N, 6)), np.empty((4, 4))


@nb.njit(**OPTS)
def fk_batch(data, offsets, g_st0, thetas, out):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """out[b, c] = g_st(θ) of chain c, for the states thetas (B, N); data, offsets, g_st0: the rows, offsets and
    g_st0 of a :class:`ChainPack`."""
    prefix, xi, E = kin_scratch(data.shape[0])
    for b in range(thetas.shape[0]):
        if not row_finite(thetas, b):
            return 1
        for c in range(offsets.shape[0] - 1):
            r0, r1 = offsets[c], offsets[c + 1]
            kin(data, r0, r1, thetas[b], prefix, xi, E)
            matmul4(prefix[r1 - 1], g_st0[c], out[b, c])
    return 0


@nb.njit(**OPTS)
def link_poses_batch(data, offsets, frames, thetas, out):  # type: ignore[no-untyped-def]  # pragma: no cover
    """out[b, i] = g_sl_i(θ), rows of all chains (frames: a :class:`ChainPack`'s link_frames)."""
    N = data.shape[0]
    prefix, xi, E = kin_scratch(N)
    for b in range(thetas.shape[0]):
        if not row_finite(thetas, b):
            return 1
        for c in range(offsets.shape[0] - 1):
            kin(data, offsets[c], offsets[c + 1], thetas[b], prefix, xi, E)
        for i in range(N):
            matmul4(prefix[i], frames[i], out[b, i])
    return 0


@nb.njit(**OPTS)
def jacobian_batch(data, offsets, g_st0, thetas, body, out):  # type: ignore[no-untyped-def]  # pragma: no cover
    """out[b, c] = J^s (body False) or J^b (body True) of chain c, (6, N) with zeros outside its columns."""
    prefix, xi, E = kin_scratch(data.shape[0])
    g = np.empty((4, 4))
    col = np.empty(6)
    for b in range(thetas.shape[0]):
        if not row_finite(thetas, b):
            return 1
        for c in range(offsets.shape[0] - 1):
            r0, r1 = offsets[c], offsets[c + 1]
            kin(data, r0, r1, thetas[b], prefix, xi, E)
            if body:
                matmul4(prefix[r1 - 1], g_st0[c], g)
            for i in range(r0, r1):
                if body:
                    adjoint_inv_apply(g, xi[i], col)
                else:
                    for a in range(6):
                        col[a] = xi[i, a]
                for a in range(6):
                    out[b, c, a, i] = col[a]
    return 0


@nb.njit(**OPTS)
def jacobian_dot_batch(data, offsets, g_st0, thetas, dthetas, body, out):  # type: ignore[no-untyped-def]  # pragma: no cover
    """out[b, c] = J̇^s or J̇^b of chain c. Column j of J̇^s is [V_{j−1}, ξ'_j];
    J̇^b = Ad⁻¹_{g_st}(J̇^s − ad_{V^s_st} J^s)."""
    prefix, xi, E = kin_scratch(data.shape[0])
    g = np.empty((4, 4))
    V = np.zeros(6)
    col = np.empty(6)
    tmp = np.empty(6)
    Vtot = np.empty(6)
    for b in range(thetas.shape[0]):
        if not row_finite(thetas, b) or not row_finite(dthetas, b):
            return 1
        dq = dthetas[b]
        for c in range(offsets.shape[0] - 1):
            r0, r1 = offsets[c], offsets[c + 1]
            kin(data, r0, r1, thetas[b], prefix, xi, E)
            for a in range(6):
                V[a] = 0.0
                Vtot[a] = 0.0
            for i in range(r0, r1):
                for a in range(6):
                    Vtot[a] += xi[i, a] * dq[i]
            if body:
                matmul4(prefix[r1 - 1], g_st0[c], g)
            for j in range(r0, r1):
                bracket(V, xi[j], col)  # [V_{j-1}, ξ'_j]
                if body:
                    bracket(Vtot, xi[j], tmp)
                    for a in range(6):
                        tmp[a] = col[a] - tmp[a]
                    adjoint_inv_apply(g, tmp, col)
                for a in range(6):
                    out[b, c, a, j] = col[a]
                for a in range(6):
                    V[a] += xi[j, a] * dq[j]
    return 0

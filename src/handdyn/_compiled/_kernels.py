r"""Compiled kernels (Numba) for open-chain kinematics and dynamics in POE form.

The public functions of :mod:`handdyn.chain` and :mod:`handdyn.dynamics` validate their arguments, flatten the
batch axes and call the ``*_batch`` drivers here, which loop over states and call the per-state kernels. The
formulas are those of the docstrings of :mod:`handdyn.dynamics`; each kernel writes into preallocated arrays.

Layout. One or several chains (the fingers of a hand) are packed row by row into ``data`` (N, W) with
``offsets`` (k + 1,): chain c owns rows offsets[c]:offsets[c+1]. A row holds the joint twist ξ_i = (v, ω) in the
chain's base frame (columns 0:6), the mass m_i of link i (6), its centre of mass at θ = 0 in the base frame (7:10)
and its rotational inertia about the centre of mass at θ = 0 in base-frame axes (10:19, row-major). A link that
moves rigidly with e^{ξ1θ1}···e^{ξiθi} = (R, t) then has its centre of mass at R p0 + t and rotational inertia
R I0 Rᵀ, so the spatial inertia is

    𝓜^s = [[m I, −ĥ], [ĥ, J]],  h = m p (first moment),  J = I_c + m(|p|² I − p pᵀ) (inertia about the origin),

and composite inertias are sums of (m, h, J). ``g_st0`` is (k, 4, 4). Kernels return a status: 0 ok,
1 a non-finite joint value.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

_SERIES = 0.1
_opts = {"cache": True, "nogil": True, "fastmath": False, "error_model": "numpy"}
_inline = {**_opts, "inline": "always"}


# --------------------------------------------------------------------------------------------- SE(3) helpers
@nb.njit(**_inline)
def exp_twist(xi: np.ndarray, t: float, out: np.ndarray) -> None:  # pragma: no cover - compiled
    """out = e^{ξ̂ t} (MLS (2.36)), coefficients exact to double precision for every angle."""
    v0, v1, v2 = xi[0] * t, xi[1] * t, xi[2] * t
    w0, w1, w2 = xi[3] * t, xi[4] * t, xi[5] * t
    th2 = w0 * w0 + w1 * w1 + w2 * w2
    th = math.sqrt(th2)
    if th == 0.0:
        A, B, C = 1.0, 0.5, 1.0 / 6
    else:
        sth = math.sin(th)
        A = sth / th
        s = math.sin(0.5 * th)
        B = 2.0 * s * s / th2  # (1 − cos θ)/θ² without cancellation
        if th < _SERIES:
            C = 1.0 / 6 - th2 / 120 + th2 * th2 / 5040 - th2**3 / 362880 + th2**4 / 39916800
        else:
            C = (th - sth) / (th2 * th)
    # R = I + A ŵ + B (w wᵀ − θ² I)
    out[0, 0] = 1.0 + B * (w0 * w0 - th2)
    out[0, 1] = -A * w2 + B * w0 * w1
    out[0, 2] = A * w1 + B * w0 * w2
    out[1, 0] = A * w2 + B * w1 * w0
    out[1, 1] = 1.0 + B * (w1 * w1 - th2)
    out[1, 2] = -A * w0 + B * w1 * w2
    out[2, 0] = -A * w1 + B * w2 * w0
    out[2, 1] = A * w0 + B * w2 * w1
    out[2, 2] = 1.0 + B * (w2 * w2 - th2)
    # p = v + B (w × v) + C (w (w·v) − θ² v)
    wv = w0 * v0 + w1 * v1 + w2 * v2
    out[0, 3] = v0 + B * (w1 * v2 - w2 * v1) + C * (w0 * wv - th2 * v0)
    out[1, 3] = v1 + B * (w2 * v0 - w0 * v2) + C * (w1 * wv - th2 * v1)
    out[2, 3] = v2 + B * (w0 * v1 - w1 * v0) + C * (w2 * wv - th2 * v2)
    out[3, 0] = 0.0
    out[3, 1] = 0.0
    out[3, 2] = 0.0
    out[3, 3] = 1.0


@nb.njit(**_inline)
def matmul4(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover - compiled
    """out = a @ b for homogeneous 4×4 matrices (last rows [0, 0, 0, 1]); out may not alias a or b."""
    for i in range(3):
        for j in range(4):
            s = a[i, 0] * b[0, j] + a[i, 1] * b[1, j] + a[i, 2] * b[2, j]
            if j == 3:
                s += a[i, 3]
            out[i, j] = s
    out[3, 0] = 0.0
    out[3, 1] = 0.0
    out[3, 2] = 0.0
    out[3, 3] = 1.0


@nb.njit(**_inline)
def adjoint_apply(g: np.ndarray, xi: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover - compiled
    """out = Ad_g ξ = (R v + p × R ω, R ω)."""
    rw0 = g[0, 0] * xi[3] + g[0, 1] * xi[4] + g[0, 2] * xi[5]
    rw1 = g[1, 0] * xi[3] + g[1, 1] * xi[4] + g[1, 2] * xi[5]
    rw2 = g[2, 0] * xi[3] + g[2, 1] * xi[4] + g[2, 2] * xi[5]
    p0, p1, p2 = g[0, 3], g[1, 3], g[2, 3]
    out[0] = g[0, 0] * xi[0] + g[0, 1] * xi[1] + g[0, 2] * xi[2] + p1 * rw2 - p2 * rw1
    out[1] = g[1, 0] * xi[0] + g[1, 1] * xi[1] + g[1, 2] * xi[2] + p2 * rw0 - p0 * rw2
    out[2] = g[2, 0] * xi[0] + g[2, 1] * xi[1] + g[2, 2] * xi[2] + p0 * rw1 - p1 * rw0
    out[3] = rw0
    out[4] = rw1
    out[5] = rw2


@nb.njit(**_inline)
def adjoint_inv_apply(g: np.ndarray, xi: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover - compiled
    """out = Ad_g⁻¹ ξ = (Rᵀ(v − p × ω), Rᵀ ω)."""
    p0, p1, p2 = g[0, 3], g[1, 3], g[2, 3]
    u0 = xi[0] - (p1 * xi[5] - p2 * xi[4])
    u1 = xi[1] - (p2 * xi[3] - p0 * xi[5])
    u2 = xi[2] - (p0 * xi[4] - p1 * xi[3])
    for i in range(3):
        out[i] = g[0, i] * u0 + g[1, i] * u1 + g[2, i] * u2
        out[3 + i] = g[0, i] * xi[3] + g[1, i] * xi[4] + g[2, i] * xi[5]


@nb.njit(**_inline)
def bracket(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover - compiled
    """out = [a, b] = ad_a b = (ω_a × v_b + v_a × ω_b, ω_a × ω_b)."""
    out[0] = a[4] * b[2] - a[5] * b[1] + a[1] * b[5] - a[2] * b[4]
    out[1] = a[5] * b[0] - a[3] * b[2] + a[2] * b[3] - a[0] * b[5]
    out[2] = a[3] * b[1] - a[4] * b[0] + a[0] * b[4] - a[1] * b[3]
    out[3] = a[4] * b[5] - a[5] * b[4]
    out[4] = a[5] * b[3] - a[3] * b[5]
    out[5] = a[3] * b[4] - a[4] * b[3]


@nb.njit(**_inline)
def ad_transpose_apply(a: np.ndarray, F: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover - compiled
    """out = ad_aᵀ F for a twist a = (v, ω) and a wrench F = (f, τ): (−ω × f, −ω × τ − v × f)."""
    v0, v1, v2, w0, w1, w2 = a[0], a[1], a[2], a[3], a[4], a[5]
    f0, f1, f2, t0, t1, t2 = F[0], F[1], F[2], F[3], F[4], F[5]
    out[0] = -(w1 * f2 - w2 * f1)
    out[1] = -(w2 * f0 - w0 * f2)
    out[2] = -(w0 * f1 - w1 * f0)
    out[3] = -(w1 * t2 - w2 * t1) - (v1 * f2 - v2 * f1)
    out[4] = -(w2 * t0 - w0 * t2) - (v2 * f0 - v0 * f2)
    out[5] = -(w0 * t1 - w1 * t0) - (v0 * f1 - v1 * f0)


@nb.njit(**_inline)
def dot6(a: np.ndarray, b: np.ndarray) -> float:  # pragma: no cover - compiled
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4] + a[5] * b[5]


# --------------------------------------------------------------------------------------------- packing
W = 20  # 19: joint kind, 1 = revolute with a unit axis and zero pitch, 2 = prismatic with a unit direction, 0 other


def pack(twists: np.ndarray, link_frames: np.ndarray, link_masses: np.ndarray, link_coms: np.ndarray,
         link_Ic: np.ndarray) -> np.ndarray:
    """The rows of one chain: twists (n, 6), link frames g_sl(0) (n, 4, 4), masses (n,), centres of mass in the
    link frames (n, 3), rotational inertias about the centre of mass in link axes (n, 3, 3)."""
    n = twists.shape[0]
    out = np.zeros((n, W))
    out[:, 0:6] = twists
    out[:, 6] = link_masses
    R = link_frames[:, :3, :3]
    out[:, 7:10] = np.einsum("nij,nj->ni", R, link_coms) + link_frames[:, :3, 3]
    out[:, 10:19] = (R @ link_Ic @ np.swapaxes(R, 1, 2)).reshape(n, 9)
    w = np.linalg.norm(twists[:, 3:], axis=1)
    v = np.linalg.norm(twists[:, :3], axis=1)
    pitch = np.abs(np.einsum("ni,ni->n", twists[:, :3], twists[:, 3:]))
    out[:, 19] = np.where((np.abs(w - 1.0) < 1e-12) & (pitch < 1e-12), 1.0,
                          np.where((w == 0.0) & (np.abs(v - 1.0) < 1e-12), 2.0, 0.0))
    return out


# --------------------------------------------------------------------------------------------- per state
@nb.njit(**_inline)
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


@nb.njit(**_inline)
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


@nb.njit(**_inline)
def link_inertia(data: np.ndarray, i: int, P: np.ndarray, m: np.ndarray, h: np.ndarray, J: np.ndarray
                 ) -> None:  # pragma: no cover - compiled
    """The spatial inertia (m, h, J) of link i moved by P = (R, t), written into m[i], h[i], J[i]."""
    mass = data[i, 6]
    p0 = P[0, 0] * data[i, 7] + P[0, 1] * data[i, 8] + P[0, 2] * data[i, 9] + P[0, 3]
    p1 = P[1, 0] * data[i, 7] + P[1, 1] * data[i, 8] + P[1, 2] * data[i, 9] + P[1, 3]
    p2 = P[2, 0] * data[i, 7] + P[2, 1] * data[i, 8] + P[2, 2] * data[i, 9] + P[2, 3]
    pp = p0 * p0 + p1 * p1 + p2 * p2
    m[i] = mass
    h[i, 0] = mass * p0
    h[i, 1] = mass * p1
    h[i, 2] = mass * p2
    for a in range(3):
        for b in range(a, 3):
            v = 0.0
            for k in range(3):
                rk = P[a, k]
                v += rk * (data[i, 10 + 3 * k] * P[b, 0] + data[i, 11 + 3 * k] * P[b, 1]
                           + data[i, 12 + 3 * k] * P[b, 2])
            pa = p0 if a == 0 else (p1 if a == 1 else p2)
            pb = p0 if b == 0 else (p1 if b == 1 else p2)
            v -= mass * pa * pb
            if a == b:
                v += mass * pp
            J[i, a, b] = v
            J[i, b, a] = v


@nb.njit(**_inline)
def inertia_apply(m: float, h: np.ndarray, J: np.ndarray, x: np.ndarray, out: np.ndarray
                  ) -> None:  # pragma: no cover - compiled
    """out = [[m I, −ĥ], [ĥ, J]] x = (m v − h × ω, h × v + J ω)."""
    v0, v1, v2, w0, w1, w2 = x[0], x[1], x[2], x[3], x[4], x[5]
    h0, h1, h2 = h[0], h[1], h[2]
    out[0] = m * v0 - (h1 * w2 - h2 * w1)
    out[1] = m * v1 - (h2 * w0 - h0 * w2)
    out[2] = m * v2 - (h0 * w1 - h1 * w0)
    out[3] = (h1 * v2 - h2 * v1) + J[0, 0] * w0 + J[0, 1] * w1 + J[0, 2] * w2
    out[4] = (h2 * v0 - h0 * v2) + J[1, 0] * w0 + J[1, 1] * w1 + J[1, 2] * w2
    out[5] = (h0 * v1 - h1 * v0) + J[2, 0] * w0 + J[2, 1] * w1 + J[2, 2] * w2


@nb.njit(**_inline)
def composite(data, r0, r1, prefix, m, h, J, Km, Kh, KJ):  # type: ignore[no-untyped-def]  # pragma: no cover
    """Composite spatial inertias K_i = Σ_{k≥i} 𝓜^s_k for rows r0:r1 (each link's inertia written straight into
    its slot, then the next slot's sum added; m, h, J are unused scratch kept for the signature)."""
    for i in range(r1 - 1, r0 - 1, -1):
        link_inertia(data, i, prefix[i], Km, Kh, KJ)
        if i < r1 - 1:
            Km[i] += Km[i + 1]
            Kh[i, 0] += Kh[i + 1, 0]
            Kh[i, 1] += Kh[i + 1, 1]
            Kh[i, 2] += Kh[i + 1, 2]
            for a in range(3):
                for b in range(3):
                    KJ[i, a, b] += KJ[i + 1, a, b]


@nb.njit(**_inline)
def row_finite(x: np.ndarray, b: int) -> bool:  # pragma: no cover - compiled
    """Whether every entry of row b of a 2-D array is finite."""
    for i in range(x.shape[1]):
        if not math.isfinite(x[b, i]):
            return False
    return True


@nb.njit(**_opts)
def all_finite(x: np.ndarray) -> bool:  # pragma: no cover - compiled
    """Whether every entry of a C-contiguous array is finite."""
    flat = x.reshape(x.size)
    for i in range(flat.shape[0]):
        if not math.isfinite(flat[i]):
            return False
    return True


# --------------------------------------------------------------------------------------------- batched drivers
@nb.njit(**_opts)
def fk_batch(data, offsets, g_st0, thetas, out):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """out[b, c] = g_st(θ) of chain c."""
    N = data.shape[0]
    prefix = np.empty((N, 4, 4))
    xi = np.empty((N, 6))
    E = np.empty((4, 4))
    for b in range(thetas.shape[0]):
        if not row_finite(thetas, b):
            return 1
        for c in range(offsets.shape[0] - 1):
            r0, r1 = offsets[c], offsets[c + 1]
            kin(data, r0, r1, thetas[b], prefix, xi, E)
            matmul4(prefix[r1 - 1], g_st0[c], out[b, c])
    return 0


@nb.njit(**_opts)
def link_poses_batch(data, offsets, frames, thetas, out):  # type: ignore[no-untyped-def]  # pragma: no cover
    """out[b, i] = g_sl_i(θ), rows of all chains."""
    N = data.shape[0]
    prefix = np.empty((N, 4, 4))
    xi = np.empty((N, 6))
    E = np.empty((4, 4))
    for b in range(thetas.shape[0]):
        if not row_finite(thetas, b):
            return 1
        for c in range(offsets.shape[0] - 1):
            kin(data, offsets[c], offsets[c + 1], thetas[b], prefix, xi, E)
        for i in range(N):
            matmul4(prefix[i], frames[i], out[b, i])
    return 0


@nb.njit(**_opts)
def jacobian_batch(data, offsets, g_st0, thetas, body, out):  # type: ignore[no-untyped-def]  # pragma: no cover
    """out[b, c] = J^s (body False) or J^b (body True) of chain c, (6, N) with zeros outside its columns."""
    N = data.shape[0]
    prefix = np.empty((N, 4, 4))
    xi = np.empty((N, 6))
    E = np.empty((4, 4))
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


@nb.njit(**_opts)
def jacobian_dot_batch(data, offsets, g_st0, thetas, dthetas, body, out):  # type: ignore[no-untyped-def]  # pragma: no cover
    """out[b, c] = J̇^s or J̇^b of chain c. Column j of J̇^s is [V_{j−1}, ξ'_j];
    J̇^b = Ad⁻¹_{g_st}(J̇^s − ad_{V^s_st} J^s)."""
    N = data.shape[0]
    prefix = np.empty((N, 4, 4))
    xi = np.empty((N, 6))
    E = np.empty((4, 4))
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


@nb.njit(**_inline)
def chain_terms(data, r0, r1, theta, dtheta, grav, want_M, want_dM, want_C, want_G, M2, dM3, C2, G1,
                prefix, xi, E, m, h, J, Km, Kh, KJ, A, Bw, Qw, dM):  # type: ignore[no-untyped-def]  # pragma: no cover
    """M, ∂M/∂θ, C and gravity of the chain in rows r0:r1, written into the (N, N), (N, N, N), (N, N), (N,) blocks
    of this state. Also leaves the chain's kinematics in prefix and xi."""
    n = r1 - r0
    kin(data, r0, r1, theta, prefix, xi, E)
    composite(data, r0, r1, prefix, m, h, J, Km, Kh, KJ)
    for k in range(r0, r1):
        inertia_apply(Km[k], Kh[k], KJ[k], xi[k], A[k])
    if want_M:
        for k in range(r0, r1):
            for j in range(r0, k + 1):
                s = dot6(xi[j], A[k])
                M2[j, k] = s
                M2[k, j] = s
    if want_dM or want_C:
        for j in range(n):
            for l in range(n):
                bracket(xi[r0 + j], xi[r0 + l], Bw[j, l])
        for l in range(n):
            for k in range(n):
                inertia_apply(Km[r0 + l], Kh[r0 + l], KJ[r0 + l], xi[r0 + k], Qw[l, k])
        for j in range(n):
            for k in range(j, n):
                for l in range(n):
                    if l < j:
                        s = 0.0
                    elif l < k:
                        s = dot6(Bw[j, l], A[r0 + k])
                    else:
                        s = dot6(Bw[j, l], Qw[l, k]) + dot6(Qw[l, j], Bw[k, l])
                    dM[j, k, l] = s
                    dM[k, j, l] = s
        if want_dM:
            for j in range(n):
                for k in range(n):
                    for l in range(n):
                        dM3[r0 + j, r0 + k, r0 + l] = dM[j, k, l]
        if want_C:
            # C_ij = ½ Σ_k (∂M_ij/∂θ_k + ∂M_ik/∂θ_j − ∂M_kj/∂θ_i) θ̇_k   (MLS (4.22))
            for i in range(n):
                for j in range(n):
                    s = 0.0
                    for k in range(n):
                        s += (dM[i, j, k] + dM[i, k, j] - dM[k, j, i]) * dtheta[r0 + k]
                    C2[r0 + i, r0 + j] = 0.5 * s
    if want_G:
        g0, g1, g2 = grav[0], grav[1], grav[2]
        for j in range(r0, r1):
            hx0 = Kh[j, 1] * g2 - Kh[j, 2] * g1
            hx1 = Kh[j, 2] * g0 - Kh[j, 0] * g2
            hx2 = Kh[j, 0] * g1 - Kh[j, 1] * g0
            G1[j] = -(Km[j] * (xi[j, 0] * g0 + xi[j, 1] * g1 + xi[j, 2] * g2)
                      + xi[j, 3] * hx0 + xi[j, 4] * hx1 + xi[j, 5] * hx2)


@nb.njit(**_opts)
def terms_range(data, offsets, grav, thetas, dthetas, want_M, want_dM, want_C, want_G,
                M_out, dM_out, C_out, G_out, lo, hi):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """Block-diagonal M (N, N), ∂M/∂θ (N, N, N) (only the blocks of each chain written), C (N, N) and gravity
    (N,) for the states lo:hi; each only if wanted (the others are not touched). Off-block entries of M and C are
    set 0.
    """
    N = data.shape[0]
    nmax = 0
    for c in range(offsets.shape[0] - 1):
        nmax = max(nmax, offsets[c + 1] - offsets[c])
    prefix = np.empty((N, 4, 4))
    xi = np.empty((N, 6))
    E = np.empty((4, 4))
    m = np.empty(N)
    h = np.empty((N, 3))
    J = np.empty((N, 3, 3))
    Km = np.empty(N)
    Kh = np.empty((N, 3))
    KJ = np.empty((N, 3, 3))
    A = np.empty((N, 6))
    Bw = np.empty((nmax, nmax, 6))
    Qw = np.empty((nmax, nmax, 6))
    dM = np.empty((nmax, nmax, nmax))
    dummy2 = np.empty((1, 1))
    dummy3 = np.empty((1, 1, 1))
    dummy1 = np.empty(1)
    for b in range(lo, hi):
        if not row_finite(thetas, b) or not row_finite(dthetas, b):
            return 1
        M2 = M_out[b] if want_M else dummy2
        C2 = C_out[b] if want_C else dummy2
        dM3 = dM_out[b] if want_dM else dummy3
        G1 = G_out[b] if want_G else dummy1
        if want_M:
            M2[:, :] = 0.0
        if want_C:
            C2[:, :] = 0.0
        for c in range(offsets.shape[0] - 1):
            chain_terms(data, offsets[c], offsets[c + 1], thetas[b], dthetas[b], grav, want_M, want_dM, want_C,
                        want_G, M2, dM3, C2, G1, prefix, xi, E, m, h, J, Km, Kh, KJ, A, Bw, Qw, dM)
    return 0


@nb.njit(**_opts)
def mass_gravity_range(data, offsets, grav, thetas, want_M, want_G, M_out, G_out, lo, hi
                       ):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """The M-only / gravity-only fast path of :func:`terms_range` (no ∂M/∂θ scratch, straight-line code)."""
    N = data.shape[0]
    prefix = np.empty((N, 4, 4))
    xi = np.empty((N, 6))
    E = np.empty((4, 4))
    m = np.empty(N)
    h = np.empty((N, 3))
    J = np.empty((N, 3, 3))
    Km = np.empty(N)
    Kh = np.empty((N, 3))
    KJ = np.empty((N, 3, 3))
    A = np.empty((N, 6))
    g0, g1, g2 = grav[0], grav[1], grav[2]
    for b in range(lo, hi):
        if not row_finite(thetas, b):
            return 1
        th = thetas[b]
        if want_M:
            for i in range(N):
                for j in range(N):
                    M_out[b, i, j] = 0.0
        for c in range(offsets.shape[0] - 1):
            r0, r1 = offsets[c], offsets[c + 1]
            kin(data, r0, r1, th, prefix, xi, E)
            composite(data, r0, r1, prefix, m, h, J, Km, Kh, KJ)
            if want_M:
                for k in range(r0, r1):
                    inertia_apply(Km[k], Kh[k], KJ[k], xi[k], A[k])
                for k in range(r0, r1):
                    for j in range(r0, k + 1):
                        s = dot6(xi[j], A[k])
                        M_out[b, j, k] = s
                        M_out[b, k, j] = s
            if want_G:
                for j in range(r0, r1):
                    hx0 = Kh[j, 1] * g2 - Kh[j, 2] * g1
                    hx1 = Kh[j, 2] * g0 - Kh[j, 0] * g2
                    hx2 = Kh[j, 0] * g1 - Kh[j, 1] * g0
                    G_out[b, j] = -(Km[j] * (xi[j, 0] * g0 + xi[j, 1] * g1 + xi[j, 2] * g2)
                                    + xi[j, 3] * hx0 + xi[j, 4] * hx1 + xi[j, 5] * hx2)
    return 0


@nb.njit(**_opts)
def terms_dispatch(data, offsets, grav, thetas, dthetas, want_M, want_dM, want_C, want_G,
                   M_out, dM_out, C_out, G_out, lo, hi):  # type: ignore[no-untyped-def]  # pragma: no cover
    """The fast path when neither ∂M/∂θ nor C is wanted, else :func:`terms_range`."""
    if not want_dM and not want_C:
        return mass_gravity_range(data, offsets, grav, thetas, want_M, want_G, M_out, G_out, lo, hi)
    return terms_range(data, offsets, grav, thetas, dthetas, want_M, want_dM, want_C, want_G, M_out, dM_out, C_out,
                       G_out, lo, hi)


@nb.njit(**_opts)
def terms_batch(data, offsets, grav, thetas, dthetas, want_M, want_dM, want_C, want_G,
                M_out, dM_out, C_out, G_out):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """:func:`terms_range` over the whole batch, in this thread."""
    return terms_dispatch(data, offsets, grav, thetas, dthetas, want_M, want_dM, want_C, want_G, M_out, dM_out,
                          C_out, G_out, 0, thetas.shape[0])


# --------------------------------------------------------------------------------------------- small dense LA
@nb.njit(**_inline)
def lu_factor(A, piv):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """In-place LU with partial pivoting (LAPACK getrf / scipy.linalg.lu_factor layout: row k was swapped with
    row piv[k]). Returns the ratio of the smallest to the largest |U_kk| (0 for an exactly singular matrix)."""
    n = A.shape[0]
    umax = 0.0
    umin = np.inf
    for k in range(n):
        p = k
        best = abs(A[k, k])
        for i in range(k + 1, n):
            v = abs(A[i, k])
            if v > best:
                best, p = v, i
        piv[k] = p
        if p != k:
            for j in range(n):
                A[k, j], A[p, j] = A[p, j], A[k, j]
        d = A[k, k]
        umax = max(umax, abs(d))
        umin = min(umin, abs(d))
        if d == 0.0:
            continue
        for i in range(k + 1, n):
            A[i, k] /= d
            f = A[i, k]
            if f != 0.0:
                for j in range(k + 1, n):
                    A[i, j] -= f * A[k, j]
    return umin / umax if umax > 0 else 0.0


@nb.njit(**_inline)
def lu_solve_mat(LU, piv, B, trans):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """Solve A X = B (trans False) or Aᵀ X = B (trans True) in place on B (n, r), from lu_factor's output."""
    n = LU.shape[0]
    r = B.shape[1]
    if not trans:
        for k in range(n):
            p = piv[k]
            if p != k:
                for c in range(r):
                    B[k, c], B[p, c] = B[p, c], B[k, c]
        for i in range(n):
            for k in range(i):
                f = LU[i, k]
                for c in range(r):
                    B[i, c] -= f * B[k, c]
        for i in range(n - 1, -1, -1):
            for k in range(i + 1, n):
                f = LU[i, k]
                for c in range(r):
                    B[i, c] -= f * B[k, c]
            d = LU[i, i]
            for c in range(r):
                B[i, c] /= d
    else:
        for i in range(n):  # Uᵀ y = b
            for k in range(i):
                f = LU[k, i]
                for c in range(r):
                    B[i, c] -= f * B[k, c]
            d = LU[i, i]
            for c in range(r):
                B[i, c] /= d
        for i in range(n - 1, -1, -1):  # Lᵀ z = y
            for k in range(i + 1, n):
                f = LU[k, i]
                for c in range(r):
                    B[i, c] -= f * B[k, c]
        for k in range(n - 1, -1, -1):
            p = piv[k]
            if p != k:
                for c in range(r):
                    B[k, c], B[p, c] = B[p, c], B[k, c]


@nb.njit(**_inline)
def chol_solve(A, b, out, L):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """out = A⁻¹ b for a small symmetric positive definite A (Cholesky into L). Returns False if A is not PD."""
    n = A.shape[0]
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if s <= 0.0:
            return False
        L[j, j] = math.sqrt(s)
        for i in range(j + 1, n):
            t = A[i, j]
            for k in range(j):
                t -= L[i, k] * L[j, k]
            L[i, j] = t / L[j, j]
    for i in range(n):
        t = b[i]
        for k in range(i):
            t -= L[i, k] * out[k]
        out[i] = t / L[i, i]
    for i in range(n - 1, -1, -1):
        t = out[i]
        for k in range(i + 1, n):
            t -= L[k, i] * out[k]
        out[i] = t / L[i, i]
    return True


# --------------------------------------------------------------------------------------------- hand-object system
@nb.njit(**_inline)
def object_terms(V, g_obj, grav, mass, I_o, planar, Mo, Co, No):  # type: ignore[no-untyped-def]  # pragma: no cover
    """M_o, C_o (skew), N_o of the object in body coordinates (handdyn.rigid; planar: (v_x, v_y, ω))."""
    d = V.shape[0]
    for a in range(d):
        No[a] = 0.0
        for b in range(d):
            Mo[a, b] = 0.0
            Co[a, b] = 0.0
    if planar:
        Mo[0, 0] = mass
        Mo[1, 1] = mass
        Mo[2, 2] = I_o[2, 2]
        Co[0, 1] = -mass * V[2]
        Co[1, 0] = mass * V[2]
        No[0] = -mass * (g_obj[0, 0] * grav[0] + g_obj[1, 0] * grav[1])
        No[1] = -mass * (g_obj[0, 1] * grav[0] + g_obj[1, 1] * grav[1])
    else:
        w0, w1, w2 = V[3], V[4], V[5]
        for a in range(3):
            Mo[a, a] = mass
            for b in range(3):
                Mo[3 + a, 3 + b] = I_o[a, b]
        Co[0, 1], Co[0, 2], Co[1, 0], Co[1, 2], Co[2, 0], Co[2, 1] = (-mass * w2, mass * w1, mass * w2,
                                                                      -mass * w0, -mass * w1, mass * w0)
        L0 = I_o[0, 0] * w0 + I_o[0, 1] * w1 + I_o[0, 2] * w2
        L1 = I_o[1, 0] * w0 + I_o[1, 1] * w1 + I_o[1, 2] * w2
        L2 = I_o[2, 0] * w0 + I_o[2, 1] * w1 + I_o[2, 2] * w2
        # −(I ω)^
        Co[3, 4], Co[3, 5], Co[4, 3], Co[4, 5], Co[5, 3], Co[5, 4] = L2, -L1, -L2, L0, L1, -L0
        for a in range(3):
            No[a] = -mass * (g_obj[0, a] * grav[0] + g_obj[1, a] * grav[1] + g_obj[2, a] * grav[2])


@nb.njit(**_opts)
def hand_terms(data, offsets, row_offsets, grav, damping, theta, g4, g_obj, V, planar, g_oc, comp, G, mass, I_o,
               sing_tol, check, g_st0, g_tc, atol,
               Jh, dJh, LU, piv, X, dX, dtheta, Mf, Cf, Nf, Mo, Co, No, Mt, Ct, Nt):  # type: ignore[no-untyped-def]
    """The object-space dynamics of a hand holding an object (handdyn.hand, module docstring), one state.

    ``comp[r]`` is the twist component (0..5) of the contact-frame velocity that constraint row r keeps; contact i
    (rows row_offsets[i]:row_offsets[i+1]) is made by finger i (joints offsets[i]:offsets[i+1]).
    Status: 0 ok, 1 non-finite input, 2 J_h singular (its LU pivot ratio below sing_tol); with ``check``:
    3 the object pose is not in SE(3) (to 1e-9), 4 the contact points of finger and object are more than ``atol``
    apart (finger-side contact point: origin of g_pt(θ) g_tc).
    """
    N = data.shape[0]  # pragma: no cover - compiled
    k = offsets.shape[0] - 1
    d = V.shape[0]
    if not all_finite(theta) or not all_finite(V) or not all_finite(g_obj):
        return 1
    nmax = 0
    for c in range(k):
        nmax = max(nmax, offsets[c + 1] - offsets[c])
    prefix = np.empty((N, 4, 4))
    xi = np.empty((N, 6))
    E = np.empty((4, 4))
    mm = np.empty(N)
    hh = np.empty((N, 3))
    JJ = np.empty((N, 3, 3))
    Km = np.empty(N)
    Kh = np.empty((N, 3))
    KJ = np.empty((N, 3, 3))
    A = np.empty((N, 6))
    Bw = np.empty((nmax, nmax, 6))
    Qw = np.empty((nmax, nmax, 6))
    dMw = np.empty((nmax, nmax, nmax))
    dummy3 = np.empty((1, 1, 1))
    g_pc = np.empty((4, 4))
    col = np.empty(6)
    col2 = np.empty(6)
    tmp = np.empty(6)
    Vprev = np.empty(6)
    V6 = np.zeros(6)
    Vs = np.empty(6)
    # object body twist as a spatial twist (planar: (v_x, v_y, 0, 0, 0, ω))
    if planar:
        V6[0], V6[1], V6[5] = V[0], V[1], V[2]
    else:
        for a in range(6):
            V6[a] = V[a]
    adjoint_apply(g4, V6, Vs)
    if check:
        for a in range(3):
            if abs(g4[3, a]) > 1e-9:
                return 3
            for b in range(3):
                s = g4[0, a] * g4[0, b] + g4[1, a] * g4[1, b] + g4[2, a] * g4[2, b] - (1.0 if a == b else 0.0)
                if abs(s) > 1e-9:
                    return 3
        if abs(g4[3, 3] - 1.0) > 1e-9:
            return 3
        det = (g4[0, 0] * (g4[1, 1] * g4[2, 2] - g4[1, 2] * g4[2, 1])
               - g4[0, 1] * (g4[1, 0] * g4[2, 2] - g4[1, 2] * g4[2, 0])
               + g4[0, 2] * (g4[1, 0] * g4[2, 1] - g4[1, 1] * g4[2, 0]))
        if det <= 0.0:
            return 3
    g_pt = np.empty((4, 4))
    g_f = np.empty((4, 4))
    # --- kinematics of every finger, J_h
    for i in range(N):
        for j in range(N):
            Jh[i, j] = 0.0
            dJh[i, j] = 0.0
    for c in range(k):
        r0, r1 = offsets[c], offsets[c + 1]
        kin(data, r0, r1, theta, prefix, xi, E)
        matmul4(g4, g_oc[c], g_pc)
        if check:
            matmul4(prefix[r1 - 1], g_st0[c], g_pt)
            matmul4(g_pt, g_tc[c], g_f)
            dist = math.sqrt((g_f[0, 3] - g_pc[0, 3]) ** 2 + (g_f[1, 3] - g_pc[1, 3]) ** 2
                             + (g_f[2, 3] - g_pc[2, 3]) ** 2)
            if not dist <= atol:
                return 4
        for j in range(r0, r1):
            adjoint_inv_apply(g_pc, xi[j], col)
            for r in range(row_offsets[c], row_offsets[c + 1]):
                Jh[r, j] = col[comp[r]]
    # --- LU, X = J_h⁻¹ Gᵀ, θ̇ = X V
    for i in range(N):
        for j in range(N):
            LU[i, j] = Jh[i, j]
    ratio = lu_factor(LU, piv)
    if not ratio > sing_tol:
        return 2
    for i in range(N):
        for a in range(d):
            X[i, a] = G[a, i]
    lu_solve_mat(LU, piv, X, False)
    for i in range(N):
        s = 0.0
        for a in range(d):
            s += X[i, a] * V[a]
        dtheta[i] = s
    # --- J̇_h rows: Ad⁻¹_{g_pc}([V_{j-1}, ξ'_j] − [V^s_po, ξ'_j])
    for c in range(k):
        r0, r1 = offsets[c], offsets[c + 1]
        matmul4(g4, g_oc[c], g_pc)
        for a in range(6):
            Vprev[a] = 0.0
        for j in range(r0, r1):
            bracket(Vprev, xi[j], col)
            bracket(Vs, xi[j], tmp)
            for a in range(6):
                col2[a] = col[a] - tmp[a]
            adjoint_inv_apply(g_pc, col2, col)
            for r in range(row_offsets[c], row_offsets[c + 1]):
                dJh[r, j] = col[comp[r]]
            for a in range(6):
                Vprev[a] += xi[j, a] * dtheta[j]
    # --- Ẋ = −J_h⁻¹ J̇_h X
    for i in range(N):
        for a in range(d):
            s = 0.0
            for j in range(N):
                s += dJh[i, j] * X[j, a]
            dX[i, a] = -s
    lu_solve_mat(LU, piv, dX, False)
    # --- finger dynamics
    for i in range(N):
        for j in range(N):
            Mf[i, j] = 0.0
            Cf[i, j] = 0.0
    for c in range(k):
        chain_terms(data, offsets[c], offsets[c + 1], theta, dtheta, grav, True, False, True, True, Mf, dummy3,
                    Cf, Nf, prefix, xi, E, mm, hh, JJ, Km, Kh, KJ, A, Bw, Qw, dMw)
    for i in range(N):
        Nf[i] += damping[i] * dtheta[i]
    # --- object: M_o, C_o (skew), N_o in body coordinates
    object_terms(V, g_obj, grav, mass, I_o, planar, Mo, Co, No)
    # --- object-space terms: M_t = M_o + Xᵀ M_f X, C_t = C_o + Xᵀ(C_f X + M_f Ẋ), N_t = N_o + Xᵀ N_f
    MX = np.empty((N, d))
    CX = np.empty((N, d))
    for i in range(N):
        for a in range(d):
            s1 = 0.0
            s2 = 0.0
            for j in range(N):
                s1 += Mf[i, j] * X[j, a]
                s2 += Cf[i, j] * X[j, a] + Mf[i, j] * dX[j, a]
            MX[i, a] = s1
            CX[i, a] = s2
    for a in range(d):
        s = No[a]
        for i in range(N):
            s += X[i, a] * Nf[i]
        Nt[a] = s
        for b in range(d):
            s1 = Mo[a, b]
            s2 = Co[a, b]
            for i in range(N):
                s1 += X[i, a] * MX[i, b]
                s2 += X[i, a] * CX[i, b]
            Mt[a, b] = s1
            Ct[a, b] = s2
    return 0


@nb.njit(**_opts)
def hand_accelerations(X, dX, dtheta, Mf, Cf, Nf, Mt, Ct, Nt, LU, piv, V, tau, dV, ddtheta, f):  # type: ignore[no-untyped-def]
    """dV = M̃⁻¹(Xᵀτ − C̃V − Ñ), θ̈ = X dV + Ẋ V, f = J_h⁻ᵀ(τ − M_f θ̈ − C_f θ̇ − N_f). Status 3: M̃ not PD."""
    N = X.shape[0]  # pragma: no cover - compiled
    d = X.shape[1]
    rhs = np.empty(d)
    L = np.empty((d, d))
    for a in range(d):
        s = -Nt[a]
        for i in range(N):
            s += X[i, a] * tau[i]
        for b in range(d):
            s -= Ct[a, b] * V[b]
        rhs[a] = s
    if not chol_solve(Mt, rhs, dV, L):
        return 3
    for i in range(N):
        s = 0.0
        for a in range(d):
            s += X[i, a] * dV[a] + dX[i, a] * V[a]
        ddtheta[i] = s
    B = np.empty((N, 1))
    for i in range(N):
        s = tau[i] - Nf[i]
        for j in range(N):
            s -= Mf[i, j] * ddtheta[j] + Cf[i, j] * dtheta[j]
        B[i, 0] = s
    lu_solve_mat(LU, piv, B, True)
    for i in range(N):
        f[i] = B[i, 0]
    return 0


@nb.njit(**_opts)
def rnea_batch(data, offsets, grav, thetas, dthetas, ddthetas, out):  # type: ignore[no-untyped-def]  # pragma: no cover
    """Spatial recursive Newton–Euler: τ_j = ξ'_j · Σ_{i≥j} (𝓜^s_i(V̇_i − (g, 0)) − ad_{V_i}ᵀ 𝓜^s_i V_i)."""
    N = data.shape[0]
    prefix = np.empty((N, 4, 4))
    xi = np.empty((N, 6))
    E = np.empty((4, 4))
    m = np.empty(N)
    h = np.empty((N, 3))
    J = np.empty((N, 3, 3))
    V = np.zeros(6)
    dV = np.zeros(6)
    acc = np.empty(6)
    hv = np.empty(6)
    F = np.empty(6)
    tmp = np.empty(6)
    Fc = np.zeros((N, 6))
    for b in range(thetas.shape[0]):
        if not row_finite(thetas, b) or not row_finite(dthetas, b) or not row_finite(ddthetas, b):
            return 1
        dq, ddq = dthetas[b], ddthetas[b]
        for c in range(offsets.shape[0] - 1):
            r0, r1 = offsets[c], offsets[c + 1]
            kin(data, r0, r1, thetas[b], prefix, xi, E)
            for a in range(6):
                V[a] = 0.0
                dV[a] = 0.0
            for i in range(r0, r1):
                # V_i = V_{i-1} + ξ'_i θ̇_i;  V̇_i = V̇_{i-1} + ξ'_i θ̈_i + [V_{i-1}, ξ'_i] θ̇_i
                bracket(V, xi[i], tmp)
                for a in range(6):
                    dV[a] += xi[i, a] * ddq[i] + tmp[a] * dq[i]
                    V[a] += xi[i, a] * dq[i]
                link_inertia(data, i, prefix[i], m, h, J)
                for a in range(6):
                    acc[a] = dV[a] - (grav[a] if a < 3 else 0.0)
                inertia_apply(m[i], h[i], J[i], acc, F)
                inertia_apply(m[i], h[i], J[i], V, hv)
                ad_transpose_apply(V, hv, tmp)
                for a in range(6):
                    Fc[i, a] = F[a] - tmp[a]
            for i in range(r1 - 2, r0 - 1, -1):
                for a in range(6):
                    Fc[i, a] += Fc[i + 1, a]
            for j in range(r0, r1):
                out[b, j] = dot6(xi[j], Fc[j])
    return 0


# --------------------------------------------------------------------------------------------- SE(3) errors
@nb.njit(**_inline)
def log_so3_into(R, out):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """out = log(R)^∨ (rotation vector), θ ∈ [0, π]; the symmetric part gives the axis for θ ≥ π/2."""
    s0 = 0.5 * (R[2, 1] - R[1, 2])
    s1 = 0.5 * (R[0, 2] - R[2, 0])
    s2 = 0.5 * (R[1, 0] - R[0, 1])
    sn = math.sqrt(s0 * s0 + s1 * s1 + s2 * s2)
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    th = math.atan2(sn, c)
    if th < 0.5 * math.pi:
        if sn > 0.0:
            r = th / sn
        else:
            r = 1.0
        out[0], out[1], out[2] = s0 * r, s1 * r, s2 * r
        return th
    # n nᵀ = (sym(R) − cos θ I)/(1 − cos θ): the column of the largest diagonal entry
    k = 0
    best = R[0, 0]
    if R[1, 1] > best:
        k, best = 1, R[1, 1]
    if R[2, 2] > best:
        k = 2
    n0 = 0.5 * (R[0, k] + R[k, 0]) - (c if k == 0 else 0.0)
    n1 = 0.5 * (R[1, k] + R[k, 1]) - (c if k == 1 else 0.0)
    n2 = 0.5 * (R[2, k] + R[k, 2]) - (c if k == 2 else 0.0)
    nn = math.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
    n0, n1, n2 = n0 / nn, n1 / nn, n2 / nn
    if n0 * s0 + n1 * s1 + n2 * s2 < 0.0:
        n0, n1, n2 = -n0, -n1, -n2
    out[0], out[1], out[2] = n0 * th, n1 * th, n2 * th
    return th


@nb.njit(**_opts)
def se3_errors(g, V, gd, Vd, dVd, e_g, e_V, a_d):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """e_g = log(g_d⁻¹ g)^∨, e_V = V − Ad_{g_e⁻¹} V_d, a_d = Ad_{g_e⁻¹} V̇_d − [e_V, Ad_{g_e⁻¹} V_d]
    (handdyn.se3_tracking_errors, one state)."""
    ge = np.empty((4, 4))
    # g_e = g_d⁻¹ g = (R_dᵀ R, R_dᵀ (p − p_d))
    for i in range(3):
        for j in range(3):
            ge[i, j] = gd[0, i] * g[0, j] + gd[1, i] * g[1, j] + gd[2, i] * g[2, j]
        ge[i, 3] = gd[0, i] * (g[0, 3] - gd[0, 3]) + gd[1, i] * (g[1, 3] - gd[1, 3]) + gd[2, i] * (g[2, 3] - gd[2, 3])
    ge[3, 0] = 0.0
    ge[3, 1] = 0.0
    ge[3, 2] = 0.0
    ge[3, 3] = 1.0
    w = np.empty(3)
    th = log_so3_into(ge, w)
    t2 = th * th
    if th < _SERIES:
        D = 1.0 / 12 + t2 / 720 + t2 * t2 / 30240 + t2 ** 3 / 1209600
    else:
        D = (1.0 - 0.5 * th / math.tan(0.5 * th)) / t2
    p0, p1, p2 = ge[0, 3], ge[1, 3], ge[2, 3]
    # v = (I − ½ ŵ + D ŵ²) p,  ŵ² p = w (w·p) − θ² p
    wxp0 = w[1] * p2 - w[2] * p1
    wxp1 = w[2] * p0 - w[0] * p2
    wxp2 = w[0] * p1 - w[1] * p0
    wp = w[0] * p0 + w[1] * p1 + w[2] * p2
    e_g[0] = p0 - 0.5 * wxp0 + D * (w[0] * wp - t2 * p0)
    e_g[1] = p1 - 0.5 * wxp1 + D * (w[1] * wp - t2 * p1)
    e_g[2] = p2 - 0.5 * wxp2 + D * (w[2] * wp - t2 * p2)
    e_g[3], e_g[4], e_g[5] = w[0], w[1], w[2]
    Vt = np.empty(6)
    adjoint_inv_apply(ge, Vd, Vt)
    for a in range(6):
        e_V[a] = V[a] - Vt[a]
    At = np.empty(6)
    adjoint_inv_apply(ge, dVd, At)
    br = np.empty(6)
    bracket(e_V, Vt, br)
    for a in range(6):
        a_d[a] = At[a] - br[a]


@nb.njit(**_opts)
def lu_solve_vec(LU, piv, b, trans):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """x = A⁻¹ b (or A⁻ᵀ b) from lu_factor's output."""
    B = np.empty((b.shape[0], 1))
    for i in range(b.shape[0]):
        B[i, 0] = b[i]
    lu_solve_mat(LU, piv, B, trans)
    return B[:, 0].copy()


# --------------------------------------------------------------------------------------------- cone QP, warm active set
@nb.njit(**_opts)
def cone_qp_active_set(G, W, r, nidx, nlen, ncoef, nnorm, ln, lsign, lb, act_n, act_l, f, lam, nu_n, nu_l,
                       tol, maxit, maxchanges):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """min ½‖f − r‖² s.t. G f = W, ‖f[nidx_j]‖ ≤ ncoef_j f[nnorm_j] (norm constraints: friction, torsion) and
    lsign_j f[ln_j] ≤ lb_j (normal-force bounds), by Newton's method on the KKT equations of an active set, warm
    started from (f, lam, nu, act) and corrected by adding the most violated / dropping the most negative
    multiplier up to ``maxchanges`` times. Status: 0 optimal (KKT to tol), 1 no convergence or degenerate
    (a norm constraint active at a zero tangential force), 2 active-set changes exhausted."""
    m = f.shape[0]
    d = W.shape[0]
    K = nlen.shape[0]
    L = ln.shape[0]
    for _change in range(maxchanges + 1):
        na = 0
        for j in range(K):
            if act_n[j]:
                na += 1
        for j in range(L):
            if act_l[j]:
                na += 1
        n = m + d + na
        A = np.empty((n, n))
        rhs = np.empty((n, 1))
        piv = np.empty(n, dtype=np.int32)
        converged = False
        for _it in range(maxit):
            for i in range(n):
                for k in range(n):
                    A[i, k] = 0.0
            # residual r1 = f − r + Gᵀλ + Σ ν ∇c
            for i in range(m):
                A[i, i] = 1.0
                s = f[i] - r[i]
                for a in range(d):
                    s += G[a, i] * lam[a]
                rhs[i, 0] = s
            for a in range(d):
                s = -W[a]
                for i in range(m):
                    s += G[a, i] * f[i]
                    A[m + a, i] = G[a, i]
                    A[i, m + a] = G[a, i]
                rhs[m + a, 0] = s
            row = m + d
            bad = False
            for j in range(K):
                if not act_n[j]:
                    continue
                nt = 0.0
                for q in range(nlen[j]):
                    nt += f[nidx[j, q]] ** 2
                nt = math.sqrt(nt)
                if nt < 1e-14:
                    bad = True
                    break
                c = nt - ncoef[j] * f[nnorm[j]]
                for q in range(nlen[j]):
                    iq = nidx[j, q]
                    gq = f[iq] / nt
                    A[row, iq] = gq
                    A[iq, row] = gq
                    rhs[iq, 0] += nu_n[j] * gq
                    # Hessian of ‖f_t‖: (I − t tᵀ)/‖f_t‖
                    for q2 in range(nlen[j]):
                        iq2 = nidx[j, q2]
                        h = -f[iq] * f[iq2] / (nt * nt * nt)
                        if q == q2:
                            h += 1.0 / nt
                        A[iq, iq2] += nu_n[j] * h
                A[row, nnorm[j]] = -ncoef[j]
                A[nnorm[j], row] = -ncoef[j]
                rhs[nnorm[j], 0] += -ncoef[j] * nu_n[j]
                rhs[row, 0] = c
                row += 1
            if bad:
                return 1
            for j in range(L):
                if not act_l[j]:
                    continue
                A[row, ln[j]] = lsign[j]
                A[ln[j], row] = lsign[j]
                rhs[ln[j], 0] += lsign[j] * nu_l[j]
                rhs[row, 0] = lsign[j] * f[ln[j]] - lb[j]
                row += 1
            res = 0.0
            for i in range(n):
                res = max(res, abs(rhs[i, 0]))
            if res < tol:
                converged = True
                break
            for i in range(n):
                rhs[i, 0] = -rhs[i, 0]
            ratio = lu_factor(A, piv)
            if not ratio > 1e-14:
                return 1
            lu_solve_mat(A, piv, rhs, False)
            for i in range(m):
                f[i] += rhs[i, 0]
            for a in range(d):
                lam[a] += rhs[m + a, 0]
            row = m + d
            for j in range(K):
                if act_n[j]:
                    nu_n[j] += rhs[row, 0]
                    row += 1
            for j in range(L):
                if act_l[j]:
                    nu_l[j] += rhs[row, 0]
                    row += 1
        if not converged:
            return 1
        # optimality: inactive constraints feasible, active multipliers non-negative
        worst_c, jc, kind_c = tol, -1, 0
        for j in range(K):
            if act_n[j]:
                continue
            nt = 0.0
            for q in range(nlen[j]):
                nt += f[nidx[j, q]] ** 2
            c = math.sqrt(nt) - ncoef[j] * f[nnorm[j]]
            if c > worst_c:
                worst_c, jc, kind_c = c, j, 0
        for j in range(L):
            if act_l[j]:
                continue
            c = lsign[j] * f[ln[j]] - lb[j]
            if c > worst_c:
                worst_c, jc, kind_c = c, j, 1
        worst_m, jm, kind_m = -tol, -1, 0
        for j in range(K):
            if act_n[j] and nu_n[j] < worst_m:
                worst_m, jm, kind_m = nu_n[j], j, 0
        for j in range(L):
            if act_l[j] and nu_l[j] < worst_m:
                worst_m, jm, kind_m = nu_l[j], j, 1
        if jc < 0 and jm < 0:
            return 0
        if jc >= 0:  # add the most violated constraint
            if kind_c == 0:
                act_n[jc] = True
                nu_n[jc] = 0.0
            else:
                act_l[jc] = True
                nu_l[jc] = 0.0
        else:  # drop the most negative multiplier
            if kind_m == 0:
                act_n[jm] = False
                nu_n[jm] = 0.0
            else:
                act_l[jm] = False
                nu_l[jm] = 0.0
    return 2


@nb.njit(**_opts)
def hand_kkt(data, offsets, row_offsets, grav, damping, theta, dtheta, g4, g_obj, V, planar, g_oc, comp, G, mass,
             I_o, tau, alpha, beta, g_st0, g_tc, ddtheta, dV, f):  # type: ignore[no-untyped-def]
    """Accelerations and contact forces of the full constrained hand–object system (handdyn.hand_sim, method
    "full"): 𝓜ν̇ + h + Aᵀλ = (τ, 0), A = [J_h, −Gᵀ], Aν̇ + J̇_hθ̇ + 2αAν + β²φ = 0 (φ: translational grasp residual
    in contact coordinates). Status 0 ok, 1 non-finite input, 2 singular KKT matrix."""
    N = data.shape[0]  # pragma: no cover - compiled
    k = offsets.shape[0] - 1
    d = V.shape[0]
    mrows = row_offsets[k]
    if not all_finite(theta) or not all_finite(dtheta) or not all_finite(V) or not all_finite(tau):
        return 1
    nmax = 0
    for c in range(k):
        nmax = max(nmax, offsets[c + 1] - offsets[c])
    prefix = np.empty((N, 4, 4))
    xi = np.empty((N, 6))
    E = np.empty((4, 4))
    mm = np.empty(N)
    hh = np.empty((N, 3))
    JJ = np.empty((N, 3, 3))
    Km = np.empty(N)
    Kh = np.empty((N, 3))
    KJ = np.empty((N, 3, 3))
    A6 = np.empty((N, 6))
    Bw = np.empty((nmax, nmax, 6))
    Qw = np.empty((nmax, nmax, 6))
    dMw = np.empty((nmax, nmax, nmax))
    dummy3 = np.empty((1, 1, 1))
    Mf = np.zeros((N, N))
    Cf = np.zeros((N, N))
    Nf = np.empty(N)
    for c in range(k):
        chain_terms(data, offsets[c], offsets[c + 1], theta, dtheta, grav, True, False, True, True, Mf, dummy3,
                    Cf, Nf, prefix, xi, E, mm, hh, JJ, Km, Kh, KJ, A6, Bw, Qw, dMw)
    n = N + d + mrows
    K = np.zeros((n, n))
    rhs = np.zeros((n, 1))
    for i in range(N):
        s = tau[i] - Nf[i] - damping[i] * dtheta[i]
        for j in range(N):
            K[i, j] = Mf[i, j]
            s -= Cf[i, j] * dtheta[j]
        rhs[i, 0] = s
    V6 = np.zeros(6)
    if planar:
        V6[0], V6[1], V6[5] = V[0], V[1], V[2]
    else:
        for a in range(6):
            V6[a] = V[a]
    Mo = np.empty((d, d))
    Co = np.empty((d, d))
    No = np.empty(d)
    object_terms(V, g_obj, grav, mass, I_o, planar, Mo, Co, No)
    for a in range(d):
        s = -No[a]
        for b in range(d):
            K[N + a, N + b] = Mo[a, b]
            s -= Co[a, b] * V[b]
        rhs[N + a, 0] = s
    Vs = np.empty(6)
    adjoint_apply(g4, V6, Vs)
    g_pc = np.empty((4, 4))
    g_pt = np.empty((4, 4))
    g_f = np.empty((4, 4))
    col = np.empty(6)
    tmp = np.empty(6)
    Vprev = np.empty(6)
    drift = np.zeros(6)
    for c in range(k):
        r0, r1 = offsets[c], offsets[c + 1]
        kin(data, r0, r1, theta, prefix, xi, E)
        matmul4(g4, g_oc[c], g_pc)
        # finger-side contact point for the position residual
        matmul4(prefix[r1 - 1], g_st0[c], g_pt)
        matmul4(g_pt, g_tc[c], g_f)
        for a in range(6):
            Vprev[a] = 0.0
            drift[a] = 0.0
        # J̇_h θ̇ = Ad⁻¹_{g_pc} Σ_j ([V_{j-1}, ξ'_j] − [V^s, ξ'_j]) θ̇_j
        for j in range(r0, r1):
            bracket(Vprev, xi[j], col)
            bracket(Vs, xi[j], tmp)
            for a in range(6):
                drift[a] += (col[a] - tmp[a]) * dtheta[j]
                Vprev[a] += xi[j, a] * dtheta[j]
        adjoint_inv_apply(g_pc, drift, tmp)
        for r in range(row_offsets[c], row_offsets[c + 1]):
            q = comp[r]
            # row of J_h
            Av = 0.0
            for j in range(r0, r1):
                adjoint_inv_apply(g_pc, xi[j], col)
                K[N + d + r, j] = col[q]
                K[j, N + d + r] = col[q]
                Av += col[q] * dtheta[j]
            # row of −Gᵀ
            for a in range(d):
                K[N + d + r, N + a] = -G[a, r]
                K[N + a, N + d + r] = -G[a, r]
                Av -= G[a, r] * V[a]
            c_r = tmp[q] + 2.0 * alpha * Av
            if beta != 0.0 and q < 3:
                # φ_q = R_pcᵀ (p_finger − p_object), component q
                phi = (g_pc[0, q] * (g_f[0, 3] - g_pc[0, 3]) + g_pc[1, q] * (g_f[1, 3] - g_pc[1, 3])
                       + g_pc[2, q] * (g_f[2, 3] - g_pc[2, 3]))
                c_r += beta * beta * phi
            rhs[N + d + r, 0] = -c_r
    piv = np.empty(n, dtype=np.int32)
    ratio = lu_factor(K, piv)
    if not ratio > 1e-14:
        return 2
    lu_solve_mat(K, piv, rhs, False)
    for i in range(N):
        ddtheta[i] = rhs[i, 0]
    for a in range(d):
        dV[a] = rhs[N + a, 0]
    for r in range(mrows):
        f[r] = rhs[N + d + r, 0]
    return 0


@nb.njit(**_opts)
def pose_step(g, V, h, out):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """out = g e^{V̂ h} for a body twist V (6,)."""
    E = np.empty((4, 4))
    exp_twist(V, h, E)
    matmul4(g, E, out)


@nb.njit(**_opts)
def lu_factor_checked(A, piv):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """lu_factor as a callable kernel: returns the pivot ratio."""
    return lu_factor(A, piv)

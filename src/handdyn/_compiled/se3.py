r"""SE(3) on 4×4 homogeneous matrices and 6-vector twists (v, ω) / wrenches (f, τ) (MLS chapter 2).

The exponential of a twist (MLS (2.36)), products of homogeneous matrices, the adjoint and its inverse (MLS (2.58)),
the Lie bracket of twists and its transpose on wrenches, the logarithm of a rotation, the tracking errors of an SE(3)
controller and one step of the object pose. Every function writes into a preallocated ``out``.
"""

from __future__ import annotations

import math

import numpy as np

from .options import INLINE, OPTS, SERIES, nb


@nb.njit(**INLINE)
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
        if th < SERIES:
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


@nb.njit(**INLINE)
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


@nb.njit(**INLINE)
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


@nb.njit(**INLINE)
def adjoint_inv_apply(g: np.ndarray, xi: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover - compiled
    """out = Ad_g⁻¹ ξ = (Rᵀ(v − p × ω), Rᵀ ω)."""
    p0, p1, p2 = g[0, 3], g[1, 3], g[2, 3]
    u0 = xi[0] - (p1 * xi[5] - p2 * xi[4])
    u1 = xi[1] - (p2 * xi[3] - p0 * xi[5])
    u2 = xi[2] - (p0 * xi[4] - p1 * xi[3])
    for i in range(3):
        out[i] = g[0, i] * u0 + g[1, i] * u1 + g[2, i] * u2
        out[3 + i] = g[0, i] * xi[3] + g[1, i] * xi[4] + g[2, i] * xi[5]


@nb.njit(**INLINE)
def bracket(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover - compiled
    """out = [a, b] = ad_a b = (ω_a × v_b + v_a × ω_b, ω_a × ω_b)."""
    out[0] = a[4] * b[2] - a[5] * b[1] + a[1] * b[5] - a[2] * b[4]
    out[1] = a[5] * b[0] - a[3] * b[2] + a[2] * b[3] - a[0] * b[5]
    out[2] = a[3] * b[1] - a[4] * b[0] + a[0] * b[4] - a[1] * b[3]
    out[3] = a[4] * b[5] - a[5] * b[4]
    out[4] = a[5] * b[3] - a[3] * b[5]
    out[5] = a[3] * b[4] - a[4] * b[3]


@nb.njit(**INLINE)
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


@nb.njit(**INLINE)
def dot6(a: np.ndarray, b: np.ndarray) -> float:  # pragma: no cover - compiled
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4] + a[5] * b[5]


@nb.njit(**INLINE)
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


@nb.njit(**OPTS)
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
    if th < SERIES:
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


@nb.njit(**OPTS)
def pose_step(g, V, h, out):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """out = g e^{V̂ h} for a body twist V (6,)."""
    E = np.empty((4, 4))
    exp_twist(V, h, E)
    matmul4(g, E, out)

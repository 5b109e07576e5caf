r"""Open-chain dynamics in POE form (MLS chapter 4): spatial link inertias, composite inertias, the mass matrix
M, its derivatives ∂M/∂θ, the Coriolis matrix C (MLS (4.22)), gravity, and inverse dynamics by recursive
Newton–Euler, for every chain of a :class:`~.packs.ChainPack` at once (formulas: :mod:`handdyn.chains`).

The ``*_batch`` drivers loop over states and write into preallocated arrays; they return a status: 0 ok, 1 a
non-finite joint value. Like those of :mod:`.kinematics` they take the pack's fields they need as separate arrays.
"""

from __future__ import annotations

import numpy as np

from .kinematics import kin, kin_scratch
from .linalg import row_finite
from .options import INLINE, OPTS, nb
from .se3 import ad_transpose_apply, bracket, dot6


@nb.njit(**INLINE)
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


@nb.njit(**INLINE)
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


@nb.njit(**INLINE)
def composite(data, r0, r1, prefix, Km, Kh, KJ):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """Composite spatial inertias K_i = Σ_{k≥i} 𝓜^s_k for rows r0:r1 (each link's inertia written straight into
    its slot, then the next slot's sum added)."""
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


@nb.njit(**INLINE)
def composite_momenta(r0, r1, xi, Km, Kh, KJ, A):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """A[k] = K_k ξ'_k for rows r0:r1."""
    for k in range(r0, r1):
        inertia_apply(Km[k], Kh[k], KJ[k], xi[k], A[k])


@nb.njit(**INLINE)
def mass_block(r0, r1, xi, A, M2):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """The chain's block of M: M_jk = ξ'_j · K_k ξ'_k (j ≤ k), symmetric."""
    for k in range(r0, r1):
        for j in range(r0, k + 1):
            s = dot6(xi[j], A[k])
            M2[j, k] = s
            M2[k, j] = s


@nb.njit(**INLINE)
def gravity_block(r0, r1, xi, Km, Kh, grav, G1):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """The chain's gravity forces: G_j = −ξ'_j · (K_m g, h_K × g) with the composite mass and first moment."""
    g0, g1, g2 = grav[0], grav[1], grav[2]
    for j in range(r0, r1):
        hx0 = Kh[j, 1] * g2 - Kh[j, 2] * g1
        hx1 = Kh[j, 2] * g0 - Kh[j, 0] * g2
        hx2 = Kh[j, 0] * g1 - Kh[j, 1] * g0
        G1[j] = -(Km[j] * (xi[j, 0] * g0 + xi[j, 1] * g1 + xi[j, 2] * g2)
                  + xi[j, 3] * hx0 + xi[j, 4] * hx1 + xi[j, 5] * hx2)


@nb.njit(**INLINE)
def mass_derivatives(r0, r1, xi, Km, Kh, KJ, A, Bw, Qw, dM):  # type: ignore[no-untyped-def]  # pragma: no cover
    """dM[j, k, l] = ∂M_jk/∂θ_l for the chain in rows r0:r1 (local indices), from the brackets [ξ'_j, ξ'_l] (Bw)
    and the composite inertias applied to the twists (Qw)."""
    n = r1 - r0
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


@nb.njit(**INLINE)
def terms_scratch(data, offsets):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """Scratch for :func:`chain_terms` over all rows of a pack: (prefix, xi, E) for the kinematics, the composite
    inertias (Km, Kh, KJ) and momenta A, and (Bw, Qw, dM) sized by the longest chain for ∂M/∂θ."""
    N = data.shape[0]
    nmax = 0
    for c in range(offsets.shape[0] - 1):
        nmax = max(nmax, offsets[c + 1] - offsets[c])
    prefix, xi, E = kin_scratch(N)
    return (prefix, xi, E, np.empty(N), np.empty((N, 3)), np.empty((N, 3, 3)), np.empty((N, 6)),
            np.empty((nmax, nmax, 6)), np.empty((nmax, nmax, 6)), np.empty((nmax, nmax, nmax)))


@nb.njit(**INLINE)
def chain_terms(data, r0, r1, theta, dtheta, grav, want_M, want_dM, want_C, want_G, M2, dM3, C2, G1, scratch
                ):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """M, ∂M/∂θ, C and gravity of the chain in rows r0:r1, written into the (N, N), (N, N, N), (N, N), (N,) blocks
    of this state (``scratch`` from :func:`terms_scratch`). Also leaves the chain's kinematics in prefix and xi."""
    prefix, xi, E, Km, Kh, KJ, A, Bw, Qw, dM = scratch
    n = r1 - r0
    kin(data, r0, r1, theta, prefix, xi, E)
    composite(data, r0, r1, prefix, Km, Kh, KJ)
    composite_momenta(r0, r1, xi, Km, Kh, KJ, A)
    if want_M:
        mass_block(r0, r1, xi, A, M2)
    if want_dM or want_C:
        mass_derivatives(r0, r1, xi, Km, Kh, KJ, A, Bw, Qw, dM)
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
        gravity_block(r0, r1, xi, Km, Kh, grav, G1)


@nb.njit(**OPTS)
def terms_range(data, offsets, grav, thetas, dthetas, want_M, want_dM, want_C, want_G,
                M_out, dM_out, C_out, G_out, lo, hi):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """Block-diagonal M (N, N), ∂M/∂θ (N, N, N) (only the blocks of each chain written), C (N, N) and gravity
    (N,) for the states lo:hi; each only if wanted (the others are not touched). Off-block entries of M and C are
    set 0.
    """
    scratch = terms_scratch(data, offsets)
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
                        want_G, M2, dM3, C2, G1, scratch)
    return 0


@nb.njit(**OPTS)
def mass_gravity_range(data, offsets, grav, thetas, want_M, want_G, M_out, G_out, lo, hi
                       ):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """The M-only / gravity-only fast path of :func:`terms_range` (no ∂M/∂θ scratch, straight-line code)."""
    N = data.shape[0]
    prefix, xi, E = kin_scratch(N)
    Km = np.empty(N)
    Kh = np.empty((N, 3))
    KJ = np.empty((N, 3, 3))
    A = np.empty((N, 6))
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
            composite(data, r0, r1, prefix, Km, Kh, KJ)
            if want_M:
                composite_momenta(r0, r1, xi, Km, Kh, KJ, A)
                mass_block(r0, r1, xi, A, M_out[b])
            if want_G:
                gravity_block(r0, r1, xi, Km, Kh, grav, G_out[b])
    return 0


@nb.njit(**OPTS)
def terms_batch(data, offsets, grav, thetas, dthetas, want_M, want_dM, want_C, want_G, M_out, dM_out, C_out, G_out
                ):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """M, ∂M/∂θ, C and gravity (each only if wanted) over the whole batch, in this thread (data, offsets, grav: the
    rows, offsets and gravity of a :class:`ChainPack`): the fast path :func:`mass_gravity_range` when neither
    ∂M/∂θ nor C is wanted, else :func:`terms_range`."""
    if not want_dM and not want_C:
        return mass_gravity_range(data, offsets, grav, thetas, want_M, want_G, M_out, G_out, 0, thetas.shape[0])
    return terms_range(data, offsets, grav, thetas, dthetas, want_M, want_dM, want_C, want_G, M_out, dM_out, C_out,
                       G_out, 0, thetas.shape[0])


@nb.njit(**OPTS)
def rnea_batch(data, offsets, grav, thetas, dthetas, ddthetas, out):  # type: ignore[no-untyped-def]  # pragma: no cover
    """Spatial recursive Newton–Euler (data, offsets, grav: the rows, offsets and gravity of a :class:`ChainPack`):
    τ_j = ξ'_j · Σ_{i≥j} (𝓜^s_i(V̇_i − (g, 0)) − ad_{V_i}ᵀ 𝓜^s_i V_i), without damping."""
    N = data.shape[0]
    prefix, xi, E = kin_scratch(N)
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

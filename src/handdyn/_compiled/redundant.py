r"""Redundant hands (MLS §6.3 with §6.5): the terms of one control tick of a hand whose J_h (m × N, full row rank,
m ≤ N) has a null space (:func:`redundant_tick_terms`), and the exact condition number of a hand Jacobian from its
finger blocks (:func:`jh_block_singular_values`).

J_h is block diagonal (finger c makes contact c: rows ``row_offsets[c]:row_offsets[c + 1]``, columns
``offsets[c]:offsets[c + 1]``), so :math:`J_hJ_h^T` is block diagonal too, its Cholesky factor and
:math:`J_h^+ = J_h^T(J_hJ_h^T)^{-1}` are assembled from the fingers' blocks, and the singular values of J_h are
those of its blocks :math:`J_c` (the square roots of the eigenvalues of the m_c × m_c blocks
:math:`J_cJ_c^T`, by cyclic Jacobi rotations: a block has m_c ≤ 6 rows).
"""

from __future__ import annotations

import math

import numpy as np

from .hand import finger_terms, hand_jacobian, hand_jacobian_dot, hand_prelude, pose_in_se3
from .linalg import all_finite
from .options import INLINE, OPTS, nb
from .packs import ChainPack, GraspPack
from .se3 import adjoint_inv_apply, bracket, matmul4


@nb.njit(**INLINE)
def sym_eigenvalues(A, w):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """The eigenvalues of a small symmetric matrix A (n ≤ ~8, overwritten) into w, by cyclic Jacobi rotations
    (Golub & Van Loan, Alg. 8.5.3) until the off-diagonal part is below 1e-15 of the diagonal's scale."""
    n = A.shape[0]
    for _sweep in range(60):
        off = 0.0
        diag = 0.0
        for p in range(n):
            diag += A[p, p] * A[p, p]
            for q in range(p + 1, n):
                off += A[p, q] * A[p, q]
        if off <= 1e-30 * diag or off == 0.0:
            break
        for p in range(n - 1):
            for q in range(p + 1, n):
                apq = A[p, q]
                if apq == 0.0:
                    continue
                tau = (A[q, q] - A[p, p]) / (2.0 * apq)
                t = (1.0 if tau >= 0.0 else -1.0) / (abs(tau) + math.sqrt(1.0 + tau * tau))
                c = 1.0 / math.sqrt(1.0 + t * t)
                s = t * c
                for k in range(n):
                    akp, akq = A[k, p], A[k, q]
                    A[k, p] = c * akp - s * akq
                    A[k, q] = s * akp + c * akq
                for k in range(n):
                    apk, aqk = A[p, k], A[q, k]
                    A[p, k] = c * apk - s * aqk
                    A[q, k] = s * apk + c * aqk
    for p in range(n):
        w[p] = A[p, p]


@nb.njit(**OPTS)
def jh_block_singular_values(Jh, row_offsets, offsets, smin, smax):  # type: ignore[no-untyped-def]  # pragma: no cover
    """The smallest and largest singular value of every finger block J_c of a block-diagonal J_h into smin[c],
    smax[c] (a block with more rows than columns has smin 0). The singular values of J_h are those of its blocks,
    so cond(J_h) = max smax / min smin."""
    k = offsets.shape[0] - 1
    for c in range(k):
        r0, r1 = row_offsets[c], row_offsets[c + 1]
        c0, c1 = offsets[c], offsets[c + 1]
        mc = r1 - r0
        if mc == 0:
            smin[c] = np.inf
            smax[c] = 0.0
            continue
        A = np.empty((mc, mc))
        for a in range(mc):
            for b in range(a, mc):
                s = 0.0
                for j in range(c0, c1):
                    s += Jh[r0 + a, j] * Jh[r0 + b, j]
                A[a, b] = s
                A[b, a] = s
        w = np.empty(mc)
        sym_eigenvalues(A, w)
        lo = np.inf
        hi = 0.0
        for a in range(mc):
            lo = min(lo, w[a])
            hi = max(hi, w[a])
        smax[c] = math.sqrt(max(hi, 0.0))
        smin[c] = 0.0 if mc > c1 - c0 else math.sqrt(max(lo, 0.0))


@nb.njit(**INLINE)
def block_cholesky_pinv(Jh, row_offsets, offsets, L, Jp):  # type: ignore[no-untyped-def]  # pragma: no cover
    """J_h⁺ = J_hᵀ(J_hJ_hᵀ)⁻¹ (N, m) from the Cholesky factors L (m, m) of the diagonal blocks J_cJ_cᵀ. Returns
    False if a block is not positive definite (J_h not of full row rank)."""
    k = offsets.shape[0] - 1
    N = Jh.shape[1]
    m = Jh.shape[0]
    for i in range(m):
        for j in range(m):
            L[i, j] = 0.0
        for j in range(N):
            Jp[j, i] = 0.0
    for c in range(k):
        r0, r1 = row_offsets[c], row_offsets[c + 1]
        c0, c1 = offsets[c], offsets[c + 1]
        for a in range(r0, r1):  # Cholesky of the block, column by column
            s = 0.0
            for j in range(c0, c1):
                s += Jh[a, j] * Jh[a, j]
            for q in range(r0, a):
                s -= L[a, q] * L[a, q]
            if not s > 0.0:
                return False
            L[a, a] = math.sqrt(s)
            for b in range(a + 1, r1):
                t = 0.0
                for j in range(c0, c1):
                    t += Jh[b, j] * Jh[a, j]
                for q in range(r0, a):
                    t -= L[b, q] * L[a, q]
                L[b, a] = t / L[a, a]
        # Jp[cols, rows] = J_cᵀ (L Lᵀ)⁻¹: solve (L Lᵀ) Y = J_c for Y (m_c, n_c), Jp = Yᵀ
        for j in range(c0, c1):
            for a in range(r0, r1):
                t = Jh[a, j]
                for q in range(r0, a):
                    t -= L[a, q] * Jp[j, q]
                Jp[j, a] = t / L[a, a]
            for a in range(r1 - 1, r0 - 1, -1):
                t = Jp[j, a]
                for q in range(a + 1, r1):
                    t -= L[q, a] * Jp[j, q]
                Jp[j, a] = t / L[a, a]
    return True


@nb.njit(**INLINE)
def manipulability_gradient(cp, gp, g4, xi, Jp, grad):  # type: ignore[no-untyped-def]  # pragma: no cover
    r"""∂/∂θ_j Σ_c log w_c, w_c = √det(J_cJ_cᵀ) (the manipulability of finger c at its contact, object fixed):
    :math:`\partial\log w_c/\partial\theta_j = \mathrm{tr}(J_c^+\,\partial J_c/\partial\theta_j)`, with column k of
    :math:`\partial J_c/\partial\theta_j` the contact components of :math:`\mathrm{Ad}^{-1}_{g_{pc}}[\xi'_j, \xi'_k]`
    for k > j in the same finger (zero otherwise)."""
    g_pc = np.empty((4, 4))
    br = np.empty(6)
    col = np.empty(6)
    for c in range(cp.offsets.shape[0] - 1):
        c0, c1 = cp.offsets[c], cp.offsets[c + 1]
        matmul4(g4, gp.g_oc[c], g_pc)
        for j in range(c0, c1):
            s = 0.0
            for kk in range(j + 1, c1):
                bracket(xi[j], xi[kk], br)
                adjoint_inv_apply(g_pc, br, col)
                for r in range(gp.row_offsets[c], gp.row_offsets[c + 1]):
                    s += Jp[kk, r] * col[gp.comp[r]]
            grad[j] = s


@nb.njit(**OPTS)
def redundant_tick_terms(chains, grasp, theta, dtheta, g4, g_obj, V, check, out
                         ):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    r"""The terms of one control tick of a redundant hand (handdyn.control, the redundant law), one state.

    ``out`` = (J_h (m, N), L (m, m), J_h⁺ (N, m), θ̇_c (N), J̇_hθ̇_c (m), M_f, C_f, N_f (damping included), M_o,
    C_o, N_o, ∇ Σ_c log w_c (N), σ (2, k): the smallest and largest singular value of each finger block).
    θ̇_c = θ̇ + J_h⁺(GᵀV − J_hθ̇) is the measured θ̇ made consistent with the grasp constraint (its part in
    N(J_h) kept); J̇_h is taken along (θ̇_c, V) and the fingers' terms at (θ, θ̇_c).
    Status: 0 ok, 1 non-finite input, 2 J_h not of full row rank; with ``check``: 3 the object pose is not in
    SE(3), 4 the contact points of finger and object are more than ``atol`` apart.
    """
    cp = ChainPack(*chains)
    gp = GraspPack(*grasp)
    Jh, L, Jp, dth, Jd_dth, Mf, Cf, Nf, Mo, Co, No, grad, sig = out
    N = cp.rows.shape[0]
    m = Jh.shape[0]
    d = V.shape[0]
    if not all_finite(theta) or not all_finite(dtheta) or not all_finite(V) or not all_finite(g_obj):
        return 1
    if check and not pose_in_se3(g4):
        return 3
    scratch, Vs = hand_prelude(cp, gp, theta, g4, g_obj, V, Mo, Co, No)
    prefix, xi = scratch[0], scratch[1]
    status = hand_jacobian(cp, gp, g4, prefix, xi, check, Jh)
    if status:
        return status
    jh_block_singular_values(Jh, gp.row_offsets, cp.offsets, sig[0], sig[1])
    if not block_cholesky_pinv(Jh, gp.row_offsets, cp.offsets, L, Jp):
        return 2
    # θ̇_c = θ̇ + J⁺(GᵀV − Jθ̇)
    res = np.empty(m)
    for r in range(m):
        s = 0.0
        for a in range(d):
            s += gp.G[a, r] * V[a]
        for j in range(N):
            s -= Jh[r, j] * dtheta[j]
        res[r] = s
    for j in range(N):
        s = dtheta[j]
        for r in range(m):
            s += Jp[j, r] * res[r]
        dth[j] = s
    dJh = np.empty((m, N))
    hand_jacobian_dot(cp, gp, g4, xi, Vs, dth, dJh)
    for r in range(m):
        s = 0.0
        for j in range(N):
            s += dJh[r, j] * dth[j]
        Jd_dth[r] = s
    manipulability_gradient(cp, gp, g4, xi, Jp, grad)
    finger_terms(cp, theta, dth, scratch, True, Mf, Cf, Nf)
    return 0


@nb.njit(**OPTS)
def redundant_dynamics_terms(chains, grasp, theta, g4, g_obj, w, vN, K0, H0, check, out
                             ):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    r"""The reduced dynamics of a redundant, manipulable grasp (handdyn.hand, MLS §6.3, method "general") at one
    state, for J_h of full row rank: then :math:`B = (I - J_hJ_h^+)G^T = 0` near the state, H = H₀ and Ḣ = 0, and

    .. math::
        K = (I - P)K_0,\ P = J^+J,\quad \bar K = K(K^TK)^{-1},\quad \bar X = [J^+G^TH_0,\ \bar K],\quad
        \dot\theta = \bar X\nu,\\
        \dot K = -(S + S^T)K_0,\ S = J^+\dot J(I - P),\quad
        \dot J^+ = -J^+\dot JJ^+ + (I - P)\dot J^TJ^{+T}J^+,\quad
        \dot{\bar K} = \dot KW - \bar K(\dot K^TK + K^T\dot K)W,

    :math:`\dot{\bar X} = [\dot J^+G^TH_0,\ \dot{\bar K}]` and M̃, C̃, Ñ as in :mod:`handdyn.hand`.
    ``out`` = (M̃, C̃, Ñ, X̄, dX̄, J_h, J̇_h, K_h, K̇_h, θ̇, V, M_f, C_f, N_f, M_o, C_o, N_o). Status: 0 ok, 1 non-finite
    input, 2 J_h not of full row rank to 1e-9 (use the general NumPy path), 3 pose not in SE(3), 4 contact points
    apart (both with ``check``), 5 the projected basis (I − P)K₀ lost rank.
    """
    cp = ChainPack(*chains)
    gp = GraspPack(*grasp)
    Mt, Ct, Nt, X, dX, Jh, dJh, K, dK, dth, V, Mf, Cf, Nf, Mo, Co, No = out
    N = cp.rows.shape[0]
    m = Jh.shape[0]
    d = H0.shape[0]
    p = H0.shape[1]
    r = K0.shape[1]
    k = cp.offsets.shape[0] - 1
    if not all_finite(theta) or not all_finite(w) or not all_finite(vN) or not all_finite(g_obj):
        return 1
    if check and not pose_in_se3(g4):
        return 3
    for a in range(d):
        s = 0.0
        for b in range(p):
            s += H0[a, b] * w[b]
        V[a] = s
    scratch, Vs = hand_prelude(cp, gp, theta, g4, g_obj, V, Mo, Co, No)
    prefix, xi = scratch[0], scratch[1]
    status = hand_jacobian(cp, gp, g4, prefix, xi, check, Jh)
    if status:
        return status
    smin = np.empty(k)
    smax = np.empty(k)
    jh_block_singular_values(Jh, gp.row_offsets, cp.offsets, smin, smax)
    if not smin.min() > 1e-9 * smax.max():
        return 2
    L = np.empty((m, m))
    Jp = np.empty((N, m))
    if not block_cholesky_pinv(Jh, gp.row_offsets, cp.offsets, L, Jp):
        return 2
    Q = np.eye(N) - Jp @ Jh  # I − P
    K[:, :] = Q @ K0
    KtK = K.T @ K
    ev = np.empty(r)
    A = KtK.copy()
    sym_eigenvalues(A, ev)
    if r and not ev.min() > 1e-8 * ev.max():
        return 5
    W = np.ascontiguousarray(np.linalg.inv(KtK)) if r else np.zeros((0, 0))
    Kbar = K @ W
    X1 = Jp @ (gp.G.T @ H0)
    X[:, :p] = X1
    X[:, p:] = Kbar
    nu = np.empty(p + r)
    nu[:p] = w
    nu[p:] = vN
    dth[:] = X @ nu
    hand_jacobian_dot(cp, gp, g4, xi, Vs, dth, dJh)
    S = Jp @ (dJh @ Q)
    dK[:, :] = -((S + S.T) @ K0)
    dJp = -(Jp @ (dJh @ Jp)) + Q @ (dJh.T @ (Jp.T @ Jp))
    dX[:, :p] = dJp @ (gp.G.T @ H0)
    if r:
        dX[:, p:] = dK @ W - Kbar @ ((dK.T @ K + K.T @ dK) @ W)
    finger_terms(cp, theta, dth, scratch, True, Mf, Cf, Nf)
    Mt[:, :] = X.T @ (Mf @ X)
    Ct[:, :] = X.T @ (Cf @ X + Mf @ dX)
    Nt[:] = X.T @ Nf
    Mt[:p, :p] += H0.T @ (Mo @ H0)
    Ct[:p, :p] += H0.T @ (Co @ H0)
    Nt[:p] += H0.T @ No
    return 0

r"""One small second-order cone QP by a primal-dual interior-point method, and the force-closure margin program
built on it (the single-call path of :mod:`handdyn.grasp`; the batched one is ``grasp._conic._socp_batch``).

:func:`coneqp` solves, in CVXOPT's notation (Vandenberghe, *The CVXOPT linear and quadratic cone program solvers*,
2010, ``coneqp``),

.. math:: \min_x\ \tfrac12 x^T P x + q^T x \quad\text{s.t.}\quad G x + s = h,\quad s \in K,\quad A x = b,

:math:`K = (Q^3)^{n_q} \times \mathbb R^{n_l}_+` (the Q³ blocks first), by the infeasible path-following method
with Nesterov–Todd scaling and Mehrotra's predictor–corrector. The Newton system
:math:`P dx + A^T dy + G^T dz = -r_x`, :math:`A dx = -r_y`, :math:`G dx + ds = -r_z`,
:math:`\lambda \circ (W dz + W^{-T} ds) = b_s` is reduced with :math:`M = W^{-1} G` to
:math:`H dx + A^T dy = -r_x - M^T(W^{-1} r_z + \lambda \backslash b_s)`, :math:`A dx = -r_y`,
:math:`H = P + M^T M`, solved by a Cholesky factorisation of *H* and one of the Schur complement
:math:`S = A H^{-1} A^T` (the structure-exploiting reduction of Boyd and Wegbreit, "Fast computation of optimal
contact forces", IEEE T-RO 2007: the cones are block diagonal, so *H* costs one small product per block). The
start is CVXOPT's: the solution of the Newton system with *W* = I, shifted into the interior.

Requirements: :math:`[P; A; G]` has full column rank and *A* full row rank (so that *H* ≻ 0 and *S* ≻ 0). Status
0: solved (relative residuals ≤ ``tol_feas``, gap ≤ ``tol_gap`` relative to max(1, |cost|)); 1: not converged
within ``max_iter`` steps (among them the infeasible and unbounded programs, which this method does not certify:
the callers then ask Clarabel, whose homogeneous embedding does); 2: a non-finite iterate or a singular *H*.

Kernels whose length is their algorithm: one interior-point iteration is residuals, scaling, factorisation,
predictor, corrector and step, sharing every array, kept as one loop nest.
"""

from __future__ import annotations

import math

import numpy as np

from .linalg import chol_factor, chol_solve_factored, householder_step, upper_fro2, upper_inv_fro2
from .options import INLINE, OPTS, nb
from .soc import nt_block, soc_step, w_block, winv_block


# ------------------------------------------------------------------------------------------ Q³ cones (.soc)
@nb.njit(**INLINE)
def _step_to_boundary(u, d, nq, R):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """Largest α ≥ 0 with u + α d in K (u interior)."""
    a = math.inf
    for j in range(nq):
        o = 3 * j
        a = min(a, soc_step(u[o], u[o + 1], u[o + 2], d[o], d[o + 1], d[o + 2]))
    for r in range(3 * nq, R):
        if d[r] < 0:
            a = min(a, -u[r] / d[r])
    return a


@nb.njit(**INLINE)
def _interior_shift(u, nq, R):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """CVXOPT's start: t = max over blocks of −λ_min(u); if t ≥ −1e-8 max(1, ‖u‖), u += (1 + t) e."""
    t = -math.inf
    nrm = 0.0
    for r in range(R):
        nrm += u[r] * u[r]
    for j in range(nq):
        o = 3 * j
        t = max(t, math.sqrt(u[o + 1] ** 2 + u[o + 2] ** 2) - u[o])
    for r in range(3 * nq, R):
        t = max(t, -u[r])
    if t >= -1e-8 * max(1.0, math.sqrt(nrm)):
        for j in range(nq):
            u[3 * j] += 1.0 + t
        for r in range(3 * nq, R):
            u[r] += 1.0 + t


@nb.njit(**INLINE)
def _kkt_factor(P, A, Mw, H, L, Y, S, Ls):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """H = P + MᵀM and its factor L; Y = H⁻¹Aᵀ; S = A Y and its factor Ls. False if H or S is not PD."""
    R, n = Mw.shape
    p = A.shape[0]
    for i in range(n):
        for j in range(i + 1):
            t = P[i, j]
            for r in range(R):
                t += Mw[r, i] * Mw[r, j]
            H[i, j] = t
            H[j, i] = t
    if not chol_factor(H, L):
        return False
    col = np.empty(n)
    for a in range(p):
        for i in range(n):
            col[i] = A[a, i]
        chol_solve_factored(L, col, col)
        for i in range(n):
            Y[i, a] = col[i]
    for a in range(p):
        for c in range(a + 1):
            t = 0.0
            for i in range(n):
                t += A[a, i] * Y[i, c]
            S[a, c] = t
            S[c, a] = t
    return p == 0 or chol_factor(S, Ls)


@nb.njit(**INLINE)
def _kkt_solve(A, L, Y, Ls, r1, r2, dx, dy):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """H dx + Aᵀ dy = r1, A dx = r2 from the factors: dx = H⁻¹r1 − Y dy, S dy = A H⁻¹ r1 − r2."""
    n = dx.shape[0]
    p = dy.shape[0]
    chol_solve_factored(L, r1, dx)
    for a in range(p):
        t = -r2[a]
        for i in range(n):
            t += A[a, i] * dx[i]
        dy[a] = t
    if p:
        chol_solve_factored(Ls, dy, dy)
    for i in range(n):
        t = dx[i]
        for a in range(p):
            t -= Y[i, a] * dy[a]
        dx[i] = t


@nb.njit(**OPTS)
def coneqp(P, q, A, b, G, h, nq, tol_gap, tol_feas, max_iter, x, y, z, s):  # type: ignore[no-untyped-def]  # pragma: no cover
    """The cone QP of the module docstring; writes the solution into x (n), y (p), z, s (R); returns
    (status, iterations).

    Long by design, its length is its algorithm (start; then per iteration: residuals and stopping test, NT
    scaling, factorisation, predictor and corrector, step)."""
    n = P.shape[0]
    p = A.shape[0]
    R = G.shape[0]
    nq3 = 3 * nq
    deg = nq + (R - nq3)
    Mw = np.empty((R, n))
    H = np.empty((n, n))
    L = np.zeros((n, n))
    Y = np.empty((n, p))
    S = np.empty((p, p))
    Ls = np.zeros((p, p))
    v = np.ones(R)  # NT scaling: Q³ rows v, linear rows sqrt(s/z)
    ie = np.ones(max(nq, 1))
    lam = np.empty(R)
    rx = np.empty(n)
    ry = np.empty(p)
    rz = np.empty(R)
    r1 = np.empty(n)
    r2 = np.empty(p)
    dx = np.empty(n)
    dy = np.empty(p)
    bs = np.empty(R)
    qd = np.empty(R)
    t1 = np.empty(R)
    wdz = np.empty(R)
    dz = np.empty(R)
    ds = np.empty(R)
    wdz_a = np.empty(R)
    wds_a = np.empty(R)
    # ---- start (W = I): [P Aᵀ Gᵀ; A 0 0; G 0 −I] (x, y, z) = (−q, b, h), s = −z, both shifted into K
    for r in range(R):
        for i in range(n):
            Mw[r, i] = G[r, i]
    if not _kkt_factor(P, A, Mw, H, L, Y, S, Ls):
        return 2, 0
    for i in range(n):
        t = -q[i]
        for r in range(R):
            t += G[r, i] * h[r]
        r1[i] = t
    _kkt_solve(A, L, Y, Ls, r1, b, x, y)
    for r in range(R):
        t = -h[r]
        for i in range(n):
            t += G[r, i] * x[i]
        z[r] = t  # G x − h = z  (the W = I system), s = h − G x
        s[r] = -t
    _interior_shift(s, nq, R)
    _interior_shift(z, nq, R)
    bn = 0.0
    for a in range(p):
        bn += b[a] * b[a]
    for r in range(R):
        bn += h[r] * h[r]
    bn = max(1.0, math.sqrt(bn))
    qn = 0.0
    for i in range(n):
        qn += q[i] * q[i]
    qn = max(1.0, math.sqrt(qn))
    for it in range(max_iter + 1):
        # ---- residuals rx = P x + q + Aᵀy + Gᵀz, ry = A x − b, rz = G x + s − h; the stopping test
        pres = 0.0
        dres = 0.0
        gap = 0.0
        cost = 0.0
        for i in range(n):
            t = q[i]
            for j in range(n):
                t += P[i, j] * x[j]
            cost += x[i] * (0.5 * (t - q[i]) + q[i])
            for a in range(p):
                t += A[a, i] * y[a]
            for r in range(R):
                t += G[r, i] * z[r]
            rx[i] = t
            dres += t * t
        for a in range(p):
            t = -b[a]
            for i in range(n):
                t += A[a, i] * x[i]
            ry[a] = t
            pres += t * t
        for r in range(R):
            t = s[r] - h[r]
            for i in range(n):
                t += G[r, i] * x[i]
            rz[r] = t
            pres += t * t
            gap += s[r] * z[r]
        pres = math.sqrt(pres) / bn
        dres = math.sqrt(dres) / qn
        if not (math.isfinite(pres) and math.isfinite(dres) and math.isfinite(gap)):
            return 2, it
        gr = gap / max(1.0, abs(cost))
        if (pres <= tol_feas and dres <= tol_feas and gr <= tol_gap) or (
            gr <= 1e-3 * tol_gap and pres <= 100 * tol_feas and dres <= 100 * tol_feas
        ):
            return 0, it
        if it == max_iter:
            break
        mu = gap / deg
        # ---- Nesterov–Todd scaling, λ = W z, M = W⁻¹ G
        for j in range(nq):
            o = 3 * j
            v0, v1, v2, e = nt_block(s[o], s[o + 1], s[o + 2], z[o], z[o + 1], z[o + 2])
            v[o], v[o + 1], v[o + 2] = v0, v1, v2
            ie[j] = 1.0 / e
            lam[o], lam[o + 1], lam[o + 2] = w_block(v0, v1, v2, e, z[o], z[o + 1], z[o + 2])
            for i in range(n):
                Mw[o, i], Mw[o + 1, i], Mw[o + 2, i] = winv_block(v0, v1, v2, 1.0 / e, G[o, i], G[o + 1, i],
                                                                   G[o + 2, i])
        for r in range(nq3, R):
            v[r] = math.sqrt(s[r] / z[r])
            lam[r] = math.sqrt(s[r] * z[r])
            for i in range(n):
                Mw[r, i] = G[r, i] / v[r]
        if not _kkt_factor(P, A, Mw, H, L, Y, S, Ls):
            return 2, it
        for a in range(p):
            r2[a] = -ry[a]
        sigma = 0.0
        alpha = 0.0
        for phase in range(2):
            # bs: −λ∘λ (predictor), −λ∘λ − (W⁻ᵀds_a)∘(W dz_a) + σμe (corrector); qd = λ \ bs
            for j in range(nq):
                o = 3 * j
                l0, l1, l2 = lam[o], lam[o + 1], lam[o + 2]
                c0, c1, c2 = l0 * l0 + l1 * l1 + l2 * l2, 2.0 * l0 * l1, 2.0 * l0 * l2
                if phase == 1:
                    a0, a1, a2 = wds_a[o], wds_a[o + 1], wds_a[o + 2]
                    d0, d1, d2 = wdz_a[o], wdz_a[o + 1], wdz_a[o + 2]
                    c0 += a0 * d0 + a1 * d1 + a2 * d2 - sigma * mu
                    c1 += a0 * d1 + d0 * a1
                    c2 += a0 * d2 + d0 * a2
                bs[o], bs[o + 1], bs[o + 2] = -c0, -c1, -c2
                det = (l0 * l0 - l1 * l1 - l2 * l2)
                q0 = (l0 * bs[o] - l1 * bs[o + 1] - l2 * bs[o + 2]) / det
                qd[o], qd[o + 1], qd[o + 2] = q0, (bs[o + 1] - q0 * l1) / l0, (bs[o + 2] - q0 * l2) / l0
            for r in range(nq3, R):
                c0 = lam[r] * lam[r]
                if phase == 1:
                    c0 += wds_a[r] * wdz_a[r] - sigma * mu
                bs[r] = -c0
                qd[r] = bs[r] / lam[r]
            # t1 = W⁻¹ rz + qd;  H dx + Aᵀdy = −rx − Mᵀ t1, A dx = −ry
            for j in range(nq):
                o = 3 * j
                a0, a1, a2 = winv_block(v[o], v[o + 1], v[o + 2], ie[j], rz[o], rz[o + 1], rz[o + 2])
                t1[o], t1[o + 1], t1[o + 2] = a0 + qd[o], a1 + qd[o + 1], a2 + qd[o + 2]
            for r in range(nq3, R):
                t1[r] = rz[r] / v[r] + qd[r]
            for i in range(n):
                t = -rx[i]
                for r in range(R):
                    t -= Mw[r, i] * t1[r]
                r1[i] = t
            _kkt_solve(A, L, Y, Ls, r1, r2, dx, dy)
            # W dz = M dx + t1 − ... : from G dx − WᵀW dz = −rz − Wᵀqd:  W dz = M dx + W⁻¹ rz + qd = M dx + t1
            for r in range(R):
                t = t1[r]
                for i in range(n):
                    t += Mw[r, i] * dx[i]
                wdz[r] = t
            # W⁻ᵀ ds = qd − W dz; dz = W⁻¹ (W dz); ds = W (W⁻ᵀ ds)
            for j in range(nq):
                o = 3 * j
                dz[o], dz[o + 1], dz[o + 2] = winv_block(v[o], v[o + 1], v[o + 2], ie[j], wdz[o], wdz[o + 1],
                                                          wdz[o + 2])
                u0, u1, u2 = qd[o] - wdz[o], qd[o + 1] - wdz[o + 1], qd[o + 2] - wdz[o + 2]
                if phase == 0:
                    wds_a[o], wds_a[o + 1], wds_a[o + 2] = u0, u1, u2
                ds[o], ds[o + 1], ds[o + 2] = w_block(v[o], v[o + 1], v[o + 2], 1.0 / ie[j], u0, u1, u2)
            for r in range(nq3, R):
                dz[r] = wdz[r] / v[r]
                u0 = qd[r] - wdz[r]
                if phase == 0:
                    wds_a[r] = u0
                ds[r] = u0 * v[r]
            a_max = min(_step_to_boundary(s, ds, nq, R), _step_to_boundary(z, dz, nq, R))
            if phase == 0:
                for r in range(R):
                    wdz_a[r] = wdz[r]
                al = min(1.0, a_max)
                ga = 0.0
                for r in range(R):
                    ga += (s[r] + al * ds[r]) * (z[r] + al * dz[r])
                sg = min(max(ga / max(gap, 1e-300), 0.0), 1.0)
                sigma = sg * sg * sg
            else:
                alpha = min(1.0, 0.99 * a_max)
        # ---- the step, halved while rounding leaves the interior
        for _k in range(30):
            inside = True
            for j in range(nq):
                o = 3 * j
                for u, d in ((s, ds), (z, dz)):
                    u0 = u[o] + alpha * d[o]
                    u1 = u[o + 1] + alpha * d[o + 1]
                    u2 = u[o + 2] + alpha * d[o + 2]
                    if not u0 > math.sqrt(u1 * u1 + u2 * u2):
                        inside = False
            for r in range(nq3, R):
                if not (s[r] + alpha * ds[r] > 0 and z[r] + alpha * dz[r] > 0):
                    inside = False
            if inside:
                break
            alpha *= 0.5
        for i in range(n):
            x[i] += alpha * dx[i]
        for a in range(p):
            y[a] += alpha * dy[a]
        for r in range(R):
            s[r] += alpha * ds[r]
            z[r] += alpha * dz[r]
    return 1, max_iter


@nb.njit(**INLINE)
def _null_space_qr(G, rtol, N):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """An orthonormal basis N (m, m − p) of N(G) for G (p, m) of full row rank, from the Householder QR
    Gᵀ = Q R (N = the last m − p columns of Q). Returns False unless σ_min(G) > 2 rtol σ_max(G) for certain, by
    the bound σ_min/σ_max ≥ 1/(‖R⁻¹‖_F ‖R‖_F) (``grasp._conic._rank``); the caller then uses the SVD."""
    p, m = G.shape
    A = np.empty((m, p))
    for i in range(m):
        for j in range(p):
            A[i, j] = G[j, i]
    U = np.zeros((m, p))  # the reflectors' vectors u_j (zero above row j)
    beta = np.zeros(p)
    for j in range(p):
        if not householder_step(A, j, U, beta):
            return False
    fro = math.sqrt(upper_fro2(A, p))
    inv = upper_inv_fro2(A, p, np.empty((p, p)))
    if not 1.0 / (math.sqrt(inv) * fro) > 2.0 * rtol:
        return False
    for c in range(m - p):  # N[:, c] = H_0 ... H_{p-1} e_{p+c}
        for i in range(m):
            N[i, c] = 1.0 if i == p + c else 0.0
        for j in range(p - 1, -1, -1):
            t = 0.0
            for i in range(j, m):
                t += U[i, j] * N[i, c]
            t *= beta[j]
            for i in range(j, m):
                N[i, c] -= t * U[i, j]
    return True


@nb.njit(**OPTS)
def fc_margin(G, Phi, e, nq, k, rtol, f):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    r"""The force-closure margin program of one grasp without rigid contacts (``handdyn.grasp.force_closure``):
    max t s.t. G f = 0, eᵀf = 1, Φ(f − t e) ∈ K, over f = f0 + N_P y in an orthonormal basis of N(G) (so that
    G f = 0 holds to rounding), by :func:`coneqp`. Writes f; returns (rank of G, status, t), status 0 solved,
    3 no internal force with positive normal sum (t = −inf), 4 G not certainly of full row rank (rank −1: the
    caller decides it with the singular values), else :func:`coneqp`'s.

    G (p, m); Φ (R, m) with the Q³ blocks first; e (m,) the interior direction; k the contacts; rtol the rank
    threshold (σ > rtol σ_max)."""
    p, m = G.shape
    R = Phi.shape[0]
    d = m - p
    if d <= 0:
        return -1, 4, -math.inf
    N = np.empty((m, d))
    if not _null_space_qr(G, rtol, N):
        return -1, 4, -math.inf
    r = p
    a = np.zeros(d)  # a = Nᵀ e
    for j in range(d):
        t = 0.0
        for i in range(m):
            t += N[i, j] * e[i]
        a[j] = t
    na = math.sqrt(np.sum(a * a))
    if na <= 1e-12 * math.sqrt(k):
        return r, 3, -math.inf
    # f0 = N a / |a|², N_P = N C with C (d, d−1) the complement of u = a/|a| (Householder: I − 2wwᵀ/wᵀw)
    u = a / na
    w = u.copy()
    w[0] += 1.0 if u[0] >= 0 else -1.0
    ww = np.sum(w * w)
    C = np.zeros((d, d - 1))
    for i in range(d):
        for j in range(1, d):
            C[i, j - 1] = (1.0 if i == j else 0.0) - 2.0 * w[i] * w[j] / ww
    f0 = np.zeros(m)
    NP = np.zeros((m, d - 1))
    for i in range(m):
        t = 0.0
        for j in range(d):
            t += N[i, j] * a[j]
        f0[i] = t / (na * na)
        for c in range(d - 1):
            t = 0.0
            for j in range(d):
                t += N[i, j] * C[j, c]
            NP[i, c] = t
    # x = (y, t): Gc x + s = h with s = Φ (f0 + N_P y − t e): Gc = [−Φ N_P, Φ e], h = Φ f0; min −t
    Gc = np.zeros((R, d))
    h = np.zeros(R)
    for row in range(R):
        pe = 0.0
        pf = 0.0
        for i in range(m):
            pe += Phi[row, i] * e[i]
            pf += Phi[row, i] * f0[i]
        h[row] = pf
        Gc[row, d - 1] = pe
        for c in range(d - 1):
            t = 0.0
            for i in range(m):
                t += Phi[row, i] * NP[i, c]
            Gc[row, c] = -t
    P = np.zeros((d, d))
    q = np.zeros(d)
    q[d - 1] = -1.0
    x = np.zeros(d)
    y = np.zeros(0)
    z = np.zeros(R)
    s = np.zeros(R)
    status, _ = coneqp(P, q, np.zeros((0, d)), np.zeros(0), Gc, h, nq, 1e-10, 1e-10, 60, x, y, z, s)
    for i in range(m):
        t = f0[i]
        for c in range(d - 1):
            t += NP[i, c] * x[c]
        f[i] = t
    return r, status, x[d - 1]

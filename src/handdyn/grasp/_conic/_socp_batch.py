r"""A compiled primal-dual interior-point method for many small second-order cone programs (private).

Solves, for every item *b* of a batch (compiled with Numba, several items side by side in vector lanes),

.. math:: \min_x\ c_b^T x \quad\text{s.t.}\quad s = h_b + F_b x \in K = (Q^3)^{n_q} \times \mathbb R^{n_l}_+ ,

whose dual is :math:`\max -h^T z` s.t. :math:`F^T z = c`, :math:`z \in K`. The method is the standard infeasible
primal-dual path-following algorithm with Nesterov–Todd scaling and Mehrotra's predictor–corrector, as in
Vandenberghe, *The CVXOPT linear and quadratic cone program solvers* (2010) (``coneqp`` without a quadratic term
and without equality constraints; in its notation :math:`G = -F`). Every item stops on its own when its residuals
and duality gap are below the tolerances; items that do not converge are reported, so that the caller can solve
them another way.

One iteration, with :math:`r_x = F^T z - c`, :math:`r_z = s - h - F x`, the scaling *W* (Q³ blocks
:math:`W = \eta\,(2 v v^T - J)`, :math:`W^{-1} = (2 a a^T - J)/\eta`, :math:`a = J v`, where :math:`w = v^2`
(Jordan square) is the normalised NT point of the block, :math:`\eta = (\|s\|_J / \|z\|_J)^{1/2}`; linear rows
:math:`W = \sqrt{s/z}`) and :math:`\lambda = W z = W^{-T} s`: the Newton system
:math:`-F^T dz = b_x`, :math:`-F dx + ds = b_z`, :math:`\lambda \circ (W dz + W^{-1} ds) = b_s` is reduced to
:math:`(M^T M)\,dx = b_x - M^T (W^{-1} b_z - \lambda \backslash b_s)`, :math:`M = W^{-1} F`, solved by a Cholesky
factorisation that is computed once and used for the affine predictor (:math:`b_s = -\lambda\circ\lambda`) and the
Mehrotra corrector (:math:`b_s = -\lambda\circ\lambda - (W^{-1}ds_a)\circ(W dz_a) + \sigma\mu e`,
:math:`\sigma = (\text{gap}_a/\text{gap})^3`); the step is 0.99 of the largest one that keeps *s* and *z* in the
interior of *K* (at most 1), halved while rounding puts a block on the boundary.

Requirements (the callers' problems satisfy them): each :math:`F_b` has full column rank, the primal is strictly
feasible at the given ``x0`` and its optimal set is bounded.

Layout: ``LANES`` items are solved side by side with the lane axis last, so that every inner loop runs over the
lanes and is vectorised by the compiler (per lane the arithmetic is the same, in the same order, as for one item
alone, so results do not depend on the vector width); a lane whose item stops takes the next item at once. 64
lanes: the compiler fully unrolls shorter loops and then cannot vectorise them (it cannot prove that the arrays do
not alias), longer ones spill out of the L1 cache.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numba as nb
import numpy as np

from ..._validation import FloatArray

_opts: dict[str, Any] = {"cache": True, "nogil": True, "fastmath": False, "error_model": "numpy"}
_inline: dict[str, Any] = {**_opts, "inline": "always"}


class BatchResult(NamedTuple):
    x: FloatArray  # (B, n)
    converged: np.ndarray  # (B,) bool
    iterations: np.ndarray  # (B,) Newton steps taken by every item


# ------------------------------------------------------------------------------ Q³ block algebra
# The helpers take and return scalars only: array arguments of compiled helpers cost reference-count atomics in
# the inner loop. A block u = (u0, u1, u2) ∈ Q³ means ‖(u1, u2)‖ ≤ u0; J = diag(1, −1, −1).
@nb.njit(**_inline)
def _jnorm(u0: float, u1: float, u2: float) -> float:  # pragma: no cover - compiled
    """sqrt(uᵀJu) = sqrt(u₀² − ‖ū‖²), as a product to keep relative accuracy near the boundary."""
    nu = math.sqrt(u1 * u1 + u2 * u2)
    return math.sqrt((u0 - nu) * (u0 + nu))


@nb.njit(**_inline)
def _w_block(v0, v1, v2, e, u0, u1, u2):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """W u = η (2 v vᵀ − J) u."""
    t = 2.0 * e * (v0 * u0 + v1 * u1 + v2 * u2)
    return v0 * t - e * u0, v1 * t + e * u1, v2 * t + e * u2


@nb.njit(**_inline)
def _winv_block(v0, v1, v2, ie, u0, u1, u2):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """W⁻¹ u = (2 a aᵀ − J) u / η with a = J v, given ie = 1/η."""
    t = 2.0 * ie * (v0 * u0 - v1 * u1 - v2 * u2)
    return v0 * t - ie * u0, -v1 * t + ie * u1, -v2 * t + ie * u2


@nb.njit(**_inline)
def _jmul_block(x0, x1, x2, y0, y1, y2):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """Jordan product x ∘ y = (xᵀy, x₀ȳ + y₀x̄)."""
    return x0 * y0 + x1 * y1 + x2 * y2, x0 * y1 + y0 * x1, x0 * y2 + y0 * x2


@nb.njit(**_inline)
def _jdiv_block(l0, l1, l2, idet, il0, d0, d1, d2):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """q with λ ∘ q = d, λ in the interior: q0 = (l0 d0 − l1 d1 − l2 d2) / det λ, q_i = (d_i − q0 l_i) / l0,
    given idet = 1/det λ = 1/(l0² − l1² − l2²) and il0 = 1/l0."""
    q0 = (l0 * d0 - l1 * d1 - l2 * d2) * idet
    return q0, (d1 - q0 * l1) * il0, (d2 - q0 * l2) * il0


@nb.njit(**_inline)
def _soc_step(u0, u1, u2, d0, d1, d2):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """Largest α ≥ 0 with u + α d in Q³, for u in its interior (inf if unbounded).

    The smallest positive root of (u + αd)ᵀJ(u + αd) = aα² + 2bα + c (c > 0): c/(√(b² − ac) − b) when b < 0
    (any a), (b + √(b² − ac))/(−a) when b ≥ 0 and a < 0, none otherwise; both forms without cancellation.
    Branch-free (both quotients are formed), so that it vectorises across lanes.
    """
    nu = math.sqrt(u1 * u1 + u2 * u2)
    c = (u0 - nu) * (u0 + nu)
    a = d0 * d0 - d1 * d1 - d2 * d2
    b = u0 * d0 - u1 * d1 - u2 * d2
    sq = math.sqrt(max(b * b - a * c, 0.0))
    r1 = c / (sq - b)
    r2 = (b + sq) / (-a)
    return r1 if b < 0 else (r2 if a < 0 else math.inf)


# ------------------------------------------------------------------------------ the batch
LANES = 64  # items solved side by side; every inner loop runs over the lanes, which the compiler vectorises


@nb.njit(**_opts)
def _solve_kernel(c, F, h, nq, x0, tol_gap, tol_feas, max_iter, x_out, conv_out, it_out):  # type: ignore[no-untyped-def]  # pragma: no cover
    """The batch (module docstring), LANES items at a time with the lane axis last; a lane whose item stops
    (converged, failed or out of steps) is refilled with the next item at once.

    A compiled kernel whose length is its algorithm (one interior-point iteration: residuals and stopping tests,
    NT scaling, Cholesky factorisation, predictor, corrector, step length): it stays one function, so that no array
    crosses a call (each would cost reference-count atomics in the inner loops; the Q³ block helpers above take
    scalars only for that reason)."""
    B, R, n = F.shape
    nq3 = 3 * nq
    nu_deg = nq + (R - nq3)
    # lane data and state (idle lanes: item = −1, excluded from every test; their values are never used)
    Fl = np.zeros((R, n, LANES))
    hl = np.zeros((R, LANES))
    cl = np.zeros((n, LANES))
    hn = np.ones(LANES)
    cn = np.ones(LANES)
    item = np.full(LANES, -1, dtype=np.int64)
    steps = np.zeros(LANES, dtype=np.int64)
    x = np.zeros((n, LANES))
    sz = np.zeros((2, R, LANES))  # s and z (and below their steps) stacked as rows 0 and 1
    sz_new = np.zeros((2, R, LANES))
    dsz = np.zeros((2, R, LANES))
    # work arrays
    rx = np.zeros((n, LANES))
    bz = np.zeros((R, LANES))  # −(s − h − F x)
    gap = np.zeros(LANES)
    fx2 = np.zeros(LANES)
    fz2 = np.zeros(LANES)
    cx = np.zeros(LANES)
    v = np.ones((R, LANES))  # NT scaling: Q³ rows v, linear rows sqrt(s/z)
    iv = np.ones((R, LANES))  # linear rows: 1/v
    ie = np.ones((max(nq, 1), LANES))  # 1/η of the Q³ blocks
    lam = np.zeros((R, LANES))
    ilam = np.ones((R, LANES))  # Q³ blocks: 1/det λ and 1/λ0 (rows 0, 1); linear rows: 1/λ
    ll2 = np.zeros((R, LANES))
    Mp = np.zeros((R, n, LANES))
    L = np.zeros((n, n, LANES))
    ld = np.ones((n, LANES))  # 1 / L[j, j]
    bs = np.zeros((R, LANES))
    q = np.zeros((R, LANES))
    rt = np.zeros((R, LANES))
    dx = np.zeros((n, LANES))
    Fdx = np.zeros((R, LANES))
    Wdz = np.zeros((R, LANES))
    wids = np.zeros((R, LANES))  # W⁻¹ ds
    Wdz_a = np.zeros((R, LANES))
    wids_a = np.zeros((R, LANES))
    mu = np.zeros(LANES)
    sigma = np.zeros(LANES)
    a_max = np.zeros(LANES)
    alpha = np.zeros(LANES)
    acc = np.zeros(LANES)
    floor = np.zeros(LANES)
    inside = np.zeros(LANES)
    nxt = 0
    while True:
        # ---- residuals rx = Fᵀz − c, rz = s − h − F x and the stopping tests; refill the lanes that stopped
        while True:
            for i in range(n):
                for ln in range(LANES):
                    rx[i, ln] = -cl[i, ln]
            for r in range(R):
                for i in range(n):
                    for ln in range(LANES):
                        rx[i, ln] += Fl[r, i, ln] * sz[1, r, ln]
            for ln in range(LANES):
                fx2[ln] = 0.0
                fz2[ln] = 0.0
                cx[ln] = 0.0
                gap[ln] = 0.0
            for i in range(n):
                for ln in range(LANES):
                    fx2[ln] += rx[i, ln] * rx[i, ln]
                    cx[ln] += cl[i, ln] * x[i, ln]
            for r in range(R):
                for ln in range(LANES):
                    bz[r, ln] = hl[r, ln] - sz[0, r, ln]
                for i in range(n):
                    for ln in range(LANES):
                        bz[r, ln] += Fl[r, i, ln] * x[i, ln]
                for ln in range(LANES):
                    fz2[ln] += bz[r, ln] * bz[r, ln]
                    gap[ln] += sz[0, r, ln] * sz[1, r, ln]
            refilled = False
            for ln in range(LANES):
                if item[ln] >= 0:
                    fx = math.sqrt(fx2[ln]) / cn[ln]
                    fz = math.sqrt(fz2[ln]) / hn[ln]
                    gr = gap[ln] / max(1.0, abs(cx[ln]))
                    conv = (fx <= tol_feas and fz <= tol_feas and gr <= tol_gap) or (
                        gr <= 1e-3 * tol_gap and fx <= 100 * tol_feas and fz <= 100 * tol_feas
                    )
                    failed = not (math.isfinite(gap[ln]) and math.isfinite(fx) and math.isfinite(fz))
                    if conv or failed or steps[ln] >= max_iter:
                        b = item[ln]
                        for i in range(n):
                            x_out[b, i] = x[i, ln]
                        conv_out[b] = conv
                        it_out[b] = steps[ln]
                        item[ln] = -1
                if item[ln] < 0 and nxt < B:  # load the next item: x = x0, s = h + F x0, z = e
                    b = nxt
                    nxt += 1
                    item[ln] = b
                    steps[ln] = 0
                    t = 0.0
                    for i in range(n):
                        cl[i, ln] = c[b, i]
                        t += c[b, i] * c[b, i]
                        x[i, ln] = x0[b, i]
                    cn[ln] = max(1.0, math.sqrt(t))
                    t = 0.0
                    for r in range(R):
                        hl[r, ln] = h[b, r]
                        t += h[b, r] * h[b, r]
                        si = h[b, r]
                        for i in range(n):
                            Fl[r, i, ln] = F[b, r, i]
                            si += F[b, r, i] * x0[b, i]
                        sz[0, r, ln] = si
                        sz[1, r, ln] = 1.0 if (r >= nq3 or r % 3 == 0) else 0.0
                    hn[ln] = max(1.0, math.sqrt(t))
                    refilled = True
            if not refilled:
                break
        active = False
        for ln in range(LANES):
            if item[ln] >= 0:
                active = True
        if not active:
            break
        # ---- Nesterov-Todd scaling and lam = W z
        for ln in range(LANES):
            mu[ln] = gap[ln] / nu_deg
        for j in range(nq):
            o = 3 * j
            for ln in range(LANES):
                s0, s1, s2 = sz[0, o, ln], sz[0, o + 1, ln], sz[0, o + 2, ln]
                z0, z1, z2 = sz[1, o, ln], sz[1, o + 1, ln], sz[1, o + 2, ln]
                sn = _jnorm(s0, s1, s2)
                zn = _jnorm(z0, z1, z2)
                s0, s1, s2 = s0 / sn, s1 / sn, s2 / sn
                z0, z1, z2 = z0 / zn, z1 / zn, z2 / zn
                g2 = 2.0 * math.sqrt(0.5 * (1.0 + s0 * z0 + s1 * z1 + s2 * z2))
                w0 = (s0 + z0) / g2 + 1.0  # the normalised NT point w (wᵀJw = 1), plus e ...
                sq = math.sqrt(2.0 * w0)
                v0 = w0 / sq  # ... and its square root v = (w + e) / sqrt(2 (w0 + 1))
                v1 = (s1 - z1) / g2 / sq
                v2 = (s2 - z2) / g2 / sq
                e = math.sqrt(sn / zn)
                v[o, ln], v[o + 1, ln], v[o + 2, ln] = v0, v1, v2
                ie[j, ln] = 1.0 / e
                l0, l1, l2 = _w_block(v0, v1, v2, e, sz[1, o, ln], sz[1, o + 1, ln], sz[1, o + 2, ln])
                lam[o, ln], lam[o + 1, ln], lam[o + 2, ln] = l0, l1, l2
                nl = math.sqrt(l1 * l1 + l2 * l2)
                ilam[o, ln] = 1.0 / ((l0 - nl) * (l0 + nl))
                ilam[o + 1, ln] = 1.0 / l0
                ll2[o, ln], ll2[o + 1, ln], ll2[o + 2, ln] = _jmul_block(l0, l1, l2, l0, l1, l2)
        for r in range(nq3, R):
            for ln in range(LANES):
                v[r, ln] = math.sqrt(sz[0, r, ln] / sz[1, r, ln])
                iv[r, ln] = 1.0 / v[r, ln]
                lam[r, ln] = v[r, ln] * sz[1, r, ln]
                ilam[r, ln] = 1.0 / lam[r, ln]
                ll2[r, ln] = lam[r, ln] * lam[r, ln]
        # ---- M = W^{-1} F and the Cholesky factor of H = MᵀM (lower triangle of L; a pivot that rounding made
        # non-positive is clamped to a tiny positive value)
        for j in range(nq):
            o = 3 * j
            for i in range(n):
                for ln in range(LANES):
                    Mp[o, i, ln], Mp[o + 1, i, ln], Mp[o + 2, i, ln] = _winv_block(
                        v[o, ln],
                        v[o + 1, ln],
                        v[o + 2, ln],
                        ie[j, ln],
                        Fl[o, i, ln],
                        Fl[o + 1, i, ln],
                        Fl[o + 2, i, ln],
                    )
        for r in range(nq3, R):
            for i in range(n):
                for ln in range(LANES):
                    Mp[r, i, ln] = Fl[r, i, ln] * iv[r, ln]
        for i in range(n):
            for j in range(i + 1):
                for ln in range(LANES):
                    L[i, j, ln] = 0.0
        for r in range(R):
            for i in range(n):
                for j in range(i + 1):
                    for ln in range(LANES):
                        L[i, j, ln] += Mp[r, i, ln] * Mp[r, j, ln]
        for ln in range(LANES):
            floor[ln] = 0.0
        for i in range(n):
            for ln in range(LANES):
                floor[ln] += L[i, i, ln]
        for ln in range(LANES):
            floor[ln] = 1e-300 + 1e-15 * floor[ln] / n
        for j in range(n):
            for k in range(j):
                for ln in range(LANES):
                    L[j, j, ln] -= L[j, k, ln] * L[j, k, ln]
            for ln in range(LANES):
                L[j, j, ln] = math.sqrt(max(L[j, j, ln], floor[ln]))
                ld[j, ln] = 1.0 / L[j, j, ln]
            for i in range(j + 1, n):
                for k in range(j):
                    for ln in range(LANES):
                        L[i, j, ln] -= L[i, k, ln] * L[j, k, ln]
                for ln in range(LANES):
                    L[i, j, ln] *= ld[j, ln]
        # ---- phase 0: affine predictor, bs = −λ∘λ; phase 1: corrector, bs = −λ∘λ − (W⁻¹ds_a)∘(W dz_a) + σμe.
        # Both solve −Fᵀdz = rx, −F dx + ds = bz, λ ∘ (W dz + W⁻¹ds) = bs by MᵀM dx = rx − Mᵀ(W⁻¹bz − λ\bs).
        for phase in range(2):
            if phase == 0:
                for r in range(R):
                    for ln in range(LANES):
                        bs[r, ln] = -ll2[r, ln]
            else:
                for j in range(nq):
                    o = 3 * j
                    for ln in range(LANES):
                        c0, c1, c2 = _jmul_block(
                            wids_a[o, ln],
                            wids_a[o + 1, ln],
                            wids_a[o + 2, ln],
                            Wdz_a[o, ln],
                            Wdz_a[o + 1, ln],
                            Wdz_a[o + 2, ln],
                        )
                        bs[o, ln] = -ll2[o, ln] - c0 + sigma[ln] * mu[ln]
                        bs[o + 1, ln] = -ll2[o + 1, ln] - c1
                        bs[o + 2, ln] = -ll2[o + 2, ln] - c2
                for r in range(nq3, R):
                    for ln in range(LANES):
                        bs[r, ln] = -ll2[r, ln] - wids_a[r, ln] * Wdz_a[r, ln] + sigma[ln] * mu[ln]
            # q = λ \ bs, rt = W⁻¹ bz − q
            for j in range(nq):
                o = 3 * j
                for ln in range(LANES):
                    q0, q1, q2 = _jdiv_block(
                        lam[o, ln],
                        lam[o + 1, ln],
                        lam[o + 2, ln],
                        ilam[o, ln],
                        ilam[o + 1, ln],
                        bs[o, ln],
                        bs[o + 1, ln],
                        bs[o + 2, ln],
                    )
                    r0, r1, r2 = _winv_block(
                        v[o, ln], v[o + 1, ln], v[o + 2, ln], ie[j, ln], bz[o, ln], bz[o + 1, ln], bz[o + 2, ln]
                    )
                    q[o, ln], q[o + 1, ln], q[o + 2, ln] = q0, q1, q2
                    rt[o, ln], rt[o + 1, ln], rt[o + 2, ln] = r0 - q0, r1 - q1, r2 - q2
            for r in range(nq3, R):
                for ln in range(LANES):
                    q[r, ln] = bs[r, ln] * ilam[r, ln]
                    rt[r, ln] = bz[r, ln] * iv[r, ln] - q[r, ln]
            # dx = (L Lᵀ)⁻¹ (rx − Mᵀ rt)
            for i in range(n):
                for ln in range(LANES):
                    dx[i, ln] = rx[i, ln]
            for r in range(R):
                for i in range(n):
                    for ln in range(LANES):
                        dx[i, ln] -= Mp[r, i, ln] * rt[r, ln]
            for i in range(n):
                for j in range(i):
                    for ln in range(LANES):
                        dx[i, ln] -= L[i, j, ln] * dx[j, ln]
                for ln in range(LANES):
                    dx[i, ln] *= ld[i, ln]
            for i in range(n - 1, -1, -1):
                for j in range(i + 1, n):
                    for ln in range(LANES):
                        dx[i, ln] -= L[j, i, ln] * dx[j, ln]
                for ln in range(LANES):
                    dx[i, ln] *= ld[i, ln]
            # ds = bz + F dx, W dz = −W⁻¹ F dx − rt, dz = W⁻¹ (W dz), W⁻¹ds = q − W dz
            for r in range(R):
                for ln in range(LANES):
                    Fdx[r, ln] = 0.0
                for i in range(n):
                    for ln in range(LANES):
                        Fdx[r, ln] += Fl[r, i, ln] * dx[i, ln]
                for ln in range(LANES):
                    dsz[0, r, ln] = bz[r, ln] + Fdx[r, ln]
            for j in range(nq):
                o = 3 * j
                for ln in range(LANES):
                    v0, v1, v2, e = v[o, ln], v[o + 1, ln], v[o + 2, ln], ie[j, ln]
                    w0, w1, w2 = _winv_block(v0, v1, v2, e, Fdx[o, ln], Fdx[o + 1, ln], Fdx[o + 2, ln])
                    w0, w1, w2 = -w0 - rt[o, ln], -w1 - rt[o + 1, ln], -w2 - rt[o + 2, ln]
                    Wdz[o, ln], Wdz[o + 1, ln], Wdz[o + 2, ln] = w0, w1, w2
                    dsz[1, o, ln], dsz[1, o + 1, ln], dsz[1, o + 2, ln] = _winv_block(v0, v1, v2, e, w0, w1, w2)
            for r in range(nq3, R):
                for ln in range(LANES):
                    Wdz[r, ln] = -Fdx[r, ln] * iv[r, ln] - rt[r, ln]
                    dsz[1, r, ln] = Wdz[r, ln] * iv[r, ln]
            for r in range(R):
                for ln in range(LANES):
                    wids[r, ln] = q[r, ln] - Wdz[r, ln]
            # the largest step keeping s and z in K (inf if unbounded)
            for ln in range(LANES):
                a_max[ln] = math.inf
            for k in range(2):
                for j in range(nq):
                    o = 3 * j
                    for ln in range(LANES):
                        a_max[ln] = min(
                            a_max[ln],
                            _soc_step(
                                sz[k, o, ln],
                                sz[k, o + 1, ln],
                                sz[k, o + 2, ln],
                                dsz[k, o, ln],
                                dsz[k, o + 1, ln],
                                dsz[k, o + 2, ln],
                            ),
                        )
                for r in range(nq3, R):
                    for ln in range(LANES):
                        d = dsz[k, r, ln]
                        a_max[ln] = min(a_max[ln], -sz[k, r, ln] / d if d < 0 else math.inf)
            if phase == 0:
                for ln in range(LANES):
                    acc[ln] = 0.0  # the duality gap after the affine step
                    a_max[ln] = min(1.0, a_max[ln])
                for r in range(R):
                    for ln in range(LANES):
                        a = a_max[ln]
                        acc[ln] += (sz[0, r, ln] + a * dsz[0, r, ln]) * (sz[1, r, ln] + a * dsz[1, r, ln])
                for ln in range(LANES):
                    sg = min(max(acc[ln] / max(gap[ln], 1e-300), 0.0), 1.0)
                    sigma[ln] = sg * sg * sg
                for r in range(R):
                    for ln in range(LANES):
                        Wdz_a[r, ln] = Wdz[r, ln]
                        wids_a[r, ln] = wids[r, ln]
        # ---- the step: 0.99 of the largest one (at most 1), halved while rounding leaves the interior
        for ln in range(LANES):
            al = min(1.0, 0.99 * a_max[ln])
            alpha[ln] = al if abs(al) < math.inf else 0.0
        for _k in range(30):
            for k in range(2):
                for r in range(R):
                    for ln in range(LANES):
                        sz_new[k, r, ln] = sz[k, r, ln] + alpha[ln] * dsz[k, r, ln]
            for ln in range(LANES):
                inside[ln] = 1.0
            for k in range(2):
                for j in range(nq):
                    o = 3 * j
                    for ln in range(LANES):
                        u0, u1, u2 = sz_new[k, o, ln], sz_new[k, o + 1, ln], sz_new[k, o + 2, ln]
                        inside[ln] = inside[ln] if u0 > math.sqrt(u1 * u1 + u2 * u2) else 0.0
                for r in range(nq3, R):
                    for ln in range(LANES):
                        inside[ln] = inside[ln] if sz_new[k, r, ln] > 0 else 0.0
            done = True
            for ln in range(LANES):
                if item[ln] >= 0 and inside[ln] == 0.0:
                    alpha[ln] *= 0.5
                    done = False
            if done:
                break
        for i in range(n):
            for ln in range(LANES):
                x[i, ln] += alpha[ln] * dx[i, ln]
        for k in range(2):
            for r in range(R):
                for ln in range(LANES):
                    sz[k, r, ln] = sz_new[k, r, ln]
        for ln in range(LANES):
            steps[ln] += 1


def solve_batch(
    c: FloatArray,
    F: FloatArray,
    h: FloatArray,
    n_soc: int,
    x0: FloatArray,
    *,
    tol_gap: float = 1e-9,
    tol_feas: float = 1e-9,
    max_iter: int = 50,
) -> BatchResult:
    """Solve the batch (see the module docstring). Shapes: c (B, n), F (B, R, n), h (B, R), x0 (B, n).

    Item *b* stops when ‖Fᵀz − c‖ ≤ tol_feas·max(1, ‖c‖), ‖s − h − Fx‖ ≤ tol_feas·max(1, ‖h‖) and
    sᵀz ≤ tol_gap·max(1, |cᵀx|), or when it stalls at rounding level (gap below 1e-3 tol_gap with residuals
    below 100 tol_feas), where the Newton systems are too ill-conditioned for further progress. An item whose
    iterates become non-finite, or that has not converged after ``max_iter`` steps, is returned with
    ``converged`` False.
    """
    B, R, n = F.shape
    if not 0 <= 3 * n_soc <= R:
        raise ValueError(f"n_soc = {n_soc} second-order blocks do not fit in {R} rows")
    x_out = np.empty((B, n))
    conv = np.zeros(B, dtype=np.bool_)
    its = np.zeros(B, dtype=np.int64)
    _solve_kernel(
        np.ascontiguousarray(c, dtype=np.float64),
        np.ascontiguousarray(F, dtype=np.float64),
        np.ascontiguousarray(h, dtype=np.float64),
        int(n_soc),
        np.ascontiguousarray(x0, dtype=np.float64),
        float(tol_gap),
        float(tol_feas),
        int(max_iter),
        x_out,
        conv,
        its,
    )
    return BatchResult(x_out, conv, its)

r"""A batched primal-dual interior-point method for many small second-order cone programs (private).

Solves, for every item *b* of a batch at once (vectorised NumPy, no Python loop over items),

.. math:: \min_x\ c_b^T x \quad\text{s.t.}\quad s = h_b + F_b x \in K = (Q^3)^{n_q} \times \mathbb R^{n_l}_+ ,

whose dual is :math:`\max -h^T z` s.t. :math:`F^T z = c`, :math:`z \in K`. The method is the standard infeasible
primal-dual path-following algorithm with Nesterov–Todd scaling and Mehrotra's predictor–corrector, as in
Vandenberghe, *The CVXOPT linear and quadratic cone program solvers* (2010) (``coneqp`` without a quadratic term
and without equality constraints; in its notation :math:`G = -F`). Items stop individually when their residuals
and duality gap are below the tolerances; items that do not converge are reported, so that the caller can solve
them another way.

Arrays are stored with the batch axis **last** (rows of length *B*), so that the 3-vector algebra of the
second-order cones and the small Cholesky factorisations are row operations on contiguous memory.

Requirements (the callers' problems satisfy them): each :math:`F_b` has full column rank, the primal is strictly
feasible at the given ``x0`` and its optimal set is bounded.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ._validation import FloatArray


class BatchResult(NamedTuple):
    x: FloatArray  # (B, n)
    converged: np.ndarray  # (B,) bool
    iterations: int


# ------------------------------------------------------------------------------ second-order cone algebra
# Q³ blocks are arrays (..., 3, B): component i of every block is u[..., i, :].
def _dot3(u: FloatArray, v: FloatArray) -> FloatArray:
    return u[..., 0, :] * v[..., 0, :] + u[..., 1, :] * v[..., 1, :] + u[..., 2, :] * v[..., 2, :]


def _jmul(x: FloatArray, y: FloatArray) -> FloatArray:
    """Jordan product (xᵀy, x₀ȳ + y₀x̄)."""
    out = np.empty(x.shape)
    out[..., 0, :] = _dot3(x, y)
    out[..., 1:, :] = x[..., :1, :] * y[..., 1:, :] + y[..., :1, :] * x[..., 1:, :]
    return out


def _jnorm(u: FloatArray) -> FloatArray:
    """sqrt(uᵀJu) = sqrt(u₀² − ‖ū‖²), as a product to keep relative accuracy near the boundary."""
    nu = np.sqrt(u[..., 1, :] ** 2 + u[..., 2, :] ** 2)
    return np.sqrt((u[..., 0, :] - nu) * (u[..., 0, :] + nu))


def _soc_step(u: FloatArray, d: FloatArray) -> FloatArray:
    """Largest α ≥ 0 with u + α d in Q³, for u in its interior; (..., 3, B) -> (..., B), inf if unbounded.

    The smallest positive root of (u + αd)ᵀJ(u + αd) = aα² + 2bα + c (c > 0): c/(√(b² − ac) − b) when b < 0
    (any a), (b + √(b² − ac))/(−a) when b ≥ 0 and a < 0, none otherwise; both forms without cancellation.
    """
    u0, d0 = u[..., 0, :], d[..., 0, :]
    nu = np.sqrt(u[..., 1, :] ** 2 + u[..., 2, :] ** 2)
    c = (u0 - nu) * (u0 + nu)
    a = d0 * d0 - d[..., 1, :] ** 2 - d[..., 2, :] ** 2
    b = u0 * d0 - u[..., 1, :] * d[..., 1, :] - u[..., 2, :] * d[..., 2, :]
    sq = np.sqrt(np.maximum(b * b - a * c, 0.0))
    out = np.full(c.shape, np.inf)
    neg_b = b < 0
    np.divide(c, sq - b, out=out, where=neg_b)
    np.divide(b + sq, -a, out=out, where=~neg_b & (a < 0))
    return out


def _lin_step(u: FloatArray, d: FloatArray) -> FloatArray:
    """Largest α ≥ 0 with u + α d ≥ 0 for u > 0, elementwise (inf where d ≥ 0)."""
    out = np.full(u.shape, np.inf)
    np.divide(-u, d, out=out, where=d < 0)
    return out


# ------------------------------------------------------------------------------ small dense linear algebra
def _cholesky(H: FloatArray) -> FloatArray:
    """Cholesky factors of the (n, n, B) matrices; a pivot that rounding made non-positive is clamped to a tiny
    positive value for that item only."""
    n = H.shape[0]
    L = np.zeros_like(H)
    floor = 1e-300 + 1e-15 * np.einsum("iib->b", H) / n
    for j in range(n):
        d = H[j, j] - (np.einsum("kb,kb->b", L[j, :j], L[j, :j]) if j else 0.0)
        d = np.sqrt(np.maximum(d, floor))
        L[j, j] = d
        if j + 1 < n:
            col = H[j + 1 :, j] - (np.einsum("ikb,kb->ib", L[j + 1 :, :j], L[j, :j]) if j else 0.0)
            L[j + 1 :, j] = col / d
    return L


def _chol_solve(L: FloatArray, r: FloatArray) -> FloatArray:
    n = L.shape[0]
    y = np.empty_like(r)
    for i in range(n):
        acc = r[i].copy()
        for j in range(i):
            acc -= L[i, j] * y[j]
        y[i] = acc / L[i, i]
    x = np.empty_like(r)
    for i in range(n - 1, -1, -1):
        acc = y[i].copy()
        for j in range(i + 1, n):
            acc -= L[j, i] * x[j]
        x[i] = acc / L[i, i]
    return x


def _gram(M: FloatArray) -> FloatArray:
    """MᵀM for M (R, n, B) -> (n, n, B)."""
    n = M.shape[1]
    H = np.empty((n, n, M.shape[2]))
    for i in range(n):
        for j in range(i + 1):
            H[i, j] = np.einsum("rb,rb->b", M[:, i], M[:, j])
            H[j, i] = H[i, j]
    return H


class _Scaling:
    """Nesterov-Todd scaling of one iteration: Q³ blocks W = eta (2 v vᵀ − J), W⁻¹ = (2 a aᵀ − J)/eta with
    a = J v; linear rows W = dl = sqrt(s/z)."""

    def __init__(self, v: FloatArray, a: FloatArray, eta: FloatArray, dl: FloatArray, nq: int, B: int) -> None:
        self.v, self.a, self.eta, self.dl, self.nq, self.B = v, a, eta, dl, nq, B
        self.ieta = 1.0 / eta

    def W(self, u: FloatArray) -> FloatArray:
        nq3 = 3 * self.nq
        out = np.empty_like(u)
        uq = u[:nq3].reshape(self.nq, 3, self.B)
        oq = out[:nq3].reshape(self.nq, 3, self.B)
        np.multiply(self.v, ((2.0 * self.eta) * _dot3(self.v, uq))[:, None], out=oq)
        oq[:, 0] -= self.eta * uq[:, 0]
        oq[:, 1:] += self.eta[:, None] * uq[:, 1:]
        np.multiply(self.dl, u[nq3:], out=out[nq3:])
        return out

    def Winv(self, u: FloatArray) -> FloatArray:
        nq3 = 3 * self.nq
        out = np.empty_like(u)
        uq = u[:nq3].reshape(self.nq, 3, self.B)
        oq = out[:nq3].reshape(self.nq, 3, self.B)
        np.multiply(self.a, ((2.0 * self.ieta) * _dot3(self.a, uq))[:, None], out=oq)
        oq[:, 0] -= self.ieta * uq[:, 0]
        oq[:, 1:] += self.ieta[:, None] * uq[:, 1:]
        np.divide(u[nq3:], self.dl, out=out[nq3:])
        return out


class _Newton:
    """The Newton system of one iteration, factored once and solved for the predictor and the corrector."""

    def __init__(
        self, sc: _Scaling, lq: FloatArray, ll: FloatArray, L: FloatArray, Mp: FloatArray, F: FloatArray
    ) -> None:
        self.sc, self.lq, self.ll, self.L, self.Mp, self.F = sc, lq, ll, L, Mp, F
        # Jordan division by lam, lam o q = d:  q0 = (l0 d0 - l1 d1 - l2 d2) / det(lam),  q_i = (d_i - q0 l_i) / l0
        l0 = lq[:, 0]
        nl = np.sqrt(lq[:, 1] ** 2 + lq[:, 2] ** 2)
        self.inv_det = 1.0 / ((l0 - nl) * (l0 + nl))
        self.inv_l0 = 1.0 / l0

    def solve(self, bx: FloatArray, bz: FloatArray, bs: FloatArray) -> tuple[FloatArray, ...]:
        """Solve Gᵀdz = bx, G dx + ds = bz, lam ∘ (W dz + W⁻¹ds) = bs for G = −F; returns
        (dx, (ds, dz) stacked (2, R, B), W dz, W⁻¹ds)."""
        sc = self.sc
        nq3 = 3 * sc.nq
        qv = np.empty_like(bs)
        d = bs[:nq3].reshape(sc.nq, 3, sc.B)
        q = qv[:nq3].reshape(sc.nq, 3, sc.B)
        lq = self.lq
        q[:, 0] = (lq[:, 0] * d[:, 0] - lq[:, 1] * d[:, 1] - lq[:, 2] * d[:, 2]) * self.inv_det
        q[:, 1:] = (d[:, 1:] - q[:, :1] * lq[:, 1:]) * self.inv_l0[:, None]
        np.divide(bs[nq3:], self.ll, out=qv[nq3:])
        rt = sc.Winv(bz) - qv
        dx = _chol_solve(self.L, bx - np.einsum("rnb,rb->nb", self.Mp, rt))
        Fdx = np.einsum("rnb,nb->rb", self.F, dx)
        Wdz = -sc.Winv(Fdx) - rt
        dsz = np.empty((2,) + bz.shape)
        np.add(bz, Fdx, out=dsz[0])
        dsz[1] = sc.Winv(Wdz)
        return dx, dsz, Wdz, qv - Wdz


def _max_step(sz: FloatArray, dsz: FloatArray, nq: int) -> FloatArray:
    """Largest α with s + α ds and z + α dz in K (inf if unbounded), (B,); s and z stacked as (2, R, B)."""
    nq3 = 3 * nq
    B = sz.shape[-1]
    am = np.full(B, np.inf)
    if nq:
        am = _soc_step(sz[:, :nq3].reshape(2, nq, 3, B), dsz[:, :nq3].reshape(2, nq, 3, B)).min(axis=(0, 1))
    if sz.shape[1] > nq3:
        am = np.minimum(am, _lin_step(sz[:, nq3:], dsz[:, nq3:]).min(axis=(0, 1)))
    return am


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
    below 100 tol_feas), where the Newton systems are too ill-conditioned for further progress.
    """
    B, R, n = F.shape
    nq, nq3 = n_soc, 3 * n_soc
    nl = R - nq3
    Ft_all = np.ascontiguousarray(np.transpose(F, (1, 2, 0)))  # (R, n, B)
    h_all = np.ascontiguousarray(h.T)
    c_all = np.ascontiguousarray(c.T)
    hn = np.maximum(1.0, np.linalg.norm(h, axis=1))
    cn = np.maximum(1.0, np.linalg.norm(c, axis=1))
    x_out = np.array(x0, dtype=np.float64)
    done = np.zeros(B, dtype=bool)
    # working set (batch axis last), compacted as items finish
    idx = np.arange(B)
    Fa, ha, ca = Ft_all, h_all, c_all
    xa = np.ascontiguousarray(x_out.T)
    sz = np.zeros((2, R, B))  # s and z stacked, so that their cone algebra is one array operation
    sz[0] = ha + np.einsum("rnb,nb->rb", Fa, xa)
    sz[1, :nq3:3] = 1.0
    sz[1, nq3:] = 1.0
    nu_deg = nq + nl
    it = 0
    for it in range(1, max_iter + 1):  # noqa: B007
        sa, za = sz[0], sz[1]
        rx = np.einsum("rnb,rb->nb", Fa, za) - ca  # dual residual F^T z - c
        rz = sa - ha - np.einsum("rnb,nb->rb", Fa, xa)  # primal residual
        gap = np.einsum("rb,rb->b", sa, za)
        fx = np.sqrt(np.einsum("nb,nb->b", rx, rx)) / cn[idx]
        fz = np.sqrt(np.einsum("rb,rb->b", rz, rz)) / hn[idx]
        gr = gap / np.maximum(1.0, np.abs(np.einsum("nb,nb->b", ca, xa)))
        conv = ((fx <= tol_feas) & (fz <= tol_feas) & (gr <= tol_gap)) | (
            (gr <= 1e-3 * tol_gap) & (fx <= 100 * tol_feas) & (fz <= 100 * tol_feas)
        )
        failed = ~(np.isfinite(gap) & np.isfinite(fx) & np.isfinite(fz))
        stop = conv | failed
        if np.any(stop):
            done[idx[conv]] = True
            x_out[idx[stop]] = xa[:, stop].T
            keep = ~stop
            if not np.any(keep):
                break
            idx = idx[keep]
            Fa, ha, ca, xa, sz = Fa[..., keep], ha[:, keep], ca[:, keep], xa[:, keep], sz[..., keep]
            sa, za = sz[0], sz[1]
            rx, rz, gap = rx[:, keep], rz[:, keep], gap[keep]
        Ba = idx.size
        mu = gap / nu_deg
        # ---- Nesterov-Todd scaling, W z = W^{-1} s = lam: SOC blocks W = eta (2 v v^T - J), linear sqrt(s/z)
        szq = sz[:, :nq3].reshape(2, nq, 3, Ba)
        sl, zl = sa[nq3:], za[nq3:]
        nrm = _jnorm(szq)
        sn, zn = nrm[0], nrm[1]
        szb = szq / nrm[:, :, None]
        sb, zb = szb[0], szb[1]
        gam = np.sqrt(0.5 * (1.0 + _dot3(sb, zb)))
        v = sb.copy()
        v[:, 0] += zb[:, 0]
        v[:, 1:] -= zb[:, 1:]
        v /= 2 * gam[:, None]  # the normalised NT point w (w^T J w = 1) ...
        v[:, 0] += 1.0
        v /= np.sqrt(2.0 * v[:, :1])  # ... and its square root v = (w + e) / sqrt(2 (w_0 + 1))
        eta = np.sqrt(sn / zn)
        a = v.copy()  # J v:  W^{-1} = (2 a a^T - J) / eta
        a[:, 1:] *= -1.0
        dl = np.sqrt(sl / zl)

        sc = _Scaling(v, a, eta, dl, nq, Ba)
        lam = sc.W(za)
        lq, ll = lam[:nq3].reshape(nq, 3, Ba), lam[nq3:]
        # Mp = W^{-1} F  (CVXOPT's M = W^{-1} G = -Mp), for the Gram matrix H = Mp^T Mp
        Fq = Fa[:nq3].reshape(nq, 3, n, Ba)
        aF = a[:, 0, None] * Fq[:, 0] + a[:, 1, None] * Fq[:, 1] + a[:, 2, None] * Fq[:, 2]  # (nq, n, Ba)
        Mq = np.empty(Fq.shape)
        ie = 1.0 / eta[:, None]
        aF *= 2.0 * ie
        Mq[:, 0] = a[:, 0, None] * aF - Fq[:, 0] * ie
        Mq[:, 1] = a[:, 1, None] * aF + Fq[:, 1] * ie
        Mq[:, 2] = a[:, 2, None] * aF + Fq[:, 2] * ie
        Mp = np.concatenate([Mq.reshape(nq3, n, Ba), Fa[nq3:] / dl[:, None]])
        L = _cholesky(_gram(Mp))

        ll2 = np.concatenate([_jmul(lq, lq).reshape(nq3, Ba), ll * ll])
        # CVXOPT residuals: G^T z + c = -rx, G x + s - h = rz
        nw = _Newton(sc, lq, ll, L, Mp, Fa)
        _, dsz_a, Wdz_a, Winv_ds_a = nw.solve(rx, -rz, -ll2)  # predictor (affine scaling)
        a_aff = np.minimum(1.0, _max_step(sz, dsz_a, nq))
        sz_aff = sz + a_aff * dsz_a
        gap_aff = np.einsum("rb,rb->b", sz_aff[0], sz_aff[1])
        sigma = np.clip(gap_aff / np.maximum(gap, 1e-300), 0.0, 1.0) ** 3
        corr = np.concatenate(
            [
                _jmul(Winv_ds_a[:nq3].reshape(nq, 3, Ba), Wdz_a[:nq3].reshape(nq, 3, Ba)).reshape(nq3, Ba),
                Winv_ds_a[nq3:] * Wdz_a[nq3:],
            ]
        )
        bs = -ll2 - corr
        smu = sigma * mu
        bs[:nq3:3] += smu
        bs[nq3:] += smu
        dx, dsz, _, _ = nw.solve(rx, -rz, bs)  # corrector
        alpha = np.minimum(1.0, 0.99 * _max_step(sz, dsz, nq))
        alpha = np.where(np.isfinite(alpha), alpha, 0.0)
        for _ in range(30):  # guard against rounding at the cone boundary
            sz_new = sz + alpha * dsz
            bad = ~_interior(sz_new, nq)
            if not np.any(bad):
                break
            alpha = np.where(bad, 0.5 * alpha, alpha)
        xa = xa + alpha * dx
        sz = sz_new
    else:
        x_out[idx] = xa.T
    return BatchResult(x_out, done, it)


def _interior(sz: FloatArray, nq: int) -> np.ndarray:
    """(B,) whether every block of s and z (stacked (2, R, B)) is strictly inside its cone."""
    uq = sz[:, : 3 * nq].reshape(2, nq, 3, sz.shape[-1])
    ok = np.all(uq[:, :, 0] > np.sqrt(uq[:, :, 1] ** 2 + uq[:, :, 2] ** 2), axis=(0, 1))
    return ok & np.all(sz[:, 3 * nq :] > 0, axis=(0, 1))

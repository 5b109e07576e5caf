r"""The minimum-norm tensions (private): min |f|² s.t. P f = τ, lo ≤ f ≤ hi, a strictly convex QP.

Blockwise (:func:`_fast_min_norm`): the closed form for blocks with a one-dimensional null space, a vectorised
enumeration of active sets for small blocks (:func:`_enum_min_norm`); and, one posture at a time, the exact generic
solver, Lawson and Hanson's least-distance programming by NNLS (:func:`_ldp_min_norm`), which also returns the
Farkas certificate of infeasibility.
"""

from __future__ import annotations

import itertools
import math
from functools import lru_cache
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from .._validation import FloatArray
from ..errors import InfeasibleError, SolverError
from ._blocks import (
    _ENUM_LIMIT,
    _KKT,
    _chunks,
    _closed_form,
    _lastall,
    _lastmax,
    _lastsum,
    _safe_solve,
    _sl,
    _where,
)

if TYPE_CHECKING:  # pragma: no cover
    from ._network import TendonNetwork


def _n_qp(nb: int, pb: int, box: bool) -> int:
    w = 2 if box else 1
    return sum(math.comb(pb, k) * w ** (pb - k) for k in range(nb, pb + 1))


class _QPCands(NamedTuple):
    F: np.ndarray  # (C, p_b) float 1/0: free
    L: np.ndarray  # at the lower bound
    U: np.ndarray  # at the upper bound
    Ub: np.ndarray  # bool U
    S1: np.ndarray  # +1 free, -1 at lower, 0 at upper: (g - lo) S1 >= 0 is feasibility / multiplier sign
    S2: np.ndarray  # +1 free, -1 at upper, 0 at lower: (hi - g) S2 >= 0


@lru_cache(maxsize=64)
def _qp_candidates(nb: int, pb: int, box: bool) -> _QPCands:
    """Active sets of the box QP: each tendon free (0), at its lower bound (1) or at its upper bound (2), with at
    least n_b free tendons."""
    states = (0, 1, 2) if box else (0, 1)
    rows = np.array([s for s in itertools.product(states, repeat=pb) if s.count(0) >= nb], dtype=np.int8)
    F, L, U = (rows == 0).astype(float), (rows == 1).astype(float), (rows == 2).astype(float)
    out = _QPCands(F, L, U, rows == 2, F - L, F - U)
    for a in out:
        a.setflags(write=False)
    return out


def _enum_min_norm(
    Pg: FloatArray, tg: FloatArray, lo: FloatArray, hi: FloatArray, box: bool
) -> tuple[FloatArray, np.ndarray]:
    """The box QP min |f|² s.t. P f = τ, lo ≤ f ≤ hi of small blocks by enumerating active sets, vectorised.

    For an active set (free F, at the lower bound L, at the upper bound U) the KKT point is f_F = P_Fᵀλ with
    (P_F P_Fᵀ)λ = τ − P_L lo − P_U hi; it is the optimum iff lo ≤ f_F ≤ hi, (Pᵀλ)_L ≤ lo and (Pᵀλ)_U ≥ hi (the
    multipliers' signs). Some KKT point always has a spanning free set (move λ along the null space of P_F until
    another bound becomes weakly active), so the enumeration is complete; the QP is strictly convex, so the valid
    candidates all give the same f (the one of least norm is kept)."""
    nb, pb = Pg.shape[-2:]
    cd = _qp_candidates(nb, pb, box)
    B = max(Pg.shape[0], tg.shape[0], lo.shape[0], hi.shape[0])
    G = tg.shape[1]
    f_out = np.empty((B, G, pb))
    ok_out = np.empty((B, G), dtype=bool)
    C = cd.F.shape[0]
    if box:
        fin = np.isfinite(hi)
        hs = np.where(fin, hi, 0.0)
    for s in _chunks(B, G * C * nb * pb):
        P_ = _sl(Pg, s)[:, :, None]  # (b, G, 1, nb, pb)
        Pt = np.swapaxes(P_, -1, -2)
        lo_ = _sl(lo, s)[:, :, None]  # (b, G, 1, pb)
        A = (P_ * cd.F[:, None, :]) @ Pt  # (b, G, C, nb, nb)
        v = cd.L * lo_  # (b, G, C, pb)
        if box:
            hs_ = _sl(hs, s)[:, :, None]
            v = v + cd.U * hs_
        rhs = _sl(tg, s)[:, :, None] - (P_ @ v[..., None])[..., 0]
        lam, okA = _safe_solve(A, rhs, gram=True)
        g = (Pt @ lam[..., None])[..., 0]  # (b, G, C, pb)
        f = cd.F * g + v
        tol = _KKT * np.maximum(_lastmax(np.abs(f)), _lastmax(lo_))[..., None]
        valid = okA & _lastall((g - lo_) * cd.S1 >= -tol)
        if box:
            fin_ = _sl(fin, s)[:, :, None]
            valid &= _lastall(((hs_ - g) * cd.S2 >= -tol) | ~fin_)
            valid &= _lastall(~cd.Ub | fin_)
        obj = np.where(valid, _lastsum(f * f), np.inf)
        k = obj.argmin(axis=-1)
        ib, ig = np.arange(obj.shape[0])[:, None], np.arange(G)[None, :]
        f_out[s] = f[ib, ig, k]
        ok_out[s] = valid[ib, ig, k]
    return f_out, ok_out


def _fast_min_norm(
    net: TendonNetwork, Pb: FloatArray, tb: FloatArray, lo: FloatArray, hi: FloatArray
) -> tuple[FloatArray, np.ndarray]:
    """Blockwise minimum-norm tensions; lo, hi of shape (1 or B, p). Returns f (B, p) and ok (B,)."""
    B = max(Pb.shape[0], tb.shape[0], lo.shape[0], hi.shape[0])
    p = net.n_tendons
    f = np.empty((B, p))
    ok = np.ones(B, dtype=bool)
    for grp in net._groups:
        J, T = grp.joints, grp.tendons
        G, nb = J.shape
        pb = T.shape[1]
        if grp.full:  # views instead of gathers
            lo_g, hi_g, tg = lo[:, None], hi[:, None], tb[:, None]
            Pg = grp.P if grp.P is not None else Pb[:, None]
        else:
            lo_g, hi_g = lo[:, T], hi[:, T]
            if nb == 0:
                f[:, T] = np.broadcast_to(lo_g, (B, G, pb))  # a tendon on no joint: as slack as allowed
                continue
            tg = tb[:, J]
            if pb == 0:
                ok &= (tg == 0).all(axis=(-1, -2))  # a joint no tendon acts on
                continue
            Pg = grp.P if grp.P is not None else Pb[:, J[:, :, None], T[:, None, :]]
        box = bool(np.isfinite(hi_g).any())
        if pb == nb + 1:
            fg, _, okg = _closed_form(Pg, tg, lo_g, hi_g, "min_norm", grp.nv, grp.pinv)
        elif _n_qp(nb, pb, box) <= _ENUM_LIMIT:
            fg, okg = _enum_min_norm(Pg, tg, lo_g, hi_g, box)
        else:
            fg, okg = np.full((B, G, pb), np.nan), np.zeros((B, G), dtype=bool)
        if grp.full:
            f[:] = fg[:, 0]
            ok &= okg[:, 0]
        else:
            f[:, T] = fg
            ok &= okg.all(axis=-1)
    return f, ok


def _fast_internal_tension(net: TendonNetwork, Pb: FloatArray) -> tuple[FloatArray, np.ndarray]:
    """Blockwise internal tensions: the minimum-norm f_N with P f_N = 0 and every f_N,i ≥ 1. Returns f_N (B, p) and
    ok (B,)."""
    p = net.n_tendons
    return _fast_min_norm(net, Pb, np.zeros((1, net.n_joints)), np.ones((1, p)), np.full((1, p), np.inf))


def _ldp_min_norm(
    P: FloatArray, tau: FloatArray, lo: FloatArray, hi: FloatArray, index: tuple[int, ...] | None
) -> FloatArray:
    """The generic exact solver of min |f|² s.t. P f = τ, lo ≤ f ≤ hi, for one posture.

    With f = f0 + Z z (f0 = P⁺τ, Z an orthonormal null-space basis) the problem is the least-distance program
    min |z|² s.t. G z ≥ g, which Lawson and Hanson reduce to the NNLS problem min |E u − d|, u ≥ 0, E = [Gᵀ; gᵀ],
    d = (0, …, 0, 1): z = −r_{1:m}/r_{m+1} from the residual r, and r = 0 certifies infeasibility (u ≥ 0 with
    Gᵀu = 0, gᵀu > 0, Farkas). The problem is first scaled to unit moment arms and unit tensions (NNLS's tests are
    absolute), and the result polished by re-solving the KKT system of its active set."""
    from scipy.optimize import nnls

    n, p = P.shape
    sP = float(np.abs(P).max()) or 1.0
    Pn = P / sP
    U, s, Vt = np.linalg.svd(Pn)
    smax = float(s[0]) if s.size else 0.0
    rank = int(np.sum(s > 1e-12 * max(n, p) * smax)) if smax > 0 else 0
    f0 = Vt[:rank].T @ ((U[:, :rank].T @ (tau / sP)) / s[:rank])
    resid = tau - P @ f0
    if float(np.linalg.norm(resid)) > 1e-9 * float(np.linalg.norm(tau)):
        d = resid / float(np.linalg.norm(resid))
        raise InfeasibleError(
            f"tendon_tensions: no tensions produce the wanted torque{_where(index)}: P(theta) has rank {rank} < "
            f"n = {n} (a degenerate routing) and tau has the component {float(d @ tau):.4g} along "
            f"d = {np.array2string(d, precision=4)}, which no tension produces",
            direction=d,
        )
    fin = np.isfinite(hi)
    sF = max(float(np.abs(f0).max(initial=0.0)), float(lo.max()), float(np.abs(hi[fin]).max(initial=0.0))) or 1.0
    f0s, los, his = f0 / sF, lo / sF, hi / sF
    Z = Vt[rank:].T  # (p, m)
    m = Z.shape[1]
    G = np.vstack([Z, -Z[fin]])
    g = np.concatenate([los - f0s, f0s[fin] - his[fin]])
    sc = float(np.abs(g).max(initial=0.0)) or 1.0  # unit-size constraint offsets as well
    E = np.vstack([G.T, (g / sc)[None, :]])
    d_ = np.zeros(m + 1)
    d_[m] = 1.0
    u, _ = nnls(E, d_, maxiter=50 * max(E.shape[1], 1))
    r = E @ u - d_
    if float(np.linalg.norm(r)) < 1e-10 or r[m] >= 0:
        # Infeasible: u >= 0, G^T u = 0, g^T u > 0. w = u_lo - u_hi lies in range(P^T): w = P^T y, and every
        # admissible f has y^T P f = w^T f >= sum_i min(w_i lo_i, w_i hi_i) > y^T tau.
        w = u[:p].copy()
        w[fin] -= u[p:]
        y = np.linalg.lstsq(Pn.T, w / (float(w.max()) or 1.0), rcond=None)[0]  # u may be huge when barely so
        ny = float(np.linalg.norm(y))
        dvec = -y / ny if ny > 0 else np.zeros(n)
        dvec = np.where(np.abs(dvec) > 1e-14, dvec, 0.0)  # rounding-level entries (they vary with the batch's
        # vectorised path) are zero: the certificate and its message are the same whichever chunk solved it
        wn = P.T @ dvec
        wn = np.where(np.abs(wn) > 1e-12 * (float(np.abs(wn).max()) or 1.0), wn, 0.0)
        cmax = float(np.sum(np.where(wn > 0, wn * np.where(fin, hi, 0.0), wn * lo)))
        bound = "f_min <= f" + (" <= f_max" if fin.any() else "")
        raise InfeasibleError(
            f"tendon_tensions: no tensions with {bound} produce the wanted torque{_where(index)}: every admissible "
            f"tension gives d . tau <= {cmax:.4g} along d = {np.array2string(dvec, precision=4)}, the wanted torque "
            f"has d . tau = {float(dvec @ tau):.4g}",
            direction=dvec,
        )
    z = -r[:m] / r[m] * sc
    fs = _polish(Pn, tau / sP / sF, los, his, f0s + Z @ z)
    err = max(float(np.abs(Pn @ fs - tau / sP / sF).max()), float(np.max(los - fs)))
    if fin.any():
        err = max(err, float(np.max(fs - his)))
    if err > 1e-8:  # pragma: no cover - NNLS returned a point that is not admissible
        raise SolverError(f"tendon_tensions: the least-distance solver lost accuracy{_where(index)} (error {err:.3g})")
    return fs * sF


def _polish(P: FloatArray, tau: FloatArray, lo: FloatArray, hi: FloatArray, f: FloatArray) -> FloatArray:
    """Re-solve the KKT system of the active set of an approximate box-QP solution (exact bounds, P f = τ to
    rounding); keep the input if that set does not give a valid KKT point."""
    tol = 1e-7 * float(np.abs(f).max())
    L = np.abs(f - lo) <= tol
    Um = np.abs(f - hi) <= tol
    Fm = ~(L | Um)
    v = np.where(L, lo, np.where(Um, hi, 0.0))
    A = (P * Fm) @ P.T
    try:
        lam = np.linalg.solve(A, tau - P @ v)
    except np.linalg.LinAlgError:
        return f
    g = P.T @ lam
    fp = np.where(Fm, g, v)
    t2 = _KKT * float(np.abs(fp).max())
    if (
        np.all(fp >= lo - t2)
        and np.all(fp <= hi + t2)
        and np.all(np.where(L, g <= lo + t2, True))
        and np.all(np.where(Um, g >= hi - t2, True))
    ):
        return fp
    return f

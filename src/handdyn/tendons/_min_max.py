r"""The minimum-maximum tensions (private): min max_i f_i s.t. P f = τ, lo ≤ f ≤ hi, an LP, ties broken by the
minimum norm.

Blockwise (:func:`_fast_min_max`): the closed form for blocks with a one-dimensional null space, a vectorised
enumeration of LP vertices for small blocks (:func:`_enum_min_max`, with the tie-break in closed form when the
optimal face is a point or an edge), then the tie-break QP of :mod:`._min_norm` where it remains; and, one posture
at a time, HiGHS (:func:`_lp_max`).
"""

from __future__ import annotations

import itertools
import math
from functools import lru_cache
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from .._validation import FloatArray
from ..errors import SolverError
from ._blocks import (
    _ENUM_LIMIT,
    _KKT,
    _chunks,
    _closed_form,
    _lastall,
    _lastmax,
    _lastsum,
    _linprog,
    _safe_solve,
    _sl,
    _where,
)
from ._min_norm import _fast_min_norm

if TYPE_CHECKING:  # pragma: no cover
    from ._network import TendonNetwork


def _n_lp(nb: int, pb: int) -> int:
    return math.comb(pb, nb - 1) * (2 ** (pb - nb + 1) - 1)


class _LPCands(NamedTuple):
    Sel: np.ndarray  # (C, p_b, n_b): P @ Sel = [P_F | P_U 1], the vertex system's matrix
    SelT: np.ndarray  # (C, n_b, p_b): (f_F, t) @ SelT puts f_F and t in their tendons' places
    L: np.ndarray  # (C, p_b) float: at the lower bound


@lru_cache(maxsize=64)
def _lp_candidates(nb: int, pb: int) -> _LPCands:
    """Vertices of the min-max LP: n_b − 1 free tendons, a non-empty set at the maximum t and the rest at their
    lower bounds."""
    F_rows, U_rows = [], []
    for F in itertools.combinations(range(pb), nb - 1):
        rest = [i for i in range(pb) if i not in F]
        for bits in range(1, 2 ** len(rest)):
            U = np.zeros(pb, dtype=bool)
            for q, i in enumerate(rest):
                U[i] = bool(bits >> q & 1)
            F_rows.append(F)
            U_rows.append(U)
    C = len(F_rows)
    Sel = np.zeros((C, pb, nb))
    for c in range(C):
        Sel[c, list(F_rows[c]), np.arange(nb - 1)] = 1.0
        Sel[c, :, nb - 1] = U_rows[c]
    L = (Sel.sum(axis=2) == 0).astype(float)
    out = _LPCands(Sel, np.ascontiguousarray(np.swapaxes(Sel, 1, 2)), L)
    for a in out:
        a.setflags(write=False)
    return out


def _enum_min_max(
    Pg: FloatArray, tg: FloatArray, lo: FloatArray, hi: FloatArray
) -> tuple[FloatArray, FloatArray, np.ndarray, np.ndarray]:
    """The LP min t s.t. P f = τ, lo ≤ f ≤ min(t, hi) of small blocks by enumerating its vertices, vectorised.

    A vertex has n_b − 1 free tendons, a non-empty set U at the maximum t and the rest at their lower bounds:
    [P_F | P_U 1](f_F, t) = τ − P_L lo, feasible iff lo_F ≤ f_F ≤ min(t, hi_F), t ≥ max lo and t ≤ hi_U. The
    polyhedron is pointed and the objective bounded below, so the optimum is the smallest feasible vertex t.
    Returns the optimal t, tensions f, ``ok``, and ``resolved``: whether the optimal face (the convex hull of the
    optimal vertices) is a point or an edge, in which case f is its minimum-norm point (the tie-break, in closed
    form); otherwise f is an optimal vertex and the tie-break QP remains to be solved."""
    nb, pb = Pg.shape[-2:]
    cd = _lp_candidates(nb, pb)
    B = max(Pg.shape[0], tg.shape[0], lo.shape[0], hi.shape[0])
    G = tg.shape[1]
    C = cd.Sel.shape[0]
    t_out = np.empty((B, G))
    f_out = np.empty((B, G, pb))
    ok_out = np.empty((B, G), dtype=bool)
    un_out = np.empty((B, G), dtype=bool)
    box = bool(np.isfinite(hi).any())
    for s in _chunks(B, G * C * nb * pb):
        P_ = _sl(Pg, s)[:, :, None]  # (b, G, 1, nb, pb)
        lo_ = _sl(lo, s)[:, :, None]  # (b, G, 1, pb)
        A = P_ @ cd.Sel  # (b, G, C, nb, nb)
        v = cd.L * lo_  # (b, G, C, pb)
        rhs = _sl(tg, s)[:, :, None] - (P_ @ v[..., None])[..., 0]
        x, okA = _safe_solve(A, rhs)
        t = x[..., -1]
        f = v + (x[..., None, :] @ cd.SelT)[..., 0, :]  # (b, G, C, pb)
        tol = _KKT * np.maximum(_lastmax(np.abs(f)), _lastmax(lo_))
        tl = tol[..., None]
        good = (f >= lo_ - tl) & (f <= t[..., None] + tl)
        if box:
            good &= f <= _sl(hi, s)[:, :, None] + tl
        valid = okA & _lastall(good)
        tt = np.where(valid, t, np.inf)
        k = tt.argmin(axis=-1)
        ib, ig = np.arange(tt.shape[0])[:, None], np.arange(G)[None, :]
        tbest = tt[ib, ig, k]  # (b, G)
        fbest = f[ib, ig, k]  # (b, G, pb)
        opt = valid & (tt <= (tbest + tol[ib, ig, k])[..., None])
        # The optimal face is the convex hull of the optimal vertices. If they all lie on the segment from fbest
        # to the farthest of them, the face is that point or edge, and its minimum-norm point is on the segment.
        dist = np.where(opt, _lastmax(np.abs(f - fbest[:, :, None])), -1.0)  # (b, G, C)
        far = dist.argmax(axis=-1)
        scale = 1e-7 * _lastmax(np.abs(fbest))
        t_out[s] = tbest
        ok_out[s] = tbest < np.inf
        if (dist[ib, ig, far] <= scale).all():  # every optimal vertex is the same point: no tie to break
            f_out[s] = fbest
            un_out[s] = True
            continue
        d = f[ib, ig, far] - fbest  # (b, G, pb)
        dd = _lastsum(d * d)
        dd_s = np.where(dd > 0, dd, 1.0)
        lam_c = _lastsum((f - fbest[:, :, None]) * d[:, :, None]) / dd_s[..., None]  # (b, G, C)
        off = _lastmax(np.abs(f - fbest[:, :, None] - lam_c[..., None] * d[:, :, None]))
        on_seg = np.where(opt, off <= scale[..., None], True).all(axis=-1)
        lam = np.clip(-_lastsum(fbest * d) / dd_s, 0.0, 1.0)
        f_out[s] = fbest + lam[..., None] * d
        un_out[s] = on_seg
    return t_out, f_out, ok_out, un_out


def _fast_min_max(
    net: TendonNetwork, Pb: FloatArray, tb: FloatArray, lo: FloatArray, hi: FloatArray
) -> tuple[FloatArray, np.ndarray]:
    """Blockwise min-max tensions, ties broken by the minimum norm. Returns f (B, p) and ok (B,).

    Stage 1: t* = max over blocks of each block's min-max value. Stage 2: the minimum-norm tensions with
    lo ≤ f ≤ min(hi, t*), skipped (per posture) when stage 1 already gives them for every block: a block whose
    value is t* and whose optimal face is a point or an edge (stage 1 returns the face's minimum-norm point); a
    closed-form block (f = P⁺τ + α n is increasing in α and its least norm is at the smallest α, α_lo ≥ 0, the
    stage-1 answer, whatever t*); a tendon on no joint (f = lo)."""
    B = max(Pb.shape[0], tb.shape[0], lo.shape[0], hi.shape[0])
    p = net.n_tendons
    t = np.full(B, -np.inf)
    ok = np.ones(B, dtype=bool)
    f = np.empty((B, p))
    parts: list[tuple[FloatArray, np.ndarray]] = []  # (block values t_b, resolved unless non-critical)
    for grp in net._groups:
        J, T = grp.joints, grp.tendons
        G, nb = J.shape
        pb = T.shape[1]
        if grp.full:
            lo_g, hi_g, tg = lo[:, None], hi[:, None], tb[:, None]
            Pg = grp.P if grp.P is not None else Pb[:, None]
        else:
            lo_g, hi_g = lo[:, T], hi[:, T]
            if nb == 0:
                f[:, T] = np.broadcast_to(lo_g, (B, G, pb))
                t = np.maximum(t, lo_g.max(axis=(-1, -2)))
                continue
            tg = tb[:, J]
            if pb == 0:
                ok &= (tg == 0).all(axis=(-1, -2))
                continue
            Pg = grp.P if grp.P is not None else Pb[:, J[:, :, None], T[:, None, :]]
        if pb == nb + 1:
            fg, tb_g, okg = _closed_form(Pg, tg, lo_g, hi_g, "min_max", grp.nv, grp.pinv)
            un = None  # resolved whether critical or not
        elif _n_lp(nb, pb) <= _ENUM_LIMIT:
            tb_g, fg, okg, un = _enum_min_max(Pg, tg, lo_g, hi_g)
        else:
            tb_g, fg = np.full((B, G), np.nan), np.full((B, G, pb), np.nan)
            okg, un = np.zeros((B, G), dtype=bool), np.zeros((B, G), dtype=bool)
        if grp.full:
            f[:] = fg[:, 0]
        else:
            f[:, T] = fg
        t = np.maximum(t, np.where(okg, tb_g, -np.inf).max(axis=-1))
        ok &= okg.all(axis=-1)
        if un is not None:
            parts.append((tb_g, un))
    done = ok.copy()
    for tb_g, un in parts:
        crit = tb_g >= t[:, None] - _KKT * np.abs(t[:, None])
        done &= (crit & un).all(axis=-1)
    todo = np.flatnonzero(ok & ~done)
    if todo.size:
        hi2 = np.minimum(hi, t[todo, None])
        f2, ok2 = _fast_min_norm(
            net,
            Pb if Pb.shape[0] == 1 else Pb[todo],
            tb if tb.shape[0] == 1 else tb[todo],
            lo if lo.shape[0] == 1 else lo[todo],
            hi2,
        )
        f[todo] = f2
        ok[todo] = ok2
    return f, ok


def _lp_max(
    P: FloatArray, tau: FloatArray, lo: FloatArray, hi: FloatArray, index: tuple[int, ...] | None
) -> float | None:
    """t* = min max_i f_i s.t. P f = τ, lo ≤ f ≤ hi by HiGHS (one posture); None if infeasible."""
    n, p = P.shape
    c = np.zeros(p + 1)
    c[-1] = 1.0
    bounds = [(float(lo[i]), None if not np.isfinite(hi[i]) else float(hi[i])) for i in range(p)] + [(None, None)]
    res = _linprog(
        c,
        A_ub=np.hstack([np.eye(p), -np.ones((p, 1))]),
        b_ub=np.zeros(p),
        A_eq=np.hstack([P, np.zeros((n, 1))]),
        b_eq=tau,
        bounds=bounds,
    )
    if res.status == 2:
        return None
    if res.status != 0:
        raise SolverError(f"tendon_tensions: the min-max LP failed{_where(index)}: {res.message}")
    return _refine_vertex(P, tau, lo, hi, res.x[:p], float(res.x[-1]))


def _refine_vertex(P: FloatArray, tau: FloatArray, lo: FloatArray, hi: FloatArray, f: FloatArray, t: float) -> float:
    """Recompute t* exactly from the active constraints of the LP solver's vertex (HiGHS stops at its feasibility
    tolerances): f_L = lo, f_H = hi, f_U = t and P f = τ, solved by least squares for (f_F, t); kept only if the
    refined vertex is feasible and no worse."""
    tol = 1e-6 * abs(t)
    L = np.abs(f - lo) <= tol
    H = ~L & np.isfinite(hi) & (np.abs(f - hi) <= tol)
    U = ~L & ~H & (np.abs(f - t) <= tol)
    F = ~(L | H | U)
    if not U.any():
        return t
    A = np.hstack([P[:, F], P[:, U].sum(axis=1, keepdims=True)])
    rhs = tau - P[:, L] @ lo[L] - P[:, H] @ hi[H]
    x, *_ = np.linalg.lstsq(A, rhs, rcond=None)
    if float(np.linalg.norm(A @ x - rhs)) > 1e-10 * float(np.linalg.norm(tau) + np.abs(P).max() * abs(t)):
        return t
    t2 = float(x[-1])
    fF = x[:-1]
    tl = _KKT * abs(t2)
    ok = bool(np.all(fF >= lo[F] - tl) and np.all(fF <= t2 + tl) and np.all(fF <= hi[F] + tl))
    ok = ok and t2 >= float(lo.max()) - tl
    return t2 if ok and t2 <= t + tol else t

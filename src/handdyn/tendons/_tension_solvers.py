r"""The tension-distribution solvers behind :func:`handdyn.tendon_tensions` and
:func:`handdyn.tendon_force_closure` (private).

Given P (batch, n, p), wanted torques τ (batch, n) and bounds lo ≤ f ≤ hi, they find the minimum-norm tensions
(a strictly convex QP), the minimum-maximum tensions (an LP, ties broken by the minimum norm) or MLS's
P⁺τ + α f_N, posture by posture but vectorised over the batch:

- the routing is split into blocks, the connected components of its joint–tendon graph (:class:`_Group`); blocks of
  the same shape are solved together;
- a block whose null space is one-dimensional and spanned by n > 0 has the closed form f = P⁺τ + α n
  (:func:`_closed_form`);
- small blocks enumerate the active sets of the QP (:func:`_enum_min_norm`) and the vertices of the LP
  (:func:`_enum_min_max`), every candidate of every posture at once, and keep the one that satisfies the KKT
  conditions (the least norm / the least maximum);
- anything else, and any posture where those fail, goes to the exact generic solvers, one posture at a time:
  Lawson and Hanson's least-distance programming by NNLS for the QP (:func:`_ldp_min_norm`, which also returns the
  Farkas certificate of infeasibility) and HiGHS for the LP (:func:`_lp_max`).
"""

from __future__ import annotations

import itertools
import math
from functools import lru_cache
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray
from ..errors import InfeasibleError, NotForceClosureError, SolverError

if TYPE_CHECKING:  # pragma: no cover
    from ._network import TendonNetwork


def _readonly(a: ArrayLike, dtype: Any = np.float64) -> np.ndarray:
    out = np.array(a, dtype=dtype)
    out.setflags(write=False)
    return out


# Relative thresholds. _SING: a Gram matrix P_F P_F^T whose |det| is below _SING times the product of its row norms
# (Hadamard's bound) is treated as singular, i.e. that free set does not span the joint torques. _KKT: a bound or a
# multiplier sign may be violated by _KKT times the force scale of the problem (rounding of a few dozen flops).
_SING = 1e-12
_KKT = 1e-11
# The largest number of active sets a vectorised enumeration tries per block before the generic solver takes over.
_ENUM_LIMIT = 2048
# Elements (batch x blocks x candidates x n_b x p_b) one enumeration chunk may allocate.
_CHUNK = 2_000_000
# Subnormal inputs (tensions, torques) are flushed to zero: the solvers divide by their scales.
_TINY = float(np.finfo(np.float64).tiny)


class _Group(NamedTuple):
    """Blocks of the routing with the same numbers of joints and tendons (connected components of the bipartite
    joint–tendon graph of the structural non-zeros of P)."""

    joints: np.ndarray  # (G, n_b) int
    tendons: np.ndarray  # (G, p_b) int
    # For pulley networks (constant P), precomputed per block: P itself (1, G, n_b, p_b) and, for blocks with
    # p_b = n_b + 1, the signed null vector (1, G, p_b) and P⁺ (1, G, p_b, n_b).
    P: np.ndarray | None = None
    nv: np.ndarray | None = None
    pinv: np.ndarray | None = None
    full: bool = False  # a single block holding every joint and tendon in order: no gathers needed


def _constant_groups(groups: tuple[_Group, ...], P: FloatArray) -> tuple[_Group, ...]:
    out = []
    for g in groups:
        nb, pb = g.joints.shape[1], g.tendons.shape[1]
        if nb == 0 or pb == 0:
            out.append(g)
            continue
        Pg = _readonly(P[g.joints[:, :, None], g.tendons[:, None, :]][None])
        nv = pinv = None
        if pb == nb + 1:
            nv = _readonly(_null_vector(Pg))
            pinv = _readonly(np.linalg.pinv(Pg))
        out.append(_Group(g.joints, g.tendons, Pg, nv, pinv, g.full))
    return tuple(out)


def _groups_of(pattern: np.ndarray) -> tuple[_Group, ...]:
    n, p = pattern.shape
    parent = list(range(n + p))

    def find(a: int) -> int:
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    for j, i in np.argwhere(pattern):
        ra, rb = find(int(j)), find(n + int(i))
        if ra != rb:
            parent[rb] = ra
    comps: dict[int, tuple[list[int], list[int]]] = {}
    for v in range(n + p):
        J, T = comps.setdefault(find(v), ([], []))
        (J if v < n else T).append(v if v < n else v - n)
    by_shape: dict[tuple[int, int], tuple[list[list[int]], list[list[int]]]] = {}
    for J, T in comps.values():
        Js, Ts = by_shape.setdefault((len(J), len(T)), ([], []))
        Js.append(sorted(J))
        Ts.append(sorted(T))
    groups = []
    for (nb, pb), (Js, Ts) in sorted(by_shape.items()):
        full = len(Js) == 1 and nb == n and pb == p
        groups.append(
            _Group(
                np.array(Js, dtype=np.intp).reshape(len(Js), nb),
                np.array(Ts, dtype=np.intp).reshape(len(Ts), pb),
                full=full,
            )
        )
    return tuple(groups)


def _linprog(c: FloatArray, **kw: Any) -> Any:
    from scipy.optimize import linprog

    opts = {"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10}
    return linprog(c, method="highs", options=opts, **kw)


def _safe_solve(A: FloatArray, b: FloatArray, gram: bool = False) -> tuple[FloatArray, np.ndarray]:
    """Batched solve of A x = b, (..., m, m) and (..., m); ``ok`` is False where A is numerically singular.

    Singular means |det A| below _SING times Hadamard's bound (the product of the row norms; for a Gram matrix,
    ``gram=True``, the product of the diagonal, a tighter bound that is cheaper to compute)."""
    m = A.shape[-1]
    if m == 0:
        return np.zeros(b.shape), np.ones(b.shape[:-1], dtype=bool)
    if m == 1:
        a = A[..., 0, 0]
        ok = np.abs(a) > 0
        return b / np.where(ok, a, 1.0)[..., None], ok
    if m == 2:  # Cramer's rule: much cheaper than a batched LAPACK call for 2x2 systems
        a, bb, c, d = A[..., 0, 0], A[..., 0, 1], A[..., 1, 0], A[..., 1, 1]
        det = a * d - bb * c
        ok = np.abs(det) > _SING * (a * d if gram else np.sqrt((a * a + bb * bb) * (c * c + d * d)))
        inv = 1.0 / np.where(ok, det, 1.0)
        x2: FloatArray = np.empty(np.broadcast_shapes(A.shape[:-1], b.shape))
        x2[..., 0] = (d * b[..., 0] - bb * b[..., 1]) * inv
        x2[..., 1] = (a * b[..., 1] - c * b[..., 0]) * inv
        return x2, ok
    det = np.linalg.det(A)
    bound = np.prod(np.linalg.norm(A, axis=-1), axis=-1)
    ok = np.abs(det) > _SING * bound
    A2 = np.where(ok[..., None, None], A, np.eye(m))
    shape = np.broadcast_shapes(A2.shape[:-1], b.shape)
    A2 = np.broadcast_to(A2, shape + (m,))
    x = np.asarray(np.linalg.solve(A2, np.broadcast_to(b, shape)[..., None])[..., 0], dtype=np.float64)
    return x, ok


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


def _chunks(B: int, per: int) -> list[slice]:
    step = max(1, _CHUNK // max(per, 1))
    return [slice(i, min(i + step, B)) for i in range(0, B, step)]


def _sl(a: np.ndarray, s: slice) -> np.ndarray:
    return a if a.shape[0] == 1 else a[s]


def _null_vector(Pg: FloatArray) -> FloatArray:
    """The null vector of n_b × (n_b + 1) blocks by cofactors, n_k = (−1)^k det(P without column k), signed so
    that its entries sum to a non-negative number. Zero where the block loses rank."""
    nb, pb = Pg.shape[-2:]
    if nb == 1:
        nv = np.stack([Pg[..., 0, 1], -Pg[..., 0, 0]], axis=-1)
    else:
        idx = np.array([[c for c in range(pb) if c != k] for k in range(pb)])  # (pb, nb)
        sub = np.moveaxis(Pg[..., idx], -3, -2)  # (..., pb, nb, nb)
        nv = np.linalg.det(sub) * np.where(np.arange(pb) % 2 == 0, 1.0, -1.0)
    sgn = np.where(nv.sum(axis=-1) < 0, -1.0, 1.0)
    return nv * sgn[..., None]


def _pinv_apply(Pg: FloatArray, tg: FloatArray) -> tuple[FloatArray, np.ndarray]:
    """P⁺τ = Pᵀ(PPᵀ)⁻¹τ for full-row-rank blocks, batched; ``ok`` False where P loses rank."""
    A = Pg @ np.swapaxes(Pg, -1, -2)
    lam, ok = _safe_solve(A, tg, gram=True)
    return (np.swapaxes(Pg, -1, -2) @ lam[..., None])[..., 0], ok


def _closed_form(
    Pg: FloatArray,
    tg: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    kind: str,
    nv: FloatArray | None = None,
    pinv: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray, np.ndarray]:
    """Blocks with a one-dimensional null space spanned by a strictly positive n: f = P⁺τ + α n.

    The constraints lo ≤ f ≤ hi give α ∈ [α_lo, α_hi]; the minimum norm is at α = clip(0, α_lo, α_hi) (P⁺τ ⊥ n),
    the minimum maximum (and every other monotone objective, since f is increasing in α) at α_lo. Returns f, the
    block maximum t and ``ok`` (False where n is not strictly positive or the interval is empty)."""
    if nv is None:
        nv = _null_vector(Pg)
    big = _lastmax(np.abs(nv))
    pos = _lastall(nv > 1e-12 * big[..., None]) & (big > 0)
    if pinv is None:
        f0, ok0 = _pinv_apply(Pg, tg)
    else:
        f0, ok0 = (pinv @ tg[..., None])[..., 0], pos
    ns = np.where(pos[..., None], nv, 1.0)
    a_lo = _lastmax((lo - f0) / ns)
    alpha = a_lo
    a_hi = None
    if np.isfinite(hi).any():
        a_hi = _lastmin((hi - f0) / ns)
        if kind != "min_max":
            alpha = np.maximum(a_lo, np.minimum(0.0, a_hi))
    elif kind != "min_max":
        alpha = np.maximum(a_lo, 0.0)  # (a_lo >= 0 anyway when lo >= 0: P+ tau is orthogonal to n > 0)
    f = f0 + alpha[..., None] * ns
    fmax = _lastmax(f)
    ok = pos & ok0
    if a_hi is not None:
        scale = np.maximum(_lastmax(np.abs(f)), _lastmax(lo))
        ok = ok & ((a_lo - a_hi) * _lastmax(ns) <= _KKT * scale)
    return f, fmax, ok


_SHORT_AXIS_MIN_SIZE = 4096


def _lastmax(x: np.ndarray) -> np.ndarray:
    """x.max(axis=-1), as a chain of elementwise maxima when the last axis is short and the array large (a
    reduction over a short last axis of a large batch is several times slower; for small arrays the chain's
    extra calls cost more)."""
    if 1 <= x.shape[-1] <= 8 and x.size >= _SHORT_AXIS_MIN_SIZE:
        out = x[..., 0]
        for i in range(1, x.shape[-1]):
            out = np.maximum(out, x[..., i])
        return out
    return x.max(axis=-1)


def _lastmin(x: np.ndarray) -> np.ndarray:
    if 1 <= x.shape[-1] <= 8 and x.size >= _SHORT_AXIS_MIN_SIZE:
        out = x[..., 0]
        for i in range(1, x.shape[-1]):
            out = np.minimum(out, x[..., i])
        return out
    return x.min(axis=-1)


def _lastsum(x: np.ndarray) -> np.ndarray:
    if 1 <= x.shape[-1] <= 8 and x.size >= _SHORT_AXIS_MIN_SIZE:
        out = x[..., 0]
        for i in range(1, x.shape[-1]):
            out = out + x[..., i]
        return out
    return x.sum(axis=-1)


def _lastall(x: np.ndarray) -> np.ndarray:
    if 1 <= x.shape[-1] <= 8 and x.size >= _SHORT_AXIS_MIN_SIZE:
        out = x[..., 0]
        for i in range(1, x.shape[-1]):
            out = out & x[..., i]
        return out
    return np.asarray(x.all(axis=-1))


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


def _fast_pinv(net: TendonNetwork, Pb: FloatArray, tb: FloatArray) -> tuple[FloatArray, np.ndarray]:
    """P⁺τ blockwise (P⁺ of a block-diagonal routing is block-diagonal)."""
    B = max(Pb.shape[0], tb.shape[0])
    f = np.zeros((B, net.n_tendons))
    ok = np.ones(B, dtype=bool)
    for grp in net._groups:
        J, T = grp.joints, grp.tendons
        nb, pb = J.shape[1], T.shape[1]
        if nb == 0:
            continue
        tg = tb[:, J]
        if pb == 0:
            ok &= (np.abs(tg) == 0).all(axis=(-1, -2))
            continue
        if grp.pinv is not None:
            fg, okg = (grp.pinv @ tg[..., None])[..., 0], np.ones(tg.shape[:2], dtype=bool)
        else:
            fg, okg = _pinv_apply(grp.P if grp.P is not None else Pb[:, J[:, :, None], T[:, None, :]], tg)
        f[:, T] = fg
        ok &= okg.all(axis=-1)
    return f, ok


def _where(index: tuple[int, ...] | None) -> str:
    return f" at batch index {index}" if index else ""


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


def _one(
    P: FloatArray, tau: FloatArray, lo: FloatArray, hi: FloatArray, method: str, index: tuple[int, ...] | None
) -> FloatArray:
    """Tensions for one posture by the generic solvers (NNLS least-distance QP, HiGHS LP)."""
    if method == "min_norm":
        return _ldp_min_norm(P, tau, lo, hi, index)
    if method == "min_max":
        # HiGHS's tolerances are absolute: solve the LP in units of unit moment arms and unit tensions.
        sP = float(np.abs(P).max()) or 1.0
        f0 = np.linalg.lstsq(P, tau, rcond=None)[0]
        fin = np.isfinite(hi)
        sF = max(float(np.abs(f0).max(initial=0.0)), float(lo.max()), float(hi[fin].max(initial=0.0))) or 1.0
        t = _lp_max(P / sP, tau / sP / sF, lo / sF, hi / sF, index)
        if t is None:
            _ldp_min_norm(P, tau, lo, hi, index)  # raises with the certificate
            raise SolverError(f"tendon_tensions: HiGHS found the min-max LP infeasible, NNLS did not{_where(index)}")
        # The tie-break QP on the box [f_min, t*], which is tight (a single point when the LP optimum is unique):
        # NNLS may fail on it at the first slack.
        for slack in (1e-12, 1e-10, 1e-8):
            try:
                return _ldp_min_norm(P, tau, lo, np.minimum(hi, (t + slack * max(1.0, t)) * sF), index)
            except (InfeasibleError, SolverError):
                continue
        return _ldp_min_norm(P, tau, lo, np.minimum(hi, (t + 1e-6 * max(1.0, t)) * sF), index)
    n, p = P.shape
    try:
        fN = _ldp_min_norm(P, np.zeros(n), np.ones(p), np.full(p, np.inf), index)
    except InfeasibleError as exc:
        raise NotForceClosureError(
            f"tendon_tensions: method='internal' needs a force-closure network, and this one has no strictly "
            f"positive internal tension{_where(index)}; "
            f"direction {np.array2string(np.asarray(exc.direction), precision=4)}",
            direction=exc.direction,
        ) from exc
    f0 = np.linalg.lstsq(P, tau, rcond=None)[0]
    if float(np.linalg.norm(P @ f0 - tau)) > 1e-9 * (float(np.linalg.norm(tau)) + 1e-300):  # pragma: no cover
        _ldp_min_norm(P, tau, lo, hi, index)
    alpha = float(np.max((lo - f0) / fN))
    f = f0 + alpha * fN
    if np.any(f > hi + _KKT * float(np.abs(f).max())):
        _ldp_min_norm(P, tau, lo, hi, index)  # raises if no tensions exist at all
        raise InfeasibleError(
            f"tendon_tensions: the P+ tau + alpha f_N form exceeds f_max{_where(index)} (the smallest alpha "
            f"meeting f_min gives max f = {float(f.max()):.4g}); tensions within the bounds exist: use "
            "method='min_max' or 'min_norm'",
            direction=None,
        )
    return f


def _distribute(
    net: TendonNetwork,
    Pb: FloatArray,
    tb: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    method: str,
    solver: str,
    batch: tuple[int, ...],
) -> FloatArray:
    B = tb.shape[0]
    p = net.n_tendons
    if solver == "generic":
        f = np.empty((B, p))
        ok = np.zeros(B, dtype=bool)
    elif method == "min_norm":
        f, ok = _fast_min_norm(net, Pb, tb, lo[None], hi[None])
    elif method == "min_max":
        f, ok = _fast_min_max(net, Pb, tb, lo[None], hi[None])
    else:
        fN, ok1 = _fast_min_norm(net, Pb, np.zeros((1, net.n_joints)), np.ones((1, p)), np.full((1, p), np.inf))
        f0, ok2 = _fast_pinv(net, Pb, tb)
        fN_s = np.where(ok1[:, None], fN, 1.0)
        alpha = np.max((lo - f0) / fN_s, axis=-1)
        f = f0 + alpha[:, None] * fN_s
        ok = ok1 & ok2 & np.all(f <= hi + _KKT * np.abs(f).max(axis=-1, keepdims=True), axis=-1)
    for b in np.flatnonzero(~ok):
        index = tuple(int(i) for i in np.unravel_index(b, batch)) if batch else None
        f[b] = _one(Pb[b if Pb.shape[0] > 1 else 0], tb[b], lo, hi, method, index)
    # The solvers accept bounds violated by rounding (a relative 1e-11 at most); clip, so that f >= f_min exactly.
    return np.clip(f, lo, hi, out=f)

"""The shared pieces of the tension solvers (private): the block structure of a routing, batched small linear
solves, the closed form of blocks with a one-dimensional null space and the tolerances.

See :mod:`handdyn.tendons._tensions` for how the solvers fit together.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray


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


def _short_axis(fold: np.ufunc, reduce: Callable[[np.ndarray], np.ndarray]) -> Callable[[np.ndarray], np.ndarray]:
    """A reduction over the last axis (``reduce``) that runs as a chain of elementwise ``fold`` calls when that axis
    is short and the array large (a reduction over a short last axis of a large batch is several times slower; for
    small arrays the chain's extra calls cost more)."""

    def last(x: np.ndarray) -> np.ndarray:
        if 1 <= x.shape[-1] <= 8 and x.size >= _SHORT_AXIS_MIN_SIZE:
            out = x[..., 0]
            for i in range(1, x.shape[-1]):
                out = fold(out, x[..., i])
            return out
        return reduce(x)

    return last


_lastmax = _short_axis(np.maximum, lambda x: x.max(axis=-1))
"""x.max(axis=-1)."""
_lastmin = _short_axis(np.minimum, lambda x: x.min(axis=-1))
"""x.min(axis=-1)."""
_lastsum = _short_axis(np.add, lambda x: x.sum(axis=-1))
"""x.sum(axis=-1)."""
_lastall = _short_axis(np.bitwise_and, lambda x: np.asarray(x.all(axis=-1)))
"""x.all(axis=-1) of a boolean array."""


def _batch_index(b: int, batch: tuple[int, ...]) -> tuple[int, ...] | None:
    """The multi-index of flat posture *b* in a batch of shape ``batch`` (None without a batch), for messages."""
    return tuple(int(i) for i in np.unravel_index(b, batch)) if batch else None


def _where(index: tuple[int, ...] | None) -> str:
    return f" at batch index {index}" if index else ""

"""Full row rank of many small matrices at once (private): the rank test the batched cone solver's callers need
first, decided by a compiled Householder QR and two bounds on σ_min/σ_max, and by the singular values for the rare
items near the threshold.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..._compiled import nb
from ..._validation import FloatArray

_opts: dict[str, Any] = {"cache": True, "nogil": True, "fastmath": False, "error_model": "numpy"}


@nb.njit(**_opts)
def _rank_kernel(G, rtol, out):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """out[b] = 1 if σ_min(G_b) > 2 rtol σ_max(G_b) for certain, 0 if σ_min < rtol σ_max / 2 for certain, −1 if
    undecided, from the Householder QR Gᵀ = Q R (R p×p) and the bounds
    1/(‖R⁻¹‖_F ‖R‖_F) ≤ σ_min/σ_max ≤ √p min|r_jj| / ‖R‖_F (σ_min ≤ |r_jj| for a triangular R)."""
    B, p, m = G.shape
    A = np.empty((m, p))
    X = np.empty((p, p))
    for b in range(B):
        for i in range(m):
            for j in range(p):
                A[i, j] = G[b, j, i]
        for j in range(p):  # A[j:, j:] <- H_j A[j:, j:], H_j = I - 2 u uᵀ/(uᵀu) with H_j A[j:, j] = alpha e_1
            nrm = 0.0
            for i in range(j, m):
                nrm += A[i, j] * A[i, j]
            nrm = math.sqrt(nrm)
            if nrm == 0.0:
                continue
            alpha = -nrm if A[j, j] >= 0 else nrm
            A[j, j] -= alpha  # u = A[j:, j] - alpha e_1
            uu = 0.0
            for i in range(j, m):
                uu += A[i, j] * A[i, j]
            for c in range(j + 1, p):
                t = 0.0
                for i in range(j, m):
                    t += A[i, j] * A[i, c]
                t *= 2.0 / uu
                for i in range(j, m):
                    A[i, c] -= t * A[i, j]
            A[j, j] = alpha
        fro = 0.0
        dmin = math.inf
        for i in range(p):
            dmin = min(dmin, abs(A[i, i]))
            for j in range(i, p):
                fro += A[i, j] * A[i, j]
        fro = math.sqrt(fro)
        if not fro > 0.0:
            out[b] = 0 if fro == 0.0 else -1
            continue
        if math.sqrt(p) * dmin / fro < 0.5 * rtol:
            out[b] = 0
            continue
        inv = 0.0  # ‖R⁻¹‖_F², column by column: R X = I
        for c in range(p):
            for i in range(p - 1, -1, -1):
                t = 1.0 if i == c else 0.0
                for j in range(i + 1, p):
                    t -= A[i, j] * X[j, c]
                X[i, c] = t / A[i, i]
                inv += X[i, c] * X[i, c]
        out[b] = 1 if 1.0 / (math.sqrt(inv) * fro) > 2.0 * rtol else -1


def full_row_rank(G: FloatArray, rtol: float) -> np.ndarray:
    """(B,) bool: σ_min(G_b) > rtol σ_max(G_b) for G (B, p, m) with m ≥ p, the test of ``numpy.linalg.svd``
    decided by a compiled QR and two bounds, and by the singular values for the rare items near the threshold."""
    B, p, m = G.shape
    if m < p:
        return np.zeros(B, dtype=bool)
    code = np.empty(B, dtype=np.int8)
    _rank_kernel(np.ascontiguousarray(G, dtype=np.float64), float(rtol), code)
    out = code == 1
    und = np.flatnonzero(code < 0)
    if und.size:
        s = np.linalg.svd(G[und], compute_uv=False)
        out[und] = s[:, -1] > rtol * s[:, 0]
    return out

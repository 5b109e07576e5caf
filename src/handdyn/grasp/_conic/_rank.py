"""Full row rank of many small matrices at once (private): the rank test the batched cone solver's callers need
first, decided by a compiled Householder QR and two bounds on σ_min/σ_max, and by the singular values for the rare
items near the threshold.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..._compiled import nb
from ..._compiled.linalg import householder_step, upper_fro2, upper_inv_fro2
from ..._compiled.options import OPTS as _OPTS
from ..._validation import FloatArray

_opts: dict[str, Any] = {**_OPTS}  # the shared compile options (typed for numba's stubs)


@nb.njit(**_opts)
def _rank_kernel(G, rtol, out):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """out[b] = 1 if σ_min(G_b) > 2 rtol σ_max(G_b) for certain, 0 if σ_min < rtol σ_max / 2 for certain, −1 if
    undecided, from the Householder QR Gᵀ = Q R (R p×p) and the bounds
    1/(‖R⁻¹‖_F ‖R‖_F) ≤ σ_min/σ_max ≤ √p min|r_jj| / ‖R‖_F (σ_min ≤ |r_jj| for a triangular R)."""
    B, p, m = G.shape
    A = np.empty((m, p))
    U = np.empty((m, p))
    beta = np.empty(p)
    X = np.empty((p, p))
    for b in range(B):
        for i in range(m):
            for j in range(p):
                A[i, j] = G[b, j, i]
        for j in range(p):  # A[j:, j:] <- H_j A[j:, j:]; a zero column stays (R[j, j] = 0)
            householder_step(A, j, U, beta)
        fro = upper_fro2(A, p)
        dmin = math.inf
        for i in range(p):
            dmin = min(dmin, abs(A[i, i]))
        fro = math.sqrt(fro)
        if not fro > 0.0:
            out[b] = 0 if fro == 0.0 else -1
            continue
        if math.sqrt(p) * dmin / fro < 0.5 * rtol:
            out[b] = 0
            continue
        inv = upper_inv_fro2(A, p, X)  # ‖R⁻¹‖_F²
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

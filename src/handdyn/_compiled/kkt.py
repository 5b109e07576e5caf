r"""The constrained equations of motion of one state, MLS (6.5)–(6.6): :math:`M\ddot q + A^T\lambda = r`,
:math:`A\ddot q + c = 0` (``handdyn.constrained.solve_constrained`` for a single state).

With :math:`M = LL^T`, :math:`Y = L^{-1}A^T`, :math:`z = L^{-1}r` and the Householder QR :math:`Y = Q_1R`:
:math:`\lambda = R^{-1}(Q_1^Tz + R^{-T}c)` (= :math:`(Y^TY)^{-1}(Y^Tz + c)` without forming :math:`Y^TY`, whose
condition number is the square of that of *Y*; *R* has the singular values of *Y*) and
:math:`\ddot q = L^{-T}(z - Y\lambda)`. The rank is decided by the bound
:math:`\sigma_{\min}/\sigma_{\max} \ge 1/(\|R^{-1}\|_F\|R\|_F)`: above ``rcond`` the constraints are independent
for certain; otherwise the caller decides with the singular values (the NumPy path, which also handles dependent
constraints).

Two entry points: :func:`kkt_solve_one` (the matrices, ``solve_constrained``) and :func:`kkt_dynamics_one` (the
terms M, C, N, A, Ȧ of a ``ConstrainedSystem`` and the state, ``constrained_dynamics``: r and c formed here, every
input checked for finiteness in the same call). The Cholesky factorisation and the triangular solves are the
helpers below; ``linalg.chol_solve`` fuses them into one solve and keeps no factor, which the KKT solve needs
(Y = L⁻¹Aᵀ).
"""

from __future__ import annotations

import math

import numpy as np

from .linalg import chol_factor
from .options import INLINE, OPTS, nb


@nb.njit(**INLINE)
def forward_sub(L, b, x):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """x = L⁻¹ b for a lower-triangular L (x may be b)."""
    n = L.shape[0]
    for i in range(n):
        t = b[i]
        for q in range(i):
            t -= L[i, q] * x[q]
        x[i] = t / L[i, i]


@nb.njit(**INLINE)
def backward_sub_t(L, b, x):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """x = L⁻ᵀ b for a lower-triangular L (x may be b)."""
    n = L.shape[0]
    for i in range(n - 1, -1, -1):
        t = b[i]
        for q in range(i + 1, n):
            t -= L[q, i] * x[q]
        x[i] = t / L[i, i]


@nb.njit(**INLINE)
def _symmetric_finite(M):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """Every entry finite and M symmetric to 1e-9 of its largest entry (``_validation.check_symmetric``'s
    tolerance: the Cholesky factorisation reads only the lower triangle)."""
    n = M.shape[0]
    scale = 1.0
    for i in range(n):
        for j in range(n):
            if not math.isfinite(M[i, j]):
                return False
            scale = max(scale, abs(M[i, j]))
    for i in range(n):
        for j in range(i):
            if not abs(M[i, j] - M[j, i]) <= 1e-9 * scale:
                return False
    return True


@nb.njit(**INLINE)
def _qr_multipliers(Y, z, c, rcond, lam, work):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """λ = R⁻¹(Q₁ᵀz + R⁻ᵀc) by a Householder QR of Y (n, k), with the rank bound, in the scratch ``work``
    (2nk + n + k² + k). Returns 0, or 2 when the rank is not certainly k. A kernel whose length is its algorithm
    (QR, the bound, two triangular solves)."""
    n, k = Y.shape
    R = work[: n * k].reshape((n, k))  # Householder QR in place: R in the upper triangle, the reflectors in U
    U = work[n * k : 2 * n * k].reshape((n, k))
    w = work[2 * n * k : 2 * n * k + n]  # becomes Qᵀ z
    X = work[2 * n * k + n : 2 * n * k + n + k * k].reshape((k, k))  # R⁻¹, for the rank bound
    u = work[2 * n * k + n + k * k : 2 * n * k + n + k * k + k]
    for i in range(n):
        w[i] = z[i]
        for j in range(k):
            R[i, j] = Y[i, j]
    for j in range(k):
        nrm = 0.0
        for i in range(j, n):
            nrm += R[i, j] * R[i, j]
        nrm = math.sqrt(nrm)
        if nrm == 0.0:
            return 2
        alpha = -nrm if R[j, j] >= 0 else nrm
        for i in range(j, n):
            U[i, j] = R[i, j]
        U[j, j] -= alpha
        uu = 0.0
        for i in range(j, n):
            uu += U[i, j] * U[i, j]
        beta = 2.0 / uu
        for col in range(j + 1, k):
            t = 0.0
            for i in range(j, n):
                t += U[i, j] * R[i, col]
            t *= beta
            for i in range(j, n):
                R[i, col] -= t * U[i, j]
        t = 0.0
        for i in range(j, n):
            t += U[i, j] * w[i]
        t *= beta
        for i in range(j, n):
            w[i] -= t * U[i, j]
        R[j, j] = alpha
    fro = 0.0
    for i in range(k):
        for j in range(i, k):
            fro += R[i, j] * R[i, j]
    inv = 0.0
    for col in range(k):
        for i in range(k - 1, -1, -1):
            t = 1.0 if i == col else 0.0
            for j in range(i + 1, k):
                t -= R[i, j] * X[j, col]
            X[i, col] = t / R[i, i]
            inv += X[i, col] * X[i, col]
    if not 1.0 / math.sqrt(inv * fro) > rcond:
        return 2
    # u = R⁻ᵀ c, then v = Qᵀz + u, lam = R⁻¹ v
    for i in range(k):
        t = c[i]
        for j in range(i):
            t -= R[j, i] * u[j]
        u[i] = t / R[i, i]
    for i in range(k - 1, -1, -1):
        t = w[i] + u[i]
        for j in range(i + 1, k):
            t -= R[i, j] * lam[j]
        lam[i] = t / R[i, i]
    return 0


@nb.njit(**INLINE)
def work_size(n, k):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """The length of the scratch array :func:`_kkt` takes (one allocation per call: each costs as much as the
    whole 4×4 solve)."""
    return n * n + 2 * n + n * k + 2 * n * k + n + k * k + k


@nb.njit(**INLINE)
def _kkt(M, A, r, c, rcond, ddq, lam, work):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """The solve of :func:`kkt_solve_one` (its status codes) on checked inputs, in the scratch ``work``
    (:func:`work_size`)."""
    n = M.shape[0]
    k = A.shape[0]
    if k > n:
        return 2
    L = work[: n * n].reshape((n, n))  # only its lower triangle is written and read
    z = work[n * n : n * n + n]
    col = work[n * n + n : n * n + 2 * n]
    Y = work[n * n + 2 * n : n * n + 2 * n + n * k].reshape((n, k))  # Y = L⁻¹ Aᵀ, column by column
    if not chol_factor(M, L):
        return 1
    forward_sub(L, r, z)  # z = L⁻¹ r
    for a in range(k):
        for i in range(n):
            col[i] = A[a, i]
        forward_sub(L, col, col)
        for i in range(n):
            Y[i, a] = col[i]
    if k:
        status = _qr_multipliers(Y, z, c, rcond, lam, work[n * n + 2 * n + n * k :])
        if status:
            return status
    for i in range(n):  # ddq = L⁻ᵀ (z − Y lam)
        t = z[i]
        for a in range(k):
            t -= Y[i, a] * lam[a]
        z[i] = t
    backward_sub_t(L, z, ddq)
    for i in range(n):
        if not math.isfinite(ddq[i]):
            return 4
    for a in range(k):
        if not math.isfinite(lam[a]):
            return 4
    return 0


@nb.njit(**OPTS)
def kkt_solve_one(M, A, r, c, rcond, ddq, lam):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """Writes ddq (n,) and lam (k,); returns 0 (solved, rank k, a finite result), 1 (M not positive definite),
    2 (the rank is not certainly k: use the singular values), 3 (M not finite, or not symmetric to 1e-9 of its
    largest entry) or 4 (a non-finite result: overflow; the checked path decides)."""
    if not _symmetric_finite(M):
        return 3  # the checked path names the entry
    return _kkt(M, A, r, c, rcond, ddq, lam, np.empty(work_size(M.shape[0], A.shape[0])))


@nb.njit(**INLINE)
def _finite_all(x):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    for v in x.flat:
        if not math.isfinite(v):
            return False
    return True


@nb.njit(**OPTS)
def states_finite(q, dq, F):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """Whether every entry of the three 1-D arrays is finite (one call for a state's q, q̇ and F)."""
    return _finite_all(q) and _finite_all(dq) and _finite_all(F)


@nb.njit(**OPTS)
def kkt_dynamics_one(M, C, N, A, Ad, dq, F, rcond, out):  # type: ignore[no-untyped-def]  # pragma: no cover
    r"""The constrained dynamics of one state from the terms of MLS (6.5): r = F − C q̇ − N (F of length 0 means
    zero), c = Ȧ q̇, then :func:`kkt_solve_one`; writes (q̈, λ) into ``out`` (n + k,). Same status codes, 3 also
    for a non-finite C, N, A or Ȧ (the checked path names it)."""
    n = M.shape[0]
    k = A.shape[0]
    if not (_symmetric_finite(M) and _finite_all(C) and _finite_all(N) and _finite_all(A) and _finite_all(Ad)):
        return 3
    work = np.empty(n + k + work_size(n, k))
    r = work[:n]
    c = work[n : n + k]
    for i in range(n):
        t = F[i] if F.shape[0] else 0.0
        t -= N[i]
        for j in range(n):
            t -= C[i, j] * dq[j]
        r[i] = t
    for a in range(k):
        t = 0.0
        for j in range(n):
            t += Ad[a, j] * dq[j]
        c[a] = t
    return _kkt(M, A, r, c, rcond, out[:n], out[n:], work[n + k :])


@nb.njit(**OPTS)
def kkt_solve_batch(M, A, r, c, rcond, ddq, lam):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """:func:`kkt_solve_one` for every state of (B, n, n), (B, k, n), (B, n), (B, k) into ddq (B, n), lam (B, k),
    one scratch array for all; returns the number of states it did not solve (0: all solved; else the caller
    takes the NumPy path, which decides the rank and names the problem)."""
    B = M.shape[0]
    n = M.shape[1]
    k = A.shape[1]
    work = np.empty(work_size(n, k))
    bad = 0
    for b in range(B):
        if not _symmetric_finite(M[b]) or _kkt(M[b], A[b], r[b], c[b], rcond, ddq[b], lam[b], work) != 0:
            bad += 1
    return bad

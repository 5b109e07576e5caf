"""Small dense linear algebra: LU with partial pivoting and its solves, Cholesky and its solves, Householder QR
steps and the Frobenius norms of the rank bound, finiteness checks.

Hand-written loops instead of LAPACK calls: the matrices are small (≤ ~40) and these run inside the kernels without
leaving compiled code. The LU layout is LAPACK getrf's (``scipy.linalg.lu_factor``'s).
"""

from __future__ import annotations

import math

import numpy as np

from .options import INLINE, OPTS, nb


@nb.njit(**INLINE)
def row_finite(x: np.ndarray, b: int) -> bool:  # pragma: no cover - compiled
    """Whether every entry of row b of a 2-D array is finite."""
    for i in range(x.shape[1]):
        if not math.isfinite(x[b, i]):
            return False
    return True


@nb.njit(**OPTS)
def all_finite(x: np.ndarray) -> bool:  # pragma: no cover - compiled
    """Whether every entry of a C-contiguous array is finite."""
    flat = x.reshape(x.size)
    for i in range(flat.shape[0]):
        if not math.isfinite(flat[i]):
            return False
    return True


@nb.njit(**INLINE)
def lu_factor(A, piv):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """In-place LU with partial pivoting (LAPACK getrf / scipy.linalg.lu_factor layout: row k was swapped with
    row piv[k]). Returns the ratio of the smallest to the largest |U_kk| (0 for an exactly singular matrix)."""
    n = A.shape[0]
    umax = 0.0
    umin = np.inf
    for k in range(n):
        p = k
        best = abs(A[k, k])
        for i in range(k + 1, n):
            v = abs(A[i, k])
            if v > best:
                best, p = v, i
        piv[k] = p
        if p != k:
            for j in range(n):
                A[k, j], A[p, j] = A[p, j], A[k, j]
        d = A[k, k]
        umax = max(umax, abs(d))
        umin = min(umin, abs(d))
        if d == 0.0:
            continue
        for i in range(k + 1, n):
            A[i, k] /= d
            f = A[i, k]
            if f != 0.0:
                for j in range(k + 1, n):
                    A[i, j] -= f * A[k, j]
    return umin / umax if umax > 0 else 0.0


@nb.njit(**OPTS)
def lu_factor_checked(A, piv):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """lu_factor as a callable kernel: returns the pivot ratio."""
    return lu_factor(A, piv)


@nb.njit(**INLINE)
def lu_solve_mat(LU, piv, B, trans):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """Solve A X = B (trans False) or Aᵀ X = B (trans True) in place on B (n, r), from lu_factor's output."""
    n = LU.shape[0]
    r = B.shape[1]
    if not trans:
        for k in range(n):
            p = piv[k]
            if p != k:
                for c in range(r):
                    B[k, c], B[p, c] = B[p, c], B[k, c]
        for i in range(n):
            for k in range(i):
                f = LU[i, k]
                for c in range(r):
                    B[i, c] -= f * B[k, c]
        for i in range(n - 1, -1, -1):
            for k in range(i + 1, n):
                f = LU[i, k]
                for c in range(r):
                    B[i, c] -= f * B[k, c]
            d = LU[i, i]
            for c in range(r):
                B[i, c] /= d
    else:
        for i in range(n):  # Uᵀ y = b
            for k in range(i):
                f = LU[k, i]
                for c in range(r):
                    B[i, c] -= f * B[k, c]
            d = LU[i, i]
            for c in range(r):
                B[i, c] /= d
        for i in range(n - 1, -1, -1):  # Lᵀ z = y
            for k in range(i + 1, n):
                f = LU[k, i]
                for c in range(r):
                    B[i, c] -= f * B[k, c]
        for k in range(n - 1, -1, -1):
            p = piv[k]
            if p != k:
                for c in range(r):
                    B[k, c], B[p, c] = B[p, c], B[k, c]


@nb.njit(**OPTS)
def lu_solve_vec(LU, piv, b, trans):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """x = A⁻¹ b (or A⁻ᵀ b) from lu_factor's output."""
    B = np.empty((b.shape[0], 1))
    for i in range(b.shape[0]):
        B[i, 0] = b[i]
    lu_solve_mat(LU, piv, B, trans)
    return B[:, 0].copy()


@nb.njit(**INLINE)
def chol_factor(A, L):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """The lower Cholesky factor of a small symmetric positive definite A (its lower triangle read) into the lower
    triangle of L. Returns False at the first pivot that is not positive (NaN included)."""
    n = A.shape[0]
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if not s > 0.0:
            return False
        L[j, j] = math.sqrt(s)
        for i in range(j + 1, n):
            t = A[i, j]
            for k in range(j):
                t -= L[i, k] * L[j, k]
            L[i, j] = t / L[j, j]
    return True


@nb.njit(**INLINE)
def chol_solve_factored(L, b, out):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """out = (L Lᵀ)⁻¹ b from :func:`chol_factor`'s L, by the two triangular solves (out may be b)."""
    n = L.shape[0]
    for i in range(n):
        t = b[i]
        for k in range(i):
            t -= L[i, k] * out[k]
        out[i] = t / L[i, i]
    for i in range(n - 1, -1, -1):
        t = out[i]
        for k in range(i + 1, n):
            t -= L[k, i] * out[k]
        out[i] = t / L[i, i]


@nb.njit(**INLINE)
def chol_solve(A, b, out, L):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """out = A⁻¹ b for a small symmetric positive definite A (Cholesky into L). Returns False if A is not PD."""
    if not chol_factor(A, L):
        return False
    chol_solve_factored(L, b, out)
    return True


@nb.njit(**INLINE)
def householder_step(A, j, U, beta):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """Step j of the Householder QR of A (m, p) in place: H_j = I − β_j u_j u_jᵀ applied to A[j:, j:], with
    u_j = A[j:, j] − α e_1 stored in U[:, j] (zero above row j), β_j = 2/u_jᵀu_j in beta[j] and R[j, j] = α =
    −sign(A[j, j]) ‖A[j:, j]‖ left in A[j, j]. Returns False (A untouched) for a zero column."""
    m, p = A.shape
    nrm = 0.0
    for i in range(j, m):
        nrm += A[i, j] * A[i, j]
    nrm = math.sqrt(nrm)
    if nrm == 0.0:
        return False
    alpha = -nrm if A[j, j] >= 0 else nrm
    for i in range(j, m):
        U[i, j] = A[i, j]
    U[j, j] -= alpha
    uu = 0.0
    for i in range(j, m):
        uu += U[i, j] * U[i, j]
    beta[j] = 2.0 / uu
    for c in range(j + 1, p):
        t = 0.0
        for i in range(j, m):
            t += U[i, j] * A[i, c]
        t *= beta[j]
        for i in range(j, m):
            A[i, c] -= t * U[i, j]
    A[j, j] = alpha
    return True


@nb.njit(**INLINE)
def upper_fro2(R, k):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """‖R‖_F² of the upper triangle of R[:k, :k]."""
    fro = 0.0
    for i in range(k):
        for j in range(i, k):
            fro += R[i, j] * R[i, j]
    return fro


@nb.njit(**INLINE)
def upper_inv_fro2(R, k, X):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """‖R⁻¹‖_F² for the upper triangle of R[:k, :k], by back substitution column by column (R X = I into X (k, k)):
    with ‖R‖_F, the bound σ_min/σ_max ≥ 1/(‖R⁻¹‖_F ‖R‖_F) of the rank tests."""
    inv = 0.0
    for c in range(k):
        for i in range(k - 1, -1, -1):
            t = 1.0 if i == c else 0.0
            for j in range(i + 1, k):
                t -= R[i, j] * X[j, c]
            X[i, c] = t / R[i, i]
            inv += X[i, c] * X[i, c]
    return inv

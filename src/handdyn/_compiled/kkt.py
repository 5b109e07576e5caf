r"""The constrained equations of motion of one state, MLS (6.5)–(6.6): :math:`M\ddot q + A^T\lambda = r`,
:math:`A\ddot q + c = 0` (``handdyn.constrained.solve_constrained`` for a single state).

With :math:`M = LL^T`, :math:`Y = L^{-1}A^T`, :math:`z = L^{-1}r` and the Householder QR :math:`Y = Q_1R`:
:math:`\lambda = R^{-1}(Q_1^Tz + R^{-T}c)` (= :math:`(Y^TY)^{-1}(Y^Tz + c)` without forming :math:`Y^TY`, whose
condition number is the square of that of *Y*; *R* has the singular values of *Y*) and
:math:`\ddot q = L^{-T}(z - Y\lambda)`. The rank is decided by the bound
:math:`\sigma_{\min}/\sigma_{\max} \ge 1/(\|R^{-1}\|_F\|R\|_F)`: above ``rcond`` the constraints are independent
for certain; otherwise the caller decides with the singular values (the NumPy path, which also handles dependent
constraints).
"""

from __future__ import annotations

import math

import numpy as np

from .options import OPTS, nb


@nb.njit(**OPTS)
def kkt_solve_one(M, A, r, c, rcond, ddq, lam):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """Writes ddq (n,) and lam (k,); returns 0 (solved, rank k), 1 (M not positive definite), 2 (the rank is
    not certainly k: use the singular values) or 3 (M not finite, or not symmetric to 1e-9 of its largest entry,
    the tolerance of ``_validation.check_symmetric``: the Cholesky factorisation reads only the lower triangle).

    A compiled kernel whose length is its algorithm (symmetry test, Cholesky, forward substitutions, Householder QR
    with the rank bound, the two triangular solves for λ, the back substitution for q̈), one loop nest without
    calls."""
    n = M.shape[0]
    k = A.shape[0]
    if k > n:
        return 2
    scale = 1.0
    for i in range(n):
        for j in range(n):
            if not math.isfinite(M[i, j]):
                return 3  # the checked path names the non-finite entry
            scale = max(scale, abs(M[i, j]))
    for i in range(n):
        for j in range(i):
            if not abs(M[i, j] - M[j, i]) <= 1e-9 * scale:
                return 3
    L = np.zeros((n, n))
    for j in range(n):
        s = M[j, j]
        for i in range(j):
            s -= L[j, i] * L[j, i]
        if not s > 0.0:
            return 1
        L[j, j] = math.sqrt(s)
        for i in range(j + 1, n):
            t = M[i, j]
            for q in range(j):
                t -= L[i, q] * L[j, q]
            L[i, j] = t / L[j, j]
    # z = L⁻¹ r and Y = L⁻¹ Aᵀ (forward substitution, column by column)
    z = np.empty(n)
    Y = np.empty((n, k))
    for i in range(n):
        t = r[i]
        for q in range(i):
            t -= L[i, q] * z[q]
        z[i] = t / L[i, i]
        for a in range(k):
            t = A[a, i]
            for q in range(i):
                t -= L[i, q] * Y[q, a]
            Y[i, a] = t / L[i, i]
    lam_v = np.empty(k)
    if k:
        R = Y.copy()  # Householder QR in place: R in the upper triangle, the reflectors in U
        U = np.zeros((n, k))
        w = z.copy()  # becomes Qᵀ z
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
        X = np.empty((k, k))  # R⁻¹, for the rank bound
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
        u = np.empty(k)  # u = R⁻ᵀ c, then v = Qᵀz + u, lam = R⁻¹ v
        for i in range(k):
            t = c[i]
            for j in range(i):
                t -= R[j, i] * u[j]
            u[i] = t / R[i, i]
        for i in range(k - 1, -1, -1):
            t = w[i] + u[i]
            for j in range(i + 1, k):
                t -= R[i, j] * lam_v[j]
            lam_v[i] = t / R[i, i]
    # ddq = L⁻ᵀ (z − Y lam)
    for i in range(n):
        t = z[i]
        for a in range(k):
            t -= Y[i, a] * lam_v[a]
        z[i] = t
    for i in range(n - 1, -1, -1):
        t = z[i]
        for q in range(i + 1, n):
            t -= L[q, i] * ddq[q]
        ddq[i] = t / L[i, i]
    for a in range(k):
        lam[a] = lam_v[a]
    return 0

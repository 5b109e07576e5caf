r"""The closed-form terms of a planar chain of revolute joints whose loop is closed (the four-bar linkage of
MLS Figure 6.1, ``handdyn.systems.four_bar``): M, C, N of the open chain and A, Ȧ of the loop closure.

With :math:`\phi_i = q_1 + \dots + q_i`, joint positions :math:`p_j = \sum_{a<j} l_a e_a`, centres of mass
:math:`c_i = p_i + r_il_ie_i` and :math:`u_{ij} = c_i - p_j` (j ≤ i, else 0):
:math:`M_{jk} = \sum_i m_iu_{ij}\cdot u_{ik} + I_i[j, k \le i]`,
:math:`\partial M_{jk}/\partial q_l = \sum_i m_i\big(u_{i,\max(j,l)}\times u_{ik} + u_{i,\max(k,l)}\times u_{ij}\big)`
(planar cross products), C from the Christoffel symbols (MLS (4.22)), gravity along −y
:math:`N_j = g\sum_i m_i(u_{ij})_x`; the loop :math:`h = (\sum l_i\cos\phi_i, \sum l_i\sin\phi_i, \sum q_i - 2\pi)`,
:math:`A = \partial h/\partial q`, :math:`\dot A = \sum_l \partial A/\partial q_l\,\dot q_l`.
The same formulas as the NumPy ``_PlanarChain`` of ``handdyn.systems`` (the tests compare the two).
"""

from __future__ import annotations

import math

import numpy as np

from .options import INLINE, OPTS, nb


@nb.njit(**INLINE)
def _loop_terms(P, q, dq, M, C, N, A, Ad):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """One state. P = (l (n), m (n), r (n), I (n), g). A kernel whose length is its algorithm (kinematics, M,
    ∂M/∂q, the Christoffel sums, gravity, the loop's A and Ȧ)."""
    n = q.shape[0]
    work = np.empty(5 * n + 2 * n * n + n * n * n)  # one allocation: each costs as much as the arithmetic here
    cs = work[:n]
    sn = work[n : 2 * n]
    dphi = work[2 * n : 3 * n]
    px = work[3 * n : 4 * n]  # joint positions
    py = work[4 * n : 5 * n]
    ux = work[5 * n : 5 * n + n * n].reshape((n, n))  # u[i, j] = c_i - p_j, written and read for j <= i only
    uy = work[5 * n + n * n : 5 * n + 2 * n * n].reshape((n, n))
    dM = work[5 * n + 2 * n * n :].reshape((n, n, n))  # dM[j, k, l] = ∂M_jk/∂q_l
    phi = 0.0
    w = 0.0
    for i in range(n):
        phi += q[i]
        w += dq[i]
        cs[i] = math.cos(phi)
        sn[i] = math.sin(phi)
        dphi[i] = w
    x = 0.0
    y = 0.0
    for j in range(n):
        px[j] = x
        py[j] = y
        x += P[j] * cs[j]
        y += P[j] * sn[j]
    for i in range(n):
        cx = px[i] + P[2 * n + i] * P[i] * cs[i]
        cy = py[i] + P[2 * n + i] * P[i] * sn[i]
        for j in range(i + 1):
            ux[i, j] = cx - px[j]
            uy[i, j] = cy - py[j]
    g = P[4 * n]
    for j in range(n):
        t = 0.0
        for i in range(j, n):
            t += P[n + i] * ux[i, j]
        N[j] = g * t
        for k in range(n):
            s = 0.0
            for i in range(max(j, k), n):
                s += P[n + i] * (ux[i, j] * ux[i, k] + uy[i, j] * uy[i, k]) + P[3 * n + i]
            M[j, k] = s
    for j in range(n):
        for k in range(n):
            for l in range(n):
                s = 0.0
                a = max(j, l)
                b = max(k, l)
                for i in range(max(a, b), n):  # both products vanish unless j, k, l <= i
                    s += P[n + i] * (
                        ux[i, a] * uy[i, k] - uy[i, a] * ux[i, k] + ux[i, b] * uy[i, j] - uy[i, b] * ux[i, j]
                    )
                dM[j, k, l] = s
    for i in range(n):  # C_ij = ½ Σ_k (∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_kj/∂q_i) q̇_k
        for j in range(n):
            s = 0.0
            for k in range(n):
                s += (dM[i, j, k] + dM[i, k, j] - dM[k, j, i]) * dq[k]
            C[i, j] = 0.5 * s
    sc = 0.0
    ss = 0.0
    sdc = 0.0
    sds = 0.0
    for j in range(n - 1, -1, -1):  # suffix sums over i >= j
        lc = P[j] * cs[j]
        ls = P[j] * sn[j]
        sc += lc
        ss += ls
        sdc += lc * dphi[j]
        sds += ls * dphi[j]
        A[0, j] = -ss
        A[1, j] = sc
        A[2, j] = 1.0
        Ad[0, j] = -sdc
        Ad[1, j] = -sds
        Ad[2, j] = 0.0


@nb.njit(**OPTS)
def loop_terms_one(P, q, dq, MC, N, AA):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """One state: M, C into MC (2, n, n), N (n,), A, Ȧ into AA (2, 3, n)."""
    _loop_terms(P, q, dq, MC[0], MC[1], N, AA[0], AA[1])
    return 0


@nb.njit(**OPTS)
def loop_terms_batch(P, q, dq, M, C, N, A, Ad):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """Every state of q, dq (B, n): M, C (B, n, n), N (B, n), A, Ȧ (B, 3, n)."""
    for b in range(q.shape[0]):
        _loop_terms(P, q[b], dq[b], M[b], C[b], N[b], A[b], Ad[b])
    return 0

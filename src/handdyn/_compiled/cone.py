"""The second-order-cone QP of grasp force optimisation, by a warm-started active set (handdyn.control).

One kernel, :func:`cone_qp_active_set`; its length is its algorithm (assembly of the KKT system of the active set,
Newton steps, then one active-set change), kept in one piece so that it reads as one method.
"""

from __future__ import annotations

import math

import numpy as np

from .linalg import lu_factor, lu_solve_mat
from .options import OPTS, nb


@nb.njit(**OPTS)
def cone_qp_active_set(P, G, W, r, nidx, nlen, ncoef, nnorm, ln, lsign, lb, cinfo, ccoef, ncon, lcon, act_n, act_l,
                       act_a, f, lam, nu_n, nu_l, nu_a, tol, maxit, maxchanges):  # type: ignore[no-untyped-def]  # pragma: no cover
    """min ½(f − r)ᵀP(f − r) s.t. G f = W, ‖f[nidx_j]‖ ≤ ncoef_j f[nnorm_j] (norm constraints: friction, torsion) and
    lsign_j f[ln_j] ≤ lb_j (normal-force bounds), by Newton's method on the KKT equations of an active set, warm
    started from (f, lam, nu, act) and corrected by adding the most violated / dropping the most negative
    multiplier up to ``maxchanges`` times. Status: 0 optimal (KKT to tol), 1 no convergence, 2 active-set
    changes exhausted.

    Contacts at the apex of their cone (``act_a``; contact c: components cinfo[c, 0] + (0..cinfo[c, 1]), kind
    cinfo[c, 2] = 0 point, 1 soft, 3 planar point (2 frictionless and 4 rigid never are), coefficients
    ccoef[c] = (μ, γ)) are held at f_c = 0 by equality rows with multipliers η_c (``nu_a``); the apex is optimal
    when −η_c lies in the dual cone FC_c* (else the contact leaves it, one change). A norm constraint that becomes
    active at a zero tangential force puts its contact (``ncon``) at the apex; the constraints of a contact at the
    apex are left out (``ncon``, ``lcon``).

    Long by design, its length is its algorithm (per active set: assemble the KKT residual and Jacobian, with the
    gradient and Hessian of each active norm constraint; Newton steps; then test optimality and change the set by
    one constraint), one loop nest whose pieces share every index and array."""
    m = f.shape[0]
    d = W.shape[0]
    K = nlen.shape[0]
    L = ln.shape[0]
    for _change in range(maxchanges + 1):
        na = 0
        for c in range(act_a.shape[0]):
            if act_a[c]:
                na += cinfo[c, 1]
        for j in range(K):
            if act_a[ncon[j]]:
                act_n[j] = False
            if act_n[j]:
                na += 1
        for j in range(L):
            if lcon[j] >= 0 and act_a[lcon[j]]:
                act_l[j] = False
            if act_l[j]:
                na += 1
        n = m + d + na
        A = np.empty((n, n))
        rhs = np.empty((n, 1))
        piv = np.empty(n, dtype=np.int32)
        converged = False
        for _it in range(maxit):
            for i in range(n):
                for k in range(n):
                    A[i, k] = 0.0
            # residual r1 = P (f − r) + Gᵀλ + Σ ν ∇c
            for i in range(m):
                s = 0.0
                for k in range(m):
                    A[i, k] = P[i, k]
                    s += P[i, k] * (f[k] - r[k])
                for a in range(d):
                    s += G[a, i] * lam[a]
                rhs[i, 0] = s
            for a in range(d):
                s = -W[a]
                for i in range(m):
                    s += G[a, i] * f[i]
                    A[m + a, i] = G[a, i]
                    A[i, m + a] = G[a, i]
                rhs[m + a, 0] = s
            row = m + d
            bad = -1
            for c in range(act_a.shape[0]):
                if act_a[c]:
                    for q in range(cinfo[c, 1]):
                        i = cinfo[c, 0] + q
                        A[row, i] = 1.0
                        A[i, row] = 1.0
                        rhs[i, 0] += nu_a[c, q]
                        rhs[row, 0] = f[i]
                        row += 1
            for j in range(K):
                if not act_n[j]:
                    continue
                nt = 0.0
                for q in range(nlen[j]):
                    nt += f[nidx[j, q]] ** 2
                nt = math.sqrt(nt)
                if nt < 1e-14:
                    bad = ncon[j]
                    break
                c = nt - ncoef[j] * f[nnorm[j]]
                for q in range(nlen[j]):
                    iq = nidx[j, q]
                    gq = f[iq] / nt
                    A[row, iq] = gq
                    A[iq, row] = gq
                    rhs[iq, 0] += nu_n[j] * gq
                    # Hessian of ‖f_t‖: (I − t tᵀ)/‖f_t‖
                    for q2 in range(nlen[j]):
                        iq2 = nidx[j, q2]
                        h = -f[iq] * f[iq2] / (nt * nt * nt)
                        if q == q2:
                            h += 1.0 / nt
                        A[iq, iq2] += nu_n[j] * h
                A[row, nnorm[j]] = -ncoef[j]
                A[nnorm[j], row] = -ncoef[j]
                rhs[nnorm[j], 0] += -ncoef[j] * nu_n[j]
                rhs[row, 0] = c
                row += 1
            if bad >= 0:
                break
            for j in range(L):
                if not act_l[j]:
                    continue
                A[row, ln[j]] = lsign[j]
                A[ln[j], row] = lsign[j]
                rhs[ln[j], 0] += lsign[j] * nu_l[j]
                rhs[row, 0] = lsign[j] * f[ln[j]] - lb[j]
                row += 1
            res = 0.0
            for i in range(n):
                res = max(res, abs(rhs[i, 0]))
            if res < tol:
                converged = True
                break
            for i in range(n):
                rhs[i, 0] = -rhs[i, 0]
            ratio = lu_factor(A, piv)
            if not ratio > 1e-14:
                return 1
            lu_solve_mat(A, piv, rhs, False)
            for i in range(m):
                f[i] += rhs[i, 0]
            for a in range(d):
                lam[a] += rhs[m + a, 0]
            row = m + d
            for c in range(act_a.shape[0]):
                if act_a[c]:
                    for q in range(cinfo[c, 1]):
                        nu_a[c, q] += rhs[row, 0]
                        row += 1
            for j in range(K):
                if act_n[j]:
                    nu_n[j] += rhs[row, 0]
                    row += 1
            for j in range(L):
                if act_l[j]:
                    nu_l[j] += rhs[row, 0]
                    row += 1
        if bad >= 0:  # an active norm constraint reached a zero tangential force: the contact goes to its apex
            act_a[bad] = True
            for q in range(4):
                nu_a[bad, q] = 0.0
            continue
        if not converged:
            return 1
        leave = -1
        for c in range(act_a.shape[0]):  # the apex multipliers: −η_c in FC_c*
            if act_a[c] and leave < 0:
                kind, o = cinfo[c, 2], cinfo[c, 0]
                mu_c, ga_c = ccoef[c, 0], ccoef[c, 1]
                if kind == 3:
                    dm = -nu_a[c, 1] - mu_c * abs(nu_a[c, 0])
                else:
                    dm = -nu_a[c, 2] - mu_c * math.sqrt(nu_a[c, 0] ** 2 + nu_a[c, 1] ** 2)
                    if kind == 1:
                        dm -= ga_c * abs(nu_a[c, 3])
                if dm < -tol:
                    leave = c
                for q in range(cinfo[c, 1]):
                    f[o + q] = 0.0
        if leave >= 0:  # the contact leaves its apex (its constraints inactive; the next set adds what it violates)
            act_a[leave] = False
            for q in range(4):
                nu_a[leave, q] = 0.0
            continue
        # optimality: inactive constraints feasible, active multipliers non-negative
        worst_c, jc, kind_c = tol, -1, 0
        for j in range(K):
            if act_n[j] or act_a[ncon[j]]:
                continue
            nt = 0.0
            for q in range(nlen[j]):
                nt += f[nidx[j, q]] ** 2
            c = math.sqrt(nt) - ncoef[j] * f[nnorm[j]]
            if c > worst_c:
                worst_c, jc, kind_c = c, j, 0
        for j in range(L):
            if act_l[j] or (lcon[j] >= 0 and act_a[lcon[j]]):
                continue
            c = lsign[j] * f[ln[j]] - lb[j]
            if c > worst_c:
                worst_c, jc, kind_c = c, j, 1
        worst_m, jm, kind_m = -tol, -1, 0
        for j in range(K):
            if act_n[j] and nu_n[j] < worst_m:
                worst_m, jm, kind_m = nu_n[j], j, 0
        for j in range(L):
            if act_l[j] and nu_l[j] < worst_m:
                worst_m, jm, kind_m = nu_l[j], j, 1
        if jc < 0 and jm < 0:
            return 0
        if jc >= 0:  # add the most violated constraint
            if kind_c == 0:
                act_n[jc] = True
                nu_n[jc] = 0.0
            else:
                act_l[jc] = True
                nu_l[jc] = 0.0
        else:  # drop the most negative multiplier
            if kind_m == 0:
                act_n[jm] = False
                nu_n[jm] = 0.0
            else:
                act_l[jm] = False
                nu_l[jm] = 0.0
    return 2


@nb.njit(**OPTS)
def cone_active_set_of(f, nidx, nlen, ncoef, nnorm, ln, lsign, lb, cinfo, tol, act_n, act_l, act_a):  # type: ignore[no-untyped-def]  # pragma: no cover
    """The active set of an approximate solution f for :func:`cone_qp_active_set`: the constraints within ``tol``
    of equality, and the contacts (kinds 0, 1, 3) whose every component is within ``tol`` of zero (at the apex)."""
    for j in range(nlen.shape[0]):
        nt = 0.0
        for q in range(nlen[j]):
            nt += f[nidx[j, q]] ** 2
        act_n[j] = math.sqrt(nt) - ncoef[j] * f[nnorm[j]] > -tol
    for j in range(ln.shape[0]):
        act_l[j] = lsign[j] * f[ln[j]] - lb[j] > -tol
    for c in range(cinfo.shape[0]):
        k = cinfo[c, 2]
        at = k == 0 or k == 1 or k == 3
        for q in range(cinfo[c, 1]):
            if abs(f[cinfo[c, 0] + q]) > tol:
                at = False
        act_a[c] = at


@nb.njit(**OPTS)
def cone_margins_min(f, t1, t2, f4, normal, rolled, inv_mu, inv_gamma, rigid):  # type: ignore[no-untyped-def]  # pragma: no cover
    """The smallest cone margin f_n − max(‖f_t‖/μ, |f₄|/γ) over the contacts (``ConeStructure.margins``; rigid
    contacts +inf)."""
    out = math.inf
    for c in range(normal.shape[0]):
        if rigid[c]:
            continue
        a = f[t1[c]]
        tang = math.sqrt(a * a + f[t2[c]] ** 2) if rolled[c] else abs(a)
        tang = max(tang * inv_mu[c], abs(f[f4[c]]) * inv_gamma[c])
        out = min(out, f[normal[c]] - tang)
    return out

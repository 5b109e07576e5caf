r"""Polishing an interior-point solution of the contact-force program to the exact optimum (private solver step).

For :math:`\min \tfrac12 (f - f_r)^T P (f - f_r)` s.t. :math:`Gf = F_o`, :math:`f \in FC`, the interior-point
iterate fixes which contacts are unloaded (at the apex), which are on a friction-cone boundary and which are
inside (:func:`_active_set`); with that active set the optimality conditions are a small nonlinear system solved to
machine precision in a few Newton steps (:func:`_newton`). The result is accepted only if it satisfies every
optimality condition of the full problem (:func:`_optimal`: feasibility, multipliers of the right sign, apex
multipliers in the dual cones), so it is then the optimum. Without it the forces are accurate only to about the
square root of the solver tolerance when constraints are active.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..._validation import FloatArray
from ._structure import ConeStructure


class _ActiveSet(NamedTuple):
    """The constraints an interior-point solution holds with equality."""

    fixed: np.ndarray  # (m,) bool: force components fixed at zero (contacts at the apex)
    so: np.ndarray  # offsets of the contacts on their second-order boundary: mu f3 - |(f1, f2)| = 0
    smu: FloatArray  # their friction coefficients
    Alin: FloatArray  # (nl, m): active linear constraints a . f = 0
    apex: list[int]  # the contacts at the apex


def polish(
    f0: FloatArray, G: FloatArray, F_o: FloatArray, P: FloatArray, f_ref: FloatArray, st: ConeStructure
) -> FloatArray | None:
    r"""Refine an interior-point solution ``f0`` of :math:`\min \tfrac12 (f - f_r)^T P (f - f_r)` s.t.
    :math:`Gf = F_o`, :math:`f \in FC` to the exact KKT point of its active set (module docstring), or None when
    the active set read from ``f0`` is not the optimal one (the caller keeps the interior-point answer).

    Parameters
    ----------
    f0 : ndarray (m,)
        The interior-point solution.
    G : ndarray (p, m)
    F_o : ndarray (p,)
    P : ndarray (m, m)
        The (dense) quadratic term.
    f_ref : ndarray (m,)
    st : ConeStructure
        The cones of the contacts.
    """
    scale = 1.0 + float(np.abs(f0).max())
    act = _active_set(f0, st, 1e-6 * scale)
    if act is None:
        return None
    try:
        out = _newton(act, f0, G, F_o, P, f_ref, scale)
    except (ArithmeticError, np.linalg.LinAlgError):
        return None
    if out is None:
        return None
    f, lam, nu = out
    return f if _optimal(f, lam, nu, G, P, f_ref, st, act.apex, 1e-9 * scale) else None


def _active_set(f0: FloatArray, st: ConeStructure, tau: float) -> _ActiveSet | None:
    """The active set of ``f0`` (constraints within ``tau`` of equality), or None if every component is fixed."""
    layout = st.layout
    m = layout.m
    fixed = np.zeros(m, dtype=bool)
    soc: list[tuple[int, float]] = []  # (offset, mu): mu f3 - |(f1, f2)| = 0
    lin: list[FloatArray] = []  # a: a . f = 0
    apex: list[int] = []
    for i, model in enumerate(layout.models):
        o = layout.offsets[i]
        mu, gamma = float(st.mu[i]), float(st.gamma[i])
        mi = layout.sizes[i]
        fi = f0[o : o + mi]
        if model == "rigid":  # no constraint: always free
            continue
        if model == "frictionless":
            if fi[0] <= tau:
                fixed[o] = True
                apex.append(i)
            continue
        if float(np.linalg.norm(fi)) <= tau:
            fixed[o : o + mi] = True
            apex.append(i)
            continue
        if layout.planar:
            for sgn in (-1.0, 1.0):
                if mu * fi[1] + sgn * fi[0] <= tau * (1 + mu):
                    a = np.zeros(m)
                    a[o], a[o + 1] = sgn, mu
                    lin.append(a)
            continue
        if mu * fi[2] - float(np.hypot(fi[0], fi[1])) <= tau * (1 + mu):
            soc.append((o, mu))
        if model == "soft" and gamma * fi[2] - abs(fi[3]) <= tau * (1 + gamma):
            a = np.zeros(m)
            a[o + 2], a[o + 3] = gamma, -np.sign(fi[3])
            lin.append(a)
    if not np.any(~fixed):
        return None
    so = np.array([o for o, _ in soc], dtype=np.int64)
    smu = np.array([mu for _, mu in soc])
    return _ActiveSet(fixed, so, smu, np.array(lin).reshape(len(lin), m), apex)


def _newton(
    act: _ActiveSet, f0: FloatArray, G: FloatArray, F_o: FloatArray, P: FloatArray, f_ref: FloatArray, scale: float
) -> tuple[FloatArray, FloatArray, FloatArray] | None:
    """Newton's method on the KKT equations of the active set: (f, λ, ν), or None if it does not converge in six
    steps. Raises ArithmeticError when an active second-order constraint reaches its apex."""
    p, m = G.shape
    fixed, so, smu, Alin = act.fixed, act.so, act.smu, act.Alin
    free = ~fixed
    ns, nl = so.size, Alin.shape[0]
    nf, nc = int(free.sum()), ns + nl
    f = np.where(fixed, 0.0, f0)
    rows = np.arange(ns)
    A = np.zeros((nc, m))
    A[ns:] = Alin
    A[rows, so + 2] = smu
    free_idx = np.flatnonzero(free)
    n_k = nf + p + nc
    K = np.zeros((n_k, n_k))
    GF = G[:, free]
    K[:nf, nf : nf + p] = -GF.T
    K[nf : nf + p, :nf] = GF
    PF = P[np.ix_(free, free)]
    # position of the 2x2 tangential blocks of the active second-order constraints inside the free variables
    loc = np.searchsorted(free_idx, so)
    ii = loc[:, None, None] + np.array([0, 1])[None, :, None]
    jj = loc[:, None, None] + np.array([0, 1])[None, None, :]
    I2 = np.eye(2)

    def evaluate(f: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        ft = np.stack([f[so], f[so + 1]], axis=1)
        r = np.hypot(ft[:, 0], ft[:, 1])
        if ns and float(r.min()) <= 1e-300:
            raise ArithmeticError
        u = ft / r[:, None] if ns else ft
        A[rows, so] = -u[:, 0]
        A[rows, so + 1] = -u[:, 1]
        c = np.concatenate([smu * f[so + 2] - r, Alin @ f])
        return c, u, r

    c, u, r = evaluate(f)
    mult = np.linalg.lstsq(np.concatenate([G, A])[:, free].T, (P @ (f - f_ref))[free], rcond=None)[0]
    lam, nu = mult[:p], mult[p:]
    for _ in range(6):
        Gl, Anu = G.T @ lam, A.T @ nu
        r1 = (P @ (f - f_ref) - Gl - Anu)[free]
        r2 = G @ f - F_o
        res = max(float(np.abs(r1).max()), float(np.abs(r2).max()), float(np.abs(c).max()) if nc else 0.0)
        size = max(scale, float(np.abs(Gl).max()), float(np.abs(Anu).max()) if nc else 0.0)
        if res <= 1e-13 * size:  # rounding level of the terms of the KKT equations
            return f, lam, nu
        Hl = PF.copy()
        if ns:  # - sum nu_j Hess(c_j), c_j = mu f3 - |f_t|:  + nu_j (I - u u^T) / r on the tangential block
            np.add.at(Hl, (ii, jj), (nu[:ns] / r)[:, None, None] * (I2 - u[:, :, None] * u[:, None, :]))
        K[:nf, :nf] = Hl
        K[:nf, nf + p :] = -A[:, free].T
        K[nf + p :, :nf] = A[:, free]
        step = np.linalg.solve(K, -np.concatenate([r1, r2, c]))
        f[free] += step[:nf]
        lam = lam + step[nf : nf + p]
        nu = nu + step[nf + p :]
        c, u, r = evaluate(f)
    return None


def _optimal(
    f: FloatArray, lam: FloatArray, nu: FloatArray, G: FloatArray, P: FloatArray, f_ref: FloatArray,
    st: ConeStructure, apex: list[int], tol: float
) -> bool:
    """Whether the KKT point of the active set is the optimum of the full problem."""
    if nu.size and float(nu.min()) < -tol:
        return False  # an active constraint pulls: the active set was wrong
    if float(st.margins(f).min()) < -tol:  # feasible to the tolerance the interior-point answer has
        return False
    y = P @ (f - f_ref) - G.T @ lam  # the multipliers of the cone constraints
    layout = st.layout
    for i in apex:
        o, mi = layout.offsets[i], layout.sizes[i]
        if float(st.dual_margin(i, y[o : o + mi])) < -tol:
            return False
    return True

r"""The redundant grasp controller's tick (MLS §6.3 with §6.5.1) in two compiled calls, as the square one of
:mod:`.tick` (issue 11: the redundant tick ≤ 1.5× the square one; issue 15: the interpreter's cost per call, not the
arithmetic, dominated).

- :func:`redundant_tick_prepare` — everything the redundant law of :mod:`handdyn.control._grasp_redundant` computes
  before its internal-force program: the finiteness of the state and of the target, the rigid-motion check of g_d,
  the terms of :func:`.redundant.redundant_tick_terms` (J_h, J_h⁺, the consistent θ̇, J̇_hθ̇, M_f, C_f, N_f, M_o,
  C_o, N_o, ∇Σ log w_c, the fingers' singular values) and cond J_h, the SE(3) errors, the commanded acceleration
  a = a_d − K_v e_V − K_p e_g, the object's wrench M_o a + C_o V + N_o, the posture acceleration θ̈_N (nominal
  posture, joint-limit barrier, manipulability gradient), θ̈* = J_h⁺(Gᵀa − J̇_hθ̇) + (I − J_h⁺J_h)θ̈_N, the
  null-space torque M_f(I − J_h⁺J_h)θ̈_N and the fingers' inverse dynamics.
- :func:`redundant_tick_torques` — after the program: τ = J_hᵀ f + (M_f θ̈* + C_f θ̇ + N_f) and the model's contact
  forces J_h⁺ᵀ(τ − M_f θ̈* − C_f θ̇_c − N_f).

The arrays live in one preallocated float64 buffer ``work``, carved in the order of :data:`REDUNDANT_FIELDS` (N
joints, m constraint rows, d = 6 object velocities, k fingers); :func:`redundant_tick_views` gives NumPy views of the
same fields.
"""

from __future__ import annotations

import numpy as np

from .linalg import all_finite
from .options import INLINE, OPTS, nb
from .redundant import redundant_tick_terms
from .se3 import se3_errors
from .tick import finger_terms_at, in_se3_exact, torques_and_residual

#: The fields of a redundant tick's buffer, in order, with their shapes ("N", "m", "d", "k", 1 and 2 the sizes).
REDUNDANT_FIELDS = (
    ("J_h", ("m", "N")), ("L", ("m", "m")), ("J_pinv", ("N", "m")), ("dtheta", ("N",)), ("Jd_dtheta", ("m",)),
    ("M_f", ("N", "N")), ("C_f", ("N", "N")), ("N_f", ("N",)), ("M_o", ("d", "d")), ("C_o", ("d", "d")),
    ("N_o", ("d",)), ("grad_log_w", ("N",)), ("sigma", (2, "k")), ("cond", (1,)), ("e_g", ("d",)), ("e_V", ("d",)),
    ("a", ("d",)), ("W", ("d",)), ("ddtheta", ("N",)), ("finger", ("N",)), ("tau_N", ("N",)), ("tau", ("N",)),
    ("f_c", ("m",)),
)


def redundant_tick_views(N: int, m: int, d: int, k: int) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """A redundant tick's buffer (N joints, m constraint rows, d object velocities, k fingers): the flat float64
    ``work`` and a dict of NumPy views of :data:`REDUNDANT_FIELDS` into it."""
    sizes = {"N": N, "m": m, "d": d, "k": k, 1: 1, 2: 2}
    shapes = [tuple(sizes[s] for s in shape) for _, shape in REDUNDANT_FIELDS]
    work = np.zeros(sum(int(np.prod(s)) for s in shapes))
    views, pos = {}, 0
    for (name, _), shape in zip(REDUNDANT_FIELDS, shapes):
        n = int(np.prod(shape))
        views[name] = work[pos:pos + n].reshape(shape)
        pos += n
    return work, views


@nb.njit(**INLINE)
def _carve(work, N, m, d, k):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """The views of :data:`REDUNDANT_FIELDS` into ``work`` (same order as :func:`redundant_tick_views`)."""
    p = 0
    mN, mm, NN, dd = m * N, m * m, N * N, d * d
    Jh = work[p:p + mN].reshape((m, N)); p += mN  # noqa: E702
    L = work[p:p + mm].reshape((m, m)); p += mm  # noqa: E702
    Jp = work[p:p + mN].reshape((N, m)); p += mN  # noqa: E702
    dth = work[p:p + N]; p += N  # noqa: E702
    Jd = work[p:p + m]; p += m  # noqa: E702
    Mf = work[p:p + NN].reshape((N, N)); p += NN  # noqa: E702
    Cf = work[p:p + NN].reshape((N, N)); p += NN  # noqa: E702
    Nf = work[p:p + N]; p += N  # noqa: E702
    Mo = work[p:p + dd].reshape((d, d)); p += dd  # noqa: E702
    Co = work[p:p + dd].reshape((d, d)); p += dd  # noqa: E702
    No = work[p:p + d]; p += d  # noqa: E702
    grad = work[p:p + N]; p += N  # noqa: E702
    sig = work[p:p + 2 * k].reshape((2, k)); p += 2 * k  # noqa: E702
    cond = work[p:p + 1]; p += 1  # noqa: E702
    e_g = work[p:p + d]; p += d  # noqa: E702
    e_V = work[p:p + d]; p += d  # noqa: E702
    a = work[p:p + d]; p += d  # noqa: E702
    W = work[p:p + d]; p += d  # noqa: E702
    ddth = work[p:p + N]; p += N  # noqa: E702
    finger = work[p:p + N]; p += N  # noqa: E702
    tauN = work[p:p + N]; p += N  # noqa: E702
    tau = work[p:p + N]; p += N  # noqa: E702
    fc = work[p:p + m]
    return (Jh, L, Jp, dth, Jd, Mf, Cf, Nf, Mo, Co, No, grad, sig, cond, e_g, e_V, a, W, ddth, finger, tauN, tau,
            fc)


@nb.njit(**INLINE)
def _posture(theta, dth, nom, nKp, nKv, limits, use_limits, k_lim, grad, k_man, acc
             ):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    r"""θ̈_N = −K_N,v θ̇_c − K_N,p(θ − θ_nom) − k_lim ∇φ_lim + k_man ∇Σ log w_c into ``acc``, with the arithmetic of
    ``handdyn.control._grasp_redundant``'s null_space_acceleration and limit_gradient (θ clipped 0.1 % of the range
    inside the limits)."""
    for i in range(theta.shape[0]):
        s = -nKv * dth[i] - nKp * (theta[i] - nom[i])
        if use_limits and k_lim != 0.0:
            lo, hi = limits[0, i], limits[1, i]
            span = hi - lo
            eps = 1e-3 * span
            t = min(max(theta[i], lo + eps), hi - eps)
            s -= k_lim * (span**2 * (2.0 * t - hi - lo) / (4.0 * (hi - t) ** 2 * (t - lo) ** 2))
        if k_man != 0.0:
            s += k_man * grad[i]
        acc[i] = s


@nb.njit(**OPTS)
def redundant_tick_prepare(chains, grasp, theta, dtheta, g4, V, gd4, Vd, dVd, Kp, Kv, nom, nKp, nKv, limits,
                           use_limits, k_lim, k_man, check, measured, work
                           ):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """The redundant controller's tick up to its internal-force program (module docstring), into ``work``, for a
    spatial hand: ``chains``, ``grasp`` the plain tuples of the fingers' ChainPack and the hand's GraspPack; g4, V
    the object's pose and body twist; gd4, Vd, dVd the target; Kp, Kv (6, 6); ``nom`` (N,) the nominal posture,
    nKp, nKv the posture gains, ``limits`` (2, N) the joint limits (used with ``use_limits``), k_lim, k_man the
    barrier and manipulability gains; ``check`` the grasp-consistency test; ``measured``: the fingers' terms by
    Newton–Euler at the measured θ̇ (else M_f θ̈* + C_f θ̇_c + N_f).
    Status: 0 ok, 1 non-finite state, 2 J_h not of full row rank, 3 / 4 the consistency failures of
    :func:`.redundant.redundant_tick_terms`, 6 non-finite target, 7 g_d not a rigid motion.
    """
    N = theta.shape[0]
    d = V.shape[0]
    G = grasp[4]
    m = G.shape[1]
    k = chains[1].shape[0] - 1
    (Jh, L, Jp, dth, Jd, Mf, Cf, Nf, Mo, Co, No, grad, sig, cond, e_g, e_V, a, W, ddth, finger, tauN, _tau,
     _fc) = _carve(work, N, m, d, k)
    if not (all_finite(theta) and all_finite(dtheta) and all_finite(g4) and all_finite(V)):
        return 1
    if not (all_finite(gd4) and all_finite(Vd) and all_finite(dVd)):
        return 6
    if not in_se3_exact(gd4):
        return 7
    status = redundant_tick_terms(chains, grasp, theta, dtheta, g4, g4, V, check,
                                  (Jh, L, Jp, dth, Jd, Mf, Cf, Nf, Mo, Co, No, grad, sig))
    if status:
        return status
    lo = np.inf
    hi = 0.0
    for c in range(k):
        lo = min(lo, sig[0, c])
        hi = max(hi, sig[1, c])
    cond[0] = hi / lo if lo > 0.0 else np.inf
    # --- the SE(3) errors, a = a_d − K_v e_V − K_p e_g and the object's wrench W = M_o a + C_o V + N_o
    ad = np.empty(6)
    se3_errors(g4, V, gd4, Vd, dVd, e_g, e_V, ad)
    for i in range(d):
        s = ad[i]
        for j in range(d):
            s -= Kv[i, j] * e_V[j] + Kp[i, j] * e_g[j]
        a[i] = s
    for i in range(d):
        s = No[i]
        for j in range(d):
            s += Mo[i, j] * a[j] + Co[i, j] * V[j]
        W[i] = s
    # --- θ̈* = J⁺(Gᵀa − J̇θ̇) + (I − J⁺J)θ̈_N and τ_N = M_f (I − J⁺J)θ̈_N
    acc = np.empty(N)
    _posture(theta, dth, nom, nKp, nKv, limits, use_limits, k_lim, grad, k_man, acc)
    Ja = np.empty(m)
    rhs = np.empty(m)
    for r in range(m):
        s = 0.0
        t = -Jd[r]
        for j in range(N):
            s += Jh[r, j] * acc[j]
        for i in range(d):
            t += G[i, r] * a[i]
        Ja[r] = s
        rhs[r] = t
    null = np.empty(N)
    for j in range(N):
        s = acc[j]
        t = 0.0
        for r in range(m):
            s -= Jp[j, r] * Ja[r]
            t += Jp[j, r] * rhs[r]
        null[j] = s
        ddth[j] = t + s
    for i in range(N):
        s = 0.0
        for j in range(N):
            s += Mf[i, j] * null[j]
        tauN[i] = s
    # --- the fingers' terms M_f θ̈* + C_f θ̇ + N_f
    finger_terms_at(chains, theta, dtheta, ddth, dth, Mf, Cf, Nf, measured, finger)
    return 0


@nb.njit(**OPTS)
def redundant_tick_torques(work, f, N, m, d, k):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """τ = J_hᵀ f + finger and the model's contact forces f_c = J_h⁺ᵀ(τ − M_f θ̈* − C_f θ̇_c − N_f) into ``work``
    (after :func:`redundant_tick_prepare`). Returns whether τ and f_c are finite."""
    (Jh, _L, Jp, dth, _Jd, Mf, Cf, Nf, _Mo, _Co, _No, _grad, _sig, _cond, _e_g, _e_V, _a, _W, ddth, finger, _tauN,
     tau, fc) = _carve(work, N, m, d, k)
    pred = np.empty(N)
    torques_and_residual(Jh, f, finger, Mf, Cf, Nf, ddth, dth, tau, pred)
    for r in range(m):
        s = 0.0
        for i in range(N):
            s += Jp[i, r] * pred[i]
        fc[r] = s
    return all_finite(tau) and all_finite(fc)

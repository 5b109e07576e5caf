r"""One control tick and one simulation step of a hand holding an object, each as few compiled calls as the
algorithm allows (issue 15: the interpreter's cost per call, not the arithmetic, dominated both).

- :func:`grasp_tick_terms` — everything the grasp controller's square-J_h tick (MLS §6.5.1, (6.40)) computes before
  its internal-force program: the finiteness of the state and of the target, the rigid-motion check of the target
  pose g_d, the object-space dynamics (:func:`.hand.hand_terms`: J_h, its LU, X, Ẋ, M_f, C_f, N_f, M_o, C_o, N_o,
  M̃, C̃, Ñ), the singular values of J_h by finger block (:func:`.redundant.jh_block_singular_values`) and cond J_h,
  the SE(3) tracking errors (:func:`.se3.se3_errors`), the commanded acceleration a = a_d − K_v e_V − K_p e_g, the
  object's own wrench M_o a + C_o V + N_o, θ̈ = X a + Ẋ V and the fingers' inverse dynamics at the measured θ̇
  (:func:`.dynamics.rnea_batch`) or from the model's terms.
- :func:`grasp_tick_torques` — after the program: τ = J_hᵀ f + (M_f θ̈ + C_f θ̇ + N_f) and the model's contact forces
  J_h⁻ᵀ(τ − M_f θ̈ − C_f θ̇ − N_f).
- :func:`hand_jacobian_blocks` — J_h and the singular values of its finger blocks (cond J_h) in one call, cheap
  enough for a runner to check every tick.
- :func:`grasp_step` — one semi-implicit Euler step of the full constrained system (:func:`.hand.hand_kkt`), the
  object pose by g e^{V̂h}, and the finiteness of the new state.

The tick's arrays live in one preallocated float64 buffer ``work`` (and the LU pivots in ``piv``), carved in the
order of :data:`TICK_FIELDS` (shapes in terms of N joints, m = N constraint rows, d object velocities, k fingers):
:func:`tick_views` gives the caller NumPy views of the same fields, so that a tick allocates (almost) nothing and
its call passes two arrays instead of thirty.
"""

from __future__ import annotations

import math

import numpy as np

from .dynamics import rnea_batch
from .hand import hand_jacobian, hand_kkt, hand_terms
from .kinematics import kin, kin_scratch
from .linalg import all_finite, lu_solve_mat
from .options import INLINE, OPTS, nb
from .packs import ChainPack, GraspPack
from .redundant import jh_block_singular_values
from .se3 import pose_step, se3_errors

#: The fields of a tick's buffer, in order, with their shapes ("N", "d", "k" and 1 stand for the sizes).
TICK_FIELDS = (
    ("J_h", ("N", "N")), ("dJ_h", ("N", "N")), ("LU", ("N", "N")), ("X", ("N", "d")), ("dX", ("N", "d")),
    ("dtheta", ("N",)), ("M_f", ("N", "N")), ("C_f", ("N", "N")), ("N_f", ("N",)), ("M_o", ("d", "d")),
    ("C_o", ("d", "d")), ("N_o", ("d",)), ("M_t", ("d", "d")), ("C_t", ("d", "d")), ("N_t", ("d",)),
    ("sigma_min", ("k",)), ("sigma_max", ("k",)), ("cond", (1,)), ("e_g", ("d",)), ("e_V", ("d",)), ("a", ("d",)),
    ("W", ("d",)), ("ddtheta", ("N",)), ("finger", ("N",)), ("tau", ("N",)), ("f_c", ("N",)),
)


def tick_views(N: int, d: int, k: int) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """A tick's buffers for a square hand (N joints and constraint rows, d object velocities, k fingers): the flat
    float64 ``work``, the int32 pivots and a dict of NumPy views of :data:`TICK_FIELDS` into ``work``."""
    sizes = {"N": N, "d": d, "k": k, 1: 1}
    shapes = [tuple(sizes[s] for s in shape) for _, shape in TICK_FIELDS]
    total = sum(int(np.prod(s)) for s in shapes)
    work = np.zeros(total)
    views, pos = {}, 0
    for (name, _), shape in zip(TICK_FIELDS, shapes):
        n = int(np.prod(shape))
        views[name] = work[pos:pos + n].reshape(shape)
        pos += n
    return work, np.zeros(N, dtype=np.int32), views


@nb.njit(**INLINE)
def _carve(work, N, d, k):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """The views of :data:`TICK_FIELDS` into ``work`` (same order as :func:`tick_views`)."""
    p = 0
    NN, Nd, dd = N * N, N * d, d * d
    Jh = work[p:p + NN].reshape((N, N)); p += NN  # noqa: E702
    dJh = work[p:p + NN].reshape((N, N)); p += NN  # noqa: E702
    LU = work[p:p + NN].reshape((N, N)); p += NN  # noqa: E702
    X = work[p:p + Nd].reshape((N, d)); p += Nd  # noqa: E702
    dX = work[p:p + Nd].reshape((N, d)); p += Nd  # noqa: E702
    dth = work[p:p + N]; p += N  # noqa: E702
    Mf = work[p:p + NN].reshape((N, N)); p += NN  # noqa: E702
    Cf = work[p:p + NN].reshape((N, N)); p += NN  # noqa: E702
    Nf = work[p:p + N]; p += N  # noqa: E702
    Mo = work[p:p + dd].reshape((d, d)); p += dd  # noqa: E702
    Co = work[p:p + dd].reshape((d, d)); p += dd  # noqa: E702
    No = work[p:p + d]; p += d  # noqa: E702
    Mt = work[p:p + dd].reshape((d, d)); p += dd  # noqa: E702
    Ct = work[p:p + dd].reshape((d, d)); p += dd  # noqa: E702
    Nt = work[p:p + d]; p += d  # noqa: E702
    smin = work[p:p + k]; p += k  # noqa: E702
    smax = work[p:p + k]; p += k  # noqa: E702
    cond = work[p:p + 1]; p += 1  # noqa: E702
    e_g = work[p:p + d]; p += d  # noqa: E702
    e_V = work[p:p + d]; p += d  # noqa: E702
    a = work[p:p + d]; p += d  # noqa: E702
    W = work[p:p + d]; p += d  # noqa: E702
    ddth = work[p:p + N]; p += N  # noqa: E702
    finger = work[p:p + N]; p += N  # noqa: E702
    tau = work[p:p + N]; p += N  # noqa: E702
    fc = work[p:p + N]
    return (Jh, dJh, LU, X, dX, dth, Mf, Cf, Nf, Mo, Co, No, Mt, Ct, Nt, smin, smax, cond, e_g, e_V, a, W, ddth,
            finger, tau, fc)


@nb.njit(**INLINE)
def in_se3_exact(g):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """Whether a 4×4 g is a rigid motion as :func:`handdyn._validation.check_se3` defines it: finite, last row
    exactly [0, 0, 0, 1], max |RᵀR − I| ≤ 1e-9 and det R > 0."""
    if g[3, 0] != 0.0 or g[3, 1] != 0.0 or g[3, 2] != 0.0 or g[3, 3] != 1.0:
        return False
    for a in range(3):
        if not math.isfinite(g[a, 3]):
            return False
        for b in range(a, 3):
            s = g[0, a] * g[0, b] + g[1, a] * g[1, b] + g[2, a] * g[2, b] - (1.0 if a == b else 0.0)
            if not abs(s) <= 1e-9:  # NaN fails too
                return False
    det = (g[0, 0] * (g[1, 1] * g[2, 2] - g[1, 2] * g[2, 1]) - g[0, 1] * (g[1, 0] * g[2, 2] - g[1, 2] * g[2, 0])
           + g[0, 2] * (g[1, 0] * g[2, 1] - g[1, 1] * g[2, 0]))
    return det > 0.0


@nb.njit(**INLINE)
def finger_terms_at(chains, theta, dtheta, ddth, dth, Mf, Cf, Nf, measured, finger
                    ):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """The fingers' share of a tick's torques into ``finger``: Newton–Euler at the measured θ̇ plus the joints'
    damping (``measured``), else the model's M_f θ̈ + C_f θ̇ + N_f at the consistent θ̇ ``dth``."""
    N = theta.shape[0]
    if measured:
        rnea_batch(chains[0], chains[1], chains[4], theta.reshape((1, N)), dtheta.reshape((1, N)),
                   ddth.reshape((1, N)), finger.reshape((1, N)))
        for i in range(N):
            finger[i] += chains[5][i] * dtheta[i]
    else:
        for i in range(N):
            s = Nf[i]
            for j in range(N):
                s += Mf[i, j] * ddth[j] + Cf[i, j] * dth[j]
            finger[i] = s


@nb.njit(**INLINE)
def torques_and_residual(Jh, f, finger, Mf, Cf, Nf, ddth, dth, tau, res
                         ):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """τ = J_hᵀ f + finger into ``tau`` and the contact part of it, τ − M_f θ̈ − C_f θ̇ − N_f, into ``res``."""
    N, m = tau.shape[0], f.shape[0]
    for i in range(N):
        s = finger[i]
        for r in range(m):
            s += Jh[r, i] * f[r]
        tau[i] = s
        s2 = s - Nf[i]
        for j in range(N):
            s2 -= Mf[i, j] * ddth[j] + Cf[i, j] * dth[j]
        res[i] = s2


@nb.njit(**OPTS)
def grasp_tick_terms(chains, grasp, theta, dtheta, g4, g_obj, V, gd4, Vd6, dVd6, keep, Kp, Kv, check_gd, check,
                     measured, sing_tol, work, piv):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """The grasp controller's tick up to its internal-force program (module docstring), into ``work``.

    ``chains``, ``grasp``: the plain tuples of the fingers' ChainPack and the hand's GraspPack; g4 the object pose
    in SE(3), g_obj as given, V (d,); gd4, Vd6, dVd6 the target lifted to SE(3) and 6-twists, ``keep`` (d,) the
    components of a 6-twist the object has; Kp, Kv (d, d). ``check_gd``: test that gd4 is a rigid motion;
    ``check``: the grasp-consistency test of :func:`.hand.hand_terms`; ``measured``: the fingers' terms by
    Newton–Euler at the measured θ̇ (else M_f θ̈ + C_f θ̇ + N_f at the model's θ̇).
    Status: 0 ok, 1 non-finite state, 2 J_h singular (J_h, σ and cond filled), 3 / 4 :func:`.hand.hand_terms`'s
    consistency failures, 6 non-finite target, 7 g_d not a rigid motion.
    """
    N = theta.shape[0]
    d = V.shape[0]
    k = chains[1].shape[0] - 1
    (Jh, dJh, LU, X, dX, dth, Mf, Cf, Nf, Mo, Co, No, Mt, Ct, Nt, smin, smax, cond, e_g, e_V, a, W, ddth, finger,
     _tau, _fc) = _carve(work, N, d, k)
    if not (all_finite(theta) and all_finite(dtheta) and all_finite(g_obj) and all_finite(V)):
        return 1
    if not (all_finite(gd4) and all_finite(Vd6) and all_finite(dVd6)):
        return 6
    if check_gd and not in_se3_exact(gd4):
        return 7
    status = hand_terms(chains, grasp, theta, g4, g_obj, V, sing_tol, check,
                        (Jh, dJh, LU, piv, X, dX, dth, Mf, Cf, Nf, Mo, Co, No, Mt, Ct, Nt))
    if status != 0 and status != 2:
        return status
    jh_block_singular_values(Jh, grasp[0], chains[1], smin, smax)
    lo = np.inf
    hi = 0.0
    for c in range(k):
        lo = min(lo, smin[c])
        hi = max(hi, smax[c])
    cond[0] = hi / lo if lo > 0.0 else np.inf
    if status == 2:
        return 2
    # --- the SE(3) errors and the commanded acceleration a = a_d − K_v e_V − K_p e_g
    V6 = np.zeros(6)
    for i in range(d):
        V6[keep[i]] = V[i]
    eg6, eV6, ad6 = np.empty(6), np.empty(6), np.empty(6)
    se3_errors(g4, V6, gd4, Vd6, dVd6, eg6, eV6, ad6)
    for i in range(d):
        e_g[i] = eg6[keep[i]]
        e_V[i] = eV6[keep[i]]
    for i in range(d):
        s = ad6[keep[i]]
        for j in range(d):
            s -= Kv[i, j] * e_V[j] + Kp[i, j] * e_g[j]
        a[i] = s
    # --- the object's own wrench W = M_o a + C_o V + N_o, θ̈ = X a + Ẋ V
    for i in range(d):
        s = No[i]
        for j in range(d):
            s += Mo[i, j] * a[j] + Co[i, j] * V[j]
        W[i] = s
    for i in range(N):
        s = 0.0
        for j in range(d):
            s += X[i, j] * a[j] + dX[i, j] * V[j]
        ddth[i] = s
    # --- the fingers' terms M_f θ̈ + C_f θ̇ + N_f
    finger_terms_at(chains, theta, dtheta, ddth, dth, Mf, Cf, Nf, measured, finger)
    return 0


@nb.njit(**OPTS)
def grasp_tick_torques(work, piv, f, N, d, k):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """τ = J_hᵀ f + finger and the model's contact forces f_c = J_h⁻ᵀ(τ − M_f θ̈ − C_f θ̇ − N_f) into ``work``
    (after :func:`grasp_tick_terms`). Returns whether τ and f_c are finite."""
    (Jh, _dJh, LU, _X, _dX, dth, Mf, Cf, Nf, _Mo, _Co, _No, _Mt, _Ct, _Nt, _smin, _smax, _cond, _e_g, _e_V, _a, _W,
     ddth, finger, tau, fc) = _carve(work, N, d, k)
    res = np.empty(N)
    torques_and_residual(Jh, f, finger, Mf, Cf, Nf, ddth, dth, tau, res)
    B = res.reshape((N, 1))
    lu_solve_mat(LU, piv, B, True)
    for i in range(N):
        fc[i] = B[i, 0]
    return all_finite(tau) and all_finite(fc)


@nb.njit(**OPTS)
def grasp_step(chains, grasp, theta, dtheta, g, V, tau, h, alpha, beta, theta1, dtheta1, g1, V1, f
               ):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """One semi-implicit Euler step of the full constrained system of a spatial hand (:func:`.hand.hand_kkt` with
    Baumgarte gains α, β): θ̇₁ = θ̇ + h θ̈, V₁ = V + h V̇, θ₁ = θ + h θ̇₁, g₁ = g e^{V̂₁h}; the contact forces into f.
    Status 0 ok, 1 non-finite input, 2 singular KKT matrix, 5 the new state or the forces are not finite."""
    N = theta.shape[0]
    d = V.shape[0]
    ddth = np.empty(N)
    dV = np.empty(d)
    status = hand_kkt(chains, grasp, theta, dtheta, g, g, V, tau, alpha, beta, ddth, dV, f)
    if status:
        return status
    for i in range(N):
        dtheta1[i] = dtheta[i] + h * ddth[i]
        theta1[i] = theta[i] + h * dtheta1[i]
    for a in range(d):
        V1[a] = V[a] + h * dV[a]
    pose_step(g, V1, h, g1)
    if not (all_finite(theta1) and all_finite(dtheta1) and all_finite(g1) and all_finite(V1) and all_finite(f)):
        return 5
    return 0


@nb.njit(**OPTS)
def hand_jacobian_blocks(chains, grasp, theta, g4, Jh, smin, smax):  # type: ignore[no-untyped-def]  # pragma: no cover
    """J_h (m, N) at (θ, g4) (:func:`.hand.hand_jacobian`, no consistency check) and the smallest and largest
    singular value of every finger's block (:func:`.redundant.jh_block_singular_values`): cond J_h in one call.
    Status 0 ok, 1 non-finite input."""
    cp = ChainPack(*chains)
    gp = GraspPack(*grasp)
    if not (all_finite(theta) and all_finite(g4)):
        return 1
    prefix, xi, E = kin_scratch(cp.rows.shape[0])
    for c in range(cp.offsets.shape[0] - 1):
        kin(cp.rows, cp.offsets[c], cp.offsets[c + 1], theta, prefix, xi, E)
    hand_jacobian(cp, gp, g4, prefix, xi, False, Jh)
    jh_block_singular_values(Jh, gp.row_offsets, cp.offsets, smin, smax)
    return 0

r"""The hand–object system (MLS §6.2–6.3): the object-space dynamics M̃, C̃, Ñ with J_h, X = J_h⁻¹Gᵀ and Ẋ
(:func:`hand_terms`), the accelerations and contact forces from them (:func:`hand_accelerations`), and the KKT
system of the full constrained dynamics (:func:`hand_kkt`). The fingers come as a :class:`~.packs.ChainPack`, the
object and contacts as a :class:`~.packs.GraspPack`; finger c makes contact c.
"""

from __future__ import annotations

import math

import numpy as np

from .dynamics import chain_terms, terms_scratch
from .kinematics import kin
from .linalg import all_finite, chol_solve, lu_factor, lu_solve_mat
from .options import INLINE, OPTS, nb
from .packs import ChainPack, GraspPack
from .se3 import adjoint_apply, adjoint_inv_apply, bracket, matmul4


@nb.njit(**INLINE)
def object_terms(V, g_obj, grav, mass, I_o, planar, Mo, Co, No):  # type: ignore[no-untyped-def]  # pragma: no cover
    """M_o, C_o (skew), N_o of the object in body coordinates (handdyn.rigid; planar: (v_x, v_y, ω))."""
    d = V.shape[0]
    for a in range(d):
        No[a] = 0.0
        for b in range(d):
            Mo[a, b] = 0.0
            Co[a, b] = 0.0
    if planar:
        Mo[0, 0] = mass
        Mo[1, 1] = mass
        Mo[2, 2] = I_o[2, 2]
        Co[0, 1] = -mass * V[2]
        Co[1, 0] = mass * V[2]
        No[0] = -mass * (g_obj[0, 0] * grav[0] + g_obj[1, 0] * grav[1])
        No[1] = -mass * (g_obj[0, 1] * grav[0] + g_obj[1, 1] * grav[1])
    else:
        w0, w1, w2 = V[3], V[4], V[5]
        for a in range(3):
            Mo[a, a] = mass
            for b in range(3):
                Mo[3 + a, 3 + b] = I_o[a, b]
        Co[0, 1], Co[0, 2], Co[1, 0], Co[1, 2], Co[2, 0], Co[2, 1] = (-mass * w2, mass * w1, mass * w2,
                                                                      -mass * w0, -mass * w1, mass * w0)
        L0 = I_o[0, 0] * w0 + I_o[0, 1] * w1 + I_o[0, 2] * w2
        L1 = I_o[1, 0] * w0 + I_o[1, 1] * w1 + I_o[1, 2] * w2
        L2 = I_o[2, 0] * w0 + I_o[2, 1] * w1 + I_o[2, 2] * w2
        # −(I ω)^
        Co[3, 4], Co[3, 5], Co[4, 3], Co[4, 5], Co[5, 3], Co[5, 4] = L2, -L1, -L2, L0, L1, -L0
        for a in range(3):
            No[a] = -mass * (g_obj[0, a] * grav[0] + g_obj[1, a] * grav[1] + g_obj[2, a] * grav[2])


@nb.njit(**INLINE)
def pose_in_se3(g4):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """Whether the 4×4 matrix g4 is in SE(3) to 1e-9 (orthonormal rotation with det > 0, last row [0, 0, 0, 1])."""
    for a in range(3):
        if abs(g4[3, a]) > 1e-9:
            return False
        for b in range(3):
            s = g4[0, a] * g4[0, b] + g4[1, a] * g4[1, b] + g4[2, a] * g4[2, b] - (1.0 if a == b else 0.0)
            if abs(s) > 1e-9:
                return False
    if abs(g4[3, 3] - 1.0) > 1e-9:
        return False
    det = (g4[0, 0] * (g4[1, 1] * g4[2, 2] - g4[1, 2] * g4[2, 1])
           - g4[0, 1] * (g4[1, 0] * g4[2, 2] - g4[1, 2] * g4[2, 0])
           + g4[0, 2] * (g4[1, 0] * g4[2, 1] - g4[1, 1] * g4[2, 0]))
    return det > 0.0


@nb.njit(**INLINE)
def contact_frames(cp, gp, c, g4, prefix, g_pc, g_pt, g_f):  # type: ignore[no-untyped-def]  # pragma: no cover
    """Contact c's frame on the object, g_pc = g_po g_oc, and on the finger, g_f = g_pt(θ) g_tc (with the fingertip
    pose g_pt = e^{ξ1θ1}···e^{ξnθn} g_st(0) in g_pt), from the finger kinematics in prefix."""
    matmul4(g4, gp.g_oc[c], g_pc)
    matmul4(prefix[cp.offsets[c + 1] - 1], cp.g_st0[c], g_pt)
    matmul4(g_pt, gp.g_tc[c], g_f)


@nb.njit(**INLINE)
def hand_prelude(cp, gp, theta, g4, g_obj, V, Mo, Co, No):  # type: ignore[no-untyped-def]  # pragma: no cover
    """What :func:`hand_terms` and :func:`hand_kkt` share: the scratch of the finger terms (:func:`terms_scratch`,
    its prefix and xi holding the kinematics of every finger at theta), the object's spatial velocity
    V^s = Ad_{g_po} V (planar V = (v_x, v_y, ω) lifted to (v_x, v_y, 0, 0, 0, ω)) and the object terms M_o, C_o,
    N_o (:func:`object_terms`). Returns (scratch, V^s)."""
    scratch = terms_scratch(cp.rows, cp.offsets)
    prefix, xi, E = scratch[0], scratch[1], scratch[2]
    for c in range(cp.offsets.shape[0] - 1):
        kin(cp.rows, cp.offsets[c], cp.offsets[c + 1], theta, prefix, xi, E)
    V6 = np.zeros(6)
    if gp.planar:
        V6[0], V6[1], V6[5] = V[0], V[1], V[2]
    else:
        for a in range(6):
            V6[a] = V[a]
    Vs = np.empty(6)
    adjoint_apply(g4, V6, Vs)
    object_terms(V, g_obj, cp.gravity, gp.mass, gp.inertia, gp.planar, Mo, Co, No)
    return scratch, Vs


@nb.njit(**INLINE)
def finger_terms(cp, theta, dtheta, scratch, damping, Mf, Cf, Nf):  # type: ignore[no-untyped-def]  # pragma: no cover
    """The fingers' M_f, C_f (block diagonal, off-block entries 0) and N_f (gravity, plus the damping b θ̇ if
    ``damping``) at (θ, θ̇), with the scratch of :func:`hand_prelude`."""
    N = cp.rows.shape[0]
    for i in range(N):
        for j in range(N):
            Mf[i, j] = 0.0
            Cf[i, j] = 0.0
    dummy3 = np.empty((1, 1, 1))
    for c in range(cp.offsets.shape[0] - 1):
        chain_terms(cp.rows, cp.offsets[c], cp.offsets[c + 1], theta, dtheta, cp.gravity, True, False, True, True,
                    Mf, dummy3, Cf, Nf, scratch)
    if damping:
        for i in range(N):
            Nf[i] += cp.damping[i] * dtheta[i]


@nb.njit(**INLINE)
def hand_jacobian(cp, gp, g4, prefix, xi, check, Jh):  # type: ignore[no-untyped-def]  # pragma: no cover
    """J_h (m, N): row r of contact c keeps component comp[r] of Ad⁻¹_{g_pc} ξ'_j for the joints j of finger c.
    Returns 4 if ``check`` and a finger-side contact point is more than atol from the object's, else 0."""
    N = cp.rows.shape[0]
    g_pc = np.empty((4, 4))
    g_pt = np.empty((4, 4))
    g_f = np.empty((4, 4))
    col = np.empty(6)
    for i in range(Jh.shape[0]):
        for j in range(N):
            Jh[i, j] = 0.0
    for c in range(cp.offsets.shape[0] - 1):
        r0, r1 = cp.offsets[c], cp.offsets[c + 1]
        if check:
            contact_frames(cp, gp, c, g4, prefix, g_pc, g_pt, g_f)
            dist = math.sqrt((g_f[0, 3] - g_pc[0, 3]) ** 2 + (g_f[1, 3] - g_pc[1, 3]) ** 2
                             + (g_f[2, 3] - g_pc[2, 3]) ** 2)
            if not dist <= gp.atol:
                return 4
        else:
            matmul4(g4, gp.g_oc[c], g_pc)
        for j in range(r0, r1):
            adjoint_inv_apply(g_pc, xi[j], col)
            for r in range(gp.row_offsets[c], gp.row_offsets[c + 1]):
                Jh[r, j] = col[gp.comp[r]]
    return 0


@nb.njit(**INLINE)
def hand_jacobian_dot(cp, gp, g4, xi, Vs, dtheta, dJh):  # type: ignore[no-untyped-def]  # pragma: no cover
    """J̇_h: rows Ad⁻¹_{g_pc}([V_{j-1}, ξ'_j] − [V^s_po, ξ'_j]) with the finger velocities dtheta."""
    N = cp.rows.shape[0]
    g_pc = np.empty((4, 4))
    col = np.empty(6)
    col2 = np.empty(6)
    tmp = np.empty(6)
    Vprev = np.empty(6)
    for i in range(dJh.shape[0]):
        for j in range(N):
            dJh[i, j] = 0.0
    for c in range(cp.offsets.shape[0] - 1):
        r0, r1 = cp.offsets[c], cp.offsets[c + 1]
        matmul4(g4, gp.g_oc[c], g_pc)
        for a in range(6):
            Vprev[a] = 0.0
        for j in range(r0, r1):
            bracket(Vprev, xi[j], col)
            bracket(Vs, xi[j], tmp)
            for a in range(6):
                col2[a] = col[a] - tmp[a]
            adjoint_inv_apply(g_pc, col2, col)
            for r in range(gp.row_offsets[c], gp.row_offsets[c + 1]):
                dJh[r, j] = col[gp.comp[r]]
            for a in range(6):
                Vprev[a] += xi[j, a] * dtheta[j]


@nb.njit(**INLINE)
def object_space_terms(X, dX, Mf, Cf, Nf, Mo, Co, No, Mt, Ct, Nt):  # type: ignore[no-untyped-def]  # pragma: no cover
    """M̃ = M_o + Xᵀ M_f X, C̃ = C_o + Xᵀ(C_f X + M_f Ẋ), Ñ = N_o + Xᵀ N_f (MLS (6.21))."""
    N = X.shape[0]
    d = X.shape[1]
    MX = np.empty((N, d))
    CX = np.empty((N, d))
    for i in range(N):
        for a in range(d):
            s1 = 0.0
            s2 = 0.0
            for j in range(N):
                s1 += Mf[i, j] * X[j, a]
                s2 += Cf[i, j] * X[j, a] + Mf[i, j] * dX[j, a]
            MX[i, a] = s1
            CX[i, a] = s2
    for a in range(d):
        s = No[a]
        for i in range(N):
            s += X[i, a] * Nf[i]
        Nt[a] = s
        for b in range(d):
            s1 = Mo[a, b]
            s2 = Co[a, b]
            for i in range(N):
                s1 += X[i, a] * MX[i, b]
                s2 += X[i, a] * CX[i, b]
            Mt[a, b] = s1
            Ct[a, b] = s2


@nb.njit(**OPTS)
def hand_terms(chains, grasp, theta, g4, g_obj, V, sing_tol, check, out):  # type: ignore[no-untyped-def]
    """The object-space dynamics of a hand holding an object (handdyn.hand, module docstring), one state.

    ``chains`` and ``grasp`` are the plain tuples of the fingers' :class:`ChainPack` and the hand's
    :class:`GraspPack`; g4 is the object pose in SE(3) (planar ones lifted), g_obj as given, V the body twist (d,).
    ``out`` is the tuple (J_h, J̇_h, LU, piv, X, Ẋ, θ̇, M_f, C_f, N_f, M_o, C_o, N_o, M̃, C̃, Ñ) of arrays to fill
    (LU, piv: the LU factors of J_h; N_f includes the damping).
    Status: 0 ok, 1 non-finite input, 2 J_h singular (its LU pivot ratio below sing_tol); with ``check``:
    3 the object pose is not in SE(3) (to 1e-9), 4 the contact points of finger and object are more than ``atol``
    apart (finger-side contact point: origin of g_pt(θ) g_tc).
    """
    cp = ChainPack(*chains)  # pragma: no cover - compiled
    gp = GraspPack(*grasp)
    Jh, dJh, LU, piv, X, dX, dtheta, Mf, Cf, Nf, Mo, Co, No, Mt, Ct, Nt = out
    N = cp.rows.shape[0]
    d = V.shape[0]
    if not all_finite(theta) or not all_finite(V) or not all_finite(g_obj):
        return 1
    if check and not pose_in_se3(g4):
        return 3
    scratch, Vs = hand_prelude(cp, gp, theta, g4, g_obj, V, Mo, Co, No)
    prefix, xi = scratch[0], scratch[1]
    status = hand_jacobian(cp, gp, g4, prefix, xi, check, Jh)
    if status:
        return status
    # --- LU, X = J_h⁻¹ Gᵀ, θ̇ = X V
    for i in range(N):
        for j in range(N):
            LU[i, j] = Jh[i, j]
    ratio = lu_factor(LU, piv)
    if not ratio > sing_tol:
        return 2
    for i in range(N):
        for a in range(d):
            X[i, a] = gp.G[a, i]
    lu_solve_mat(LU, piv, X, False)
    for i in range(N):
        s = 0.0
        for a in range(d):
            s += X[i, a] * V[a]
        dtheta[i] = s
    # --- J̇_h, then Ẋ = −J_h⁻¹ J̇_h X
    hand_jacobian_dot(cp, gp, g4, xi, Vs, dtheta, dJh)
    for i in range(N):
        for a in range(d):
            s = 0.0
            for j in range(N):
                s += dJh[i, j] * X[j, a]
            dX[i, a] = -s
    lu_solve_mat(LU, piv, dX, False)
    # --- finger dynamics, then the object-space terms
    finger_terms(cp, theta, dtheta, scratch, True, Mf, Cf, Nf)
    object_space_terms(X, dX, Mf, Cf, Nf, Mo, Co, No, Mt, Ct, Nt)
    return 0


@nb.njit(**OPTS)
def hand_accelerations(X, dX, dtheta, Mf, Cf, Nf, Mt, Ct, Nt, LU, piv, V, tau, dV, ddtheta, f):  # type: ignore[no-untyped-def]
    """dV = M̃⁻¹(Xᵀτ − C̃V − Ñ), θ̈ = X dV + Ẋ V, f = J_h⁻ᵀ(τ − M_f θ̈ − C_f θ̇ − N_f). Status 3: M̃ not PD."""
    N = X.shape[0]  # pragma: no cover - compiled
    d = X.shape[1]
    rhs = np.empty(d)
    L = np.empty((d, d))
    for a in range(d):
        s = -Nt[a]
        for i in range(N):
            s += X[i, a] * tau[i]
        for b in range(d):
            s -= Ct[a, b] * V[b]
        rhs[a] = s
    if not chol_solve(Mt, rhs, dV, L):
        return 3
    for i in range(N):
        s = 0.0
        for a in range(d):
            s += X[i, a] * dV[a] + dX[i, a] * V[a]
        ddtheta[i] = s
    B = np.empty((N, 1))
    for i in range(N):
        s = tau[i] - Nf[i]
        for j in range(N):
            s -= Mf[i, j] * ddtheta[j] + Cf[i, j] * dtheta[j]
        B[i, 0] = s
    lu_solve_mat(LU, piv, B, True)
    for i in range(N):
        f[i] = B[i, 0]
    return 0


@nb.njit(**INLINE)
def constraint_rows(cp, gp, g4, xi, prefix, Vs, dtheta, V, alpha, beta, K, rhs):  # type: ignore[no-untyped-def]
    """The constraint rows of the KKT system of :func:`hand_kkt`: A = [J_h, −Gᵀ] into K (rows and, transposed,
    columns N + d + r) and the right-hand side −(J̇_hθ̇ + 2αAν + β²φ) (φ: translational grasp residual)."""
    N = cp.rows.shape[0]  # pragma: no cover - compiled
    d = V.shape[0]
    g_pc = np.empty((4, 4))
    g_pt = np.empty((4, 4))
    g_f = np.empty((4, 4))
    col = np.empty(6)
    tmp = np.empty(6)
    Vprev = np.empty(6)
    drift = np.zeros(6)
    for c in range(cp.offsets.shape[0] - 1):
        r0, r1 = cp.offsets[c], cp.offsets[c + 1]
        # the object's contact frame, and the finger-side contact point for the position residual
        contact_frames(cp, gp, c, g4, prefix, g_pc, g_pt, g_f)
        for a in range(6):
            Vprev[a] = 0.0
            drift[a] = 0.0
        # J̇_h θ̇ = Ad⁻¹_{g_pc} Σ_j ([V_{j-1}, ξ'_j] − [V^s, ξ'_j]) θ̇_j
        for j in range(r0, r1):
            bracket(Vprev, xi[j], col)
            bracket(Vs, xi[j], tmp)
            for a in range(6):
                drift[a] += (col[a] - tmp[a]) * dtheta[j]
                Vprev[a] += xi[j, a] * dtheta[j]
        adjoint_inv_apply(g_pc, drift, tmp)
        for r in range(gp.row_offsets[c], gp.row_offsets[c + 1]):
            q = gp.comp[r]
            # row of J_h
            Av = 0.0
            for j in range(r0, r1):
                adjoint_inv_apply(g_pc, xi[j], col)
                K[N + d + r, j] = col[q]
                K[j, N + d + r] = col[q]
                Av += col[q] * dtheta[j]
            # row of −Gᵀ
            for a in range(d):
                K[N + d + r, N + a] = -gp.G[a, r]
                K[N + a, N + d + r] = -gp.G[a, r]
                Av -= gp.G[a, r] * V[a]
            c_r = tmp[q] + 2.0 * alpha * Av
            if beta != 0.0 and q < 3:
                # φ_q = R_pcᵀ (p_finger − p_object), component q
                phi = (g_pc[0, q] * (g_f[0, 3] - g_pc[0, 3]) + g_pc[1, q] * (g_f[1, 3] - g_pc[1, 3])
                       + g_pc[2, q] * (g_f[2, 3] - g_pc[2, 3]))
                c_r += beta * beta * phi
            rhs[N + d + r, 0] = -c_r


@nb.njit(**OPTS)
def hand_kkt(chains, grasp, theta, dtheta, g4, g_obj, V, tau, alpha, beta, ddtheta, dV, f
             ):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """Accelerations and contact forces of the full constrained hand–object system (handdyn.hand_sim, method
    "full"): 𝓜ν̇ + h + Aᵀλ = (τ, 0), A = [J_h, −Gᵀ], Aν̇ + J̇_hθ̇ + 2αAν + β²φ = 0 (φ: translational grasp residual
    in contact coordinates). ``chains``, ``grasp``: the plain tuples of the fingers' :class:`ChainPack` and the
    hand's :class:`GraspPack`; writes θ̈ into ddtheta, V̇ into dV and the contact forces into f.
    Status 0 ok, 1 non-finite input, 2 singular KKT matrix."""
    cp = ChainPack(*chains)
    gp = GraspPack(*grasp)
    N = cp.rows.shape[0]
    k = cp.offsets.shape[0] - 1
    d = V.shape[0]
    mrows = gp.row_offsets[k]
    if not all_finite(theta) or not all_finite(dtheta) or not all_finite(V) or not all_finite(tau):
        return 1
    Mo = np.empty((d, d))
    Co = np.empty((d, d))
    No = np.empty(d)
    scratch, Vs = hand_prelude(cp, gp, theta, g4, g_obj, V, Mo, Co, No)
    Mf = np.empty((N, N))
    Cf = np.empty((N, N))
    Nf = np.empty(N)
    finger_terms(cp, theta, dtheta, scratch, False, Mf, Cf, Nf)
    n = N + d + mrows
    K = np.zeros((n, n))
    rhs = np.zeros((n, 1))
    for i in range(N):
        s = tau[i] - Nf[i] - cp.damping[i] * dtheta[i]
        for j in range(N):
            K[i, j] = Mf[i, j]
            s -= Cf[i, j] * dtheta[j]
        rhs[i, 0] = s
    for a in range(d):
        s = -No[a]
        for b in range(d):
            K[N + a, N + b] = Mo[a, b]
            s -= Co[a, b] * V[b]
        rhs[N + a, 0] = s
    constraint_rows(cp, gp, g4, scratch[1], scratch[0], Vs, dtheta, V, alpha, beta, K, rhs)
    piv = np.empty(n, dtype=np.int32)
    ratio = lu_factor(K, piv)
    if not ratio > 1e-14:
        return 2
    lu_solve_mat(K, piv, rhs, False)
    for i in range(N):
        ddtheta[i] = rhs[i, 0]
    for a in range(d):
        dV[a] = rhs[N + a, 0]
    for r in range(mrows):
        f[r] = rhs[N + d + r, 0]
    return 0

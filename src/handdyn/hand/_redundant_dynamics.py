r"""Redundant and nonmanipulable hand–object systems (MLS §6.3): the dynamics in the coordinates of the allowable
motions, the velocities and the contact forces (the derivation is in :mod:`handdyn.hand._redundant`)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from .. import _compiled as _k
from .._validation import FloatArray, as_state, check_finite, check_instance
from ..chains import dynamics_terms, spatial_jacobian_dot
from ..errors import InputError, SingularConfigurationError
from ..lie import adjoint, lift_se2_twist
from ._dynamics import _grasp_pack
from ._redundant import (
    _RANK_RATE,
    GraspCoordinates,
    _g_scale,
    _hand_parts,
    _j_scale,
    _Pinv,
    _pinv,
    _pinv_dot,
    _row_projector_dot,
    grasp_coordinates,
)
from ._system import HandObjectSystem, _check_grasp, _jh_dot, _joints, _pose, _twist

__all__ = [
    "RedundantContactForces",
    "RedundantDynamics",
    "extended_hand_jacobian",
    "redundant_acceleration",
    "redundant_contact_forces",
    "redundant_coordinates",
    "redundant_dynamics",
    "redundant_velocities",
]


# ---------------------------------------------------------------------------------------------- the dynamics
class RedundantDynamics(NamedTuple):
    r"""The reduced dynamics :math:`\tilde M\dot\nu + \tilde C\nu + \tilde N = \bar X^T\tau` and every term.

    ν = (w, v_N); ``T @ nu`` = (θ̇, V). Sizes: N joints, d object coordinates, m contact components, p object
    coordinates w, r internal motions v_N.
    """

    M_t: FloatArray  # (p + r, p + r)
    C_t: FloatArray  # (p + r, p + r)
    N_t: FloatArray  # (p + r,)
    X: FloatArray  # X̄ = [J_h⁺GᵀH, K̄_h] (N, p + r): θ̇ = X̄ν, F = X̄ᵀτ
    dX: FloatArray  # (N, p + r)
    T: FloatArray  # (N + d, p + r)
    dT: FloatArray  # (N + d, p + r)
    H: FloatArray  # (d, p)
    dH: FloatArray  # (d, p)
    K_h: FloatArray  # (N, r)
    dK_h: FloatArray  # (N, r)
    J_h: FloatArray  # (m, N)
    dJ_h: FloatArray  # (m, N)
    dtheta: FloatArray  # (N,)
    Vb_po: FloatArray  # (d,)
    M_f: FloatArray
    C_f: FloatArray
    N_f: FloatArray
    M_o: FloatArray
    C_o: FloatArray
    N_o: FloatArray
    rank_J: int


_METHODS = ("general", "mls")


def _coords(hand: HandObjectSystem, theta: ArrayLike, g_po: ArrayLike, coords: GraspCoordinates | None
            ) -> GraspCoordinates:
    if coords is None:
        return grasp_coordinates(hand, theta, g_po)
    if not isinstance(coords, GraspCoordinates):
        raise InputError(f"coords: expected a GraspCoordinates (hd.grasp_coordinates), got {type(coords).__name__}")
    if coords.K0.shape[0] != hand.n or coords.H0.shape[0] != hand.dim:
        raise InputError(f"coords: built for another hand (K0 {coords.K0.shape}, H0 {coords.H0.shape}; this hand "
                         f"has {hand.n} joints and {hand.dim} object coordinates)")
    return coords


def _rank_change(what: str, here: int, ref: int) -> SingularConfigurationError:
    return SingularConfigurationError(
        f"{what} has rank {here} here but {ref} at the reference state of the coordinates: the grasp changed "
        "structure (MLS 6.3 assumes constant ranks; e.g. the SCARA grasp is nonmanipulable only while its contact "
        "normals are horizontal). Build new coordinates with hd.grasp_coordinates at this state"
    )


def _split_nu(cs: GraspCoordinates, nu_w: ArrayLike, v_N: ArrayLike) -> tuple[FloatArray, FloatArray]:
    w = as_state(nu_w, "w", (cs.p,))
    vN = as_state(v_N, "v_N", (cs.r,))
    if not (_k.all_finite(w) and _k.all_finite(vN)):
        check_finite(w, "w")
        check_finite(vN, "v_N")
    return w, vN


class _Kin(NamedTuple):
    t: FloatArray
    g4: FloatArray
    J: FloatArray
    Js: FloatArray
    g_pc: FloatArray
    pj: _Pinv
    pb: _Pinv
    B: FloatArray
    K: FloatArray
    Kbar: FloatArray
    W: FloatArray  # (KᵀK)⁻¹
    H: FloatArray
    X: FloatArray


def _kinematics(hand: HandObjectSystem, theta: ArrayLike, g_po: ArrayLike, cs: GraspCoordinates, check: bool
                ) -> _Kin:
    t, g4, J, Js, g_pc = _hand_parts(hand, theta, g_po, check)
    pj = _pinv(J, _j_scale(J), cs.rtol)
    if pj.rank != cs.rank_J:
        raise _rank_change("J_h", pj.rank, cs.rank_J)
    B = (np.eye(hand.m) - pj.P_range) @ hand.G.T
    pb = _pinv(B, _g_scale(hand), cs.rtol)
    if pb.rank != cs.rank_B:
        raise _rank_change("(I - J_h J_h^+) G^T", pb.rank, cs.rank_B)
    K = (np.eye(hand.n) - pj.P_row) @ cs.K0
    H = (np.eye(hand.dim) - pb.P_row) @ cs.H0
    if cs.r:
        KtK = K.T @ K
        ev = np.linalg.eigvalsh(KtK)
        if ev[0] <= 1e-8 * max(ev[-1], 1e-300):
            raise SingularConfigurationError(
                "coords: the projected null-space basis (I - J_h^+ J_h) K0 lost rank: this state is too far from "
                "the reference state of the coordinates; build new ones with hd.grasp_coordinates"
            )
        W: FloatArray = np.asarray(np.linalg.inv(KtK), dtype=float)
        Kbar = K @ W
    else:
        W = np.zeros((0, 0))
        Kbar = K
    if cs.p:
        sv = np.linalg.svd(H, compute_uv=False)
        if sv[-1] <= 1e-8 * sv[0]:
            raise SingularConfigurationError(
                "coords: the projected basis of the allowable twists (I - B^+ B) H0 lost rank: this state is too "
                "far from the reference state of the coordinates; build new ones with hd.grasp_coordinates"
            )
    X = np.hstack([pj.pinv @ hand.G.T @ H, Kbar])
    return _Kin(t, g4, J, Js, g_pc, pj, pb, B, K, Kbar, W, H, X)


def _derivatives(hand: HandObjectSystem, kin: _Kin, cs: GraspCoordinates, dtheta: FloatArray, V: FloatArray,
                 method: str) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """J̇_h, Ḣ, K̇_h and dX̄ along (θ̇, V)."""
    n, m = hand.n, hand.m
    V6 = lift_se2_twist(V) if hand.planar else V
    dJs = spatial_jacobian_dot(hand.fingers, kin.t, dtheta)
    dJ = _jh_dot(hand, kin.Js, dJs, kin.g_pc, adjoint(kin.g4) @ V6)
    Jp = kin.pj.pinv
    # K_h = (I - J⁺J) K0  ->  dK = -d(J⁺J) K0
    dK = -_row_projector_dot(Jp, dJ, kin.pj.P_row) @ cs.K0
    # Q = I - JJ⁺, dQ = -d(JJ⁺) = -(E + Eᵀ), E = (I - JJ⁺) dJ J⁺ ;  B = QGᵀ
    E = (np.eye(m) - kin.pj.P_range) @ dJ @ Jp
    dB = -(E + E.T) @ hand.G.T
    dH = -_row_projector_dot(kin.pb.pinv, dB, kin.pb.P_row) @ cs.H0
    # the rates of the zero singular values: (I - AA⁺) Ȧ (I - A⁺A) vanishes iff the rank is constant to first order
    # (a floor at rounding level of |A| (its scale: |J_h|, |G|) times the relative rate of J_h, for an Ȧ that is
    # itself rounding noise)
    rel = float(np.linalg.norm(dJ)) / _j_scale(kin.J)
    for name, size_A, A_dot, pa, size in (("J_h", _j_scale(kin.J), dJ, kin.pj, n),
                                          ("(I - J_h J_h^+) G^T", _g_scale(hand), dB, kin.pb, hand.dim)):
        if pa.rank < min(A_dot.shape):
            D = (np.eye(A_dot.shape[0]) - pa.P_range) @ A_dot @ (np.eye(size) - pa.P_row)
            rate, scale = float(np.linalg.norm(D)), float(np.linalg.norm(A_dot))
            if rate > _RANK_RATE * scale and rate > 1e-10 * size_A * rel:
                raise SingularConfigurationError(
                    f"this motion changes the rank of {name} (rate of its zero singular values "
                    f"|(I - A A^+) dA/dt (I - A^+ A)| = {rate:.3g}, {rate / scale:.3g} of |dA/dt|): it leaves the set "
                    "of configurations where the grasp has this structure, and the reduced equations of MLS 6.3 need "
                    "constant ranks (e.g. tilting the box of the SCARA grasp about its horizontal axis across the "
                    "contact line); only the full constrained system (least-squares multipliers, "
                    "hd.solve_constrained(..., dependent='lstsq')) is defined at such states"
                )
    if method == "general":
        dJp = _pinv_dot(kin.J, Jp, dJ)
        dX1 = dJp @ hand.G.T @ kin.H + Jp @ hand.G.T @ dH
        if cs.r:
            dKbar = dK @ kin.W - kin.Kbar @ (dK.T @ kin.K + kin.K.T @ dK) @ kin.W
        else:
            dKbar = np.zeros((n, 0))
        dX = np.hstack([dX1, dKbar])
    else:
        # MLS: X̄ = J̄⁺ Ḡᵀ with J̄ = [J_h; K_hᵀ] of full column rank (square when J_h has full row rank)
        Jb = np.vstack([kin.J, kin.K.T])
        dJb = np.vstack([dJ, dK.T])
        Gb = np.zeros((m + cs.r, cs.size))
        Gb[:m, : cs.p] = hand.G.T @ kin.H
        Gb[m:, cs.p:] = np.eye(cs.r)
        dGb = np.zeros_like(Gb)
        dGb[:m, : cs.p] = hand.G.T @ dH
        if Jb.shape[0] == n:  # square and invertible: MLS's dX = -J̄⁻¹ dJ̄ X
            X = np.linalg.solve(Jb, Gb)
            dX = np.asarray(np.linalg.solve(Jb, dGb - dJb @ X), dtype=float)
        else:  # full column rank: d(J̄⁺) = -J̄⁺ dJ̄ J̄⁺ + (J̄ᵀJ̄)⁻¹ dJ̄ᵀ (I - J̄ J̄⁺)
            JtJ = Jb.T @ Jb
            Jbp = np.linalg.solve(JtJ, Jb.T)
            dJbp = -Jbp @ dJb @ Jbp + np.linalg.solve(JtJ, dJb.T @ (np.eye(Jb.shape[0]) - Jb @ Jbp))
            dX = dJbp @ Gb + Jbp @ dGb
    return dJ, dH, dK, dX


def _dynamics(hand: HandObjectSystem, theta: ArrayLike, g_po: ArrayLike, w: FloatArray, vN: FloatArray,
              cs: GraspCoordinates, method: str, check: bool) -> RedundantDynamics:
    if method not in _METHODS:
        raise InputError(f"method: expected one of {_METHODS}, got {method!r}")
    if method == "general" and cs.rank_J == hand.m and cs.rank_B == 0 and not hand.planar:
        rd = _dynamics_compiled(hand, theta, g_po, w, vN, cs, check)
        if rd is not None:
            return rd
    kin = _kinematics(hand, theta, g_po, cs, check)
    if method == "mls":
        Jb = np.vstack([kin.J, kin.K.T])
        Gb = np.zeros((hand.m + cs.r, cs.size))
        Gb[: hand.m, : cs.p] = hand.G.T @ kin.H
        Gb[hand.m:, cs.p:] = np.eye(cs.r)
        X = np.asarray(np.linalg.solve(Jb, Gb) if Jb.shape[0] == hand.n else np.linalg.lstsq(Jb, Gb, rcond=None)[0],
                       dtype=float)
    else:
        X = kin.X
    nu = np.concatenate([w, vN])
    V = kin.H @ w
    dtheta = X @ nu
    dJ, dH, dK, dX = _derivatives(hand, kin, cs, dtheta, V, method)
    M_f, C_f, N_f = dynamics_terms(hand.fingers, kin.t, dtheta)
    g_obj = np.asarray(g_po, dtype=float)
    M_o, C_o, N_o = hand.object_terms(g_obj, V)
    p = cs.p
    M_t = X.T @ M_f @ X
    C_t = X.T @ (C_f @ X + M_f @ dX)
    N_t = X.T @ N_f
    M_t[:p, :p] += kin.H.T @ M_o @ kin.H
    C_t[:p, :p] += kin.H.T @ (M_o @ dH + C_o @ kin.H)
    N_t[:p] += kin.H.T @ N_o
    n, d = hand.n, hand.dim
    T = np.zeros((n + d, cs.size))
    T[:n] = X
    T[n:, :p] = kin.H
    dT = np.zeros_like(T)
    dT[:n] = dX
    dT[n:, :p] = dH
    return RedundantDynamics(M_t, C_t, N_t, X, dX, T, dT, kin.H, dH, kin.K, dK, kin.J, dJ, dtheta, V,
                             M_f, C_f, N_f, M_o, C_o, N_o, kin.pj.rank)


def _dynamics_compiled(hand: HandObjectSystem, theta: ArrayLike, g_po: ArrayLike, w: FloatArray, vN: FloatArray,
                       cs: GraspCoordinates, check: bool) -> RedundantDynamics | None:
    """The compiled reduced dynamics of a redundant, manipulable grasp (J_h of full row rank, so H = H₀ and Ḣ = 0:
    :func:`handdyn._compiled.redundant_dynamics_terms`); None where the NumPy path must decide (a rank change or a
    lost projected basis: it raises with the reason)."""
    t = as_state(theta, "theta", (hand.n,))
    g4 = as_state(g_po, "g_po", (4, 4))  # spatial hands only; the kernel checks SE(3) (with check) and finiteness
    if check and hand._has_rigid:
        _check_grasp(hand, t, _pose(hand, g4))
    N, m, d, p, r = hand.n, hand.m, hand.dim, cs.p, cs.r
    q = p + r
    out = (np.empty((q, q)), np.empty((q, q)), np.empty(q), np.empty((N, q)), np.empty((N, q)), np.empty((m, N)),
           np.empty((m, N)), np.empty((N, r)), np.empty((N, r)), np.empty(N), np.empty(d), np.empty((N, N)),
           np.empty((N, N)), np.empty(N), np.empty((d, d)), np.empty((d, d)), np.empty(d))
    status = _k.redundant_dynamics_terms(tuple(hand.fingers.packed), _grasp_pack(hand, hand.nominal), t, g4, g4,
                                         np.ascontiguousarray(w), np.ascontiguousarray(vN), cs.K0, cs.H0, check, out)
    if status == 1:
        check_finite(t, "theta")
        check_finite(g4, "g_po")
    if status in (3, 4):
        _check_grasp(hand, t, _pose(hand, g4))  # raises: not in SE(3), or the contacts apart
    if status:
        return None
    M_t, C_t, N_t, X, dX, J, dJ, K, dK, dth, V, M_f, C_f, N_f, M_o, C_o, N_o = out
    H = np.array(cs.H0, dtype=float)
    dH = np.zeros_like(H)
    T = np.zeros((N + d, q))
    T[:N] = X
    T[N:, :p] = H
    dT = np.zeros_like(T)
    dT[:N] = dX
    return RedundantDynamics(M_t, C_t, N_t, X, dX, T, dT, H, dH, K, dK, J, dJ, dth, V, M_f, C_f, N_f, M_o, C_o, N_o,
                             m)


def redundant_dynamics(
    hand: HandObjectSystem,
    theta: ArrayLike,
    g_po: ArrayLike,
    w: ArrayLike,
    v_N: ArrayLike,
    *,
    coords: GraspCoordinates | None = None,
    method: str = "general",
) -> RedundantDynamics:
    r"""The dynamics of a redundant and/or nonmanipulable grasp in the coordinates ν = (w, v_N) (MLS §6.3).

    .. math:: \tilde M\dot\nu + \tilde C\nu + \tilde N = \bar X^T\tau, \qquad V = Hw,\quad
              \dot\theta = \bar X\nu = J_h^+G^THw + \bar K_hv_N

    (module docstring). Works for every grasp whose ranks are constant near the state, square ones included.

    Parameters
    ----------
    hand : HandObjectSystem
    theta : array-like, shape (N,)
    g_po : array-like, shape (4, 4) (planar (3, 3))
        A consistent grasp state.
    w : array-like, shape (p,)
        Object velocity coordinates, V = H w.
    v_N : array-like, shape (r,)
        Internal-motion coordinates, :math:`v_N = K_h^T\dot\theta`.
    coords : GraspCoordinates, optional
        The reference bases (default: :func:`grasp_coordinates` at this state, where H and K_h are then
        orthonormal). Pass the same object along a trajectory.
    method : {"general", "mls"}
        How :math:`\dot{\bar X}` is computed: "general" differentiates :math:`J_h^+` (Golub–Pereyra) and
        :math:`\bar K_h` separately; "mls" differentiates MLS's extended Jacobian,
        :math:`\bar X = \bar J_h^{-1}\bar G^T` with :math:`\dot{\bar X} = \bar J_h^{-1}(\dot{\bar G}^T -
        \dot{\bar J}_h\bar X)` when :math:`\bar J_h` is square (redundant, manipulable) and the derivative of the
        left inverse :math:`(\bar J_h^T\bar J_h)^{-1}\bar J_h^T` otherwise. They agree to rounding.

    Returns
    -------
    RedundantDynamics
        ``M_t``, ``C_t``, ``N_t`` (p + r), the maps ``X``, ``T`` and their derivatives, H, K_h, J_h and their
        derivatives, the finger and object terms.

    Raises
    ------
    ConstraintViolationError
        If the state is not a consistent grasp.
    SingularConfigurationError
        If the rank of J_h or of (I − J_hJ_h⁺)Gᵀ differs from the reference state of ``coords``.
    """
    cs = _coords(hand, theta, g_po, coords)
    wv, vN = _split_nu(cs, w, v_N)
    return _dynamics(hand, theta, g_po, wv, vN, cs, method, check=True)


def extended_hand_jacobian(hand: HandObjectSystem, theta: ArrayLike, g_po: ArrayLike, *,
                           coords: GraspCoordinates | None = None) -> tuple[FloatArray, FloatArray]:
    r"""MLS's extended constraint :math:`\bar J_h\dot\theta = \bar G^T\nu`: returns
    :math:`\bar J_h = [J_h;\ K_h^T]` (Σm + r, N) and :math:`\bar G = \mathrm{diag}(H^TG, I_r)` (p + r, Σm + r)."""
    check_instance(hand, HandObjectSystem, "hand")
    cs = _coords(hand, theta, g_po, coords)
    kin = _kinematics(hand, theta, g_po, cs, check=True)
    Gb = np.zeros((cs.size, hand.m + cs.r))
    Gb[: cs.p, : hand.m] = kin.H.T @ hand.G
    Gb[cs.p:, hand.m:] = np.eye(cs.r)
    return np.vstack([kin.J, kin.K.T]), Gb


def redundant_velocities(hand: HandObjectSystem, theta: ArrayLike, g_po: ArrayLike, w: ArrayLike, v_N: ArrayLike,
                         *, coords: GraspCoordinates | None = None) -> tuple[FloatArray, FloatArray]:
    r"""The finger and object velocities of the coordinates ν = (w, v_N): (θ̇, V) = Tν.

    Returns
    -------
    dtheta : ndarray, shape (N,)
    Vb_po : ndarray, shape (d,)
    """
    cs = _coords(hand, theta, g_po, coords)
    wv, vN = _split_nu(cs, w, v_N)
    kin = _kinematics(hand, theta, g_po, cs, check=True)
    return kin.X @ np.concatenate([wv, vN]), kin.H @ wv


def redundant_coordinates(hand: HandObjectSystem, theta: ArrayLike, g_po: ArrayLike, dtheta: ArrayLike,
                          Vb_po: ArrayLike, *, coords: GraspCoordinates | None = None, atol: float = 1e-9
                          ) -> tuple[FloatArray, FloatArray]:
    r"""The coordinates ν = (w, v_N) of velocities (θ̇, V) that satisfy the grasp constraint:
    :math:`w = H^+V`, :math:`v_N = K_h^T\dot\theta`.

    Raises
    ------
    ConstraintViolationError
        If :math:`\|J_h\dot\theta - G^TV\| > \mathrm{atol}\,(1 + \|\dot\theta\| + \|V\|)` (then no ν gives them).
    """
    from ..errors import ConstraintViolationError

    cs = _coords(hand, theta, g_po, coords)
    kin = _kinematics(hand, theta, g_po, cs, check=True)
    dt = _joints(hand, dtheta, "dtheta")
    V = _twist(hand, Vb_po)
    res = float(np.linalg.norm(kin.J @ dt - hand.G.T @ V))
    if res > atol * (1.0 + float(np.linalg.norm(dt)) + float(np.linalg.norm(V))):
        raise ConstraintViolationError(
            f"dtheta, Vb_po: violate the grasp constraint J_h dtheta = G^T V (residual {res:.3g})")
    w: FloatArray = np.asarray(np.linalg.lstsq(kin.H, V, rcond=None)[0], dtype=float) if cs.p else np.zeros(0)
    if float(np.linalg.norm(kin.H @ w - V)) > atol * (1.0 + float(np.linalg.norm(V))):
        raise ConstraintViolationError("Vb_po: not an allowable object twist (G^T V is outside the range of J_h)")
    return w, kin.K.T @ dt


def _accel(rd: RedundantDynamics, nu: FloatArray, tau: FloatArray) -> FloatArray:
    rhs = rd.X.T @ tau - rd.C_t @ nu - rd.N_t
    try:
        L = np.linalg.cholesky(rd.M_t)
    except np.linalg.LinAlgError as exc:  # pragma: no cover - T has full column rank
        raise SingularConfigurationError("M_t: the reduced inertia is not positive definite") from exc
    return np.asarray(np.linalg.solve(L.T, np.linalg.solve(L, rhs)), dtype=float)


def redundant_acceleration(hand: HandObjectSystem, theta: ArrayLike, g_po: ArrayLike, w: ArrayLike, v_N: ArrayLike,
                           tau: ArrayLike, *, coords: GraspCoordinates | None = None
                           ) -> tuple[FloatArray, FloatArray]:
    r""":math:`\dot\nu = \tilde M^{-1}(\bar X^T\tau - \tilde C\nu - \tilde N)`, split into (ẇ, v̇_N)."""
    cs = _coords(hand, theta, g_po, coords)
    wv, vN = _split_nu(cs, w, v_N)
    tq = _joints(hand, tau, "tau")
    rd = _dynamics(hand, theta, g_po, wv, vN, cs, "general", check=True)
    dnu = _accel(rd, np.concatenate([wv, vN]), tq)
    return dnu[: cs.p], dnu[cs.p:]


class RedundantContactForces(NamedTuple):
    r"""The contact forces of a redundant / nonmanipulable grasp during motion.

    ``f`` are the minimum-norm contact forces that satisfy the finger and object equations (the part of
    :math:`f_c` that the dynamics determine); ``f + indeterminate @ c`` satisfies them as well for every c.
    """

    f: FloatArray  # (m,) forces the fingers apply to the object, contact coordinates
    structural: FloatArray  # (m,) the part of f in N(J_hᵀ): no joint torque produces or feels it
    indeterminate: FloatArray  # (m, e) orthonormal basis of N(J_hᵀ) ∩ N(G)
    ddtheta: FloatArray  # (N,)
    dVb_po: FloatArray  # (d,)
    dw: FloatArray  # (p,)
    dv_N: FloatArray  # (r,)


def _forces(hand: HandObjectSystem, rd: RedundantDynamics, nu: FloatArray, dnu: FloatArray, tau: FloatArray,
            rtol: float) -> RedundantContactForces:
    p = rd.H.shape[1]
    acc = rd.T @ dnu + rd.dT @ nu
    n = hand.n
    dd, dV = acc[:n], acc[n:]
    r_f = tau - rd.M_f @ dd - rd.C_f @ rd.dtheta - rd.N_f  # = J_hᵀ f
    r_o = rd.M_o @ dV + rd.C_o @ rd.Vb_po + rd.N_o  # = G f
    At = np.vstack([rd.J_h.T, hand.G])
    scale = max(_j_scale(rd.J_h), _g_scale(hand))
    pa = _pinv(At, scale, rtol)
    f = pa.pinv @ np.concatenate([r_f, r_o])
    Q = np.eye(hand.m) - _pinv(rd.J_h, _j_scale(rd.J_h), rtol).P_range
    return RedundantContactForces(f, Q @ f, pa.null, dd, dV, dnu[:p], dnu[p:])


def redundant_contact_forces(hand: HandObjectSystem, theta: ArrayLike, g_po: ArrayLike, w: ArrayLike,
                             v_N: ArrayLike, tau: ArrayLike, *, coords: GraspCoordinates | None = None
                             ) -> RedundantContactForces:
    r"""The contact forces during motion, with their determined, structural and indeterminate parts.

    From the accelerations of :func:`redundant_acceleration`, (θ̈, V̇) = T ν̇ + Ṫ ν, the finger and object
    equations give :math:`J_h^Tf_c = \tau - M_f\ddot\theta - C_f\dot\theta - N_f` and
    :math:`Gf_c = M_o\dot V + C_oV + N_o`; ``f`` is their minimum-norm solution (it equals the multipliers of a
    least-squares KKT solve), ``structural`` its part in :math:`\mathcal N(J_h^T)` and ``indeterminate`` a basis of
    :math:`\mathcal N(J_h^T)\cap\mathcal N(G)`. For the SCARA grasp: the fingers' torsions (which no joint
    produces) are structural, their difference holds the box against rotation about the contact line, and equal
    torsions (twisting the box from both sides in opposite senses) are indeterminate.

    Returns
    -------
    RedundantContactForces
    """
    cs = _coords(hand, theta, g_po, coords)
    wv, vN = _split_nu(cs, w, v_N)
    tq = _joints(hand, tau, "tau")
    rd = _dynamics(hand, theta, g_po, wv, vN, cs, "general", check=True)
    nu = np.concatenate([wv, vN])
    return _forces(hand, rd, nu, _accel(rd, nu, tq), tq, cs.rtol)

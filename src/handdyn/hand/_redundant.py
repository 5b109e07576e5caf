r"""Redundant and nonmanipulable hand–object systems (MLS §6.3).

When the hand Jacobian :math:`J_h` (Σm × N) of a grasp is not square and invertible, the finger velocities do not
follow from the object twist alone (:math:`\mathcal N(J_h) \ne 0`: the hand is **redundant**), or not every object
twist can be produced by the fingers (:math:`\mathcal R(G^T) \not\subseteq \mathcal R(J_h)`: the grasp is **not
manipulable**), or both. With q = (θ, g_po), ν_full = (θ̇, V), V = V^b_po, the grasp constraint
:math:`J_h\dot\theta = G^TV` still holds; this module writes the dynamics in coordinates of the motions it allows.

**The allowable motions.** The object twists the fingers can follow form
:math:`\mathcal V = \{V : G^TV \in \mathcal R(J_h)\} = \mathcal N(Q G^T)`, :math:`Q = I - J_hJ_h^+` (the
projector onto :math:`\mathcal N(J_h^T)`); the internal finger motions form :math:`\mathcal N(J_h)`. Every motion
consistent with the constraint is

.. math::
    \begin{bmatrix}\dot\theta\\ V\end{bmatrix} = T\nu, \qquad
    T = \begin{bmatrix} J_h^+G^TH & \bar K_h\\ H & 0\end{bmatrix}, \qquad \nu = \begin{bmatrix} w\\ v_N
    \end{bmatrix},\qquad \bar K_h = K_h(K_h^TK_h)^{-1},

with *H* (d × p) spanning :math:`\mathcal V` and :math:`K_h` (N × r) spanning :math:`\mathcal N(J_h)`; T has full
column rank and :math:`\mathcal R(T) = \mathcal N([J_h\ \ -G^T])`. In MLS's form this is the extended constraint
(MLS §6.3)

.. math::
    \bar J_h\dot\theta = \bar G^T\nu, \qquad
    \bar J_h = \begin{bmatrix} J_h\\ K_h^T\end{bmatrix}, \qquad
    \bar G^T = \begin{bmatrix} G^TH & 0\\ 0 & I_r\end{bmatrix},

so that the coordinates are **V = H w** (the object twist) and :math:`v_N = K_h^T\dot\theta` (the internal motion:
the components of θ̇ along the columns of :math:`K_h`; θ̇'s part in :math:`\mathcal N(J_h)` is
:math:`\bar K_hv_N`). For a redundant, manipulable hand (full row rank :math:`J_h`) one takes H = I and
:math:`\bar J_h` is square and invertible, :math:`\bar J_h^{-1} = [J_h^+\ \ \bar K_h]` (MLS's redundant case); for
a nonmanipulable grasp :math:`\bar J_h` is tall with full column rank and :math:`\bar J_h^+ = [J_h^+\ \ \bar K_h]`.
Either way :math:`\bar X := \bar J_h^+\bar G^T = [J_h^+G^TH\ \ \bar K_h]` maps ν to θ̇.

**The dynamics.** By Lagrange–d'Alembert (the constraint forces :math:`A^Tf_c` are orthogonal to
:math:`\mathcal R(T)`), with :math:`\mathcal M = \mathrm{diag}(M_f, M_o)`, :math:`\mathcal C`, :math:`\mathcal N`
the finger and object terms of :mod:`handdyn.hand`,

.. math::
    \tilde M\dot\nu + \tilde C\nu + \tilde N = F, \qquad
    \tilde M = T^T\mathcal MT, \quad \tilde C = T^T(\mathcal M\dot T + \mathcal CT), \quad
    \tilde N = T^T\mathcal N, \quad F = \bar X^T\tau,

which written out is MLS's extended object-space form

.. math::
    \tilde M = \begin{bmatrix} H^TM_oH & 0\\ 0 & 0\end{bmatrix} + \bar X^TM_f\bar X, \quad
    \tilde C = \begin{bmatrix} H^T(M_o\dot H + C_oH) & 0\\ 0 & 0\end{bmatrix} + \bar X^T(C_f\bar X + M_f\dot{\bar X}),
    \quad \tilde N = \begin{bmatrix} H^TN_o\\ 0\end{bmatrix} + \bar X^TN_f,

of size p + r. :math:`\tilde M` is symmetric positive definite and :math:`\dot{\tilde M} - 2\tilde C` is skew.
For a square invertible :math:`J_h` (r = 0, H = I) it is :func:`handdyn.object_dynamics`.

**Smooth bases and their exact derivatives.** The reduced equations need :math:`\dot T` along the motion, so *H*
and :math:`K_h` must be smooth fields, not an SVD basis recomputed at every state (which may rotate or flip). Here
they are projections of fixed reference bases :math:`K_0, H_0` (:class:`GraspCoordinates`, by default orthonormal
bases at a reference state):

.. math::
    K_h = (I - J_h^+J_h)K_0, \qquad H = (I - B^+B)H_0, \quad B = QG^T,

differentiated exactly for constant rank: the orthogonal projector :math:`P = A^+A` onto the row space of a matrix
of constant rank has :math:`\dot P = S + S^T`, :math:`S = A^+\dot A(I - P)`, and its pseudo-inverse has
(Golub and Pereyra, SIAM J. Numer. Anal. 10 (1973), Thm. 4.3)

.. math::
    \tfrac{d}{dt}A^+ = -A^+\dot AA^+ + A^+A^{+T}\dot A^T(I - AA^+) + (I - A^+A)\dot A^TA^{+T}A^+,

with :math:`\dot J_h` from :func:`handdyn.hand_jacobian_dot`. At the reference state :math:`K_h = K_0` and
:math:`H = H_0`, so there :math:`v_N = K_0^T\dot\theta` and :math:`w = H_0^TV`. Off it the bases stay valid (and
their rank is checked) as long as the ranks of :math:`J_h` and *B* do not change.

**Contact forces** (:func:`redundant_contact_forces`). The finger and object equations determine
:math:`A^Tf_c = (J_h^Tf_c, -Gf_c)` only, so :math:`f_c` is determined up to
:math:`\mathcal N(J_h^T) \cap \mathcal N(G)`: contact forces that no joint torque produces and that exert no net
wrench (statically indeterminate; set by the compliance of the fingers and the contacts, not by a rigid-body model).
Returned are the minimum-norm forces (the part orthogonal to that space, which is what a least-squares KKT solve
returns, e.g. :func:`handdyn.solve_constrained` with ``dependent="lstsq"``), the part of them in
:math:`\mathcal N(J_h^T)` (carried by the finger structure: determined by the object's motion, not controllable by
τ) and an orthonormal basis of the indeterminate part.

**Rank changes.** All of this assumes that the ranks of :math:`J_h` and *B* are constant along the motion. A grasp
can be nonmanipulable only on a submanifold of its configurations: the two-fingered SCARA grasp
(:func:`handdyn.systems.scara_two_finger_grasp`) has rank :math:`J_h` = 6 only while its contact normals are
horizontal. Tilting the box about its horizontal axis across the contact line is an allowable twist there, but it
makes :math:`J_h` invertible (ill-conditioned) at once, and the constraint then makes both last links yaw at the
same rate: the set of admissible velocities jumps. A velocity along which a rank changes at first order is
detected (the zero singular values of A have the rates :math:`(I - AA^+)\dot A(I - A^+A)`, which vanish iff the
rank is constant to first order) and raises :class:`~handdyn.errors.SingularConfigurationError`; at such states
only the full constrained system (least-squares multipliers) is defined, and even it is only consistent for some
velocities. For motions that keep the structure (for the SCARA grasp: translations and turns about the vertical,
with any internal finger motion) the reduced equations equal the full constrained system exactly.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array, check_finite
from ..chains import dynamics_terms, forward_kinematics, spatial_jacobian, spatial_jacobian_dot
from ..constrained import integrate
from ..errors import InputError, SingularConfigurationError
from ..lie import ad, adjoint, exp_se3, lift_se2_twist
from ._system import HandObjectSystem, _check_grasp, _jh, _jh_dot, _joints, _pose, _twist

__all__ = [
    "GraspCoordinates",
    "RedundantContactForces",
    "RedundantDynamics",
    "RedundantTrajectory",
    "allowable_motions",
    "extended_hand_jacobian",
    "grasp_coordinates",
    "hand_null_space",
    "pinv_dot",
    "redundant_acceleration",
    "redundant_contact_forces",
    "redundant_coordinates",
    "redundant_dynamics",
    "redundant_velocities",
    "simulate_redundant",
]

RANK_RTOL = 1e-9  # singular values below RANK_RTOL * (the matrix's scale) count as zero (as in handdyn.grasp)
_RANK_RATE = 1e-8  # |(I - AA⁺) Ȧ (I - A⁺A)| above this fraction of |Ȧ| is a rank change (rounding level ~1e-16)


# ---------------------------------------------------------------------------------------------- linear algebra
class _Pinv(NamedTuple):
    """A pseudo-inverse with the projectors of its four fundamental subspaces."""

    pinv: FloatArray  # A⁺ (n, m)
    rank: int
    P_row: FloatArray  # A⁺A (n, n)
    P_range: FloatArray  # AA⁺ (m, m)
    null: FloatArray  # orthonormal basis of N(A) (n, n - rank)
    left_null: FloatArray  # orthonormal basis of N(Aᵀ) (m, m - rank)


def _pinv(A: FloatArray, scale: float, rtol: float) -> _Pinv:
    """A⁺ with the rank decided by σ > rtol · scale (an absolute scale: a matrix that is zero in exact arithmetic
    has rank 0 whatever its rounding noise)."""
    m, n = A.shape
    if m == 0 or n == 0:
        return _Pinv(np.zeros((n, m)), 0, np.zeros((n, n)), np.zeros((m, m)), np.eye(n), np.eye(m))
    U, s, Vt = np.linalg.svd(A, full_matrices=True)
    r = int(np.sum(s > rtol * scale))
    Ur, Vr = U[:, :r], Vt[:r].T
    Ap = (Vr / s[:r]) @ Ur.T
    return _Pinv(Ap, r, Vr @ Vr.T, Ur @ Ur.T, Vt[r:].T, U[:, r:])


def _pinv_dot(A: FloatArray, Ap: FloatArray, dA: FloatArray) -> FloatArray:
    """Golub–Pereyra: d/dt A⁺ for constant rank."""
    m, n = A.shape
    Pr = np.eye(m) - A @ Ap  # I - AA⁺
    Pn = np.eye(n) - Ap @ A  # I - A⁺A
    return -Ap @ dA @ Ap + Ap @ Ap.T @ dA.T @ Pr + Pn @ dA.T @ Ap.T @ Ap


def _row_projector_dot(Ap: FloatArray, dA: FloatArray, P_row: FloatArray) -> FloatArray:
    """d/dt (A⁺A) for constant rank: S + Sᵀ with S = A⁺ dA (I − A⁺A)."""
    S = Ap @ dA @ (np.eye(P_row.shape[0]) - P_row)
    return S + S.T


def pinv_dot(A: ArrayLike, dA: ArrayLike, *, rtol: float = RANK_RTOL) -> FloatArray:
    r"""The time derivative of the pseudo-inverse of a matrix of constant rank (Golub and Pereyra 1973).

    .. math::
        \tfrac{d}{dt}A^+ = -A^+\dot AA^+ + A^+A^{+T}\dot A^T(I - AA^+) + (I - A^+A)\dot A^TA^{+T}A^+

    Parameters
    ----------
    A : array-like, shape (m, n)
    dA : array-like, shape (m, n)
        :math:`\dot A`.
    rtol : float
        Singular values below ``rtol`` · σ_max count as zero (they must stay zero along the motion: the formula
        is the derivative of the pseudo-inverse of the rank-r part of A).

    Returns
    -------
    ndarray, shape (n, m)

    Examples
    --------
    >>> A = np.array([[1.0, 2.0], [2.0, 4.0], [0.0, 0.0]])      # rank 1
    >>> dA = np.array([[0.1, 0.0], [0.2, 0.0], [0.0, 0.0]])     # keeps the rank
    >>> h = 1e-6
    >>> num = (np.linalg.pinv(A + h * dA) - np.linalg.pinv(A - h * dA)) / (2 * h)
    >>> bool(np.allclose(pinv_dot(A, dA), num, atol=1e-8))
    True
    """
    Am = as_array(A, "A", (None, None), batch=False)
    dAm = as_array(dA, "dA", Am.shape, batch=False)
    check_finite(Am, "A")
    check_finite(dAm, "dA")
    s0 = float(np.linalg.norm(Am, 2)) if Am.size else 0.0
    p = _pinv(Am, s0, rtol)
    return _pinv_dot(Am, p.pinv, dAm)


# ---------------------------------------------------------------------------------------------- bases
def _hand_parts(hand: HandObjectSystem, theta: ArrayLike, g_po: ArrayLike, check: bool
                ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """θ, g (lifted), J_h, the block-diagonal spatial Jacobian and the contact frames."""
    t = _joints(hand, theta, "theta")
    g4 = _pose(hand, g_po)
    if check:
        _check_grasp(hand, t, g4)
    g_pc = g4 @ hand.g_oc
    Js = spatial_jacobian(hand.fingers, t)
    return t, g4, _jh(hand, Js, g_pc), Js, g_pc


def _g_scale(hand: HandObjectSystem) -> float:
    return max(float(np.linalg.norm(hand.G, 2)), 1e-300)


def _j_scale(J: FloatArray) -> float:
    return max(float(np.linalg.norm(J, 2)) if J.size else 0.0, 1e-300)


def hand_null_space(hand: HandObjectSystem, theta: ArrayLike, g_po: ArrayLike | None = None, *,
                    rtol: float = RANK_RTOL) -> FloatArray:
    r"""An orthonormal basis :math:`K_h` of the internal finger motions :math:`\mathcal N(J_h)`, shape (N, r).

    Finger velocities :math:`\dot\theta = K_hv_N` move the fingers without moving the contacts, hence the object
    (MLS §6.3). ``g_po`` as in :func:`handdyn.hand_jacobian` (the contact frames of the object if given).
    """
    from ._system import hand_jacobian

    J = hand_jacobian(hand, theta, g_po)
    return _pinv(J, _j_scale(J), rtol).null


def allowable_motions(hand: HandObjectSystem, theta: ArrayLike, g_po: ArrayLike, *, rtol: float = RANK_RTOL
                      ) -> FloatArray:
    r"""An orthonormal basis *H* of the object twists the fingers can follow, shape (d, p) (MLS §6.3).

    .. math:: \mathcal V = \{V : G^TV \in \mathcal R(J_h)\} = \mathcal N\big((I - J_hJ_h^+)G^T\big)

    For a manipulable grasp p = d (then H is an orthonormal basis of the whole twist space). For the
    two-fingered SCARA grasp p = 5: no rotation about the line through the contacts.
    """
    _, _, J, _, _ = _hand_parts(hand, theta, g_po, check=True)
    pj = _pinv(J, _j_scale(J), rtol)
    B = (np.eye(hand.m) - pj.P_range) @ hand.G.T
    return _pinv(B, _g_scale(hand), rtol).null


@dataclass(frozen=True, eq=False)
class GraspCoordinates:
    r"""The reference bases that define the coordinates ν = (w, v_N) of a redundant or nonmanipulable grasp.

    The fields :math:`K_h = (I - J_h^+J_h)K_0` and :math:`H = (I - B^+B)H_0` (module docstring) are built from
    these; build them with :func:`grasp_coordinates` at a reference state, then keep them for a whole
    simulation or control run so that the coordinates change smoothly.

    Attributes
    ----------
    K0 : ndarray, shape (N, r)
        Reference basis of :math:`\mathcal N(J_h)` (orthonormal at the reference state by default).
    H0 : ndarray, shape (d, p)
        Reference basis of the allowable object twists.
    rank_J : int
        Rank of :math:`J_h` at the reference state.
    rank_B : int
        Rank of :math:`B = (I - J_hJ_h^+)G^T` (d − p).
    rtol : float
        The rank threshold used.
    """

    K0: FloatArray
    H0: FloatArray
    rank_J: int
    rank_B: int
    rtol: float = RANK_RTOL

    @property
    def r(self) -> int:
        """dim N(J_h), the number of internal-motion coordinates v_N."""
        return int(self.K0.shape[1])

    @property
    def p(self) -> int:
        """dim of the allowable object twists, the number of object coordinates w."""
        return int(self.H0.shape[1])

    @property
    def size(self) -> int:
        """p + r, the number of reduced coordinates."""
        return self.p + self.r

    def __repr__(self) -> str:
        return (f"<GraspCoordinates: {self.p} object coordinates w, {self.r} internal motions v_N "
                f"(rank J_h = {self.rank_J}, rank B = {self.rank_B})>")


def grasp_coordinates(
    hand: HandObjectSystem,
    theta: ArrayLike,
    g_po: ArrayLike,
    *,
    K0: ArrayLike | None = None,
    H0: ArrayLike | None = None,
    rtol: float = RANK_RTOL,
) -> GraspCoordinates:
    r"""Reference bases for the reduced coordinates of a grasp, at a reference state (θ, g_po).

    Parameters
    ----------
    hand : HandObjectSystem
    theta : array-like, shape (N,)
    g_po : array-like, shape (4, 4) (planar (3, 3))
        A consistent grasp state.
    K0 : array-like, shape (N, r), optional
        A basis of :math:`\mathcal N(J_h)` to use (checked); default an orthonormal one (:func:`hand_null_space`).
    H0 : array-like, shape (d, p), optional
        A basis of the allowable twists (checked), e.g. the identity for a manipulable grasp so that w = V;
        default an orthonormal one (:func:`allowable_motions`).
    rtol : float
        Rank threshold (relative to ‖J_h‖ and ‖G‖).

    Returns
    -------
    GraspCoordinates

    Raises
    ------
    InputError
        If K0 or H0 does not span the right space.
    """
    _, _, J, _, _ = _hand_parts(hand, theta, g_po, check=True)
    pj = _pinv(J, _j_scale(J), rtol)
    B = (np.eye(hand.m) - pj.P_range) @ hand.G.T
    pb = _pinv(B, _g_scale(hand), rtol)
    if K0 is None:
        K = pj.null
    else:
        K = as_array(K0, "K0", (hand.n, pj.null.shape[1]), batch=False)
        check_finite(K, "K0")
        if np.linalg.matrix_rank(pj.null.T @ K) < K.shape[1] or np.abs(J @ K).max(initial=0.0) > 1e-8 * max(
                1.0, float(np.abs(K).max(initial=0.0))) * _j_scale(J):
            raise InputError(f"K0: expected a basis of N(J_h) (dimension {pj.null.shape[1]}) at this state")
    if H0 is None:
        Hm = pb.null
    else:
        Hm = as_array(H0, "H0", (hand.dim, pb.null.shape[1]), batch=False)
        check_finite(Hm, "H0")
        if np.linalg.matrix_rank(pb.null.T @ Hm) < Hm.shape[1] or np.abs(B @ Hm).max(initial=0.0) > 1e-8 * max(
                1.0, float(np.abs(Hm).max(initial=0.0))) * _g_scale(hand):
            raise InputError(f"H0: expected a basis of the allowable object twists (dimension {pb.null.shape[1]}) "
                             "at this state, {V : G^T V in range(J_h)}")
    K, Hm = np.array(K, dtype=float), np.array(Hm, dtype=float)
    K.setflags(write=False)
    Hm.setflags(write=False)
    return GraspCoordinates(K, Hm, pj.rank, pb.rank, float(rtol))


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
    w = as_array(nu_w, "w", (cs.p,), batch=False)
    vN = as_array(v_N, "v_N", (cs.r,), batch=False)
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


# ---------------------------------------------------------------------------------------------- simulation
@dataclass(frozen=True)
class RedundantTrajectory:
    """A simulated trajectory of the reduced equations (:func:`simulate_redundant`).

    Attributes
    ----------
    t : ndarray (T,)
    theta : ndarray (T, N)
    g_po : ndarray (T, 4, 4) (planar (T, 3, 3))
    w : ndarray (T, p)
    v_N : ndarray (T, r)
    dtheta : ndarray (T, N)
    Vb_po : ndarray (T, d)
    f : ndarray (T, m) or None
        Minimum-norm contact forces (``forces=True``).
    grasp_residual : ndarray (T,)
        Largest contact-point mismatch (m), the drift of the integration.
    """

    t: FloatArray
    theta: FloatArray
    g_po: FloatArray
    w: FloatArray
    v_N: FloatArray
    dtheta: FloatArray
    Vb_po: FloatArray
    f: FloatArray | None
    grasp_residual: FloatArray


def _dexpinv(xi: FloatArray, V: FloatArray) -> FloatArray:
    """ξ̇ for g = g_k exp(ξ̂) and g⁻¹ġ = V̂, to the order RK4 needs: V + ½ ad_ξ V + (1/12) ad_ξ² V."""
    a = ad(xi)
    aV = a @ V
    return V + 0.5 * aV + (a @ aV) / 12.0


def simulate_redundant(
    hand: HandObjectSystem,
    theta0: ArrayLike,
    g_po0: ArrayLike,
    w0: ArrayLike,
    v_N0: ArrayLike,
    t_final: float,
    dt: float,
    *,
    tau: ArrayLike | Callable[..., ArrayLike] | None = None,
    coords: GraspCoordinates | None = None,
    forces: bool = False,
) -> RedundantTrajectory:
    r"""Integrate the reduced equations of a redundant / nonmanipulable grasp with fixed-step RK4.

    The state is (θ, g_po, w, v_N); θ̇ = X̄ν, :math:`\dot g_{po} = g_{po}\widehat{Hw}` (integrated on SE(3) by the
    Runge–Kutta–Munthe-Kaas method: g = g_k exp(ξ̂) within a step), ν̇ from :func:`redundant_acceleration`. The
    grasp constraint holds at the velocity level by construction; its position drift is the integration error
    (recorded as ``grasp_residual``).

    Parameters
    ----------
    hand : HandObjectSystem
    theta0, g_po0 : initial consistent state
    w0, v_N0 : array-like, shape (p,), (r,)
        Initial reduced velocities.
    t_final, dt : float
        Duration and step (s).
    tau : array-like (N,), or callable ``tau(t, theta, g_po, w, v_N) -> (N,)``, optional
        Joint torques (default zero).
    coords : GraspCoordinates, optional
        Default: built at the initial state.
    forces : bool
        Also record the contact forces.

    Raises
    ------
    SingularConfigurationError
        If the motion changes the ranks of the grasp (see the module docstring).
    """
    t_final = float(t_final)
    dt = float(dt)
    if not (np.isfinite(t_final) and t_final > 0 and np.isfinite(dt) and dt > 0):
        raise InputError(f"t_final, dt: expected positive times, got {t_final!r}, {dt!r}")
    cs = _coords(hand, theta0, g_po0, coords)
    th = _joints(hand, theta0, "theta0").copy()
    g = _pose(hand, g_po0).copy()
    w, vN = _split_nu(cs, w0, v_N0)
    nu = np.concatenate([w, vN])
    planar = hand.planar
    if tau is None:
        tq0 = np.zeros(hand.n)

        def tau_fn(t: float, th_: FloatArray, g_: FloatArray, nu_: FloatArray) -> FloatArray:
            return tq0
    elif callable(tau):
        fn = tau

        def tau_fn(t: float, th_: FloatArray, g_: FloatArray, nu_: FloatArray) -> FloatArray:
            out = as_array(fn(t, th_, _unlift(g_, planar), nu_[: cs.p], nu_[cs.p:]), "tau(t, ...)", (hand.n,),
                           batch=False)
            return out
    else:
        tq_c = _joints(hand, tau, "tau")

        def tau_fn(t: float, th_: FloatArray, g_: FloatArray, nu_: FloatArray) -> FloatArray:
            return tq_c

    def field(t: float, th_: FloatArray, g_: FloatArray, nu_: FloatArray) -> tuple[FloatArray, FloatArray,
                                                                                   FloatArray, Any]:
        rd = _dynamics(hand, th_, _unlift(g_, planar), nu_[: cs.p], nu_[cs.p:], cs, "general", check=False)
        tq = tau_fn(t, th_, g_, nu_)
        dnu = _accel(rd, nu_, tq)
        V6 = lift_se2_twist(rd.Vb_po) if planar else rd.Vb_po
        return rd.dtheta, V6, dnu, (rd, tq)

    ts = np.minimum(np.arange(int(np.ceil(t_final / dt - 1e-12)) + 1) * dt, t_final)
    out_th, out_g, out_nu, out_dth, out_V, out_f, out_res = [], [], [], [], [], [], []

    def record(t: float, th_: FloatArray, g_: FloatArray, nu_: FloatArray) -> None:
        dth, _, dnu, (rd, tq) = field(t, th_, g_, nu_)
        out_th.append(th_.copy())
        out_g.append(_unlift(g_, planar))
        out_nu.append(nu_.copy())
        out_dth.append(dth)
        out_V.append(rd.Vb_po)
        if forces:
            out_f.append(_forces(hand, rd, nu_, dnu, tq, cs.rtol).f)
        gf = forward_kinematics(hand.fingers, th_) @ hand.g_tc
        out_res.append(float(np.max(np.linalg.norm(gf[:, :3, 3] - (g_ @ hand.g_oc)[:, :3, 3], axis=-1))))

    # Runge–Kutta on the group (Munthe-Kaas): the state is (θ, ξ, ν) with g = g_base exp(ξ̂); every step re-bases
    # g_base and restarts from ξ = 0.
    n, base = th.shape[0], [g]

    def rhs(t: float, y: FloatArray) -> FloatArray:
        xi_s = y[n : n + 6]
        dth, V6, dnu, _ = field(t, y[:n], base[-1] @ exp_se3(xi_s), y[n + 6 :])
        return np.concatenate([dth, _dexpinv(xi_s, V6), dnu])

    def rebase(y: FloatArray) -> FloatArray:
        g_new = base[-1] @ exp_se3(y[n : n + 6])
        if planar:  # keep the lifted pose exactly planar
            g_new[2, :3] = [0.0, 0.0, 1.0]
            g_new[:2, 2] = 0.0
            g_new[2, 3] = 0.0
        base.append(g_new)
        return np.concatenate([y[:n], np.zeros(6), y[n + 6 :]])

    ys = integrate(rhs, np.concatenate([th, np.zeros(6), nu]), ts, method="rk4", dt=dt, post=rebase,
                   who="simulate_redundant").y
    for t, y, g_k in zip(ts, ys, base):
        record(float(t), y[:n], g_k, y[n + 6 :])
    nus = np.array(out_nu)
    return RedundantTrajectory(
        t=ts,
        theta=np.array(out_th),
        g_po=np.array(out_g),
        w=nus[:, : cs.p],
        v_N=nus[:, cs.p:],
        dtheta=np.array(out_dth),
        Vb_po=np.array(out_V),
        f=np.array(out_f) if forces else None,
        grasp_residual=np.array(out_res),
    )


def _unlift(g4: FloatArray, planar: bool) -> FloatArray:
    if not planar:
        return g4
    out = np.eye(3)
    out[:2, :2] = g4[:2, :2]
    out[:2, 2] = g4[:2, 3]
    return out

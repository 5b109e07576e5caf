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

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array, check_finite, check_instance
from ..chains import spatial_jacobian
from ..errors import InputError
from ._system import HandObjectSystem, _check_grasp, _jh, _joints, _pose

__all__ = [
    "GraspCoordinates",
    "allowable_motions",
    "grasp_coordinates",
    "hand_null_space",
    "pinv_dot",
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
    check_instance(hand, HandObjectSystem, "hand")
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
    check_instance(hand, HandObjectSystem, "hand")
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
    check_instance(hand, HandObjectSystem, "hand")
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

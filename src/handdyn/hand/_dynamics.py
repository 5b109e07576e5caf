r"""The object-space dynamics of a hand holding an object (MLS §6.2): M̃, C̃, Ñ and every intermediate term in one
compiled call, the object acceleration, the contact forces during motion, the object wrench of the joint torques, and
the finger velocities of an object twist. The model and its grasp state are in :mod:`handdyn.hand._system`."""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from .. import _compiled as _k
from .._validation import FloatArray, as_array, as_state, check_finite, check_instance
from ..errors import SingularConfigurationError
from ..lie import lift_se2
from ._state import GraspState
from ._system import (
    _SING_PIVOT,
    HandObjectSystem,
    _check_grasp,
    _joints,
    _pose,
    _single,
    _twist,
    hand_jacobian,
)

__all__ = [
    "GraspDynamics",
    "contact_forces",
    "grasp_dynamics",
    "hand_state_from_object",
    "object_acceleration",
    "object_dynamics",
    "object_wrench",
    "split_contact_forces",
]


# ---------------------------------------------------------------------------------------------- dynamics
class GraspDynamics(NamedTuple):
    r"""Everything the object-space dynamics computes at one state, for reuse by controllers.

    ``X`` = J_h⁻¹Gᵀ maps the object twist to the finger velocities; the object-space terms satisfy
    ``M_t @ dV + C_t @ V + N_t = F`` with ``F = X.T @ tau``.
    """

    J_h: FloatArray  # (m, N)
    dJ_h: FloatArray  # (m, N)
    X: FloatArray  # (N, d)
    dX: FloatArray  # (N, d)
    dtheta: FloatArray  # (N,)
    M_f: FloatArray
    C_f: FloatArray
    N_f: FloatArray
    M_o: FloatArray
    C_o: FloatArray
    N_o: FloatArray
    M_t: FloatArray
    C_t: FloatArray
    N_t: FloatArray
    lu: Any  # LU factorisation of J_h (scipy.linalg.lu_factor)


def _require_square(hand: HandObjectSystem) -> None:
    if hand.m != hand.n:
        kind = "redundant (more joints than contact constraints)" if hand.n > hand.m else (
            "over-constrained (more contact constraints than joints)")
        raise SingularConfigurationError(
            f"J_h is {hand.m}x{hand.n}, not square: the hand is {kind}. Use the extended forms of MLS 6.3 "
            "(handdyn.redundant_dynamics with K_h spanning N(J_h), and H for the allowable object motions)"
        )


def _lu(J: FloatArray, hand: HandObjectSystem | None = None) -> Any:
    """The LU factors of a square J_h (SciPy); a singular one raises naming the condition number and, given the
    hand, the finger that limits it and the cause (:meth:`handdyn.hand.JacobianCondition.describe`)."""
    s = np.linalg.svd(J, compute_uv=False)
    if s[-1] <= 1e-10 * s[0]:
        why = (f"condition number {s[0] / max(s[-1], 1e-300):.3g}: the grasp is nonmanipulable or the fingers are "
               "at a singular posture")
        if hand is not None:
            from ._health import jacobian_condition  # deferred: _health imports this module

            why = jacobian_condition(hand, J).describe(hand)
        raise SingularConfigurationError(
            f"J_h is singular at this configuration ({why}). Use the extended forms of MLS 6.3 "
            "(handdyn.redundant_dynamics with K_h and H)"
        )
    import scipy.linalg  # deferred: scipy.linalg costs a visible share of import handdyn

    return scipy.linalg.lu_factor(J, check_finite=False)


def grasp_dynamics(hand: HandObjectSystem, theta: ArrayLike, g_po: ArrayLike, Vb_po: ArrayLike, *,
                   check: bool = True, contacts: GraspState | None = None) -> GraspDynamics:
    """The object-space dynamics and all its intermediate terms at a consistent grasp state (see module doc).

    One compiled call (handdyn._compiled.hand_terms) computes J_h and its LU factors, X, Ẋ, the finger and object
    terms and M̃, C̃, Ñ. ``check=False`` skips the grasp-consistency check (a controller on a compliant plant).
    ``contacts`` is the grasp state (default: the model's nominal contact frames).
    """
    check_instance(hand, HandObjectSystem, "hand")
    cs = _single(hand, contacts)
    if hand.m != hand.n:
        _require_square(hand)
    N, d = hand.n, hand.dim
    t = as_state(theta, "theta", (N,))
    g_obj = as_state(g_po, "g_po", hand.pose_shape)
    g4 = np.ascontiguousarray(lift_se2(g_obj)) if hand.planar else g_obj
    V = as_state(Vb_po, "Vb_po", (d,))
    out: Any = (np.empty((N, N)), np.empty((N, N)), np.empty((N, N)), np.empty(N, dtype=np.int32),
                np.empty((N, d)), np.empty((N, d)), np.empty(N), np.empty((N, N)), np.empty((N, N)), np.empty(N),
                np.empty((d, d)), np.empty((d, d)), np.empty(d), np.empty((d, d)), np.empty((d, d)), np.empty(d))
    chains, grasp = tuple(hand.fingers.packed), _grasp_pack(hand, cs)
    status = _k.hand_terms(chains, grasp, t, g4, g_obj, V, _SING_PIVOT, check, out)
    if status == 1:
        for name, a in (("theta", t), ("g_po", g_obj), ("Vb_po", V)):
            check_finite(a, name)
    if status in (3, 4) or (check and hand._has_rigid):
        # the slow checks give the detailed message (and check the orientations of welded contacts)
        g4c = _pose(hand, g_obj)
        _check_grasp(hand, t, g4c, cs)
        if status in (3, 4):
            # the kernel stopped at its check, before filling ``out``, but the slower check passed: a rounding at the
            # 1e-9 / atol limit. The state is accepted, so compute the terms without the kernel's check.
            status = _k.hand_terms(chains, grasp, t, g4, g_obj, V, _SING_PIVOT, False, out)
    J_h, dJ_h, LU, piv, X, dX, dtheta, M_f, C_f, N_f, M_o, C_o, N_o, M_t, C_t, N_t = out
    if status == 2:
        _lu(J_h, hand)  # raises with the condition number, the finger and the cause
    return GraspDynamics(J_h, dJ_h, X, dX, dtheta, M_f, C_f, N_f, M_o, C_o, N_o, M_t, C_t, N_t, (LU, piv))


def _grasp_pack(hand: HandObjectSystem, cs: GraspState) -> tuple[Any, ...]:
    """The model's object and contact structure with the grasp state's frames, for the compiled kernels: the fields
    of :class:`handdyn._compiled.GraspPack` as the plain tuple the kernels take, built per call (a handful of
    references: the contact frames are state, :mod:`handdyn.hand._state`)."""
    return (hand._row_offsets, hand._comp, cs.g_oc, cs.g_tc, cs.G, hand.body.mass, hand.body.inertia,
            hand.planar, hand.atol)


def object_dynamics(hand: HandObjectSystem, theta: ArrayLike, g_po: ArrayLike, Vb_po: ArrayLike, *,
                    contacts: GraspState | None = None) -> tuple[FloatArray, FloatArray, FloatArray]:
    r"""The object-space dynamics :math:`\tilde M\dot V + \tilde C V + \tilde N = F` (MLS (6.21)–(6.22)).

    Parameters
    ----------
    hand : HandObjectSystem
        With a square J_h (one contact constraint per joint).
    theta : array-like, shape (N,)
        Finger joints; the finger velocities follow from the constraint, θ̇ = J_h⁻¹GᵀV.
    g_po : array-like, shape (4, 4) (planar (3, 3))
    Vb_po : array-like, shape (6,) (planar (3,))
    contacts : GraspState, optional
        The contact frames (default: the model's nominal ones).

    Returns
    -------
    M_t : ndarray, shape (d, d)
        Symmetric positive definite.
    C_t : ndarray, shape (d, d)
        With :math:`\dot{\tilde M} - 2\tilde C` skew-symmetric (MLS Prop. 6.2).
    N_t : ndarray, shape (d,)

    Raises
    ------
    ConstraintViolationError
        If the state is not a consistent grasp (contact points apart by more than ``hand.atol``).
    SingularConfigurationError
        If J_h is not square (redundant or over-constrained hand) or singular (nonmanipulable grasp, finger
        singularity); the message names the extended forms of MLS 6.3.
    """
    check_instance(hand, HandObjectSystem, "hand")
    gd = grasp_dynamics(hand, theta, g_po, Vb_po, contacts=contacts)
    return gd.M_t, gd.C_t, gd.N_t


def object_wrench(hand: HandObjectSystem, theta: ArrayLike, tau: ArrayLike, g_po: ArrayLike | None = None, *,
                  contacts: GraspState | None = None) -> FloatArray:
    r"""The object wrench the joint torques produce, :math:`F = G J_h^{-T}\tau`, shape (d,) (MLS (6.22)).

    Without ``g_po`` the hand Jacobian uses the finger-side contact frames :math:`g_{pt_i}(\theta)g_{t_ic_i}`
    (see :func:`hand_jacobian`): that is right only when their orientations match the object's contact frames
    (as for hands built by :meth:`HandObjectSystem.from_fingertips`); otherwise pass the object pose.
    """
    check_instance(hand, HandObjectSystem, "hand")
    _require_square(hand)
    tq = _joints(hand, tau, "tau")
    cs = _single(hand, contacts)
    J = hand_jacobian(hand, _joints(hand, theta, "theta"), g_po, contacts=cs)
    LU, piv = _lu_k(J, hand)
    return cs.G @ _k.lu_solve_vec(LU, piv, tq, True)


def _lu_k(J: FloatArray, hand: HandObjectSystem | None = None) -> tuple[FloatArray, np.ndarray]:
    """Compiled LU of a square J_h; a (near-)singular one is reported with its condition number (and, given the
    hand, the finger and the cause)."""
    LU = np.array(J, dtype=float, order="C")
    piv = np.empty(LU.shape[0], dtype=np.int32)
    if not _k.lu_factor_checked(LU, piv) > _SING_PIVOT:
        _lu(J, hand)
    return LU, piv


def _accelerations(hand: HandObjectSystem, gd: GraspDynamics, V: FloatArray, tau: FloatArray
                   ) -> tuple[FloatArray, FloatArray, FloatArray]:
    N, d = hand.n, hand.dim
    dV, ddtheta, f = np.empty(d), np.empty(N), np.empty(N)
    LU, piv = gd.lu
    status = _k.hand_accelerations(gd.X, gd.dX, gd.dtheta, gd.M_f, gd.C_f, gd.N_f, gd.M_t, gd.C_t, gd.N_t, LU, piv,
                                   np.ascontiguousarray(V, dtype=float), np.ascontiguousarray(tau, dtype=float),
                                   dV, ddtheta, f)
    if status:
        raise SingularConfigurationError("the object-space inertia M~ is not positive definite")
    return dV, ddtheta, f


def object_acceleration(hand: HandObjectSystem, theta: ArrayLike, g_po: ArrayLike, Vb_po: ArrayLike,
                        tau: ArrayLike, *, contacts: GraspState | None = None) -> FloatArray:
    r"""The object's body acceleration :math:`\dot V = \tilde M^{-1}(F - \tilde C V - \tilde N)` under joint torques."""
    check_instance(hand, HandObjectSystem, "hand")
    gd = grasp_dynamics(hand, theta, g_po, Vb_po, contacts=contacts)
    return _accelerations(hand, gd, _twist(hand, Vb_po), _joints(hand, tau, "tau"))[0]


def contact_forces(hand: HandObjectSystem, theta: ArrayLike, g_po: ArrayLike, Vb_po: ArrayLike, tau: ArrayLike,
                   *, contacts: GraspState | None = None) -> FloatArray:
    r"""The contact forces during motion, :math:`f_c = J_h^{-T}(\tau - M_f\ddot\theta - C_f\dot\theta - N_f)`
    (MLS §6.2), with θ̈ = X V̇ + Ẋ V from the object-space dynamics.

    Returns
    -------
    ndarray, shape (Σm,)
        The forces the fingers apply to the object, contact-frame components in contact order (f1, f2 tangential,
        f3 normal > 0 when pushing, f4 torsion for soft fingers). :func:`split_contact_forces` separates the part
        that moves the object from the internal part.
    """
    check_instance(hand, HandObjectSystem, "hand")
    gd = grasp_dynamics(hand, theta, g_po, Vb_po, contacts=contacts)
    return _accelerations(hand, gd, _twist(hand, Vb_po), _joints(hand, tau, "tau"))[2]


def split_contact_forces(hand: HandObjectSystem, f: ArrayLike, *, contacts: GraspState | None = None
                         ) -> tuple[FloatArray, FloatArray]:
    r"""Split contact forces into the part that produces the object wrench, :math:`G^+Gf`, and the internal part
    :math:`(I - G^+G)f \in \mathcal N(G)` (MLS §5.3)."""
    check_instance(hand, HandObjectSystem, "hand")
    fc = as_array(f, "f", (hand.m,), batch=False, finite=True)
    G = _single(hand, contacts).G
    moving = np.linalg.pinv(G) @ (G @ fc)
    return moving, fc - moving



def hand_state_from_object(hand: HandObjectSystem, theta: ArrayLike, g_po: ArrayLike, Vb_po: ArrayLike, *,
                           contacts: GraspState | None = None) -> FloatArray:
    r"""The finger velocities that the grasp constraint gives, :math:`\dot\theta = J_h^{-1}G^TV`, shape (N,)."""
    check_instance(hand, HandObjectSystem, "hand")
    _require_square(hand)
    cs = _single(hand, contacts)
    J = hand_jacobian(hand, _joints(hand, theta, "theta"), g_po, contacts=cs)
    LU, piv = _lu_k(J, hand)
    return _k.lu_solve_vec(LU, piv, np.ascontiguousarray(cs.G.T @ _twist(hand, Vb_po)), False)

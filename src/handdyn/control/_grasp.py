r"""Object-trajectory tracking with internal-force regulation (MLS §6.5.1).

The object-space computed-torque law (MLS (6.40)) makes the grasped object follow a desired trajectory
(g_d, V_d, V̇_d) on SE(3):

.. math::
    F = \tilde M(a_d - K_v e_V - K_p e_g) + \tilde C V + \tilde N, \qquad
    \tau = J_h^T G^+ F + J_h^T f_N,

with the errors of :func:`handdyn.se3_tracking_errors`: :math:`e_g = \log(g_d^{-1}g)^\vee` (body frame),
:math:`e_V = V - \mathrm{Ad}_{g^{-1}g_d}V_d` and the transported feed-forward :math:`a_d` (which equals V̇_d on the
trajectory; using V̇_d itself, as printed, adds terms linear in the errors). Since :math:`GJ_h^{-T}\tau = F`, the
closed loop is :math:`\dot V = a_d - K_ve_V - K_pe_g`, i.e. :math:`\ddot e + K_v\dot e + K_pe = 0` to first order.

The contact forces that result are :math:`f_c = J_h^{-T}(\tau - M_f\ddot\theta - C_f\dot\theta - N_f)`: the
internal part of the command, f_N, is free, and the two methods of MLS §6.5.1 choose it.

**Method 1** (``method="optimize"``): every tick, choose the contact forces directly. With the commanded object
acceleration :math:`a = a_d - K_ve_V - K_pe_g`, the contact forces must produce the object's own Newton–Euler
wrench, :math:`Gf = M_o a + C_oV + N_o` (this equals :math:`F - X^T(M_f\ddot\theta + C_f\dot\theta + N_f)`,
X = J_h⁻¹Gᵀ, θ̈ = Xa + ẊV). The controller solves the second-order cone program

.. math:: \min \tfrac12\|f - f_{\mathrm{ref}}\|^2 \quad\text{s.t.}\quad Gf = M_oa + C_oV + N_o,\
          \|(f_1, f_2)\| \le (1 - \text{margin})\,\mu f_3,\ |f_4| \le (1 - \text{margin})\,\gamma f_3,

(:class:`handdyn.ContactForceSolver`, built once and re-solved every tick with the current G), with
:math:`f_{\mathrm{ref}}` an optional squeezing force, and commands :math:`\tau = J_h^Tf + M_f\ddot\theta +
C_f\dot\theta + N_f` — the same object motion as the law above (``G J_h⁻ᵀτ = F``), with the internal force chosen
so that the predicted contact forces are exactly f. When the program is infeasible the controller keeps the last
feasible internal force, reports it in :attr:`GraspController.events` and goes on.

**Redundant hands** (J_h of full row rank with more columns than rows, MLS §6.3): the same object law and internal
forces, plus a posture task in the internal motions :math:`\mathcal N(J_h)` that does no work on the object
(:mod:`handdyn.control._grasp_redundant` derives it; the closed-loop object error dynamics are those of the square
law). Nonmanipulable grasps (allowable twists H ≠ I) are refused with the object motions the fingers cannot produce.

**Checks** (runs never fail silently): at construction a grasp that is not force-closure is refused
(:class:`~handdyn.errors.NotForceClosureError`) unless ``allow_not_force_closure=True``; with ``theta0`` the hand
Jacobian is checked there too (otherwise at the first tick): a singular or ill-conditioned J_h (cond > ``cond_max``)
is refused unless ``allow_singular=True``, with the finger and the cause named. Every tick checks that the state is
finite and that cond(J_h) (exact, from the singular values of the fingers' blocks of J_h) stays below
``cond_max``: past ``cond_warn`` a :class:`ControlEvent` ("ill-conditioned") is logged, past ``cond_max`` one
("singular") is logged and :class:`~handdyn.errors.SingularConfigurationError` raised.

**Method 2** (``method="feedback"``): integral force feedback on measured contact forces (MLS (6.42)): the internal
force command is :math:`f_N = f_d + \alpha\int(f_d - P_N f_{\mathrm{meas}})\,dt`, with :math:`P_N = I - G^+G` the
projector onto the internal forces and α > 0. The printed law is written with :math:`(f - f_d)`; with that sign the
integral must carry a negative gain for the loop to converge, so handdyn writes it with α > 0 and
:math:`(f_d - f)`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .. import _compiled as _k
from .._validation import FloatArray, as_array, as_scalar, as_state, check_finite, check_pose
from ..errors import ConstraintViolationError, InfeasibleError, InputError, SingularConfigurationError
from ..grasp import WarmConeQP as _WarmConeQP
from ..hand import (
    GraspState,
    HandObjectSystem,
    JacobianCondition,
    grasp_dynamics,
    grasp_residual,
    hand_jacobian,
    jacobian_condition,
)
from ..lie import lift_se2, lift_se2_twist, unlift_se2
from . import _grasp_checks as _chk
from . import _grasp_redundant as _red
from . import _grasp_tick as _tk
from ._joint import gain_matrix

__all__ = ["ControlEvent", "GraspController"]

_PLANAR = [0, 1, 5]


@dataclass(frozen=True)
class ControlEvent:
    """Something the controller had to do differently at one tick (infeasible cone program, singular J_h, ...)."""

    tick: int
    kind: str
    message: str


@dataclass(eq=False)
class GraspController:
    r"""Object-trajectory tracking with internal-force regulation (module docstring; MLS §6.5.1).

    Parameters
    ----------
    hand : HandObjectSystem
        With a square J_h, or a redundant one (full row rank, more joints than contact constraints).
    Kp, Kv : float, (d,) or (d, d)
        Positive definite gains on the pose and twist errors (d = 6, planar 3).
    margin : float
        Method 1: the friction-cone margin, 0 ≤ margin < 1: every predicted contact force satisfies
        ‖(f1, f2)‖ ≤ (1 − margin) μ f3 (and ``|f4|`` ≤ (1 − margin) γ f3).
    squeeze : float or array-like (Σm,)
        Method 1: a reference internal force f_ref the cone program stays close to: a number is the normal force
        per contact of the internal force that maximises the smallest cone margin
        (:func:`handdyn.max_margin_internal_force`), scaled; an array is used as it is. Default 0 (minimum-norm
        forces, which sit on the shrunk cones' boundary when friction is needed).
    method : {"optimize", "feedback"}
    f_d : array-like (Σm,), optional
        Method 2: the desired internal force (in N(G)); default the scaled max-margin internal force with
        ``squeeze`` (or 1 N) per contact.
    alpha : float
        Method 2: the integral gain α > 0 (1/s).
    max_normal : float or array-like (k,), optional
        Method 1: upper bounds on the normal forces (actuator limits, N). Without them a force-closure grasp can
        resist any wrench by squeezing harder, so the cone program is never infeasible.
    use_measured_dtheta : bool
        Use the measured finger velocities in the fingers' velocity terms (a real plant's θ̇ differs from
        J_h⁻¹GᵀV by the contacts' compliance and rolling); otherwise θ̇ = J_h⁻¹GᵀV (redundant hands: the measured
        θ̇ made consistent with the grasp constraint, its internal part kept).
    theta0, g_po0 : array-like, optional
        The grasp posture (and object pose; default the finger-side contact frames): the hand Jacobian is checked at
        construction (rank, manipulability, conditioning); without them at the first tick. ``theta0`` is also the
        default nominal posture of the null-space task.
    allow_singular : bool
        Opt in to a grasp whose J_h is singular or ill-conditioned (cond > ``cond_max``) where the check is made
        (construction or first tick), or nonmanipulable; the ticks still raise once cond(J_h) exceeds
        ``cond_max``.
    allow_not_force_closure : bool
        Opt in to a grasp that is not force-closure (e.g. an object resting on fingers under gravity).
    cond_warn, cond_max : float
        The condition numbers of J_h at which a tick logs an "ill-conditioned" event (once, until cond falls
        below half of it) and at which it logs "singular" and raises SingularConfigurationError (naming the finger
        and the cause). Defaults 1e3 and 1e6.
    theta_nominal : array-like (N,), optional
        Redundant hands: the nominal posture of the null-space task (default ``theta0``, else the posture of the
        first tick).
    null_Kp, null_Kv : float
        Redundant hands: the posture stiffness K_N,p (1/s², default 25) and damping K_N,v (1/s, default 10, a
        critically damped pair) of θ̈_N = −K_N,v θ̇ − K_N,p (θ − θ_nom) − k_lim ∇φ_lim + k_man ∇Σ log w_c.
    joint_limits : array-like (2, N), optional
        Redundant hands: lower and upper joint limits (rad) for the barrier φ_lim (the chains carry none; without
        them that term is off).
    limit_gain, manipulability_gain : float
        Redundant hands: k_lim (rad/s², default 1) and k_man (rad²/s², default 1), the gains on the joint-limit
        barrier and on the fingers' log-manipulability gradient (away from singular finger postures).

    Attributes
    ----------
    grasp : GraspState
        Where the contacts are now (the hand's nominal frames at first; :meth:`update_contacts` replaces it, the
        model ``hand`` stays as it is unless the contact models or friction change).
    contact_forces : ndarray (Σm,)
        The contact forces the model predicts under the torques of the last call (fingers' dynamics included).
    null_space_torque : ndarray (N,)
        Redundant hands: the part τ_N = M_f(I − J_h⁺J_h)θ̈_N of the last torques (zero for a square J_h).
    condition_number : float
        cond(J_h) at the last tick.
    events : list of ControlEvent
    """

    hand: HandObjectSystem
    Kp: Any
    Kv: Any
    margin: float = 0.1
    squeeze: Any = 0.0
    method: str = "optimize"
    f_d: Any = None
    alpha: float = 20.0
    use_measured_dtheta: bool = True
    max_normal: Any = None
    theta0: Any = None
    g_po0: Any = None
    allow_singular: bool = False
    allow_not_force_closure: bool = False
    cond_warn: float = 1e3
    cond_max: float = 1e6
    theta_nominal: Any = None
    null_Kp: float = 25.0
    null_Kv: float = 10.0
    joint_limits: Any = None
    limit_gain: float = 1.0
    manipulability_gain: float = 1.0
    contact_forces: FloatArray = field(init=False)
    events: list[ControlEvent] = field(init=False, default_factory=list)
    grasp: GraspState = field(init=False)

    def __post_init__(self) -> None:
        from ..grasp import ContactForceSolver

        if not isinstance(self.hand, HandObjectSystem):
            raise InputError(f"hand: expected a handdyn.HandObjectSystem, got {type(self.hand).__name__}")
        if self.hand.m > self.hand.n:
            raise SingularConfigurationError(
                f"hand: J_h is {self.hand.m}x{self.hand.n}: more contact constraints than joints, so J_h cannot "
                "have full row rank (some contact forces would be produced by no joint torque); the grasp "
                "controller needs a square J_h or a redundant one (more joints than constraints)"
            )
        self._init_checks()
        d = self.hand.dim
        self._Kp = gain_matrix(self.Kp, d, "Kp")
        self._Kv = gain_matrix(self.Kv, d, "Kv")
        if not (0.0 <= as_scalar(self.margin, "margin", finite=False) < 1.0):
            raise InputError(f"margin: expected 0 <= margin < 1, got {self.margin!r}")
        if self.method not in ("optimize", "feedback"):
            raise InputError(f"method: expected 'optimize' or 'feedback', got {self.method!r}")
        if not (np.isfinite(self.alpha) and self.alpha > 0):
            raise InputError(f"alpha: expected a positive integral gain, got {self.alpha!r}")
        self.grasp = self.hand.nominal
        self._set_contacts(self.hand.contacts)
        self._solver = ContactForceSolver(self._shrunk, max_normal=self.max_normal)
        self._qp = _WarmConeQP(self._shrunk, self.hand.row_offsets, self.max_normal, self._solver)
        self._tick = 0
        self._tick_buffers: Any = None  # the fast path's buffers (handdyn.control._grasp_tick)
        self._square = not self.hand.planar  # the compiled tick (square or redundant J_h: _grasp_tick)
        self._integral = np.zeros(self.hand.m)
        self._last_internal = self._f_ref.copy()
        self.contact_forces = np.zeros(self.hand.m)
        self.null_space_torque = np.zeros(self.hand.n)
        self.condition_number = float("nan")
        if self.theta0 is not None:
            th0 = as_array(self.theta0, "theta0", (self.hand.n,), batch=False)
            check_finite(th0, "theta0")
            g0 = None if self.g_po0 is None else as_array(self.g_po0, "g_po0", self.hand.pose_shape, batch=False)
            self._check_structure(th0, g0)

    # ------------------------------------------------------------------ set-up
    def _init_checks(self) -> None:
        """Thresholds, null-space gains and force closure (see the class docstring)."""
        cw, cm = float(self.cond_warn), float(self.cond_max)
        if not (cw >= 1.0 and cm >= cw):  # also rejects NaN
            raise InputError(f"cond_warn, cond_max: expected 1 <= cond_warn <= cond_max, got {self.cond_warn!r}, "
                             f"{self.cond_max!r}")
        for name in ("null_Kp", "null_Kv", "limit_gain", "manipulability_gain"):
            v = float(getattr(self, name))
            if not (np.isfinite(v) and v >= 0):
                raise InputError(f"{name}: expected a finite gain >= 0, got {getattr(self, name)!r}")
        n = self.hand.n
        self._limits = None
        if self.joint_limits is not None:
            lim = as_array(self.joint_limits, "joint_limits", (2, n), batch=False)
            check_finite(lim, "joint_limits")
            if np.any(lim[1] <= lim[0]):
                raise InputError("joint_limits: expected lower < upper for every joint (rows: lower, upper)")
            self._limits = lim
        self._theta_nom = (None if self.theta_nominal is None
                           else as_array(self.theta_nominal, "theta_nominal", (n,), batch=False).copy())
        if self._theta_nom is None and self.theta0 is not None:
            self._theta_nom = as_array(self.theta0, "theta0", (n,), batch=False).copy()
        self._structure = _red.contact_structure(self.hand)
        self._structure_checked = False
        self._warned = False
        if not self.allow_not_force_closure:
            _chk.check_force_closure(self.hand)

    def _check_structure(self, theta: FloatArray, g_po: FloatArray | None) -> None:
        """Rank, manipulability and conditioning of J_h at a posture (skipped with ``allow_singular``)."""
        self._structure_checked = True
        if self.allow_singular:
            return
        J = hand_jacobian(self.hand, theta, g_po, contacts=self.grasp)
        _chk.check_hand_jacobian(self.hand, J, self.grasp.G, float(self.cond_max))

    def _set_contacts(self, contacts: tuple[Any, ...]) -> None:
        from ..grasp import Contact, max_margin_internal_force

        s = 1.0 - float(self.margin)
        g = self.grasp.g_oc  # the current frames (lifted to SE(3) for a planar hand)
        frames = list(unlift_se2(g)) if self.hand.planar else list(g)
        self._shrunk = tuple(
            Contact(f, c.model, c.mu * s if c.model != "frictionless" else None,
                    c.gamma * s if c.model == "soft" else None, check=False)
            for f, c in zip(frames, contacts)
        )
        G = self.grasp.G
        self._Gpinv = np.linalg.pinv(G)
        self._PN = np.eye(self.hand.m) - self._Gpinv @ G
        self._normal_rows = np.array([self.hand.row_offsets[i] + _normal_index(c) for i, c in enumerate(contacts)])
        sq = np.asarray(self.squeeze, dtype=float)
        if sq.ndim == 0:
            if sq < 0 or not np.isfinite(sq):
                raise InputError(f"squeeze: expected a normal force >= 0, got {float(sq)!r}")
            if sq > 0 or self.method == "feedback":
                f_int = np.asarray(max_margin_internal_force(self._shrunk)[0], dtype=float)
                normals = np.array([f_int[self.hand.row_offsets[i] + _normal_index(c)]
                                    for i, c in enumerate(contacts)])
                scale = (float(sq) if sq > 0 else 1.0) / max(float(normals.mean()), 1e-300)
                f_ref = f_int * scale
            else:
                f_ref = np.zeros(self.hand.m)
        else:
            f_ref = as_array(sq, "squeeze", (self.hand.m,), batch=False).copy()
        self._f_ref = f_ref
        if self.f_d is None:
            self._fd = self._PN @ f_ref
        else:
            self._fd = self._PN @ as_array(self.f_d, "f_d", (self.hand.m,), batch=False)  # its part in N(G)

    def update_contacts(self, contacts: Any, g_tc: Any = None, *, refresh_reference: bool = False,
                        check: bool = True) -> None:
        """New contact frames (object side, and finger side g_tc) for the same contact structure, e.g. re-estimated
        from the measured fingertip and object geometry on a plant whose fingertips roll (called every tick).

        Only the grasp state changes (:attr:`grasp`: the frames and G; no new model is built), and the cone program
        keeps its set-up (it is re-solved with the new G). The internal forces are carried over to the new N(G):
        the integral of method 2, the last feasible internal force, the desired f_d of method 2 and the reference
        f_ref of a scalar ``squeeze`` are projected onto it (f_ref then rescaled to its mean normal force), so that
        consecutive ticks command the same internal force in contact coordinates; an array ``squeeze`` is used as
        it is. ``refresh_reference=True`` recomputes the max-margin internal force for the new contacts instead
        (one more cone program, ~0.2 ms). Contacts with other friction coefficients change the model: the
        controller then builds a new hand (:meth:`HandObjectSystem.with_contacts`) and a new cone program.

        Parameters
        ----------
        contacts : array-like (k, 4, 4) (planar (k, 3, 3)), or sequence of Contact
            The new contact frames g_oc on the object, or contacts with the same number, order and models as the
            controller's hand (friction coefficients may change).
        g_tc : array-like, shape (k, 4, 4), optional
            Finger-side contact frames in the tool frames (default: keep the current ones).
        refresh_reference : bool
        check : bool
            Validate the frames (rigid motions); a runner that builds them itself may skip it (NaN is still
            rejected).
        """
        h = self.hand
        tc = self.grasp.g_tc if g_tc is None else g_tc
        if isinstance(contacts, np.ndarray):
            self.grasp = h.grasp_state(contacts, tc, check=check)
        else:
            from ..grasp import as_contacts

            cs = as_contacts(contacts)
            if len(cs) != h.k or any(a.model != b.model for a, b in zip(cs, h.contacts)):
                raise InputError("contacts: expected the same number and models of contacts as the controller's hand")
            if any(a.mu != b.mu or a.gamma != b.gamma for a, b in zip(cs, h.contacts)):
                # the cones themselves change: a new model, new shrunk contacts and a new cone program
                from ..grasp import ContactForceSolver

                self.hand = h.with_contacts(cs, tc)
                self.grasp = self.hand.nominal
                self._set_contacts(self.hand.contacts)
                self._solver = ContactForceSolver(self._shrunk, max_normal=self.max_normal)
                self._qp = _WarmConeQP(self._shrunk, self.hand.row_offsets, self.max_normal, self._solver)
                self._integral = self._PN @ self._integral
                return
            frames = np.array([c.g_oc for c in cs])
            self.grasp = h.grasp_state(frames, tc, check=check)
        if refresh_reference:
            self._set_contacts(self.hand.contacts)
            self._integral = self._PN @ self._integral
            return
        self._carry_internal_forces()

    def _carry_internal_forces(self) -> None:
        G = self.grasp.G
        self._Gpinv = np.linalg.pinv(G)
        PN = np.eye(self.hand.m) - self._Gpinv @ G
        self._PN = PN
        self._integral = PN @ self._integral
        self._last_internal = PN @ self._last_internal
        sq = np.asarray(self.squeeze, dtype=float)
        if sq.ndim == 0 and (sq > 0 or self.method == "feedback"):
            target = float(sq) if sq > 0 else 1.0
            f_ref = PN @ self._f_ref
            normals = f_ref[self._normal_rows]
            mean = float(normals.mean())
            if not mean > 0:  # pragma: no cover - the contacts would have to turn by ~90° within one tick
                self._set_contacts(self.hand.contacts)
                return
            self._f_ref = f_ref * (target / mean)
        self._fd = PN @ (self._f_ref if self.f_d is None else self._fd)

    # ------------------------------------------------------------------ the law
    def torques(
        self,
        theta: ArrayLike,
        dtheta: ArrayLike,
        g_po: ArrayLike,
        Vb_po: ArrayLike,
        g_d: ArrayLike,
        Vb_d: ArrayLike,
        dVb_d: ArrayLike,
        *,
        f_measured: ArrayLike | None = None,
        dt: float | None = None,
        check: bool = True,
    ) -> FloatArray:
        r"""Joint torques (N,) that make the object follow (g_d, V_d, V̇_d) (module docstring).

        Parameters
        ----------
        theta, dtheta : array-like, shape (N,)
            Measured finger joints and velocities.
        g_po, Vb_po : array-like, shapes (4, 4), (6,) (planar (3, 3), (3,))
            Measured object pose and body velocity.
        g_d, Vb_d, dVb_d : desired pose, body velocity and body acceleration.
        f_measured : array-like, shape (Σm,), optional
            Method 2: the measured contact forces (contact-frame components).
        dt : float, optional
            Method 2: the time since the last call (for the integral).
        check : bool
            Check that (θ, g_po) is a consistent grasp (turn off on a real plant, whose contacts are compliant).
        """
        self._tick += 1
        if self._square and self._structure_checked:  # two compiled calls; None: the checked path below
            tau_fast = _tk.fast_torques(self, theta, dtheta, g_po, Vb_po, g_d, Vb_d, dVb_d, f_measured, dt, check)
            if tau_fast is not None:
                return tau_fast
        hand = self.hand
        th = as_state(theta, "theta", (hand.n,))
        dth = as_state(dtheta, "dtheta", (hand.n,))
        V = as_state(Vb_po, "Vb_po", (hand.dim,))
        g = as_state(g_po, "g_po", hand.pose_shape)
        if not (_k.all_finite(th) and _k.all_finite(dth)):
            raise InputError("theta, dtheta: expected finite values, got NaN or inf")
        if not (_k.all_finite(g) and _k.all_finite(V)):
            raise InputError("g_po, Vb_po: expected finite values, got NaN or inf")
        check_pose(as_state(g_d, "g_d", hand.pose_shape), "g_d", hand.planar)  # the target is a rigid motion too
        if not self._structure_checked:
            self._check_structure(th, g)
        if hand.n > hand.m:
            return self._redundant_torques(th, dth, g, V, g_d, Vb_d, dVb_d, f_measured, dt, check)
        try:
            gd = grasp_dynamics(hand, th, g, V, check=check, contacts=self.grasp)
        except SingularConfigurationError:
            self._monitor(jacobian_condition(hand, hand_jacobian(hand, th, g, contacts=self.grasp)))
            raise
        self._monitor(jacobian_condition(hand, gd.J_h))
        a = self._commanded_acceleration(g, V, g_d, Vb_d, dVb_d)
        W_obj = gd.M_o @ a + gd.C_o @ V + gd.N_o
        f = self._internal(W_obj, f_measured, dt)
        ddtheta = gd.X @ a + gd.dX @ V
        finger = self._finger_terms(th, dth, ddtheta, gd.M_f, gd.C_f, gd.N_f, gd.dtheta)
        tau: FloatArray = gd.J_h.T @ f + finger
        # The model's contact forces under these torques (as hd.contact_forces computes them).
        pred = tau - gd.M_f @ ddtheta - gd.C_f @ gd.dtheta - gd.N_f
        self.contact_forces = _k.lu_solve_vec(gd.lu[0], gd.lu[1], pred, True)
        if not _k.all_finite(tau):  # pragma: no cover - every step above is checked
            raise SingularConfigurationError("grasp controller: non-finite torques")
        return tau

    def _internal(self, W_obj: FloatArray, f_measured: ArrayLike | None, dt: float | None) -> FloatArray:
        return self._optimize(W_obj) if self.method == "optimize" else self._feedback(W_obj, f_measured, dt)

    def _finger_terms(self, th: FloatArray, dth: FloatArray, ddtheta: FloatArray, M_f: FloatArray, C_f: FloatArray,
                      N_f: FloatArray, dth_model: FloatArray) -> FloatArray:
        """M_f θ̈ + C_f θ̇ + N_f, by Newton–Euler with the measured θ̇ (hd.inverse_dynamics) if
        ``use_measured_dtheta``, else from the model's terms at the consistent θ̇."""
        if self.use_measured_dtheta:
            fs = self.hand.fingers
            finger = np.empty((1, self.hand.n))
            p = fs.packed
            _k.rnea_batch(p.rows, p.offsets, p.gravity, th[None], dth[None], ddtheta[None], finger)
            return np.asarray(finger[0] + fs.damping * dth, dtype=float)
        return np.asarray(M_f @ ddtheta + C_f @ dth_model + N_f, dtype=float)

    def _redundant_torques(self, th: FloatArray, dth: FloatArray, g: FloatArray, V: FloatArray, g_d: ArrayLike,
                           Vb_d: ArrayLike, dVb_d: ArrayLike, f_measured: ArrayLike | None, dt: float | None,
                           check: bool) -> FloatArray:
        """The redundant law (:mod:`handdyn.control._grasp_redundant`)."""
        hand = self.hand
        rt = _red.redundant_terms(hand, self._structure, self.grasp, th, dth, g, V, check)
        if rt.status in (3, 4):
            res = float(np.max(grasp_residual(hand, th, g, contacts=self.grasp)))
            raise ConstraintViolationError(f"theta, g_po: not a consistent grasp (grasp residual {res:.3g} > "
                                           f"{hand.atol:g}); pass check=False on a compliant plant")
        self._monitor_blocks(rt.sigma, rt.J_h)
        if rt.status == 2:  # pragma: no cover - the condition check above raises first
            raise SingularConfigurationError("J_h is singular at this configuration (not of full row rank)")
        if self._theta_nom is None:
            self._theta_nom = th.copy()
        a = self._commanded_acceleration(g, V, g_d, Vb_d, dVb_d)
        W_obj = rt.M_o @ a + rt.C_o @ V + rt.N_o
        f = self._internal(W_obj, f_measured, dt)
        acc_N = _red.null_space_acceleration(th, rt.dtheta, self._theta_nom, float(self.null_Kp),
                                             float(self.null_Kv), self._limits, float(self.limit_gain),
                                             rt.grad_log_w, float(self.manipulability_gain))
        ddtheta, dd_null = _red.redundant_accelerations(rt, self.grasp.G, a, acc_N)
        finger = self._finger_terms(th, dth, ddtheta, rt.M_f, rt.C_f, rt.N_f, rt.dtheta)
        tau: FloatArray = rt.J_h.T @ f + finger
        self.null_space_torque = rt.M_f @ dd_null
        pred = tau - rt.M_f @ ddtheta - rt.C_f @ rt.dtheta - rt.N_f
        self.contact_forces = rt.J_pinv.T @ pred
        if not _k.all_finite(tau):  # pragma: no cover - every step above is checked
            raise SingularConfigurationError("grasp controller: non-finite torques")
        return tau

    def _monitor_blocks(self, sigma: FloatArray, J: FloatArray) -> None:
        """:meth:`_monitor` from the fingers' singular values (2, k) of the compiled kernels: cond J_h alone while
        it stays below ``cond_warn`` (no warning to reset), else the full monitor."""
        lo, hi = min(sigma[0].tolist()), max(sigma[1].tolist())
        cond = hi / lo if lo > 0 else float("inf")
        if cond <= self.cond_warn and not self._warned:  # NaN goes to the monitor
            self.condition_number = cond
            return
        self._monitor(JacobianCondition.from_blocks(sigma, J.copy()))

    def _monitor(self, c: JacobianCondition) -> None:
        """cond(J_h) against ``cond_warn`` and ``cond_max`` (class docstring)."""
        cond = c.cond
        self.condition_number = cond
        if cond > float(self.cond_max) or not np.isfinite(cond):
            msg = _chk.singular_message(self.hand, c, float(self.cond_max))
            self.events.append(ControlEvent(self._tick, "singular", msg))
            raise SingularConfigurationError(msg)
        if cond > float(self.cond_warn) and not self._warned:
            self._warned = True
            self.events.append(ControlEvent(self._tick, "ill-conditioned",
                                            f"cond(J_h) = {cond:.3g} passed cond_warn = {float(self.cond_warn):g} "
                                            f"(the controller fails at cond_max = {float(self.cond_max):g}); "
                                            + _chk.worst_finger(self.hand, c)))
        elif self._warned and cond < 0.5 * float(self.cond_warn):
            self._warned = False

    def _commanded_acceleration(self, g_po: ArrayLike, V: FloatArray, g_d: ArrayLike, Vb_d: ArrayLike,
                                dVb_d: ArrayLike) -> FloatArray:
        hand = self.hand
        d = hand.dim
        pose = hand.pose_shape
        g = as_state(g_po, "g_po", pose)
        gdes = as_state(g_d, "g_d", pose)
        Vd = as_state(Vb_d, "Vb_d", (d,))
        dVd = as_state(dVb_d, "dVb_d", (d,))
        if not (_k.all_finite(gdes) and _k.all_finite(Vd) and _k.all_finite(dVd)):
            raise InputError("g_d, Vb_d, dVb_d: expected finite values, got NaN or inf")
        e_g, e_V, a_d = np.empty(6), np.empty(6), np.empty(6)
        if hand.planar:
            _k.se3_errors(lift_se2(g), lift_se2_twist(V), lift_se2(gdes), lift_se2_twist(Vd), lift_se2_twist(dVd),
                          e_g, e_V, a_d)
            e_g, e_V, a_d = e_g[_PLANAR], e_V[_PLANAR], a_d[_PLANAR]
        else:
            _k.se3_errors(g, V, gdes, Vd, dVd, e_g, e_V, a_d)
        self.last_errors = (e_g, e_V)
        return a_d - self._Kv @ e_V - self._Kp @ e_g

    def _optimize(self, W_obj: FloatArray) -> FloatArray:
        try:
            f = self._qp.solve(W_obj, self.grasp.G, self._f_ref)
            if not self._qp.last_exact:  # Clarabel's answer: check it (the Newton path proved its KKT conditions)
                worst = float(self._solver.margins(f).min())
                if not np.all(np.isfinite(f)) or worst < -1e-6 * (1.0 + float(np.abs(f).max())):
                    raise InfeasibleError(f"contact forces leave the shrunk cones by {-worst:.3g}")
            self._last_internal = self._PN @ f
            return np.asarray(f, dtype=float)
        except InfeasibleError as exc:
            self.events.append(ControlEvent(self._tick, "infeasible",
                                            f"internal-force program infeasible ({exc}); kept the last feasible "
                                            "internal force"))
            return self._Gpinv @ W_obj + self._last_internal

    def _feedback(self, W_obj: FloatArray, f_measured: ArrayLike | None, dt: float | None) -> FloatArray:
        if f_measured is not None:
            if dt is None or not dt > 0:
                raise InputError(f"dt: method 2 needs the positive time since the last call, got {dt!r}")
            fm = as_array(f_measured, "f_measured", (self.hand.m,), batch=False)
            check_finite(fm, "f_measured")
            self._integral += (self._fd - self._PN @ fm) * float(dt)
        f_N = self._fd + self.alpha * self._PN @ self._integral
        return self._Gpinv @ W_obj + f_N

    @property
    def commanded_internal_force(self) -> FloatArray:
        """The internal force (Σm,) the controller commands now: method 2, f_d (in the current N(G)); method 1,
        the internal part :math:`P_N f` of the last cone-program solution (before the first call, of f_ref)."""
        return (self._fd if self.method == "feedback" else self._last_internal).copy()

    def reset(self) -> None:
        """Forget the integral of method 2, the last feasible internal force and the events."""
        self._integral[:] = 0.0
        self._last_internal = self._f_ref.copy()
        self.events.clear()
        self._tick = 0
        self._warned = False


def _normal_index(c: Any) -> int:
    return c.cone.normal_index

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
from .._validation import FloatArray, as_array, as_state, check_finite
from ..errors import InfeasibleError, InputError, SingularConfigurationError
from ..hand import HandObjectSystem, grasp_dynamics
from ..lie import lift_se2, lift_se2_twist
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
        With a square J_h.
    Kp, Kv : float, (d,) or (d, d)
        Positive definite gains on the pose and twist errors (d = 6, planar 3).
    margin : float
        Method 1: the friction-cone margin, 0 ≤ margin < 1: every predicted contact force satisfies
        ‖(f1, f2)‖ ≤ (1 − margin) μ f3 (and |f4| ≤ (1 − margin) γ f3).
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
        J_h⁻¹GᵀV by the contacts' compliance and rolling); otherwise θ̇ = J_h⁻¹GᵀV.

    Attributes
    ----------
    contact_forces : ndarray (Σm,)
        The contact forces the model predicts under the torques of the last call (fingers' dynamics included).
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
    contact_forces: FloatArray = field(init=False)
    events: list[ControlEvent] = field(init=False, default_factory=list)

    def __post_init__(self) -> None:
        from ..grasp import ContactForceSolver

        if not isinstance(self.hand, HandObjectSystem):
            raise InputError(f"hand: expected a handdyn.HandObjectSystem, got {type(self.hand).__name__}")
        if self.hand.m != self.hand.n:
            raise SingularConfigurationError(
                f"hand: J_h is {self.hand.m}x{self.hand.n}; the grasp controller needs a square J_h"
            )
        d = self.hand.dim
        self._Kp = gain_matrix(self.Kp, d, "Kp")
        self._Kv = gain_matrix(self.Kv, d, "Kv")
        if not (0.0 <= float(self.margin) < 1.0):
            raise InputError(f"margin: expected 0 <= margin < 1, got {self.margin!r}")
        if self.method not in ("optimize", "feedback"):
            raise InputError(f"method: expected 'optimize' or 'feedback', got {self.method!r}")
        if not (np.isfinite(self.alpha) and self.alpha > 0):
            raise InputError(f"alpha: expected a positive integral gain, got {self.alpha!r}")
        self._set_contacts(self.hand.contacts)
        self._solver = ContactForceSolver(self._shrunk, max_normal=self.max_normal)
        self._qp = _WarmConeQP(self._shrunk, self.hand.row_offsets, self.max_normal, self._solver)
        self._tick = 0
        self._integral = np.zeros(self.hand.m)
        self._last_internal = self._f_ref.copy()
        self.contact_forces = np.zeros(self.hand.m)

    # ------------------------------------------------------------------ set-up
    def _set_contacts(self, contacts: tuple[Any, ...]) -> None:
        from ..grasp import Contact, max_margin_internal_force

        s = 1.0 - float(self.margin)
        self._shrunk = tuple(
            Contact(c.g_oc, c.model, c.mu * s if c.model != "frictionless" else None,
                    c.gamma * s if c.model == "soft" else None, check=False)
            for c in contacts
        )
        G = self.hand.G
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

        The cone program keeps its set-up (it is re-solved with the new G); the fingers' compiled data are shared
        with the new hand (only the contact frames, G and g_tc change). The internal forces are carried over to
        the new N(G): the integral of method 2, the last feasible internal force, the desired f_d of method 2 and
        the reference f_ref of a scalar ``squeeze`` are projected onto it (f_ref then rescaled to its mean normal
        force), so that consecutive ticks command the same internal force in contact coordinates; an array
        ``squeeze`` is used as it is. ``refresh_reference=True`` recomputes the max-margin internal force for the
        new contacts instead (one more cone program, ~0.2 ms).

        Parameters
        ----------
        contacts : sequence of Contact
            Same number, order and models as the controller's hand (friction coefficients may change).
        g_tc : array-like, shape (k, 4, 4), optional
            Finger-side contact frames in the tool frames (default: keep the current ones).
        refresh_reference : bool
        check : bool
            Validate g_tc (SE(3)); a runner that builds the frames itself may skip it.
        """
        from ..grasp import as_contacts

        cs = as_contacts(contacts)
        h = self.hand
        if len(cs) != h.k or any(a.model != b.model for a, b in zip(cs, h.contacts)):
            raise InputError("contacts: expected the same number and models of contacts as the controller's hand")
        if any(a.mu != b.mu or a.gamma != b.gamma for a, b in zip(cs, h.contacts)):
            # the cones themselves change: rebuild the shrunk contacts and the cone program's structure
            from ..grasp import ContactForceSolver

            self.hand = _hand_with_contacts(h, cs, g_tc, check)
            self._set_contacts(self.hand.contacts)
            self._solver = ContactForceSolver(self._shrunk, max_normal=self.max_normal)
            self._qp = _WarmConeQP(self._shrunk, self.hand.row_offsets, self.max_normal, self._solver)
            self._integral = self._PN @ self._integral
            return
        self.hand = _hand_with_contacts(h, cs, g_tc, check)
        if refresh_reference:
            self._set_contacts(self.hand.contacts)
            self._integral = self._PN @ self._integral
            return
        G = self.hand.G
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
        hand = self.hand
        self._tick += 1
        th = as_state(theta, "theta", (hand.n,))
        dth = as_state(dtheta, "dtheta", (hand.n,))
        V = as_state(Vb_po, "Vb_po", (hand.dim,))
        if not (_k.all_finite(th) and _k.all_finite(dth)):
            raise InputError("theta, dtheta: expected finite values, got NaN or inf")
        gd = grasp_dynamics(hand, th, g_po, V, check=check)
        a = self._commanded_acceleration(g_po, V, g_d, Vb_d, dVb_d)
        W_obj = gd.M_o @ a + gd.C_o @ V + gd.N_o
        if self.method == "optimize":
            f = self._optimize(W_obj, gd)
        else:
            f = self._feedback(W_obj, f_measured, dt)
        ddtheta = gd.X @ a + gd.dX @ V
        if self.use_measured_dtheta:
            # M_f θ̈ + C_f(θ, θ̇)θ̇ + N_f(θ, θ̇) by Newton–Euler with the measured θ̇ (hd.inverse_dynamics)
            fs = hand.fingers
            finger = np.empty((1, hand.n))
            _k.rnea_batch(tuple(fs.packed), th[None], dth[None], ddtheta[None], finger)
            finger = finger[0] + fs.damping * dth
        else:
            finger = gd.M_f @ ddtheta + gd.C_f @ gd.dtheta + gd.N_f
        tau: FloatArray = gd.J_h.T @ f + finger
        # The model's contact forces under these torques (as hd.contact_forces computes them).
        pred = tau - gd.M_f @ ddtheta - gd.C_f @ gd.dtheta - gd.N_f
        self.contact_forces = _k.lu_solve_vec(gd.lu[0], gd.lu[1], pred, True)
        if not _k.all_finite(tau):  # pragma: no cover - every step above is checked
            raise SingularConfigurationError("grasp controller: non-finite torques")
        return tau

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

    def _optimize(self, W_obj: FloatArray, gd: Any) -> FloatArray:
        try:
            f = self._qp.solve(W_obj, self.hand.G, self._f_ref)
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


def _normal_index(c: Any) -> int:
    return c.cone.normal_index


class _WarmConeQP:
    r"""The contact-force program of method 1, re-solved every tick from the last solution.

    min ½‖f − f_ref‖² s.t. Gf = W, f in the (shrunk) cones (and normal forces below their bounds). Newton's
    method on the KKT equations of the previous tick's active set (which friction, torsion and normal-force
    constraints hold with equality) converges in one or two iterations when the set is unchanged; a changed set
    is corrected by adding the most violated or dropping the most negative multiplier (a few times), and if
    that fails Clarabel solves the program cold (:class:`handdyn.ContactForceSolver`) and its answer, polished
    the same way, seeds the next tick. The result is the exact optimum (KKT residual below ``tol``), not an
    interior-point approximation.
    """

    def __init__(self, contacts: tuple[Any, ...], row_offsets: tuple[int, ...], max_normal: Any, fallback: Any
                 ) -> None:
        nidx, nlen, ncoef, nnorm, ln, lsign, lb = [], [], [], [], [], [], []
        k = len(contacts)
        fmax = None if max_normal is None else np.broadcast_to(np.asarray(max_normal, dtype=float), (k,))
        for i, c in enumerate(contacts):
            o = row_offsets[i]
            ni = o + c.cone.normal_index
            if c.model in ("point", "soft"):
                tang = [o] if c.planar else [o, o + 1]
                nidx.append(tang + [-1] * (2 - len(tang)))
                nlen.append(len(tang))
                ncoef.append(c.mu)
                nnorm.append(ni)
            if c.model == "soft":
                nidx.append([o + 3, -1])
                nlen.append(1)
                ncoef.append(c.gamma)
                nnorm.append(ni)
            if c.model == "frictionless":
                ln.append(ni)
                lsign.append(-1.0)
                lb.append(0.0)
            if fmax is not None:
                ln.append(ni)
                lsign.append(1.0)
                lb.append(float(fmax[i]))
        self.nidx = np.array(nidx, dtype=np.int64).reshape(-1, 2)
        self.nlen = np.array(nlen, dtype=np.int64)
        self.ncoef = np.array(ncoef, dtype=float)
        self.nnorm = np.array(nnorm, dtype=np.int64)
        self.ln = np.array(ln, dtype=np.int64)
        self.lsign = np.array(lsign, dtype=float)
        self.lb = np.array(lb, dtype=float)
        self.fallback = fallback
        self.m = row_offsets[-1]
        self.f: FloatArray = np.zeros(self.m)
        self.lam: FloatArray = np.zeros(0)
        self.nu_n: FloatArray = np.zeros(len(self.nlen))
        self.nu_l: FloatArray = np.zeros(len(self.ln))
        self.act_n: np.ndarray = np.zeros(len(self.nlen), dtype=bool)
        self.act_l: np.ndarray = np.zeros(len(self.ln), dtype=bool)
        self.warm = False
        self.last_exact = False
        self.cold_solves = 0
        self.solves = 0

    def _c(self, f: FloatArray) -> tuple[FloatArray, FloatArray]:
        cn = np.array([np.linalg.norm(f[self.nidx[j, : self.nlen[j]]]) - self.ncoef[j] * f[self.nnorm[j]]
                       for j in range(len(self.nlen))])
        cl = self.lsign * f[self.ln] - self.lb if len(self.ln) else np.zeros(0)
        return cn, cl

    def _newton(self, G: FloatArray, W: FloatArray, r: FloatArray, f: FloatArray, lam: FloatArray,
                nu_n: FloatArray, nu_l: FloatArray, act_n: np.ndarray, act_l: np.ndarray) -> int:
        scale = 1.0 + float(np.abs(W).max()) + float(np.abs(r).max())
        return int(_k.cone_qp_active_set(G, W, r, self.nidx, self.nlen, self.ncoef, self.nnorm, self.ln,
                                         self.lsign, self.lb, act_n, act_l, f, lam, nu_n, nu_l, 1e-11 * scale,
                                         8, 4))

    def solve(self, W: FloatArray, G: FloatArray, r: FloatArray) -> FloatArray:
        self.solves += 1
        W = np.ascontiguousarray(W, dtype=float)
        G = np.ascontiguousarray(G, dtype=float)
        r = np.ascontiguousarray(r, dtype=float)
        if self.warm:
            f, lam = self.f.copy(), self.lam.copy()
            nu_n, nu_l, act_n, act_l = self.nu_n.copy(), self.nu_l.copy(), self.act_n.copy(), self.act_l.copy()
            if self._newton(G, W, r, f, lam, nu_n, nu_l, act_n, act_l) == 0:
                self.f, self.lam, self.nu_n, self.nu_l, self.act_n, self.act_l = f, lam, nu_n, nu_l, act_n, act_l
                self.last_exact = True
                return f.copy()
        self.cold_solves += 1
        self.last_exact = False
        f0 = np.asarray(self.fallback.solve(W, G, f_ref=r, check=False), dtype=float)
        cn, cl = self._c(f0)
        tol = 1e-6 * (1.0 + float(np.abs(f0).max()))
        act_n, act_l = cn > -tol, cl > -tol
        f, lam = f0.copy(), np.zeros(W.shape[0])
        nu_n, nu_l = np.zeros(len(cn)), np.zeros(len(cl))
        if self._newton(G, W, r, f, lam, nu_n, nu_l, act_n, act_l) == 0:
            self.f, self.lam, self.nu_n, self.nu_l, self.act_n, self.act_l = f, lam, nu_n, nu_l, act_n, act_l
            self.warm = True
            self.last_exact = True
            return f.copy()
        self.warm = False
        return f0


def _hand_with_contacts(h: HandObjectSystem, contacts: tuple[Any, ...], g_tc: Any, check: bool) -> HandObjectSystem:
    """``h`` with new contact frames of the same structure, sharing everything else (fingers and their compiled
    data, body, gravity, rows): equal, field by field, to ``HandObjectSystem(h.fingers, contacts, h.body.mass,
    h.body.inertia, g_tc=g_tc, gravity=h.gravity, atol=h.atol, name=h.name)`` (tests/test_grasp_control.py
    checks that), without re-packing the fingers (~0.1 ms)."""
    from ..grasp import grasp_map
    from ..lie import lift_se2

    if g_tc is None:
        tc = h.g_tc
    else:
        tc = np.array(as_array(g_tc, "g_tc", (h.k, 4, 4), batch=False), dtype=float)
        if check:
            from .._validation import check_se3

            check_se3(tc, "g_tc")
        else:
            check_finite(tc, "g_tc")
    new = object.__new__(HandObjectSystem)
    new.__dict__.update(h.__dict__)
    g_oc = np.array([lift_se2(c.g_oc) if h.planar else c.g_oc for c in contacts], dtype=float)
    G = np.array(grasp_map(contacts, check=False), dtype=float)
    for key, val in (("g_tc", tc), ("G", G), ("g_oc", g_oc)):
        val = np.array(val, dtype=float)
        val.setflags(write=False)
        object.__setattr__(new, key, val)
    object.__setattr__(new, "contacts", tuple(contacts))
    return new

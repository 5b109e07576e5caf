r"""Simulation of a hand holding an object (MLS §6.2): the full constrained system and the reduced object-space
equations, with the contact forces along the way and events when a contact would slip or open.

**Full system** (``method="full"``): fingers and object as one constrained mechanical system, ν = (θ̇, V),
:math:`\mathcal M\dot\nu + h + A^T\lambda = (\tau, 0)`, :math:`A = [J_h\ \ -G^T]`; the contact forces are the
multipliers λ (:func:`full_accelerations`). Constraint stabilisation (Baumgarte): the
acceleration constraint :math:`A\dot\nu + \dot A\nu = 0` is replaced by
:math:`A\dot\nu + \dot A\nu + 2\alpha A\nu + \beta^2\phi = 0`, with φ the position-level grasp residual (the
finger's contact point relative to the object's, in contact-frame components, and for soft fingers the relative
rotation about the normal).

**Reduced system** (``method="reduced"``): the object-space equations :math:`\tilde M\dot V + \tilde CV + \tilde N =
G J_h^{-T}\tau` with the fingers following :math:`\dot\theta = J_h^{-1}(G^TV - \beta\phi)` (the β term keeps the
fingertips on the contacts against integration drift).

Both integrate the object pose on SE(3) through a unit quaternion and position (renormalised at every evaluation;
the pose is returned as 4×4 matrices), with SciPy's adaptive ``solve_ivp`` (default DOP853) or a fixed-step RK4.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .. import _compiled as _k
from .._validation import FloatArray, as_array, as_scalar, as_state, check_instance, check_pose
from ..chains import dynamics_terms, forward_kinematics, spatial_jacobian, spatial_jacobian_dot
from ..errors import ConstraintViolationError, InputError, SingularConfigurationError
from ..lie import adjoint, lift_se2, lift_se2_twist
from ._coding import _Coder
from ._dynamics import (
    _accelerations,
    _grasp_pack,
    grasp_dynamics,
    hand_state_from_object,
)
from ._health import (
    COND_LIMIT,
    COND_WARNING,
    IllConditionedWarning,
    _condition_at,
    _integrate_or_fail,
    _nonfinite_names,
    _singular_message,
    hand_jacobian_condition,
    jacobian_condition,
)
from ._state import GraspState
from ._system import (
    HandObjectSystem,
    _jh,
    _jh_dot,
    _pose,
    _single,
)

__all__ = ["GraspSimulation", "full_accelerations", "grasp_constraint_residual", "simulate_grasp", "step_grasp"]

TorqueInput = Callable[[float, FloatArray, FloatArray, FloatArray, FloatArray], ArrayLike] | ArrayLike


# ---------------------------------------------------------------------------------------------- residuals
def grasp_constraint_residual(hand: HandObjectSystem, theta: ArrayLike, g_po: ArrayLike, *,
                              contacts: GraspState | None = None) -> FloatArray:
    r"""The position-level grasp residual φ (Σm,): per contact, the finger's contact point relative to the
    object's in contact-frame components (the translational rows the contact constrains); the torsion row of a
    soft finger is 0.

    Zero at a consistent grasp; the translational rows of :math:`J_h\dot\theta - G^TV` are its time derivative.
    The soft finger's torsion constraint (no relative rotation about the normal, which is fixed in the object) is
    not integrable — rotations about the two tangent axes generate every relative rotation — so it has no
    position-level residual and is stabilised at the velocity level only.
    """
    check_instance(hand, HandObjectSystem, "hand")
    t = as_array(theta, "theta", (hand.n,), batch=False, finite=True)
    g = as_array(g_po, "g_po", hand.pose_shape, batch=False)
    check_pose(g, "g_po", hand.planar)
    g4 = lift_se2(g) if hand.planar else g
    return _phi(hand, t, g4, _single(hand, contacts))


def _phi(hand: HandObjectSystem, theta: FloatArray, g4: FloatArray, cs: GraspState) -> FloatArray:
    gf = forward_kinematics(hand.fingers, theta) @ cs.g_tc
    go = g4 @ cs.g_oc
    out = np.zeros(hand.m)
    for i, rows in enumerate(hand.rows):
        dp = go[i, :3, :3].T @ (gf[i, :3, 3] - go[i, :3, 3])
        r0 = hand.row_offsets[i]
        for j, r in enumerate(rows):
            if r < 3:
                out[r0 + j] = dp[r]
    return out


# ---------------------------------------------------------------------------------------------- result
@dataclass
class GraspSimulation:
    """A simulated grasp: trajectories, contact forces, residuals and events.

    Attributes
    ----------
    t : (T,)
    theta, dtheta : (T, N)
    g_po : (T, 4, 4) (planar (T, 3, 3))
    Vb_po : (T, d)
    contact_forces : (T, Σm)
        The forces the fingers apply to the object (contact-frame components).
    margins : (T, k)
        Friction-cone margins of the contact forces (:func:`handdyn.cone_margins`); negative: outside the cone.
    position_residual, velocity_residual : (T,)
        ‖φ‖ and ‖J_hθ̇ − GᵀV‖.
    events : list of (time, contact index, kind)
        kind "slip" (the force left its friction cone) or "open" (the normal force turned negative); contact
        index −1: "ill-conditioned" (cond J_h passed the warning level) and "failed".
    method : str
    status : str
        "ok", "stopped: ..." (``stop_on_slip``) or "failed: <reason>".
    nfev : int
    failure : str
        Why the run failed ('' if it did not); ``failure_time`` when (the first bad sample, or the last good one
        before the integrator failed), ``last_good_state`` the last good sample (t, theta, dtheta, g_po, Vb_po).
    cond : (T,)
        cond J_h at each sample.
    """

    t: FloatArray
    theta: FloatArray
    dtheta: FloatArray
    g_po: FloatArray
    Vb_po: FloatArray
    contact_forces: FloatArray
    margins: FloatArray
    position_residual: FloatArray
    velocity_residual: FloatArray
    events: list[tuple[float, int, str]] = field(default_factory=list)
    method: str = "full"
    status: str = ""
    nfev: int = 0
    failure: str = ""
    failure_time: float | None = None
    last_good_state: dict[str, Any] | None = None
    cond: FloatArray = field(default_factory=lambda: np.zeros(0))

    @property
    def failed(self) -> bool:
        return bool(self.failure)

    @property
    def max_position_residual(self) -> float:
        return float(self.position_residual.max())

    @property
    def max_velocity_residual(self) -> float:
        return float(self.velocity_residual.max())

    @property
    def min_margin(self) -> float:
        return float(self.margins.min())


# ---------------------------------------------------------------------------------------------- simulator
def _torque_fn(hand: HandObjectSystem, torques: TorqueInput) -> Callable[..., FloatArray]:
    if callable(torques):
        def fn(t: float, th: FloatArray, dth: FloatArray, g: FloatArray, V: FloatArray) -> FloatArray:
            tau = np.asarray(torques(t, th, dth, g, V), dtype=float)
            if tau.shape != (hand.n,) or not np.all(np.isfinite(tau)):
                raise InputError(f"torques(t, ...): expected finite values of shape ({hand.n},), got {tau.shape}")
            return tau
        return fn
    tau0 = as_array(torques, "torques", (hand.n,), batch=False, finite=True)
    return lambda t, th, dth, g, V: tau0


def _full_rhs(hand: HandObjectSystem, coder: _Coder, tau_fn: Callable[..., FloatArray], alpha: float,
              beta: float, cs: GraspState) -> Callable[[float, FloatArray], FloatArray]:
    def rhs(t: float, y: FloatArray) -> FloatArray:
        th, dth, g, V = coder.unpack(y)
        assert dth is not None
        tau = np.ascontiguousarray(tau_fn(t, th, dth, g, V))
        ddth, dV, _ = _full_acc(hand, np.ascontiguousarray(th), np.ascontiguousarray(dth), np.ascontiguousarray(g),
                                np.ascontiguousarray(V), tau, alpha, beta, cs)
        return np.concatenate([dth, ddth, coder.pose_rate(y, g, V), dV])

    return rhs


def _reduced_rhs(hand: HandObjectSystem, coder: _Coder, tau_fn: Callable[..., FloatArray], beta: float,
                 cs: GraspState) -> Callable[[float, FloatArray], FloatArray]:
    def rhs(t: float, y: FloatArray) -> FloatArray:
        th, _, g, V = coder.unpack(y)
        gd, dth = _reduced_state(hand, th, g, V, beta, cs)
        tau = tau_fn(t, th, dth, g, V)
        dV = _accelerations(hand, gd, V, tau)[0]
        return np.concatenate([dth, coder.pose_rate(y, g, V), dV])

    return rhs


def _reduced_state(hand: HandObjectSystem, th: FloatArray, g: FloatArray, V: FloatArray, beta: float,
                   cs: GraspState) -> tuple[Any, FloatArray]:
    """The object-space terms at a state of the reduced system, and the finger velocities
    θ̇ = J_h⁻¹(GᵀV − βφ) that keep the fingertips on the contacts."""
    gd = grasp_dynamics(hand, th, g, V, check=False, contacts=cs)
    dth = gd.dtheta
    if beta:
        g4 = lift_se2(g) if hand.planar else g
        dth = dth - beta * _k.lu_solve_vec(gd.lu[0], gd.lu[1], _phi(hand, th, g4, cs), False)
    return gd, dth


def simulate_grasp(
    hand: HandObjectSystem,
    theta0: ArrayLike,
    g_po0: ArrayLike,
    Vb_po0: ArrayLike,
    t_final: float,
    torques: TorqueInput,
    *,
    method: str = "full",
    integrator: str = "DOP853",
    dt: float | None = None,
    rtol: float = 1e-9,
    atol: float = 1e-11,
    samples: int = 201,
    t_eval: ArrayLike | None = None,
    baumgarte: tuple[float, float] = (0.0, 0.0),
    stop_on_slip: bool = False,
    contacts: GraspState | None = None,
    cond_warning: float = COND_WARNING,
    cond_limit: float = COND_LIMIT,
) -> GraspSimulation:
    r"""Simulate the hand–object system from a consistent grasp state.

    Parameters
    ----------
    hand : HandObjectSystem
    theta0 : array-like, shape (N,)
    g_po0 : array-like, shape (4, 4) (planar (3, 3))
    Vb_po0 : array-like, shape (d,)
        The initial finger velocities follow from the constraint, θ̇ = J_h⁻¹GᵀV.
    t_final : float
    torques : array-like (N,) or callable ``torques(t, theta, dtheta, g_po, Vb_po) -> (N,)``
    method : {"full", "reduced"}
    integrator : str
        A ``scipy.integrate.solve_ivp`` method, or "rk4" (fixed step ``dt``).
    baumgarte : (alpha, beta)
        Constraint stabilisation gains (1/s); the reduced method uses beta only.
    stop_on_slip : bool
        Stop at the first time a contact force leaves its friction cone (the events are recorded either way, at
        the output samples).
    contacts : GraspState, optional
        The contact frames, fixed during the simulation (default: the model's nominal ones).
    cond_warning, cond_limit : float
        cond J_h at each output sample: past the warning level an ``"ill-conditioned"`` event (contact index −1),
        past the limit the run ends there as failed.

    Returns
    -------
    GraspSimulation
        A run never fails silently: a singular state (cond J_h past ``cond_limit``, dependent constraints), a
        non-finite one or an integrator that gives up ends it at the last good sample, with ``failed``, the
        reason (``failure``, also in ``status``), ``failure_time`` and ``last_good_state``, and a ``"failed"`` event.
    """
    if method not in ("full", "reduced"):
        raise InputError(f"method: expected 'full' or 'reduced', got {method!r}")
    check_instance(hand, HandObjectSystem, "hand")
    t_final = as_scalar(t_final, "t_final", finite=False)
    if not (np.isfinite(t_final) and t_final > 0):
        raise InputError(f"t_final: expected a positive time, got {t_final!r}")
    th0 = as_array(theta0, "theta0", (hand.n,), batch=False, finite=True)
    g0 = as_array(g_po0, "g_po0", hand.pose_shape, batch=False)
    check_pose(g0, "g_po0", hand.planar)
    V0 = as_array(Vb_po0, "Vb_po0", (hand.dim,), batch=False, finite=True)
    cs = _single(hand, contacts)
    resid = float(np.abs(_phi(hand, th0, lift_se2(g0) if hand.planar else g0, cs)).max())
    if resid > hand.atol:
        raise ConstraintViolationError(
            f"theta0, g_po0: not a consistent grasp (grasp residual {resid:.3g} > {hand.atol:g})"
        )
    dth0 = hand_state_from_object(hand, th0, g0, V0, contacts=cs)
    coder = _Coder(hand, method == "full")
    tau_fn = _torque_fn(hand, torques)
    alpha, beta = (float(x) for x in baumgarte)
    rhs = (_full_rhs(hand, coder, tau_fn, alpha, beta, cs) if method == "full"
           else _reduced_rhs(hand, coder, tau_fn, beta, cs))
    y0 = coder.pack(th0, dth0, g0, V0)
    times = np.linspace(0.0, float(t_final), samples) if t_eval is None else as_array(t_eval, "t_eval", (None,),
                                                                                       batch=False)
    events_fn: list[Any] = []
    if stop_on_slip:
        def slip(t: float, y: FloatArray) -> float:
            return float(_forces_at(hand, coder, tau_fn, method, t, y, alpha, beta, cs)[1].min())
        slip.terminal = True  # type: ignore[attr-defined]
        slip.direction = -1  # type: ignore[attr-defined]
        events_fn.append(slip)
    if integrator != "rk4" and dt is not None:
        raise InputError("dt: only used by the fixed-step 'rk4' integrator")
    if integrator == "rk4":
        if dt is None:
            raise InputError("dt: the fixed-step 'rk4' integrator needs a positive step, got None")
        dt = as_scalar(dt, "dt", positive=True)  # finite: text, NaN and inf refused by name
    run = _integrate_or_fail(rhs, y0, times, integrator, dt, rtol, atol, events_fn)
    T, Y = run[0], run[1]
    status = "stopped: a contact left its friction cone" if T.shape[0] < times.shape[0] else "ok"
    sim = _samples(hand, coder, tau_fn, method, T, Y, alpha, beta, cs, cond_warning, cond_limit)
    sim.status, sim.nfev = status, int(run[2])
    failure = run[3] or sim.failure  # the integrator's own failure comes first (its samples stop there)
    if failure:
        t_fail = float(run[4]) if run[3] else float(sim.failure_time or 0.0)
        sim.failure, sim.failure_time = failure, t_fail
        sim.status = f"failed: {failure}"
        if run[3]:
            sim.events.append((t_fail, -1, "failed"))
    return sim


def _samples(hand: HandObjectSystem, coder: _Coder, tau_fn: Callable[..., FloatArray], method: str, T: FloatArray,
             Y: FloatArray, alpha: float, beta: float, cs: GraspState, cond_warning: float, cond_limit: float
             ) -> GraspSimulation:
    """The :class:`GraspSimulation` of the output samples: forces, margins, residuals, cond J_h and the events; a
    sample past ``cond_limit`` (or at which the forces cannot be computed) ends it as failed."""
    thetas, dthetas, poses, twists, forces, margins, pres, vres, conds = [], [], [], [], [], [], [], [], []
    events: list[tuple[float, int, str]] = []
    prev_bad = np.zeros(hand.k, dtype=bool)
    warned, failure, t_fail, good = False, "", None, None
    for t, y in zip(T, Y):
        th, _, g, V = coder.unpack(y)
        g4 = lift_se2(g) if hand.planar else g
        c = _condition_at(hand, th, g4, cs)  # one compiled call: J_h and cond J_h
        if c is None:  # pragma: no cover - the integrator's samples are checked finite
            c = jacobian_condition(hand, _jh(hand, spatial_jacobian(hand.fingers, th), g4 @ cs.g_oc))
        J_h = c.J_h
        assert J_h is not None
        if not c.cond <= cond_limit:
            failure, t_fail = f"singular: {c.describe(hand, cond_limit)}", float(t)
            break
        try:
            f, mg, dth_v = _forces_at(hand, coder, tau_fn, method, float(t), y, alpha, beta, cs)
        except SingularConfigurationError as exc:
            failure, t_fail = f"singular: {exc}", float(t)
            break
        if c.cond > cond_warning and not warned:
            events.append((float(t), -1, "ill-conditioned"))
        warned = c.cond > 0.5 * cond_warning if warned else c.cond > cond_warning
        thetas.append(th)
        dthetas.append(dth_v)
        poses.append(g)
        twists.append(V)
        forces.append(f)
        margins.append(mg)
        conds.append(c.cond)
        pres.append(float(np.linalg.norm(_phi(hand, th, g4, cs))))
        vres.append(float(np.linalg.norm(J_h @ dth_v - cs.G.T @ V)))
        good = {"t": float(t), "theta": th.tolist(), "dtheta": dth_v.tolist(), "g_po": g.tolist(), "Vb_po": V.tolist()}
        bad = mg < 0
        for i in np.flatnonzero(bad & ~prev_bad):
            normal = f[hand.row_offsets[i] + hand.contacts[i].cone.normal_index]
            events.append((float(t), int(i), "open" if normal < 0 else "slip"))
        prev_bad = bad
    if failure:
        events.append((float(t_fail or 0.0), -1, "failed"))
    d, m, n = hand.dim, hand.m, hand.n
    shape = (-1,) + hand.pose_shape
    return GraspSimulation(np.asarray(T[:len(thetas)]), np.array(thetas).reshape(-1, n),
                           np.array(dthetas).reshape(-1, n), np.array(poses).reshape(shape),
                           np.array(twists).reshape(-1, d), np.array(forces).reshape(-1, m),
                           np.array(margins).reshape(-1, hand.k), np.array(pres), np.array(vres), events, method, "",
                           0, failure, t_fail, good, np.array(conds))


def _forces_at(hand: HandObjectSystem, coder: _Coder, tau_fn: Callable[..., FloatArray], method: str, t: float,
               y: FloatArray, alpha: float, beta: float, cs: GraspState
               ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Contact forces, cone margins and finger velocities at a state of the simulation."""
    from ..grasp import cone_margins

    th, dth, g, V = coder.unpack(y)
    if method == "full":
        assert dth is not None
        tau = np.ascontiguousarray(tau_fn(t, th, dth, g, V))
        f = _full_acc(hand, np.ascontiguousarray(th), np.ascontiguousarray(dth), np.ascontiguousarray(g),
                      np.ascontiguousarray(V), tau, 0.0, 0.0, cs)[2]
        dth_v = dth
    else:
        gd, dth_v = _reduced_state(hand, th, g, V, beta, cs)
        tau = tau_fn(t, th, dth_v, g, V)
        f = _accelerations(hand, gd, V, tau)[2]
    return f, np.asarray(cone_margins(hand.contacts, f, check=False), dtype=float), dth_v


def full_accelerations(
    hand: HandObjectSystem,
    theta: ArrayLike,
    dtheta: ArrayLike,
    g_po: ArrayLike,
    Vb_po: ArrayLike,
    tau: ArrayLike,
    *,
    baumgarte: tuple[float, float] = (0.0, 0.0),
    dependent: str = "raise",
    rcond: float = 1e-10,
    contacts: GraspState | None = None,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    r"""The full constrained system: finger and object accelerations and the contact forces as Lagrange
    multipliers, in one compiled call (the right-hand side of :func:`simulate_grasp` with ``method="full"``).

    With ν = (θ̇, V), :math:`\mathcal M = \mathrm{diag}(M_f, M_o)`, the constraint :math:`A\nu = 0`,
    :math:`A = [J_h\ \ -G^T]`, the equations :math:`\mathcal M\dot\nu + h + A^T\lambda = (\tau, 0)` give
    λ = f_c (the fingers feel −J_hᵀf_c, the object +G f_c). Works for any J_h of full row rank (redundant hands
    included); θ̇ need not equal J_h⁻¹GᵀV but should satisfy the constraint. ``baumgarte`` = (α, β) stabilises the
    constraint: :math:`A\dot\nu + \dot A\nu + 2\alpha A\nu + \beta^2\phi = 0` with φ the grasp residual.

    For rank-deficient constraints (a nonmanipulable grasp such as the SCARA one) pass ``dependent="lstsq"``: the
    system is then assembled in NumPy and solved by :func:`handdyn.solve_constrained` with minimum-norm multipliers
    (without stabilisation); the compiled path reports such a state as singular.

    Returns
    -------
    ddtheta : ndarray, shape (N,)
    dV : ndarray, shape (d,)
    f_c : ndarray, shape (Σm,)
    """
    check_instance(hand, HandObjectSystem, "hand")
    if dependent not in ("raise", "lstsq"):
        raise InputError(f"dependent: expected 'raise' or 'lstsq', got {dependent!r}")
    t = np.ascontiguousarray(as_array(theta, "theta", (hand.n,), batch=False))
    dt = np.ascontiguousarray(as_array(dtheta, "dtheta", (hand.n,), batch=False))
    g = np.ascontiguousarray(as_array(g_po, "g_po", hand.pose_shape, batch=False))
    check_pose(g, "g_po", hand.planar)
    V = np.ascontiguousarray(as_array(Vb_po, "Vb_po", (hand.dim,), batch=False))
    tq = np.ascontiguousarray(as_array(tau, "tau", (hand.n,), batch=False))
    if dependent == "lstsq":
        if tuple(baumgarte) != (0.0, 0.0):
            raise InputError("baumgarte: the minimum-norm (dependent='lstsq') solve has no stabilisation; use (0, 0)")
        return _full_acc_lstsq(hand, t, dt, g, V, tq, rcond, _single(hand, contacts))
    return _full_acc(hand, t, dt, g, V, tq, *baumgarte, _single(hand, contacts))


def _full_acc_lstsq(hand: HandObjectSystem, t: FloatArray, dt: FloatArray, g: FloatArray, V: FloatArray,
                    tq: FloatArray, rcond: float, cs: GraspState) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The full KKT system assembled from the public terms and solved with minimum-norm multipliers."""
    from ..constrained import solve_constrained

    g4 = _pose(hand, g)
    g_pc = g4 @ cs.g_oc
    Js = spatial_jacobian(hand.fingers, t)
    J_h = _jh(hand, Js, g_pc)
    V6 = lift_se2_twist(V) if hand.planar else V
    dJ_h = _jh_dot(hand, Js, spatial_jacobian_dot(hand.fingers, t, dt), g_pc, adjoint(g4) @ V6)
    M_f, C_f, N_f = dynamics_terms(hand.fingers, t, dt)
    M_o, C_o, N_o = hand.object_terms(g, V)
    n, d = hand.n, hand.dim
    M = np.zeros((n + d, n + d))
    M[:n, :n], M[n:, n:] = M_f, M_o
    A = np.hstack([J_h, -cs.G.T])
    rhs = np.concatenate([tq - C_f @ dt - N_f, -C_o @ V - N_o])
    sol = solve_constrained(M, A, rhs, dJ_h @ dt, dependent="lstsq", rcond=rcond, full_output=True)
    acc, lam = sol[0], sol[1]
    return acc[:n], acc[n:], lam


def _full_acc(hand: HandObjectSystem, t: FloatArray, dt: FloatArray, g: FloatArray, V: FloatArray, tq: FloatArray,
              alpha: float, beta: float, cs: GraspState) -> tuple[FloatArray, FloatArray, FloatArray]:
    g4 = np.ascontiguousarray(lift_se2(g)) if hand.planar else g
    ddth, dV, f = np.empty(hand.n), np.empty(hand.dim), np.empty(hand.m)
    status = _k.hand_kkt(tuple(hand.fingers.packed), _grasp_pack(hand, cs), t, dt, g4, g, V, tq, float(alpha),
                         float(beta), ddth, dV, f)
    if status == 1:
        bad = _nonfinite_names(theta=t, dtheta=dt, g_po=g, Vb_po=V, tau=tq)
        raise InputError(f"{bad or 'theta, dtheta, Vb_po, tau'}: expected finite values, got NaN or inf")
    if status == 2:
        raise SingularConfigurationError(_singular_message(
            hand, t, g, cs, "the grasp constraints are dependent at this state (singular KKT matrix)"))
    return ddth, dV, f


def step_grasp(
    hand: HandObjectSystem,
    theta: ArrayLike,
    dtheta: ArrayLike,
    g_po: ArrayLike,
    Vb_po: ArrayLike,
    tau: ArrayLike,
    dt: float,
    *,
    baumgarte: tuple[float, float] = (10.0, 10.0),
    contacts: GraspState | None = None,
    cond_warning: float | None = None,
    cond_limit: float | None = None,
    check: bool = True,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    r"""One semi-implicit Euler step of the full constrained system (MuJoCo's scheme): velocities from the
    accelerations, then positions from the new velocities, the object pose by :math:`g\,e^{\hat V h}`, with
    Baumgarte stabilisation.

    Every step checks its state: a non-finite input raises :class:`~handdyn.InputError` naming it; dependent
    constraints (a singular J_h) and a step that produces a non-finite state raise
    :class:`~handdyn.SingularConfigurationError` saying what went wrong (cond J_h and the finger near a singular
    posture, :func:`handdyn.hand.hand_jacobian_condition`, or a well-conditioned J_h and too large a step).

    Parameters
    ----------
    cond_warning, cond_limit : float, optional
        Check cond J_h at the state (one decomposition of J_h per step): past ``cond_warning`` an
        :class:`~handdyn.hand.IllConditionedWarning` is issued, past ``cond_limit`` the step raises
        :class:`~handdyn.SingularConfigurationError` naming the finger (e.g. :data:`handdyn.hand.COND_WARNING`,
        :data:`handdyn.hand.COND_LIMIT`). Default: not checked (the checks above still are).
    check : bool
        Validate the arguments (types, shapes, a rigid ``g_po``, a positive ``dt``, one grasp state). An inner loop
        that has validated its state once may pass ``check=False``, promising C-contiguous float64 arrays of the
        right shapes (e.g. the previous step's outputs), a rigid motion ``g_po`` and ``dt > 0``: the step is then
        one compiled call. The finiteness of the state, the singular-KKT test and the cond J_h checks stay on
        either way.

    Returns
    -------
    theta, dtheta, g_po, Vb_po, contact_forces
        The state after the step and the contact forces during it.
    """
    if check:
        check_instance(hand, HandObjectSystem, "hand")
        dt = as_scalar(dt, "dt", positive=True)
        n = (hand.n,)  # as_state: no copy for a C-contiguous float64 array of the shape, else as_array's checks
        t = as_state(theta, "theta", n)
        dth = as_state(dtheta, "dtheta", n)
        g = as_state(g_po, "g_po", hand.pose_shape)
        check_pose(g, "g_po", hand.planar)
        V = as_state(Vb_po, "Vb_po", (hand.dim,))
        tq = as_state(tau, "tau", n)
        cs = _single(hand, contacts)
    else:  # the caller's promise (docstring)
        t, dth, g, V, tq = theta, dtheta, g_po, Vb_po, tau  # type: ignore[assignment]
        cs = hand.nominal if contacts is None else contacts
    if cond_warning is not None or cond_limit is not None:
        _check_condition(hand, t, g, cs, cond_warning, cond_limit)
    alpha, beta = baumgarte
    if not hand.planar:
        return _step_spatial(hand, t, dth, g, V, tq, float(dt), float(alpha), float(beta), cs)
    ddth, dV, f = _full_acc(hand, t, dth, g, V, tq, alpha, beta, cs)
    dth1 = dth + dt * ddth
    V1 = V + dt * dV
    c, s_ = np.cos(V1[2] * dt), np.sin(V1[2] * dt)
    step = np.array([[c, -s_, 0.0], [s_, c, 0.0], [0.0, 0.0, 1.0]])
    # planar exponential of (v, ω) dt
    w = V1[2] * dt
    if abs(w) > 1e-12:
        Vm = np.array([[np.sin(w), -(1 - np.cos(w))], [1 - np.cos(w), np.sin(w)]]) / w
    else:
        Vm = np.eye(2)
    step[:2, 2] = Vm @ (V1[:2] * dt)
    g1 = g @ step
    th1 = t + dt * dth1
    ok = _k.all_finite(th1) and _k.all_finite(dth1) and _k.all_finite(g1) and _k.all_finite(V1)
    if not (ok and _k.all_finite(np.ascontiguousarray(f))):  # compiled tests (new arrays); the names only if needed
        _raise_nonfinite_step(hand, t, g, cs, th1, dth1, g1, V1, f)
    return th1, dth1, g1, V1, f


def _step_spatial(hand: HandObjectSystem, t: FloatArray, dth: FloatArray, g: FloatArray, V: FloatArray,
                  tq: FloatArray, dt: float, alpha: float, beta: float, cs: GraspState
                  ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """:func:`step_grasp` of a spatial hand: one compiled call (:func:`handdyn._compiled.grasp_step`)."""
    n = hand.n
    th1, dth1, g1, V1, f = np.empty(n), np.empty(n), np.empty((4, 4)), np.empty(6), np.empty(hand.m)
    status = _k.grasp_step(tuple(hand.fingers.packed), _grasp_pack(hand, cs), t, dth, g, V, tq, dt, alpha, beta,
                           th1, dth1, g1, V1, f)
    if status == 1:
        bad = _nonfinite_names(theta=t, dtheta=dth, g_po=g, Vb_po=V, tau=tq)
        raise InputError(f"{bad or 'theta, dtheta, Vb_po, tau'}: expected finite values, got NaN or inf")
    if status == 2:
        raise SingularConfigurationError(_singular_message(
            hand, t, g, cs, "the grasp constraints are dependent at this state (singular KKT matrix)"))
    if status:
        _raise_nonfinite_step(hand, t, g, cs, th1, dth1, g1, V1, f)
    return th1, dth1, g1, V1, f


def _raise_nonfinite_step(hand: HandObjectSystem, t: FloatArray, g: FloatArray, cs: GraspState, th1: FloatArray,
                          dth1: FloatArray, g1: FloatArray, V1: FloatArray, f: FloatArray) -> None:
    bad = _nonfinite_names(theta=th1, dtheta=dth1, g_po=g1, Vb_po=V1, contact_forces=f)
    raise SingularConfigurationError(_singular_message(hand, t, g, cs, f"step_grasp: the step produced a "
                                                       f"non-finite state ({bad})"))


def _check_condition(hand: HandObjectSystem, theta: FloatArray, g: FloatArray, cs: GraspState,
                     warning: float | None, limit: float | None) -> None:
    """cond J_h against the warning level (a warning) and the limit (raises)."""
    c = hand_jacobian_condition(hand, theta, g, contacts=cs)
    if limit is not None and not c.cond <= limit:
        raise SingularConfigurationError(f"step_grasp: {c.describe(hand, limit)}")
    if warning is not None and c.cond > warning:
        warnings.warn(f"step_grasp: {c.describe(hand, warning)}", IllConditionedWarning, stacklevel=3)

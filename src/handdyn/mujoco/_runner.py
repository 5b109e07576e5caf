r"""Closed-loop grasp control on MuJoCo: a plant with real contacts and friction (MLS §6.5.1, issue 7).

:func:`run_grasp` closes the loop between a :class:`~handdyn.GraspController` and a
:class:`~handdyn.MujocoPlant` at the plant's time step (1 ms). Every tick it

1. reads **only** what a real hand would measure: the joint angles and velocities (θ, θ̇), the object pose and body
   twist (g_po, V^b_po) and, for method 2, the contact forces MuJoCo reports (converted to the MLS contact frames:
   the force the finger applies to the object, z = inward normal, see :meth:`MujocoPlant.finger_contacts`);
2. re-estimates the contact frames from the measured geometry (:class:`BoxFingertips`: a fingertip sphere rolling
   on a face of a box touches it at the point of the face nearest the sphere's centre, with the face's inward
   normal; :class:`SphereFingertips`: on a ball, on the line of centres, with the radial normal, which turns in the
   object frame as the tip rolls; the finger-side frame :math:`g_{t_ic_i} = g_{pt_i}(\theta)^{-1}g_{po}g_{oc_i}`
   has the same orientation) and hands them to :meth:`GraspController.update_contacts`, which keeps the cone
   program's set-up;
3. computes the torques, applies them (as joint torques, plus an optional unmodelled bias) and steps MuJoCo.

It logs the tracking errors, MuJoCo's contact forces in the controller's contact frames with their friction-cone
margins (soft fingers: with MuJoCo's condim-4 torsional friction as the fourth component), the forces the
controller predicts, the slip at each contact (the tangential displacement of the finger's material point against
the object's at the contact, :class:`~handdyn.SlipMeter`), the torques, cond J_h and the events (infeasible cone
program, lost contact, ill-conditioned or singular J_h), in a :class:`GraspRun`.

A run never fails silently: every tick checks that the measured state is finite, that cond J_h (of the
controller's current contacts) is below ``cond_limit`` (an ``"ill-conditioned"`` event is logged when it first
passes ``cond_warning``), that every finger still touches the object, that MuJoCo's step is stable and that the
controller did not raise; the first check that fails ends the run as *failed* (``GraspRun.failure``: the
reason, the time and the last good state).

The ready-made scenes (a plant, the matching handdyn model and the contact geometry) are in :mod:`handdyn.systems`:
:func:`handdyn.systems.planar_box_scene`, :func:`~handdyn.systems.planar_ball_scene`,
:func:`~handdyn.systems.trifinger_box_scene` and :func:`~handdyn.systems.trifinger_ball_scene`.

The cone margins are those of :mod:`handdyn.mujoco._run` (torsion included for soft fingers).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array, as_scalar, check_finite, check_instance, check_pose
from ..control import GraspController
from ..errors import HanddynError, InputError, SingularConfigurationError
from ..hand import COND_LIMIT, COND_WARNING, HandObjectSystem, hand_jacobian_condition
from ..lie import exp_so3
from ._estimators import Fingertips, _lift, _lift_frames
from ._plant import MujocoPlant
from ._run import GraspRun, RunEvent, _margins
from ._slip import SlipMeter

__all__ = ["GraspRun", "RunEvent", "object_trajectory", "run_grasp"]

_COND_EVERY = 1  # ticks between checks of cond J_h (every tick: one compiled call of a few microseconds)

Trajectory = Callable[[FloatArray], tuple[FloatArray, FloatArray, FloatArray]]


# ------------------------------------------------------------------------------------------ trajectories
def object_trajectory(g0: ArrayLike, T: float, displacement: ArrayLike, angle: float = 0.0,
                      axis: ArrayLike = (0.0, 0.0, 1.0), *, screw: bool = False) -> Trajectory:
    r"""A rest-to-rest object motion: translate by ``displacement`` (palm frame) while turning by ``angle`` about
    ``axis`` (palm frame, through the object's origin), along a minimum-jerk time scaling of duration T; held
    before 0 and after T.

    The goal is :math:`g_1 = (\exp(\text{angle}\,\hat a)R_0,\ p_0 + \Delta p)`; the path is
    :func:`handdyn.se3_decoupled_trajectory` (straight line, geodesic rotation), or :func:`handdyn.se3_trajectory`
    (one screw) with ``screw=True``. A planar g0 (3, 3) takes a displacement (2,) and turns about z; the returned
    function then gives planar (3, 3), (3,), (3,) values.

    Returns
    -------
    callable
        ``t`` (array (M,)) ↦ (g_d (M, 4, 4), V^b_d (M, 6), V̇^b_d (M, 6)) (planar (M, 3, 3), (M, 3), (M, 3)).
    """
    from ..lie import se3_decoupled_trajectory, se3_trajectory

    T = as_scalar(T, "T", positive=True)
    g = as_array(g0, "g0")
    planar = g.shape == (3, 3)
    check_pose(as_array(g, "g0", (3, 3) if planar else (4, 4), batch=False), "g0", planar)
    if planar:
        g4 = np.eye(4)
        g4[:2, :2], g4[:2, 3] = g[:2, :2], g[:2, 2]
        dp = np.zeros(3)
        dp[:2] = as_array(displacement, "displacement", (2,), batch=False)
        a = np.array([0.0, 0.0, 1.0])
    else:
        g4 = as_array(g, "g0", (4, 4), batch=False)
        dp = as_array(displacement, "displacement", (3,), batch=False)
        a = as_array(axis, "axis", (3,), batch=False)
        if not np.isclose(np.linalg.norm(a), 1.0, atol=1e-9):
            raise InputError(f"axis: expected a unit vector, got {a}")
    check_finite(dp, "displacement")
    g1 = g4.copy()
    g1[:3, :3] = exp_so3(as_scalar(angle, "angle") * a) @ g4[:3, :3]
    g1[:3, 3] = g4[:3, 3] + dp
    fn = se3_trajectory if screw else se3_decoupled_trajectory

    def trajectory(t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        gd, V, dV = fn(np.asarray(t, dtype=float), T, g4, g1)
        if not planar:
            return gd, V, dV
        out = np.zeros(gd.shape[:-2] + (3, 3))
        out[..., :2, :2], out[..., :2, 2], out[..., 2, 2] = gd[..., :2, :2], gd[..., :2, 3], 1.0
        rows = [0, 1, 5]
        return out, V[..., rows], dV[..., rows]

    return trajectory


# ------------------------------------------------------------------------------------------ the run
class _Measurement(NamedTuple):
    """What the controller gets at one tick, and the contact frames estimated from it."""

    theta: FloatArray
    dtheta: FloatArray
    g_po: FloatArray
    V: FloatArray
    qvel: FloatArray  # all of MuJoCo's velocities before the step (for the slip meter)
    g_oc: FloatArray
    g_tc: FloatArray
    gap: FloatArray


class _Failure(Exception):
    """Ends a run at the current tick (not a handdyn error: never escapes :func:`run_grasp`)."""

    def __init__(self, kind: str, message: str, dropped: bool = False) -> None:
        super().__init__(message)
        self.kind, self.message, self.dropped = kind, message, dropped


def _new_log(n_total: int, hand: HandObjectSystem) -> dict[str, np.ndarray]:
    """The per-tick arrays of a run (one row per tick)."""
    k, m, N = hand.k, hand.m, hand.n
    return dict(
        g_po=np.zeros((n_total,) + hand.pose_shape), pos=np.zeros(n_total), rot=np.zeros(n_total),
        f_mj=np.zeros((n_total, m)), f_mj3=np.zeros((n_total, k, 3)), f_pred=np.zeros((n_total, m)),
        m_mj=np.full((n_total, k), np.nan), m_pred=np.full((n_total, k), np.nan),
        active=np.zeros((n_total, k), dtype=bool), gap=np.zeros((n_total, k)), slip=np.zeros((n_total, k)),
        slip_d=np.zeros((n_total, k, 3)), tau=np.zeros((n_total, N)), f_int=np.zeros((n_total, m)),
        f_int_cmd=np.zeros((n_total, m)), points=np.zeros((n_total, k, 3)), theta=np.zeros((n_total, N)),
        dtheta=np.zeros((n_total, N)), V=np.zeros((n_total, hand.dim)), cond=np.full(n_total, np.nan),
    )


def _tracking_errors(g_po: FloatArray, g_d: FloatArray, planar: bool) -> tuple[float, float]:
    """‖p − p_d‖ and the angle of R_dᵀR of a measured and a desired pose."""
    if planar:
        pos = float(np.linalg.norm(g_po[:2, 2] - g_d[:2, 2]))
        ang = abs(float(np.arctan2(g_po[1, 0], g_po[0, 0]) - np.arctan2(g_d[1, 0], g_d[0, 0])))
        return pos, min(ang, 2 * np.pi - ang)
    pos = float(np.linalg.norm(g_po[:3, 3] - g_d[:3, 3]))
    Re = g_d[:3, :3].T @ g_po[:3, :3]  # angle = atan2(sin, cos): accurate at every angle
    sin = 0.5 * float(np.linalg.norm([Re[2, 1] - Re[1, 2], Re[0, 2] - Re[2, 0], Re[1, 0] - Re[0, 1]]))
    return pos, float(np.arctan2(sin, 0.5 * (float(np.trace(Re)) - 1.0)))


def _check_run(plant: MujocoPlant, hand: HandObjectSystem, tips: Fingertips, duration: float, settle: float,
               cond_warning: float, cond_limit: float) -> None:
    """The plant and the contact geometry match the controller's hand; the durations and thresholds are valid."""
    if hand.k != tips.k or hand.planar != tips.planar:
        raise InputError(f"tips: expected {hand.k} {'planar ' if hand.planar else ''}fingertips for the "
                         f"controller's hand, got {tips.k} {'planar' if tips.planar else 'spatial'}")
    if plant.k != hand.k or plant.n != hand.n:
        raise InputError(f"plant: expected {hand.k} fingers with {hand.n} joints, got {plant.k} and {plant.n}")
    if hand.planar != plant.planar_object:
        raise InputError("plant: a planar hand needs a plant built with object_joint='planar' (and vice versa)")
    if not (np.isfinite(duration) and duration > 0):
        raise InputError(f"duration: expected a positive number of seconds, got {duration!r}")
    if not (np.isfinite(settle) and settle >= 0):
        raise InputError(f"settle: expected a number of seconds >= 0, got {settle!r}")
    if not (1.0 <= cond_warning <= cond_limit):
        raise InputError(f"cond_warning, cond_limit: expected 1 <= cond_warning <= cond_limit, got {cond_warning!r} "
                         f"and {cond_limit!r}")


def _state_dict(t: float, s: _Measurement) -> dict[str, Any]:
    """A measured state as lists (for events and JSON summaries)."""
    return {"t": float(t), "theta": s.theta.tolist(), "dtheta": s.dtheta.tolist(), "g_po": s.g_po.tolist(),
            "Vb_po": s.V.tolist()}


def _nonfinite(theta: FloatArray, dtheta: FloatArray, g_po: FloatArray, V: FloatArray) -> str:
    """The names of the non-finite parts of a measured state ('' when all are finite)."""
    bad = [name for name, x in (("theta", theta), ("dtheta", dtheta), ("g_po", g_po), ("Vb_po", V))
           if not np.all(np.isfinite(x))]
    return ", ".join(bad)


def _torsional_friction(plant: MujocoPlant, hand: HandObjectSystem) -> FloatArray:
    """Per contact, the γ of the cone margins: the model's for a soft finger; for a contact the controller models
    as a point contact on a fingertip MuJoCo gives torsional friction (condim 4), MuJoCo's γ, so that the margins
    of MuJoCo's forces include the torsion the plant applies; else 0."""
    model = plant.model
    out = np.zeros(hand.k)
    for i, c in enumerate(hand.contacts):
        if c.model == "soft":
            out[i] = c.gamma
        elif not hand.planar and int(model.geom_condim[plant.tip_geoms[i]]) >= 4:
            tip = float(model.geom_friction[plant.tip_geoms[i], 1])  # MuJoCo takes the larger of the two geoms'
            out[i] = max(tip, float(model.geom_friction[plant.object_geom, 1])) if plant.object_geom >= 0 else tip
    return out


class _Loop:
    """The state of one closed-loop run of :func:`run_grasp` between ticks, and its log."""

    def __init__(self, plant: MujocoPlant, controller: GraspController, tips: Fingertips, t: FloatArray,
                 feedback: bool, update_contacts: bool, cond_warning: float, cond_limit: float) -> None:
        hand = controller.hand
        self.plant, self.controller, self.tips, self.t = plant, controller, tips, t
        self.feedback, self.update_contacts = feedback, update_contacts
        self.cond_warning, self.cond_limit, self.warned = cond_warning, cond_limit, False
        self.dt = plant.timestep
        self.k, self.m, self.planar = hand.k, hand.m, hand.planar
        self.fingers = hand.fingers
        self.mu = np.array([c.mu for c in hand.contacts])
        self.gamma = _torsional_friction(plant, hand)
        self.rows = hand.rows
        self.offs = hand.row_offsets
        self.log = _new_log(len(t), hand)
        self.events: list[RunEvent] = []
        self.n_events = len(controller.events)
        self.meter = SlipMeter(plant)
        self.f_prev: FloatArray | None = None
        self.lost = np.zeros(self.k, dtype=bool)
        self.lost_since = np.full(self.k, np.inf)
        self.PN = np.eye(self.m) - np.linalg.pinv(hand.G) @ hand.G
        self.good: dict[str, Any] | None = None  # the last measured state that was finite
        self.failure: RunEvent | None = None
        self.failed_dropped = False

    def measure(self, t: float) -> _Measurement:
        """The measured state (before MuJoCo's step) and the contact frames estimated from it; a non-finite state
        ends the run."""
        plant, data = self.plant, self.plant.data
        theta = data.qpos[plant.finger_qpos].copy()
        dtheta = data.qvel[plant.finger_dof].copy()
        g_po, V = plant.object_state()
        bad = _nonfinite(theta, dtheta, g_po, V)
        if bad:
            raise _Failure("non-finite", f"the measured state is not finite ({bad} has NaN or inf)", dropped=True)
        qvel = data.qvel.copy()
        g_oc, g_tc, gap = self.tips.frames(self.fingers, theta, g_po)
        s = _Measurement(theta, dtheta, g_po, V, qvel, g_oc, g_tc, gap)
        self.good = _state_dict(t, s)
        return s

    def check_conditioning(self, j: int, t: float, s: _Measurement) -> None:
        """cond J_h of the controller's current contacts (every ``_COND_EVERY`` ticks): an event past the warning
        level, failure past the limit."""
        if j % _COND_EVERY and j + 1 < len(self.t):
            return
        ctrl = self.controller
        c = hand_jacobian_condition(ctrl.hand, s.theta, s.g_po, contacts=ctrl.grasp)
        self.log["cond"][j] = c.cond
        if not c.cond <= self.cond_limit:
            raise _Failure("singular", c.describe(ctrl.hand, self.cond_limit))
        if c.cond > self.cond_warning and not self.warned:
            self.events.append(RunEvent(t, "ill-conditioned", c.describe(ctrl.hand) +
                                        f" (warning level {self.cond_warning:.3g}, limit {self.cond_limit:.3g})"))
        self.warned = c.cond > 0.5 * self.cond_warning if self.warned else c.cond > self.cond_warning

    def command(self, j: int, t: float, s: _Measurement, g_d: FloatArray, V_d: FloatArray,
                dV_d: FloatArray) -> FloatArray:
        """The controller's torques (after updating its contacts and checking cond J_h); a handdyn error raised by
        the controller ends the run with its reason."""
        ctrl = self.controller
        try:
            if self.update_contacts:
                ctrl.update_contacts(np.asarray(s.g_oc), s.g_tc, check=False)  # a new grasp state, no model
                G = ctrl.grasp.G
                self.PN = np.eye(self.m) - np.linalg.pinv(G) @ G
            self.check_conditioning(j, t, s)
            tau = ctrl.torques(s.theta, s.dtheta, s.g_po, s.V, g_d, V_d, dV_d,
                               f_measured=self.f_prev if self.feedback else None,
                               dt=self.dt if self.feedback else None, check=False)
        except (HanddynError, np.linalg.LinAlgError) as exc:
            kind = "singular" if isinstance(exc, SingularConfigurationError) else "controller error"
            raise _Failure(kind, f"{type(exc).__name__}: {exc}") from exc
        for ev in ctrl.events[self.n_events:]:
            self.events.append(RunEvent(t, ev.kind, ev.message))
        self.n_events = len(ctrl.events)
        if not np.all(np.isfinite(tau)):
            raise _Failure("controller error", "the controller returned non-finite torques")
        return np.asarray(tau, dtype=float)

    def fail(self, t: float, exc: _Failure) -> None:
        """Record the failure: its own event and the ``"failed"`` event with the last good state."""
        self.events.append(RunEvent(t, exc.kind, exc.message))
        self.failure = RunEvent(t, "failed", f"{exc.kind}: {exc.message}", self.good)
        self.events.append(self.failure)
        self.failed_dropped = exc.dropped

    def _contact_wrenches(self, fc: Any) -> FloatArray:
        """MuJoCo's contact wrenches (k, 6) in the logged frames: force, and the torsion about the normal."""
        w = np.zeros((self.k, 6))
        w[:, :3] = fc.force_c
        if not self.planar:
            w[:, 5] = fc.torsion
        return w

    def _stacked_wrenches(self, f: FloatArray) -> FloatArray:
        """(k, 6) wrenches of a stacked (Σm,) force vector of the controller's contacts."""
        w = np.zeros((self.k, 6))
        for i, rows in enumerate(self.rows):
            w[i, list(rows)] = f[self.offs[i]:self.offs[i + 1]]
        return w

    def record(self, j: int, s: _Measurement, tau: FloatArray, g_d: FloatArray, lost_time: float | None) -> float:
        """Log tick j after MuJoCo's step (whose forces belong to the state and torques of the tick); returns the
        position error. A contact lost for ``lost_time`` ends the run (after logging the tick)."""
        planar, log, t = self.planar, self.log, self.t
        R_pc = _lift(s.g_po, planar)[:3, :3] @ (_lift_frames(s.g_oc) if planar else s.g_oc)[:, :3, :3]  # true frames
        fc = self.plant.finger_contacts(frames=R_pc)
        w_mj = self._contact_wrenches(fc)
        f_mls = np.concatenate([w_mj[i, list(rows)] for i, rows in enumerate(self.rows)])
        if t[j] >= 0 and j > 0 and t[j - 1] < 0:
            self.meter = SlipMeter(self.plant)
        if t[j] >= 0:
            self.meter.update(self.dt, s.qvel)
        fpred = self.controller.contact_forces
        pos, ang = _tracking_errors(s.g_po, g_d, planar)
        log["g_po"][j] = s.g_po
        log["pos"][j], log["rot"][j] = pos, ang
        log["f_mj"][j], log["f_mj3"][j], log["f_pred"][j] = f_mls, fc.force_c, fpred
        log["m_mj"][j] = np.where(fc.active, _margins(w_mj, self.mu, self.gamma, planar), np.nan)
        log["m_pred"][j] = _margins(self._stacked_wrenches(fpred), self.mu, self.gamma, planar)
        log["active"][j], log["gap"][j] = fc.active, s.gap
        log["slip"][j], log["slip_d"][j] = self.meter.distance, self.meter.displacement
        log["tau"][j] = tau
        log["theta"][j], log["dtheta"][j], log["V"][j] = s.theta, s.dtheta, s.V
        log["f_int"][j] = self.PN @ f_mls
        log["f_int_cmd"][j] = self.controller.commanded_internal_force
        if planar:
            log["points"][j, :, :2] = s.g_oc[:, :2, 2]
        else:
            log["points"][j] = s.g_oc[:, :3, 3]
        newly = np.flatnonzero(~fc.active & ~self.lost)
        for i in map(int, newly):
            self.events.append(RunEvent(float(t[j]), "lost contact", f"finger {int(i)} lost contact with the object"))
            self.lost_since[i] = float(t[j])
        self.lost = ~fc.active
        self.f_prev = f_mls
        if lost_time is None:
            return pos
        gone = np.flatnonzero(self.lost & (float(t[j]) - self.lost_since >= lost_time - 1e-12))
        if gone.size:
            names = ", ".join(str(int(i)) for i in gone)
            self.failure = RunEvent(float(t[j]), "failed", f"lost contact: finger {names} has not touched the object "
                                    f"for {lost_time * 1e3:.3g} ms", self.good)
            self.events.append(self.failure)
            self.failed_dropped = True
        return pos

    def result(self, name: str, g_d: FloatArray, last: int, dropped: bool, drop_time: float | None,
               seconds: float) -> GraspRun:
        """The :class:`GraspRun` of the first ``last`` ticks."""
        log, sl = self.log, slice(0, last)
        if self.failure is not None and self.failed_dropped and not dropped:
            dropped, drop_time = True, self.failure.time  # the object is no longer held: never a NaN "held"
            self.events.append(RunEvent(drop_time, "dropped", f"the object is no longer held ({self.failure.message})"))
        return GraspRun(
            scene=name, t=self.t[sl], g_po=log["g_po"][sl], g_d=np.asarray(g_d)[sl],
            position_error=log["pos"][sl], orientation_error=log["rot"][sl], f_mujoco=log["f_mj"][sl],
            f_mujoco_3d=log["f_mj3"][sl], f_predicted=log["f_pred"][sl], margin_mujoco=log["m_mj"][sl],
            margin_predicted=log["m_pred"][sl], active=log["active"][sl], gap=log["gap"][sl], slip=log["slip"][sl],
            slip_displacement=log["slip_d"][sl], tau=log["tau"][sl], events=self.events, dropped=dropped,
            drop_time=drop_time, mu=self.mu, row_offsets=tuple(self.offs), internal_force=log["f_int"][sl],
            internal_command=log["f_int_cmd"][sl], contact_points=log["points"][sl], seconds=seconds,
            theta=log["theta"][sl], dtheta=log["dtheta"][sl], Vb_po=log["V"][sl], failure=self.failure,
            cond=log["cond"][sl],
        )


def _step(plant: MujocoPlant, t: float) -> None:
    """``mj_step``; an unstable plant (non-finite or bad accelerations) ends the run."""
    import mujoco

    mujoco.mj_step(plant.model, plant.data)
    data = plant.data
    if not np.all(np.isfinite(data.qacc)) or data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number:
        raise _Failure("unstable", "MuJoCo reports a bad acceleration (unstable plant)", dropped=True)


def run_grasp(
    plant: MujocoPlant,
    controller: GraspController,
    trajectory: Trajectory,
    duration: float,
    *,
    tips: Fingertips,
    settle: float = 0.3,
    update_contacts: bool = True,
    measured_forces: bool | None = None,
    torque_bias: ArrayLike | Callable[[float, FloatArray, FloatArray], FloatArray] | None = None,
    drop_distance: float = 5e-3,
    stop_when_dropped: bool = True,
    cond_warning: float = COND_WARNING,
    cond_limit: float = COND_LIMIT,
    lost_contact_time: float | None = 0.02,
    name: str = "",
) -> GraspRun:
    r"""Run the grasp controller in closed loop on MuJoCo (module docstring) from the plant's current state.

    Parameters
    ----------
    plant : MujocoPlant
        At the initial state (e.g. :meth:`GraspScene.reset`).
    controller : GraspController
        For the plant's hand; its contacts are replaced every tick (``update_contacts``).
    trajectory : callable
        ``t`` (M,) ↦ (g_d, V^b_d, V̇^b_d), vectorised (e.g. :func:`object_trajectory`); evaluated on the whole time
        grid before the run; before t = 0 it should hold the start pose (the minimum-jerk scalings do).
    duration : float
        Seconds after settling.
    tips : BoxFingertips or SphereFingertips
        The contact geometry for re-estimating the contact frames (and for the true contact frames in which
        MuJoCo's forces and their cone margins are logged, also when the controller's are frozen).
    settle : float
        Seconds before t = 0 during which the controller holds trajectory(0) (contacts settle into MuJoCo's soft
        contact); summaries count only t ≥ 0, and the slip meter starts at t = 0.
    update_contacts : bool
        Re-estimate the contact frames every tick (``False``: frozen at the initial ones).
    measured_forces : bool, optional
        Pass MuJoCo's contact forces of the previous tick to the controller (method 2); default: when the
        controller's method is ``"feedback"``.
    torque_bias : array-like (N,) or callable, optional
        A joint torque added to the plant's input, unknown to the controller (e.g. to show that method 2 rejects
        an unmodelled squeeze): constant, or ``torque_bias(t, theta, g_po)`` evaluated every tick at the measured
        state.
    drop_distance : float
        Position error (m) beyond which the object counts as dropped.
    stop_when_dropped : bool
        End the run at the tick it is dropped, as failed (the arrays are then shorter).
    cond_warning, cond_limit : float
        cond J_h (of the controller's contacts at the measured state, :func:`handdyn.hand.hand_jacobian_condition`,
        checked every tick)
        past which an ``"ill-conditioned"`` event is logged (once per crossing), and past which the run fails as
        singular, naming the finger (defaults :data:`handdyn.hand.COND_WARNING`, :data:`handdyn.hand.COND_LIMIT`).
    lost_contact_time : float or None
        A finger out of contact with the object for this long (s; default 20 ms: MuJoCo's soft contacts chatter
        for a tick or two while settling) ends the run as failed (and dropped); None: only the events.

    Returns
    -------
    GraspRun
        ``GraspRun.failure`` says why and when a run ended early (with the last good state).
    """
    import time as _time

    check_instance(plant, MujocoPlant, "plant")
    check_instance(controller, GraspController, "controller")
    check_instance(tips, Fingertips.__args__, "tips")  # type: ignore[attr-defined]
    if not callable(trajectory):
        raise InputError(f"trajectory: expected a callable t -> (g_d, Vb_d, dVb_d), got {type(trajectory).__name__}")
    duration = as_scalar(duration, "duration", finite=False)
    settle = as_scalar(settle, "settle", finite=False)
    hand = controller.hand
    _check_run(plant, hand, tips, duration, settle, float(cond_warning), float(cond_limit))
    if lost_contact_time is not None and not (np.isfinite(lost_contact_time) and lost_contact_time >= 0):
        raise InputError(f"lost_contact_time: expected None or a number of seconds >= 0, got {lost_contact_time!r}")
    bias_fn = torque_bias if callable(torque_bias) else None
    bias = np.zeros(hand.n)
    if torque_bias is not None and not callable(torque_bias):
        bias = as_array(torque_bias, "torque_bias", (hand.n,), batch=False)
        check_finite(bias, "torque_bias")
    feedback = controller.method == "feedback" if measured_forces is None else bool(measured_forces)
    dt = plant.timestep
    n_settle = round(settle / dt)
    n_total = n_settle + round(duration / dt)
    t: FloatArray = np.asarray((np.arange(n_total) - n_settle) * dt, dtype=np.float64)
    g_d, V_d, dV_d = trajectory(t)
    loop = _Loop(plant, controller, tips, t, feedback, update_contacts, float(cond_warning), float(cond_limit))
    dropped, drop_time = False, None
    start = _time.perf_counter()
    last = n_total
    for j in range(n_total):
        tj = float(t[j])
        try:
            try:
                s = loop.measure(tj)
            except HanddynError as exc:  # the contact geometry cannot be estimated at this state
                raise _Failure("singular", f"{type(exc).__name__}: {exc}") from exc
            tau = loop.command(j, tj, s, g_d[j], V_d[j], dV_d[j])
            if bias_fn is not None:
                bias = as_array(bias_fn(tj, s.theta, s.g_po), "torque_bias", (hand.n,), batch=False)
            plant.set_torques(tau + bias)
            _step(plant, tj)
        except _Failure as exc:
            loop.fail(tj, exc)
            last = j
            break
        pos = loop.record(j, s, tau, g_d[j], lost_contact_time)  # MuJoCo's forces of this step
        if pos > drop_distance and not dropped:
            dropped, drop_time = True, tj
            why = f"position error {pos * 1e3:.3g} mm > {drop_distance * 1e3:.3g} mm"
            loop.events.append(RunEvent(tj, "dropped", why))
            if stop_when_dropped:
                if loop.failure is None:
                    loop.failure = RunEvent(tj, "failed", f"dropped: {why}", loop.good)
                    loop.events.append(loop.failure)
                last = j + 1
                break
        if loop.failure is not None:
            last = j + 1
            break
    seconds = _time.perf_counter() - start
    return loop.result(name or hand.name, g_d, last, dropped, drop_time, seconds)

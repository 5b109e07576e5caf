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
margins, the forces the controller predicts, the slip at each contact (the tangential displacement of the finger's
material point against the object's at the contact, :class:`~handdyn.SlipMeter`), the torques and the events
(infeasible cone program, lost contact, singular J_h), in a :class:`GraspRun`.

The ready-made scenes (a plant, the matching handdyn model and the contact geometry) are in :mod:`handdyn.systems`:
:func:`handdyn.systems.planar_box_scene`, :func:`~handdyn.systems.planar_ball_scene`,
:func:`~handdyn.systems.trifinger_box_scene` and :func:`~handdyn.systems.trifinger_ball_scene`.

The cone margin of a contact force is :math:`1 - \|f_t\|/(\mu f_n)`: 1 on the cone's axis, 0 on its boundary,
negative outside (a controller margin m asks for ≥ m). For MuJoCo's forces of a planar scene the tangential part
includes the out-of-plane friction.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array, check_finite
from ..control import GraspController
from ..errors import HanddynError, InputError, SingularConfigurationError
from ..hand import HandObjectSystem
from ..lie import exp_so3
from ._estimators import Fingertips, _lift, _lift_frames
from ._plant import MujocoPlant
from ._slip import SlipMeter

__all__ = ["GraspRun", "RunEvent", "object_trajectory", "run_grasp"]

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

    g = np.asarray(g0, dtype=float)
    planar = g.shape == (3, 3)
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
    g1[:3, :3] = exp_so3(float(angle) * a) @ g4[:3, :3]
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
@dataclass(frozen=True)
class RunEvent:
    """Something that happened at one tick of a run: ``kind`` is ``"infeasible"`` (the controller's cone program),
    ``"lost contact"``, ``"singular"`` (J_h) or ``"dropped"``."""

    time: float
    kind: str
    message: str


@dataclass(eq=False)
class GraspRun:
    r"""The log of a closed-loop run (one row per tick, time t < 0 while settling) and its summary.

    Attributes
    ----------
    scene : str
        The controller's hand name (or the ``name`` given to :func:`run_grasp`).
    t : ndarray (T,)
        Time (s); the trajectory starts at 0.
    g_po, g_d : ndarray (T, 4, 4) (planar (T, 3, 3))
        Measured and desired object poses.
    position_error, orientation_error : ndarray (T,)
        ‖p − p_d‖ (m) and the angle of :math:`R_d^TR` (rad).
    f_mujoco : ndarray (T, Σm)
        MuJoCo's contact forces in the MLS contact frames ``tips`` estimates at the tick (force the finger applies
        to the object; planar: the in-plane (f_t, f_n) of each contact): the controller's frames when it
        re-estimates them; with frozen contacts (``update_contacts=False``) still the true frames, so that the
        margins are those of the true cones.
    f_mujoco_3d : ndarray (T, k, 3)
        All three components in the (lifted) contact frames (planar: (f_t, f_n, f_z)).
    f_predicted : ndarray (T, Σm)
        ``GraspController.contact_forces`` of the same tick (same state, same torques), in the controller's
        contact frames (with frozen contacts not those of ``f_mujoco``, nor then is ``max_force_error`` a
        comparison of the same components).
    margin_mujoco, margin_predicted : ndarray (T, k)
        Cone margins 1 − ‖f_t‖/(μ f_n) (NaN where a finger has no contact).
    active : ndarray of bool (T, k)
        MuJoCo reports a contact between the finger and the object.
    gap : ndarray (T, k)
        The estimated signed distance between each fingertip sphere and the object (negative: sunk in).
    slip : ndarray (T, k)
        Accumulated slip distance ∫‖v_t‖dt since the trajectory started (0 while settling), m.
    slip_displacement : ndarray (T, k, 3)
        ∫v_t dt since the start of the trajectory (palm frame).
    tau : ndarray (T, N)
        Torques the controller commanded (without the bias).
    internal_force : ndarray (T, Σm)
        The internal part :math:`P_Nf` of MuJoCo's contact forces (:math:`P_N = I - G^+G` of the tick's contacts).
    internal_command : ndarray (T, Σm)
        :attr:`GraspController.commanded_internal_force` (method 2: f_d; method 1: P_N f of the cone program).
    contact_points : ndarray (T, k, 3)
        The estimated contact points in object coordinates (planar: z = 0): they move as the fingertips roll.
    events : list of RunEvent
    dropped : bool
        The position error exceeded ``drop_distance`` (settling included); ``drop_time`` when (else None).
    mu : ndarray (k,)
        The friction coefficients of the margins.
    row_offsets : tuple of int
        Where each contact's components start in the (Σm,) force vectors.
    seconds : float
        Wall-clock time of the run.
    theta, dtheta : ndarray (T, N)
        The measured joint angles and velocities the controller got at each tick (before MuJoCo's step).
    Vb_po : ndarray (T, 6) (planar (T, 3))
        The measured object body twist of each tick (the pose is ``g_po``).
    """

    scene: str
    t: FloatArray
    g_po: FloatArray
    g_d: FloatArray
    position_error: FloatArray
    orientation_error: FloatArray
    f_mujoco: FloatArray
    f_mujoco_3d: FloatArray
    f_predicted: FloatArray
    margin_mujoco: FloatArray
    margin_predicted: FloatArray
    active: np.ndarray
    gap: FloatArray
    slip: FloatArray
    slip_displacement: FloatArray
    tau: FloatArray
    events: list[RunEvent]
    dropped: bool
    drop_time: float | None
    mu: FloatArray
    row_offsets: tuple[int, ...]
    internal_force: FloatArray
    internal_command: FloatArray
    contact_points: FloatArray
    seconds: float = 0.0
    theta: FloatArray = field(default_factory=lambda: np.zeros((0, 0)))
    dtheta: FloatArray = field(default_factory=lambda: np.zeros((0, 0)))
    Vb_po: FloatArray = field(default_factory=lambda: np.zeros((0, 0)))

    @property
    def after(self) -> np.ndarray:
        """Mask of the ticks after settling (t ≥ 0)."""
        return self.t >= 0

    @property
    def rms_position(self) -> float:
        """RMS position error after settling (m)."""
        e = self.position_error[self.after]
        return float(np.sqrt(np.mean(e**2))) if e.size else np.nan

    @property
    def rms_orientation(self) -> float:
        """RMS orientation error after settling (rad)."""
        e = self.orientation_error[self.after]
        return float(np.sqrt(np.mean(e**2))) if e.size else np.nan

    @property
    def max_slip(self) -> FloatArray:
        """Largest accumulated slip distance at each contact after settling (k,), m."""
        s = self.slip[self.after]
        return s.max(axis=0) if s.size else np.full(self.slip.shape[1], np.nan)

    @property
    def max_slip_displacement(self) -> FloatArray:
        """Largest ‖∫v_t dt‖ at each contact after settling (k,), m."""
        s = np.linalg.norm(self.slip_displacement[self.after], axis=-1)
        return s.max(axis=0) if s.size else np.full(self.slip.shape[1], np.nan)

    @property
    def min_margin(self) -> float:
        """Smallest cone margin of MuJoCo's contact forces after settling (−inf if a contact was lost)."""
        m = self.margin_mujoco[self.after]
        return float(np.nanmin(np.where(np.isnan(m), -np.inf, m))) if m.size else np.nan

    @property
    def min_predicted_margin(self) -> float:
        m = self.margin_predicted[self.after]
        return float(np.nanmin(m)) if m.size else np.nan

    @property
    def max_force_error(self) -> float:
        """max over ticks after settling and components of ``|f_predicted − f_mujoco|`` (N)."""
        d = np.abs(self.f_predicted - self.f_mujoco)[self.after]
        return float(d.max()) if d.size else np.nan

    def summary(self) -> dict[str, Any]:
        """The summary numbers (SI units; angles also in degrees)."""
        return dict(scene=self.scene, rms_position=self.rms_position, rms_orientation=self.rms_orientation,
                    rms_orientation_deg=np.degrees(self.rms_orientation), max_slip=self.max_slip.tolist(),
                    max_slip_displacement=self.max_slip_displacement.tolist(), min_margin=self.min_margin,
                    min_predicted_margin=self.min_predicted_margin, max_force_error=self.max_force_error,
                    dropped=self.dropped, drop_time=self.drop_time,
                    events={k: sum(e.kind == k for e in self.events) for k in {e.kind for e in self.events}},
                    seconds=self.seconds)


def _margins(f3: FloatArray, mu: FloatArray, planar: bool) -> FloatArray:
    """1 − ‖f_t‖/(μ f_n) of (k, 3) forces in (lifted) contact frames."""
    if planar:
        ft = np.hypot(f3[:, 0], f3[:, 2])
        fn = f3[:, 1]
    else:
        ft = np.hypot(f3[:, 0], f3[:, 1])
        fn = f3[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        m = np.where(fn > 0, 1.0 - ft / (mu * np.where(fn > 0, fn, 1.0)), -np.inf)
    return m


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
        dtheta=np.zeros((n_total, N)), V=np.zeros((n_total, hand.dim)),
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


def _check_run(plant: MujocoPlant, hand: HandObjectSystem, tips: Fingertips, duration: float, settle: float) -> None:
    """The plant and the contact geometry match the controller's hand; the durations are valid."""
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


class _Loop:
    """The state of one closed-loop run of :func:`run_grasp` between ticks, and its log."""

    def __init__(self, plant: MujocoPlant, controller: GraspController, tips: Fingertips, t: FloatArray,
                 feedback: bool, update_contacts: bool) -> None:
        hand = controller.hand
        self.plant, self.controller, self.tips, self.t = plant, controller, tips, t
        self.feedback, self.update_contacts = feedback, update_contacts
        self.dt = plant.timestep
        self.k, self.m, self.planar = hand.k, hand.m, hand.planar
        self.fingers = hand.fingers
        self.mu = np.array([c.mu for c in hand.contacts])
        self.offs = hand.row_offsets
        self.log = _new_log(len(t), hand)
        self.events: list[RunEvent] = []
        self.n_events = len(controller.events)
        self.meter = SlipMeter(plant)
        self.f_prev: FloatArray | None = None
        self.lost = np.zeros(self.k, dtype=bool)
        self.PN = np.eye(self.m) - np.linalg.pinv(hand.G) @ hand.G

    def measure(self) -> _Measurement:
        """The measured state (before MuJoCo's step) and the contact frames estimated from it."""
        plant, data = self.plant, self.plant.data
        theta = data.qpos[plant.finger_qpos].copy()
        dtheta = data.qvel[plant.finger_dof].copy()
        g_po, V = plant.object_state()
        qvel = data.qvel.copy()
        g_oc, g_tc, gap = self.tips.frames(self.fingers, theta, g_po)
        return _Measurement(theta, dtheta, g_po, V, qvel, g_oc, g_tc, gap)

    def command(self, t: float, s: _Measurement, g_d: FloatArray, V_d: FloatArray,
                dV_d: FloatArray) -> FloatArray | None:
        """The controller's torques (after updating its contacts); None, with an event, when it raises."""
        ctrl = self.controller
        try:
            if self.update_contacts:
                ctrl.update_contacts(np.asarray(s.g_oc), s.g_tc, check=False)  # a new grasp state, no model
                G = ctrl.grasp.G
                self.PN = np.eye(self.m) - np.linalg.pinv(G) @ G
            tau = ctrl.torques(s.theta, s.dtheta, s.g_po, s.V, g_d, V_d, dV_d,
                               f_measured=self.f_prev if self.feedback else None,
                               dt=self.dt if self.feedback else None, check=False)
        except HanddynError as exc:
            kind = "singular" if isinstance(exc, SingularConfigurationError) else "controller error"
            self.events.append(RunEvent(t, kind, f"{type(exc).__name__}: {exc}"))
            return None
        for ev in ctrl.events[self.n_events:]:
            self.events.append(RunEvent(t, ev.kind, ev.message))
        self.n_events = len(ctrl.events)
        return tau

    def record(self, j: int, s: _Measurement, tau: FloatArray, g_d: FloatArray) -> float:
        """Log tick j after MuJoCo's step (whose forces belong to the state and torques of the tick); returns the
        position error."""
        planar, k, log, t = self.planar, self.k, self.log, self.t
        R_pc = _lift(s.g_po, planar)[:3, :3] @ (_lift_frames(s.g_oc) if planar else s.g_oc)[:, :3, :3]  # true frames
        fc = self.plant.finger_contacts(frames=R_pc)
        f3 = fc.force_c
        f_mls = np.concatenate([f3[i, :2] if planar else f3[i] for i in range(k)])
        if t[j] >= 0 and j > 0 and t[j - 1] < 0:
            self.meter = SlipMeter(self.plant)
        if t[j] >= 0:
            self.meter.update(self.dt, s.qvel)
        fpred = self.controller.contact_forces
        f_pred3 = np.zeros((k, 3))
        for i in range(k):
            seg = fpred[self.offs[i]:self.offs[i + 1]]
            f_pred3[i, : seg.size] = seg
        pos, ang = _tracking_errors(s.g_po, g_d, planar)
        log["g_po"][j] = s.g_po
        log["pos"][j], log["rot"][j] = pos, ang
        log["f_mj"][j], log["f_mj3"][j], log["f_pred"][j] = f_mls, f3, fpred
        log["m_mj"][j] = np.where(fc.active, _margins(f3, self.mu, planar), np.nan)
        log["m_pred"][j] = _margins(f_pred3, self.mu, planar)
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
        for i in map(int, np.flatnonzero(~fc.active & ~self.lost)):
            self.events.append(RunEvent(float(t[j]), "lost contact", f"finger {int(i)} lost contact with the object"))
        self.lost = ~fc.active
        self.f_prev = f_mls
        return pos

    def result(self, name: str, g_d: FloatArray, last: int, dropped: bool, drop_time: float | None,
               seconds: float) -> GraspRun:
        """The :class:`GraspRun` of the first ``last`` ticks."""
        log, sl = self.log, slice(0, last)
        return GraspRun(
            scene=name, t=self.t[sl], g_po=log["g_po"][sl], g_d=np.asarray(g_d)[sl],
            position_error=log["pos"][sl], orientation_error=log["rot"][sl], f_mujoco=log["f_mj"][sl],
            f_mujoco_3d=log["f_mj3"][sl], f_predicted=log["f_pred"][sl], margin_mujoco=log["m_mj"][sl],
            margin_predicted=log["m_pred"][sl], active=log["active"][sl], gap=log["gap"][sl], slip=log["slip"][sl],
            slip_displacement=log["slip_d"][sl], tau=log["tau"][sl], events=self.events, dropped=dropped,
            drop_time=drop_time, mu=self.mu, row_offsets=tuple(self.offs), internal_force=log["f_int"][sl],
            internal_command=log["f_int_cmd"][sl], contact_points=log["points"][sl], seconds=seconds,
            theta=log["theta"][sl], dtheta=log["dtheta"][sl], Vb_po=log["V"][sl],
        )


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
        End the run at the tick it is dropped (the arrays are then shorter).

    Returns
    -------
    GraspRun
    """
    import time as _time

    import mujoco

    hand = controller.hand
    _check_run(plant, hand, tips, duration, settle)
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
    loop = _Loop(plant, controller, tips, t, feedback, update_contacts)
    data = plant.data
    dropped, drop_time = False, None
    start = _time.perf_counter()
    last = n_total
    for j in range(n_total):
        s = loop.measure()
        tau = loop.command(float(t[j]), s, g_d[j], V_d[j], dV_d[j])
        if tau is None:  # the controller raised: the event says why
            last = j
            break
        if bias_fn is not None:
            bias = as_array(bias_fn(float(t[j]), s.theta, s.g_po), "torque_bias", (hand.n,), batch=False)
        plant.set_torques(tau + bias)
        mujoco.mj_step(plant.model, data)
        if not np.all(np.isfinite(data.qacc)) or data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number:
            loop.events.append(RunEvent(float(t[j]), "unstable", "MuJoCo reports a bad acceleration (unstable plant)"))
            last = j
            break
        pos = loop.record(j, s, tau, g_d[j])  # MuJoCo's forces of this step: at the state and torques above
        if pos > drop_distance and not dropped:
            dropped, drop_time = True, float(t[j])
            loop.events.append(RunEvent(float(t[j]), "dropped", f"position error {pos * 1e3:.3g} mm > "
                                                                f"{drop_distance * 1e3:.3g} mm"))
            if stop_when_dropped:
                last = j + 1
                break
    seconds = _time.perf_counter() - start
    return loop.result(name or hand.name, g_d, last, dropped, drop_time, seconds)

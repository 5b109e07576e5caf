r"""The log of a closed-loop grasp run on MuJoCo (:func:`handdyn.run_grasp`): :class:`GraspRun`, its events
(:class:`RunEvent`) and summary, and the friction-cone margins of logged contact forces.

A run either *holds* the object to its end, or ends as *failed* (:attr:`GraspRun.failed`): a non-finite measured
state, a singular J_h (cond J_h above the runner's ``cond_limit``), a lost contact, an unstable plant or an error
raised by the controller end it at that tick, with a ``"failed"`` event that gives the reason, the time and the last
good state (the last measured state that was finite), all of which :meth:`GraspRun.summary` repeats. A run whose
state became non-finite, or that lost a contact, counts as dropped too: a NaN summary is never reported as held.

The cone margin of a contact force is :math:`1 - \max(\|f_t\|/(\mu f_n),\ |f_4|/(\gamma f_n))` (the second term
for soft fingers only, MLS (5.?) with torsion f_4 about the normal): 1 on the cone's axis, 0 on its boundary,
negative outside (a controller margin m asks for ≥ m). MuJoCo's elliptic condim-4 cone,
:math:`f_n^2 \ge (\|f_t\|/\mu)^2 + (f_4/\gamma)^2`, lies inside the MLS soft-finger cone, so a MuJoCo force inside
its own cone has a margin ≥ 0. For MuJoCo's forces of a planar scene the tangential part includes the
out-of-plane friction.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._validation import FloatArray

__all__ = ["GraspRun", "RunEvent"]


@dataclass(frozen=True)
class RunEvent:
    """Something that happened at one tick of a run: ``kind`` is ``"infeasible"`` (the controller's cone program),
    ``"lost contact"``, ``"ill-conditioned"`` (cond J_h passed the warning level), ``"singular"`` (J_h),
    ``"non-finite"`` (the measured state), ``"unstable"`` (MuJoCo), ``"controller error"``, ``"dropped"`` or
    ``"failed"`` (the run ended there: ``message`` gives the reason and ``state`` the last good state, a dict of
    ``t``, ``theta``, ``dtheta``, ``g_po``, ``Vb_po`` as lists)."""

    time: float
    kind: str
    message: str
    state: dict[str, Any] | None = None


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
        to the object; planar: the in-plane (f_t, f_n) of each contact; a soft finger adds the torsion f_4 about
        the normal, MuJoCo's condim-4 torsional friction): the controller's frames when it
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
        The position error exceeded ``drop_distance`` (settling included), or the run failed with the object no
        longer held (a lost contact, a non-finite state, an unstable plant); ``drop_time`` when (else None).
    failed : bool
        The run ended before its end (module docstring); ``failure`` is its ``"failed"`` event (reason, time and
        last good state), else None.
    cond : ndarray (T,)
        cond J_h at each tick (the controller's contacts); NaN where not computed.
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
    failure: RunEvent | None = None
    cond: FloatArray = field(default_factory=lambda: np.zeros(0))

    @property
    def failed(self) -> bool:
        """The run ended early, as failed (see ``failure``)."""
        return self.failure is not None

    @property
    def held(self) -> bool:
        """Neither dropped nor failed: the object was held to the end of the run."""
        return not self.dropped and not self.failed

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
        """The summary numbers (SI units; angles also in degrees), with ``held``, ``failed`` and, for a failed run,
        ``failure_reason``, ``failure_time`` and ``last_good_state``."""
        f = self.failure
        return dict(scene=self.scene, rms_position=self.rms_position, rms_orientation=self.rms_orientation,
                    rms_orientation_deg=np.degrees(self.rms_orientation), max_slip=self.max_slip.tolist(),
                    max_slip_displacement=self.max_slip_displacement.tolist(), min_margin=self.min_margin,
                    min_predicted_margin=self.min_predicted_margin, max_force_error=self.max_force_error,
                    dropped=self.dropped, drop_time=self.drop_time, held=self.held, failed=self.failed,
                    failure_reason=None if f is None else f.message, failure_time=None if f is None else f.time,
                    last_good_state=None if f is None else f.state,
                    max_cond=float(np.nanmax(self.cond)) if np.any(np.isfinite(self.cond)) else None,
                    events={k: sum(e.kind == k for e in self.events) for k in {e.kind for e in self.events}},
                    seconds=self.seconds)


def _margins(w: FloatArray, mu: FloatArray, gamma: FloatArray, planar: bool) -> FloatArray:
    r"""Cone margins (module docstring) of (k, 6) contact wrenches (f, τ) in (lifted) contact frames: the
    torsion τ_z (spatial) counts where γ > 0 (soft fingers; 0 for point contacts)."""
    if planar:
        ft, fn, tors = np.hypot(w[:, 0], w[:, 2]), w[:, 1], np.zeros(len(w))
    else:
        ft, fn, tors = np.hypot(w[:, 0], w[:, 1]), w[:, 2], w[:, 5]
    with np.errstate(divide="ignore", invalid="ignore"):
        pos = np.where(fn > 0, fn, 1.0)
        ratio = ft / (mu * pos)
        ratio = np.where(gamma > 0, np.maximum(ratio, np.abs(tors) / (np.where(gamma > 0, gamma, 1.0) * pos)), ratio)
        m = np.where(fn > 0, 1.0 - ratio, -np.inf)
    return m

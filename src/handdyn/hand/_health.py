r"""The health of a grasp state during a run: how close J_h is to singular, and which finger makes it so.

The hand Jacobian is block diagonal, one block :math:`J_{h,i} = B_{c_i}^T\mathrm{Ad}^{-1}_{g_{pc_i}}J^s_{pf_i}` per
finger (MLS (5.?), §6.2): its singular values are those of the blocks together, so

.. math:: \operatorname{cond} J_h = \frac{\max_i \sigma_{\max}(J_{h,i})}{\min_i \sigma_{\min}(J_{h,i})},

and the finger whose block has the smallest singular value is the one near a singular posture (a straight or
folded finger whose contact point cannot move in some direction the contact constrains). A full-row-rank redundant
block (more joints than contact rows) counts its row-space singular values. The simulators and the MuJoCo runner
check this every tick: :func:`handdyn.step_grasp` raises past ``cond_limit`` and warns
(:class:`IllConditionedWarning`) past ``cond_warning``; :func:`handdyn.simulate_grasp` and
:func:`handdyn.run_grasp` end the run as failed.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array, check_instance, check_pose
from ..constrained import integrate
from ..errors import HanddynError
from ._dynamics import grasp_dynamics
from ._state import GraspState
from ._system import HandObjectSystem, hand_jacobian

__all__ = ["COND_LIMIT", "COND_WARNING", "IllConditionedWarning", "JacobianCondition", "hand_jacobian_condition"]

#: Default condition number of J_h past which a run fails as singular: J_h⁻¹ then amplifies a 1e-10 rounding of
#: the contact velocities to 1e-4, and the computed-torque law's torques by as much.
COND_LIMIT = 1e6
#: Default condition number of J_h past which a run logs that the grasp is becoming ill-conditioned (the grasps
#: of the ready-made scenes stay below 1e3).
COND_WARNING = 1e4


#: A simulated state with a component beyond this (rad, m, rad/s, m/s) has diverged: the run fails there.
DIVERGED = 1e9


class IllConditionedWarning(UserWarning):
    """cond J_h passed the warning level (:data:`COND_WARNING`) in :func:`handdyn.step_grasp`."""


class JacobianCondition(NamedTuple):
    """cond J_h at a state, and the finger that limits it.

    Attributes
    ----------
    cond : float
        σ_max / σ_min of J_h (inf when a block loses rank, or at a non-finite state).
    finger : int
        The finger whose block of J_h has the smallest singular value.
    sigma_min : ndarray (k,)
        The smallest singular value of each finger's block.
    sigma_max : float
        The largest singular value of J_h.
    """

    cond: float
    finger: int
    sigma_min: FloatArray
    sigma_max: float

    def describe(self, hand: HandObjectSystem, limit: float | None = None) -> str:
        """A sentence naming the condition number, the finger and the cause."""
        i = self.finger
        name = hand.fingers.chains[i].name or hand.contacts[i].name or ""
        who = f"finger {i}" + (f" ({name})" if name else "")
        lim = "" if limit is None else f" > {limit:.3g}"
        return (f"cond J_h = {self.cond:.3g}{lim}: {who} is near a singular posture (its block of J_h has smallest "
                f"singular value {self.sigma_min[i]:.3g}, the hand's largest is {self.sigma_max:.3g}): its contact "
                "point cannot move along some constrained direction, as for a straight or fully folded finger")


def _blocks_condition(hand: HandObjectSystem, J_h: FloatArray) -> JacobianCondition:
    """:class:`JacobianCondition` of a J_h (Σm, N) of the hand, block by block."""
    k = hand.k
    smin = np.full(k, np.inf)
    smax = 0.0
    if not np.all(np.isfinite(J_h)):
        return JacobianCondition(np.inf, 0, np.zeros(k), np.nan)
    groups: dict[tuple[int, int], list[int]] = {}
    blocks = []
    for i, sl in enumerate(hand.fingers.slices()):
        blk = J_h[hand.row_offsets[i]:hand.row_offsets[i + 1], sl]
        blocks.append(blk)
        if blk.size:
            groups.setdefault(blk.shape, []).append(i)
    for shape, idx in groups.items():  # one batched SVD per block shape
        s = np.linalg.svd(np.stack([blocks[i] for i in idx]), compute_uv=False)
        smin[idx] = s[:, min(shape) - 1]
        smax = max(smax, float(s[:, 0].max()))
    i = int(np.argmin(smin))
    cond = smax / smin[i] if smin[i] > 0 else np.inf
    return JacobianCondition(float(cond), i, smin, smax)


def hand_jacobian_condition(hand: HandObjectSystem, theta: ArrayLike, g_po: ArrayLike | None = None, *,
                            contacts: GraspState | None = None) -> JacobianCondition:
    r"""cond J_h(θ, g_po) and the finger that limits it (module docstring).

    Parameters
    ----------
    hand : HandObjectSystem
    theta : array-like, shape (N,)
    g_po : array-like, shape (4, 4) (planar (3, 3)), optional
        As :func:`handdyn.hand.hand_jacobian`.
    contacts : GraspState, optional

    Examples
    --------
    >>> import handdyn as hd
    >>> hand, g_po = hd.systems.allegro_grasp()
    >>> c = hd.hand.hand_jacobian_condition(hand, hd.systems.ALLEGRO_GRASP_THETA, g_po)
    >>> round(c.cond), c.finger
    (454, 3)
    """
    check_instance(hand, HandObjectSystem, "hand")
    theta = as_array(theta, "theta", (hand.n,), batch=False, finite=True)
    if g_po is not None:  # the compiled path below does not check the pose
        check_pose(as_array(g_po, "g_po", (3, 3) if hand.planar else (4, 4), batch=False), "g_po", hand.planar)
    if g_po is not None and hand.m == hand.n:
        try:  # the compiled path (a fraction of hand_jacobian's cost); it refuses a singular J_h
            t = np.asarray(theta, dtype=float)
            gd = grasp_dynamics(hand, t, g_po, np.zeros(hand.dim), check=False, contacts=contacts)
            return _blocks_condition(hand, gd.J_h)
        except HanddynError:
            pass
    return _blocks_condition(hand, hand_jacobian(hand, theta, g_po, contacts=contacts))


def _nonfinite_names(**parts: FloatArray) -> str:
    """The names of the non-finite arrays among ``parts`` ('' when all are finite)."""
    return ", ".join(name for name, x in parts.items() if not np.all(np.isfinite(x)))


def _singular_message(hand: HandObjectSystem, theta: FloatArray, g_po: FloatArray, contacts: GraspState | None,
                      what: str) -> str:
    """Why a step failed: cond J_h at the state and the finger that limits it (or that J_h is well conditioned)."""
    try:
        c = hand_jacobian_condition(hand, theta, g_po, contacts=contacts)
    except HanddynError as exc:  # pragma: no cover - the state was checked finite
        return f"{what} ({exc})"
    if c.cond > COND_LIMIT:
        return f"{what}: {c.describe(hand, COND_LIMIT)}"
    return f"{what} (cond J_h = {c.cond:.3g}, not singular: the step dt is too large for the state, or the torques)"


class _NonFinite(HanddynError):
    """The integrator reached a non-finite state (raised by the vector field; never escapes simulate_grasp)."""


def _integrate_or_fail(rhs: Callable[[float, FloatArray], FloatArray], y0: FloatArray, times: FloatArray,
                       integrator: str, dt: float | None, rtol: float, atol: float, events_fn: list[Any]
                       ) -> tuple[FloatArray, FloatArray, int, str, float]:
    """Integrate; when the integration fails (a singular state, a non-finite or diverged one, the integrator gives
    up, a handdyn error raised by the torques), redo it sample by sample up to the failure: (T, Y, nfev, reason,
    time of the last good sample) (reason '' if none)."""

    def check(t: float, y: FloatArray) -> None:
        if not np.isfinite(y).all():
            raise _NonFinite(f"the state became non-finite at t = {t:.6g} s")
        big = float(np.abs(y).max())
        if big > DIVERGED:
            raise _NonFinite(f"the state diverged at t = {t:.6g} s (a component reached {big:.3g})")

    def guarded(t: float, y: FloatArray) -> FloatArray:
        check(t, y)
        return rhs(t, y)

    failing = HanddynError  # the torques' errors too (the controller's): the run ends as failed with the reason
    try:
        T, Y, nfev = integrate(guarded, y0, times, method=integrator, dt=dt, rtol=rtol, atol=atol, events=events_fn,
                               who="simulate_grasp")
        for ti, yi in zip(T, Y):
            check(float(ti), yi)
        return np.asarray(T), np.asarray(Y), int(nfev), "", np.nan
    except failing:
        pass
    Ts, Ys, total = [float(times[0])], [np.asarray(y0, dtype=float)], 0
    for i in range(len(times) - 1):
        try:
            T, Y, nfev = integrate(guarded, Ys[-1], times[i:i + 2], method=integrator, dt=dt, rtol=rtol, atol=atol,
                                   events=events_fn, who="simulate_grasp")
            check(float(T[-1]), Y[-1])
        except failing as exc:
            reason = f"{type(exc).__name__}: {exc}" if not isinstance(exc, _NonFinite) else f"non-finite state: {exc}"
            where = f"between t = {times[i]:.6g} and {times[i + 1]:.6g} s"
            return np.array(Ts), np.array(Ys), total, f"{where}, {reason}", float(times[i])
        total += int(nfev)
        Ts.append(float(T[-1]))
        Ys.append(np.asarray(Y[-1]))
        if len(T) < 2:  # pragma: no cover - a terminal event ended the segment at its start
            break
    return np.array(Ts), np.array(Ys), total, "", np.nan  # pragma: no cover - the whole run failed, its parts not

r"""The health of a grasp state during a run: how close J_h is to singular, and which finger makes it so.

The hand Jacobian is block diagonal, one block :math:`J_{h,i} = B_{c_i}^T\mathrm{Ad}^{-1}_{g_{pc_i}}J^s_{pf_i}` per
finger (MLS (5.?), §6.2): its singular values are those of the blocks together, so

.. math:: \operatorname{cond} J_h = \frac{\max_i \sigma_{\max}(J_{h,i})}{\min_i \sigma_{\min}(J_{h,i})},

and the finger whose block has the smallest singular value is the one near a singular posture (a straight or
folded finger whose contact point cannot move in some direction the contact constrains). A full-row-rank redundant
block (more joints than contact rows) counts its row-space singular values; a block with more contact rows than
joints has smallest singular value 0 (J_h cannot then have full row rank). One implementation serves every caller:
the singular values of the blocks come from the eigenvalues of the small blocks :math:`J_{h,i}J_{h,i}^T` in one
compiled call (:func:`jacobian_condition` for a J_h already computed, :func:`hand_jacobian_condition` from the state,
a few microseconds for the Allegro hand), which the grasp controller's tick, the simulators and the MuJoCo runner
use every tick: :func:`handdyn.step_grasp` raises past ``cond_limit`` and warns
(:class:`IllConditionedWarning`) past ``cond_warning``; :func:`handdyn.simulate_grasp` and
:func:`handdyn.run_grasp` end the run as failed.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from .. import _compiled as _k
from .._validation import FloatArray, as_array, as_state, check_instance, check_pose
from ..constrained import integrate
from ..errors import HanddynError
from ..lie import lift_se2
from ._dynamics import _grasp_pack
from ._state import GraspState
from ._system import HandObjectSystem, _single, hand_jacobian

__all__ = [
    "COND_LIMIT",
    "COND_WARNING",
    "IllConditionedWarning",
    "JacobianCondition",
    "hand_jacobian_condition",
    "jacobian_condition",
]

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
        The smallest singular value of each finger's block (0 for a block with more rows than joints: the contact
        over-constrains the finger, and J_h cannot have full row rank).
    sigma_max : float
        The largest singular value of J_h.
    J_h : ndarray (Σm, N), optional
        The hand Jacobian it was computed from (for :meth:`cause`).
    """

    cond: float
    finger: int
    sigma_min: FloatArray
    sigma_max: float
    J_h: FloatArray | None = None

    def describe(self, hand: HandObjectSystem, limit: float | None = None) -> str:
        """A sentence naming the condition number, the finger and the cause."""
        i = self.finger
        lim = "" if limit is None else f" > {limit:.3g}"
        return (f"cond J_h = {self.cond:.3g}{lim}: {self.who(hand)} is near a singular posture (its block of "
                f"J_h has smallest singular value {self.sigma_min[i]:.3g}, the hand's largest is "
                f"{self.sigma_max:.3g}): {self.cause(hand)}")

    def who(self, hand: HandObjectSystem) -> str:
        """The limiting finger in words, with its chain's (or contact's) name: ``finger 3 (thumb)``."""
        c = self.finger
        name = hand.fingers.chains[c].name or hand.contacts[c].name or ""
        return f"finger {c}" + (f" ({name})" if name else "")

    @classmethod
    def from_blocks(cls, sigma: FloatArray, J_h: FloatArray | None = None) -> JacobianCondition:
        """From the fingers' smallest and largest singular values ``sigma`` (2, k) (as the compiled kernels give
        them), and optionally the J_h they came from."""
        smin = np.array(sigma[0], dtype=float)
        if not smin.size:
            return cls(np.inf, 0, smin, 0.0, J_h)
        smax = float(np.max(sigma[1]))
        i = int(np.argmin(smin))
        cond = smax / smin[i] if smin[i] > 0 else np.inf
        return cls(float(cond), i, smin, smax, J_h)

    def cause(self, hand: HandObjectSystem) -> str:
        """Why the limiting finger's block of J_h is (nearly) singular: its fingertip cannot translate along some
        contact direction (a straight finger or another kinematic singularity), it cannot turn about the contact
        normal (soft finger), or its contact has more constrained directions than the finger has joints."""
        generic = ("its contact point cannot move along some constrained direction, as for a straight or fully "
                   "folded finger")
        if self.J_h is None or not np.all(np.isfinite(self.J_h)):
            return generic
        c = self.finger
        sl = hand.fingers.slices()[c]
        Jc = self.J_h[hand.row_offsets[c]:hand.row_offsets[c + 1], sl]
        if Jc.shape[0] > Jc.shape[1]:
            return (f"its contact has {Jc.shape[0]} constrained directions but the finger only {Jc.shape[1]} "
                    "joints, so some contact motions are produced by no joint (the contact over-constrains the "
                    "finger)")
        smin = float(self.sigma_min[c])
        Jt = Jc[np.array(hand.rows[c]) < 3]
        U, st, _ = np.linalg.svd(Jt)
        if Jt.shape[0] and (Jt.shape[0] > Jt.shape[1] or st[-1] <= 2.0 * smin + 1e-300):
            u = U[:, Jt.shape[0] - 1] if Jt.shape[0] <= Jt.shape[1] else U[:, -1]
            return ("its fingertip cannot move along the contact-frame direction "
                    f"({', '.join(f'{x:.3g}' for x in u)}): a stretched-out (straight) finger or another kinematic "
                    f"singularity of the finger (the translational rows of its Jacobian lose rank, smallest "
                    f"singular value {st[-1] if Jt.shape[0] <= Jt.shape[1] else 0.0:.3g})")
        return ("its fingertip moves freely but cannot turn about the contact normal: its joint axes and this "
                "contact normal leave the soft-finger torsion unreachable (the torsion row of its Jacobian is nearly "
                "a combination of the others; move the contact, or use point contacts)")


def _block_singular_values(hand: HandObjectSystem, J_h: FloatArray) -> FloatArray:
    """The smallest and largest singular value of every finger's block of J_h, shape (2, k) (compiled, from the
    eigenvalues of the blocks J_cJ_cᵀ; a block with more rows than joints has smallest singular value 0)."""
    sig = np.empty((2, hand.k))
    _k.jh_block_singular_values(np.ascontiguousarray(J_h, dtype=float), hand._row_offsets,
                                np.asarray(hand.fingers.offsets, dtype=np.int64), sig[0], sig[1])
    return sig


def jacobian_condition(hand: HandObjectSystem, J_h: ArrayLike) -> JacobianCondition:
    r"""cond J_h of a hand Jacobian already computed (e.g. :attr:`handdyn.hand.GraspDynamics.J_h`), from the
    fingers' blocks (module docstring): one compiled call, a few microseconds, cheap enough for every tick.

    Parameters
    ----------
    hand : HandObjectSystem
    J_h : array-like, shape (Σm, N)

    Examples
    --------
    >>> import handdyn as hd
    >>> hand, g_po = hd.systems.allegro_grasp()
    >>> J_h = hd.hand.hand_jacobian(hand, hd.systems.ALLEGRO_GRASP_THETA, g_po)
    >>> round(hd.hand.jacobian_condition(hand, J_h).cond)
    454
    """
    check_instance(hand, HandObjectSystem, "hand")
    J = as_array(J_h, "J_h", (hand.m, hand.n), batch=False, finite=True)
    return JacobianCondition.from_blocks(_block_singular_values(hand, J), J)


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
    if g_po is not None:  # one compiled call (J_h and its blocks' singular values), a few microseconds
        g = as_state(g_po, "g_po", hand.pose_shape)
        check_pose(g, "g_po", hand.planar)  # the compiled path does not check the pose
        c = _condition_at(hand, theta, lift_se2(g) if hand.planar else g, _single(hand, contacts))
        if c is not None:
            return c
    return jacobian_condition(hand, hand_jacobian(hand, theta, g_po, contacts=contacts))


def _condition_at(hand: HandObjectSystem, theta: FloatArray, g4: FloatArray, cs: GraspState
                  ) -> JacobianCondition | None:
    """cond J_h (with J_h) at a state given as float64 arrays (g4 the pose in SE(3)) in one compiled call; None
    at a non-finite state."""
    J, sig = np.empty((hand.m, hand.n)), np.empty((2, hand.k))
    if _k.hand_jacobian_blocks(tuple(hand.fingers.packed), _grasp_pack(hand, cs), np.ascontiguousarray(theta),
                               np.ascontiguousarray(g4), J, sig[0], sig[1]):
        return None
    return JacobianCondition.from_blocks(sig, J)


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

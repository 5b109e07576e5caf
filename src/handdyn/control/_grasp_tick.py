r"""The grasp controller's tick in two compiled calls (issue 15): the fast path of
:meth:`handdyn.GraspController.torques` for a spatial hand with a square J_h.

:func:`handdyn._compiled.grasp_tick_terms` computes, into one preallocated buffer, everything the square law of
:mod:`handdyn.control._grasp` needs before its internal-force program — the state's and the target's finiteness, the
rigid-motion check of g_d, the object-space dynamics, cond J_h from the fingers' blocks, the SE(3) errors, the
commanded acceleration, the object's wrench M_o a + C_o V + N_o, θ̈ = X a + Ẋ V and the fingers' inverse dynamics —
then the program runs (method 1 or 2, unchanged) and :func:`handdyn._compiled.grasp_tick_torques` forms τ and the
model's contact forces. Any status other than 0 (a non-finite or inconsistent state, a singular J_h, a target that
is not a rigid motion) hands the tick to the checked path, which raises or records exactly as before; a cond J_h past
``cond_warn`` (or a warning to reset) goes through the controller's monitor, so the events are the same too.

A redundant hand (J_h m × N, m < N) takes the same two-call shape with :func:`handdyn._compiled.redundant_tick_prepare`
(the terms of :func:`handdyn._compiled.redundant_tick_terms`, the errors, the law, the null-space posture task and the
fingers' inverse dynamics) and :func:`handdyn._compiled.redundant_tick_torques` (:class:`RedundantBuffers`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from .. import _compiled as _k
from .._validation import FloatArray, as_state
from ..errors import SingularConfigurationError
from ..hand import JacobianCondition
from . import _grasp_redundant as _red

if TYPE_CHECKING:
    from ._grasp import GraspController

__all__: list[str] = []

#: The LU pivot ratio below which the tick hands J_h to the checked path (handdyn.hand's threshold, whose
#: grasp_dynamics then decides by the singular values).
_SING_PIVOT = 1e-9
_POSE, _TWIST = (4, 4), (6,)


class TickBuffers:
    """The preallocated buffer of one controller's tick and the packs of its hand and grasp state (rebuilt when
    either object changes)."""

    def __init__(self, ctrl: GraspController) -> None:
        hand = ctrl.hand
        self.hand = hand
        self.N, self.d, self.k = hand.n, hand.dim, hand.k
        self.shape_n = (self.N,)
        self.work, self.piv, self.v = _k.tick_views(self.N, self.d, self.k)
        self.chains = tuple(hand.fingers.packed)
        self.set_grasp(ctrl)
        self.keep = np.arange(6, dtype=np.int64)
        self.rigid = any(c.model == "rigid" for c in hand.contacts)
        self.Kp = np.ascontiguousarray(ctrl._Kp, dtype=float)
        self.Kv = np.ascontiguousarray(ctrl._Kv, dtype=float)
        v = self.v
        self.cond, self.e_g, self.e_V, self.W = v["cond"], v["e_g"], v["e_V"], v["W"]
        self.tau, self.f_c = v["tau"], v["f_c"]
        self.sigma = np.stack([v["sigma_min"], v["sigma_max"]])  # a copy, filled on use

    def set_grasp(self, ctrl: GraspController) -> None:
        """The pack of the controller's current grasp state (its contact frames and G)."""
        self.grasp = ctrl.grasp
        self.pack = _red.grasp_pack(ctrl.hand, ctrl._structure, ctrl.grasp)


class RedundantBuffers:
    """The preallocated buffer of a redundant hand's tick, its packs and the posture task's parameters."""

    def __init__(self, ctrl: GraspController) -> None:
        hand = ctrl.hand
        self.hand = hand
        self.N, self.m, self.d, self.k = hand.n, hand.m, hand.dim, hand.k
        self.shape_n = (self.N,)
        self.work, self.v = _k.redundant_tick_views(self.N, self.m, self.d, self.k)
        self.chains = tuple(hand.fingers.packed)
        self.set_grasp(ctrl)
        self.Kp = np.ascontiguousarray(ctrl._Kp, dtype=float)
        self.Kv = np.ascontiguousarray(ctrl._Kv, dtype=float)
        lim = ctrl._limits
        self.use_limits = lim is not None
        self.limits = np.ascontiguousarray(lim, dtype=float) if lim is not None else np.zeros((2, self.N))
        v = self.v
        self.cond, self.e_g, self.e_V, self.W = v["cond"], v["e_g"], v["e_V"], v["W"]
        self.tau, self.f_c, self.tau_N, self.sigma, self.J_h = v["tau"], v["f_c"], v["tau_N"], v["sigma"], v["J_h"]

    def set_grasp(self, ctrl: GraspController) -> None:
        """The pack of the controller's current grasp state (its contact frames and G)."""
        self.grasp = ctrl.grasp
        self.pack = _red.grasp_pack(ctrl.hand, ctrl._structure, ctrl.grasp)


def _states(n: tuple[int, ...], theta: ArrayLike, dtheta: ArrayLike, g_po: ArrayLike, Vb_po: ArrayLike,
            g_d: ArrayLike, Vb_d: ArrayLike, dVb_d: ArrayLike) -> tuple[FloatArray, ...]:
    """The tick's seven state arguments as C-contiguous float64 arrays of their shapes (no copy when they are)."""
    return (as_state(theta, "theta", n), as_state(dtheta, "dtheta", n), as_state(g_po, "g_po", _POSE),
            as_state(Vb_po, "Vb_po", _TWIST), as_state(g_d, "g_d", _POSE), as_state(Vb_d, "Vb_d", _TWIST),
            as_state(dVb_d, "dVb_d", _TWIST))


def redundant_fast_torques(ctrl: GraspController, theta: ArrayLike, dtheta: ArrayLike, g_po: ArrayLike,
                           Vb_po: ArrayLike, g_d: ArrayLike, Vb_d: ArrayLike, dVb_d: ArrayLike,
                           f_measured: ArrayLike | None, dt: float | None, check: bool) -> FloatArray | None:
    """The redundant tick's torques, or None when the checked path must take it (module docstring)."""
    b: Any = ctrl._tick_buffers
    nom = ctrl._theta_nom
    if nom is None:  # the checked path sets the nominal posture at its first tick
        return None
    if b is None or b.hand is not ctrl.hand:
        b = ctrl._tick_buffers = RedundantBuffers(ctrl)
    elif b.grasp is not ctrl.grasp:  # update_contacts: a new grasp state, the same buffers
        b.set_grasp(ctrl)
    th, dth, g, V, gd, Vd, dVd = _states(b.shape_n, theta, dtheta, g_po, Vb_po, g_d, Vb_d, dVb_d)
    status = _k.redundant_tick_prepare(b.chains, b.pack, th, dth, g, V, gd, Vd, dVd, b.Kp, b.Kv, nom,
                                       float(ctrl.null_Kp), float(ctrl.null_Kv), b.limits, b.use_limits,
                                       float(ctrl.limit_gain), float(ctrl.manipulability_gain), check,
                                       ctrl.use_measured_dtheta, b.work)
    if status:
        return None
    cond = float(b.cond[0])
    if not cond <= ctrl.cond_warn or ctrl._warned:  # events, warnings and refusals: the controller's monitor
        ctrl._monitor(JacobianCondition.from_blocks(b.sigma.copy(), b.J_h.copy()))
    else:
        ctrl.condition_number = cond
    ctrl.last_errors = (b.e_g.copy(), b.e_V.copy())
    f = ctrl._internal(b.W, f_measured, dt)
    if not _k.redundant_tick_torques(b.work, f, b.N, b.m, b.d, b.k):  # pragma: no cover - every input is checked
        raise SingularConfigurationError("grasp controller: non-finite torques")
    ctrl.null_space_torque = b.tau_N.copy()
    ctrl.contact_forces = b.f_c.copy()
    return b.tau.copy()  # type: ignore[no-any-return]


def fast_torques(ctrl: GraspController, theta: ArrayLike, dtheta: ArrayLike, g_po: ArrayLike, Vb_po: ArrayLike,
                 g_d: ArrayLike, Vb_d: ArrayLike, dVb_d: ArrayLike, f_measured: ArrayLike | None, dt: float | None,
                 check: bool) -> FloatArray | None:
    """The tick's torques, or None when the checked path must take it (module docstring)."""
    if ctrl.hand.n > ctrl.hand.m:
        return redundant_fast_torques(ctrl, theta, dtheta, g_po, Vb_po, g_d, Vb_d, dVb_d, f_measured, dt, check)
    b: Any = ctrl._tick_buffers
    if b is None or b.hand is not ctrl.hand:
        b = ctrl._tick_buffers = TickBuffers(ctrl)
    elif b.grasp is not ctrl.grasp:  # update_contacts: a new grasp state, the same buffers
        b.set_grasp(ctrl)
    if check and b.rigid:  # welded contacts: the orientation check of handdyn.hand's slow path
        return None
    th, dth, g, V, gd, Vd, dVd = _states(b.shape_n, theta, dtheta, g_po, Vb_po, g_d, Vb_d, dVb_d)
    status = _k.grasp_tick_terms(b.chains, b.pack, th, dth, g, g, V, gd, Vd, dVd, b.keep, b.Kp, b.Kv, True, check,
                                 ctrl.use_measured_dtheta, _SING_PIVOT, b.work, b.piv)
    if status:
        return None
    cond = float(b.cond[0])
    if not cond <= ctrl.cond_warn or ctrl._warned:  # events, warnings and refusals: the controller's monitor
        b.sigma[0], b.sigma[1] = b.v["sigma_min"], b.v["sigma_max"]
        ctrl._monitor(JacobianCondition.from_blocks(b.sigma, b.v["J_h"].copy()))
    else:
        ctrl.condition_number = cond
    ctrl.last_errors = (b.e_g.copy(), b.e_V.copy())
    f = ctrl._internal(b.W, f_measured, dt)
    if not _k.grasp_tick_torques(b.work, b.piv, f, b.N, b.d, b.k):  # pragma: no cover - every input is checked
        raise SingularConfigurationError("grasp controller: non-finite torques")
    ctrl.contact_forces = b.f_c.copy()
    return b.tau.copy()  # type: ignore[no-any-return]

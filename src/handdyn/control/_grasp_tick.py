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


def fast_torques(ctrl: GraspController, theta: ArrayLike, dtheta: ArrayLike, g_po: ArrayLike, Vb_po: ArrayLike,
                 g_d: ArrayLike, Vb_d: ArrayLike, dVb_d: ArrayLike, f_measured: ArrayLike | None, dt: float | None,
                 check: bool) -> FloatArray | None:
    """The tick's torques, or None when the checked path must take it (module docstring)."""
    b: Any = ctrl._tick_buffers
    if b is None or b.hand is not ctrl.hand:
        b = ctrl._tick_buffers = TickBuffers(ctrl)
    elif b.grasp is not ctrl.grasp:  # update_contacts: a new grasp state, the same buffers
        b.set_grasp(ctrl)
    if check and b.rigid:  # welded contacts: the orientation check of handdyn.hand's slow path
        return None
    n = b.shape_n
    th = as_state(theta, "theta", n)
    dth = as_state(dtheta, "dtheta", n)
    g = as_state(g_po, "g_po", _POSE)
    V = as_state(Vb_po, "Vb_po", _TWIST)
    gd = as_state(g_d, "g_d", _POSE)
    Vd = as_state(Vb_d, "Vb_d", _TWIST)
    dVd = as_state(dVb_d, "dVb_d", _TWIST)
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

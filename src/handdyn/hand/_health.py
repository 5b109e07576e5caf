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

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray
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
    if g_po is not None and hand.m == hand.n:
        try:  # the compiled path (a fraction of hand_jacobian's cost); it refuses a singular J_h
            t = np.asarray(theta, dtype=float)
            gd = grasp_dynamics(hand, t, g_po, np.zeros(hand.dim), check=False, contacts=contacts)
            return _blocks_condition(hand, gd.J_h)
        except HanddynError:
            pass
    return _blocks_condition(hand, hand_jacobian(hand, theta, g_po, contacts=contacts))

r"""The state part of a grasp: where the contacts are (MLS §5.2, §6.2).

A :class:`~handdyn.hand.HandObjectSystem` is the frozen *model* of a grasp: the fingers, the object, and for each
contact its model and friction (the cone, the rows of :math:`B_{c_i}` it keeps). *Where* the contacts are — the
contact frames :math:`g_{oc_i}` on the object and :math:`g_{t_ic_i}` on the fingertips, and with them the grasp map
:math:`G` — changes whenever fingertips roll or a controller re-estimates the contacts from measured geometry, so
it travels with θ and :math:`g_{po}` as *state* (as Pinocchio keeps ``Model`` and ``Data`` apart). A model carries
the frames it was built with (:attr:`HandObjectSystem.nominal`); every function that needs contact frames takes
``contacts=`` (a :class:`GraspState`) and uses the nominal frames by default. Re-estimating contacts every tick
builds a new :class:`GraspState` — a few small arrays — and never a new model.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array, check_finite, check_instance, check_se2, check_se3
from ..errors import ShapeError
from ..grasp import grasp_map
from ..lie import lift_se2

if TYPE_CHECKING:
    from ._system import HandObjectSystem

__all__ = ["GraspState", "grasp_state"]


@dataclass(frozen=True, eq=False)
class GraspState:
    r"""The contact frames of a grasp at one instant, and its grasp map.

    Build one with :func:`grasp_state` (or :meth:`HandObjectSystem.grasp_state`); the fields are read-only arrays
    and may carry leading batch axes ``(...)``, one grasp per entry.

    Attributes
    ----------
    g_oc : ndarray, shape (..., k, 4, 4)
        The contact frames :math:`g_{oc_i}` in the object frame, z the inward normal (planar grasps: lifted to
        SE(3), rotation about z and translation in the xy plane).
    g_tc : ndarray, shape (..., k, 4, 4)
        The same contacts in the fingertip (tool) frames, :math:`g_{t_ic_i}`.
    G : ndarray, shape (..., d, Σm)
        The grasp map of these frames and the model's contact models (MLS §5.2), d = 6 (planar 3).
    """

    g_oc: FloatArray
    g_tc: FloatArray
    G: FloatArray

    @property
    def batch_shape(self) -> tuple[int, ...]:
        """The leading batch axes (``()`` for one grasp)."""
        return tuple(self.g_oc.shape[:-3])

    def __repr__(self) -> str:
        b = f", batch {self.batch_shape}" if self.batch_shape else ""
        return f"<GraspState: {self.g_oc.shape[-3]} contacts, G {self.G.shape[-2]}×{self.G.shape[-1]}{b}>"


def _frozen(x: FloatArray) -> FloatArray:
    out = np.array(x, dtype=np.float64)
    out.setflags(write=False)
    return out


def _make_state(g_oc: FloatArray, g_tc: FloatArray, G: FloatArray) -> GraspState:
    """A GraspState of read-only copies of already validated arrays (lifted g_oc)."""
    return GraspState(_frozen(g_oc), _frozen(g_tc), _frozen(G))


def grasp_state(
    hand: HandObjectSystem,
    g_oc: ArrayLike | None = None,
    g_tc: ArrayLike | None = None,
    *,
    check: bool = True,
) -> GraspState:
    r"""The state of ``hand``'s grasp with contact frames ``g_oc`` (object side) and ``g_tc`` (finger side).

    Parameters
    ----------
    hand : HandObjectSystem
        The model: its contact models and friction are kept, only the frames change.
    g_oc : array-like, shape (..., k, 4, 4) (planar (..., k, 3, 3)), optional
        Contact frames in the object frame, z the inward normal; default: the model's nominal frames.
    g_tc : array-like, shape (..., k, 4, 4), optional
        Contact frames in the fingertip frames; default: the model's nominal ones. Batch axes of ``g_oc`` and
        ``g_tc`` broadcast.
    check : bool
        Validate the frames (finite, rigid motions). A runner that builds them itself may pass False (NaN is
        still rejected).

    Returns
    -------
    GraspState
    """
    from ._system import HandObjectSystem  # deferred: _system imports this module
    check_instance(hand, HandObjectSystem, "hand")
    k = hand.k
    if g_oc is None:
        oc = hand.nominal.g_oc
        G = hand.nominal.G
    else:
        tail = (k, 3, 3) if hand.planar else (k, 4, 4)
        raw = as_array(g_oc, "g_oc", tail)
        if check:
            (check_se2 if hand.planar else check_se3)(raw, "g_oc")
        else:
            check_finite(raw, "g_oc")
        G = grasp_map(raw, [c.model for c in hand.contacts], check=False)
        oc = lift_se2(raw) if hand.planar else raw
    if g_tc is None:
        tc = hand.nominal.g_tc
    else:
        tc = as_array(g_tc, "g_tc", (k, 4, 4))
        (check_se3 if check else check_finite)(tc, "g_tc")
    try:
        shape = np.broadcast_shapes(oc.shape[:-3], tc.shape[:-3])
    except ValueError:
        raise ShapeError(
            f"g_oc, g_tc: batch shapes {oc.shape[:-3]} and {tc.shape[:-3]} do not broadcast"
        ) from None
    if tc.shape[:-3] != shape:
        tc = np.broadcast_to(tc, shape + tc.shape[-3:])
    if oc.shape[:-3] != shape:
        oc = np.broadcast_to(oc, shape + oc.shape[-3:])
        G = np.broadcast_to(G, shape + G.shape[-2:])
    return _make_state(oc, tc, G)

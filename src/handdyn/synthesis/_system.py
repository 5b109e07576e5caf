"""From a synthesized grasp to the hand–object model of MLS §6.2 (:class:`handdyn.HandObjectSystem`), which
:class:`handdyn.GraspController`, :func:`handdyn.step_grasp` and the MuJoCo runner take."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_int
from ..errors import InputError
from ..grasp import Contact
from ..hand import HandObjectSystem
from ._graspset import GraspSet
from ._hands import SynthesisHand
from ._validate import _object_body

__all__ = ["grasp_system"]


def grasp_system(hand: SynthesisHand, grasps: GraspSet, index: int = 0, *, mass: float = 0.1,
                 gravity: ArrayLike = (0.0, 0.0, -9.81), name: str = "") -> tuple[HandObjectSystem, FloatArray,
                                                                                     FloatArray]:
    r"""The grasp ``grasps[index]`` as a :class:`~handdyn.HandObjectSystem` (contacts g_oc with the set's model
    and friction, finger-side frames g_tc, the object's uniform-solid inertia of ``mass``), with its posture θ and
    object pose g_po: ``hand_sys, theta, g_po``.

    The constraint :math:`g_{po}\,g_{oc_i} = g_{pt_i}(\theta)\,g_{t_ic_i}` (MLS (5.13)) holds at (θ, g_po) to
    rounding, since g_tc was computed from it.
    """
    if not isinstance(grasps, GraspSet) or not isinstance(hand, SynthesisHand):
        raise InputError("hand, grasps: expected a SynthesisHand and a GraspSet")
    index = as_int(index, "index")
    if not 0 <= index < len(grasps):
        raise InputError(f"index: expected 0 <= index < {len(grasps)}, got {index!r}")
    b = int(index)
    gamma = grasps.gamma if grasps.contact_model == "soft" else None
    contacts = [Contact(g, grasps.contact_model, mu=grasps.mu, gamma=gamma) for g in grasps.g_oc[b]]
    body: Any = _object_body(grasps.shape, mass)
    sys_ = HandObjectSystem(hand.fingers, contacts, body.mass, body.inertia, grasps.g_tc[b], gravity=gravity,
                            name=name or f"{hand.name} grasp {b}")
    return sys_, np.array(grasps.theta[b]), np.array(grasps.g_po[b])


def __dir__() -> list[str]:
    return list(__all__)

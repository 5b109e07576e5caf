"""Hands holding objects, ready to use: the TriFinger hand (three ``finger_edu`` fingers of example-robot-data
around a vertical axis) holding a ball with point contacts, and the Allegro hand holding an object with four
soft-finger contacts — both as :class:`handdyn.HandObjectSystem` at a consistent posture."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_scalar
from ..chains import Chain, allegro_hand, chain_from_urdf, finger_edu_urdf, place_chain
from ..hand import HandObjectSystem
from ..lie import exp_so3, make_se3

__all__ = ["ALLEGRO_GRASP_THETA", "TRIFINGER_THETA", "allegro_grasp", "trifinger_fingers", "trifinger_grasp"]

#: The TriFinger posture of :func:`trifinger_grasp` (rad; per finger: upper, middle, lower joint).
TRIFINGER_THETA = np.tile([0.0, 0.7, -1.4], 3)
#: The Allegro posture of :func:`allegro_grasp` (rad; index, middle, ring, thumb, four joints each).
ALLEGRO_GRASP_THETA = np.array([0.1, 0.6, 0.6, 0.6, 0.0, 0.6, 0.6, 0.6, -0.1, 0.6, 0.6, 0.6, 1.2, 0.3, 0.4, 0.6])


def trifinger_fingers() -> list[Chain]:
    """Three TriFinger fingers (finger_edu, 3 revolute joints each) around the palm's z axis, 120° apart."""
    f = chain_from_urdf(finger_edu_urdf(), tip="finger_tip_link")
    return [place_chain(f, make_se3(exp_so3([0.0, 0.0, 2 * np.pi * i / 3]), [0.0, 0.0, 0.0])) for i in range(3)]


def trifinger_grasp(
    theta: ArrayLike = TRIFINGER_THETA, *, mass: float = 0.08, radius: float = 0.06, mu: float = 1.0
) -> tuple[HandObjectSystem, FloatArray]:
    """The TriFinger hand holding a ball (solid sphere of ``radius``, ``mass``) at its fingertips, point contacts
    with friction μ, normals towards the ball's centre; J_h is 9x9. Returns (hand, g_po)."""
    mass, radius = as_scalar(mass, "mass", positive=True), as_scalar(radius, "radius", positive=True)
    mu = as_scalar(mu, "mu", positive=True)
    I = 0.4 * mass * radius**2 * np.eye(3)
    return HandObjectSystem.from_fingertips(trifinger_fingers(), np.asarray(theta, dtype=float), mass, I,
                                            model="point", mu=mu, name="TriFinger holding a ball")


def allegro_grasp(
    theta: ArrayLike = ALLEGRO_GRASP_THETA, *, mass: float = 0.2, mu: float = 1.0, gamma: float = 0.01
) -> tuple[HandObjectSystem, FloatArray]:
    """The Allegro hand holding an object at its four fingertips with soft-finger contacts (J_h 16x16).

    Soft fingers make each 4-joint finger control the torsion about the contact normal too, which the Allegro's
    parallel flexion axes do poorly: J_h is square but not well conditioned (cond ≈ 450 at this posture), so
    large object motions drive the fingers towards singular postures. Returns (hand, g_po).
    """
    mass, mu = as_scalar(mass, "mass", positive=True), as_scalar(mu, "mu", positive=True)
    gamma = as_scalar(gamma, "gamma", nonnegative=True)
    return HandObjectSystem.from_fingertips(allegro_hand(), np.asarray(theta, dtype=float), mass,
                                            np.diag([1e-4, 1.2e-4, 0.8e-4]), model="soft", mu=mu, gamma=gamma,
                                            name="Allegro holding an object")


def __dir__() -> list[str]:  # dir() lists the API, not the imports
    return sorted(__all__)

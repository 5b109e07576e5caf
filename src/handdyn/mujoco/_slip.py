"""Slip at the contacts of a :class:`MujocoPlant`: the tangential velocity of the finger's material point against
the object's, accumulated over the steps of a run."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_scalar, check_instance
from ._plant import MujocoPlant

__all__ = ["SlipMeter"]


class SlipMeter:
    """Accumulated slip at each contact of a plant: call :meth:`update` once per step (after ``forward``).

    ``displacement`` (k, 3) is ∫ v_t dt and ``distance`` (k,) ∫ ‖v_t‖ dt of :meth:`MujocoPlant.slip_velocities`
    (left Riemann sum with the given step, default the model's timestep): zero for rolling without slipping, unlike
    the distance between the material points that touched first.
    """

    def __init__(self, plant: MujocoPlant) -> None:
        check_instance(plant, MujocoPlant, "plant")
        self.plant = plant
        self.displacement = np.zeros((plant.k, 3))
        self.distance = np.zeros(plant.k)
        self.peak_speed = np.zeros(plant.k)

    def update(self, dt: float | None = None, qvel: ArrayLike | None = None) -> FloatArray:
        """Add the current slip velocities times ``dt``; returns them (k, 3) (``qvel``: see
        :meth:`MujocoPlant.slip_velocities`)."""
        h = self.plant.timestep if dt is None else as_scalar(dt, "dt", positive=True)
        v = self.plant.slip_velocities(qvel)
        s = np.linalg.norm(v, axis=1)
        self.displacement += v * h
        self.distance += s * h
        self.peak_speed = np.maximum(self.peak_speed, s)
        return v

"""MLS §4.5 and §6.5: computed torque, object tracking with internal-force regulation (methods 1 and 2),
controllers realised by tendons, and hierarchical control (:mod:`handdyn.control.hierarchy`).
"""

from __future__ import annotations

from . import hierarchy
from ._grasp import ControlEvent, GraspController
from ._joint import computed_torque, gain_matrix, pd_gravity_compensation, pd_lyapunov
from ._tendon import TendonDrive, TendonEvent

__all__ = [
    "ControlEvent",
    "GraspController",
    "TendonDrive",
    "TendonEvent",
    "computed_torque",
    "gain_matrix",
    "hierarchy",
    "pd_gravity_compensation",
    "pd_lyapunov",
]


def __dir__() -> list[str]:  # dir() lists the API, not the imports
    return sorted(__all__)

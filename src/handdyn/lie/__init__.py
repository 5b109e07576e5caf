"""Chapter 2 of MLS: rigid motions, twists and wrenches (exp, log, adjoints), and trajectories on SE(3).
"""

from __future__ import annotations

from ._screw import (
    ad,
    adjoint,
    adjoint_inv,
    exp_rotation,
    exp_se3,
    exp_so3,
    exp_twist,
    hat_se3,
    hat_so3,
    inv_se3,
    log_se3,
    log_so3,
    make_se3,
    prismatic_twist,
    revolute_twist,
    vee_se3,
    vee_so3,
    lift_se2,
    lift_se2_twist,
    unlift_se2,
)
from ._trajectory import (
    SE3Errors,
    dlog_se3,
    min_jerk,
    min_jerk_scaling,
    quintic,
    se3_decoupled_trajectory,
    se3_tracking_errors,
    se3_trajectory,
    via_points,
)

__all__ = [
    "SE3Errors",
    "ad",
    "adjoint",
    "adjoint_inv",
    "dlog_se3",
    "exp_rotation",
    "exp_se3",
    "exp_so3",
    "exp_twist",
    "hat_se3",
    "hat_so3",
    "inv_se3",
    "lift_se2",
    "lift_se2_twist",
    "log_se3",
    "log_so3",
    "make_se3",
    "min_jerk",
    "min_jerk_scaling",
    "prismatic_twist",
    "quintic",
    "revolute_twist",
    "se3_decoupled_trajectory",
    "se3_tracking_errors",
    "se3_trajectory",
    "unlift_se2",
    "vee_se3",
    "vee_so3",
    "via_points",
]


def __dir__() -> list[str]:  # dir() lists the API, not the imports
    return sorted(__all__)

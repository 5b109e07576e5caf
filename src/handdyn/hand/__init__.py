"""MLS §6.2–6.3: the hand–object system (fingers plus a grasped object), object-space dynamics, contact forces,
simulation, redundant and nonmanipulable hands, coordinated lifting, tools and hybrid position/force; setting up a
grasp on an object of known shape (fingertip placement, contact-normal checks).
"""

from __future__ import annotations

from ._cooperative import (
    HybridDynamics,
    PlaneConstraint,
    hybrid_accelerations,
    hybrid_dynamics,
    hybrid_torques,
    internal_wrench_forces,
    plane_constraint_system,
    rigid_grasp,
    squeeze_forces,
)
from ._redundant import (
    GraspCoordinates,
    allowable_motions,
    grasp_coordinates,
    hand_null_space,
    pinv_dot,
)
from ._redundant_dynamics import (
    RedundantContactForces,
    RedundantDynamics,
    extended_hand_jacobian,
    redundant_acceleration,
    redundant_contact_forces,
    redundant_coordinates,
    redundant_dynamics,
    redundant_velocities,
)
from ._redundant_sim import (
    RedundantTrajectory,
    simulate_redundant,
)
from ._state import GraspState, grasp_state
from ._placement import (
    ContactNormalWarning,
    FingertipPlacement,
    check_contact_normals,
    fingertip_ik,
    joint_limits,
    place_fingertips,
)
from ._health import (
    COND_LIMIT,
    COND_WARNING,
    IllConditionedWarning,
    JacobianCondition,
    hand_jacobian_condition,
    jacobian_condition,
)
from ._simulation import GraspSimulation, full_accelerations, grasp_constraint_residual, simulate_grasp, step_grasp
from ._system import (
    HandObjectSystem,
    contact_frames_finger,
    contact_frames_object,
    grasp_residual,
    hand_jacobian,
    hand_jacobian_dot,
)
from ._dynamics import (
    GraspDynamics,
    contact_forces,
    grasp_dynamics,
    hand_state_from_object,
    object_acceleration,
    object_dynamics,
    object_wrench,
    split_contact_forces,
)

__all__ = [
    "COND_LIMIT",
    "COND_WARNING",
    "ContactNormalWarning",
    "FingertipPlacement",
    "GraspCoordinates",
    "GraspDynamics",
    "GraspSimulation",
    "GraspState",
    "HandObjectSystem",
    "HybridDynamics",
    "IllConditionedWarning",
    "JacobianCondition",
    "PlaneConstraint",
    "RedundantContactForces",
    "RedundantDynamics",
    "RedundantTrajectory",
    "allowable_motions",
    "check_contact_normals",
    "contact_forces",
    "contact_frames_finger",
    "contact_frames_object",
    "extended_hand_jacobian",
    "fingertip_ik",
    "full_accelerations",
    "grasp_constraint_residual",
    "grasp_coordinates",
    "grasp_dynamics",
    "grasp_residual",
    "grasp_state",
    "hand_jacobian",
    "hand_jacobian_condition",
    "hand_jacobian_dot",
    "hand_null_space",
    "hand_state_from_object",
    "hybrid_accelerations",
    "hybrid_dynamics",
    "hybrid_torques",
    "internal_wrench_forces",
    "jacobian_condition",
    "joint_limits",
    "object_acceleration",
    "object_dynamics",
    "object_wrench",
    "pinv_dot",
    "place_fingertips",
    "plane_constraint_system",
    "redundant_acceleration",
    "redundant_contact_forces",
    "redundant_coordinates",
    "redundant_dynamics",
    "redundant_velocities",
    "rigid_grasp",
    "simulate_grasp",
    "simulate_redundant",
    "split_contact_forces",
    "squeeze_forces",
    "step_grasp",
]


def __dir__() -> list[str]:  # dir() lists the API, not the imports
    return sorted(__all__)

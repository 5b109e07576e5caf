"""MLS §6.5.2: robots as objects, the attach operation, controllers stacked in a tree.
"""

from __future__ import annotations

from ._tree import (
    Attached,
    BodyRobot,
    ChainRobot,
    ComputedTorqueLaw,
    Coordinates,
    HierarchicalController,
    NodeForces,
    NodeTerms,
    PDGravityLaw,
    Robot,
    RobotState,
    Stack,
    TendonRobot,
    as_robot,
    attach,
    attach_terms,
    constraint_map,
    hand_robot,
    node_computed_torque,
    node_pd_gravity,
)

__all__ = [
    "Attached",
    "BodyRobot",
    "ChainRobot",
    "ComputedTorqueLaw",
    "Coordinates",
    "HierarchicalController",
    "NodeForces",
    "NodeTerms",
    "PDGravityLaw",
    "Robot",
    "RobotState",
    "Stack",
    "TendonRobot",
    "as_robot",
    "attach",
    "attach_terms",
    "constraint_map",
    "hand_robot",
    "node_computed_torque",
    "node_pd_gravity",
]

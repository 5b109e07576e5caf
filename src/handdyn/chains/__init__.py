"""Chapters 3 and 4 of MLS: open chains in product-of-exponentials form, kinematics, Jacobians, dynamics
(M, C, N), a free rigid body (§4.3), real robots from URDF through Pinocchio.
"""

from __future__ import annotations

from ._chain import (
    AnyChain,
    Chain,
    ChainSet,
    generalized_inertia,
    place_chain,
    planar_chain,
    rigid_body_parameters,
)
from ._kinematics import (
    body_jacobian,
    body_jacobian_dot,
    forward_kinematics,
    link_poses,
    spatial_jacobian,
    spatial_jacobian_dot,
    as_chain,
)
from ._dynamics import (
    coriolis_matrix,
    damping_forces,
    dynamics_terms,
    forward_dynamics,
    gravity_forces,
    inverse_dynamics,
    kinetic_energy_chain,
    mass_matrix,
    mass_matrix_derivatives,
    mass_matrix_dot,
    nonlinear_forces,
    potential_energy,
)
from ._rigid import RigidBody, body_dynamics, body_forward_dynamics, integrate_pose, kinetic_energy
from ._robots import (
    ALLEGRO_FINGERS,
    ALLEGRO_RIGHT_TIPS,
    allegro_hand,
    allegro_hand_urdf,
    example_robot_data_dir,
    finger_edu_urdf,
    robot_urdf,
    ur5_urdf,
)
from ._urdf import PinocchioBinding, chain_from_urdf, hand_from_urdf, load_urdf_model

__all__ = [
    "ALLEGRO_FINGERS",
    "ALLEGRO_RIGHT_TIPS",
    "AnyChain",
    "Chain",
    "ChainSet",
    "PinocchioBinding",
    "RigidBody",
    "allegro_hand",
    "allegro_hand_urdf",
    "as_chain",
    "body_dynamics",
    "body_forward_dynamics",
    "body_jacobian",
    "body_jacobian_dot",
    "chain_from_urdf",
    "coriolis_matrix",
    "damping_forces",
    "dynamics_terms",
    "example_robot_data_dir",
    "finger_edu_urdf",
    "forward_dynamics",
    "forward_kinematics",
    "generalized_inertia",
    "gravity_forces",
    "hand_from_urdf",
    "integrate_pose",
    "inverse_dynamics",
    "kinetic_energy",
    "kinetic_energy_chain",
    "link_poses",
    "load_urdf_model",
    "mass_matrix",
    "mass_matrix_derivatives",
    "mass_matrix_dot",
    "nonlinear_forces",
    "place_chain",
    "planar_chain",
    "potential_energy",
    "rigid_body_parameters",
    "robot_urdf",
    "spatial_jacobian",
    "spatial_jacobian_dot",
    "ur5_urdf",
]


def __dir__() -> list[str]:  # dir() lists the API, not the imports
    return sorted(__all__)

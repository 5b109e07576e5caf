"""MLS §6.4: tendon networks (extension functions, coupling matrix), elastic tendons, force-closure verdicts and
tension distribution.
"""

from __future__ import annotations

from ._network import (
    ElasticEquilibrium,
    TendonFinger,
    TendonForceClosure,
    TendonNetwork,
    classify_tendon_network,
    coupling_matrix,
    coupling_matrix_derivative,
    elastic_coupling_matrix,
    elastic_equilibrium,
    elastic_extensions,
    elastic_forward_dynamics,
    elastic_tensions,
    fewest_tendons,
    joint_stiffness,
    n_plus_one_network,
    tendon_extensions,
    tendon_force_closure,
    tendon_forward_dynamics,
    tendon_stiffness_torque,
    tendon_tensions,
    tendon_torques,
    tendon_velocities,
    two_n_network,
)

__all__ = [
    "ElasticEquilibrium",
    "TendonFinger",
    "TendonForceClosure",
    "TendonNetwork",
    "classify_tendon_network",
    "coupling_matrix",
    "coupling_matrix_derivative",
    "elastic_coupling_matrix",
    "elastic_equilibrium",
    "elastic_extensions",
    "elastic_forward_dynamics",
    "elastic_tensions",
    "fewest_tendons",
    "joint_stiffness",
    "n_plus_one_network",
    "tendon_extensions",
    "tendon_force_closure",
    "tendon_forward_dynamics",
    "tendon_stiffness_torque",
    "tendon_tensions",
    "tendon_torques",
    "tendon_velocities",
    "two_n_network",
]

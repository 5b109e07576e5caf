"""handdyn: hand dynamics and control after Murray, Li and Sastry, *A Mathematical Introduction to Robotic
Manipulation* (MLS), chapter 6, on top of chapters 2 to 5.

The package is the book's table of contents; each subpackage holds one part and exports it in ``__all__``:

====================================  ========================================================================
subpackage                            MLS
====================================  ========================================================================
:mod:`handdyn.lie`                    ch. 2: twists, wrenches, exp/log, adjoints; SE(3) trajectories and errors
:mod:`handdyn.chains`                 ch. 3–4: open chains (POE), Jacobians, M, C, N; a rigid body; URDF robots
:mod:`handdyn.constrained`            §6.1: Pfaffian constraints, multipliers, Lagrange–d'Alembert, simulation
:mod:`handdyn.constrained.symbolic`   §6.1 in SymPy (imported on first use; also ``hd.symbolic``)
:mod:`handdyn.grasp`                  ch. 5: contacts, friction cones, grasp map, force closure, contact forces
:mod:`handdyn.shapes`                 objects with geometry: sphere, box, cylinder, capsule, meshes (trimesh)
:mod:`handdyn.hand`                   §6.2–6.3: the hand–object system, object-space dynamics, simulation,
                                      redundant and nonmanipulable hands, lifting, tools, hybrid control
:mod:`handdyn.tendons`                §6.4: tendon networks, coupling matrix, elastic tendons, tensions
:mod:`handdyn.control`                §4.5, §6.5: computed torque, grasp control, tendon drives, hierarchy
:mod:`handdyn.mujoco`                 MuJoCo as an independent plant: MJCF, plant, slip, the grasp runner
:mod:`handdyn.systems`                the book's systems, grasps, fingers, hands and MuJoCo scenes
:mod:`handdyn.scene`                  scene files, the loader, analyze, simulate, derive (imported on first use)
:mod:`handdyn.report`                 run folders and the HTML report (plots and a 3D animation)
:mod:`handdyn.errors`                 the exception hierarchy
====================================  ========================================================================

The top level re-exports what a reader of the chapter needs (the names of the README's tour and the tutorials);
everything else is in its subpackage (``hd.grasp.force_closure_hull``, ``hd.control.hierarchy.Stack``).
"""

from __future__ import annotations

from typing import Any

from . import errors

from .lie import (
    adjoint,
    adjoint_inv,
    exp_se3,
    exp_so3,
    exp_twist,
    hat_se3,
    hat_so3,
    inv_se3,
    log_se3,
    make_se3,
    min_jerk,
    revolute_twist,
    se3_decoupled_trajectory,
    se3_tracking_errors,
    se3_trajectory,
)
from .chains import (
    Chain,
    ChainSet,
    RigidBody,
    allegro_hand,
    body_jacobian,
    chain_from_urdf,
    coriolis_matrix,
    dynamics_terms,
    forward_dynamics,
    forward_kinematics,
    gravity_forces,
    hand_from_urdf,
    inverse_dynamics,
    mass_matrix,
    planar_chain,
    spatial_jacobian,
)
from .constrained import (
    ConstrainedSystem,
    constrained_accelerations,
    constrained_dynamics,
    constraint_forces,
    multipliers,
    project,
    reduce_system,
    simulate,
    solve_constrained,
)
from .grasp import (
    Contact,
    FrictionCone,
    cone_margins,
    contact_frame,
    controllable_internal_forces,
    ferrari_canny,
    force_closure,
    grasp_map,
    grasp_properties,
    internal_force_basis,
    optimal_contact_forces,
    wrench_basis,
)
from .hand import (
    HandObjectSystem,
    allowable_motions,
    contact_forces,
    grasp_coordinates,
    grasp_dynamics,
    hand_jacobian,
    hand_null_space,
    hand_state_from_object,
    hybrid_dynamics,
    hybrid_torques,
    object_acceleration,
    object_dynamics,
    object_wrench,
    redundant_contact_forces,
    redundant_dynamics,
    rigid_grasp,
    simulate_grasp,
    simulate_redundant,
    squeeze_forces,
    step_grasp,
)
from .tendons import (
    TendonFinger,
    TendonNetwork,
    coupling_matrix,
    tendon_force_closure,
    tendon_tensions,
    tendon_torques,
)
from .control import (
    GraspController,
    TendonDrive,
    computed_torque,
    pd_gravity_compensation,
)
from .control.hierarchy import (
    BodyRobot,
    ChainRobot,
    ComputedTorqueLaw,
    HierarchicalController,
    PDGravityLaw,
    Stack,
    TendonRobot,
    attach,
    hand_robot,
)
from .mujoco import (
    mujoco_plant,
    object_trajectory,
    run_grasp,
)
from .errors import (
    ConstraintViolationError,
    FrictionConeViolation,
    HanddynError,
    InfeasibleError,
    InputError,
    NotForceClosureError,
    RankDeficientError,
    ShapeError,
    SingularConfigurationError,
)
from . import lie, chains, constrained, grasp, shapes, hand, tendons, control, mujoco
from . import systems


def __getattr__(name: str) -> Any:
    # ``hd.symbolic`` is ``handdyn.constrained.symbolic``, imported on first use (SymPy is not imported by
    # ``import handdyn``).
    import importlib

    if name == "symbolic":
        return importlib.import_module(".constrained.symbolic", __name__)
    # The scene and report layers (issue 12) import pydantic and tomli_w: loaded on first use, not by ``import
    # handdyn``.
    if name in ("scene", "report"):
        return importlib.import_module(f".{name}", __name__)
    if name in ("load_scene", "Scene"):
        return getattr(importlib.import_module(".scene", __name__), name)
    # Grasp synthesis (issue 14) imports pyarrow and, for validation, MuJoCo: loaded on first use.
    if name == "synthesis":
        return importlib.import_module(".synthesis", __name__)
    if name in ("synthesize_grasps", "validate_grasps", "GraspSet"):
        return getattr(importlib.import_module(".synthesis", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__version__ = "0.1.0"

__all__ = [
    "BodyRobot",
    "Chain",
    "ChainRobot",
    "ChainSet",
    "ComputedTorqueLaw",
    "ConstrainedSystem",
    "ConstraintViolationError",
    "Contact",
    "FrictionCone",
    "FrictionConeViolation",
    "GraspController",
    "GraspSet",
    "HandObjectSystem",
    "HanddynError",
    "HierarchicalController",
    "InfeasibleError",
    "InputError",
    "NotForceClosureError",
    "PDGravityLaw",
    "RankDeficientError",
    "RigidBody",
    "Scene",
    "ShapeError",
    "SingularConfigurationError",
    "Stack",
    "TendonDrive",
    "TendonFinger",
    "TendonNetwork",
    "TendonRobot",
    "adjoint",
    "adjoint_inv",
    "allegro_hand",
    "allowable_motions",
    "attach",
    "body_jacobian",
    "chain_from_urdf",
    "chains",
    "computed_torque",
    "cone_margins",
    "constrained",
    "constrained_accelerations",
    "constrained_dynamics",
    "constraint_forces",
    "contact_forces",
    "contact_frame",
    "control",
    "controllable_internal_forces",
    "coriolis_matrix",
    "coupling_matrix",
    "dynamics_terms",
    "errors",
    "exp_se3",
    "exp_so3",
    "exp_twist",
    "ferrari_canny",
    "force_closure",
    "forward_dynamics",
    "forward_kinematics",
    "grasp",
    "grasp_coordinates",
    "grasp_dynamics",
    "grasp_map",
    "grasp_properties",
    "gravity_forces",
    "hand",
    "hand_from_urdf",
    "hand_jacobian",
    "hand_null_space",
    "hand_robot",
    "hand_state_from_object",
    "hat_se3",
    "hat_so3",
    "hybrid_dynamics",
    "hybrid_torques",
    "internal_force_basis",
    "inv_se3",
    "inverse_dynamics",
    "lie",
    "load_scene",
    "log_se3",
    "make_se3",
    "mass_matrix",
    "min_jerk",
    "mujoco",
    "mujoco_plant",
    "multipliers",
    "object_acceleration",
    "object_dynamics",
    "object_trajectory",
    "object_wrench",
    "optimal_contact_forces",
    "pd_gravity_compensation",
    "planar_chain",
    "project",
    "reduce_system",
    "redundant_contact_forces",
    "redundant_dynamics",
    "report",
    "revolute_twist",
    "rigid_grasp",
    "run_grasp",
    "scene",
    "se3_decoupled_trajectory",
    "se3_tracking_errors",
    "se3_trajectory",
    "shapes",
    "simulate",
    "simulate_grasp",
    "simulate_redundant",
    "solve_constrained",
    "spatial_jacobian",
    "squeeze_forces",
    "step_grasp",
    "symbolic",
    "synthesis",
    "synthesize_grasps",
    "systems",
    "tendon_force_closure",
    "tendon_tensions",
    "tendon_torques",
    "tendons",
    "validate_grasps",
    "wrench_basis",
]


def __dir__() -> list[str]:  # dir() lists the API, not the imports
    return sorted(__all__)

"""handdyn: hand dynamics and control after Murray, Li and Sastry, *A Mathematical Introduction to Robotic
Manipulation*, chapter 6, on top of chapters 2 to 5.

The public namespace is flat; each concept of the book lives in its own module:

==========================  =====================================================================
module                      MLS
==========================  =====================================================================
``handdyn.screw``           ch. 2: twists, wrenches, exp/log, adjoints
``handdyn.chain``           ch. 3: open chains in POE form, forward kinematics, Jacobians, ChainSet
``handdyn.dynamics``        ch. 4: M, C (Christoffel), N, inverse and forward dynamics, energy
``handdyn.rigid``           §4.3: a free rigid body, Newton–Euler in body coordinates
``handdyn.urdf``            real robots from URDF through Pinocchio
``handdyn.robots``          models shipped by example-robot-data (Allegro hand, TriFinger, UR5)
``handdyn.constrained``     §6.1: Pfaffian constraints, multipliers, Lagrange–d'Alembert (numeric)
``handdyn.simulation``      §6.1: simulation of constrained systems with stabilisation
``handdyn.symbolic``        §6.1 in SymPy: equations, multipliers, reduction, holonomy, code generation
``handdyn.contacts``        §5.2: contact models, friction cones
``handdyn.grasp``           §5.2–5.5: grasp map, hand Jacobian, manipulability and redundancy
``handdyn.closure``         §5.3: force closure (exact, hull), Ferrari–Canny ε, batched quality
``handdyn.grasp_forces``    §5.3: internal forces, optimal contact forces (second-order cone programs)
``handdyn.hand``            §6.2: hand–object system, object-space dynamics, contact forces
``handdyn.hand_sim``        §6.2: simulation of the full constrained and the reduced hand–object system
``handdyn.redundant``       §6.3: redundant and nonmanipulable systems (K_h, H)
``handdyn.cooperative``     §6.2: coordinated lifting, a robot holding a tool, hybrid position/force
``handdyn.tendons``         §6.4: extension functions, coupling matrix, elastic tendons, tension distribution
``handdyn.control``         §4.5, §6.5: computed torque, PD with gravity compensation
``handdyn.trajectory``      quintic / minimum-jerk and SE(3) trajectories, SE(3) tracking errors
``handdyn.grasp_control``   §6.5.1: object tracking with internal-force regulation (methods 1 and 2)
``handdyn.hierarchy``       §6.5.2: robots as objects, attach, controllers in a tree
``handdyn.tendon_control``  §6.5: controllers' torques realised as tendon tensions
``handdyn.mujoco_bridge``   MuJoCo as an independent plant (MJCF from chains, state and force conventions)
``handdyn.systems``         the book's example systems, grasps, fingers and hands, ready to use
==========================  =====================================================================
"""

from __future__ import annotations

from . import errors
from .chain import (
    AnyChain,
    Chain,
    ChainSet,
    body_jacobian,
    body_jacobian_dot,
    forward_kinematics,
    generalized_inertia,
    link_poses,
    place_chain,
    planar_chain,
    rigid_body_parameters,
    spatial_jacobian,
    spatial_jacobian_dot,
)
from .dynamics import (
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
    SolverError,
    UnknownFrameError,
)
from .robots import allegro_hand, allegro_hand_urdf, example_robot_data_dir, finger_edu_urdf, robot_urdf, ur5_urdf
from .screw import (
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
)
from .rigid import RigidBody, body_dynamics, body_forward_dynamics, integrate_pose, kinetic_energy
from .urdf import chain_from_urdf, hand_from_urdf

# --- MLS 6.1 constrained Lagrangian systems (numeric; handdyn.symbolic is imported on demand)
from .constrained import (
    ConstrainedSystem,
    ConstrainedTerms,
    KKTSolution,
    RankDeficientWarning,
    ReducedSystem,
    constrained_accelerations,
    constrained_dynamics,
    constrained_terms,
    constraint_forces,
    constraint_residuals,
    mechanical_energy,
    multipliers,
    project,
    reduce_system,
    reduced_accelerations,
    solve_constrained,
)
from .simulation import SimulationResult, simulate


def __getattr__(name: str) -> object:
    # ``hd.symbolic`` without importing SymPy at ``import handdyn``
    if name == "symbolic":
        import importlib

        return importlib.import_module(".symbolic", __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


# --- MLS 5 contacts and grasps
from .contacts import (
    CONTACT_MODELS,
    Contact,
    FrictionCone,
    cone_margins,
    friction_cone,
    in_friction_cones,
    wrench_basis,
)
from .grasp import (
    GraspProperties,
    contact_frames,
    contact_jacobian,
    grasp_map,
    grasp_properties,
    hand_jacobian_from_chains,
)
from .closure import (
    MARGIN_TOL,
    ForceClosureResult,
    HullResult,
    characteristic_length,
    ferrari_canny,
    force_closure,
    force_closure_hull,
    force_closure_quality,
    primitive_wrenches,
)
from .grasp_forces import (
    ContactForceSolver,
    controllable_internal_forces,
    internal_force_basis,
    max_margin_internal_force,
    optimal_contact_forces,
)


# --- MLS 6.4 tendons
from . import tendons
from .tendons import *


# --- MLS 6.2-6.3 hand dynamics
from .hand import (
    GraspDynamics,
    HandObjectSystem,
    constrained_accelerations_full,
    contact_forces,
    contact_frames_finger,
    contact_frames_object,
    grasp_dynamics,
    grasp_residual,
    hand_jacobian,
    hand_jacobian_dot,
    hand_state_from_object,
    object_acceleration,
    object_dynamics,
    object_wrench,
    split_contact_forces,
)
from .hand_sim import GraspSimulation, full_accelerations, grasp_constraint_residual, simulate_grasp, step_grasp
from .redundant import (
    GraspCoordinates,
    RedundantContactForces,
    RedundantDynamics,
    RedundantTrajectory,
    allowable_motions,
    extended_hand_jacobian,
    grasp_coordinates,
    hand_null_space,
    pinv_dot,
    redundant_acceleration,
    redundant_contact_forces,
    redundant_coordinates,
    redundant_dynamics,
    redundant_velocities,
    simulate_redundant,
)
from .cooperative import (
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


# --- MLS 6.5 control
from .grasp_control import ControlEvent, GraspController
from .control import computed_torque, gain_matrix, pd_gravity_compensation, pd_lyapunov
from .trajectory import (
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
from .mujoco_bridge import (
    EqualityError,
    FingerContacts,
    MujocoPlant,
    PlantState,
    SlipMeter,
    body_acceleration_from_qacc,
    free_joint_from_pose,
    mjcf_chain,
    mjcf_hand,
    mujoco_plant,
    pose_from_free_joint,
    qacc_from_body_acceleration,
)
from .hierarchy import (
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
from .tendon_control import TendonDrive, TendonEvent
from .grasp_mujoco import (
    BoxFingertips,
    GraspRun,
    GraspScene,
    RunEvent,
    SphereFingertips,
    object_trajectory,
    planar_ball_scene,
    planar_box_scene,
    run_grasp,
    trifinger_ball_scene,
    trifinger_box_scene,
)


from . import systems

__version__ = "0.1.0"

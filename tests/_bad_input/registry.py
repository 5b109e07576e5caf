"""The registry of valid calls: for every public callable, how to call it correctly.

An entry builds ``(function, kwargs)`` from the :class:`World` of ready systems; the harness corrupts one keyword at a
time. ``kinds`` states an argument's kind where :func:`infer_kind` would guess wrong (``None``: leave that argument
alone), ``allow`` the documented error class of a corruption that is a singular or infeasible case rather than bad
input. Names that take no user input (result records built by handdyn, constants) are in :data:`EXCEPTIONS` with the
reason, in one place.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

import handdyn as hd

from .world import World

Build = Callable[[World], tuple[Callable[..., Any], dict[str, Any]]]


@dataclass(frozen=True)
class Entry:
    name: str
    build: Build
    kinds: dict[str, str | None] = field(default_factory=dict)
    allow: dict[tuple[str, str], type[BaseException]] = field(default_factory=dict)
    verify: bool = True  # run the valid call once (False for the few that take seconds)


ENTRIES: dict[str, Entry] = {}


def E(name: str, build: Build, **options: Any) -> None:
    assert name not in ENTRIES, name
    ENTRIES[name] = Entry(name, build, **options)


RESULT = "a result record handdyn builds and returns (its fields are outputs, not user input)"
NO_INPUT = "takes no argument"
EXCEPTIONS: dict[str, str] = {
    # result records
    **{n: RESULT for n in (
        "lie.SE3Errors", "constrained.ConstrainedTerms", "constrained.Integration", "constrained.KKTSolution",
        "constrained.SimulationResult", "constrained.symbolic.ChainEquations",
        "constrained.symbolic.ConstrainedEquations",
        "constrained.symbolic.Reduction", "grasp.ForceClosureResult", "grasp.HullResult", "grasp.GraspProperties",
        "hand.GraspDynamics", "hand.GraspSimulation", "hand.HybridDynamics", "hand.RedundantContactForces",
        "hand.RedundantDynamics", "hand.RedundantTrajectory", "hand.GraspCoordinates", "hand.GraspState",
        "tendons.ElasticEquilibrium", "tendons.TendonForceClosure", "control.ControlEvent", "control.TendonEvent",
        "control.hierarchy.NodeForces", "control.hierarchy.NodeTerms", "control.hierarchy.RobotState",
        "mujoco.EqualityError", "mujoco.FingerContacts", "mujoco.GraspRun", "mujoco.PlantState", "mujoco.RunEvent",
        "report.Run", "scene.RunResult", "scene.Scene", "systems.GraspScene", "systems.CooperativeSystem",
        "systems.WritingArm", "systems.BoxGrasp", "chains.PinocchioBinding", "mujoco.MujocoPlant",
        "hand.FingertipPlacement", "hand.JacobianCondition", "shapes.ClosestPoint", "shapes.SurfaceSample",
        "synthesis.DatasetResult", "synthesis.GraspSet", "synthesis.StepTimes", "synthesis.SynthesisHand",
        "synthesis.ValidationResult", "tendons.TendonRemedy",
    )},
    "shapes.Shape": "abstract base class",
    # symbolic records: any SymPy expression is a valid field, and their consumers validate them by name
    "constrained.symbolic.Body": "a frozen record of SymPy expressions (any expression is valid); rigid_body_equations "
                                 "validates each body, naming bodies[i].position/inertia/omega",
    "constrained.symbolic.LagrangianModel": "a NamedTuple of SymPy objects (what systems.*_symbolic return); its "
                                            "numeric() is numeric_system, which is in the registry",
    # no input
    **{n: NO_INPUT for n in (
        "chains.example_robot_data_dir", "chains.finger_edu_urdf", "chains.ur5_urdf", "systems.trifinger_fingers",
        "report.versions", "scene.builtin_scenes", "scene.reference_markdown", "scene.schema",
    )},
    # not functions of input
    "control.hierarchy.Robot": "abstract base class",
    "control.hierarchy.Attached": "built by attach/hand_robot, which are in the registry",
    **{f"systems.{n}": "symbolic models: any SymPy expression (a symbol's name included) is a valid parameter"
       for n in ("four_bar_symbolic", "knife_edge_symbolic", "planar_pendulum_symbolic", "rolling_disk_symbolic",
                 "rs_example_symbolic")},
}


def _w(fn: Callable[..., Any], /, **kw: Any) -> tuple[Callable[..., Any], dict[str, Any]]:
    return fn, kw


# ---------------------------------------------------------------------------------------------------- lie
E("lie.ad", lambda w: _w(hd.lie.ad, xi=w.xi))
E("lie.adjoint", lambda w: _w(hd.lie.adjoint, g=w.g))
E("lie.adjoint_inv", lambda w: _w(hd.lie.adjoint_inv, g=w.g))
E("lie.inv_se3", lambda w: _w(hd.lie.inv_se3, g=w.g))
E("lie.log_se3", lambda w: _w(hd.lie.log_se3, g=w.g))
E("lie.log_so3", lambda w: _w(hd.lie.log_so3, R=w.R), kinds={"R": "se3"})
E("lie.dlog_se3", lambda w: _w(hd.lie.dlog_se3, xi=w.xi))
E("lie.exp_rotation", lambda w: _w(hd.lie.exp_rotation, omega=np.array([0.0, 0.0, 1.0]), theta=np.array(0.3)))
E("lie.exp_se3", lambda w: _w(hd.lie.exp_se3, xi_theta=w.xi))
E("lie.exp_so3", lambda w: _w(hd.lie.exp_so3, w=w.xi[3:].copy()))
E("lie.exp_twist", lambda w: _w(hd.lie.exp_twist, xi=w.xi, theta=np.array(0.4)))
E("lie.hat_se3", lambda w: _w(hd.lie.hat_se3, xi=w.xi))
E("lie.hat_so3", lambda w: _w(hd.lie.hat_so3, w=w.xi[3:].copy()))
E("lie.vee_se3", lambda w: _w(hd.lie.vee_se3, X=hd.lie.hat_se3(w.xi)))
E("lie.vee_so3", lambda w: _w(hd.lie.vee_so3, W=hd.lie.hat_so3(w.xi[3:])))
E("lie.lift_se2", lambda w: _w(hd.lie.lift_se2, g=w.g2), kinds={"g": "se2"})
E("lie.lift_se2_twist", lambda w: _w(hd.lie.lift_se2_twist, V=np.array([0.1, 0.2, 0.3])))
E("lie.unlift_se2", lambda w: _w(hd.lie.unlift_se2, g=hd.lie.lift_se2(w.g2)))
E("lie.make_se3", lambda w: _w(hd.lie.make_se3, R=w.R, p=np.array([0.1, 0.2, 0.3])), kinds={"R": "se3"})
E("lie.min_jerk", lambda w: _w(hd.lie.min_jerk, t=np.array(0.3), T=1.0, q0=np.zeros(2), q1=np.ones(2)))
E("lie.min_jerk_scaling", lambda w: _w(hd.lie.min_jerk_scaling, t=np.array(0.3), T=1.0))
E("lie.quintic", lambda w: _w(hd.lie.quintic, t=np.array(0.3), T=1.0, q0=np.zeros(2), q1=np.ones(2)))
E("lie.prismatic_twist", lambda w: _w(hd.lie.prismatic_twist, axis=np.array([0.0, 0.0, 1.0])))
E("lie.revolute_twist", lambda w: _w(hd.lie.revolute_twist, axis=np.array([0.0, 0.0, 1.0]), point=np.ones(3)))
E("lie.se3_trajectory", lambda w: _w(hd.lie.se3_trajectory, t=np.array(0.3), T=1.0, g0=np.eye(4), g1=w.g))
E("lie.se3_decoupled_trajectory",
  lambda w: _w(hd.lie.se3_decoupled_trajectory, t=np.array(0.3), T=1.0, g0=np.eye(4), g1=w.g))
E("lie.se3_tracking_errors",
  lambda w: _w(hd.lie.se3_tracking_errors, g=w.g, Vb=w.xi, g_d=np.eye(4), Vb_d=np.zeros(6), dVb_d=np.zeros(6)))
E("lie.via_points", lambda w: _w(hd.lie.via_points, t=np.array(0.5), times=np.array([0.0, 1.0, 2.0]),
                                  points=np.array([[0.0], [1.0], [0.5]])), kinds={"points": "matrix"})

# ---------------------------------------------------------------------------------------------------- chains
for _f in ("forward_kinematics", "link_poses", "mass_matrix", "gravity_forces", "potential_energy", "body_jacobian",
           "spatial_jacobian", "mass_matrix_derivatives"):
    E(f"chains.{_f}", lambda w, _f=_f: _w(getattr(hd.chains, _f), chain=w.finger, theta=w.theta))
for _f in ("coriolis_matrix", "dynamics_terms", "kinetic_energy_chain", "mass_matrix_dot", "nonlinear_forces",
           "body_jacobian_dot", "spatial_jacobian_dot"):
    E(f"chains.{_f}", lambda w, _f=_f: _w(getattr(hd.chains, _f), chain=w.finger, theta=w.theta, dtheta=w.dtheta))
E("chains.damping_forces", lambda w: _w(hd.chains.damping_forces, chain=w.finger, dtheta=w.dtheta))
E("chains.inverse_dynamics", lambda w: _w(hd.chains.inverse_dynamics, chain=w.finger, theta=w.theta,
                                          dtheta=w.dtheta, ddtheta=w.dtheta, wrench_tip=np.zeros(6)))
E("chains.forward_dynamics", lambda w: _w(hd.chains.forward_dynamics, chain=w.finger, theta=w.theta,
                                          dtheta=w.dtheta, tau=w.dtheta, wrench_tip=np.zeros(6)))
E("chains.as_chain", lambda w: _w(hd.chains.as_chain, obj=w.finger, name="obj"))
E("chains.Chain", lambda w: _w(hd.Chain, twists=w.finger.twists, g_st0=w.finger.g_st0,
                               link_frames=w.finger.link_frames, link_inertias=w.finger.link_inertias))
E("chains.ChainSet", lambda w: _w(hd.ChainSet, chains=list(w.fingers.chains)))
E("chains.RigidBody", lambda w: _w(hd.RigidBody, mass=0.3, inertia=np.diag([1e-3, 2e-3, 3e-3])))
E("chains.allegro_hand", lambda w: _w(hd.chains.allegro_hand, side="right"), verify=False)
E("chains.allegro_hand_urdf", lambda w: _w(hd.chains.allegro_hand_urdf, side="left"))
E("chains.body_dynamics", lambda w: _w(hd.chains.body_dynamics, body=w.body, g_po=w.g, Vb_po=w.xi))
E("chains.body_forward_dynamics",
  lambda w: _w(hd.chains.body_forward_dynamics, body=w.body, g_po=w.g, Vb_po=w.xi, wrench=np.ones(6)))
E("chains.kinetic_energy", lambda w: _w(hd.chains.kinetic_energy, body=w.body, Vb_po=w.xi))
E("chains.integrate_pose", lambda w: _w(hd.chains.integrate_pose, g_po=w.g, Vb_po=w.xi, h=0.01),
  kinds={"h": "scalar"})
E("chains.generalized_inertia",
  lambda w: _w(hd.chains.generalized_inertia, mass=0.3, inertia=np.diag([1e-3, 2e-3, 3e-3]), com=np.ones(3)))
E("chains.rigid_body_parameters",
  lambda w: _w(hd.chains.rigid_body_parameters, M=hd.chains.generalized_inertia(0.3, np.eye(3) * 1e-3, [0.1, 0, 0])))
E("chains.place_chain", lambda w: _w(hd.chains.place_chain, chain=w.finger, g_pb=w.g))
E("chains.planar_chain",
  lambda w: _w(hd.chains.planar_chain, lengths=np.array([1.0, 0.8]), masses=np.array([1.0, 0.5])),
  kinds={"lengths": "array", "masses": "array"})
E("chains.chain_from_urdf", lambda w: _w(hd.chains.chain_from_urdf, urdf_path=hd.chains.ur5_urdf(), tip="tool0"),
  kinds={"tip": "choice"}, verify=False)
E("chains.hand_from_urdf", lambda w: _w(hd.chains.hand_from_urdf, urdf_path=hd.chains.allegro_hand_urdf(),
                                        tips=list(hd.chains.ALLEGRO_RIGHT_TIPS)), verify=False)
E("chains.load_urdf_model", lambda w: _w(hd.chains.load_urdf_model, urdf_path=hd.chains.ur5_urdf()), verify=False)
E("chains.robot_urdf", lambda w: _w(hd.chains.robot_urdf, relative="ur_description/urdf/ur5_robot.urdf"),
  kinds={"relative": "choice"})

# ---------------------------------------------------------------------------------------------------- constrained
C = hd.constrained
_K_FREE = "int"  # k = 0 constraints is valid (an unconstrained system; the KKT and projection code handle k = 0)
for _f in ("constrained_accelerations", "constrained_dynamics", "constraint_forces", "multipliers"):
    E(f"constrained.{_f}", lambda w, _f=_f: _w(getattr(C, _f), system=w.pendulum, q=w.q, dq=w.dq, F=np.zeros(2)))
for _f in ("constrained_terms", "constraint_residuals", "mechanical_energy"):
    E(f"constrained.{_f}", lambda w, _f=_f: _w(getattr(C, _f), system=w.pendulum, q=w.q, dq=w.dq))
E("constrained.project", lambda w: _w(C.project, system=w.pendulum, q=w.q * 1.01, dq=w.dq, tol=1e-12, max_iter=20),
  kinds={"max_iter": "count"})
E("constrained.simulate", lambda w: _w(C.simulate, system=w.pendulum, q0=w.q, dq0=w.dq, t_final=0.05,
                                       method="DOP853"))
E("constrained.reduce_system", lambda w: _w(C.reduce_system, system=hd.systems.knife_edge(), independent=[0, 2]),
  kinds={"independent": "array"})
E("constrained.reduced_accelerations",
  lambda w: _w(C.reduced_accelerations, system=w.reduced, q=np.zeros(3), dq1=np.array([0.1, 0.2])))
E("constrained.solve_constrained", lambda w: _w(C.solve_constrained, M=np.diag([2.0, 1.0]), A=np.array([[1.0, 1.0]]),
                                                rhs=np.array([1.0, 0.0]), Adot_dq=np.zeros(1)))
E("constrained.integrate", lambda w: _w(C.integrate, f=lambda t, y: -y, y0=np.ones(2), t_eval=np.array([0.0, 0.1]),
                                        method="RK45"),
  # y0's length is free (f decides it): a longer or shorter y0 is valid input, so "matrix" (no shape corruption)
  kinds={"f": "callable", "t_eval": "vector", "y0": "matrix"})
E("constrained.ConstrainedSystem",
  lambda w: _w(C.ConstrainedSystem, mass=w.pendulum.mass, coriolis=w.pendulum.coriolis, forces=w.pendulum.forces,
               constraint=w.pendulum.constraint, constraint_dot=w.pendulum.constraint_dot, n=2, k=1),
  kinds={**{k: "callable" for k in ("mass", "coriolis", "forces", "constraint", "constraint_dot")}, "k": _K_FREE})
E("constrained.ReducedSystem",
  lambda w: _w(C.ReducedSystem, mass=w.reduced.mass, bias=w.reduced.bias, velocity_map=w.reduced.velocity_map,
               independent=(0, 2), n=3),
  kinds={"mass": "callable", "bias": "callable", "velocity_map": "callable", "independent": "array"})

# ---------------------------------------------------------------------------------------------------- grasp
G = hd.grasp
E("grasp.Contact", lambda w: _w(G.Contact, g_oc=w.g, model="soft", mu=0.5, gamma=0.01),
  kinds={"model": "choice", "mu": "positive", "gamma": "positive"})
E("grasp.FrictionCone", lambda w: _w(G.FrictionCone, model="soft", mu=0.5, gamma=0.01),
  kinds={"model": "choice", "mu": "positive", "gamma": "positive"})
E("grasp.as_contacts", lambda w: _w(G.as_contacts, contacts=list(w.contacts)))
E("grasp.characteristic_length", lambda w: _w(G.characteristic_length, contacts=w.contacts))
E("grasp.cone_margins", lambda w: _w(G.cone_margins, contacts=w.contacts, f=G.max_margin_internal_force(w.contacts)[0]))
E("grasp.in_friction_cones", lambda w: _w(G.in_friction_cones, contacts=w.contacts,
                                          f=G.max_margin_internal_force(w.contacts)[0]))
E("grasp.contact_frames", lambda w: _w(G.contact_frames, g_po=w.g, contacts=w.contacts))
E("grasp.contact_jacobian", lambda w: _w(G.contact_jacobian, chain=w.finger, theta=w.theta,
                                         g_pc=hd.forward_kinematics(w.finger, w.theta), contact=w.contacts[0]))
E("grasp.controllable_internal_forces",
  lambda w: _w(G.controllable_internal_forces, G=w.scara.G, J_h=w.scara.J_h()), kinds={"J_h": "matrix"})
E("grasp.grasp_properties", lambda w: _w(G.grasp_properties, G=w.scara.G, J_h=w.scara.J_h()), kinds={"J_h": "matrix"})
E("grasp.internal_force_basis", lambda w: _w(G.internal_force_basis, G=w.grasp.G), kinds={"G": "matrix"})
E("grasp.ferrari_canny", lambda w: _w(G.ferrari_canny, contacts=w.contacts, k=8, norm="L1"))
E("grasp.force_closure", lambda w: _w(G.force_closure, contacts=w.contacts))
E("grasp.force_closure_hull", lambda w: _w(G.force_closure_hull, contacts=w.contacts, k=8))
E("grasp.force_closure_quality", lambda w: _w(G.force_closure_quality, g_oc=np.array([c.g_oc for c in w.contacts]),
                                              model="soft", mu=0.6, gamma=0.005),
  kinds={"g_oc": "se3", "model": "choice", "mu": "positive", "gamma": "positive"})
E("grasp.friction_cone", lambda w: _w(G.friction_cone, contact=w.contacts[0]))
E("grasp.grasp_map", lambda w: _w(G.grasp_map, contacts=w.contacts))
E("grasp.hand_jacobian_from_chains",
  lambda w: _w(G.hand_jacobian_from_chains, chains=list(w.scara.fingers), thetas=list(w.scara.theta),
               g_pcs=w.scara.g_pcs, contacts=w.scara.contacts),
  kinds={"g_pcs": "se3", "thetas": None, "chains": "counted_models", "contacts": "counted_models"})
E("grasp.max_margin_internal_force", lambda w: _w(G.max_margin_internal_force, contacts=w.contacts))
E("grasp.optimal_contact_forces", lambda w: _w(G.optimal_contact_forces, contacts=w.contacts,
                                               F_o=w.grasp.gravity_wrench(), objective="min_norm"))
E("grasp.primitive_wrenches", lambda w: _w(G.primitive_wrenches, contacts=w.contacts, k=8))
E("grasp.wrench_basis", lambda w: _w(G.wrench_basis, contact="soft"), kinds={"contact": "choice"})
E("grasp.ContactForceSolver", lambda w: _w(G.ContactForceSolver, contacts=w.contacts, objective="min_norm"))
E("grasp.ContactForceSolver.solve",
  lambda w: _w(G.ContactForceSolver(w.contacts).solve, F_o=w.grasp.gravity_wrench()))
E("grasp.WarmConeQP", lambda w: _w(G.WarmConeQP, contacts=w.contacts, row_offsets=[0, 4, 8, 12], max_normal=None,
                                   fallback=None), kinds={"row_offsets": "array", "max_normal": None, "fallback": None})

# ---------------------------------------------------------------------------------------------------- hand
H = hd.hand
_TG = {"hand", "theta", "g_po"}
for _f in ("allowable_motions", "grasp_constraint_residual", "grasp_residual", "hand_null_space", "grasp_coordinates",
           "extended_hand_jacobian", "hand_jacobian"):
    E(f"hand.{_f}", lambda w, _f=_f: _w(getattr(H, _f), hand=w.hand, theta=w.th, g_po=w.g_po))
for _f in ("object_dynamics", "grasp_dynamics", "hand_state_from_object"):
    E(f"hand.{_f}", lambda w, _f=_f: _w(getattr(H, _f), hand=w.hand, theta=w.th, g_po=w.g_po, Vb_po=w.V0))
for _f in ("contact_forces", "object_acceleration"):
    E(f"hand.{_f}", lambda w, _f=_f: _w(getattr(H, _f), hand=w.hand, theta=w.th, g_po=w.g_po, Vb_po=w.V0, tau=w.tau))
E("hand.contact_frames_finger", lambda w: _w(H.contact_frames_finger, hand=w.hand, theta=w.th))
E("hand.contact_frames_object", lambda w: _w(H.contact_frames_object, hand=w.hand, g_po=w.g_po))
E("hand.jacobian_condition", lambda w: _w(H.jacobian_condition, hand=w.hand,
                                          J_h=H.hand_jacobian(w.hand, w.th, w.g_po)))
E("hand.hand_jacobian_dot", lambda w: _w(H.hand_jacobian_dot, hand=w.hand, theta=w.th, dtheta=w.dth, g_po=w.g_po,
                                         Vb_po=w.V0))
E("hand.full_accelerations", lambda w: _w(H.full_accelerations, hand=w.hand, theta=w.th, dtheta=w.dth, g_po=w.g_po,
                                          Vb_po=w.V0, tau=w.tau))
E("hand.step_grasp", lambda w: _w(H.step_grasp, hand=w.hand, theta=w.th, dtheta=w.dth, g_po=w.g_po, Vb_po=w.V0,
                                  tau=w.tau, dt=1e-3))
E("hand.object_wrench", lambda w: _w(H.object_wrench, hand=w.hand, theta=w.th, tau=w.tau, g_po=w.g_po))
E("hand.split_contact_forces", lambda w: _w(H.split_contact_forces, hand=w.hand, f=np.ones(9)))
E("hand.squeeze_forces", lambda w: _w(H.squeeze_forces, hand=hd.systems.two_arm_lift().hand, squeeze=1.0, twist=0.0),
  kinds={"squeeze": "scalar", "twist": "scalar"})
E("hand.internal_wrench_forces", lambda w: _w(H.internal_wrench_forces, hand=hd.systems.two_arm_lift().hand,
                                              W=np.ones(6)))
E("hand.grasp_state", lambda w: _w(H.grasp_state, hand=w.hand, g_oc=w.hand.g_oc, g_tc=w.hand.g_tc),
  kinds={"g_oc": "se3", "g_tc": "se3"})
E("hand.HandObjectSystem", lambda w: _w(H.HandObjectSystem, fingers=w.hand.fingers, contacts=list(w.hand.contacts),
                                        mass=0.08, inertia=np.eye(3) * 1e-4), kinds={"inertia": "spd"})
E("hand.HandObjectSystem.grasp_state", lambda w: _w(w.hand.grasp_state, g_oc=w.hand.g_oc), kinds={"g_oc": "se3"})
E("hand.pinv_dot", lambda w: _w(H.pinv_dot, A=np.array([[1.0, 2.0, 0.0], [0.0, 1.0, 1.0]]), dA=np.ones((2, 3))),
  kinds={"A": "matrix"})
E("hand.PlaneConstraint", lambda w: _w(H.PlaneConstraint, point=np.zeros(3), normal=np.array([0.0, 0.0, 1.0])))
E("hand.hybrid_dynamics", lambda w: _w(H.hybrid_dynamics, chain=w.writer.chain, theta=w.writer.theta,
                                       dtheta=np.zeros(3), surface=w.writer.surface))
E("hand.hybrid_accelerations", lambda w: _w(H.hybrid_accelerations, chain=w.writer.chain, theta=w.writer.theta,
                                            dtheta=np.zeros(3), surface=w.writer.surface, tau=np.zeros(3)))
E("hand.hybrid_torques", lambda w: _w(H.hybrid_torques, chain=w.writer.chain, theta=w.writer.theta,
                                      dtheta=np.zeros(3), surface=w.writer.surface, ddx_free=np.zeros(2), force=1.0),
  kinds={"force": "scalar"})
E("hand.plane_constraint_system",
  lambda w: _w(H.plane_constraint_system, chain=w.writer.chain, surface=w.writer.surface))
E("hand.simulate_grasp", lambda w: _w(H.simulate_grasp, hand=w.hand, theta0=w.th, g_po0=w.g_po, Vb_po0=w.V0,
                                      t_final=0.002, torques=w.tau, integrator="rk4", dt=1e-3),
  kinds={"integrator": "choice"})
E("hand.rigid_grasp", lambda w: _w(H.rigid_grasp, arms=list(w.fingers.chains), theta=np.zeros(8), mass=1.0,
                                   inertia=np.eye(3) * 0.01), kinds={"inertia": "spd", "arms": "counted_models"})

# redundant hands (MLS 6.3): the Allegro hand with four point contacts
for _f in ("redundant_velocities", "redundant_dynamics"):
    E(f"hand.{_f}", lambda w, _f=_f: (lambda h, th, g, ww, vn: _w(getattr(H, _f), hand=h, theta=th, g_po=g, w=ww,
                                                                  v_N=vn))(*w.allegro4))
for _f in ("redundant_acceleration", "redundant_contact_forces"):
    E(f"hand.{_f}", lambda w, _f=_f: (lambda h, th, g, ww, vn: _w(getattr(H, _f), hand=h, theta=th, g_po=g, w=ww,
                                                                  v_N=vn, tau=np.zeros(16)))(*w.allegro4))
E("hand.redundant_coordinates", lambda w: (lambda h, th, g, ww, vn: _w(
    H.redundant_coordinates, hand=h, theta=th, g_po=g, dtheta=np.zeros(16), Vb_po=np.zeros(6)))(*w.allegro4))
E("hand.simulate_redundant", lambda w: (lambda h, th, g, ww, vn: _w(
    H.simulate_redundant, hand=h, theta0=th, g_po0=g, w0=ww, v_N0=vn, t_final=0.002, dt=1e-3))(*w.allegro4),
  kinds={"t_final": "positive", "dt": "positive"})
E("hand.hand_jacobian_condition", lambda w: _w(H.hand_jacobian_condition, hand=w.hand, theta=w.th, g_po=w.g_po))
E("hand.joint_limits", lambda w: _w(H.joint_limits, fingers=w.fingers))
E("hand.fingertip_ik", lambda w: _w(
    H.fingertip_ik, fingers=w.fingers, targets=hd.forward_kinematics(w.fingers, np.full(8, 0.3))[..., :3, 3],
    theta0=np.full(8, 0.2), n_starts=1), kinds={"n_starts": "count"})

# ---------------------------------------------------------------------------------------------------- tendons
T = hd.tendons
_th2 = np.array([0.3, 0.4])
_f4 = np.array([10.0, 12.0, 11.0, 9.0])
E("tendons.tendon_extensions", lambda w: _w(T.tendon_extensions, net=w.tfinger.network, theta=_th2))
E("tendons.tendon_velocities", lambda w: _w(T.tendon_velocities, net=w.tfinger.network, theta=_th2, dtheta=_th2))
E("tendons.tendon_torques", lambda w: _w(T.tendon_torques, net=w.tfinger.network, theta=_th2, f=_f4))
E("tendons.coupling_matrix", lambda w: _w(T.coupling_matrix, net=w.tfinger.network, theta=_th2))
E("tendons.coupling_matrix_derivative",
  lambda w: _w(T.coupling_matrix_derivative, net=w.tfinger.network, theta=_th2))
E("tendons.classify_tendon_network", lambda w: _w(T.classify_tendon_network, net=w.tfinger.network, theta=_th2))
E("tendons.tendon_force_closure", lambda w: _w(T.tendon_force_closure, net=w.tfinger.network, theta=_th2))
E("tendons.tendon_tensions", lambda w: _w(T.tendon_tensions, net=w.tfinger.network, theta=_th2,
                                          tau=np.array([0.01, 0.02]), f_min=1.0), kinds={"f_min": "nonnegative"})
E("tendons.tendon_remedies", lambda w: _w(T.tendon_remedies, net=w.tfinger.network, theta=_th2,
                                          tau=np.array([0.01, 0.02]), f_min=1.0), kinds={"f_min": "nonnegative"})
E("tendons.tendon_forward_dynamics", lambda w: _w(T.tendon_forward_dynamics, chain=w.tfinger.chain,
                                                  net=w.tfinger.network, theta=_th2, dtheta=_th2, f=_f4))
E("tendons.tendon_stiffness_torque", lambda w: _w(T.tendon_stiffness_torque, net=w.efinger.network, theta=_th2))
E("tendons.elastic_tensions", lambda w: _w(T.elastic_tensions, net=w.efinger.network, theta=_th2,
                                           e=np.full(4, 1e-3)))
E("tendons.joint_stiffness", lambda w: _w(T.joint_stiffness, net=w.efinger.network, theta=_th2, e=np.full(4, 1e-3)))
E("tendons.elastic_coupling_matrix", lambda w: _w(T.elastic_coupling_matrix, net=w.efinger.network, theta=_th2))
E("tendons.elastic_extensions", lambda w: _w(T.elastic_extensions, net=w.efinger.network, theta=_th2,
                                             tau=np.array([0.01, 0.02]), f_min=1.0), kinds={"f_min": "nonnegative"})
E("tendons.elastic_equilibrium", lambda w: _w(T.elastic_equilibrium, net=w.efinger.network,
                                              e=T.elastic_extensions(w.efinger.network, _th2, np.zeros(2), f_min=1.0)))
E("tendons.elastic_forward_dynamics", lambda w: _w(T.elastic_forward_dynamics, chain=w.efinger.chain,
                                                   net=w.efinger.network, theta=_th2, dtheta=_th2,
                                                   e=np.full(4, 1e-3)))
E("tendons.fewest_tendons", lambda w: _w(T.fewest_tendons, n_joints=3))
E("tendons.tension_bounds", lambda w: _w(T.tension_bounds, f_min=1.0, f_max=np.full(4, 50.0), p=4),
  kinds={"f_min": "nonnegative", "p": "count", "f_max": "upper_bound"})
# the number of joints is free (the radii's length sets it): "matrix", no shape corruption
E("tendons.n_plus_one_network", lambda w: _w(T.n_plus_one_network, radii=np.array([0.01, 0.008])),
  kinds={"radii": "matrix"})
E("tendons.two_n_network", lambda w: _w(T.two_n_network, flexor_radii=np.array([0.01, 0.008])),
  kinds={"flexor_radii": "matrix"})
E("tendons.TendonFinger", lambda w: _w(T.TendonFinger, chain=w.tfinger.chain, network=w.tfinger.network))
E("tendons.TendonNetwork.from_pulleys",
  lambda w: _w(T.TendonNetwork.from_pulleys, radii=np.array([[0.01, 0.0], [-0.01, 0.0], [0.0, 0.01], [0.0, -0.01]])),
  kinds={"radii": "matrix"})  # (p, n) both free

# ---------------------------------------------------------------------------------------------------- control
K = hd.control
_ch = "finger"
E("control.computed_torque", lambda w: _w(K.computed_torque, chain=w.finger, theta=w.theta, dtheta=w.dtheta,
                                          theta_d=w.theta, dtheta_d=w.dtheta, ddtheta_d=w.dtheta, Kp=10.0, Kv=5.0),
  kinds={"Kp": "positive", "Kv": "positive"})
E("control.pd_gravity_compensation",
  lambda w: _w(K.pd_gravity_compensation, chain=w.finger, theta=w.theta, dtheta=w.dtheta, theta_d=w.theta, Kp=10.0,
               Kv=5.0), kinds={"Kp": "positive", "Kv": "positive"})
E("control.pd_lyapunov", lambda w: _w(K.pd_lyapunov, chain=w.finger, theta=w.theta, dtheta=w.dtheta, theta_d=w.theta,
                                      Kp=10.0), kinds={"Kp": "positive"})
E("control.gain_matrix", lambda w: _w(K.gain_matrix, K=np.array([1.0, 2.0]), n=2), kinds={"n": "count"})
E("control.GraspController", lambda w: _w(K.GraspController, hand=w.hand, Kp=10.0, Kv=5.0, margin=0.1),
  kinds={"Kp": "positive", "Kv": "positive", "margin": "nonnegative"})
E("control.GraspController.torques",
  lambda w: _w(w.controller.torques, theta=w.th, dtheta=w.dth, g_po=w.g_po, Vb_po=w.V0, g_d=w.g_po, Vb_d=w.V0,
               dVb_d=w.V0))
E("control.TendonDrive", lambda w: _w(K.TendonDrive, network=w.tfinger.network, f_min=1.0),
  kinds={"f_min": "nonnegative"})
E("control.TendonDrive.tensions", lambda w: _w(K.TendonDrive(w.tfinger.network, 1.0).tensions, theta=_th2,
                                               tau=np.array([0.01, 0.02])))
E("control.TendonDrive.torques", lambda w: _w(K.TendonDrive(w.tfinger.network, 1.0).torques, theta=_th2, f=_f4))

# ---------------------------------------------------------------------------------------------------- hierarchy
Y = hd.control.hierarchy


def _hand_state(w: World) -> Any:
    return Y.hand_robot(w.hand).state_up([(w.th, w.dth), None])


E("control.hierarchy.ChainRobot", lambda w: _w(Y.ChainRobot, chain=w.finger))
E("control.hierarchy.BodyRobot", lambda w: _w(Y.BodyRobot, body=w.body))
E("control.hierarchy.Coordinates", lambda w: _w(Y.Coordinates, dim=3))
E("control.hierarchy.Stack", lambda w: _w(Y.Stack, robots=[Y.ChainRobot(c) for c in w.fingers.chains]))
E("control.hierarchy.TendonRobot", lambda w: _w(Y.TendonRobot, finger=w.tfinger, f_min=1.0),
  kinds={"f_min": "nonnegative"})
E("control.hierarchy.as_robot", lambda w: _w(Y.as_robot, obj=w.finger), kinds={"obj": "any_model"})
E("control.hierarchy.hand_robot", lambda w: _w(Y.hand_robot, hand=w.hand))
E("control.hierarchy.constraint_map", lambda w: _w(Y.constraint_map, J=np.array([[2.0, 0.0], [0.0, 1.0]]),
                                                  G=np.array([[1.0, 0.5]])))
E("control.hierarchy.attach_terms",
  lambda w: _w(Y.attach_terms, fingers=(np.eye(2), np.zeros((2, 2)), np.zeros(2)),
               payload=(np.eye(1), np.zeros((1, 1)), np.zeros(1)), X=np.ones((2, 1)), dX=np.zeros((2, 1))),
  kinds={"fingers": None, "payload": None, "X": "matrix", "dX": "matrix"})
E("control.hierarchy.node_computed_torque",
  lambda w: _w(Y.node_computed_torque, state=_hand_state(w), x_d=w.g_po, v_d=w.V0, a_d=w.V0, Kp=10.0, Kv=5.0),
  kinds={"state": "model", "Kp": "positive", "Kv": "positive"})
E("control.hierarchy.node_pd_gravity",
  lambda w: _w(Y.node_pd_gravity, state=_hand_state(w), x_d=w.g_po, Kp=10.0, Kv=5.0),
  kinds={"state": "model", "Kp": "positive", "Kv": "positive"})
E("control.hierarchy.ComputedTorqueLaw",
  lambda w: _w(Y.ComputedTorqueLaw, reference=(w.g_po, w.V0, w.V0), Kp=10.0, Kv=5.0),
  kinds={"reference": None, "Kp": "positive", "Kv": "positive"})
E("control.hierarchy.PDGravityLaw", lambda w: _w(Y.PDGravityLaw, reference=(w.g_po, w.V0, w.V0), Kp=10.0, Kv=5.0),
  kinds={"reference": None, "Kp": "positive", "Kv": "positive"})
E("control.hierarchy.attach", lambda w: _w(Y.attach, robots=[Y.BodyRobot(w.body), Y.BodyRobot(w.body)],
                                           G=hd.adjoint(w.g).T, J=np.eye(6)), kinds={"G": "array", "J": "array"})
E("control.hierarchy.HierarchicalController", lambda w: _w(Y.HierarchicalController, robot=Y.hand_robot(w.hand)))

# ---------------------------------------------------------------------------------------------------- mujoco
J = hd.mujoco
# fingers: a Chain, a ChainSet or a list of chains are all valid, so no "other model" corruption
E("mujoco.mujoco_plant", lambda w: _w(J.mujoco_plant, fingers=w.fingers, theta=np.zeros(8)), verify=False,
  kinds={"fingers": "any_model"})
E("mujoco.MujocoPlant.set_state", lambda w: _w(w.scene.plant.set_state, theta=w.scene.theta0,
                                               dtheta=np.zeros(len(w.scene.theta0)), g_po=w.scene.g_po0),
  kinds={"g_po": "se3"})
E("mujoco.MujocoPlant.set_torques", lambda w: _w(w.scene.plant.set_torques, tau=np.zeros(len(w.scene.theta0))))
E("mujoco.MujocoPlant.set_object_wrench", lambda w: _w(w.scene.plant.set_object_wrench, F=np.zeros(3)))
E("mujoco.MujocoPlant.step", lambda w: _w(w.scene.plant.step, nstep=1), kinds={"nstep": "count"})
E("mujoco.SlipMeter", lambda w: _w(J.SlipMeter, plant=w.scene.plant))
E("mujoco.SphereFingertips", lambda w: _w(J.SphereFingertips, radius=0.03, radii=np.full(2, 0.008), planar=True),
  kinds={"radius": "positive", "radii": "matrix"})  # radii's length is the number of fingers (free)
E("mujoco.SphereFingertips.frames", lambda w: _w(w.scene.tips.frames, fingers=w.scene.hand.fingers,
                                                 theta=w.scene.theta0, g_po=w.scene.g_po0), kinds={"g_po": "se3"})
E("mujoco.BoxFingertips", lambda w: _w(J.BoxFingertips, half_extents=np.array([0.03, 0.02, 0.02]),
                                       faces=["+x", "-x"], radii=np.full(2, 0.01)),
  kinds={"faces": None, "half_extents": "matrix"})  # (2,) is a valid planar box, (3,) a spatial one
E("mujoco.body_acceleration_from_qacc",
  lambda w: _w(J.body_acceleration_from_qacc, qpos=np.r_[0.1, 0.2, 0.3, 1.0, 0, 0, 0], qvel=np.ones(6),
               qacc=np.ones(6)))
E("mujoco.qacc_from_body_acceleration",
  lambda w: _w(J.qacc_from_body_acceleration, qpos=np.r_[0.1, 0.2, 0.3, 1.0, 0, 0, 0], Vb=np.ones(6), dVb=np.ones(6)))
E("mujoco.free_joint_from_pose", lambda w: _w(J.free_joint_from_pose, g_wo=w.g, Vb=w.xi))
E("mujoco.pose_from_free_joint", lambda w: _w(J.pose_from_free_joint, qpos=np.r_[0.1, 0.2, 0.3, 1.0, 0, 0, 0],
                                              qvel=np.ones(6)))
E("mujoco.quat_to_rotation", lambda w: _w(J.quat_to_rotation, q=np.array([1.0, 0.0, 0.0, 0.0])))
E("mujoco.rotation_to_quat", lambda w: _w(J.rotation_to_quat, R=w.R), kinds={"R": "se3"})
E("mujoco.mjcf_chain", lambda w: _w(J.mjcf_chain, chain=w.finger, prefix="f0"), kinds={"prefix": None})
E("mujoco.mjcf_hand", lambda w: _w(J.mjcf_hand, fingers=w.fingers), kinds={"fingers": "any_model"})
E("mujoco.object_trajectory", lambda w: _w(J.object_trajectory, g0=w.g, T=1.0, displacement=np.array([0.0, 0, 0.01])))

# ---------------------------------------------------------------------------------------------------- systems
S = hd.systems
for _f, _kw in (("four_bar", {"g": 9.81}), ("knife_edge", {"m": 1.0, "inertia": 0.1}),
                ("planar_pendulum", {"m": 1.0, "l": 1.0, "g": 9.81}), ("rolling_disk", {"m": 1.0, "radius": 1.0}),
                ("planar_two_finger_grasp", {"width": 0.06, "mu": 0.5, "mass": 0.1}),
                ("scara_two_finger_grasp", {"mu": 0.5, "mass": 0.15}),
                ("three_soft_finger_grasp", {"mu": 0.6, "mass": 0.2}),
                ("scara_finger", {"height": 0.02}), ("planar_writer", {"table": -0.3}),
                ("robot_with_tool", {"mass": 0.8}), ("two_arm_lift", {"separation": 1.2, "mass": 2.0}),
                ("allegro_grasp", {"mass": 0.2, "mu": 1.0}), ("trifinger_grasp", {"mass": 0.08, "radius": 0.06}),
                ("planar_tendon_finger", {"R1": 0.008}), ("elastic_tendon_finger", {"r11": 0.008})):
    E(f"systems.{_f}", lambda w, _f=_f, _kw=_kw: _w(getattr(S, _f), **_kw),
      kinds={k: ("scalar" if k in ("g", "table") else "positive") for k in _kw})
for _f in ("planar_ball_scene", "planar_box_scene", "trifinger_ball_scene", "trifinger_box_scene"):
    E(f"systems.{_f}", lambda w, _f=_f: _w(getattr(S, _f), mass=0.1, mu=1.0), kinds={"mass": "positive",
                                                                                     "mu": "positive"}, verify=False)
E("systems.rs_example", lambda w: _w(S.rs_example, masses=np.ones(3)))
E("systems.random_grasp_frames", lambda w: _w(S.random_grasp_frames, rng=np.random.default_rng(0), n=3, k=4),
  kinds={"n": "count", "k": "count", "rng": "model"})
E("systems.off_axis_extension", lambda w: _w(S.off_axis_extension, theta=np.array(0.3), a=0.006, b=0.01),
  kinds={"a": "positive", "b": "positive"})
for _f in ("FourBar", "KnifeEdge", "PlanarPendulum", "RollingDisk"):
    E(f"systems.{_f}", lambda w, _f=_f: _w(getattr(S, _f), mass=w.pendulum.mass, coriolis=w.pendulum.coriolis,
                                           forces=w.pendulum.forces, constraint=w.pendulum.constraint,
                                           constraint_dot=w.pendulum.constraint_dot, n=2, k=1),
      kinds={**{k: "callable" for k in ("mass", "coriolis", "forces", "constraint", "constraint_dot")}, "k": _K_FREE},
      verify=False)

# ---------------------------------------------------------------------------------------------------- report, scene
R = hd.report
E("report.force_vectors", lambda w: _w(R.force_vectors, f=np.ones(7), g_pc=np.stack([w.g, w.g]),
                                       models=["point", "soft"]), kinds={"g_pc": "se3", "models": None})
E("report.finger_points", lambda w: _w(R.finger_points, fingers=w.fingers, theta=np.zeros(8)))
E("report.grasp_frame", lambda w: _w(R.grasp_frame, hand=w.hand, theta=w.th, g_po=w.g_po))
E("report.hand_energy", lambda w: _w(R.hand_energy, hand=w.hand, theta=w.th, dtheta=w.dth, g_po=w.g_po, Vb_po=w.V0))
E("report.read_run", lambda w: _w(R.read_run, run_dir=hd.scene.scene_path("pendulum").parent),
  kinds={"run_dir": "path"}, verify=False)
E("report.report_html", lambda w: _w(R.report_html, run=hd.scene.scene_path("pendulum").parent),
  kinds={"run": "path"}, verify=False)
E("report.write_report", lambda w: _w(R.write_report, run_dir=hd.scene.scene_path("pendulum").parent),
  kinds={"run_dir": "path"}, verify=False)
E("report.flatten_series", lambda w: _w(R.flatten_series, series={"t": np.arange(3.0), "theta": np.ones((3, 2))}),
  kinds={"series": "model"})
E("report.geometry_from_hand", lambda w: _w(R.geometry_from_hand, hand=w.hand,
                                            object_geometry={"shape": "sphere", "radius": 0.06}, tip_radius=0.01),
  kinds={"object_geometry": "model", "tip_radius": "nonnegative"})
SC = hd.scene
E("scene.load_scene", lambda w: _w(SC.load_scene, path=SC.scene_path("pendulum")), kinds={"path": "path"})
E("scene.scene_path", lambda w: _w(SC.scene_path, name_or_path="pendulum"), kinds={"name_or_path": "choice"})
E("scene.derive", lambda w: _w(SC.derive, scene="pendulum", fmt="latex"), kinds={"scene": "choice"}, verify=False)
E("scene.analyze", lambda w: _w(SC.analyze, scene=SC.load_scene(SC.scene_path("pendulum"))),
  kinds={"scene": "model"}, verify=False)
E("scene.simulate_scene", lambda w: _w(SC.simulate_scene, scene=SC.load_scene(SC.scene_path("pendulum")),
                                       duration=0.01), kinds={"scene": "model", "duration": "positive"}, verify=False)

E("scene.format_analysis", lambda w: _w(SC.format_analysis, result=SC.analyze(SC.load_scene("pendulum"))),
  kinds={"result": "model"})
E("scene.has_problems", lambda w: _w(SC.has_problems, result=SC.analyze(SC.load_scene("pendulum"))),
  kinds={"result": "model"})
E("scene.scene_from_dict", lambda w: _w(SC.scene_from_dict, raw=__import__("tomllib").loads(
    SC.scene_path("pendulum").read_text(encoding="utf-8"))), kinds={"raw": "model"})

_RANK = hd.errors.RankDeficientError
E("constrained.symbolic.multipliers",
  lambda w: (lambda m: _w(hd.constrained.symbolic.multipliers, L=m.L, q=m.q, dq=m.dq, A=m.A))(
      hd.systems.planar_pendulum_symbolic()),
  kinds={"A": "sym_A", "L": None, "q": None, "dq": None},
  allow={("A", "dependent_rows"): _RANK, ("A", "zero_rows"): _RANK})

# any SymPy expression is a valid Lagrangian (a symbol's name too): L is left alone; q and dq are lists of symbols
_SYM_Q = {"L": None, "q": "counted_models", "dq": "counted_models"}
for _f in ("energy_function", "lagrange_equations"):
    E(f"constrained.symbolic.{_f}", lambda w, _f=_f: (lambda m: _w(getattr(hd.constrained.symbolic, _f), L=m.L, q=m.q,
                                                                   dq=m.dq))(hd.systems.planar_pendulum_symbolic()),
      kinds=_SYM_Q)

# ---------------------------------------------------------------------------------------------------- shapes
SH = hd.shapes
E("shapes.Sphere", lambda w: _w(SH.Sphere, radius=0.03), kinds={"radius": "scalar"})
E("shapes.Box", lambda w: _w(SH.Box, size=np.array([0.04, 0.05, 0.06])))
E("shapes.Cylinder", lambda w: _w(SH.Cylinder, radius=0.03, height=0.1), kinds={"radius": "scalar",
                                                                               "height": "scalar"})
E("shapes.Capsule", lambda w: _w(SH.Capsule, radius=0.03, height=0.1), kinds={"radius": "scalar",
                                                                             "height": "scalar"})
E("grasp.contact_frame", lambda w: _w(G.contact_frame, point=np.array([0.0, 0.0, 0.03]),
                                      normal=np.array([0.0, 0.0, -1.0])))

_TET_V = 0.05 * np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
_TET_F = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])  # outward-facing (counter-clockwise from outside)
E("shapes.Mesh", lambda w: _w(SH.Mesh, vertices=_TET_V, faces=_TET_F), kinds={"faces": "array"})
E("tendons.TendonNetwork", lambda w: (lambda n: _w(T.TendonNetwork, h=n.h_fn, jacobian=n.jacobian_fn, n_joints=2,
                                                   n_tendons=3))(T.n_plus_one_network([0.01, 0.008])),
  kinds={"h": "callable", "jacobian": "callable", "n_joints": "count", "n_tendons": "count"})
E("report.contact_dimensions", lambda w: _w(R.contact_dimensions, models=["point", "soft"]),
  kinds={"models": "models"})

# ---------------------------------------------------------------------------------------------------- not yet written
#: public callables whose valid call is not written yet: each fails the harness's coverage test once removed from here.
#: The list is the work left for issue 13 (owners of new subpackages add their entries in this file).
PENDING: dict[str, str] = {n: "valid call not written yet (issue 13 follow-up)" for n in (
    # landed with issues 11 and 14 after the harness was written
    "synthesis.validate_grasps",
    "scene.write_best_grasp_scene",
)}

#: modules walked for ``__all__`` that are not library API
MODULE_EXCLUSIONS: dict[str, str] = {
    "handdyn.cli": "the command line (tests/test_cli.py checks its messages)",
    "handdyn.demos": "the product layer behind `handdyn demo` (no arguments but the demo's name)",
    "handdyn.errors": "the exception classes",
}
for _m in ("constrained", "control", "demos", "foundation", "grasp", "hand", "report", "tendon"):
    MODULE_EXCLUSIONS[f"handdyn.demos.{_m}"] = MODULE_EXCLUSIONS["handdyn.demos"]


# ---------------------------------------------------------------------------------------------------- synthesis
Z = hd.synthesis
_PTS = np.array([[0.03, 0.0, 0.0], [-0.03, 0.0, 0.0]])
E("synthesis.shard_seeds", lambda w: _w(Z.shard_seeds, seed=0, count=3), kinds={"seed": "int", "count": "count"})
E("synthesis.planar_two_finger", lambda w: _w(Z.planar_two_finger, link_lengths=np.array([0.1, 0.08]), spacing=0.12,
                                               tip_radius=0.01),
  kinds={"spacing": "positive", "tip_radius": "positive"})
E("synthesis.trifinger", lambda w: _w(Z.trifinger, tip_radius=0.01), kinds={"tip_radius": "positive"})
E("hand.check_contact_normals", lambda w: _w(
    H.check_contact_normals, contacts=[G.Contact(g, "point", mu=0.5) for g in
                                       Z.contact_frames_from_normals(_PTS, -_PTS / 0.03)], shape=SH.Sphere(0.03),
    angle_tol_deg=5.0), kinds={"angle_tol_deg": "positive"})

# ---------------------------------------------------------------------------------------------------- methods
#: methods of the public classes, registered as "subpackage.Class.method" (test_every_public_method_is_registered)
_P3 = np.array([0.01, 0.02, 0.5])
for _cls, _make in (("Sphere", lambda: SH.Sphere(0.03)), ("Box", lambda: SH.Box([0.04, 0.05, 0.06])),
                    ("Cylinder", lambda: SH.Cylinder(0.03, 0.1)), ("Capsule", lambda: SH.Capsule(0.03, 0.1)),
                    ("Mesh", lambda: SH.Mesh(_TET_V, _TET_F))):
    for _m in ("signed_distance", "closest_point"):
        E(f"shapes.{_cls}.{_m}", lambda w, _make=_make, _m=_m: _w(getattr(_make(), _m), p=_P3))
_F3 = np.array([0.1, 0.0, 1.0, 0.001])
for _m in ("margin", "distance", "contains"):
    E(f"grasp.FrictionCone.{_m}", lambda w, _m=_m: _w(getattr(G.FrictionCone("soft", 0.5, 0.01), _m), f=_F3))
E("grasp.FrictionCone.edges", lambda w: _w(G.FrictionCone("soft", 0.5, 0.01).edges, k=8), kinds={"k": "count"})
E("grasp.Contact.with_frame", lambda w: _w(w.contacts[0].with_frame, g_oc=w.g))
E("grasp.ContactForceSolver.margins",
  lambda w: _w(G.ContactForceSolver(w.contacts).margins, f=G.max_margin_internal_force(w.contacts)[0]))
E("chains.Chain.with_gravity", lambda w: _w(w.finger.with_gravity, gravity=np.array([0.0, 0.0, -9.81])))
E("chains.ChainSet.split", lambda w: _w(w.fingers.split, theta=np.zeros(8)))
E("chains.RigidBody.box", lambda w: _w(hd.RigidBody.box, mass=0.3, size=np.array([0.04, 0.05, 0.06])))
E("chains.RigidBody.sphere", lambda w: _w(hd.RigidBody.sphere, mass=0.3, radius=0.03), kinds={"radius": "positive"})
E("hand.HandObjectSystem.object_terms", lambda w: _w(w.hand.object_terms, g_po=w.g_po, Vb_po=w.V0))
E("hand.HandObjectSystem.with_contacts", lambda w: _w(w.hand.with_contacts, contacts=list(w.hand.contacts)),
  kinds={"contacts": "counted_models"})
E("hand.HandObjectSystem.from_fingertips",
  lambda w: _w(H.HandObjectSystem.from_fingertips, fingers=hd.systems.trifinger_fingers(), theta=w.th, mass=0.08,
               inertia=np.eye(3) * 1e-4, model="point", mu=1.0),
  kinds={"inertia": "spd", "fingers": "counted_models", "model": "choice", "mu": "positive"})
E("tendons.TendonNetwork.with_stiffness", lambda w: _w(w.tfinger.network.with_stiffness, stiffness=np.full(4, 100.0)))
E("control.TendonDrive.extensions", lambda w: _w(K.TendonDrive(w.efinger.network, 1.0).extensions, theta=_th2,
                                                 tau=np.array([0.01, 0.02])))
E("systems.FourBar.assemble", lambda w: _w(S.four_bar().assemble, theta1=np.array(0.3)),
  kinds={"theta1": "scalar_array"})
E("systems.PlanarPendulum.tension", lambda w: _w(w.pendulum.tension, q=w.q, dq=w.dq))
E("systems.KnifeEdge.generalized_force", lambda w: _w(S.knife_edge().generalized_force, q=np.zeros(3), push=1.0,
                                                      torque=0.5), kinds={"push": "scalar", "torque": "scalar"})
E("systems.RollingDisk.generalized_force", lambda w: _w(S.rolling_disk().generalized_force, steer=1.0, drive=0.5),
  kinds={"steer": "scalar", "drive": "scalar"})
E("mujoco.SphereFingertips.centres", lambda w: _w(w.scene.tips.centres, fingers=w.scene.hand.fingers,
                                                  theta=w.scene.theta0))
E("control.TendonDrive.elastic_tensions", lambda w: _w(K.TendonDrive(w.efinger.network, 1.0).elastic_tensions,
                                                       theta=_th2, e=np.full(4, 1e-3)))
E("mujoco.BoxFingertips.contact_rotations",
  lambda w: _w(J.BoxFingertips(np.array([0.03, 0.02, 0.02]), ["+x", "-x"], 0.01).contact_rotations, g_po=w.g))
E("mujoco.BoxFingertips.centres",
  lambda w: _w(J.BoxFingertips(np.array([0.03, 0.02, 0.02]), ["+x", "-x"], 0.01).centres, fingers=w.fingers,
               theta=np.zeros(8)))
E("mujoco.BoxFingertips.frames",
  lambda w: _w(J.BoxFingertips(np.array([0.03, 0.02, 0.02]), ["+x", "-x"], 0.01).frames, fingers=w.fingers,
               theta=np.zeros(8), g_po=w.g))
E("mujoco.SlipMeter.update", lambda w: _w(J.SlipMeter(w.scene.plant).update, dt=1e-3), kinds={"dt": "positive"})

#: public methods that take no argument (nothing to corrupt) or whose valid call is not written yet
NO_ARG_METHODS = ("chains.ChainSet.slices", "control.GraspController.reset", "control.TendonDrive.reset",
                  "grasp.FrictionCone.dual",
                  *(f"shapes.{c}.{m}" for c in ("Box", "Capsule", "Cylinder", "Mesh", "Sphere")
                    for m in ("unit_inertia", "to_trimesh", "geometry")))
METHOD_EXCEPTIONS: dict[str, str] = {
    **{n: NO_INPUT for n in NO_ARG_METHODS},
    "grasp.WarmConeQP.solve": "a control loop's inner call, documented 'no input checks' (its caller validated)",
}
METHOD_PENDING: dict[str, str] = {
    **{n: "the descent's per-iteration queries (p from the hand's own kinematics): the synthesis owner chooses whether "
          "they check or become private" for n in ("synthesis.SurfaceProxy.query", "synthesis.SurfaceProxy.lookup")},
}

from . import registry_more  # noqa: E402,F401  (the rest of the entries; it adds to ENTRIES)

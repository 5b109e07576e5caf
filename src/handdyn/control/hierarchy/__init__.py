r"""Hierarchical control structures (MLS §6.5.2): robots as objects, ``attach``, state up and forces down, and
controllers at any node of the tree.

Robots
------
A *robot* is a mechanism that knows its own dynamics in its own coordinates and answers state queries:

.. math:: M(q)\dot v + C(q, v)\,v + N(q, v) = F,

with a configuration *x* and *d* velocity coordinates *v* (for a chain x = θ and v = θ̇; for a rigid body x = g on
SE(3) and v the body twist V, which is not the derivative of any coordinates). The leaves are

* :class:`ChainRobot`: an open chain or a :class:`~handdyn.ChainSet` (x = θ, v = θ̇; M, C, N of MLS (4.23));
* :class:`TendonRobot`: a tendon-driven finger, the chain's M, C, N and the actuation τ = P(θ) f by tendon
  tensions f ≥ f_min (MLS §6.4);
* :class:`BodyRobot`: a rigid body on SE(3) (x = g, 4 × 4, v = V^b, 6) or SE(2) (3 × 3, v = (v_x, v_y, ω)),
  Newton–Euler in body coordinates (:func:`handdyn.body_dynamics`);
* :class:`Coordinates`: massless coordinates (M = C = N = 0), the payload of a pure change of coordinates such as
  MLS's "finger" robot in fingertip coordinates.

Two composites build trees: :class:`Stack` (robots side by side: block-diagonal M and C, stacked N, v, F) and the
robots made by :func:`attach`.

Attach
------
"Fingers" f (velocity :math:`\dot x_f`, :math:`n_f` coordinates) and a "payload" p (velocity :math:`v_p`, d
coordinates) coupled by the velocity constraint

.. math:: J(q)\,\dot x_f = G^T(q)\,v_p, \qquad J\ (m\times n_f)\ \text{square and invertible},\quad G\ (d\times m),

with λ (m) the constraint forces the fingers apply to the payload (the contact forces of a grasp):

.. math:: M_f\ddot x_f + C_f\dot x_f + N_f = F_f - J^T\lambda, \qquad M_p\dot v_p + C_pv_p + N_p = G\lambda.

With :math:`X = J^{-1}G^T`, :math:`\dot x_f = Xv_p` and :math:`\ddot x_f = X\dot v_p + \dot Xv_p`; eliminating
:math:`\lambda = J^{-T}(F_f - M_f\ddot x_f - C_f\dot x_f - N_f)` from the payload equation gives the attached robot,
in the payload's coordinates (MLS §6.5.2, the hand–object system of MLS (6.21)–(6.22) as the special case
J = J_h(θ, g_po), G the grasp map),

.. math::
    \tilde M = M_p + X^TM_fX = M_p + GJ^{-T}M_fJ^{-1}G^T, \qquad
    \tilde C = C_p + X^T(C_fX + M_f\dot X), \qquad \tilde N = N_p + X^TN_f, \qquad F = X^TF_f = GJ^{-T}F_f,

with the exact :math:`\dot X = \tfrac{d}{dt}(J^{-1}G^T) = J^{-1}(\dot G^T - \dot JX)`. (The slides print
:math:`GJ^{-T}M_fJ^{-1}G` without the last transpose.) M̃ is symmetric positive definite when M_f, M_p are and
J is invertible (and G or M_p is of full rank), and

.. math:: \dot{\tilde M} - 2\tilde C = (\dot M_p - 2C_p) + X^T(\dot M_f - 2C_f)X + \dot X^TM_fX - X^TM_f\dot X

is skew-symmetric whenever the children's are (MLS Prop. 6.2 for every node of the tree). The payload is passive:
the attached robot's force is produced by the fingers alone.

State up, forces down
---------------------
Each node answers "what is your state?" by asking its children (the hierarchical grasping controller of MLS
§6.5.2): the leaves read their sensors, a stack concatenates, an attached robot computes its payload's velocity
from its fingers', :math:`v_p = G^{+T}J\dot x_f` (:math:`G^{+T} = (GG^T)^{-1}G`), and the payload's configuration
from a measurement or from a pose map :math:`x_p = g(x_f)` (:meth:`Robot.state_up`). Conversely, given the
configurations and the root's velocity, velocities go down, :math:`\dot x_f = J^{-1}G^Tv_p`
(:meth:`Robot.state_down`). A wanted force at a node goes down (:meth:`Robot.forces_down`): an attached robot asks
its fingers for

.. math:: F_f = J^T(G^+F + f_N), \qquad f_N\in\mathcal N(G)\ \text{(internal forces)},

so that :math:`X^TF_f = GG^+F = F`; a stack splits the force; a chain leaf applies it as joint torques; a tendon leaf
realises it as tensions with every tendon pulling (:class:`~handdyn.TendonDrive`).

Controllers
-----------
A law at any node computes a force in the node's coordinates from the node's state and its M, C, N
(:func:`node_computed_torque`, :func:`node_pd_gravity`, :class:`ComputedTorqueLaw`, :class:`PDGravityLaw`);
:class:`HierarchicalController` evaluates the tree once per tick (state up), runs the laws attached to its
nodes, and sends their forces down, so that a law at the object node produces the joint torques (or tendon
tensions) of every finger. Forces of laws at several nodes add (the maps down are linear up to the leaves, where
tendon tensions are distributed once for the sum).

The tree evaluates one state at a time (a control tick); the functions it calls broadcast, the tree does not.
"""

from __future__ import annotations

from ._attach import Attached, attach, attach_terms, constraint_map
from ._base import NodeForces, NodeTerms, Robot, RobotState
from ._hand import hand_robot
from ._laws import ComputedTorqueLaw, HierarchicalController, PDGravityLaw, node_computed_torque, node_pd_gravity
from ._robots import BodyRobot, ChainRobot, Coordinates, Stack, TendonRobot, as_robot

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


def __dir__() -> list[str]:  # dir() lists the API, not the imports
    return sorted(__all__)

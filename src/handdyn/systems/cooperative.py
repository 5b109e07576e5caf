r"""The other systems of MLS §6.2, ready to use: two arms lifting a box, a robot holding a tool, and a planar arm
writing on a table (hybrid position/force).

* :func:`two_arm_lift`: two UR5 arms (example-robot-data) facing each other, welded to a box at their flanges
  (:math:`J_h` 12 × 12, six internal wrenches);
* :func:`robot_with_tool`: one UR5 holding a tool (a 0.8 kg drill) rigidly at its flange (:math:`J_h` 6 × 6: the
  object-space dynamics are the operational-space dynamics with the tool's inertia added);
* :func:`planar_writer`: a planar three-link arm whose pen tip must stay on the table line y = −0.3 m
  (:class:`handdyn.PlaneConstraint`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .._validation import FloatArray, as_array, as_positive, as_scalar
from ..chains import Chain, forward_kinematics, place_chain, planar_chain, spatial_jacobian
from ..hand import HandObjectSystem, PlaneConstraint, rigid_grasp
from ..lie import exp_so3, hat_so3, make_se3

__all__ = ["UR5_LIFT_THETA", "UR5_TOOL_THETA", "CooperativeSystem", "WritingArm", "planar_writer",
           "robot_with_tool", "two_arm_lift"]

#: A UR5 posture with the flange (tool0) 0.45 m in front of the base, 0.4 m up, its z axis horizontal along the base
#: x axis (solved once by Newton's method on the body Jacobian and rounded; the grasps below use the exact FK).
UR5_LIFT_THETA = np.array([-0.3014, -1.6668, 1.7115, -0.0448, 1.2694, 0.0])
#: A UR5 posture holding a tool in front of it, away from singularities.
UR5_TOOL_THETA = np.array([0.3, -1.2, 1.5, -0.4, 1.1, 0.2])


@dataclass(frozen=True, eq=False)
class CooperativeSystem:
    """A welded grasp (MLS §6.2): the hand–object system, its posture and the object pose."""

    name: str
    hand: HandObjectSystem
    theta: FloatArray
    g_po: FloatArray
    description: str = ""


def _ur5() -> Chain:
    from ..chains import chain_from_urdf, ur5_urdf

    return chain_from_urdf(ur5_urdf(), tip="tool0")


def two_arm_lift(
    separation: float = 1.2,
    *,
    mass: float = 2.0,
    size: tuple[float, float, float] = (0.3, 0.2, 0.2),
    theta: FloatArray | None = None,
) -> CooperativeSystem:
    r"""Two UR5 arms facing each other at (∓``separation``/2, 0, 0), the second turned by π about z, both at the
    posture :data:`UR5_LIFT_THETA` (their flanges point at each other, 0.3 m apart at the default separation), welded
    to a box of ``mass`` and side lengths ``size`` centred between the flanges (axes of the palm/world frame).

    The grasp is square (J_h 12 × 12) and invertible; :math:`\mathcal N(G)` (dimension 6) are the internal wrenches,
    all controllable.
    """
    separation, mass = as_scalar(separation, "separation", positive=True), as_scalar(mass, "mass", positive=True)
    size = tuple(as_positive(size, "size", (3,), what="side lengths (m)").tolist())
    arm = _ur5()
    b = separation / 2
    arms = [replace(place_chain(arm, make_se3(np.eye(3), [-b, 0.0, 0.0])), name="UR5 left"),
            replace(place_chain(arm, make_se3(exp_so3([0.0, 0.0, np.pi]), [b, 0.0, 0.0])), name="UR5 right")]
    th = np.tile(UR5_LIFT_THETA if theta is None else np.asarray(theta, dtype=float), 2)
    a, bb, c = size
    inertia = mass / 12.0 * np.diag([bb * bb + c * c, a * a + c * c, a * a + bb * bb])
    hand, g_po = rigid_grasp(arms, th, mass, inertia, name="two UR5s lifting a box")
    return CooperativeSystem("two arms lifting a box", hand, th, g_po,
                             "two UR5 arms welded to a box at their flanges (coordinated lifting, MLS 6.2)")


def robot_with_tool(
    *,
    mass: float = 0.8,
    com: tuple[float, float, float] = (0.0, 0.02, 0.07),
    inertia: FloatArray | None = None,
    theta: FloatArray | None = None,
) -> CooperativeSystem:
    r"""A UR5 holding a tool rigidly at its flange (tool0): a drill of ``mass`` with its centre of mass at ``com``
    in the flange frame, principal axes those of the flange (default inertia diag(2.4, 2.0, 0.9)·10⁻³ kg·m²).

    The object frame is at the tool's centre of mass, :math:`g_{po} = g_{pt}(\theta)g_{to}`.
    """
    mass = as_scalar(mass, "mass", positive=True)
    com_p = as_array(com, "com", (3,), batch=False, finite=True)
    arm = _ur5()
    th = UR5_TOOL_THETA.copy() if theta is None else np.asarray(theta, dtype=float)
    I = np.diag([2.4e-3, 2.0e-3, 0.9e-3]) if inertia is None else np.asarray(inertia, dtype=float)
    g_to = make_se3(np.eye(3), com_p)
    g_po = forward_kinematics(arm, th) @ g_to
    hand, g = rigid_grasp([arm], th, mass, I, g_po=g_po, name="UR5 holding a drill")
    return CooperativeSystem("robot holding a tool", hand, th, g,
                             "a UR5 with a drill welded to its flange (MLS 6.2)")


@dataclass(frozen=True, eq=False)
class WritingArm:
    """A chain whose tool point must stay on a plane: the chain, the plane and a posture on it."""

    name: str
    chain: Chain
    surface: PlaneConstraint
    theta: FloatArray
    description: str = ""


def planar_writer(
    lengths: tuple[float, float, float] = (0.4, 0.35, 0.15),
    masses: tuple[float, float, float] = (2.0, 1.5, 0.5),
    table: float = -0.3,
) -> WritingArm:
    r"""A planar three-link arm (base at the origin, gravity −y) writing on the table line y = ``table``: the pen
    tip (the end of the last link) must stay on it, pressing along −y. The posture has the tip on the line with
    the elbow up (found by Newton's method on h(θ) = 0 from a fixed guess)."""
    table = as_scalar(table, "table")
    arm = planar_chain(lengths, masses, name="writer")
    surface = PlaneConstraint([0.0, table, 0.0], [0.0, 1.0, 0.0])
    th = np.array([-0.35, -1.0, -0.9])
    for _ in range(30):  # Gauss–Newton on the tip height: min-norm steps of the 1-row Jacobian
        p = forward_kinematics(arm, th)[:3, 3]
        Js = spatial_jacobian(arm, th)
        Jy = (Js[:3] - hat_so3(p) @ Js[3:])[1]
        err = p[1] - table
        if abs(err) < 1e-15:
            break
        th = th - Jy * err / (Jy @ Jy)
    return WritingArm("planar arm writing on a table", arm, surface, th,
                      "a planar 3R arm whose pen tip stays on the line y = table (hybrid position/force, MLS 6.2)")


def __dir__() -> list[str]:  # dir() lists the API, not the imports
    return sorted(__all__)

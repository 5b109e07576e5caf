"""The scene file's schema (pydantic v2): every field with its unit, default and meaning.

Units are SI throughout: metres, kilograms, seconds, newtons, radians (angles in degrees only where the field's
name says ``_deg``). Poses are ``{xyz = [x, y, z], rpy = [roll, pitch, yaw]}`` (metres, radians; the rotation is
``Rz(yaw) Ry(pitch) Rx(roll)``), in the palm frame unless a field says otherwise.
"""

from __future__ import annotations

import itertools
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

__all__ = [
    "BUILTIN_ROBOTS",
    "BUILTIN_SYSTEMS",
    "BoxShape",
    "ContactSpec",
    "ControllerComputedTorque",
    "ControllerGrasp",
    "CylinderShape",
    "HandPoe",
    "HandRobot",
    "HandUrdf",
    "MeshShape",
    "MujocoOptions",
    "Pose",
    "SceneSpec",
    "Simulation",
    "SphereShape",
    "SystemSpec",
    "TendonSpec",
    "Tendons",
    "Trajectory",
    "Waypoint",
]

BUILTIN_ROBOTS = ("allegro", "trifinger", "planar-two-finger", "scara-pair", "tendon-finger")
BUILTIN_SYSTEMS = ("pendulum", "four-bar", "rolling-disk", "knife-edge")

Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]
Vec6 = Annotated[list[float], Field(min_length=6, max_length=6)]
Positive = Annotated[float, Field(gt=0)]
NonNegative = Annotated[float, Field(ge=0)]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Pose(_Model):
    """A rigid pose: translation (m) and roll-pitch-yaw angles (rad), R = Rz(yaw) Ry(pitch) Rx(roll)."""

    xyz: Vec3 = Field(default=[0.0, 0.0, 0.0], description="translation (m)")
    rpy: Vec3 = Field(default=[0.0, 0.0, 0.0], description="roll, pitch, yaw (rad)")


# ------------------------------------------------------------------------------------------ hand
class _HandCommon(_Model):
    theta: list[float] | None = Field(
        default=None,
        description="the grasp posture, all joints in finger order (rad, or m for prismatic joints); with contacts "
        "on the object's surface it is the starting guess of the inverse kinematics that puts the fingertips on "
        "them (default: the robot's nominal posture, else zeros)",
    )
    tip_radius: NonNegative | list[NonNegative] = Field(
        default=0.0, description="fingertip sphere radius (m), one for all fingers or one per finger"
    )
    tip_depth: NonNegative = Field(
        default=0.0, description="how far the fingertip spheres are sunk into the object at the grasp posture (m)"
    )


class HandRobot(_HandCommon):
    """A built-in robot hand."""

    type: Literal["robot"] = "robot"
    robot: Literal["allegro", "trifinger", "planar-two-finger", "scara-pair", "tendon-finger"] = Field(
        description="allegro (4 fingers × 4 joints, URDF of example-robot-data), trifinger (3 finger_edu fingers × "
        "3 joints), planar-two-finger (two planar 2R fingers of 6 and 5 cm), scara-pair (two RRRP SCARA fingers, "
        "MLS §3.2), tendon-finger (the planar two-joint finger of MLS §6.4.1)"
    )
    bases: list[Pose] | None = Field(
        default=None, description="per finger, the pose of its base in the palm frame (replaces the robot's own)"
    )


class UrdfFinger(_Model):
    """One finger of a URDF hand: the chain from ``base`` to ``tip``."""

    urdf: str = Field(description="path of the URDF file (relative to the scene file)")
    tip: str = Field(description="name of the fingertip link (its frame is the tool frame)")
    base: str | None = Field(default=None, description="name of the base link (default: the URDF's root)")
    pose: Pose = Field(default_factory=Pose, description="pose of the base link in the palm frame")
    name: str = Field(default="", description="finger name")


class HandUrdf(_HandCommon):
    """A hand made of URDF chains, one per finger."""

    type: Literal["urdf"]
    fingers: list[UrdfFinger] = Field(min_length=1)


class PoeLink(_Model):
    """A link of a POE chain: its centre-of-mass frame at θ = 0 and its inertia."""

    frame: Pose = Field(default_factory=Pose, description="centre-of-mass frame of the link at θ = 0 (base frame)")
    mass: Positive = Field(description="link mass (kg)")
    inertia: Vec3 | list[Vec3] = Field(
        description="rotational inertia about the centre of mass in the link frame (kg m²): 3 principal moments "
        "or a 3×3 matrix"
    )


class PoeFinger(_Model):
    """A finger in product-of-exponentials form (MLS ch. 3): joint twists ξ_i = (v, ω) at θ = 0."""

    twists: list[Vec6] = Field(min_length=1, description="joint twists (v, ω), linear part first, base frame")
    tool: Pose = Field(description="tool frame g_st(0) at θ = 0, base frame")
    links: list[PoeLink] = Field(description="one per joint")
    base: Pose = Field(default_factory=Pose, description="pose of the base in the palm frame")
    name: str = ""


class HandPoe(_HandCommon):
    """A hand of POE chains."""

    type: Literal["poe"]
    fingers: list[PoeFinger] = Field(min_length=1)


# ------------------------------------------------------------------------------------------ object
class _ObjectCommon(_Model):
    mass: Positive | None = Field(default=None, description="mass (kg); or give density")
    density: Positive | None = Field(default=None, description="density (kg/m³), with the shape's volume")
    inertia: Vec3 | list[Vec3] | None = Field(
        default=None,
        description="rotational inertia about the centre (kg m²), 3 principal moments or a 3×3 matrix; default "
        "that of the solid shape",
    )
    pose: Pose = Field(default_factory=Pose, description="pose of the object frame (at its centre) in the palm")

    @model_validator(mode="after")
    def _mass_or_density(self) -> Any:
        if (self.mass is None) == (self.density is None):
            raise ValueError("give exactly one of mass (kg) and density (kg/m³)")
        return self


class BoxShape(_ObjectCommon):
    """A solid box centred on the object frame, edges along its axes."""

    shape: Literal["box"]
    size: Annotated[list[Positive], Field(min_length=3, max_length=3)] = Field(
        description="full side lengths along x, y, z (m); planar scenes use x and y, z is the thickness"
    )


class SphereShape(_ObjectCommon):
    """A solid ball centred on the object frame."""

    shape: Literal["sphere"]
    radius: Positive = Field(description="m")


class CylinderShape(_ObjectCommon):
    """A solid cylinder centred on the object frame, axis along z."""

    shape: Literal["cylinder"]
    radius: Positive = Field(description="m")
    height: Positive = Field(description="m")


class MeshShape(_ObjectCommon):
    """A closed triangle mesh (Wavefront OBJ: ``v`` and ``f`` lines), vertices in the object frame."""

    shape: Literal["mesh"]
    file: str = Field(description="path of the OBJ file (relative to the scene file)")
    scale: Positive = Field(default=1.0, description="factor applied to the vertices (e.g. 0.001 for mm)")


ObjectSpec = Annotated[BoxShape | SphereShape | CylinderShape | MeshShape, Field(discriminator="shape")]


# ------------------------------------------------------------------------------------------ contacts
class ContactSpec(_Model):
    """A contact on the object (MLS ch. 5), made by the finger of the same index. Give exactly one location:
    ``at = "fingertip"``; ``face`` and ``point`` (box; cylinder ``+z``/``-z``); ``lat_deg`` and ``lon_deg``
    (sphere); ``angle_deg`` and ``z`` (cylinder side); or ``position`` and ``normal`` (any shape)."""

    model: Literal["frictionless", "point", "soft", "rigid"] = Field(
        default="point", description="frictionless, point (with friction), soft (soft finger), rigid"
    )
    mu: NonNegative | None = Field(default=None, description="Coulomb friction coefficient (point and soft)")
    gamma: NonNegative | None = Field(default=None, description="torsional friction coefficient (soft), m")
    name: str = ""
    at: Literal["fingertip"] | None = Field(
        default=None, description="'fingertip': where the finger's tip touches the object at the posture theta"
    )
    face: Literal["+x", "-x", "+y", "-y", "+z", "-z"] | None = Field(default=None, description="face of a box")
    point: list[float] | None = Field(
        default=None,
        description="coordinates on the face (m) along the next two axes in cyclic order (x faces: y, z; y faces: "
        "z, x; z faces: x, y); planar scenes: one coordinate",
    )
    lat_deg: float | None = Field(default=None, ge=-90, le=90, description="latitude on a sphere (deg)")
    lon_deg: float | None = Field(default=None, description="longitude on a sphere (deg, from the object's x axis)")
    angle_deg: float | None = Field(default=None, description="azimuth on a cylinder's side (deg, from x)")
    z: float | None = Field(default=None, description="height on a cylinder's side (m)")
    position: Vec3 | None = Field(default=None, description="contact point in the object frame (m)")
    normal: Vec3 | None = Field(default=None, description="inward surface normal at position, object frame")
    x_axis: Vec3 | None = Field(
        default=None, description="first tangent axis of the contact frame, object frame (default per shape)"
    )

    @model_validator(mode="after")
    def _one_location(self) -> Any:
        forms = {
            "at": self.at is not None,
            "face": self.face is not None or self.point is not None,
            "lat_deg/lon_deg": self.lat_deg is not None or self.lon_deg is not None,
            "angle_deg/z": self.angle_deg is not None or self.z is not None,
            "position/normal": self.position is not None or self.normal is not None,
        }
        given = [k for k, v in forms.items() if v]
        if len(given) != 1:
            raise ValueError(f"give exactly one location (at, face, lat_deg/lon_deg, angle_deg/z or "
                             f"position/normal); got {', '.join(given) or 'none'}")
        if self.face is not None and self.point is None:
            raise ValueError("face needs point (its coordinates on the face, m)")
        if given == ["lat_deg/lon_deg"] and (self.lat_deg is None or self.lon_deg is None):
            raise ValueError("give both lat_deg and lon_deg")
        if given == ["position/normal"] and (self.position is None or self.normal is None):
            raise ValueError("give both position and normal")
        if self.model in ("point", "soft", "rigid") and self.mu is None:
            raise ValueError(f"a {self.model!r} contact needs mu")
        if self.model == "soft" and self.gamma is None:
            raise ValueError("a 'soft' contact needs gamma")
        return self


# ------------------------------------------------------------------------------------------ tendons
class TendonSpec(_Model):
    """A tendon with constant pulley radii: h(θ) = length + Σ_j radii[j] θ_j (m); P's column is ``radii``."""

    radii: list[float] = Field(description="signed pulley radius at every joint (m; 0 where it does not pass)")
    length: float = Field(default=0.2, description="extension at θ = 0 (m)")
    name: str = ""


class Tendons(_Model):
    """The tendon network of a single-finger hand (MLS §6.4)."""

    network: Literal["mls-6.4"] | None = Field(
        default=None, description="mls-6.4: the book's four tendons of the planar finger (one nonlinear)"
    )
    tendons: list[TendonSpec] | None = Field(default=None, description="pulley tendons (instead of network)")
    f_min: NonNegative = Field(default=1.0, description="smallest tension every tendon keeps (N)")
    f_max: Positive | None = Field(default=None, description="actuator limit (N)")

    @model_validator(mode="after")
    def _one(self) -> Any:
        if (self.network is None) == (self.tendons is None):
            raise ValueError("give exactly one of network and tendons")
        return self


# ------------------------------------------------------------------------------------------ systems (MLS 6.1)
class SystemSpec(_Model):
    """One of the book's constrained systems (MLS §6.1), with its parameters and initial state."""

    name: Literal["pendulum", "four-bar", "rolling-disk", "knife-edge"]
    params: dict[str, float | list[float]] = Field(
        default_factory=dict,
        description="keyword arguments of the system's constructor (pendulum: m, l, g; four-bar: lengths, masses, "
        "g; rolling-disk: m, radius, I_roll, I_steer; knife-edge: m, inertia)",
    )
    q0: list[float] = Field(description="initial configuration (consistent with the constraints)")
    dq0: list[float] = Field(description="initial velocity (consistent with the constraints)")


# ------------------------------------------------------------------------------------------ control
class ControllerGrasp(_Model):
    """Object tracking with internal-force regulation (MLS §6.5.1, hd.GraspController)."""

    kind: Literal["grasp"]
    Kp: Positive = Field(default=400.0, description="pose-error gain (1/s²)")
    Kv: Positive = Field(default=40.0, description="twist-error gain (1/s)")
    margin: float = Field(default=0.2, ge=0, lt=1, description="friction-cone margin of method 1 (0 ≤ margin < 1)")
    squeeze: NonNegative = Field(default=0.5, description="reference internal force per contact (N)")
    method: Literal[1, 2] = Field(default=1, description="1: cone program every tick; 2: integral force feedback")
    alpha: Positive = Field(default=20.0, description="method 2's integral gain (1/s)")
    max_normal: Positive | None = Field(default=None, description="actuator limit on every normal force (N)")


class ControllerComputedTorque(_Model):
    """Joint-space computed torque (MLS §4.5, hd.computed_torque), tendon tensions via hd.TendonDrive."""

    kind: Literal["computed-torque"]
    Kp: Positive = Field(default=144.0, description="1/s²")
    Kv: Positive = Field(default=24.0, description="1/s")


ControllerSpec = Annotated[ControllerGrasp | ControllerComputedTorque, Field(discriminator="kind")]


class Waypoint(_Model):
    """A pose to reach at time t, relative to the start: translate, then turn about the object's origin."""

    t: Positive = Field(description="arrival time (s)")
    translate: Vec3 = Field(default=[0.0, 0.0, 0.0], description="displacement from the start (m, palm frame)")
    rotate: Vec3 = Field(
        default=[0.0, 0.0, 0.0], description="rotation vector from the start orientation (rad, palm frame)"
    )
    theta: list[float] | None = Field(default=None, description="joint targets (rad) for a hand without object")


class Trajectory(_Model):
    """The desired object (or joint) motion: rest-to-rest segments between waypoints, held after the last."""

    time_scaling: Literal["minimum-jerk", "quintic"] = Field(
        default="minimum-jerk",
        description="one law under two names: the rest-to-rest quintic s = 10τ³ − 15τ⁴ + 6τ⁵ (minimum jerk) on each "
        "segment, so the motion stops at every waypoint; a quintic through the waypoints without stopping, or with "
        "other boundary rates, is hd.lie.via_points / hd.lie.quintic in Python",
    )
    path: Literal["decoupled", "screw"] = Field(
        default="decoupled", description="decoupled: straight line and geodesic rotation; screw: one screw motion"
    )
    waypoints: list[Waypoint] = Field(default_factory=list)

    @field_validator("waypoints")
    @classmethod
    def _increasing(cls, v: list[Waypoint]) -> list[Waypoint]:
        ts = [w.t for w in v]
        if any(b <= a for a, b in itertools.pairwise(ts)):
            raise ValueError(f"waypoint times must increase, got {ts}")
        return v


class MujocoOptions(_Model):
    """MuJoCo's contact options (the soft contact)."""

    solref: Annotated[list[float], Field(min_length=2, max_length=2)] = [0.005, 1.0]
    solimp: Annotated[list[float], Field(min_length=5, max_length=5)] = [0.99, 0.999, 0.001, 0.5, 2.0]
    impratio: Positive = 10.0
    noslip_iterations: Annotated[int, Field(ge=0)] = 0
    link_radius: Positive = Field(default=0.008, description="capsule radius of the links (m)")
    settle: NonNegative = Field(default=0.3, description="seconds of holding before t = 0")
    drop_distance: Positive = Field(default=5e-3, description="position error counted as a drop (m)")


class Simulation(_Model):
    """How ``handdyn simulate`` runs the scene."""

    plant: Literal["handdyn", "mujoco"] = Field(
        default="handdyn", description="handdyn: the exact constrained system; mujoco: real frictional contacts"
    )
    step: Positive = Field(default=1e-3, description="time step (s)")
    duration: Positive = Field(default=1.0, description="simulated time (s)")
    seed: Annotated[int, Field(ge=0)] = Field(default=0, description="seed of the measurement noise")
    noise: NonNegative = Field(default=0.0, description="std. dev. of noise on the measured joint angles (rad)")
    mujoco: MujocoOptions = Field(default_factory=MujocoOptions)


class SceneSpec(_Model):
    """A scene: a hand, an object, contacts, tendons, a controller, a trajectory and the simulation settings."""

    name: str = Field(description="the scene's name")
    description: str = Field(default="", description="one line: what the scene shows")
    gravity: Vec3 = Field(default=[0.0, 0.0, -9.81], description="in the palm frame (m/s²)")
    planar: bool = Field(default=False, description="planar scene: the x-y plane, SE(2) object poses")
    hand: Annotated[HandRobot | HandUrdf | HandPoe, Field(discriminator="type")] | None = Field(
        default=None, description="the fingers, selected by type: robot, urdf or poe")
    object: ObjectSpec | None = Field(default=None, description="the grasped object, selected by shape")
    contacts: list[ContactSpec] = Field(default_factory=list, description="one per finger, in finger order")
    tendons: Tendons | None = Field(default=None, description="the tendon network of a tendon-driven finger")
    system: SystemSpec | None = Field(default=None, description="a constrained system of MLS 6.1 (instead of a hand)")
    controller: ControllerSpec | None = Field(default=None, description="the controller, selected by kind")
    trajectory: Trajectory = Field(default_factory=Trajectory, description="the desired motion")
    simulation: Simulation = Field(default_factory=Simulation, description="plant, step, duration, seed")

    @model_validator(mode="after")
    def _consistent(self) -> Any:
        if self.system is not None and (self.hand is not None or self.object is not None or self.contacts):
            raise ValueError("a constrained system scene has no hand, object or contacts")
        if self.system is None and self.hand is None and self.object is None:
            raise ValueError("give a hand, an object with contacts, or a system")
        if self.contacts and self.object is None:
            raise ValueError("contacts need an object")
        return self

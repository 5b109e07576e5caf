r"""MuJoCo scenes for closed-loop grasp control (MLS §6.5.1, issue 7): a :class:`~handdyn.MujocoPlant` holding an
object, the matching :class:`~handdyn.HandObjectSystem` and the contact geometry that re-estimates its contacts, as
a :class:`GraspScene` to run with :func:`handdyn.run_grasp`.

Four scenes are built with the bridge (:func:`handdyn.mujoco_plant`): :func:`planar_box_scene`, two planar 2R
fingers squeezing a box in the plane (the box on slide–slide–hinge joints, since two point contacts leave the
rotation about the line through them free in 3D), and :func:`trifinger_box_scene`, three TriFinger fingers
(``finger_edu``, 3 joints each) holding a box, one finger opposing two; :func:`planar_ball_scene` and
:func:`trifinger_ball_scene` hold a ball instead (the TriFinger's fingers 120° apart). All have fingertip
spheres with point contacts with friction (condim 3), elliptic cones, impratio 10, a contact time constant of
5 ms (solref (0.005, 1)), impedance solimp (0.99, 0.999, 0.001) and 1 ms steps, and gravity. MuJoCo's friction is
a soft constraint: a contact inside its cone still creeps at a speed proportional to the friction force and to
(1 − d)/d (d the impedance) over impratio and the contact's time constant, so MuJoCo's defaults (solref 20 ms,
impratio 1, solimp (0.9, 0.95)) let a perfectly held box creep by millimetres; the scenes' options bring the
creep to hundredths of a millimetre over the runs of the tests.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array, as_scalar
from ..chains import (
    ALLEGRO_FINGERS,
    Chain,
    ChainSet,
    RigidBody,
    allegro_hand,
    chain_from_urdf,
    finger_edu_urdf,
    forward_kinematics,
    place_chain,
    planar_chain,
    spatial_jacobian,
)
from ..control import GraspController
from ..errors import InputError, SingularConfigurationError
from ..grasp import Contact
from ..hand import HandObjectSystem
from ..lie import exp_so3, hat_so3, make_se3
from ..mujoco import BoxFingertips, MujocoPlant, SphereFingertips, mujoco_plant
from .grasps import _ik_2r

__all__ = [
    "ALLEGRO_BALL_CONTACTS",
    "GraspScene",
    "allegro_ball_scene",
    "allegro_box_scene",
    "planar_ball_scene",
    "planar_box_scene",
    "trifinger_ball_scene",
    "trifinger_box_scene",
]


@dataclass(eq=False)
class GraspScene:
    """A MuJoCo plant holding an object (box or ball), the matching handdyn model and the contact geometry.

    Attributes
    ----------
    name : str
    plant : MujocoPlant
    hand : HandObjectSystem
        The model at the initial grasp, with the contact frames ``tips`` estimates there.
    tips : BoxFingertips or SphereFingertips
    theta0 : ndarray (N,)
        The grasp posture.
    g_po0 : ndarray (4, 4) (planar (3, 3))
        The initial object pose.
    """

    name: str
    plant: MujocoPlant
    hand: HandObjectSystem
    tips: BoxFingertips | SphereFingertips
    theta0: FloatArray
    g_po0: FloatArray

    def reset(self) -> None:
        """Back to the grasp posture at rest (``qfrc_applied`` zeroed, time 0)."""
        import mujoco

        mujoco.mj_resetData(self.plant.model, self.plant.data)
        self.plant.set_state(self.theta0, None, self.g_po0, None)

    def controller(self, Kp: Any, Kv: Any, *, model: str | None = None, **options: Any) -> GraspController:
        """A :class:`GraspController` for this scene's hand (keyword arguments as the controller's).

        ``model="point"`` builds it on point contacts at the same frames, whatever MuJoCo's contacts are: on a
        soft-finger scene (MuJoCo condim 4) the controller then commands no torsion and uses the redundant law
        (MLS §6.3), whose null-space posture task holds the posture that the square soft-finger law cannot (its
        J_h has no null space); MuJoCo's torsional friction acts as an unmodelled, passive contact torque. The
        grasp posture is the controller's ``theta0`` (and nominal posture) unless given.
        """
        hand = self.hand
        if model is not None:
            if model not in ("point", "soft"):
                raise InputError(f"model: expected None, 'point' or 'soft', got {model!r}")
            if model != hand.contacts[0].model:
                if model == "soft":
                    raise InputError("model: a point-contact scene has no torsional friction to model as soft "
                                     "fingers (build the scene with contact='soft')")
                hand = hand.with_contacts([Contact(c.g_oc, "point", c.mu, name=c.name) for c in hand.contacts],
                                          g_tc=hand.g_tc)
        if hand.m < hand.n:
            options.setdefault("theta0", self.theta0)
            options.setdefault("g_po0", self.g_po0)
        return GraspController(hand, Kp, Kv, **options)


def _contact_options(mu: float, solref: ArrayLike, solimp: ArrayLike, impratio: float, timestep: float,
                     noslip_iterations: int, contact: str = "point", gamma: float = 0.0) -> dict[str, Any]:
    """MuJoCo's contact options: point contacts with friction (condim 3), or soft fingers (condim 4, MuJoCo's
    torsional friction coefficient = the model's γ, both in metres: |τ_n| ≤ γ f_n)."""
    if contact not in ("point", "soft"):
        raise InputError(f"contact: expected 'point' (condim 3) or 'soft' (condim 4), got {contact!r}")
    if contact == "soft" and not (np.isfinite(gamma) and gamma > 0):
        raise InputError(f"gamma: soft fingers need a torsional friction coefficient > 0 (m), got {gamma!r}")
    if not (np.isfinite(gamma) and gamma >= 0):  # point contacts do not use it, but a bad value is still an error
        raise InputError(f"gamma: expected a torsional friction coefficient >= 0 (m; unused by point contacts), "
                         f"got {gamma!r}")
    soft = contact == "soft"
    return dict(friction=(mu, gamma if soft else 0.0, 0.0), condim=4 if soft else 3, cone="elliptic",
                impratio=impratio, solref=solref, solimp=solimp, timestep=timestep,
                noslip_iterations=noslip_iterations)


def _hand_from_tips(fingers: ChainSet, tips: BoxFingertips | SphereFingertips, theta: FloatArray,
                    g_po: FloatArray, body: RigidBody, mu: float, gravity: FloatArray, name: str,
                    contact: str = "point", gamma: float | None = None) -> HandObjectSystem:
    g_oc, g_tc, _ = tips.frames(fingers, theta, g_po)
    contacts = [Contact(g, contact, mu, gamma if contact == "soft" else None, name=f"{tips.labels[i]} {i}")
                for i, g in enumerate(g_oc)]
    return HandObjectSystem(fingers, contacts, body.mass, body.inertia, g_tc=g_tc, gravity=gravity, name=name)


def _tip_ik(chain: Chain, target: FloatArray, theta0: FloatArray, iterations: int = 200) -> FloatArray:
    """Joint angles putting the tool point of a chain at ``target``: Newton's method (3 joints), or damped least
    squares with steps of at most 0.3 rad (more joints: the minimum-norm step keeps the posture near θ0)."""
    th = np.array(theta0, dtype=float)
    for _ in range(iterations):
        g = forward_kinematics(chain, th)
        err = target - g[:3, 3]
        if np.linalg.norm(err) < 1e-13:
            return th
        Js = spatial_jacobian(chain, th)
        Jp = Js[:3] - hat_so3(g[:3, 3]) @ Js[3:]  # velocity of the tool point: v + ω × p
        if chain.n == 3:
            th = th + np.linalg.solve(Jp, err)
            continue
        step = Jp.T @ np.linalg.solve(Jp @ Jp.T + 1e-6 * np.eye(3), err)
        th = th + step * min(1.0, 0.3 / max(float(np.linalg.norm(step)), 1e-300))
    raise SingularConfigurationError(f"_tip_ik: the fingertip of {chain.name!r} cannot reach {target} from {theta0}")


def _planar_fingers(half_width: float, tip_radius: float, depth: float, lengths: Any, link_masses: Any
                    ) -> tuple[FloatArray, ChainSet, FloatArray]:
    """The two planar 2R fingers of the planar scenes (bases at x = ∓6 cm, y = −2 cm, gravity −y), their tips
    ``depth`` into an object of half-width ``half_width`` centred at (0, 5 cm): the object pose, the fingers, θ."""
    g_po = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.05], [0.0, 0.0, 1.0]])
    fingers, thetas = [], []
    for side, base_x, elbow, label in ((-1.0, -0.06, 1.0, "left"), (1.0, 0.06, -1.0, "right")):
        ch = planar_chain(lengths, link_masses, name=f"{label} finger")
        ch = place_chain(ch, make_se3(np.eye(3), [base_x, -0.02, 0.0]))
        target = np.array([side * (half_width + tip_radius - depth), 0.05]) - np.array([base_x, -0.02])
        thetas.append(np.array(_ik_2r(float(target[0]), float(target[1]), lengths[0], lengths[1], elbow)))
        fingers.append(ch)
    return g_po, ChainSet(fingers, gravity=np.array([0.0, -9.81, 0.0])), np.concatenate(thetas)


def planar_box_scene(
    *,
    mass: float = 0.1,
    size: ArrayLike = (0.06, 0.04, 0.04),
    mu: float = 1.0,
    tip_radius: float = 0.008,
    lengths: tuple[float, float] = (0.06, 0.05),
    link_masses: tuple[float, float] = (0.05, 0.03),
    depth: float = 1e-5,
    solref: ArrayLike = (0.005, 1.0),
    solimp: ArrayLike = (0.99, 0.999, 0.001, 0.5, 2.0),
    impratio: float = 10.0,
    timestep: float = 1e-3,
    noslip_iterations: int = 0,
) -> GraspScene:
    r"""Two planar 2R fingers squeezing a box in the vertical plane (MLS's planar two-finger grasp).

    The palm frame has gravity along −y. A box of ``size`` (x, y, and a thickness z for its inertia and geometry;
    100 g by default) sits with its centre at (0, 0.05) on planar joints (slide x, slide y, hinge z); the fingers
    (:func:`handdyn.planar_chain` links of 6 and 5 cm, 50 and 30 g, rods) are based at (∓0.06, −0.02) and touch
    the middle of the left and right faces with fingertip spheres of radius ``tip_radius`` at the tool points,
    sunk ``depth`` metres into the faces. Point contacts with friction μ (condim 3, elliptic cone).

    Parameters
    ----------
    solref, solimp, impratio, timestep, noslip_iterations
        MuJoCo's contact options (defaults: a 5 ms critically damped contact, impedance 0.99–0.999, impratio 10,
        1 ms steps, no noslip).
    """
    sz = as_array(size, "size", (3,), batch=False)
    a, b = sz[0] / 2, sz[1] / 2
    body = RigidBody.box(mass, sz)
    g_po, fset, theta = _planar_fingers(a, tip_radius, depth, lengths, link_masses)
    tips = BoxFingertips([a, b], ["-x", "+x"], tip_radius)
    hand = _hand_from_tips(fset, tips, theta, g_po, body, mu, fset.gravity, "planar two-finger box grasp")
    plant = mujoco_plant(fset, theta=theta, body=body, object_size=sz, g_po=g_po, object_joint="planar",
                         tip_radius=tip_radius, link_radius=0.006,
                         **_contact_options(mu, solref, solimp, impratio, timestep, noslip_iterations))
    return GraspScene("planar two-finger box grasp", plant, hand, tips, theta, g_po)


def planar_ball_scene(
    *,
    mass: float = 0.1,
    radius: float = 0.03,
    mu: float = 1.0,
    tip_radius: float = 0.008,
    lengths: tuple[float, float] = (0.06, 0.05),
    link_masses: tuple[float, float] = (0.05, 0.03),
    depth: float = 1e-5,
    solref: ArrayLike = (0.005, 1.0),
    solimp: ArrayLike = (0.99, 0.999, 0.001, 0.5, 2.0),
    impratio: float = 10.0,
    timestep: float = 1e-3,
    noslip_iterations: int = 0,
) -> GraspScene:
    r"""Two planar 2R fingers squeezing a ball in the vertical plane: :func:`planar_box_scene` with the box replaced
    by a solid ball of ``radius`` (3 cm, 100 g by default) on the same planar joints, touched at the ends of its
    horizontal diameter. The contacts are estimated by :class:`~handdyn.mujoco.SphereFingertips` (planar: the
    ball's section is a disc), whose normals turn in the object frame as the tips roll.
    """
    R = float(radius)
    if not (np.isfinite(R) and R > 0):
        raise InputError(f"radius: expected a positive ball radius, got {radius!r}")
    body = RigidBody.sphere(mass, R)
    g_po, fset, theta = _planar_fingers(R, tip_radius, depth, lengths, link_masses)
    tips = SphereFingertips(R, tip_radius, k=2, planar=True)
    hand = _hand_from_tips(fset, tips, theta, g_po, body, mu, fset.gravity, "planar two-finger ball grasp")
    plant = mujoco_plant(fset, theta=theta, body=body, object_shape="sphere", object_size=R, g_po=g_po,
                         object_joint="planar", tip_radius=tip_radius, link_radius=0.006,
                         **_contact_options(mu, solref, solimp, impratio, timestep, noslip_iterations))
    return GraspScene("planar two-finger ball grasp", plant, hand, tips, theta, g_po)


def trifinger_box_scene(
    *,
    mass: float = 0.1,
    size: ArrayLike = (0.06, 0.08, 0.06),
    mu: float = 1.0,
    tip_radius: float = 0.01,
    spread: float = 0.02,
    height: float = 0.04,
    depth: float = 1e-5,
    solref: ArrayLike = (0.005, 1.0),
    solimp: ArrayLike = (0.99, 0.999, 0.001, 0.5, 2.0),
    impratio: float = 10.0,
    timestep: float = 1e-3,
    noslip_iterations: int = 0,
    contact: str = "point",
    gamma: float = 0.01,
) -> GraspScene:
    r"""Three TriFinger fingers (``finger_edu``, 3 joints, its URDF's link inertias) holding a box, one opposing two.

    The box (``size``, 100 g) has its centre at (0, 0, ``height``) in the palm frame (gravity −z) on a free joint.
    Finger 0 touches the middle of the +x face; fingers 1 and 2 the −x face at y = ±``spread``; all at the box's
    mid-height. Each finger hangs from above in the vertical plane just outside its face (bases turned by ±90°
    about z, the knees of fingers 1 and 2 pointing apart) and pushes along the face normal with its first joint.
    Fingertip spheres of radius ``tip_radius`` at the tool points, sunk ``depth`` into the faces; point contacts
    with friction μ. J_h is 9 × 9. MuJoCo options as :func:`planar_box_scene`. ``contact="soft"``: see
    :func:`trifinger_ball_scene`.
    """
    sz = as_array(size, "size", (3,), batch=False)
    half = sz / 2
    body = RigidBody.box(mass, sz)
    g_po = make_se3(np.eye(3), [0.0, 0.0, height])
    f = _finger_edu()
    nominal = np.array([0.0, 0.7, -1.4])
    specs = [  # (base yaw, tip target, knee)
        (np.pi / 2, np.array([half[0] + tip_radius - depth, 0.0, height]), 1.0),
        (-np.pi / 2, np.array([-half[0] - tip_radius + depth, spread, height]), 1.0),
        (-np.pi / 2, np.array([-half[0] - tip_radius + depth, -spread, height]), -1.0),
    ]
    fingers, thetas = [], []
    for yaw, target, knee in specs:
        R = exp_so3([0.0, 0.0, yaw])
        q0 = knee * nominal
        tip0 = forward_kinematics(f, q0)[:3, 3]
        base = target - R @ tip0  # the nominal posture reaches the target; IK polishes nothing but rounding
        ch = place_chain(f, make_se3(R, base))
        thetas.append(_tip_ik(ch, target, q0))
        fingers.append(ch)
    fset = ChainSet(fingers, gravity=np.array([0.0, 0.0, -9.81]))
    theta = np.concatenate(thetas)
    tips = BoxFingertips(half, ["+x", "-x", "-x"], tip_radius)
    hand = _hand_from_tips(fset, tips, theta, g_po, body, mu, fset.gravity, "TriFinger box grasp")
    plant = mujoco_plant(fset, theta=theta, body=body, object_size=sz, g_po=g_po, tip_radius=tip_radius,
                         link_radius=0.008, **_contact_options(mu, solref, solimp, impratio, timestep,
                                                                noslip_iterations, contact, gamma))
    return GraspScene("TriFinger box grasp", plant, hand, tips, theta, g_po)


def trifinger_ball_scene(
    *,
    mass: float = 0.1,
    radius: float = 0.035,
    mu: float = 1.0,
    tip_radius: float = 0.01,
    azimuths: ArrayLike = (0.0, 120.0, 240.0),
    height: float = 0.05,
    depth: float = 1e-5,
    solref: ArrayLike = (0.005, 1.0),
    solimp: ArrayLike = (0.99, 0.999, 0.001, 0.5, 2.0),
    impratio: float = 10.0,
    timestep: float = 1e-3,
    noslip_iterations: int = 0,
    contact: str = "point",
    gamma: float = 0.01,
) -> GraspScene:
    r"""Three TriFinger fingers (``finger_edu``) holding a solid ball (``radius``, ``mass``) on a free joint.

    The ball's centre is at (0, 0, ``height``) in the palm frame (gravity −z); finger *i* touches its equator at
    the azimuth ``azimuths[i]`` (degrees from the palm's x axis; default 120° apart, the TriFinger's own layout).
    Each finger hangs from above in the vertical plane tangent to the ball at its contact (base turned by
    azimuth + 90° about z, so that its first joint pushes along the contact normal, as in
    :func:`trifinger_box_scene`), its knee pointing along the tangent. Fingertip spheres of radius
    ``tip_radius`` at the tool points, sunk ``depth`` into the ball; point contacts with friction μ, re-estimated by
    :class:`~handdyn.mujoco.SphereFingertips`. MuJoCo options as :func:`planar_box_scene`.

    ``contact="soft"`` gives MuJoCo soft fingers (condim 4, torsional friction γ = ``gamma`` m) while the model
    ``hand`` keeps point contacts: a soft-finger J_h would be 12 × 9, more constraint rows than joints, and its
    torsion rows would ask for contact torques about the normals that no joint torque produces (a 3-joint finger
    with a point tip cannot choose its spin about the normal independently of its tip's velocity). The controller
    therefore models the contacts the hand can actuate (point contacts, J_h 9 × 9), and MuJoCo's torsional
    friction is a passive reaction to the relative spin the kinematics impose: an unmodelled contact torque that
    the object feedback rejects. :func:`handdyn.run_grasp` includes that torsion in the cone margins of MuJoCo's
    forces (``|τ_n| ≤ γ f_n``).
    """
    R = float(radius)
    if not (np.isfinite(R) and R > 0):
        raise InputError(f"radius: expected a positive ball radius, got {radius!r}")
    az = np.radians(as_array(azimuths, "azimuths", (3,), batch=False))
    body = RigidBody.sphere(mass, R)
    g_po = make_se3(np.eye(3), [0.0, 0.0, height])
    f = _finger_edu()
    nominal = np.array([0.0, 0.7, -1.4])
    fingers, thetas = [], []
    for a in az:
        u = np.array([np.cos(a), np.sin(a), 0.0])
        target = np.array([0.0, 0.0, height]) + (R + tip_radius - depth) * u
        Rb = exp_so3([0.0, 0.0, a + np.pi / 2])
        tip0 = forward_kinematics(f, nominal)[:3, 3]
        ch = place_chain(f, make_se3(Rb, target - Rb @ tip0))
        thetas.append(_tip_ik(ch, target, nominal))
        fingers.append(ch)
    fset = ChainSet(fingers, gravity=np.array([0.0, 0.0, -9.81]))
    theta = np.concatenate(thetas)
    tips = SphereFingertips(R, tip_radius, k=3)
    hand = _hand_from_tips(fset, tips, theta, g_po, body, mu, fset.gravity, "TriFinger ball grasp")
    plant = mujoco_plant(fset, theta=theta, body=body, object_shape="sphere", object_size=R, g_po=g_po,
                         tip_radius=tip_radius, link_radius=0.008,
                         **_contact_options(mu, solref, solimp, impratio, timestep, noslip_iterations, contact,
                                            gamma))
    return GraspScene("TriFinger ball grasp", plant, hand, tips, theta, g_po)


#: Where the Allegro scenes' fingertips touch the ball, (latitude, longitude) in degrees in the ball's frame
#: (palm axes): where the fingertips of ``ALLEGRO_GRASP_THETA`` point at a 4 cm ball centred at (0.10, 0.01,
#: 0.03) (the built-in scene ``allegro-sphere.toml``).
ALLEGRO_BALL_CONTACTS = {"index": (36.264243, 99.537557), "middle": (72.273318, -127.658352),
                         "ring": (27.634558, -96.791145), "thumb": (-53.388955, 77.082541)}
_ALLEGRO_BOX_FACES = {"index": "+z", "middle": "+z", "ring": "+z", "thumb": "-z"}


def _allegro_fingers(fingers: Any, theta0: ArrayLike | None) -> tuple[list[Chain], FloatArray, list[str]]:
    """The chosen Allegro fingers (names of ``ALLEGRO_FINGERS``), the start posture of their inverse kinematics
    (k, 4) (default: their rows of ``ALLEGRO_GRASP_THETA``) and their names."""
    from .hands import ALLEGRO_GRASP_THETA

    names = [str(f) for f in fingers]
    if not names or len(set(names)) != len(names) or any(f not in ALLEGRO_FINGERS for f in names):
        raise InputError(f"fingers: expected distinct names among {ALLEGRO_FINGERS}, got {fingers!r}")
    chains = allegro_hand()
    idx = [ALLEGRO_FINGERS.index(f) for f in names]
    if theta0 is None:
        th0 = np.asarray(ALLEGRO_GRASP_THETA, dtype=float).reshape(4, 4)[idx]
    else:
        th0 = as_array(theta0, "theta0", (4 * len(idx),), batch=False).reshape(-1, 4)
    return [chains[i] for i in idx], th0, names


def _least_aligned(u: FloatArray) -> FloatArray:
    """Per row of unit vectors (k, 3), the coordinate axis least aligned with it (a tangent reference)."""
    out = np.zeros_like(u)
    out[np.arange(len(u)), np.argmin(np.abs(u), axis=1)] = 1.0
    return out


def _allegro_scene(name: str, chains: list[Chain], targets: FloatArray, th0: FloatArray, tips: Any, body: RigidBody,
                   g_po: FloatArray, contact: str, mu: float, gamma: float, shape: dict[str, Any],
                   mj: dict[str, Any]) -> GraspScene:
    """The scene of Allegro fingers whose tip centres are put on ``targets`` (k, 3) by inverse kinematics."""
    theta = np.concatenate([_tip_ik(c, tgt, q0) for c, tgt, q0 in zip(chains, targets, th0)])
    fset = ChainSet(chains, gravity=np.array([0.0, 0.0, -9.81]))
    hand = _hand_from_tips(fset, tips, theta, g_po, body, mu, fset.gravity, name, contact, gamma)
    plant = mujoco_plant(fset, theta=theta, body=body, g_po=g_po, tip_radius=float(tips.radii[0]),
                         link_radius=0.008, **shape, **mj)
    return GraspScene(name, plant, hand, tips, theta, g_po)


def _check_allegro_scalars(**values: Any) -> None:
    """The positive physical scalars of the Allegro scenes, checked by name before anything is built."""
    for name, v in values.items():
        as_scalar(v, name, positive=True)


def allegro_ball_scene(
    *,
    fingers: Any = ALLEGRO_FINGERS,
    contact: str = "soft",
    theta0: ArrayLike | None = None,
    mass: float = 0.1,
    radius: float = 0.04,
    centre: ArrayLike = (0.10, 0.01, 0.03),
    mu: float = 1.0,
    gamma: float = 0.01,
    tip_radius: float = 0.012,
    depth: float = 1e-5,
    solref: ArrayLike = (0.005, 1.0),
    solimp: ArrayLike = (0.99, 0.999, 0.001, 0.5, 2.0),
    impratio: float = 10.0,
    timestep: float = 1e-3,
    noslip_iterations: int = 0,
) -> GraspScene:
    r"""The Allegro hand (example-robot-data's URDF, 4 joints per finger) holding a solid ball with its fingertips.

    The ball (``radius``, ``mass``) has its centre at ``centre`` in the palm frame (gravity −z, the fingers
    pointing up) on a free joint. Each chosen finger (names of :data:`handdyn.chains.ALLEGRO_FINGERS`) touches
    it at :data:`ALLEGRO_BALL_CONTACTS` (where the fingertips of ``ALLEGRO_GRASP_THETA`` point at the ball):
    damped least squares from that posture puts the fingertip sphere (``tip_radius``, at the tool frame) there,
    sunk ``depth`` into the ball (``theta0`` (4k,): another start posture).
    ``contact="soft"``: soft fingers (MuJoCo condim 4, torsional friction γ m);
    ``"point"``: point contacts with friction (condim 3). Four soft fingers make J_h 16 × 16, three 12 × 12;
    point contacts make the hand redundant (12 × 16, 9 × 12). Contacts re-estimated by
    :class:`~handdyn.mujoco.SphereFingertips` (tangent references: the ball axis least aligned with each
    normal). MuJoCo options as :func:`planar_box_scene`.
    """
    _check_allegro_scalars(mass=mass, mu=mu, tip_radius=tip_radius, timestep=timestep)
    as_scalar(gamma, "gamma", finite=False)  # its range depends on the contact model: checked where it is used
    chains, th0, names = _allegro_fingers(fingers, theta0)
    R = float(radius)
    if not (np.isfinite(R) and R > 0):
        raise InputError(f"radius: expected a positive ball radius, got {radius!r}")
    c = as_array(centre, "centre", (3,), batch=False)
    la, lo = np.radians(np.array([ALLEGRO_BALL_CONTACTS[f] for f in names])).T
    u = np.column_stack([np.cos(la) * np.cos(lo), np.cos(la) * np.sin(lo), np.sin(la)])
    body = RigidBody.sphere(mass, R)
    tips = SphereFingertips(R, tip_radius, k=len(names), tangents=_least_aligned(u))
    mj = _contact_options(mu, solref, solimp, impratio, timestep, noslip_iterations, contact, gamma)
    return _allegro_scene(f"Allegro {len(names)}-finger ball grasp ({contact})", chains,
                          c + (R + tip_radius - depth) * u, th0, tips, body, make_se3(np.eye(3), c), contact, mu,
                          gamma, {"object_shape": "sphere", "object_size": R}, mj)


def allegro_box_scene(
    *,
    fingers: Any = ALLEGRO_FINGERS,
    contact: str = "soft",
    theta0: ArrayLike | None = None,
    mass: float = 0.1,
    size: ArrayLike | None = None,
    centre: ArrayLike | None = None,
    tilt_deg: float = 20.0,
    mu: float = 1.0,
    gamma: float = 0.01,
    tip_radius: float = 0.012,
    depth: float = 1e-5,
    solref: ArrayLike = (0.005, 1.0),
    solimp: ArrayLike = (0.99, 0.999, 0.001, 0.5, 2.0),
    impratio: float = 10.0,
    timestep: float = 1e-3,
    noslip_iterations: int = 0,
) -> GraspScene:
    r"""The Allegro hand holding a box between its fingers (on the top face) and its thumb (on the bottom face).

    The box (``size``, ``mass``) has its centre at ``centre`` in the palm frame (gravity −z) on a free joint,
    turned by ``tilt_deg`` about the palm's x axis. By default it is 6 cm × 20 cm across and as thick as the gap
    between the fingers' and the thumb's fingertip spheres of ``ALLEGRO_GRASP_THETA`` along the box's z axis
    (7.7 cm at the default tilt), centred between them at x = 0.10 (y = −4 mm, z = 12 mm).
    The index, middle and ring fingertips press on its +z face and
    the thumb on its −z face, each at the point of the face nearest the fingertip of ``ALLEGRO_GRASP_THETA``
    (damped least squares moves it there, its sphere sunk ``depth``). ``contact``, ``theta0`` as
    :func:`allegro_ball_scene`;
    contacts re-estimated by :class:`~handdyn.mujoco.BoxFingertips`.

    The tilt is what soft fingers need: an Allegro finger turns about its contact normal n only through its
    abduction joint (axis ≈ palm z) and its three parallel flexion joints (axis ≈ palm y); on a face with
    n = ±z the abduction must also give the fingertip's sideways motion, and the finger's 4 × 4 block of J_h is
    singular (cond ≈ 1e17). Turning the faces about x gives n a component along the flexion axes.
    """
    _check_allegro_scalars(mass=mass, mu=mu, tip_radius=tip_radius, timestep=timestep)
    as_scalar(gamma, "gamma", finite=False)  # its range depends on the contact model: checked where it is used
    chains, th0, names = _allegro_fingers(fingers, theta0)
    faces = [_ALLEGRO_BOX_FACES[f] for f in names]
    R = exp_so3([np.radians(float(tilt_deg)), 0.0, 0.0])
    nominal = np.array([forward_kinematics(ch, q)[:3, 3] for ch, q in zip(chains, th0)])
    if size is None or centre is None:
        h = nominal @ R[:, 2]  # heights of the nominal tips along the box's z axis
        top = float(np.mean([hi for hi, f in zip(h, faces) if f == "+z"] or [h.max()]))
        bottom = float(np.mean([hi for hi, f in zip(h, faces) if f == "-z"] or [h.min()]))
        c0 = np.array([0.10, 0.0, 0.0])
        c0 += (0.5 * (top + bottom) - c0 @ R[:, 2]) * R[:, 2]
        thick = top - bottom - 2 * (tip_radius - depth)
    sz = np.array([0.06, 0.2, thick]) if size is None else as_array(size, "size", (3,), batch=False)
    c = c0 if centre is None else as_array(centre, "centre", (3,), batch=False)
    half = sz / 2
    n = np.array([(1.0 if f[0] == "+" else -1.0) * R[:, 2] for f in faces])  # outward face normals (palm)
    dist = np.einsum("ki,ki->k", nominal - c, n) - (half[2] + tip_radius - depth)
    targets = nominal - dist[:, None] * n
    body = RigidBody.box(mass, sz)
    tips = BoxFingertips(half, faces, tip_radius)
    mj = _contact_options(mu, solref, solimp, impratio, timestep, noslip_iterations, contact, gamma)
    return _allegro_scene(f"Allegro {len(names)}-finger box grasp ({contact})", chains, targets, th0, tips, body,
                          make_se3(R, c), contact, mu, gamma, {"object_size": sz}, mj)



def _finger_edu() -> Chain:
    return chain_from_urdf(finger_edu_urdf(), tip="finger_tip_link")


def __dir__() -> list[str]:
    return list(__all__)

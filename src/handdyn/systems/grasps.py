r"""The book's grasps of a box, ready to use (MLS ch. 5 examples and §5.5 / §6.3).

* :func:`planar_two_finger_grasp`: a box held in the plane by two planar two-link fingers with point contacts
  with friction on opposite faces (MLS's planar grasp examples);
* :func:`three_soft_finger_grasp`: a box held by three soft fingers, a thumb opposing two fingers (contacts only);
* :func:`scara_two_finger_grasp`: two SCARA fingers (RRRP, as in MLS §3.2) squeezing a box with soft fingertips
  (MLS §5.5): each finger has one redundant joint and cannot rotate about the horizontal contact normal, so the
  grasp is **redundant** (:math:`\dim\mathcal N(J_h) = 2`) and **not manipulable** (the rotation of the box about
  the line through the contacts needs torsion the fingers cannot produce).

Each returns a :class:`BoxGrasp`: contacts on the box, the box pose in the palm frame, its mass and inertia and,
where the book has them, the finger chains with realistic link inertias and a posture whose fingertips sit on the
contact points (checked when the grasp is built).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_int, as_positive, as_scalar, check_instance
from ..chains import Chain, forward_kinematics, generalized_inertia, place_chain, planar_chain
from ..errors import ConstraintViolationError, InputError
from ..grasp import Contact, contact_frames, grasp_map, hand_jacobian_from_chains
from ..lie import lift_se2, make_se3, revolute_twist

__all__ = [
    "BoxGrasp",
    "planar_two_finger_grasp",
    "random_grasp_frames",
    "scara_finger",
    "scara_two_finger_grasp",
    "three_soft_finger_grasp",
]


def _box_inertia(mass: float, half: FloatArray) -> FloatArray:
    """Generalised inertia (6×6) of a solid box with half-extents ``half`` about its centre."""
    a, b, c = (2 * np.asarray(half, dtype=float)).tolist() + [0.0] * (3 - len(half))
    if len(half) == 2:  # planar: a thin plate, thickness equal to the smaller side
        c = min(a, b)
    I_c = mass / 12.0 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])
    return generalized_inertia(mass, I_c)


@dataclass(frozen=True, eq=False)
class BoxGrasp:
    r"""A grasp of a box: contacts, object pose and inertia, and optionally the fingers that make it.

    Attributes
    ----------
    name : str
    contacts : tuple of Contact
        Contact frames on the box (object frame *o* at the box centre, axes along its edges).
    g_po : ndarray, shape (4, 4) (planar (3, 3))
        Pose of the box in the palm frame *p*.
    half_extents : ndarray, shape (3,) (planar (2,))
    mass : float
        kg.
    inertia : ndarray, shape (6, 6)
        Generalised inertia of the box in *o* (centre of mass at the origin).
    fingers : tuple of Chain
        Finger *i* makes contact *i* with its tool point (base frames = palm); empty if the grasp has no fingers.
    theta : tuple of ndarray
        The fingers' joint angles in the grasp posture.
    description : str
    """

    name: str
    contacts: tuple[Contact, ...]
    g_po: FloatArray
    half_extents: FloatArray
    mass: float
    inertia: FloatArray
    fingers: tuple[Chain, ...] = ()
    theta: tuple[FloatArray, ...] = ()
    description: str = ""

    def __post_init__(self) -> None:
        if self.fingers:
            if len(self.fingers) != len(self.contacts) or len(self.theta) != len(self.contacts):
                raise InputError("fingers, theta: expected one finger and one posture per contact")
            err = self.fingertip_error()
            if err > 1e-9:
                raise ConstraintViolationError(
                    f"{self.name}: the fingertips are {err:.3g} m away from the contact points (inconsistent grasp)"
                )

    @property
    def planar(self) -> bool:
        """Whether the contacts (and g_po) are planar."""
        return self.contacts[0].planar

    @property
    def rotational_inertia(self) -> FloatArray:
        """The box's rotational inertia about its centre, in *o* (3, 3)."""
        return self.inertia[3:, 3:].copy()

    @property
    def G(self) -> FloatArray:
        """Grasp map (6 or 3, Σm)."""
        return grasp_map(self.contacts)

    @property
    def g_pcs(self) -> FloatArray:
        """Contact frames in the palm frame, :math:`g_{po} g_{oc_i}`, shape (k, 4, 4) (planar (k, 3, 3))."""
        return contact_frames(self.g_po, self.contacts)

    def J_h(self) -> FloatArray:
        """Hand Jacobian (Σm, Σn) at the grasp posture (needs fingers)."""
        if not self.fingers:
            raise InputError(f"{self.name}: this grasp has no finger chains")
        return hand_jacobian_from_chains(self.fingers, self.theta, self.g_pcs, self.contacts)

    def gravity_wrench(self, gravity: ArrayLike | None = None) -> FloatArray:
        r"""The wrench of gravity on the box in object body coordinates, :math:`(R_{po}^T m g, 0)` (force first).

        The contacts must supply :math:`G f = -F_{\mathrm{gravity}}` to hold the box. ``gravity`` is in the palm
        frame (default (0, 0, −9.81), planar (0, −9.81)).
        """
        if self.planar:
            g = np.array([0.0, -9.81]) if gravity is None else np.asarray(gravity, dtype=float)
            return np.concatenate([self.g_po[:2, :2].T @ (self.mass * g), [0.0]])
        g = np.array([0.0, 0.0, -9.81]) if gravity is None else np.asarray(gravity, dtype=float)
        return np.concatenate([self.g_po[:3, :3].T @ (self.mass * g), np.zeros(3)])

    def fingertip_error(self) -> float:
        """Largest distance between a fingertip (tool point) and its contact point, in metres."""
        frames = self.g_pcs
        worst = 0.0
        for ch, th, gpc in zip(self.fingers, self.theta, frames):
            tip = forward_kinematics(ch, th)[:3, 3]
            p = lift_se2(gpc)[:3, 3] if self.planar else gpc[:3, 3]
            worst = max(worst, float(np.linalg.norm(tip - p)))
        return worst


def _se2(angle: float, p: ArrayLike) -> FloatArray:
    c, s = np.cos(angle), np.sin(angle)
    g = np.eye(3)
    g[:2, :2] = [[c, -s], [s, c]]
    g[:2, 2] = p
    return g


def _ik_2r(x: float, y: float, l1: float, l2: float, elbow: float) -> tuple[float, float]:
    """Planar 2R inverse kinematics for a point (x, y) in the base frame; ``elbow`` = ±1 picks the branch."""
    c2 = (x * x + y * y - l1 * l1 - l2 * l2) / (2 * l1 * l2)
    if abs(c2) > 1:
        raise InputError(f"the point ({x:.3g}, {y:.3g}) is out of reach of links {l1}, {l2}")
    t2 = elbow * np.arccos(c2)
    t1 = np.arctan2(y, x) - np.arctan2(l2 * np.sin(t2), l1 + l2 * np.cos(t2))
    return float(t1), float(t2)


# ------------------------------------------------------------------------------------------ planar two fingers
def planar_two_finger_grasp(
    width: float = 0.06,
    height: float = 0.04,
    mu: float = 0.5,
    *,
    lengths: tuple[float, float] = (0.06, 0.05),
    masses: tuple[float, float] = (0.05, 0.03),
    mass: float = 0.1,
) -> BoxGrasp:
    r"""A box of ``width`` × ``height`` (m) held in the plane by two planar 2R fingers, point contacts with friction
    at the middle of its left and right faces.

    The palm frame has gravity along −y; the box centre is at (0, 0.05); the finger bases at (∓0.06, −0.02). The
    planar contact frames have their y axis along the inward normal. The grasp is force-closure for any μ > 0
    (the two contact forces can squeeze along the line through the contacts).
    """
    width, height = as_scalar(width, "width", positive=True), as_scalar(height, "height", positive=True)
    mu, mass = as_scalar(mu, "mu", positive=True), as_scalar(mass, "mass", positive=True)
    a, b = width / 2, height / 2
    g_po = _se2(0.0, [0.0, 0.05])
    contacts = (
        Contact(_se2(-np.pi / 2, [-a, 0.0]), "point", mu=mu, name="left"),  # y axis = +x
        Contact(_se2(np.pi / 2, [a, 0.0]), "point", mu=mu, name="right"),  # y axis = -x
    )
    fingers, thetas = [], []
    for side, base_x, elbow in ((-1.0, -0.06, 1.0), (1.0, 0.06, -1.0)):
        ch = planar_chain(lengths, masses, name="left finger" if side < 0 else "right finger")
        ch = place_chain(ch, make_se3(np.eye(3), [base_x, -0.02, 0.0]))
        target = g_po[:2, :2] @ np.array([side * a, 0.0]) + g_po[:2, 2] - np.array([base_x, -0.02])
        t1, t2 = _ik_2r(float(target[0]), float(target[1]), lengths[0], lengths[1], elbow)
        fingers.append(ch)
        thetas.append(np.array([t1, t2]))
    return BoxGrasp(
        name="planar two-finger grasp",
        contacts=contacts,
        g_po=g_po,
        half_extents=np.array([a, b]),
        mass=mass,
        inertia=_box_inertia(mass, np.array([a, b])),
        fingers=tuple(fingers),
        theta=tuple(thetas),
        description="a box held in the plane by two 2R fingers, point contacts with friction on opposite faces",
    )


# ------------------------------------------------------------------------------------------ three soft fingers
def three_soft_finger_grasp(
    half_extents: ArrayLike = (0.04, 0.03, 0.025),
    mu: float = 0.6,
    gamma: float = 0.005,
    *,
    spread: float = 0.015,
    mass: float = 0.2,
) -> BoxGrasp:
    r"""A box held by three soft fingers: a thumb on the middle of the −x face, two fingers on the +x face at
    y = ±``spread``. Force-closure; the box centre is 0.1 m above the palm.

    Contact frames: z axis along the inward normal (±x of the box), x axis along the box z axis.
    """
    half = as_positive(half_extents, "half_extents", (3,), what="half-extents (m)")
    mu, mass = as_scalar(mu, "mu", positive=True), as_scalar(mass, "mass", positive=True)
    gamma, spread = as_scalar(gamma, "gamma", nonnegative=True), as_scalar(spread, "spread")
    a = float(half[0])
    R_left = np.array([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]])  # x = box z, z = +x
    R_right = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])  # x = box z, z = -x
    contacts = (
        Contact(make_se3(R_left, [-a, 0.0, 0.0]), "soft", mu=mu, gamma=gamma, name="thumb"),
        Contact(make_se3(R_right, [a, spread, 0.0]), "soft", mu=mu, gamma=gamma, name="index"),
        Contact(make_se3(R_right, [a, -spread, 0.0]), "soft", mu=mu, gamma=gamma, name="middle"),
    )
    return BoxGrasp(
        name="three soft fingers on a box",
        contacts=contacts,
        g_po=make_se3(np.eye(3), [0.0, 0.0, 0.1]),
        half_extents=half,
        mass=mass,
        inertia=_box_inertia(mass, half),
        description="a thumb opposing two fingers on a box, soft-finger contacts",
    )


# ------------------------------------------------------------------------------------------ two SCARA fingers
def _rod(mass: float, length: float, radius: float, axis: int) -> FloatArray:
    """Inertia about the centre of a solid rod along ``axis``."""
    along = 0.5 * mass * radius**2
    across = mass * (3 * radius**2 + length**2) / 12.0
    d = np.full(3, across)
    d[axis] = along
    return np.diag(d)


def scara_finger(
    lengths: tuple[float, float, float] = (0.05, 0.04, 0.02),
    masses: tuple[float, float, float, float] = (0.12, 0.08, 0.03, 0.02),
    height: float = 0.02,
    *,
    name: str = "scara",
) -> Chain:
    r"""A SCARA finger (as in MLS §3.2): three revolute joints about z at (0, 0, 0), (l₁, 0, 0), (l₁ + l₂, 0, 0) and a
    prismatic joint along z; at θ = 0 the arm lies along x and the fingertip is at (l₁ + l₂ + l₃, 0, h).

    Links are aluminium-like rods of radius 6 mm (the last one a vertical 3 cm shaft carrying the fingertip), with
    their inertias about their centres of mass; gravity is −z.
    """
    l1, l2, l3 = as_positive(lengths, "lengths", (3,), what="link lengths (m)").tolist()
    masses = tuple(as_positive(masses, "masses", (4,), what="masses (kg)").tolist())
    height = as_scalar(height, "height", positive=True)
    lengths = (l1, l2, l3)
    x0 = [0.0, l1, l1 + l2]
    twists = [revolute_twist([0.0, 0.0, 1.0], [x, 0.0, 0.0]) for x in x0]
    twists.append(np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0]))
    r = 0.006
    frames, inertias = [], []
    for i, (L, m) in enumerate(zip(lengths, masses[:3])):
        frames.append(make_se3(np.eye(3), [x0[i] + L / 2, 0.0, 0.0]))
        inertias.append(generalized_inertia(m, _rod(m, L, r, axis=0)))
    frames.append(make_se3(np.eye(3), [l1 + l2 + l3, 0.0, height - 0.015]))
    inertias.append(generalized_inertia(masses[3], _rod(masses[3], 0.03, 0.004, axis=2)))
    return Chain(
        np.array(twists),
        make_se3(np.eye(3), [l1 + l2 + l3, 0.0, height]),
        np.array(frames),
        np.array(inertias),
        gravity=(0.0, 0.0, -9.81),
        joint_names=("theta1", "theta2", "theta3", "d4"),
        name=name,
    )


def scara_two_finger_grasp(
    half_extents: ArrayLike = (0.03, 0.04, 0.05),
    mu: float = 0.5,
    gamma: float = 0.005,
    *,
    mass: float = 0.15,
) -> BoxGrasp:
    r"""Two SCARA fingers squeezing a box with soft fingertips on the middles of its ±x faces (MLS §5.5).

    The palm frame has z up and the box centre at (0, 0, 0.05). Finger 1 stands at (−a − 0.06, −0.05, 0) and
    reaches the −x face with its last link along +x; finger 2 is its mirror image (rotated by π about z) at
    (a + 0.06, 0.05, 0). Each finger: :math:`J_{h,i}` (4×4) has rank 3, because a SCARA cannot turn about the
    horizontal contact normal, and one joint to spare; :math:`J_h` (8×8) has rank 6, :math:`\mathcal N(J_h)` and
    :math:`\mathcal N(J_h^T)` dimension 2: the grasp is redundant and not manipulable, yet force-closure.
    """
    half = as_positive(half_extents, "half_extents", (3,), what="half-extents (m)")
    mu, mass = as_scalar(mu, "mu", positive=True), as_scalar(mass, "mass", positive=True)
    gamma = as_scalar(gamma, "gamma", nonnegative=True)
    a = float(half[0])
    g_po = make_se3(np.eye(3), [0.0, 0.0, 0.05])
    R_left = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])  # x = +y, y = +z, z = +x
    R_right = np.array([[0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])  # x = -y, y = +z, z = -x
    contacts = (
        Contact(make_se3(R_left, [-a, 0.0, 0.0]), "soft", mu=mu, gamma=gamma, name="finger 1"),
        Contact(make_se3(R_right, [a, 0.0, 0.0]), "soft", mu=mu, gamma=gamma, name="finger 2"),
    )
    l1, l2, l3, h = 0.05, 0.04, 0.02, 0.02
    fingers, thetas = [], []
    for i, (sign, yaw) in enumerate(((-1.0, 0.0), (1.0, np.pi))):
        g_pb = make_se3(
            np.array([[np.cos(yaw), -np.sin(yaw), 0.0], [np.sin(yaw), np.cos(yaw), 0.0], [0.0, 0.0, 1.0]]),
            [sign * (a + l3 + 0.04), sign * 0.05, 0.0],
        )
        ch = place_chain(scara_finger(name=f"scara {i + 1}"), g_pb)
        tip_p = (g_po @ contacts[i].g_oc)[:3, 3]
        tip_b = g_pb[:3, :3].T @ (tip_p - g_pb[:3, 3])  # in the finger's base frame; last link along +x there
        wrist = tip_b[:2] - np.array([l3, 0.0])
        t1, t2 = _ik_2r(float(wrist[0]), float(wrist[1]), l1, l2, elbow=1.0)  # the two fingers are point-symmetric
        t3 = -(t1 + t2)  # last link heading 0 in the base frame (towards the box)
        d4 = float(tip_b[2] - h)
        fingers.append(ch)
        thetas.append(np.array([t1, t2, t3, d4]))
    return BoxGrasp(
        name="two SCARA fingers grasping a box",
        contacts=contacts,
        g_po=g_po,
        half_extents=half,
        mass=mass,
        inertia=_box_inertia(mass, half),
        fingers=tuple(fingers),
        theta=tuple(thetas),
        description="two SCARA (RRRP) fingers, soft fingertips on opposite faces: redundant and not manipulable",
    )


# ------------------------------------------------------------------------------------------ random grasps
def random_grasp_frames(
    rng: np.random.Generator,
    n: int,
    k: int,
    *,
    radius: float = 0.05,
    spread: float = 0.4,
    planar: bool = False,
) -> FloatArray:
    r"""Contact frames of ``n`` random ``k``-contact grasps of a ball of ``radius``, shape (n, k, 4, 4)
    (planar (n, k, 3, 3)), for tests and benchmarks.

    Contact points are uniform on the sphere (circle); each normal is the inward radial direction tilted by a
    random vector of size ~ ``spread`` (so that some grasps are force-closure and some are not), and the tangent
    axes are random.
    """
    check_instance(rng, np.random.Generator, "rng")
    n, k = as_int(n, "n", minimum=1), as_int(k, "k", minimum=1)
    radius, spread = as_scalar(radius, "radius", positive=True), as_scalar(spread, "spread", nonnegative=True)
    d = 2 if planar else 3
    P = rng.normal(size=(n, k, d))
    P /= np.linalg.norm(P, axis=-1, keepdims=True)
    nrm = -P + spread * rng.normal(size=(n, k, d))
    nrm /= np.linalg.norm(nrm, axis=-1, keepdims=True)
    if planar:
        g = np.zeros((n, k, 3, 3))
        g[..., :2, 1] = nrm  # y axis = inward normal
        g[..., 0, 0], g[..., 1, 0] = nrm[..., 1], -nrm[..., 0]  # x axis = y rotated by -90 degrees
        g[..., :2, 2] = radius * P
        g[..., 2, 2] = 1.0
        return g
    t = np.cross(nrm, rng.normal(size=(n, k, 3)))
    t /= np.linalg.norm(t, axis=-1, keepdims=True)
    g = np.zeros((n, k, 4, 4))
    g[..., :3, 0] = t
    g[..., :3, 1] = np.cross(nrm, t)
    g[..., :3, 2] = nrm
    g[..., :3, 3] = radius * P
    g[..., 3, 3] = 1.0
    return g


def __dir__() -> list[str]:  # dir() lists the API, not the imports
    return sorted(__all__)

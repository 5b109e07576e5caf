r"""Open kinematic chains in product-of-exponentials form (MLS chapter 3).

A :class:`Chain` is the constant model of MLS §3.2 and §4.2: joint twists :math:`\xi_i` written in the base frame
*s* at θ = 0, the tool pose :math:`g_{st}(0)`, the reference poses :math:`g_{sl_i}(0)` of the link frames and the
6×6 generalised inertias :math:`\mathcal M_i` of the links in those frames, gravity in *s* and optional viscous joint
damping. Functions of (chain, state) compute kinematics (this module) and dynamics (:mod:`handdyn.dynamics`);
all broadcast over leading batch axes of the state.

The forward kinematics is MLS (3.3),
:math:`g_{st}(\theta) = e^{\hat\xi_1\theta_1}\cdots e^{\hat\xi_n\theta_n} g_{st}(0)`, and the Jacobians are
MLS (3.54) (spatial, columns
:math:`\xi_i' = \mathrm{Ad}_{e^{\hat\xi_1\theta_1}\cdots e^{\hat\xi_{i-1}\theta_{i-1}}}\xi_i`) and MLS (3.55)
(body, :math:`J^b = \mathrm{Ad}^{-1}_{g_{st}} J^s`).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ._validation import FloatArray, as_array, check_finite, check_se3
from .errors import InputError, ShapeError
from .screw import ad, adjoint, adjoint_inv, exp_se3, hat_so3

if TYPE_CHECKING:  # pragma: no cover
    from .urdf import PinocchioBinding

__all__ = [
    "Chain",
    "body_jacobian",
    "body_jacobian_dot",
    "forward_kinematics",
    "generalized_inertia",
    "link_poses",
    "place_chain",
    "planar_chain",
    "spatial_jacobian",
    "spatial_jacobian_dot",
]


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=np.float64)  # a private copy
    a.setflags(write=False)
    return a


def generalized_inertia(mass: float, inertia: ArrayLike, com: ArrayLike = (0.0, 0.0, 0.0)) -> FloatArray:
    r"""The 6×6 generalised inertia of a rigid body in a frame *l*, for twists (v, ω) (MLS (4.18)).

    With the centre of mass at ``com`` = c in *l* and the rotational inertia :math:`\mathcal I_c` about the centre of
    mass (axes of *l*), the kinetic energy is :math:`\tfrac12 V^T \mathcal M V` with

    .. math:: \mathcal M = \begin{bmatrix} m I & -m\hat c \\ m\hat c & \mathcal I_c - m \hat c^2 \end{bmatrix},

    which reduces to MLS (4.18), diag(mI, 𝓘), when *l* sits at the centre of mass.

    Parameters
    ----------
    mass : float
        m > 0.
    inertia : array-like, shape (3, 3)
        :math:`\mathcal I_c`, symmetric positive semi-definite.
    com : array-like, shape (3,)
        Centre of mass in *l*.

    Returns
    -------
    ndarray, shape (6, 6)
    """
    if not np.isfinite(mass) or mass <= 0:
        raise InputError(f"mass: expected a positive number, got {mass!r}")
    I_c = as_array(inertia, "inertia", (3, 3), batch=False)
    if float(np.abs(I_c - I_c.T).max()) > 1e-12 * max(1.0, float(np.abs(I_c).max())):
        raise InputError("inertia: expected a symmetric 3x3 matrix")
    if float(np.linalg.eigvalsh(I_c).min()) < -1e-12 * max(1.0, float(np.abs(I_c).max())):
        raise InputError("inertia: expected a positive semi-definite matrix")
    c = as_array(com, "com", (3,), batch=False)
    C = hat_so3(c)
    M = np.zeros((6, 6))
    M[:3, :3] = mass * np.eye(3)
    M[:3, 3:] = -mass * C
    M[3:, :3] = mass * C
    M[3:, 3:] = I_c - mass * C @ C
    return M


@dataclass(frozen=True, eq=False, init=False)
class Chain:
    r"""An open chain in product-of-exponentials form (MLS §3.2, §4.2).

    Parameters
    ----------
    twists : array-like, shape (n, 6)
        Joint twists :math:`\xi_i = (v_i, \omega_i)` in the base frame *s* at θ = 0.
    g_st0 : array-like, shape (4, 4)
        Tool frame *t* at θ = 0.
    link_frames : array-like, shape (n, 4, 4)
        :math:`g_{sl_i}(0)`: the frame of link *i* (the body moved by joints 1…i) at θ = 0.
    link_inertias : array-like, shape (n, 6, 6)
        Generalised inertia :math:`\mathcal M_i` of link *i* in its frame *l_i* (see :func:`generalized_inertia`).
    gravity : array-like, shape (3,)
        Gravitational acceleration in *s*.
    damping : array-like, shape (n,), optional
        Viscous joint damping b_i ≥ 0: N contains the term b_i θ̇_i.
    joint_names : sequence of str, optional
    name : str, optional
    pinocchio : PinocchioBinding, optional
        Set by :func:`handdyn.chain_from_urdf`; enables ``backend="pinocchio"`` in the kinematics and dynamics
        functions.

    Examples
    --------
    A one-link pendulum about the z axis of *s* (gravity along −y), point mass 1 kg at distance 1:

    >>> import handdyn as hd
    >>> g_l0 = np.eye(4); g_l0[0, 3] = 1.0
    >>> pend = hd.Chain([hd.revolute_twist([0, 0, 1], [0, 0, 0])], g_l0, [g_l0],
    ...                 [hd.generalized_inertia(1.0, np.zeros((3, 3)))], gravity=(0, -9.81, 0))
    >>> pend.n, float(hd.mass_matrix(pend, [0.0])[0, 0])
    (1, 1.0)
    """

    twists: FloatArray
    g_st0: FloatArray
    link_frames: FloatArray
    link_inertias: FloatArray
    gravity: FloatArray
    damping: FloatArray
    joint_names: tuple[str, ...]
    name: str
    pinocchio: PinocchioBinding | None = field(repr=False)

    def __init__(
        self,
        twists: ArrayLike,
        g_st0: ArrayLike,
        link_frames: ArrayLike,
        link_inertias: ArrayLike,
        gravity: ArrayLike = (0.0, 0.0, -9.81),
        damping: ArrayLike | None = None,
        joint_names: tuple[str, ...] | list[str] = (),
        name: str = "",
        pinocchio: PinocchioBinding | None = None,
    ) -> None:
        tw = as_array(twists, "twists", (None, 6), batch=False)
        n = tw.shape[0]
        if n == 0:
            raise ShapeError("twists: expected at least one joint, got shape (0, 6)")
        check_finite(tw, "twists")
        for i, xi in enumerate(tw):
            w = np.linalg.norm(xi[3:])
            v = np.linalg.norm(xi[:3])
            if not (abs(w - 1.0) < 1e-9 or (w < 1e-12 and abs(v - 1.0) < 1e-9)):
                raise InputError(
                    f"twists[{i}]: expected a revolute twist with |omega| = 1 or a prismatic one with "
                    f"omega = 0 and |v| = 1, got |v| = {v:.6g}, |omega| = {w:.6g}"
                )
            if w > 0.5 and abs(float(xi[:3] @ xi[3:])) > 1e-9:
                raise InputError(
                    f"twists[{i}]: a revolute joint twist has zero pitch (v . omega = 0), got "
                    f"{float(xi[:3] @ xi[3:]):.3g}"
                )
        g0 = as_array(g_st0, "g_st0", (4, 4), batch=False)
        check_se3(g0, "g_st0")
        lf = as_array(link_frames, "link_frames", (n, 4, 4), batch=False)
        check_se3(lf, "link_frames")
        li = as_array(link_inertias, "link_inertias", (n, 6, 6), batch=False)
        check_finite(li, "link_inertias")
        if float(np.abs(li - np.swapaxes(li, 1, 2)).max()) > 1e-9 * max(1.0, float(np.abs(li).max())):
            raise InputError("link_inertias: expected symmetric 6x6 matrices")
        eig = np.linalg.eigvalsh(li)
        if float(eig.min()) < -1e-12 * max(1.0, float(np.abs(li).max())):
            raise InputError("link_inertias: expected positive semi-definite matrices")
        grav = as_array(gravity, "gravity", (3,), batch=False)
        check_finite(grav, "gravity")
        damp = np.zeros(n) if damping is None else as_array(damping, "damping", (n,), batch=False)
        if np.any(damp < 0) or not np.all(np.isfinite(damp)):
            raise InputError(f"damping: expected finite values >= 0, got {damp}")
        names = tuple(joint_names) if joint_names else tuple(f"joint_{i}" for i in range(n))
        if len(names) != n:
            raise ShapeError(f"joint_names: expected {n} names, got {len(names)}")
        for key, arr in (
            ("twists", tw),
            ("g_st0", g0),
            ("link_frames", lf),
            ("link_inertias", li),
            ("gravity", grav),
            ("damping", damp),
        ):
            object.__setattr__(self, key, _readonly(arr))
        object.__setattr__(self, "joint_names", names)
        object.__setattr__(self, "name", str(name))
        object.__setattr__(self, "pinocchio", pinocchio)

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.twists.shape[0])

    @property
    def is_revolute(self) -> np.ndarray:
        """(n,) bool: which joints are revolute (the others are prismatic)."""
        return np.linalg.norm(self.twists[:, 3:], axis=1) > 0.5

    def with_gravity(self, gravity: ArrayLike) -> Chain:
        """The same chain under another gravity vector (in its base frame)."""
        return replace(self, gravity=np.asarray(gravity, dtype=float))

    def __repr__(self) -> str:
        label = f" {self.name!r}" if self.name else ""
        return f"<Chain{label}: {self.n} joints {list(self.joint_names)}>"


def place_chain(chain: Chain, g_pb: ArrayLike) -> Chain:
    r"""The same chain with its base frame *b* placed at ``g_pb`` in a new frame *p* (e.g. the palm).

    Twists move by the adjoint, :math:`\xi_i \mapsto \mathrm{Ad}_{g_{pb}}\xi_i` (MLS (2.58)), poses by left
    multiplication, and gravity is re-expressed in *p*. Link inertias are in the link frames and do not change.

    Parameters
    ----------
    chain : Chain
    g_pb : array-like, shape (4, 4)

    Returns
    -------
    Chain
    """
    g = as_array(g_pb, "g_pb", (4, 4), batch=False)
    check_se3(g, "g_pb")
    binding = chain.pinocchio.placed(g) if chain.pinocchio is not None else None
    return replace(
        chain,
        twists=(adjoint(g) @ chain.twists.T).T,
        g_st0=g @ chain.g_st0,
        link_frames=g @ chain.link_frames,
        gravity=g[:3, :3] @ chain.gravity,
        pinocchio=binding,
    )


# ------------------------------------------------------------------------------------------ kinematics core
class Kinematics(NamedTuple):
    """Intermediate results shared by the kinematics and dynamics functions (private layout, public for reuse)."""

    prefix: FloatArray  # (..., n, 4, 4)  e^{ξ1θ1}···e^{ξiθi}
    xi: FloatArray  # (..., n, 6)       spatial joint twists ξ'_i (columns of J^s)
    g_st: FloatArray  # (..., 4, 4)


def _theta(chain: Chain, theta: ArrayLike, name: str = "theta") -> FloatArray:
    t = as_array(theta, name, (chain.n,))
    check_finite(t, name)
    return t


def kinematics(chain: Chain, theta: FloatArray) -> Kinematics:
    """Prefix products of the joint exponentials, spatial joint twists and the tool pose, batched."""
    n = chain.n
    E = exp_se3(chain.twists * theta[..., None])  # (..., n, 4, 4)
    prefix = np.empty(E.shape)
    prefix[..., 0, :, :] = E[..., 0, :, :]
    for i in range(1, n):
        prefix[..., i, :, :] = prefix[..., i - 1, :, :] @ E[..., i, :, :]
    xi = np.empty(theta.shape + (6,))
    xi[..., 0, :] = chain.twists[0]
    if n > 1:
        Ad = adjoint(prefix[..., : n - 1, :, :])  # (..., n-1, 6, 6)
        xi[..., 1:, :] = np.einsum("...ij,...j->...i", Ad, chain.twists[1:])
    g_st = prefix[..., n - 1, :, :] @ chain.g_st0
    return Kinematics(prefix, xi, g_st)


def _backend(chain: Chain, backend: str) -> bool:
    if backend == "poe":
        return False
    if backend == "pinocchio":
        if chain.pinocchio is None:
            raise InputError(
                "backend: 'pinocchio' needs a chain built by chain_from_urdf / hand_from_urdf; this chain has "
                "no Pinocchio model"
            )
        return True
    raise InputError(f"backend: expected 'poe' or 'pinocchio', got {backend!r}")


def forward_kinematics(chain: Chain, theta: ArrayLike, *, backend: str = "poe") -> FloatArray:
    r"""The tool pose :math:`g_{st}(\theta) = e^{\hat\xi_1\theta_1}\cdots e^{\hat\xi_n\theta_n}g_{st}(0)` (MLS (3.3)).

    Parameters
    ----------
    chain : Chain
    theta : array-like, shape (..., n)
    backend : {"poe", "pinocchio"}

    Returns
    -------
    ndarray, shape (..., 4, 4)
    """
    t = _theta(chain, theta)
    if _backend(chain, backend):
        return chain.pinocchio.batched(t, "forward_kinematics")  # type: ignore[union-attr]
    return kinematics(chain, t).g_st


def link_poses(chain: Chain, theta: ArrayLike) -> FloatArray:
    r"""The link poses :math:`g_{sl_i}(\theta) = e^{\hat\xi_1\theta_1}\cdots e^{\hat\xi_i\theta_i} g_{sl_i}(0)`
    (MLS (4.14)), shape (..., n, 4, 4)."""
    t = _theta(chain, theta)
    return kinematics(chain, t).prefix @ chain.link_frames


def spatial_jacobian(chain: Chain, theta: ArrayLike, *, backend: str = "poe") -> FloatArray:
    r"""The spatial manipulator Jacobian :math:`J^s_{st}(\theta) = [\xi_1\ \xi_2'\ \cdots\ \xi_n']` (MLS (3.54)).

    :math:`V^s_{st} = J^s_{st}\dot\theta`. Equals Pinocchio's frame Jacobian in ``WORLD`` reference when the base
    frame is the URDF world.

    Parameters
    ----------
    chain : Chain
    theta : array-like, shape (..., n)
    backend : {"poe", "pinocchio"}

    Returns
    -------
    ndarray, shape (..., 6, n)
    """
    t = _theta(chain, theta)
    if _backend(chain, backend):
        return chain.pinocchio.batched(t, "spatial_jacobian")  # type: ignore[union-attr]
    return np.swapaxes(kinematics(chain, t).xi, -1, -2)


def body_jacobian(chain: Chain, theta: ArrayLike, *, backend: str = "poe") -> FloatArray:
    r"""The body manipulator Jacobian :math:`J^b_{st}(\theta) = \mathrm{Ad}^{-1}_{g_{st}(\theta)} J^s_{st}(\theta)`
    (MLS (3.55)).

    :math:`V^b_{st} = J^b_{st}\dot\theta`. Equals Pinocchio's frame Jacobian in ``LOCAL`` reference.

    Parameters
    ----------
    chain : Chain
    theta : array-like, shape (..., n)
    backend : {"poe", "pinocchio"}

    Returns
    -------
    ndarray, shape (..., 6, n)
    """
    t = _theta(chain, theta)
    if _backend(chain, backend):
        return chain.pinocchio.batched(t, "body_jacobian")  # type: ignore[union-attr]
    k = kinematics(chain, t)
    return adjoint_inv(k.g_st) @ np.swapaxes(k.xi, -1, -2)


def _spatial_velocities(xi: FloatArray, dtheta: FloatArray) -> FloatArray:
    """V_i = Σ_{l ≤ i} ξ'_l θ̇_l, the spatial velocity of link i, shape (..., n, 6)."""
    return np.cumsum(xi * dtheta[..., None], axis=-2)


def _spatial_jacobian_dot(xi: FloatArray, dtheta: FloatArray) -> FloatArray:
    # d/dt ξ'_j = ad_{V_{j-1}} ξ'_j, with V_{j-1} the spatial velocity of link j-1 (V_0 = 0).
    V = _spatial_velocities(xi, dtheta)
    Vprev = np.zeros_like(V)
    Vprev[..., 1:, :] = V[..., :-1, :]
    cols = np.einsum("...ij,...j->...i", ad(Vprev), xi)
    return np.swapaxes(cols, -1, -2)


def spatial_jacobian_dot(chain: Chain, theta: ArrayLike, dtheta: ArrayLike, *, backend: str = "poe") -> FloatArray:
    r"""The time derivative of the spatial Jacobian along θ̇, exact.

    Column *j* is :math:`\dot\xi_j' = \sum_{l<j}[\xi_l', \xi_j']\dot\theta_l = \mathrm{ad}_{V^s_{j-1}}\xi_j'`, with
    :math:`V^s_{j-1}` the spatial velocity of link *j − 1*. Equals Pinocchio's
    ``getFrameJacobianTimeVariation(..., WORLD)``.

    Parameters
    ----------
    chain : Chain
    theta, dtheta : array-like, shape (..., n)

    Returns
    -------
    ndarray, shape (..., 6, n)
    """
    t = _theta(chain, theta)
    dt = _theta(chain, dtheta, "dtheta")
    if _backend(chain, backend):
        return chain.pinocchio.batched(t, "spatial_jacobian_dot", dt)  # type: ignore[union-attr]
    return _spatial_jacobian_dot(kinematics(chain, t).xi, dt)


def body_jacobian_dot(chain: Chain, theta: ArrayLike, dtheta: ArrayLike, *, backend: str = "poe") -> FloatArray:
    r"""The time derivative of the body Jacobian along θ̇, exact.

    From :math:`J^b = \mathrm{Ad}^{-1}_{g_{st}} J^s` and
    :math:`\tfrac{d}{dt}\mathrm{Ad}^{-1}_{g} = -\mathrm{Ad}^{-1}_{g}\,\mathrm{ad}_{V^s}`:
    :math:`\dot J^b = \mathrm{Ad}^{-1}_{g_{st}}(\dot J^s - \mathrm{ad}_{V^s_{st}} J^s)`.
    Equals Pinocchio's ``getFrameJacobianTimeVariation(..., LOCAL)``.

    Parameters
    ----------
    chain : Chain
    theta, dtheta : array-like, shape (..., n)

    Returns
    -------
    ndarray, shape (..., 6, n)
    """
    t = _theta(chain, theta)
    dt = _theta(chain, dtheta, "dtheta")
    if _backend(chain, backend):
        return chain.pinocchio.batched(t, "body_jacobian_dot", dt)  # type: ignore[union-attr]
    k = kinematics(chain, t)
    Js = np.swapaxes(k.xi, -1, -2)
    Vs = np.einsum("...ij,...j->...i", Js, dt)
    return adjoint_inv(k.g_st) @ (_spatial_jacobian_dot(k.xi, dt) - ad(Vs) @ Js)


def _as_chain(obj: Any, name: str = "chain") -> Chain:
    if not isinstance(obj, Chain):
        raise InputError(f"{name}: expected a handdyn.Chain, got {type(obj).__name__}")
    return obj


def planar_chain(
    lengths: ArrayLike,
    masses: ArrayLike,
    *,
    com_fractions: ArrayLike | None = None,
    inertias: ArrayLike | None = None,
    gravity: ArrayLike = (0.0, -9.81, 0.0),
    damping: ArrayLike | None = None,
    name: str = "planar",
) -> Chain:
    r"""A planar chain of revolute joints about the z axis, links along x at θ = 0 (MLS Example 4.3 style).

    Joint *i* sits at :math:`(\sum_{k<i} l_k, 0, 0)`; link *i* has mass m_i with its centre of mass at
    ``com_fractions[i]`` · l_i along the link (default ½, a uniform rod), and rotational inertia ``inertias[i]``
    about the z axis through its centre of mass (default :math:`m_i l_i^2/12`, a thin rod; the other two principal
    moments are set equal to it, which planar motion never excites). The tool frame is at the tip of the last
    link. Gravity defaults to −y, in the plane of motion.

    Parameters
    ----------
    lengths, masses : array-like, shape (n,)
    com_fractions, inertias, damping : array-like, shape (n,), optional
    gravity : array-like, shape (3,)

    Returns
    -------
    Chain
    """
    L = as_array(lengths, "lengths", (None,), batch=False)
    m = as_array(masses, "masses", (L.shape[0],), batch=False)
    n = L.shape[0]
    if n == 0 or np.any(L <= 0):
        raise InputError(f"lengths: expected positive link lengths, got {L}")
    if np.any(m <= 0):
        raise InputError(f"masses: expected positive masses, got {m}")
    r = np.full(n, 0.5) if com_fractions is None else as_array(com_fractions, "com_fractions", (n,), batch=False)
    Iz = m * L**2 / 12 if inertias is None else as_array(inertias, "inertias", (n,), batch=False)
    from .screw import revolute_twist

    x0 = np.concatenate([[0.0], np.cumsum(L)])
    twists = np.array([revolute_twist([0.0, 0.0, 1.0], [x0[i], 0.0, 0.0]) for i in range(n)])
    frames = np.tile(np.eye(4), (n, 1, 1))
    frames[:, 0, 3] = x0[:-1] + r * L  # link frames at the centres of mass
    inert = np.array([generalized_inertia(float(m[i]), float(Iz[i]) * np.eye(3)) for i in range(n)])
    g_st0 = np.eye(4)
    g_st0[0, 3] = x0[-1]
    return Chain(
        twists,
        g_st0,
        frames,
        inert,
        gravity=np.asarray(gravity, dtype=float),
        damping=damping,
        joint_names=tuple(f"joint_{i + 1}" for i in range(n)),
        name=name,
    )

r"""Open kinematic chains in product-of-exponentials form (MLS chapter 3).

A :class:`Chain` is the constant model of MLS §3.2 and §4.2: joint twists :math:`\xi_i` written in the base frame
*s* at θ = 0, the tool pose :math:`g_{st}(0)`, the reference poses :math:`g_{sl_i}(0)` of the link frames and the
6×6 generalised inertias :math:`\mathcal M_i` of the links in those frames, gravity in *s* and optional viscous joint
damping. Functions of (chain, state) compute kinematics (this module) and dynamics (:mod:`handdyn.chains`);
all broadcast over leading batch axes of the state.

The forward kinematics is MLS (3.3),
:math:`g_{st}(\theta) = e^{\hat\xi_1\theta_1}\cdots e^{\hat\xi_n\theta_n} g_{st}(0)`, and the Jacobians are
MLS (3.54) (spatial, columns
:math:`\xi_i' = \mathrm{Ad}_{e^{\hat\xi_1\theta_1}\cdots e^{\hat\xi_{i-1}\theta_{i-1}}}\xi_i`) and MLS (3.55)
(body, :math:`J^b = \mathrm{Ad}^{-1}_{g_{st}} J^s`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from .. import _compiled as _k
from .._validation import FloatArray, as_array, as_scalar, check_finite, check_se3
from ..errors import InputError, ShapeError
from ..lie import adjoint, hat_so3

if TYPE_CHECKING:  # pragma: no cover
    from ._urdf import PinocchioBinding

__all__ = [
    "AnyChain",
    "Chain",
    "ChainSet",
    "generalized_inertia",
    "place_chain",
    "planar_chain",
    "rigid_body_parameters",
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
    mass = as_scalar(mass, "mass", finite=False)
    if not np.isfinite(mass) or mass <= 0:
        raise InputError(f"mass: expected a positive number, got {mass!r}")
    I_c = as_array(inertia, "inertia", (3, 3), batch=False, finite=True)
    if float(np.abs(I_c - I_c.T).max()) > 1e-12 * max(1.0, float(np.abs(I_c).max())):
        raise InputError("inertia: expected a symmetric 3x3 matrix")
    if float(np.linalg.eigvalsh(I_c).min()) < -1e-12 * max(1.0, float(np.abs(I_c).max())):
        raise InputError("inertia: expected a positive semi-definite matrix")
    c = as_array(com, "com", (3,), batch=False, finite=True)
    C = hat_so3(c)
    M = np.zeros((6, 6))
    M[:3, :3] = mass * np.eye(3)
    M[:3, 3:] = -mass * C
    M[3:, :3] = mass * C
    M[3:, 3:] = I_c - mass * C @ C
    return M


def rigid_body_parameters(M: ArrayLike, name: str = "M") -> tuple[float, FloatArray, FloatArray]:
    r"""Mass, centre of mass and rotational inertia about the centre of mass of a generalised inertia.

    The inverse of :func:`generalized_inertia`: from
    :math:`\mathcal M = [[mI, -m\hat c], [m\hat c, \mathcal I_c - m\hat c^2]]`. Raises if ``M`` is not of this
    rigid-body form (to a relative 1e-9).

    Returns
    -------
    mass : float
    com : ndarray, shape (3,)
    inertia : ndarray, shape (3, 3)
    """
    M = as_array(M, name, (6, 6), batch=False, finite=True)
    scale = max(1.0, float(np.abs(M).max()))
    m = float(np.trace(M[:3, :3]) / 3)
    tol = 1e-9 * scale
    if float(np.abs(M[:3, :3] - m * np.eye(3)).max()) > tol or m < -tol:
        raise InputError(f"{name}: not the generalised inertia of a rigid body (upper-left block must be m*I, m >= 0)")
    if m <= tol:
        if float(np.abs(M[:3, 3:]).max()) > tol:
            raise InputError(f"{name}: a massless link cannot have a mass-offset block")
        return 0.0, np.zeros(3), M[3:, 3:].copy()
    C = M[3:, :3] / m  # = ĉ
    if float(np.abs(C + C.T).max()) * m > tol or float(np.abs(M[:3, 3:] + m * C).max()) > tol:
        raise InputError(f"{name}: not the generalised inertia of a rigid body (off-diagonal blocks must be ∓m*hat(c))")
    c = 0.5 * np.array([C[2, 1] - C[1, 2], C[0, 2] - C[2, 0], C[1, 0] - C[0, 1]])
    Cc = hat_so3(c)
    return m, c, M[3:, 3:] + m * Cc @ Cc


@dataclass(frozen=True, eq=False, init=False)
class Chain:
    r"""An open chain in product-of-exponentials form (MLS §3.2, §4.2).

    Parameters
    ----------
    twists : array-like, shape (n, 6)
        Joint twists :math:`\xi_i = (v_i, \omega_i)` in the base frame *s* at θ = 0. Revolute joints have
        ‖ω‖ = 1 and prismatic ones ω = 0, ‖v‖ = 1 when built with :func:`handdyn.revolute_twist` /
        :func:`handdyn.prismatic_twist`; any non-zero twist is accepted (a scaled or helical joint, as in
        Modern Robotics' examples), and every formula holds for it.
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

    Attributes
    ----------
    packed : handdyn._compiled.ChainPack
        The chain packed for the compiled kernels (one row per joint with its twist and link inertia, offsets,
        g_st(0), link frames, gravity, damping; read-only arrays), built once here; see its docstring for the fields.

    Examples
    --------
    A one-link pendulum about the z axis of *s* (gravity along −y), point mass 1 kg at distance 1:

    >>> import handdyn as hd
    >>> g_l0 = np.eye(4); g_l0[0, 3] = 1.0
    >>> pend = hd.Chain([hd.revolute_twist([0, 0, 1], [0, 0, 0])], g_l0, [g_l0],
    ...                 [hd.chains.generalized_inertia(1.0, np.zeros((3, 3)))], gravity=(0, -9.81, 0))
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
    packed: _k.ChainPack = field(init=False, repr=False)  # derived in __init__ for the compiled kernels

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
        norms = np.linalg.norm(tw, axis=1)
        if np.any(norms < 1e-12):
            i = int(np.argmin(norms))
            raise InputError(f"twists[{i}]: a joint twist must not be zero, got {tw[i]}")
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
        params = [rigid_body_parameters(li[i], f"link_inertias[{i}]") for i in range(n)]
        rows = _k.pack_rows(tw, lf, np.array([p[0] for p in params]), np.array([p[1] for p in params]),
                            np.array([p[2] for p in params]))
        object.__setattr__(self, "packed", _k.chain_pack(rows, g0, lf, grav, damp))

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.twists.shape[0])

    @property
    def is_revolute(self) -> np.ndarray:
        """(n,) bool: which joints rotate (ω ≠ 0); the others are prismatic."""
        return np.linalg.norm(self.twists[:, 3:], axis=1) > 1e-12

    def with_gravity(self, gravity: ArrayLike) -> Chain:
        """The same chain under another gravity vector (in its base frame)."""
        return replace(self, gravity=as_array(gravity, "gravity", (3,), batch=False, finite=True))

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
    if not isinstance(chain, Chain):
        raise InputError(f"chain: expected a handdyn.Chain, got {type(chain).__name__}")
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


@dataclass(frozen=True, eq=False, init=False)
class ChainSet:
    r"""Several open chains with a common base frame: the fingers of a hand, or two arms lifting an object.

    The kinematics and dynamics functions of :mod:`handdyn.chains` accept a ChainSet wherever they accept a
    :class:`Chain`. Its joint vector stacks the chains' joints in order, θ = (θ_1, …, θ_k) of size
    N = Σ n_i, and the results are assembled as for one system of N joints: M, C (N × N) block diagonal, N and τ
    (N,), Jacobians block diagonal (6k × N), forward kinematics (k, 4, 4) — one compiled call for all chains.

    Parameters
    ----------
    chains : sequence of Chain
    gravity : array-like, shape (3,), optional
        Gravity in the common base frame; default: the chains' gravity, which must then agree.
    name : str, optional

    Attributes
    ----------
    packed : handdyn._compiled.ChainPack
        All the chains packed for the compiled kernels (the chains' packs stacked, chain c owning the joints
        ``offsets[c]:offsets[c + 1]``, under the set's gravity), built once here. The kernels of :mod:`handdyn.hand`
        and :mod:`handdyn.control` take it for the fingers.

    Examples
    --------
    >>> import handdyn as hd
    >>> hand = hd.ChainSet(hd.allegro_hand())
    >>> hand.n, hand.k, hd.mass_matrix(hand, np.zeros(16)).shape
    (16, 4, (16, 16))
    """

    chains: tuple[Chain, ...]
    gravity: FloatArray
    damping: FloatArray
    name: str
    offsets: tuple[int, ...]
    packed: _k.ChainPack = field(init=False, repr=False)  # derived in __init__ for the compiled kernels
    link_frames: FloatArray = field(init=False, repr=False)

    def __init__(self, chains: Sequence[Chain], gravity: ArrayLike | None = None, name: str = "") -> None:
        if not isinstance(chains, Sequence) or isinstance(chains, str):
            raise InputError(f"chains: expected a sequence of Chains, got {type(chains).__name__}")
        chains = tuple(chains)
        if not chains:
            raise InputError("chains: expected at least one Chain, got none")
        for i, c in enumerate(chains):
            if not isinstance(c, Chain):
                raise InputError(f"chains[{i}]: expected a handdyn.Chain, got {type(c).__name__}")
        if gravity is None:
            grav = chains[0].gravity
            for i, c in enumerate(chains):
                if float(np.abs(c.gravity - grav).max()) > 1e-12:
                    raise InputError(
                        f"gravity: chains[{i}] has gravity {c.gravity} and chains[0] {grav}; pass gravity= to say "
                        "which acts on the set"
                    )
        else:
            grav = as_array(gravity, "gravity", (3,), batch=False)
            check_finite(grav, "gravity")
        offs = np.concatenate([[0], np.cumsum([c.n for c in chains])]).astype(np.int64)
        object.__setattr__(self, "chains", chains)
        object.__setattr__(self, "gravity", _readonly(grav))
        object.__setattr__(self, "damping", _readonly(np.concatenate([c.damping for c in chains])))
        object.__setattr__(self, "name", str(name))
        object.__setattr__(self, "offsets", tuple(int(o) for o in offs))
        object.__setattr__(self, "packed", _k.stack_packs([c.packed for c in chains], grav))
        object.__setattr__(self, "link_frames", _readonly(np.concatenate([c.link_frames for c in chains])))

    @property
    def n(self) -> int:
        """Total number of joints N."""
        return self.offsets[-1]

    @property
    def k(self) -> int:
        """Number of chains."""
        return len(self.chains)

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(nm for c in self.chains for nm in c.joint_names)

    def slices(self) -> list[slice]:
        """The slice of the stacked joint vector that belongs to each chain."""
        return [slice(a, b) for a, b in zip(self.offsets[:-1], self.offsets[1:])]

    def split(self, theta: ArrayLike) -> list[FloatArray]:
        """The stacked joint vector (..., N) split into the chains' (..., n_i)."""
        t = as_array(theta, "theta", (self.n,), finite=True)
        return [t[..., sl] for sl in self.slices()]

    def __repr__(self) -> str:
        label = f" {self.name!r}" if self.name else ""
        return f"<ChainSet{label}: {self.k} chains, {self.n} joints {[c.name for c in self.chains]}>"


#: A single chain or a set of chains: what the kinematics and dynamics functions accept.
AnyChain = Chain | ChainSet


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
    L = as_array(lengths, "lengths", (None,), batch=False, finite=True)
    m = as_array(masses, "masses", (None,), batch=False, finite=True)
    if m.shape != L.shape:
        raise ShapeError(f"masses: expected shape ({L.shape[0]},), got {m.shape} (one mass per entry of lengths)")
    n = L.shape[0]
    if n == 0 or np.any(L <= 0):
        raise InputError(f"lengths: expected positive link lengths, got {L}")
    if np.any(m <= 0):
        raise InputError(f"masses: expected positive masses, got {m}")
    r = np.full(n, 0.5) if com_fractions is None else as_array(com_fractions, "com_fractions", (n,), batch=False)
    Iz = m * L**2 / 12 if inertias is None else as_array(inertias, "inertias", (n,), batch=False)
    from ..lie import revolute_twist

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

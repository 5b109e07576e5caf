"""The robots of MLS §6.5.2 that are not made by attach: the leaves (:class:`ChainRobot`, :class:`TendonRobot`,
:class:`BodyRobot`, :class:`Coordinates`), the composite :class:`Stack`, and :func:`as_robot`.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from ... import _compiled as _k
from ..._validation import FloatArray, as_array, check_finite, check_se2, check_se3, renamed
from ...chains import AnyChain, Chain, ChainSet, RigidBody, as_chain, body_dynamics, dynamics_terms, gravity_forces
from ...errors import InputError
from ...lie import hat_se3, lift_se2, se3_tracking_errors
from ...tendons import TendonFinger
from .._tendon import TendonDrive
from ._base import Entry, NodeForces, NodeTerms, Robot, RobotState, _Context, _pair, _vector, _with_law


# --------------------------------------------------------------------------------------------------- chains
@dataclass(frozen=True, eq=False, init=False, repr=False)
class ChainRobot(Robot):
    """An open chain (or a :class:`~handdyn.ChainSet`) as a robot: x = θ, v = θ̇, M, C, N of MLS (4.23).

    Parameters
    ----------
    chain : Chain or ChainSet
    name : str, optional
        Default: the chain's name.
    """

    chain: AnyChain
    name: str
    _joint_torques: ClassVar[bool] = True

    def __init__(self, chain: AnyChain, name: str | None = None) -> None:
        c = as_chain(chain)
        object.__setattr__(self, "chain", c)
        object.__setattr__(self, "name", str(name) if name is not None else (c.name or "chain"))

    @property
    def dim(self) -> int:
        return self.chain.n

    def _configure(self, it: Iterator[Entry], measured: bool) -> RobotState:
        e = next(it)
        n = self.dim
        if measured:
            if not _pair(e):
                raise InputError(f"leaves: chain {self.name!r} measures its velocity: expected (theta, dtheta), "
                                 f"got {_describe(e)}")
            return RobotState(self, _vector(e[0], "theta", n), _vector(e[1], "dtheta", n))
        if _pair(e) and np.shape(e[0]) == (n,):
            raise InputError(f"leaves: chain {self.name!r} is in a payload (its velocity comes from above): expected "
                             "theta only, got (theta, dtheta)")
        return RobotState(self, _vector(e, "theta", n), None)

    def _terms(self, s: RobotState) -> NodeTerms:
        return NodeTerms(*dynamics_terms(self.chain, s.x, s.v))

    def _gravity(self, s: RobotState) -> FloatArray:
        return gravity_forces(self.chain, s.x)

    def _errors(self, s: RobotState, x_d: Any, v_d: ArrayLike, a_d: ArrayLike | None
                ) -> tuple[FloatArray, FloatArray, FloatArray]:
        n = self.dim
        e = s.x - _vector(x_d, "x_d", n)
        ev = s.v - _vector(v_d, "v_d", n)
        return e, ev, np.zeros(n) if a_d is None else _vector(a_d, "a_d", n)

    def _perturb(self, s: RobotState, h: float) -> RobotState:
        return replace(s, x=s.x + 1j * h * s.v)


def _describe(e: Entry) -> str:
    if isinstance(e, tuple | list):
        return f"a {type(e).__name__} of {len(e)} items with shapes {[np.shape(x) for x in e]}"
    return "None" if e is None else f"an array of shape {np.shape(e)}"


@dataclass(frozen=True, eq=False, init=False, repr=False)
class TendonRobot(ChainRobot):
    r"""A tendon-driven finger as a robot (MLS §6.4): the chain's M, C, N in joint coordinates, actuated by tendon
    tensions, :math:`\tau = P(\theta)f` with every :math:`f_i \ge f_{min}`.

    A force (joint torque) that comes down to this leaf is realised as tensions by its
    :class:`~handdyn.TendonDrive` (``NodeForces.input`` = f, ``NodeForces.realised`` = P f); with
    ``on_infeasible="hold"`` the drive's ``events`` record the ticks at which it held the last feasible tensions
    (``robot.node(name).drive.events``).

    Parameters
    ----------
    finger : TendonFinger
    drive : TendonDrive, optional
        Default ``TendonDrive(finger.network, f_min)`` with the keywords below.
    f_min, f_max, method
        For the default drive (see :class:`~handdyn.TendonDrive`).
    name : str, optional
    """

    finger: Any
    drive: Any

    def __init__(self, finger: Any, drive: Any = None, *, f_min: ArrayLike = 0.0, f_max: ArrayLike | None = None,
                 method: str = "min_norm", name: str | None = None) -> None:
        if not isinstance(finger, TendonFinger):
            raise InputError(f"finger: expected a handdyn.TendonFinger, got {type(finger).__name__}")
        d = TendonDrive(finger.network, f_min, f_max=f_max, method=method) if drive is None else drive
        if not isinstance(d, TendonDrive):
            raise InputError(f"drive: expected a handdyn.TendonDrive, got {type(d).__name__}")
        if d.network is not finger.network and d.network.n_joints != finger.chain.n:
            raise InputError(f"drive: its network has {d.network.n_joints} joints, the finger {finger.chain.n}")
        super().__init__(finger.chain, name if name is not None else (finger.name or finger.chain.name or "tendon"))
        object.__setattr__(self, "finger", finger)
        object.__setattr__(self, "drive", d)

    def _leaf(self, s: RobotState, F: FloatArray) -> tuple[FloatArray | None, FloatArray | None]:
        f = self.drive.tensions(s.x, F)
        return f, self.drive.torques(s.x, f)


# --------------------------------------------------------------------------------------------------- bodies
def _planar_hat(V: Any) -> Any:
    out = np.zeros((3, 3), dtype=np.result_type(V, float))
    out[0, 1], out[1, 0] = -V[2], V[2]
    out[:2, 2] = V[:2]
    return out


_PLANAR = [0, 1, 5]


@dataclass(frozen=True, eq=False, init=False, repr=False)
class BodyRobot(Robot):
    r"""A rigid body as a robot: pose g and body twist V, Newton–Euler in body coordinates (MLS (4.16)).

    Spatial: x = g ∈ SE(3) (4, 4), v = V^b = (v, ω) (6,), M, C, N of :func:`handdyn.body_dynamics` (frame at the
    centre of mass). Planar: x = g ∈ SE(2) (3, 3), v = (v_x, v_y, ω), :math:`M = \mathrm{diag}(m, m, I_{zz})`,
    :math:`C = \begin{bmatrix}0 & -m\omega & 0\\ m\omega & 0 & 0\\ 0&0&0\end{bmatrix}` (skew),
    :math:`N = (-mR^Tg_{xy}, 0)`.

    Parameters
    ----------
    body : RigidBody
    gravity : array-like, shape (3,)
        In the spatial frame (planar: its x and y components act).
    planar : bool
    name : str, optional
    """

    body: RigidBody
    gravity: FloatArray
    planar: bool
    name: str

    def __init__(self, body: RigidBody, gravity: ArrayLike = (0.0, 0.0, -9.81), *, planar: bool = False,
                 name: str | None = None) -> None:
        if not isinstance(body, RigidBody):
            raise InputError(f"body: expected a handdyn.RigidBody, got {type(body).__name__}")
        grav = as_array(gravity, "gravity", (3,), batch=False)
        check_finite(grav, "gravity")
        grav = grav.copy()
        grav.setflags(write=False)
        object.__setattr__(self, "body", body)
        object.__setattr__(self, "gravity", grav)
        object.__setattr__(self, "planar", bool(planar))
        object.__setattr__(self, "name", str(name) if name is not None else body.name)

    @property
    def dim(self) -> int:
        return 3 if self.planar else 6

    def _config(self, x: Any) -> FloatArray:
        shape = (3, 3) if self.planar else (4, 4)
        g = as_array(x, "g", shape, batch=False)
        if not (g.dtype == np.float64 and g.flags.c_contiguous and _k.all_finite(g)):  # compiled in the usual case
            check_finite(g, "g")
        if self.planar:
            check_se2(g, "g")
        else:
            check_se3(g, "g")
        return g

    def _configure(self, it: Iterator[Entry], measured: bool) -> RobotState:
        e = next(it)
        if measured:
            if not _pair(e):
                raise InputError(f"leaves: body {self.name!r} measures its velocity: expected (g, Vb), got "
                                 f"{_describe(e)}")
            return RobotState(self, self._config(e[0]), _vector(e[1], "Vb", self.dim))
        if e is None:
            return RobotState(self, None, None)
        if _pair(e):
            raise InputError(f"leaves: body {self.name!r} is a payload, its velocity follows from its fingers "
                             "(G^+T J dx_f): give its pose only (or use state_down with the measured velocity)")
        return RobotState(self, self._config(e), None)

    def _terms(self, s: RobotState) -> NodeTerms:
        if s.x is None:
            raise InputError(f"state: body {self.name!r} has no pose")
        if not self.planar:
            M, C, N = body_dynamics(self.body, s.x, s.v, self.gravity)
            return NodeTerms(np.array(M), C, N)
        m = self.body.mass
        w = s.v[2]
        M = np.diag([m, m, self.body.inertia[2, 2]])
        C = np.array([[0.0, -m * w, 0.0], [m * w, 0.0, 0.0], [0.0, 0.0, 0.0]])
        return NodeTerms(M, C, self._gravity(s))

    def _gravity(self, s: RobotState) -> FloatArray:
        if s.x is None:
            raise InputError(f"state: body {self.name!r} has no pose")
        m = self.body.mass
        if self.planar:
            N = np.zeros(3)
            N[:2] = -m * s.x[:2, :2].T @ self.gravity[:2]
            return N
        N = np.zeros(6)
        N[:3] = -m * s.x[:3, :3].T @ self.gravity
        return N

    def _errors(self, s: RobotState, x_d: Any, v_d: ArrayLike, a_d: ArrayLike | None
                ) -> tuple[FloatArray, FloatArray, FloatArray]:
        Vd = _vector(v_d, "v_d", self.dim)
        ad = None if a_d is None else _vector(a_d, "a_d", self.dim)
        if not self.planar:
            err = se3_tracking_errors(s.x, s.v, x_d, Vd, ad)  # validates g_d
            return err.e_g, err.e_V, err.a_d
        gd = self._config(x_d)
        lift = np.zeros(6)
        V6, Vd6 = lift.copy(), lift.copy()
        V6[_PLANAR], Vd6[_PLANAR] = s.v, Vd
        ad6 = None
        if ad is not None:
            ad6 = lift.copy()
            ad6[_PLANAR] = ad
        err = se3_tracking_errors(lift_se2(s.x), V6, lift_se2(gd), Vd6, ad6)
        return err.e_g[_PLANAR], err.e_V[_PLANAR], err.a_d[_PLANAR]

    def _perturb(self, s: RobotState, h: float) -> RobotState:
        Vh = _planar_hat(s.v) if self.planar else hat_se3(s.v)
        # g exp(ih V^) = g (I + ih V^) + O(h^2): the O(h^2) terms are real and ~1e-60
        return replace(s, x=s.x @ (np.eye(Vh.shape[0]) + 1j * h * Vh))


@dataclass(frozen=True, eq=False, init=False, repr=False)
class Coordinates(Robot):
    """Massless coordinates (M = C = N = 0): the payload of a change of coordinates, e.g. MLS's "finger" robot
    whose coordinates are the fingertip velocities (fingers attached to Coordinates by their Jacobian, G = I).

    Parameters
    ----------
    dim : int
    name : str
    """

    n: int
    name: str

    def __init__(self, dim: int, name: str = "coordinates") -> None:
        if isinstance(dim, bool) or not isinstance(dim, int | np.integer) or dim < 1:
            raise InputError(f"dim: expected a positive integer, got {dim!r}")
        object.__setattr__(self, "n", int(dim))
        object.__setattr__(self, "name", str(name))

    @property
    def dim(self) -> int:
        return self.n

    def _configure(self, it: Iterator[Entry], measured: bool) -> RobotState:
        e = next(it)
        if measured:
            raise InputError(f"leaves: Coordinates {self.name!r} can only be a payload (it has no dynamics of its "
                             "own to measure)")
        return RobotState(self, None if e is None else np.asarray(e), None)

    def _terms(self, s: RobotState) -> NodeTerms:
        d = self.n
        return NodeTerms(np.zeros((d, d)), np.zeros((d, d)), np.zeros(d))

    def _gravity(self, s: RobotState) -> FloatArray:
        return np.zeros(self.n)

    def _errors(self, s: RobotState, x_d: Any, v_d: ArrayLike, a_d: ArrayLike | None
                ) -> tuple[FloatArray, FloatArray, FloatArray]:
        if s.x is None:
            raise InputError(f"x_d: Coordinates {self.name!r} have no configuration (give attach a pose map)")
        x = as_array(s.x, "x", (self.n,), batch=False)
        return (x - _vector(x_d, "x_d", self.n), s.v - _vector(v_d, "v_d", self.n),
                np.zeros(self.n) if a_d is None else _vector(a_d, "a_d", self.n))

    def _perturb(self, s: RobotState, h: float) -> RobotState:
        return s if s.x is None else replace(s, x=np.asarray(s.x) + 1j * h * s.v)


# --------------------------------------------------------------------------------------------------- stack
@dataclass(frozen=True, eq=False, init=False, repr=False)
class Stack(Robot):
    """Several robots side by side: x a tuple of the children's, v and F stacked, M and C block diagonal, N
    stacked.

    Parameters
    ----------
    robots : sequence of Robot (or chains, tendon fingers)
    name : str
    """

    robots: tuple[Robot, ...]
    name: str
    offsets: tuple[int, ...] = field(repr=False)

    def __init__(self, robots: Sequence[Any], name: str = "stack") -> None:
        if not isinstance(robots, Sequence) or isinstance(robots, str):
            raise InputError(f"robots: expected a sequence of robots, got {type(robots).__name__}")
        with renamed(obj="robots"):
            rs = tuple(as_robot(r) for r in robots)
        if not rs:
            raise InputError("robots: expected at least one robot")
        _check_unique(rs)
        object.__setattr__(self, "robots", rs)
        object.__setattr__(self, "name", str(name))
        offs = np.concatenate([[0], np.cumsum([r.dim for r in rs])])
        object.__setattr__(self, "offsets", tuple(int(o) for o in offs))

    @property
    def dim(self) -> int:
        return self.offsets[-1]

    @property
    def children(self) -> tuple[Robot, ...]:
        return self.robots

    def _split(self, v: FloatArray) -> list[FloatArray]:
        return [v[a:b] for a, b in zip(self.offsets[:-1], self.offsets[1:])]

    def _configure(self, it: Iterator[Entry], measured: bool) -> RobotState:
        ch = tuple(r._configure(it, measured) for r in self.robots)
        v = np.concatenate([c.v for c in ch]) if all(c.v is not None for c in ch) else None
        return RobotState(self, tuple(c.x for c in ch), v, ch)

    def _fill_up(self, s: RobotState) -> RobotState:
        ch = tuple(r._fill_up(c) for r, c in zip(self.robots, s.children))
        return replace(s, v=np.concatenate([c.v for c in ch]), children=ch)

    def _fill_down(self, s: RobotState, v: FloatArray) -> RobotState:
        ch = tuple(r._fill_down(c, vi) for r, c, vi in zip(self.robots, s.children, self._split(v)))
        return replace(s, v=v, children=ch)

    def _terms(self, s: RobotState) -> NodeTerms:
        ts = [c.terms for c in s.children]
        import scipy.linalg  # deferred: scipy.linalg costs a visible share of import handdyn

        return NodeTerms(scipy.linalg.block_diag(*[t.M for t in ts]), scipy.linalg.block_diag(*[t.C for t in ts]),
                         np.concatenate([t.N for t in ts]))

    def _gravity(self, s: RobotState) -> FloatArray:
        return np.concatenate([c.gravity for c in s.children])

    def _errors(self, s: RobotState, x_d: Any, v_d: ArrayLike, a_d: ArrayLike | None
                ) -> tuple[FloatArray, FloatArray, FloatArray]:
        if not isinstance(x_d, tuple | list) or len(x_d) != len(self.robots):
            raise InputError(f"x_d: stack {self.name!r} expects a tuple of {len(self.robots)} desired configurations")
        vd = self._split(_vector(v_d, "v_d", self.dim))
        ad = [None] * len(self.robots) if a_d is None else self._split(_vector(a_d, "a_d", self.dim))
        parts = [r._errors(c, x, v, a) for r, c, x, v, a in zip(self.robots, s.children, x_d, vd, ad)]
        e, ev, a = (np.concatenate([p[i] for p in parts]) for i in range(3))
        return e, ev, a

    def _down(self, s: RobotState, F: FloatArray, ctx: _Context) -> NodeForces:
        F = _with_law(self, s, F, ctx)
        ch = tuple(r._down(c, Fi, ctx) for r, c, Fi in zip(self.robots, s.children, self._split(F)))
        return NodeForces(self, F, ch)

    def _perturb(self, s: RobotState, h: float) -> RobotState:
        ch = tuple(r._perturb(c, h) for r, c in zip(self.robots, s.children))
        return replace(s, x=tuple(c.x for c in ch), children=ch)



def _check_unique(robots: Sequence[Robot]) -> None:
    seen: dict[int, Robot] = {}
    for r in robots:
        for leaf in r.nodes:
            if id(leaf) in seen:
                raise InputError(
                    f"robots: the robot {leaf.name!r} appears twice in the tree; a robot is one mechanism "
                    "(make another ChainRobot/BodyRobot for a second copy)"
                )
            seen[id(leaf)] = leaf


def as_robot(obj: Any, gravity: ArrayLike | None = None) -> Robot:
    """A robot from a robot, a Chain or ChainSet (:class:`ChainRobot`), a TendonFinger (:class:`TendonRobot`) or
    a RigidBody (:class:`BodyRobot`, spatial, under ``gravity``: default (0, 0, −9.81))."""
    if isinstance(obj, Robot):
        return obj
    if isinstance(obj, Chain | ChainSet):
        return ChainRobot(obj)
    if isinstance(obj, TendonFinger):
        return TendonRobot(obj)
    if isinstance(obj, RigidBody):
        return BodyRobot(obj, (0.0, 0.0, -9.81) if gravity is None else gravity)
    raise InputError(f"obj: expected a handdyn robot, Chain, ChainSet, TendonFinger or RigidBody, got "
                     f"{type(obj).__name__}")



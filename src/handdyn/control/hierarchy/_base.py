"""The robot interface of MLS §6.5.2: :class:`Robot` (a mechanism with M v̇ + C v + N = F in its own coordinates),
its state tree :class:`RobotState` (state goes up, velocities down), the forces tree :class:`NodeForces` (forces go
down) and :class:`NodeTerms`; the concrete robots are in ``_robots.py`` and ``_attach.py``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, ClassVar, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ... import _compiled as _k
from ..._validation import FloatArray, as_array, check_finite
from ...errors import ConstraintViolationError, InputError, ShapeError

Entry = Any
Matrix = ArrayLike | Callable[["RobotState", "RobotState"], ArrayLike]


class NodeTerms(NamedTuple):
    """M, C, N of a robot in its own coordinates: ``M @ dv + C @ v + N = F``."""

    M: FloatArray
    C: FloatArray
    N: FloatArray


# ============================================================================================ states
@dataclass(frozen=True, eq=False)
class RobotState:
    r"""The state of a robot and of every node under it (a tree mirroring the robot's).

    Attributes
    ----------
    robot : Robot
    x : object
        Configuration in the node's own coordinates: θ (n,) for a chain, g (4, 4) or (3, 3) for a body, a tuple of
        the children's for a :class:`Stack`, the payload's for an attached robot (None for :class:`Coordinates`
        without a pose map).
    v : ndarray, shape (dim,)
        Velocity in the node's own coordinates.
    children : tuple of RobotState
        A stack's children; (fingers, payload) for an attached robot.
    J, G : ndarray or None
        An attached robot's constraint matrices at this configuration.
    residual : ndarray or None
        An attached robot's velocity-constraint residual :math:`J\dot x_f - G^Tv_p` when the state came up from
        measured finger velocities (zero for a consistent measurement).

    The dynamics terms are computed on first use and kept: :attr:`terms` (M, C, N), :attr:`gravity` (N at zero
    velocity), and for an attached robot :attr:`X` = J⁻¹Gᵀ and :attr:`dX`.
    """

    robot: Robot
    x: Any
    v: Any  # FloatArray, or None before the velocities are filled in
    children: tuple[RobotState, ...] = ()
    J: Any = field(default=None, repr=False)  # FloatArray for attached robots, else None
    G: Any = field(default=None, repr=False)
    Jinv: Any = field(default=None, repr=False)
    Gp: Any = field(default=None, repr=False)
    residual: Any = field(default=None, repr=False)

    @cached_property
    def terms(self) -> NodeTerms:
        """(M, C, N) in the node's coordinates."""
        self._need_v("terms")
        return self.robot._terms(self)

    @property
    def M(self) -> FloatArray:
        return self.terms.M

    @property
    def C(self) -> FloatArray:
        return self.terms.C

    @property
    def N(self) -> FloatArray:
        return self.terms.N

    @cached_property
    def gravity(self) -> FloatArray:
        """N at zero velocity (gravity, no damping), in the node's coordinates."""
        return self.robot._gravity(self)

    @cached_property
    def X(self) -> FloatArray:
        """Attached robots: :math:`X = J^{-1}G^T`, shape (n_f, d)."""
        if self.Jinv is None:
            if self.J is None:
                raise InputError(f"X: {self.robot.name!r} is not an attached robot")
            return np.asarray(np.linalg.solve(self.J, self.G.T))  # a state that keeps J only (hand_robot's)
        return self.Jinv @ self.G.T

    @cached_property
    def dX(self) -> FloatArray:
        r"""Attached robots: :math:`\dot X = J^{-1}(\dot G^T - \dot JX)`, shape (n_f, d)."""
        self._need_v("dX")
        return self.robot._dX(self)

    @property
    def fingers(self) -> RobotState:
        """Attached robots: the fingers' state."""
        if not self.robot._attached:
            raise InputError(f"fingers: {self.robot.name!r} is not an attached robot")
        return self.children[0]

    @property
    def payload(self) -> RobotState:
        """Attached robots: the payload's state."""
        if not self.robot._attached:
            raise InputError(f"payload: {self.robot.name!r} is not an attached robot")
        return self.children[1]

    @property
    def flat_x(self) -> FloatArray:
        """The configuration as one vector, for stacks of chains (their joint angles stacked)."""
        if isinstance(self.x, tuple):
            return np.concatenate([np.asarray(c.flat_x).ravel() for c in self.children])
        return np.asarray(self.x)

    def node(self, key: Robot | str) -> RobotState:
        """The state of a node of the tree, by robot or name."""
        for s in self.walk():
            if s.robot is key or (isinstance(key, str) and s.robot.name == key):
                return s
        raise InputError(f"node: no node {key if isinstance(key, str) else key.name!r} under {self.robot.name!r}")

    def walk(self) -> Iterator[RobotState]:
        """Every node's state, depth first (a node before its children)."""
        yield self
        for c in self.children:
            yield from c.walk()

    def _need_v(self, what: str) -> None:
        if self.v is None:
            raise InputError(f"{what}: the state of {self.robot.name!r} has no velocity yet")


@dataclass(frozen=True, eq=False)
class NodeForces:
    r"""Forces in the tree after :meth:`Robot.forces_down`: every node's force and every leaf's input.

    Attributes
    ----------
    robot : Robot
    F : ndarray, shape (dim,)
        The force wanted at this node (what came from above plus the node's own law).
    children : tuple of NodeForces
    f_c : ndarray or None
        Attached robots: the constraint (contact) forces :math:`\lambda = G^+F + f_N` the fingers are asked to
        apply to the payload (the part the fingers' own dynamics take is not included: see
        :meth:`Attached.constraint_forces`).
    input : ndarray or None
        Leaves: the actuator input (joint torques of a chain, tendon tensions of a tendon finger, the wrench of a
        body, which is zero for a passive payload).
    realised : ndarray or None
        Leaves: the generalised force the input produces (P f for tendons; F otherwise).
    """

    robot: Robot
    F: FloatArray
    children: tuple[NodeForces, ...] = ()
    f_c: FloatArray | None = None
    input: FloatArray | None = None
    realised: FloatArray | None = None

    def leaves(self) -> list[NodeForces]:
        """The leaves' forces, in the robot's leaf order."""
        if not self.children:
            return [self]
        return [leaf for c in self.children for leaf in c.leaves()]

    @property
    def torques(self) -> FloatArray:
        """The joint torques of every chain and tendon leaf, stacked in leaf order (realised torques P f for
        tendon fingers): for a hand, all fingers' torques in finger order."""
        parts = [np.asarray(leaf.realised) for leaf in self.leaves() if leaf.robot._joint_torques]
        return np.concatenate(parts) if parts else np.zeros(0)

    @property
    def inputs(self) -> list[FloatArray | None]:
        """Each leaf's actuator input, in leaf order."""
        return [leaf.input for leaf in self.leaves()]

    def node(self, key: Robot | str) -> NodeForces:
        """The forces at a node, by robot or name."""
        stack = [self]
        while stack:
            nf = stack.pop(0)
            if nf.robot is key or (isinstance(key, str) and nf.robot.name == key):
                return nf
            stack.extend(nf.children)
        raise InputError(f"node: no node {key if isinstance(key, str) else key.name!r} under {self.robot.name!r}")


class _Context(NamedTuple):
    laws: Mapping[Robot, Callable[[RobotState, float], ArrayLike]]
    internal: Mapping[Robot, Any]
    t: float




# ============================================================================================ robots
class Robot:
    """A robot of MLS §6.5.2: a mechanism with dynamics M v̇ + C v + N = F in its own coordinates.

    Subclasses: :class:`ChainRobot`, :class:`TendonRobot`, :class:`BodyRobot`, :class:`Coordinates`,
    :class:`Stack`, :class:`Attached` (made by :func:`attach`). Robots are immutable model objects compared by
    identity; states are :class:`RobotState` trees.
    """

    name: str
    _attached: ClassVar[bool] = False  # made by attach (fingers and payload; X, dX, constraint matrices)
    _joint_torques: ClassVar[bool] = False  # a leaf whose realised force is joint torques (chains, tendon fingers)

    # -- structure ---------------------------------------------------------------------------------------------
    @property
    def dim(self) -> int:
        """Number of velocity coordinates."""
        raise NotImplementedError

    @property
    def children(self) -> tuple[Robot, ...]:
        return ()

    @property
    def leaves(self) -> tuple[Robot, ...]:
        """The leaf robots, depth first: the order of the entries of :meth:`state_up`."""
        if not self.children:
            return (self,)
        return tuple(leaf for c in self.children for leaf in c.leaves)

    @property
    def nodes(self) -> tuple[Robot, ...]:
        """Every node, depth first (a node before its children)."""
        return (self,) + tuple(n for c in self.children for n in c.nodes)

    def node(self, key: Robot | str) -> Robot:
        """A node of the tree, by robot or name."""
        for n in self.nodes:
            if n is key or (isinstance(key, str) and n.name == key):
                return n
        raise InputError(f"node: no node {key if isinstance(key, str) else key.name!r} in robot {self.name!r}; "
                         f"nodes: {[n.name for n in self.nodes]}")

    def tree(self, indent: str = "") -> str:
        """The tree as text, one node a line."""
        lines = [f"{indent}{self.name} [{self._kind}, dim {self.dim}]"]
        for c in self.children:
            lines.append(c.tree(indent + "  "))
        return "\n".join(lines)

    # -- state queries -----------------------------------------------------------------------------------------
    def state_up(self, leaves: Sequence[Entry], *, vtol: float | None = None) -> RobotState:
        r"""Every node's state from the leaves' measurements: state goes up the tree (as in the hierarchical
        grasping controller of MLS §6.5.2).

        Parameters
        ----------
        leaves : sequence
            One entry per leaf, in :attr:`leaves` order. Leaves whose velocity is measured (the fingers of every
            attached robot, and a lone root) take a pair ``(x, v)``: ``(theta, dtheta)`` for a chain or tendon
            finger, ``(g, Vb)`` for a body. A payload's velocity follows from its fingers,
            :math:`v_p = G^{+T}J\dot x_f`, so payload leaves take their configuration only: ``g`` for a body (or
            None when the attach has a pose map :math:`x_p = g(x_f)`), None for :class:`Coordinates`; the chains
            of a payload subtree take ``theta`` only.
        vtol : float, optional
            If given, raise :class:`~handdyn.errors.ConstraintViolationError` when a measured finger velocity
            violates a constraint, :math:`\|J\dot x_f - G^Tv_p\| > \text{vtol}` (the residual is kept in
            ``state.residual`` either way).

        Returns
        -------
        RobotState
        """
        it = _entries(self, leaves)
        s = self._configure(it, measured=True)
        _finish(it, self)
        s = self._fill_up(s)
        if vtol is not None:
            for node in s.walk():
                if node.residual is not None:
                    r = float(np.linalg.norm(node.residual))
                    if r > vtol:
                        raise ConstraintViolationError(
                            f"leaves: the measured finger velocities of {node.robot.name!r} violate its constraint "
                            f"J dx_f = G^T v_p by {r:.3g} (vtol {vtol:g})"
                        )
        return s

    def state_down(self, configs: Sequence[Entry], v: ArrayLike) -> RobotState:
        r"""Every node's state from the leaves' configurations and the root's velocity: velocities go down,
        :math:`\dot x_f = J^{-1}G^Tv_p` at every attached robot.

        Parameters
        ----------
        configs : sequence
            One configuration per leaf in :attr:`leaves` order (θ, g, or None for a payload given by a pose map).
        v : array-like, shape (dim,)
            The root's velocity (for a hand holding an object: the object's body twist).
        """
        it = _entries(self, configs)
        s = self._configure(it, measured=False)
        _finish(it, self)
        vv = as_array(v, "v", (self.dim,), batch=False)
        _finite(vv, "v")
        return self._fill_down(s, vv)

    def forward_dynamics(self, state: RobotState, F: ArrayLike) -> FloatArray:
        r""":math:`\dot v = M^{-1}(F - Cv - N)` in the node's coordinates, shape (dim,)."""
        FF = as_array(F, "F", (self.dim,), batch=False)
        M, C, N = _state_of(self, state).terms
        return np.linalg.solve(M, FF - C @ state.v - N)

    def tracking_errors(self, state: RobotState, x_d: Any, v_d: ArrayLike, a_d: ArrayLike | None = None
                        ) -> tuple[FloatArray, FloatArray, FloatArray]:
        r"""The node's tracking errors (e, e_v) and feed-forward acceleration a in its own coordinates, with
        :math:`\dot e_v = \dot v - a` (see :func:`node_computed_torque` for each kind of node).

        Returns
        -------
        e, e_v, a : ndarray, shape (dim,)
        """
        return self._errors(_state_of(self, state), x_d, v_d, a_d)

    def forces_down(
        self, state: RobotState, F: ArrayLike, internal: Mapping[Robot | str, Any] | None = None
    ) -> NodeForces:
        r"""A wanted force at this node, sent down to the leaves (τ = Jᵀ(G⁺F + f_N) at each attached robot).

        Parameters
        ----------
        state : RobotState
            This robot's state (from :meth:`state_up` or :meth:`state_down`).
        F : array-like, shape (dim,)
        internal : mapping, optional
            Internal forces :math:`f_N \in \mathcal N(G)` per attached robot (by robot or name): arrays of shape
            (m,) or callables ``f(state_of_that_node, t)``.

        Returns
        -------
        NodeForces
        """
        s = _state_of(self, state)
        FF = as_array(F, "F", (self.dim,), batch=False)
        check_finite(FF, "F")
        ctx = _Context({}, _resolve(self, internal or {}, "internal", attached=True), 0.0)
        return self._down(s, FF, ctx)

    # -- per-class implementation ------------------------------------------------------------------------------
    def _configure(self, it: Iterator[Entry], measured: bool) -> RobotState:
        raise NotImplementedError

    def _fill_up(self, s: RobotState) -> RobotState:
        return s

    def _fill_down(self, s: RobotState, v: FloatArray) -> RobotState:
        return _with_v(s, v)

    def _terms(self, s: RobotState) -> NodeTerms:
        raise NotImplementedError

    def _gravity(self, s: RobotState) -> FloatArray:
        raise NotImplementedError

    def _errors(self, s: RobotState, x_d: Any, v_d: ArrayLike, a_d: ArrayLike | None
                ) -> tuple[FloatArray, FloatArray, FloatArray]:
        raise NotImplementedError

    def _config(self, x: Any) -> Any:
        """Validate a configuration of this robot (used for pose maps)."""
        return x

    def _leaf(self, s: RobotState, F: FloatArray) -> tuple[FloatArray | None, FloatArray | None]:
        return F, F

    def _down(self, s: RobotState, F: FloatArray, ctx: _Context) -> NodeForces:
        F = _with_law(self, s, F, ctx)
        inp, real = self._leaf(s, F)
        return NodeForces(self, F, input=inp, realised=real)

    def _dX(self, s: RobotState) -> FloatArray:
        raise InputError(f"dX: {self.name!r} is not an attached robot")

    def _perturb(self, s: RobotState, h: float) -> RobotState:
        """The state with its configuration moved by i·h along its velocity (complex step)."""
        raise InputError(f"dJ: complex-step derivatives are not available through {type(self).__name__}")

    @property
    def _kind(self) -> str:
        return "Attached" if self._attached else type(self).__name__

    def __repr__(self) -> str:
        return f"<{self._kind} {self.name!r}: dim {self.dim}>"


def _entries(robot: Robot, leaves: Sequence[Entry]) -> Iterator[Entry]:
    if isinstance(leaves, Mapping) or isinstance(leaves, (str, bytes)) or not isinstance(leaves, Sequence):
        raise InputError(
            f"leaves: expected a sequence with one entry per leaf ({[r.name for r in robot.leaves]}), got "
            f"{type(leaves).__name__}"
        )
    if len(leaves) != len(robot.leaves):
        raise ShapeError(
            f"leaves: expected {len(robot.leaves)} entries, one per leaf {[r.name for r in robot.leaves]}, got "
            f"{len(leaves)}"
        )
    return iter(leaves)


def _finish(it: Iterator[Entry], robot: Robot) -> None:
    if next(it, _SENTINEL) is not _SENTINEL:  # pragma: no cover - guarded by the length check
        raise ShapeError(f"leaves: too many entries for robot {robot.name!r}")


_SENTINEL = object()


def _state_of(robot: Robot, state: RobotState) -> RobotState:
    if not isinstance(state, RobotState) or state.robot is not robot:
        got = state.robot.name if isinstance(state, RobotState) else type(state).__name__
        raise InputError(f"state: expected a state of robot {robot.name!r} (from state_up/state_down), got {got!r}")
    if state.v is None:
        raise InputError(f"state: the state of {robot.name!r} has no velocity")
    return state


def _pair(entry: Entry) -> bool:
    return (isinstance(entry, tuple | list) and len(entry) == 2
            and all(np.ndim(e) >= 1 for e in entry))


def _vector(x: Any, name: str, n: int) -> FloatArray:
    a = as_array(x, name, (n,), batch=False)
    _finite(a, name)
    return a


def _finite(a: FloatArray, name: str) -> None:
    """check_finite, by the compiled all_finite for a float64 vector (the usual case; the message names it)."""
    if not (a.dtype == np.float64 and a.ndim == 1 and _k.all_finite(a)):
        check_finite(a, name)


def _with_v(s: RobotState, v: Any) -> RobotState:
    """``replace(s, v=v)`` without dataclasses.replace's field introspection (a tick builds a few of these)."""
    return RobotState(s.robot, s.x, v, s.children, s.J, s.G, s.Jinv, s.Gp, s.residual)


def _with_law(robot: Robot, s: RobotState, F: FloatArray, ctx: _Context) -> FloatArray:
    law = ctx.laws.get(robot)
    if law is None:
        return F
    extra = as_array(law(s, ctx.t), f"law at {robot.name!r}", (robot.dim,), batch=False)
    check_finite(extra, f"law at {robot.name!r}")
    return F + extra


def _resolve(robot: Robot, mapping: Mapping[Robot | str, Any], what: str, attached: bool = False
             ) -> dict[Robot, Any]:
    """A mapping from nodes (robots or names) to values, keyed by the robots (attached robots only if asked)."""
    if not isinstance(mapping, Mapping):
        raise InputError(f"{what}: expected a mapping from nodes (robots or names) to values, got "
                         f"{type(mapping).__name__}")
    out: dict[Robot, Any] = {}
    for key, val in mapping.items():
        node = robot.node(key)
        if attached and not node._attached:
            raise InputError(f"{what}: node {node.name!r} is a {type(node).__name__}, expected an attached robot")
        out[node] = val
    return out

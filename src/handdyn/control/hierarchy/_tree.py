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

import warnings
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Any, NamedTuple

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike

from ..._validation import FloatArray, as_array, check_finite, check_se3
from ...chains import AnyChain, Chain, ChainSet, RigidBody, as_chain, body_dynamics, dynamics_terms, gravity_forces
from ...errors import ConstraintViolationError, InputError, ShapeError, SingularConfigurationError
from ...lie import hat_se3
from .._joint import gain_matrix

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

_SINGULAR_RTOL = 1e-10  # J is singular when σ_min ≤ 1e-10 σ_max (as hand.py's J_h check)
_RANK_RTOL = 1e-10  # G G^T is singular when λ_min ≤ 1e-10 λ_max (G not of full row rank)
_INTERNAL_RTOL = 1e-9  # |G f_N| ≤ 1e-9 |G| |f_N|: f_N is internal (rounding of a null-space basis is ~1e-15)
_CSTEP = 1e-30  # complex step: the O(h²) truncation error is 1e-60 relative, far below rounding

Entry = Any
Matrix = ArrayLike | Callable[["RobotState", "RobotState"], ArrayLike]


class NodeTerms(NamedTuple):
    """M, C, N of a robot in its own coordinates: ``M @ dv + C @ v + N = F``."""

    M: FloatArray
    C: FloatArray
    N: FloatArray


# ============================================================================================ the formula
def constraint_map(
    J: ArrayLike, G: ArrayLike, dJ: ArrayLike | None = None, dG: ArrayLike | None = None
) -> tuple[FloatArray, FloatArray]:
    r"""The velocity map of a constraint :math:`J\dot x_f = G^Tv_p` and its exact time derivative.

    .. math:: X = J^{-1}G^T, \qquad \dot X = \tfrac{d}{dt}(J^{-1}G^T) = J^{-1}(\dot G^T - \dot JX).

    Parameters
    ----------
    J : array-like, shape (m, m)
        Square and invertible.
    G : array-like, shape (d, m)
    dJ, dG : array-like, optional
        Time derivatives along the motion (default zero: constant matrices).

    Returns
    -------
    X : ndarray, shape (m, d)
    dX : ndarray, shape (m, d)

    Raises
    ------
    SingularConfigurationError
        If J is singular.
    """
    Jm = as_array(J, "J", (None, None), batch=False)
    m = Jm.shape[1]
    if Jm.shape[0] != m:
        raise ShapeError(f"J: expected a square matrix, got shape {Jm.shape}")
    Gm = as_array(G, "G", (None, m), batch=False)
    Ji = _inverse(Jm, "J")
    X = Ji @ Gm.T
    rhs = np.zeros_like(X) if dG is None else as_array(dG, "dG", Gm.shape, batch=False).T.copy()
    if dJ is not None:
        rhs -= as_array(dJ, "dJ", Jm.shape, batch=False) @ X
    return X, Ji @ rhs


def attach_terms(
    fingers: tuple[ArrayLike, ArrayLike, ArrayLike],
    payload: tuple[ArrayLike, ArrayLike, ArrayLike],
    X: ArrayLike,
    dX: ArrayLike,
) -> NodeTerms:
    r"""The attach formula (MLS §6.5.2): the dynamics of fingers and payload under :math:`\dot x_f = Xv_p`.

    .. math:: \tilde M = M_p + X^TM_fX, \quad \tilde C = C_p + X^T(C_fX + M_f\dot X), \quad \tilde N = N_p + X^TN_f,

    with :math:`X = J^{-1}G^T` and :math:`\dot X` from :func:`constraint_map`; MLS writes
    :math:`\tilde M = M_p + GJ^{-T}M_fJ^{-1}G^T` and
    :math:`\tilde C = C_p + GJ^{-T}C_fJ^{-1}G^T + GJ^{-T}M_f\tfrac{d}{dt}(J^{-1}G^T)`.

    Parameters
    ----------
    fingers : (M_f, C_f, N_f)
        Shapes (n, n), (n, n), (n,).
    payload : (M_p, C_p, N_p)
        Shapes (d, d), (d, d), (d,).
    X, dX : array-like, shape (n, d)

    Returns
    -------
    NodeTerms
        (M̃, C̃, Ñ), shapes (d, d), (d, d), (d,).

    Examples
    --------
    A point mass m_f moved by a massless lever of ratio 2 (x_f = 2 x_p) adds 4 m_f to the payload's mass:

    >>> import numpy as np
    >>> t = attach_terms((np.eye(1), np.zeros((1, 1)), np.zeros(1)), (np.eye(1), np.zeros((1, 1)), np.zeros(1)),
    ...                  [[2.0]], [[0.0]])
    >>> float(t.M[0, 0])
    5.0
    """
    Mf, Cf, Nf = (np.asarray(a, dtype=np.float64) for a in fingers)
    Mp, Cp, Np_ = (np.asarray(a, dtype=np.float64) for a in payload)
    Xm = np.asarray(X, dtype=np.float64)
    dXm = np.asarray(dX, dtype=np.float64)
    XT = Xm.T
    return NodeTerms(Mp + XT @ Mf @ Xm, Cp + XT @ (Cf @ Xm + Mf @ dXm), Np_ + XT @ Nf)


def _inverse(J: FloatArray, name: str) -> FloatArray:
    """J⁻¹, after checking that J is invertible.

    An explicit inverse (one LAPACK call), then matrix products: scipy's lu_solve with a matrix right-hand side
    goes through OpenBLAS's threaded getrs, which takes 0.1-10 ms on a loaded machine for these small systems
    (the inverse and the products take microseconds). J is checked to have condition number < 1e10 first, so the
    products lose at most cond(J)·eps against an LU solve.
    """
    s = np.linalg.svd(J, compute_uv=False)
    if not np.all(np.isfinite(s)) or s[-1] <= _SINGULAR_RTOL * s[0]:
        cond = s[0] / max(s[-1], 1e-300) if np.all(np.isfinite(s)) else np.inf
        raise SingularConfigurationError(
            f"{name} is singular at this configuration (condition number {cond:.3g}): the fingers cannot follow "
            "every payload motion (a finger singularity, or a nonmanipulable grasp); attach needs an invertible "
            "J (the redundant and nonmanipulable forms are MLS 6.3's)"
        )
    return np.asarray(np.linalg.inv(J), dtype=np.float64)


def _pinv_rows(G: FloatArray, name: str) -> FloatArray:
    """G⁺ = Gᵀ(GGᵀ)⁻¹ for G of full row rank, (m, d)."""
    GGt = G @ G.T
    w = np.linalg.eigvalsh(GGt)
    if w[0] <= _RANK_RTOL * max(w[-1], 1e-300):
        raise SingularConfigurationError(
            f"{name} is not of full row rank (smallest singular value {np.sqrt(max(w[0], 0.0)):.3g}, largest "
            f"{np.sqrt(max(w[-1], 0.0)):.3g}): the constraint forces cannot produce every payload force and the "
            "payload velocity does not follow from the fingers'"
        )
    return np.asarray(np.linalg.solve(GGt, G).T, dtype=np.float64)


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
            raise InputError(f"X: {self.robot.name!r} is not an attached robot")
        return self.Jinv @ self.G.T

    @cached_property
    def dX(self) -> FloatArray:
        r"""Attached robots: :math:`\dot X = J^{-1}(\dot G^T - \dot JX)`, shape (n_f, d)."""
        self._need_v("dX")
        robot = self.robot
        assert isinstance(robot, Attached)
        return robot._dX(self)

    @property
    def fingers(self) -> RobotState:
        """Attached robots: the fingers' state."""
        if not isinstance(self.robot, Attached):
            raise InputError(f"fingers: {self.robot.name!r} is not an attached robot")
        return self.children[0]

    @property
    def payload(self) -> RobotState:
        """Attached robots: the payload's state."""
        if not isinstance(self.robot, Attached):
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
        parts = [np.asarray(leaf.realised) for leaf in self.leaves() if isinstance(leaf.robot, ChainRobot)]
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
        check_finite(vv, "v")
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
        ctx = _Context({}, _resolve(self, internal or {}, "internal", Attached), 0.0)
        return self._down(s, FF, ctx)

    # -- per-class implementation ------------------------------------------------------------------------------
    def _configure(self, it: Iterator[Entry], measured: bool) -> RobotState:
        raise NotImplementedError

    def _fill_up(self, s: RobotState) -> RobotState:
        return s

    def _fill_down(self, s: RobotState, v: FloatArray) -> RobotState:
        return replace(s, v=v)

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

    def _perturb(self, s: RobotState, h: float) -> RobotState:
        """The state with its configuration moved by i·h along its velocity (complex step)."""
        raise InputError(f"dJ: complex-step derivatives are not available through {type(self).__name__}")

    @property
    def _kind(self) -> str:
        return "Attached" if isinstance(self, Attached) else type(self).__name__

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
    check_finite(a, name)
    return a


def _with_law(robot: Robot, s: RobotState, F: FloatArray, ctx: _Context) -> FloatArray:
    law = ctx.laws.get(robot)
    if law is None:
        return F
    extra = as_array(law(s, ctx.t), f"law at {robot.name!r}", (robot.dim,), batch=False)
    check_finite(extra, f"law at {robot.name!r}")
    return F + extra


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
        from ...tendons import TendonFinger
        from .._tendon import TendonDrive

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


def lift_se2(g: FloatArray) -> FloatArray:
    out = np.eye(4)
    out[:2, :2] = g[:2, :2]
    out[:2, 3] = g[:2, 2]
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
        check_finite(g, "g")
        if self.planar:
            from ..._validation import check_se2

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
        from ...lie import se3_tracking_errors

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


# --------------------------------------------------------------------------------------------------- attach
@dataclass(frozen=True, eq=False, init=False, repr=False)
class Attached(Robot):
    r"""A robot built by :func:`attach`: fingers and a payload under :math:`J\dot x_f = G^Tv_p`, in the payload's
    coordinates (see the module docstring for the formulas). Its configuration is the payload's; its state's
    children are the fingers' and the payload's states."""

    fingers: Robot
    payload: Robot
    G_: Any = field(repr=False)
    J_: Any = field(repr=False)
    dG_: Any = field(repr=False)
    dJ_: Any = field(repr=False)
    pose: Any = field(repr=False)
    name: str
    m: int
    _Gp: FloatArray | None = field(repr=False)
    _Jinv: FloatArray | None = field(repr=False)

    @property
    def dim(self) -> int:
        return self.payload.dim

    @property
    def children(self) -> tuple[Robot, ...]:
        return (self.fingers, self.payload)

    # constraint matrices at a configuration
    def _matrix(self, which: str, fs: RobotState, ps: RobotState) -> FloatArray:
        val = self.J_ if which == "J" else self.G_
        shape = (self.m, self.fingers.dim) if which == "J" else (self.payload.dim, self.m)
        if not callable(val):
            return val
        out = as_array(val(fs, ps), f"{which}(fingers, payload) of {self.name!r}", shape, batch=False)
        check_finite(out, f"{which} of {self.name!r}")
        return out

    def _configure(self, it: Iterator[Entry], measured: bool) -> RobotState:
        fs = self.fingers._configure(it, measured)
        ps = self.payload._configure(it, measured=False)
        if ps.x is None and not ps.children:
            if self.pose is not None:
                ps = replace(ps, x=self.payload._config(self.pose(fs)))
            elif not isinstance(self.payload, Coordinates):
                raise InputError(f"leaves: the configuration of payload {self.payload.name!r} is None and "
                                 f"attach {self.name!r} has no pose map")
        J = self._matrix("J", fs, ps)
        G = self._matrix("G", fs, ps)
        Ji = self._Jinv if self._Jinv is not None else _inverse(J, f"J of {self.name!r}")
        Gp = self._Gp if self._Gp is not None else _pinv_rows(G, f"G of {self.name!r}")
        return RobotState(self, ps.x, None, (fs, ps), J, G, Ji, Gp)

    def _fill_up(self, s: RobotState) -> RobotState:
        fs = self.fingers._fill_up(s.children[0])
        w = s.J @ fs.v
        vp = s.Gp.T @ w
        ps = self.payload._fill_down(s.children[1], vp)
        return replace(s, v=vp, children=(fs, ps), residual=w - s.G.T @ vp)

    def _fill_down(self, s: RobotState, v: FloatArray) -> RobotState:
        dxf = s.Jinv @ (s.G.T @ v)
        fs = self.fingers._fill_down(s.children[0], dxf)
        ps = self.payload._fill_down(s.children[1], v)
        return replace(s, v=v, children=(fs, ps))

    def _derivative(self, which: str, fs: RobotState, ps: RobotState) -> FloatArray | None:
        d = self.dJ_ if which == "J" else self.dG_
        shape = (self.m, self.fingers.dim) if which == "J" else (self.payload.dim, self.m)
        if d is None:
            return None
        if d == "complex-step":
            return _complex_step(self, which, fs, ps, shape)
        out = as_array(d(fs, ps), f"d{which}(fingers, payload) of {self.name!r}", shape, batch=False)
        check_finite(out, f"d{which} of {self.name!r}")
        return out

    def _dX(self, s: RobotState) -> FloatArray:
        fs, ps = s.children
        dJ = self._derivative("J", fs, ps)
        dG = self._derivative("G", fs, ps)
        X = s.X
        rhs = np.zeros_like(X) if dG is None else dG.T.copy()
        if dJ is not None:
            rhs -= dJ @ X
        return s.Jinv @ rhs

    def _terms(self, s: RobotState) -> NodeTerms:
        fs, ps = s.children
        return attach_terms(fs.terms, ps.terms, s.X, s.dX)

    def _gravity(self, s: RobotState) -> FloatArray:
        fs, ps = s.children
        return ps.gravity + s.X.T @ fs.gravity

    def _errors(self, s: RobotState, x_d: Any, v_d: ArrayLike, a_d: ArrayLike | None
                ) -> tuple[FloatArray, FloatArray, FloatArray]:
        return self.payload._errors(s.children[1], x_d, v_d, a_d)

    def _down(self, s: RobotState, F: FloatArray, ctx: _Context) -> NodeForces:
        F = _with_law(self, s, F, ctx)
        lam = s.Gp @ F
        fN = ctx.internal.get(self)
        if fN is not None:
            lam = lam + self._internal(s, fN, ctx.t)
        fs, ps = s.children
        Ff = s.J.T @ lam
        ch = (self.fingers._down(fs, Ff, ctx), self.payload._down(ps, np.zeros(self.payload.dim), ctx))
        return NodeForces(self, F, ch, f_c=lam)

    def _internal(self, s: RobotState, fN: Any, t: float) -> FloatArray:
        val = fN(s, t) if callable(fN) else fN
        f = as_array(val, f"internal force of {self.name!r}", (self.m,), batch=False)
        check_finite(f, f"internal force of {self.name!r}")
        res = float(np.linalg.norm(s.G @ f))
        scale = float(np.linalg.norm(s.G, 2) * np.linalg.norm(f))
        if res > _INTERNAL_RTOL * max(scale, 1e-300):
            raise InputError(
                f"internal: the force given for {self.name!r} is not internal: |G f_N| = {res:.3g} (it must lie in "
                "the null space of G; see handdyn.internal_force_basis)"
            )
        return f

    def _perturb(self, s: RobotState, h: float) -> RobotState:
        fs = self.fingers._perturb(s.children[0], h)
        ps = self.payload._perturb(s.children[1], h)
        return replace(s, x=ps.x, children=(fs, ps))

    def constraint_forces(self, state: RobotState, finger_forces: ArrayLike) -> FloatArray:
        r"""The constraint forces under given finger forces (the payload moving as its dynamics say):

        .. math:: \lambda = J^{-T}(F_f - M_f\ddot x_f - C_f\dot x_f - N_f), \qquad
                  \ddot x_f = X\dot v_p + \dot Xv_p,\quad \dot v_p = \tilde M^{-1}(X^TF_f - \tilde Cv_p - \tilde N).

        For a hand this is :func:`handdyn.contact_forces`.

        Parameters
        ----------
        state : RobotState
        finger_forces : array-like, shape (n_f,)
            The forces applied in the fingers' coordinates (joint torques for chains).

        Returns
        -------
        ndarray, shape (m,)
        """
        s = _state_of(self, state)
        Ff = as_array(finger_forces, "finger_forces", (self.fingers.dim,), batch=False)
        fs = s.children[0]
        dv = self.forward_dynamics(s, s.X.T @ Ff)
        ddxf = s.X @ dv + s.dX @ s.v
        Mf, Cf, Nf = fs.terms
        return s.Jinv.T @ (Ff - Mf @ ddxf - Cf @ fs.v - Nf)


def _complex_step(robot: Attached, which: str, fs: RobotState, ps: RobotState, shape: tuple[int, int]
                  ) -> FloatArray:
    fn = robot.J_ if which == "J" else robot.G_
    fsc, psc = robot.fingers._perturb(fs, _CSTEP), robot.payload._perturb(ps, _CSTEP)
    hint = (f"d{which} of {robot.name!r}: the complex-step derivative needs a {which} callable written in NumPy "
            f"that accepts complex configurations; pass d{which}= explicitly")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", np.exceptions.ComplexWarning)
            out = np.asarray(fn(fsc, psc))
    except (TypeError, ValueError, np.exceptions.ComplexWarning) as exc:
        raise InputError(f"{hint} ({type(exc).__name__}: {exc})") from exc
    if not np.iscomplexobj(out):
        raise InputError(f"{hint} (it returned a real array for a complex configuration)")
    if out.shape != shape:
        raise ShapeError(f"{which}(fingers, payload) of {robot.name!r}: expected shape {shape}, got {out.shape}")
    return np.asarray(out.imag / _CSTEP, dtype=np.float64)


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
    from ...tendons import TendonFinger

    if isinstance(obj, Robot):
        return obj
    if isinstance(obj, Chain | ChainSet):
        return ChainRobot(obj)
    if isinstance(obj, TendonFinger):
        return TendonRobot(obj)
    if isinstance(obj, RigidBody):
        return BodyRobot(obj, (0.0, 0.0, -9.81) if gravity is None else gravity)
    raise InputError(f"robots: expected a handdyn robot, Chain, ChainSet, TendonFinger or RigidBody, got "
                     f"{type(obj).__name__}")


def attach(
    robots: Sequence[Any],
    G: Matrix,
    J: Matrix,
    *,
    dG: Callable[[RobotState, RobotState], ArrayLike] | str | None = None,
    dJ: Callable[[RobotState, RobotState], ArrayLike] | str | None = None,
    pose: Callable[[RobotState], Any] | None = None,
    name: str = "attached",
    _cls: type[Attached] | None = None,
) -> Attached:
    r"""A new robot from robots and a constraint (MLS §6.5.2): fingers and a payload under :math:`J\dot x_f =
    G^Tv_p`, with dynamics :math:`\tilde M\dot v_p + \tilde Cv_p + \tilde N = F` in the payload's coordinates.

    .. math::
        \tilde M = M_p + GJ^{-T}M_fJ^{-1}G^T,\quad
        \tilde C = C_p + GJ^{-T}C_fJ^{-1}G^T + GJ^{-T}M_f\tfrac{d}{dt}(J^{-1}G^T),\quad
        \tilde N = N_p + GJ^{-T}N_f

    (derivation and properties in the module docstring; :func:`attach_terms` is the formula).

    Parameters
    ----------
    robots : sequence
        The fingers followed by the payload: ``[f_1, ..., f_k, p]``. With k > 1 the fingers are stacked
        (:class:`Stack`, velocities :math:`\dot x_f = (\dot x_1, \dots, \dot x_k)`). Items are robots (attached
        robots included, which builds trees), or a Chain / ChainSet / TendonFinger / RigidBody (wrapped by
        :func:`as_robot`; a RigidBody gets the gravity of the first chain among the fingers, spatial: wrap a planar
        body as ``BodyRobot(body, gravity, planar=True)``).
    G : array-like (d, m) or callable
        Constant, or ``G(fingers_state, payload_state)`` returning (d, m). The callable is evaluated before the
        velocities are known: it must read the configurations (``.x``) only.
    J : array-like (m, n_f) or callable
        Square (m = n_f) and invertible; constant or ``J(fingers_state, payload_state)``.
    dG, dJ : callable or "complex-step", optional
        The time derivatives of callable G and J along the motion, ``dJ(fingers_state, payload_state)`` with the
        velocities filled in (``.v``; a stack's children's states are in ``.children``). Required for callables,
        exactly: handdyn does not difference numerically. ``"complex-step"`` derives them by complex-step
        differentiation (:math:`\dot J = \mathrm{Im}\,J(x + ih\dot x)/h`, h = 1e-30, exact to rounding) for
        callables written in NumPy that accept complex configurations (analytic functions only: no abs, norm,
        comparisons or compiled kernels). Constants have zero derivatives.
    pose : callable, optional
        ``pose(fingers_state)`` returns the payload's configuration (:math:`x_p = g(x_f)`, MLS §6.5.2), used
        when the payload's entry in :meth:`Robot.state_up` is None.
    name : str

    Returns
    -------
    Attached

    Raises
    ------
    ShapeError
        Constant G or J of the wrong shape (J must be (m, n_f) with m = n_f, G (d, m)).
    SingularConfigurationError
        A constant J that is singular or a constant G not of full row rank (callables: at evaluation).

    Examples
    --------
    A lever of inertia 0.5 kg·m² about its axis, seen through massless coordinates x = 0.1 θ at a point 0.1 m from
    the axis (J = 0.1, G = 1), has the effective mass 0.5 / 0.1² = 50 kg:

    >>> import handdyn as hd, numpy as np
    >>> lever = hd.Chain([hd.revolute_twist([0, 0, 1], [0, 0, 0])], np.eye(4), [np.eye(4)],
    ...                  [hd.chains.generalized_inertia(1e-9, 0.5 * np.eye(3))], gravity=(0, 0, 0))
    >>> robot = hd.attach([lever, hd.control.hierarchy.Coordinates(1, "slider")], G=[[1.0]], J=[[0.1]], name="lever")
    >>> s = robot.state_down([[0.0], None], [1.0])
    >>> round(float(s.M[0, 0]), 9)
    50.0
    """
    _cls = Attached if _cls is None else _cls
    rs = list(robots) if isinstance(robots, Sequence) and not isinstance(robots, str) else None
    if rs is None or len(rs) < 2:
        raise InputError("robots: expected the fingers followed by the payload, at least two robots")
    grav = None
    for r in rs[:-1]:
        if isinstance(r, Chain | ChainSet):
            grav = r.gravity
            break
        if isinstance(r, ChainRobot):
            grav = r.chain.gravity
            break
    fingers_list = [as_robot(r, grav) for r in rs[:-1]]
    payload = as_robot(rs[-1], grav)
    fingers = fingers_list[0] if len(fingers_list) == 1 else Stack(fingers_list, name=f"{name} fingers")
    _check_unique([fingers, payload])
    nf, d = fingers.dim, payload.dim
    m = nf
    for nm, val, deriv in (("G", G, dG), ("J", J, dJ)):
        if callable(val):
            if deriv is None:
                raise InputError(
                    f"d{nm}: {nm} is a callable, so its time derivative is needed for C~ (exactly, not by finite "
                    f"differences): pass d{nm}=callable, or d{nm}='complex-step' for a NumPy callable"
                )
            if not (callable(deriv) or deriv == "complex-step"):
                raise InputError(f"d{nm}: expected a callable or 'complex-step', got {deriv!r}")
        elif deriv is not None:
            raise InputError(f"d{nm}: {nm} is constant, its derivative is zero; do not pass d{nm}")
    if pose is not None and not callable(pose):
        raise InputError(f"pose: expected a callable of the fingers' state, got {type(pose).__name__}")
    Gc = Jc = Gp = Ji = None
    if not callable(J):
        Jc = as_array(J, "J", (None, None), batch=False)
        check_finite(Jc, "J")
        if Jc.shape != (m, nf):
            raise ShapeError(f"J: expected a square ({m}, {nf}) matrix (one constraint per finger coordinate), got "
                             f"shape {Jc.shape}")
        Jc = Jc.copy()
        Jc.setflags(write=False)
        Ji = _inverse(Jc, f"J of {name!r}")
    if not callable(G):
        Gc = as_array(G, "G", (None, None), batch=False)
        check_finite(Gc, "G")
        if Gc.shape != (d, m):
            raise ShapeError(f"G: expected shape ({d}, {m}) (payload coordinates x constraints), got {Gc.shape}")
        Gc = Gc.copy()
        Gc.setflags(write=False)
        Gp = _pinv_rows(Gc, f"G of {name!r}")
    robot = _cls.__new__(_cls)
    items: tuple[tuple[str, Any], ...] = (("fingers", fingers), ("payload", payload), ("G_", G if Gc is None else Gc),
                     ("J_", J if Jc is None else Jc), ("dG_", dG), ("dJ_", dJ), ("pose", pose), ("name", str(name)),
                     ("m", m), ("_Gp", Gp), ("_Jinv", Ji))
    for key, val in items:
        object.__setattr__(robot, key, val)
    return robot


# ============================================================================================ hands
def _contact_points_pose(P: FloatArray, Q: FloatArray, planar: bool) -> FloatArray:
    """The rigid motion g with g·q_i = p_i (least squares; exact at a consistent grasp)."""
    pc, qc = P.mean(axis=0), Q.mean(axis=0)
    A, B = Q - qc, P - pc
    if planar:
        A2, B2 = A[:, :2], B[:, :2]
        if float(np.abs(A2).max()) < 1e-12:
            raise SingularConfigurationError("pose: the contact points coincide; they do not determine the object's "
                                             "pose (give it)")
        c = float(np.sum(A2 * B2))
        s = float(np.sum(A2[:, 0] * B2[:, 1] - A2[:, 1] * B2[:, 0]))
        th = np.arctan2(s, c)
        g = np.eye(3)
        g[:2, :2] = [[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]]
        g[:2, 2] = pc[:2] - g[:2, :2] @ qc[:2]
        return g
    sv = np.linalg.svd(A, compute_uv=False)
    if len(sv) < 2 or sv[1] <= 1e-9 * max(sv[0], 1e-300):
        raise SingularConfigurationError(
            "pose: the contact points are collinear; they do not determine the object's pose (give it)"
        )
    U, _, Vt = np.linalg.svd(A.T @ B)
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(Vt.T @ U.T))])
    R = Vt.T @ D @ U.T
    return np.asarray(np.vstack([np.column_stack([R, pc - R @ qc]), [0.0, 0.0, 0.0, 1.0]]))


@dataclass(frozen=True, eq=False, init=False, repr=False)
class _HandAttached(Attached):
    """hand_robot's attached robot with the hand's own chains as its fingers: its terms come from one call of
    :func:`handdyn.grasp_dynamics` (the same formula; compiled on current main), which also fills in X, Ẋ and the
    children's terms."""

    hand: Any = field(repr=False)

    def _terms(self, s: RobotState) -> NodeTerms:
        from ...hand import grasp_dynamics

        fs, ps = s.children
        gd = grasp_dynamics(self.hand, fs.x, ps.x, s.v, check=False)  # consistency checked by J
        for st, key, val in ((s, "X", gd.X), (s, "dX", gd.dX), (fs, "terms", NodeTerms(gd.M_f, gd.C_f, gd.N_f)),
                             (ps, "terms", NodeTerms(gd.M_o, gd.C_o, gd.N_o))):
            st.__dict__.setdefault(key, val)  # the states' cached properties
        return NodeTerms(gd.M_t, gd.C_t, gd.N_t)


def hand_robot(hand: Any, fingers: Sequence[Any] | None = None, *, name: str | None = None,
               fast_terms: bool = True) -> Attached:
    r"""The hand–object system of MLS §6.2 built with :func:`attach`: fingers and the object under
    :math:`J_h(\theta, g_{po})\dot\theta = G^TV^b_{po}` (MLS (6.13)).

    J = :func:`handdyn.hand_jacobian` (its exact derivative :func:`handdyn.hand_jacobian_dot`), G the grasp map,
    the payload a :class:`BodyRobot` of the hand's object (planar for planar grasps) under the hand's gravity, and
    the pose map :math:`g_{po} = g(\theta)` that fits the object to the finger-side contact points (exact at a
    consistent grasp; it needs three non-collinear contacts, two in the plane). J checks that the state is a
    consistent grasp (``hand.atol``).

    Parameters
    ----------
    hand : HandObjectSystem
    fingers : sequence of Robot, optional
        One robot per finger (e.g. a :class:`TendonRobot` for a tendon-driven finger), whose chains must be the
        hand's, under the hand's gravity. Default: one :class:`ChainRobot` of all fingers (one kernel call).
    name : str, optional
    fast_terms : bool
        With the default fingers, compute the node's M̃, C̃, Ñ (and X, Ẋ, the fingers' and the object's terms)
        by one call of :func:`handdyn.grasp_dynamics` instead of the tree's generic attach formula: the same
        numbers to rounding, at the cost of hand.py's kernel. The fingers' terms are then those at the constrained
        velocity :math:`\dot\theta = XV` (equal to the measured one for a consistent measurement).

    Returns
    -------
    Attached
        Its state's leaves: the fingers, then the object.
    """
    from ...chains import spatial_jacobian, spatial_jacobian_dot
    from ...hand import HandObjectSystem, contact_frames_finger
    from ...hand._system import _check_grasp, _jh, _jh_dot
    from ...lie import adjoint

    if not isinstance(hand, HandObjectSystem):
        raise InputError(f"hand: expected a handdyn.HandObjectSystem, got {type(hand).__name__}")
    if fingers is None:
        frobots: list[Robot] = [ChainRobot(hand.fingers, name="fingers")]
    else:
        frobots = [as_robot(f) for f in fingers]
        if len(frobots) != hand.k:
            raise ShapeError(f"fingers: expected one robot per finger ({hand.k}), got {len(frobots)}")
        for i, (r, c) in enumerate(zip(frobots, hand.fingers.chains)):
            if not isinstance(r, ChainRobot) or not isinstance(r.chain, Chain):
                raise InputError(f"fingers[{i}]: expected a ChainRobot or TendonRobot of one chain, got {r!r}")
            rc = r.chain
            same = rc.n == c.n and np.allclose(rc.twists, c.twists, atol=1e-12) and np.allclose(
                rc.g_st0, c.g_st0, atol=1e-12)
            if not same:
                raise InputError(f"fingers[{i}]: its chain {rc.name!r} is not the hand's finger {i} ({c.name!r})")
            if not np.allclose(rc.gravity, hand.gravity, atol=1e-12):
                raise InputError(f"fingers[{i}]: its chain has gravity {rc.gravity}, the hand {hand.gravity}; build it "
                                 "with chain.with_gravity(hand.gravity)")
    body = BodyRobot(hand.body, hand.gravity, planar=hand.planar, name="object")
    g_oc = hand.g_oc  # lifted (k, 4, 4)
    cache: dict[str, Any] = {"theta": None, "Js": None}  # J^s(θ), shared by J and dJ of one state (a pure function)

    def lifted(g: FloatArray) -> FloatArray:
        return lift_se2(g) if hand.planar else g

    def spatial(t: FloatArray) -> FloatArray:
        if cache["theta"] is None or not np.array_equal(cache["theta"], t):
            cache["theta"], cache["Js"] = t.copy(), spatial_jacobian(hand.fingers, t)
        return cache["Js"]

    # The states' configurations are validated by the robots; hand.py's kernels take them as they are.
    def J(fs: RobotState, ps: RobotState) -> FloatArray:
        t, g4 = fs.flat_x, lifted(ps.x)
        _check_grasp(hand, t, g4)
        return _jh(hand, spatial(t), g4 @ g_oc)

    def dJ(fs: RobotState, ps: RobotState) -> FloatArray:
        t, g4 = fs.flat_x, lifted(ps.x)
        V6 = np.zeros(6)
        if hand.planar:
            V6[_PLANAR] = ps.v
        else:
            V6[:] = ps.v
        return _jh_dot(hand, spatial(t), spatial_jacobian_dot(hand.fingers, t, fs.v), g4 @ g_oc, adjoint(g4) @ V6)

    def pose(fs: RobotState) -> FloatArray:
        P = contact_frames_finger(hand, fs.flat_x)[:, :3, 3]
        return _contact_points_pose(P, g_oc[:, :3, 3], hand.planar)

    label = name if name is not None else (hand.name or "hand")
    fast = fast_terms and fingers is None
    robot = attach([*frobots, body], hand.G, J, dJ=dJ, pose=pose, name=label, _cls=_HandAttached if fast else None)
    if fast:
        object.__setattr__(robot, "hand", hand)
    return robot


# ============================================================================================ controllers
def node_computed_torque(
    state: RobotState, x_d: Any, v_d: ArrayLike, a_d: ArrayLike | None, Kp: ArrayLike, Kv: ArrayLike
) -> FloatArray:
    r"""The computed-torque law at a node, in the node's own coordinates (MLS §6.5):

    .. math:: F = M(a_d - K_ve_v - K_pe) + Cv + N,

    with the node's errors: :math:`e = \theta - \theta_d`, :math:`e_v = \dot\theta - \dot\theta_d`,
    :math:`a_d = \ddot\theta_d` for chains; for bodies and attached robots (the payload's coordinates) the SE(3)
    errors of :func:`handdyn.se3_tracking_errors`, :math:`e = \log(g_d^{-1}g)^\vee`,
    :math:`e_v = V - \mathrm{Ad}_{g^{-1}g_d}V_d` and the transported feed-forward
    :math:`a = \mathrm{Ad}_{g^{-1}g_d}\dot V_d - \mathrm{ad}_{e_v}\mathrm{Ad}_{g^{-1}g_d}V_d`, so that under the
    exact model :math:`\dot e_v = -K_ve_v - K_pe` (SE(2): the same, lifted). For a stack, x_d is a tuple of the
    children's.

    Parameters
    ----------
    state : RobotState
    x_d : desired configuration (θ_d (n,), g_d (4, 4) / (3, 3), or a tuple for a stack)
    v_d : array-like, shape (dim,)
    a_d : array-like, shape (dim,), or None (zero)
    Kp, Kv : float, (dim,) or (dim, dim)
        Symmetric positive definite (:func:`handdyn.gain_matrix`).

    Returns
    -------
    ndarray, shape (dim,)
    """
    r = state.robot
    return _computed_torque(state, x_d, v_d, a_d, gain_matrix(Kp, r.dim, "Kp"), gain_matrix(Kv, r.dim, "Kv"))


def _computed_torque(state: RobotState, x_d: Any, v_d: ArrayLike, a_d: ArrayLike | None, P: FloatArray,
                     D: FloatArray) -> FloatArray:
    e, ev, a = state.robot.tracking_errors(state, x_d, v_d, a_d)
    M, C, N = state.terms
    return M @ (a - D @ ev - P @ e) + C @ state.v + N


def node_pd_gravity(
    state: RobotState, x_d: Any, Kp: ArrayLike, Kv: ArrayLike, v_d: ArrayLike | None = None
) -> FloatArray:
    r"""PD with gravity compensation at a node (MLS §4.5 in the node's coordinates):
    :math:`F = -K_pe - K_ve_v + N(q, 0)`, with the node's errors (see :func:`node_computed_torque`) and
    :math:`N(q, 0)` its gravity terms (:attr:`RobotState.gravity`); ``v_d`` defaults to zero (a set point)."""
    r = state.robot
    return _pd_gravity(state, x_d, v_d, gain_matrix(Kp, r.dim, "Kp"), gain_matrix(Kv, r.dim, "Kv"))


def _pd_gravity(state: RobotState, x_d: Any, v_d: ArrayLike | None, P: FloatArray, D: FloatArray) -> FloatArray:
    vd = np.zeros(state.robot.dim) if v_d is None else v_d
    e, ev, _ = state.robot.tracking_errors(state, x_d, vd)
    return -P @ e - D @ ev + state.gravity


Reference = Callable[[float], tuple[Any, Any, Any]] | tuple[Any, Any, Any]


def _reference(ref: Reference, t: float) -> tuple[Any, Any, Any]:
    out = ref(t) if callable(ref) else ref
    if not isinstance(out, tuple | list) or len(out) != 3:
        raise InputError("reference: expected (x_d, v_d, a_d), or a callable of time returning it")
    return out[0], out[1], out[2]


def _validated_gains(cache: dict[int, tuple[FloatArray, FloatArray]], Kp: ArrayLike, Kv: ArrayLike, dim: int
                     ) -> tuple[FloatArray, FloatArray]:
    """(K_p, K_v) as validated (dim, dim) matrices, checked once per size and kept in ``cache``."""
    if dim not in cache:
        cache[dim] = (gain_matrix(Kp, dim, "Kp"), gain_matrix(Kv, dim, "Kv"))
    return cache[dim]


@dataclass(frozen=True, eq=False)
class ComputedTorqueLaw:
    """A computed-torque law to attach at a node (:func:`node_computed_torque`): ``law(state, t)`` is the node's
    force.

    Parameters
    ----------
    reference : (x_d, v_d, a_d) or callable t -> (x_d, v_d, a_d)
    Kp, Kv : gains (scalar, diagonal or matrix)
    """

    reference: Reference
    Kp: ArrayLike
    Kv: ArrayLike
    _gains: dict[int, tuple[FloatArray, FloatArray]] = field(default_factory=dict, init=False, repr=False)

    def gains(self, dim: int) -> tuple[FloatArray, FloatArray]:
        return _validated_gains(self._gains, self.Kp, self.Kv, dim)

    def __call__(self, state: RobotState, t: float = 0.0) -> FloatArray:
        x_d, v_d, a_d = _reference(self.reference, t)
        _state_of(state.robot, state)
        return _computed_torque(state, x_d, v_d, a_d, *self.gains(state.robot.dim))


@dataclass(frozen=True, eq=False)
class PDGravityLaw:
    """PD with gravity compensation to attach at a node (:func:`node_pd_gravity`); the reference's a_d is unused."""

    reference: Reference
    Kp: ArrayLike
    Kv: ArrayLike
    _gains: dict[int, tuple[FloatArray, FloatArray]] = field(default_factory=dict, init=False, repr=False)

    def gains(self, dim: int) -> tuple[FloatArray, FloatArray]:
        return _validated_gains(self._gains, self.Kp, self.Kv, dim)

    def __call__(self, state: RobotState, t: float = 0.0) -> FloatArray:
        x_d, v_d, _ = _reference(self.reference, t)
        _state_of(state.robot, state)
        return _pd_gravity(state, x_d, v_d, *self.gains(state.robot.dim))


def _resolve(robot: Robot, mapping: Mapping[Robot | str, Any], what: str, kind: type | None = None
             ) -> dict[Robot, Any]:
    if not isinstance(mapping, Mapping):
        raise InputError(f"{what}: expected a mapping from nodes (robots or names) to values, got "
                         f"{type(mapping).__name__}")
    out: dict[Robot, Any] = {}
    for key, val in mapping.items():
        node = robot.node(key)
        if kind is not None and not isinstance(node, kind):
            raise InputError(f"{what}: node {node.name!r} is a {type(node).__name__}, expected an attached robot")
        out[node] = val
    return out


class HierarchicalController:
    r"""Controllers attached at the nodes of a robot tree (MLS §6.5.2).

    Each tick: the tree's state comes up from the leaves (:meth:`Robot.state_up`), every law computes a force at
    its node from that node's state and M, C, N, and the forces go down the tree, at each attached robot
    :math:`F_f = J^T(G^+F + f_N)` with the internal forces given for it, to the leaves (joint torques; tendon
    tensions for tendon fingers). Forces of several laws add.

    Parameters
    ----------
    robot : Robot
    laws : mapping
        Node (robot or name) → ``law(state_of_node, t)`` returning the node's force (e.g.
        :class:`ComputedTorqueLaw`). A payload takes no law (it is passive): put the law on the attached robot,
        which has the payload's coordinates.
    internal : mapping, optional
        Attached node → internal force :math:`f_N \in \mathcal N(G)`, an array (m,) or ``f(state_of_node, t)``.

    Examples
    --------
    >>> import handdyn as hd, numpy as np
    >>> bg = hd.systems.planar_two_finger_grasp()
    >>> hand = hd.HandObjectSystem(list(bg.fingers), bg.contacts, bg.mass, bg.inertia[3:, 3:],
    ...                            gravity=(0, -9.81, 0))
    >>> robot = hd.hand_robot(hand)
    >>> ctrl = hd.HierarchicalController(robot, {robot: hd.ComputedTorqueLaw((bg.g_po, np.zeros(3), np.zeros(3)),
    ...                                                                      Kp=100.0, Kv=20.0)})
    >>> out = ctrl([(np.concatenate(bg.theta), np.zeros(4)), bg.g_po])
    >>> bool(np.allclose(hd.object_wrench(hand, np.concatenate(bg.theta), out.torques, bg.g_po), out.F))
    True
    """

    def __init__(self, robot: Robot, laws: Mapping[Robot | str, Any] | None = None,
                 internal: Mapping[Robot | str, Any] | None = None) -> None:
        if not isinstance(robot, Robot):
            raise InputError(f"robot: expected a handdyn robot, got {type(robot).__name__}")
        self.robot = robot
        self.laws = _resolve(robot, laws or {}, "laws")
        payloads = {id(n.payload): n for n in robot.nodes if isinstance(n, Attached)}
        for node, law in self.laws.items():
            if not callable(law):
                raise InputError(f"laws: the law at {node.name!r} is not callable (law(state, t) -> force)")
            if id(node) in payloads:
                raise InputError(
                    f"laws: {node.name!r} is the payload of {payloads[id(node)].name!r} and is passive; attach the "
                    f"law to {payloads[id(node)].name!r}, which has the payload's coordinates"
                )
        self.internal = _resolve(robot, internal or {}, "internal", Attached)

    def forces(self, state: RobotState, t: float = 0.0) -> NodeForces:
        """Run the laws on a state of the tree and send their forces down."""
        s = _state_of(self.robot, state)
        return self.robot._down(s, np.zeros(self.robot.dim), _Context(self.laws, self.internal, float(t)))

    def __call__(self, leaves: Sequence[Entry], t: float = 0.0) -> NodeForces:
        """One tick: state up from the leaves' measurements, laws, forces down."""
        return self.forces(self.robot.state_up(leaves), t)

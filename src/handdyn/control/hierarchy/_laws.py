"""Controllers at the nodes of a robot tree (MLS §6.5.2): the node laws (:func:`node_computed_torque`,
:func:`node_pd_gravity` and their law objects) and :class:`HierarchicalController` (state up, laws, forces down).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..._validation import FloatArray, as_scalar, check_instance, renamed
from ...errors import InputError
from .._joint import gain_matrix
from ._attach import Attached
from ._base import Entry, NodeForces, Robot, RobotState, _Context, _resolve, _state_of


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
    check_instance(state, RobotState, "state")
    with renamed(g_d="x_d", theta_d="x_d", Vb_d="v_d", dVb_d="a_d"):
        return _computed_torque(state, x_d, v_d, a_d, *_gain_pair(Kp, Kv, state.robot.dim))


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
    check_instance(state, RobotState, "state")
    with renamed(g_d="x_d", theta_d="x_d", Vb_d="v_d"):
        return _pd_gravity(state, x_d, v_d, *_gain_pair(Kp, Kv, state.robot.dim))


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


def _gain_pair(Kp: ArrayLike, Kv: ArrayLike, dim: int) -> tuple[FloatArray, FloatArray]:
    """(K_p, K_v) as validated (dim, dim) matrices."""
    return gain_matrix(Kp, dim, "Kp"), gain_matrix(Kv, dim, "Kv")


@dataclass(frozen=True, eq=False)
class _NodeLaw:
    """A law with a reference and gains, to attach at a node: ``law(state, t)`` is the node's force. The gains are
    validated once per node size (:meth:`gains`)."""

    reference: Reference
    Kp: ArrayLike
    Kv: ArrayLike
    _gains: dict[int, tuple[FloatArray, FloatArray]] = field(default_factory=dict, init=False, repr=False)

    def __post_init__(self) -> None:  # bad gains are refused here, by name, not at the first tick
        if not callable(self.reference):
            _reference(self.reference, 0.0)
        for K, nm in ((self.Kp, "Kp"), (self.Kv, "Kv")):
            gain_matrix(K, max(1, int(np.shape(K)[0])) if np.ndim(K) else 1, nm)

    def gains(self, dim: int) -> tuple[FloatArray, FloatArray]:
        """(K_p, K_v) as validated (dim, dim) matrices, checked once per size and kept."""
        if dim not in self._gains:
            self._gains[dim] = _gain_pair(self.Kp, self.Kv, dim)
        return self._gains[dim]

    def __call__(self, state: RobotState, t: float = 0.0) -> FloatArray:
        x_d, v_d, a_d = _reference(self.reference, t)
        _state_of(state.robot, state)
        return self._force(state, x_d, v_d, a_d, *self.gains(state.robot.dim))

    def _force(self, state: RobotState, x_d: Any, v_d: Any, a_d: Any, P: FloatArray, D: FloatArray) -> FloatArray:
        raise NotImplementedError


@dataclass(frozen=True, eq=False)
class ComputedTorqueLaw(_NodeLaw):
    """A computed-torque law to attach at a node (:func:`node_computed_torque`): ``law(state, t)`` is the node's
    force.

    Parameters
    ----------
    reference : (x_d, v_d, a_d) or callable t -> (x_d, v_d, a_d)
    Kp, Kv : gains (scalar, diagonal or matrix)
    """

    def _force(self, state: RobotState, x_d: Any, v_d: Any, a_d: Any, P: FloatArray, D: FloatArray) -> FloatArray:
        return _computed_torque(state, x_d, v_d, a_d, P, D)


@dataclass(frozen=True, eq=False)
class PDGravityLaw(_NodeLaw):
    """PD with gravity compensation to attach at a node (:func:`node_pd_gravity`); the reference's a_d is unused."""

    def _force(self, state: RobotState, x_d: Any, v_d: Any, a_d: Any, P: FloatArray, D: FloatArray) -> FloatArray:
        return _pd_gravity(state, x_d, v_d, P, D)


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
        self.internal = _resolve(robot, internal or {}, "internal", attached=True)

    def forces(self, state: RobotState, t: float = 0.0) -> NodeForces:
        """Run the laws on a state of the tree and send their forces down."""
        s = _state_of(self.robot, state)
        t = as_scalar(t, "t")
        return self.robot._down(s, np.zeros(self.robot.dim), _Context(self.laws, self.internal, t))

    def __call__(self, leaves: Sequence[Entry], t: float = 0.0) -> NodeForces:
        """One tick: state up from the leaves' measurements, laws, forces down."""
        return self.forces(self.robot.state_up(leaves), t)

r"""The hand–object system of MLS §6.2 as a robot tree: :func:`hand_robot` (fingers and the object under
:math:`J_h\dot\theta = G^TV^b_{po}`, built with :func:`attach`).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..._validation import FloatArray, renamed
from ...chains import Chain
from ...errors import InputError, ShapeError, SingularConfigurationError
from ...hand import HandObjectSystem, contact_frames_finger, grasp_dynamics, hand_jacobian, hand_jacobian_dot
from ._attach import Attached, _inverse, attach
from ._base import Entry, NodeTerms, Robot, RobotState
from ._robots import BodyRobot, ChainRobot, as_robot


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
    :func:`handdyn.grasp_dynamics` (the same formula, compiled), which also gives J = J_h, X, Ẋ and the children's
    terms. Going down (``state_down``, the velocity given) that one call is all: J waits in the configured state
    (None) until the velocity is known. Going up (``state_up``), J_h is needed for the velocity first: one call at
    rest for J_h, one with the velocity for the terms. J_h's singularity test is the kernel's (LU pivots, as
    :func:`handdyn.object_dynamics`); a singular J_h takes the generic path, which reports it."""

    hand: Any = field(repr=False)

    def _grasp(self, fs: RobotState, ps: RobotState, V: FloatArray, check: bool = True) -> Any:
        """grasp_dynamics at the children's configurations (it checks the grasp), None if J_h is singular."""
        try:
            return grasp_dynamics(self.hand, fs.flat_x, ps.x, V, check=check)
        except SingularConfigurationError:
            return None

    def _generic(self, s: RobotState) -> RobotState:
        """The attach formula's J and J⁻¹ (which reports a singular J)."""
        fs, ps = s.children
        J = self._matrix("J", fs, ps)
        return replace(s, J=J, Jinv=_inverse(J, f"J of {self.name!r}"))

    def _configure(self, it: Iterator[Entry], measured: bool) -> RobotState:
        fs = self.fingers._configure(it, measured)
        ps = self.payload._configure(it, measured=False)
        if ps.x is None:
            ps = replace(ps, x=self.payload._config(self.pose(fs)))
        s = RobotState(self, ps.x, None, (fs, ps), None, self.G_, None, self._Gp)
        if not measured:
            return s  # J comes with the velocity (_fill_down)
        gd = self._grasp(fs, ps, np.zeros(self.hand.dim))
        if gd is None:
            return self._generic(s)
        out = replace(s, J=gd.J_h)  # J⁻¹ on demand
        out.__dict__["X"] = gd.X  # independent of the velocity
        return out

    def _fill_down(self, s: RobotState, v: FloatArray) -> RobotState:
        if s.J is not None:  # configured going up (J without J⁻¹)
            return super()._fill_down(s if s.Jinv is not None else replace(s, Jinv=np.linalg.inv(s.J)), v)
        fs0, ps0 = s.children
        gd = self._grasp(fs0, ps0, v)
        if gd is None:
            return super()._fill_down(self._generic(s), v)
        fs = self.fingers._fill_down(fs0, gd.dtheta)  # θ̇ = X V
        ps = self.payload._fill_down(ps0, v)
        out = RobotState(self, s.x, v, (fs, ps), gd.J_h, s.G, None, s.Gp)  # J⁻¹ on demand (X is the kernel's)
        self._keep(out, gd)
        return out

    @staticmethod
    def _keep(s: RobotState, gd: Any) -> None:
        """The terms of one grasp_dynamics call as the states' cached properties."""
        fs, ps = s.children
        for st, key, val in ((s, "X", gd.X), (s, "dX", gd.dX), (fs, "terms", NodeTerms(gd.M_f, gd.C_f, gd.N_f)),
                             (ps, "terms", NodeTerms(gd.M_o, gd.C_o, gd.N_o)), (s, "terms",
                                                                               NodeTerms(gd.M_t, gd.C_t, gd.N_t))):
            st.__dict__.setdefault(key, val)

    def _dX(self, s: RobotState) -> FloatArray:
        s.terms  # noqa: B018 - one grasp_dynamics call keeps Ẋ with the terms
        return np.asarray(s.__dict__["dX"])

    def _terms(self, s: RobotState) -> NodeTerms:
        fs, ps = s.children
        gd = grasp_dynamics(self.hand, fs.x, ps.x, s.v, check=False)  # consistency checked with J
        self._keep(s, gd)
        return NodeTerms(gd.M_t, gd.C_t, gd.N_t)


def hand_robot(hand: HandObjectSystem, fingers: Sequence[Any] | None = None, *, name: str | None = None,
               fast_terms: bool = True) -> Attached:
    r"""The hand–object system of MLS §6.2 built with :func:`attach`: fingers and the object under
    :math:`J_h(\theta, g_{po})\dot\theta = G^TV^b_{po}` (MLS (6.13)).

    J = :func:`handdyn.hand_jacobian` (its exact derivative :func:`handdyn.hand_jacobian_dot`), G the grasp map,
    the payload a :class:`BodyRobot` of the hand's object (planar for planar grasps) under the hand's gravity, and
    the pose map :math:`g_{po} = g(\theta)` that fits the object to the finger-side contact points (exact at a
    consistent grasp; it needs three non-collinear contacts, two in the plane). J checks that the state is a
    consistent grasp (``hand.atol``; J_h comes from :func:`handdyn.grasp_dynamics`, whose compiled kernel checks
    the grasp while it assembles J_h).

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
    if not isinstance(hand, HandObjectSystem):
        raise InputError(f"hand: expected a handdyn.HandObjectSystem, got {type(hand).__name__}")
    frobots = [ChainRobot(hand.fingers, name="fingers")] if fingers is None else _finger_robots(hand, fingers)
    body = BodyRobot(hand.body, hand.gravity, planar=hand.planar, name="object")
    at_rest = np.zeros(hand.dim)

    def J(fs: RobotState, ps: RobotState) -> FloatArray:
        # The compiled grasp_dynamics checks the grasp (contact points within hand.atol, welded frames aligned)
        # while it assembles J_h, faster than the check and J_h in NumPy; J_h does not depend on the twist.
        t = fs.flat_x
        try:
            return grasp_dynamics(hand, t, ps.x, at_rest).J_h
        except SingularConfigurationError:  # attach reports a singular J (as "J of 'hand' is singular")
            return hand_jacobian(hand, t, ps.x)

    def dJ(fs: RobotState, ps: RobotState) -> FloatArray:
        return hand_jacobian_dot(hand, fs.flat_x, fs.v, ps.x, ps.v)

    def pose(fs: RobotState) -> FloatArray:
        P = contact_frames_finger(hand, fs.flat_x)[:, :3, 3]
        return _contact_points_pose(P, hand.g_oc[:, :3, 3], hand.planar)

    label = name if name is not None else (hand.name or "hand")
    fast = fast_terms and fingers is None
    robot = attach([*frobots, body], hand.G, J, dJ=dJ, pose=pose, name=label, _cls=_HandAttached if fast else None)
    if fast:
        object.__setattr__(robot, "hand", hand)
    return robot


def _finger_robots(hand: HandObjectSystem, fingers: Sequence[Any]) -> list[Robot]:
    """One robot per finger, each a ChainRobot (or TendonRobot) of the hand's finger chain under its gravity."""
    with renamed(obj="fingers"):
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
    return frobots

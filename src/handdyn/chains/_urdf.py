r"""Real robots from URDF, through Pinocchio.

:func:`chain_from_urdf` reads a URDF with Pinocchio, keeps the joints on the path from a base frame to a tip frame,
locks every other joint at its neutral position (their links are merged into the chain's links, as Pinocchio's
``buildReducedModel`` does) and writes the result as a product-of-exponentials :class:`~handdyn.Chain`:

* the joint twist ξ_i is the column of Pinocchio's ``WORLD`` joint Jacobian at the neutral configuration, moved to the
  base frame by :math:`\mathrm{Ad}_{g_{bw}}`;
* the link frame :math:`g_{sl_i}(0)` is the joint frame at the neutral configuration, and the link's generalised
  inertia is Pinocchio's body inertia of that joint (mass, centre of mass, rotational inertia) in that frame;
* the tool frame :math:`g_{st}(0)` is the tip frame at the neutral configuration.

:func:`hand_from_urdf` splits a tree-shaped hand into its fingers, one chain per fingertip, all with the same base.

Each chain keeps a :class:`PinocchioBinding` to its reduced Pinocchio model, which the kinematics and dynamics
functions use when called with ``backend="pinocchio"`` (a loop of Pinocchio calls over the batch).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array, check_se3
from ..errors import InputError, UnknownFrameError
from ..lie import adjoint, inv_se3
from ._chain import Chain, generalized_inertia

__all__ = ["PinocchioBinding", "chain_from_urdf", "hand_from_urdf", "load_urdf_model"]

_REVOLUTE = {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"}
_CONTINUOUS = {"JointModelRUBX", "JointModelRUBY", "JointModelRUBZ", "JointModelRevoluteUnboundedUnaligned"}
_PRISMATIC = {"JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"}


def _pin() -> Any:
    import pinocchio

    return pinocchio


def load_urdf_model(urdf_path: str | os.PathLike[str]) -> Any:
    """Pinocchio model of a URDF file (kinematics and inertias only; meshes are not read)."""
    if not isinstance(urdf_path, (str, os.PathLike)):
        raise InputError(f"urdf_path: expected a path to a URDF file, got {type(urdf_path).__name__}")
    path = os.fspath(urdf_path)
    if not os.path.isfile(path):
        raise InputError(f"urdf_path: no such file {path!r}")
    try:
        return _pin().buildModelFromUrdf(path)
    except Exception as exc:  # Pinocchio raises plain RuntimeError / ValueError on malformed files
        raise InputError(f"urdf_path: Pinocchio could not read {path!r}: {exc}") from exc


def _se3(M: Any) -> FloatArray:
    return np.asarray(M.homogeneous, dtype=float).copy()


def _frame_id(model: Any, name: str, what: str) -> int:
    if not isinstance(name, str):  # Pinocchio's Boost.Python binding would raise its own ArgumentError
        raise InputError(f"{what}: expected a frame name (str), got {name!r}")
    if not model.existFrame(name):
        names = sorted({f.name for f in model.frames})
        raise UnknownFrameError(f"{what}: frame {name!r} does not exist in the URDF; frames are {names}")
    return int(model.getFrameId(name))


@dataclass(frozen=True, eq=False)
class PinocchioBinding:
    """A chain's reduced Pinocchio model, and the pose of Pinocchio's world in the chain's base frame.

    ``q_of_theta`` maps joint angles θ to Pinocchio's configuration vector (continuous joints use (cos θ, sin θ)).
    """

    model: Any
    data: Any
    tip_frame: int
    g_bw: FloatArray
    continuous: tuple[bool, ...]

    def placed(self, g_pb: FloatArray) -> PinocchioBinding:
        """The binding of the chain after :func:`handdyn.place_chain` by ``g_pb``."""
        return PinocchioBinding(self.model, self.model.createData(), self.tip_frame, g_pb @ self.g_bw, self.continuous)

    def q_of_theta(self, theta: FloatArray) -> FloatArray:
        if not any(self.continuous):
            return theta
        parts = []
        for t, c in zip(theta, self.continuous):
            parts.extend([np.cos(t), np.sin(t)] if c else [t])
        return np.array(parts)

    def _one(self, what: str, q: FloatArray, gravity: FloatArray, *extra: FloatArray) -> FloatArray:
        pin = self._pin
        m, d = self.model, self.data
        Ad = adjoint(self.g_bw)
        if what == "forward_kinematics":
            pin.framesForwardKinematics(m, d, q)
            return self.g_bw @ _se3(d.oMf[self.tip_frame])
        if what in ("spatial_jacobian", "body_jacobian"):
            ref = pin.WORLD if what == "spatial_jacobian" else pin.LOCAL
            J = pin.computeFrameJacobian(m, d, q, self.tip_frame, ref)
            return Ad @ J if what == "spatial_jacobian" else np.array(J)
        if what in ("spatial_jacobian_dot", "body_jacobian_dot"):
            ref = pin.WORLD if what == "spatial_jacobian_dot" else pin.LOCAL
            pin.computeJointJacobiansTimeVariation(m, d, q, extra[0])
            pin.updateFramePlacements(m, d)
            dJ = pin.getFrameJacobianTimeVariation(m, d, self.tip_frame, ref)
            return Ad @ dJ if what == "spatial_jacobian_dot" else np.array(dJ)
        self._set_gravity(gravity)
        if what == "mass_matrix":
            M = np.array(pin.crba(m, d, q))
            return np.triu(M) + np.triu(M, 1).T
        if what == "coriolis_matrix":
            return np.array(pin.computeCoriolisMatrix(m, d, q, extra[0]))
        if what == "gravity_forces":
            return np.array(pin.computeGeneralizedGravity(m, d, q))
        if what == "inverse_dynamics":
            return np.array(pin.rnea(m, d, q, extra[0], extra[1]))
        raise InputError(f"unknown quantity {what!r}")  # pragma: no cover

    @property
    def _pin(self) -> Any:
        return _pin()

    def _set_gravity(self, gravity: FloatArray) -> None:
        g_w = self.g_bw[:3, :3].T @ gravity  # chain gravity is in the base frame b; Pinocchio's in its world
        self.model.gravity.linear = g_w

    def batched(
        self, theta: FloatArray, what: str, *extra: FloatArray, gravity: ArrayLike = (0.0, 0.0, 0.0)
    ) -> FloatArray:
        """Evaluate one quantity at every state of a batch with a Python loop of Pinocchio calls.

        ``gravity`` is the chain's gravity, in its base frame (used by the dynamics quantities).
        """
        grav = np.asarray(gravity, dtype=float)
        if not all(np.all(np.isfinite(a)) for a in (theta, *extra)):
            raise InputError("theta: expected finite values, got NaN or inf")
        batch = theta.shape[:-1]
        flat_t = theta.reshape(-1, theta.shape[-1])
        flat_x = [np.broadcast_to(e, theta.shape).reshape(-1, theta.shape[-1]) for e in extra]
        outs = [
            self._one(what, self.q_of_theta(flat_t[i]), grav, *(x[i] for x in flat_x)) for i in range(flat_t.shape[0])
        ]
        out = np.stack(outs) if outs else np.zeros((0,))
        return out.reshape(batch + out.shape[1:])


def _chain_from_model(
    model: Any,
    tip: str,
    base: str | None,
    gravity: ArrayLike | None,
    damping: bool,
    name: str,
) -> Chain:
    pin = _pin()
    tip_id = _frame_id(model, tip, "tip")
    tip_joint = int(model.frames[tip_id].parentJoint)
    if base is None:
        base_joint, base_id = 0, None
    else:
        base_id = _frame_id(model, base, "base")
        base_joint = int(model.frames[base_id].parentJoint)
    path = [int(j) for j in model.supports[tip_joint]]
    above = [int(j) for j in model.supports[base_joint]]
    if path[: len(above)] != above:
        raise InputError(f"base: frame {base!r} is not on the path from the URDF root to the tip {tip!r}")
    chain_joints = path[len(above) :]
    if not chain_joints:
        raise InputError(f"tip: no joint moves frame {tip!r} relative to the base {base or 'root'!r}")
    q0 = pin.neutral(model)
    lock = [j for j in range(1, model.njoints) if j not in chain_joints]
    reduced = pin.buildReducedModel(model, lock, q0) if lock else model.copy()
    data = reduced.createData()
    qr = pin.neutral(reduced)
    continuous = []
    for j in range(1, reduced.njoints):
        kind = reduced.joints[j].shortname()
        if kind in _CONTINUOUS:
            continuous.append(True)
        elif kind in _REVOLUTE or kind in _PRISMATIC:
            continuous.append(False)
        else:
            raise InputError(
                f"urdf: joint {reduced.names[j]!r} is a {kind}; an open chain in POE form takes revolute, "
                "continuous and prismatic joints only"
            )
    pin.framesForwardKinematics(reduced, data, qr)
    pin.computeJointJacobians(reduced, data, qr)
    tip_r = _frame_id(reduced, tip, "tip")
    if base is None:
        g_wb = np.eye(4)
    else:
        g_wb = _se3(data.oMf[_frame_id(reduced, base, "base")])
    g_bw = inv_se3(g_wb)
    Ad_bw = adjoint(g_bw)
    twists, frames, inertias, names = [], [], [], []
    for j in range(1, reduced.njoints):
        iv = reduced.joints[j].idx_v
        xi_w = np.array(pin.getJointJacobian(reduced, data, j, pin.WORLD))[:, iv]
        twists.append(Ad_bw @ xi_w)
        frames.append(g_bw @ _se3(data.oMi[j]))
        Y = reduced.inertias[j]
        if Y.mass > 0:
            inertias.append(generalized_inertia(float(Y.mass), np.array(Y.inertia), np.array(Y.lever)))
        else:
            inertias.append(np.zeros((6, 6)))
        names.append(str(reduced.names[j]))
    tw = np.array(twists)
    # Pinocchio's unaligned axes are normalised only to float precision of the URDF text: renormalise.
    for i, xi in enumerate(tw):
        w = np.linalg.norm(xi[3:])
        tw[i] = xi / w if w > 0.5 else xi / np.linalg.norm(xi[:3])
    g_st0 = g_bw @ _se3(data.oMf[tip_r])
    if gravity is None:
        grav = g_bw[:3, :3] @ np.array(model.gravity.linear)
    else:
        grav = as_array(gravity, "gravity", (3,), batch=False)
    damp = np.array(reduced.damping, dtype=float) if damping else None
    binding = PinocchioBinding(reduced, data, tip_r, g_bw, tuple(continuous))
    return Chain(
        tw,
        g_st0,
        np.array(frames),
        np.array(inertias),
        gravity=grav,
        damping=damp,
        joint_names=tuple(names),
        name=name or tip,
        pinocchio=binding,
    )


def chain_from_urdf(
    urdf_path: str | os.PathLike[str],
    tip: str,
    base: str | None = None,
    *,
    gravity: ArrayLike | None = None,
    damping: bool = False,
    name: str = "",
) -> Chain:
    """The open chain of a URDF between a base frame and a tip frame, in POE form.

    Parameters
    ----------
    urdf_path : path
        URDF file.
    tip : str
        Name of the tool frame (a link or joint frame of the URDF).
    base : str or None
        Name of the base frame; None is the URDF root (Pinocchio's world). Joints above the base are locked at
        their neutral position.
    gravity : array-like, shape (3,), optional
        Gravity in the base frame; default: Pinocchio's (0, 0, −9.81) in the URDF world, re-expressed in the base.
    damping : bool
        Take the viscous damping of the URDF's ``<dynamics damping=...>`` into N. Off by default: Pinocchio's
        ``rnea`` and ``computeGeneralizedGravity`` ignore it, and hand URDFs often carry simulator-tuned values.
    name : str
        Name of the chain (default: the tip).

    Returns
    -------
    Chain
        With a Pinocchio binding, so that ``backend="pinocchio"`` works.

    Raises
    ------
    UnknownFrameError
        If ``tip`` or ``base`` is not a frame of the URDF (the message lists the frames).
    """
    model = load_urdf_model(urdf_path)
    return _chain_from_model(model, tip, base, gravity, damping, name)


def hand_from_urdf(
    urdf_path: str | os.PathLike[str],
    tips: Sequence[str],
    base: str | None = None,
    *,
    gravity: ArrayLike | None = None,
    damping: bool = False,
    names: Sequence[str] | None = None,
    g_pb: ArrayLike | None = None,
) -> list[Chain]:
    """Split a tree-shaped hand into its fingers: one chain per tip, all from the same base (the palm).

    Parameters
    ----------
    urdf_path : path
    tips : sequence of str
        Fingertip frame names, in finger order.
    base : str or None
        The palm frame (None: the URDF root).
    names : sequence of str, optional
        Finger names (default: the tips).
    g_pb : array-like, shape (4, 4), optional
        Place the base frame in another palm frame p (see :func:`handdyn.place_chain`).

    Returns
    -------
    list of Chain
    """
    if isinstance(tips, str) or len(tips) == 0:
        raise InputError(f"tips: expected a non-empty list of frame names, got {tips!r}")
    if names is not None and len(names) != len(tips):
        raise InputError(f"names: expected {len(tips)} names, one per tip, got {len(names)}")
    model = load_urdf_model(urdf_path)
    chains = [
        _chain_from_model(model, tip, base, gravity, damping, names[i] if names else tip) for i, tip in enumerate(tips)
    ]
    if g_pb is not None:
        from ._chain import place_chain

        g = as_array(g_pb, "g_pb", (4, 4), batch=False)
        check_se3(g, "g_pb")
        chains = [place_chain(c, g) for c in chains]
    return chains

r"""Robot hand dynamics: fingers and a grasped object under the grasp constraint (MLS §6.2).

A hand of k fingers (open chains with a common palm frame *p*) holds a rigid object (body frame *o* at its centre of
mass) at k contacts fixed in the object and in the fingertips. With θ the stacked finger joints, g_po the object
pose and V = V^b_po its body velocity, the grasp constraint is (MLS (6.13))

.. math:: J_h(\theta, g_{po})\,\dot\theta = G^T V,

with the grasp map :math:`G = [\mathrm{Ad}^T_{g_{oc_1}^{-1}}B_{c_1}\ \cdots]` (constant: the contacts do not move on
the object) and the hand Jacobian :math:`J_h = \mathrm{diag}(B_{c_i}^T\mathrm{Ad}^{-1}_{g_{pc_i}}J^s_{pf_i}(\theta_i))`,
:math:`g_{pc_i} = g_{po}g_{oc_i}`. The finger and object equations are

.. math::
    M_f\ddot\theta + C_f\dot\theta + N_f = \tau - J_h^T f_c, \qquad
    M_o\dot V + C_oV + N_o = G f_c,

where :math:`f_c` are the contact forces the fingers apply to the object (contact-frame components, normal > 0 when
pushing). For a square invertible :math:`J_h`, eliminating f_c and θ̇ = J_h⁻¹GᵀV gives the object-space dynamics
(MLS (6.21)–(6.22)), written here with :math:`X = J_h^{-1}G^T`:

.. math::
    \tilde M = M_o + X^T M_f X,\quad \tilde C = C_o + X^T(C_f X + M_f\dot X),\quad
    \tilde N = N_o + X^T N_f,\quad F = X^T\tau = G J_h^{-T}\tau,

and :math:`\dot X = -J_h^{-1}\dot J_h X`, with the exact derivative
:math:`\dot J_h = \mathrm{diag}(B_{c_i}^T\mathrm{Ad}^{-1}_{g_{pc_i}}
(\dot J^s_{pf_i} - \mathrm{ad}_{V^s_{po}}J^s_{pf_i}))`,
since :math:`\tfrac{d}{dt}\mathrm{Ad}^{-1}_{g_{pc}} = -\mathrm{Ad}^{-1}_{g_{pc}}\mathrm{ad}_{V^s_{pc}}` and the
contact frames move with the object, :math:`V^s_{pc} = V^s_{po} = \mathrm{Ad}_{g_{po}}V`.

Planar grasps (contacts with SE(2) frames) use the same formulas with planar object coordinates:
g_po (3, 3), V = (v_x, v_y, ω) and G of 3 rows; the fingers are spatial chains moving in the xy plane.

The functions here are the functional core; :class:`HandObjectSystem` bundles the model.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array, check_finite, check_instance, check_se2, check_se3
from ..chains import (
    Chain,
    ChainSet,
    RigidBody,
    forward_kinematics,
    spatial_jacobian,
    spatial_jacobian_dot,
)
from ..errors import ConstraintViolationError, InputError, ShapeError
from ..lie import ad, adjoint, adjoint_inv, inv_se3, lift_se2, lift_se2_twist, log_so3
from ._state import GraspState, _make_state, grasp_state

__all__ = [
    "HandObjectSystem",
    "contact_frames_finger",
    "contact_frames_object",
    "grasp_residual",
    "hand_jacobian",
    "hand_jacobian_dot",
]

_PLANAR_ROWS = (0, 1, 5)  # (v_x, v_y, ω_z) of a spatial twist
_SING_PIVOT = 1e-9  # LU pivot ratio below which J_h is checked by its singular values


@dataclass(frozen=True, eq=False, init=False)
class HandObjectSystem:
    r"""A multifingered hand holding a rigid object (MLS §6.2).

    Parameters
    ----------
    fingers : sequence of Chain, or ChainSet
        The fingers, all with the palm *p* as base frame; finger *i* has joints θ_i and touches the object with
        its last link at contact *i*.
    contacts : sequence of Contact
        One per finger, in finger order: frames :math:`g_{oc_i}` on the object (z axis = inward normal; planar
        contacts: SE(2) frames, y axis = inward normal), model and friction.
    mass : float
        Object mass.
    inertia : array-like, shape (3, 3)
        Object rotational inertia about its centre of mass in the body frame *o* (planar: only I_zz is used; a
        scalar is accepted).
    g_tc : sequence of array-like (4, 4), optional
        Per finger, the pose of the contact frame c_i in the finger's tool frame t_i (None: identity). At a
        consistent grasp the origins of :math:`g_{pt_i}(\theta)g_{t_ic_i}` and :math:`g_{po}g_{oc_i}` coincide.
    gravity : array-like, shape (3,)
        In the palm frame; it acts on the fingers and the object alike, whatever the chains were built with.
    atol : float
        Tolerance (metres) on the distance between the finger-side and object-side contact points of a consistent
        grasp (default 1e-6).
    name : str, optional
    """

    fingers: ChainSet
    contacts: tuple[Any, ...]
    body: RigidBody
    gravity: FloatArray
    planar: bool
    atol: float
    name: str
    nominal: GraspState = field(repr=False)  # the contact frames the model was built with (hand._state)
    rows: tuple[tuple[int, ...], ...] = field(repr=False)
    row_offsets: tuple[int, ...] = field(repr=False)
    _comp: np.ndarray = field(repr=False)  # (m,) twist component each constraint row keeps
    _row_offsets: np.ndarray = field(repr=False)  # (k + 1,)
    _has_rigid: bool = field(repr=False)

    def __init__(
        self,
        fingers: Sequence[Chain] | ChainSet,
        contacts: Sequence[Any],
        mass: float,
        inertia: ArrayLike,
        g_tc: Sequence[ArrayLike] | ArrayLike | None = None,
        gravity: ArrayLike = (0.0, 0.0, -9.81),
        *,
        atol: float = 1e-6,
        name: str = "",
    ) -> None:
        from ..grasp import as_contacts, grasp_map

        if not isinstance(fingers, (ChainSet, Sequence)) or isinstance(fingers, str):
            raise InputError(f"fingers: expected a ChainSet or a sequence of Chains, got {type(fingers).__name__}")
        chains = fingers.chains if isinstance(fingers, ChainSet) else tuple(fingers)
        cs = as_contacts(contacts)
        if len(chains) != len(cs):
            raise ShapeError(
                f"fingers, contacts: expected one contact per finger, got {len(chains)} fingers and {len(cs)} contacts"
            )
        planar = cs[0].planar
        if any(c.planar != planar for c in cs):
            raise InputError("contacts: mixes planar and spatial contacts")
        grav = as_array(gravity, "gravity", (3,), batch=False)
        check_finite(grav, "gravity")
        # a ChainSet with this gravity is shared as it is (its compiled data are not re-packed)
        if isinstance(fingers, ChainSet) and np.array_equal(fingers.gravity, grav):
            fset = fingers
        else:
            fset = ChainSet(chains, gravity=grav)
        I = as_array(inertia, "inertia")
        if planar and I.ndim == 0:
            I = np.diag([float(I), float(I), float(I)])
        body = RigidBody(mass, I, name="object")
        k = len(cs)
        if g_tc is None:
            tc = np.tile(np.eye(4), (k, 1, 1))
        else:
            tc = as_array(np.asarray(g_tc, dtype=float), "g_tc", (k, 4, 4), batch=False)
            check_se3(tc, "g_tc")
        rows = tuple(_contact_rows(c) for c in cs)
        offs = tuple(int(x) for x in np.concatenate([[0], np.cumsum([len(r) for r in rows])]))
        g_oc = np.array([lift_se2(c.g_oc) if planar else c.g_oc for c in cs])
        G = grasp_map(cs)
        object.__setattr__(self, "nominal", _make_state(g_oc, tc, G))
        object.__setattr__(self, "fingers", fset)
        object.__setattr__(self, "contacts", cs)
        object.__setattr__(self, "body", body)
        object.__setattr__(self, "gravity", fset.gravity)
        object.__setattr__(self, "planar", planar)
        object.__setattr__(self, "atol", float(atol))
        object.__setattr__(self, "name", str(name))
        object.__setattr__(self, "rows", rows)
        object.__setattr__(self, "row_offsets", offs)
        object.__setattr__(self, "_comp", np.array([r for rr in rows for r in rr], dtype=np.int64))
        object.__setattr__(self, "_row_offsets", np.array(offs, dtype=np.int64))
        object.__setattr__(self, "_has_rigid", any(c.model == "rigid" for c in cs))

    @classmethod
    def from_fingertips(
        cls,
        fingers: Sequence[Chain] | ChainSet,
        theta: ArrayLike,
        mass: float,
        inertia: ArrayLike,
        *,
        model: str = "point",
        mu: float | None = None,
        gamma: float | None = None,
        g_po: ArrayLike | None = None,
        normals: ArrayLike | None = None,
        g_tc: Sequence[ArrayLike] | ArrayLike | None = None,
        gravity: ArrayLike = (0.0, 0.0, -9.81),
        atol: float = 1e-6,
        name: str = "",
    ) -> tuple[HandObjectSystem, FloatArray]:
        r"""A consistent grasp made at a finger posture: the contacts are placed where the fingertips are.

        The contact point of finger *i* is the origin of :math:`g_{pt_i}(\theta)g_{t_ic_i}` (the tool point if
        ``g_tc`` is None); its inward normal is ``normals[i]`` (palm frame) or, by default, the direction from the
        contact point to the object origin. The object frame is ``g_po`` (default: at the centroid of the contact
        points, axes of the palm). Contact frames have z = normal; the finger-side frames are given the same
        orientation, so that hand_jacobian(hand, θ) with and without g_po agree.

        Returns
        -------
        hand : HandObjectSystem
        g_po : ndarray, shape (4, 4)
        """
        from ..grasp import Contact

        if not isinstance(fingers, (ChainSet, Sequence)) or isinstance(fingers, str):
            raise InputError(f"fingers: expected a ChainSet or a sequence of Chain, got {type(fingers).__name__}")
        chains = fingers.chains if isinstance(fingers, ChainSet) else tuple(fingers)
        for i, c in enumerate(chains):
            check_instance(c, Chain, f"fingers[{i}]")
        fset = ChainSet(chains, gravity=np.asarray(gravity, dtype=float))
        t = as_array(theta, "theta", (None,), batch=False)
        if t.shape != (fset.n,):
            raise ShapeError(f"fingers, theta: the {fset.k} fingers have {fset.n} joints, theta has shape {t.shape}")
        k = fset.k
        tc0 = np.tile(np.eye(4), (k, 1, 1)) if g_tc is None else as_array(np.asarray(g_tc, float), "g_tc", (k, 4, 4),
                                                                          batch=False)
        g_pt = forward_kinematics(fset, t)
        pts = (g_pt @ tc0)[:, :3, 3]
        if g_po is None:
            g_obj = np.eye(4)
            g_obj[:3, 3] = pts.mean(axis=0)
        else:
            g_obj = as_array(g_po, "g_po", (4, 4), batch=False)
            check_se3(g_obj, "g_po")
        if normals is None:
            nrm = g_obj[:3, 3] - pts
        else:
            nrm = as_array(normals, "normals", (k, 3), batch=False).copy()
        lens = np.linalg.norm(nrm, axis=1)
        if np.any(lens < 1e-12):
            raise InputError("normals: a contact normal is zero (a contact point at the object origin?)")
        nrm = nrm / lens[:, None]
        contacts, tcs = [], []
        for i in range(k):
            z = nrm[i]
            ref = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
            x = ref - (ref @ z) * z
            x /= np.linalg.norm(x)
            R = np.column_stack([x, np.cross(z, x), z])
            g_pc = np.eye(4)
            g_pc[:3, :3], g_pc[:3, 3] = R, pts[i]
            g_oc = inv_se3(g_obj) @ g_pc
            contacts.append(Contact(g_oc, model, mu, gamma, name=f"{chains[i].name or i}"))
            tcs.append(inv_se3(g_pt[i]) @ g_pc)
        hand = cls(fset, contacts, mass, inertia, g_tc=np.array(tcs), gravity=gravity, atol=atol, name=name)
        return hand, g_obj

    # ------------------------------------------------------------------ sizes
    @property
    def k(self) -> int:
        """Number of fingers (= contacts)."""
        return len(self.contacts)

    @property
    def n(self) -> int:
        """Number of finger joints N = Σ n_i."""
        return self.fingers.n

    @property
    def m(self) -> int:
        """Number of contact force components Σ m_i."""
        return self.row_offsets[-1]

    @property
    def dim(self) -> int:
        """Object velocity coordinates: 6 (spatial) or 3 (planar)."""
        return 3 if self.planar else 6

    @property
    def pose_shape(self) -> tuple[int, int]:
        return (3, 3) if self.planar else (4, 4)

    # ------------------------------------------------------------------ the nominal grasp state
    @property
    def g_oc(self) -> FloatArray:
        """The nominal contact frames on the object, (k, 4, 4) (lifted for planar): ``self.nominal.g_oc``."""
        return self.nominal.g_oc

    @property
    def g_tc(self) -> FloatArray:
        """The nominal contact frames in the fingertip frames, (k, 4, 4): ``self.nominal.g_tc``."""
        return self.nominal.g_tc

    @property
    def G(self) -> FloatArray:
        """The grasp map of the nominal contact frames, (d, Σm): ``self.nominal.G``."""
        return self.nominal.G

    def grasp_state(self, g_oc: ArrayLike | None = None, g_tc: ArrayLike | None = None, *, check: bool = True
                    ) -> GraspState:
        """A :class:`GraspState` of this model with new contact frames (see :func:`handdyn.hand.grasp_state`): what
        a controller builds every tick when it re-estimates the contacts, instead of a new model."""
        return grasp_state(self, g_oc, g_tc, check=check)

    def with_contacts(self, contacts: Sequence[Any], g_tc: ArrayLike | None = None) -> HandObjectSystem:
        """A new model with other contacts (other models, friction coefficients or nominal frames), sharing the
        fingers (their compiled data are not re-packed), the object and the gravity."""
        return HandObjectSystem(self.fingers, contacts, self.body.mass, self.body.inertia,
                                g_tc=self.g_tc if g_tc is None else g_tc, gravity=self.gravity, atol=self.atol,
                                name=self.name)

    def object_terms(self, g_po: FloatArray, Vb_po: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """M_o, C_o (skew), N_o of the object in its own coordinates (see :class:`handdyn.chains.RigidBody`)."""
        m = self.body.mass
        if not self.planar:
            from ..chains import body_dynamics

            M, C, N = body_dynamics(self.body, g_po, Vb_po, self.gravity)
            return np.array(M), C, N
        Izz = self.body.inertia[2, 2]
        M = np.diag([m, m, Izz])
        w = Vb_po[2]
        C = np.array([[0.0, -m * w, 0.0], [m * w, 0.0, 0.0], [0.0, 0.0, 0.0]])
        N = np.zeros(3)
        N[:2] = -m * g_po[:2, :2].T @ self.gravity[:2]
        return M, C, N

    def __repr__(self) -> str:
        kind = "planar " if self.planar else ""
        return (f"<HandObjectSystem{' ' + repr(self.name) if self.name else ''}: {kind}{self.k} fingers, "
                f"{self.n} joints, {self.m} contact force components>")


def _contact_rows(c: Any) -> tuple[int, ...]:
    """Rows of Ad⁻¹_{g_pc} J^s that B_cᵀ keeps (planar contacts: of the lifted frame)."""
    if c.planar:
        return {"point": (0, 1), "frictionless": (1,), "rigid": (0, 1, 5)}[c.model]
    return tuple(c.columns)


# ---------------------------------------------------------------------------------------------- state checks
def _state(hand: HandObjectSystem, contacts: GraspState | None) -> GraspState:
    """The grasp state to use: the given one (checked to be of this hand) or the model's nominal one."""
    if contacts is None:
        return hand.nominal
    if not isinstance(contacts, GraspState):
        raise InputError(f"contacts: expected a handdyn.hand.GraspState (hand.grasp_state(...)), got "
                         f"{type(contacts).__name__}")
    if contacts.g_oc.shape[-3] != hand.k or contacts.G.shape[-1] != hand.m:
        raise ShapeError(f"contacts: a grasp state of {contacts.g_oc.shape[-3]} contacts and {contacts.G.shape[-1]} "
                         f"force components, for a hand of {hand.k} contacts and {hand.m}")
    return contacts


def _single(hand: HandObjectSystem, contacts: GraspState | None) -> GraspState:
    cs = _state(hand, contacts)
    if cs.batch_shape:
        raise ShapeError(f"contacts: expected one grasp state here, got a batch of shape {cs.batch_shape}")
    return cs


def _pose(hand: HandObjectSystem, g_po: ArrayLike) -> FloatArray:
    g = as_array(g_po, "g_po", hand.pose_shape, batch=False)
    check_finite(g, "g_po")
    if hand.planar:
        from .._validation import check_se2

        check_se2(g, "g_po")
        return lift_se2(g)
    check_se3(g, "g_po")
    return g


def _twist(hand: HandObjectSystem, Vb_po: ArrayLike) -> FloatArray:
    V = as_array(Vb_po, "Vb_po", (hand.dim,), batch=False)
    check_finite(V, "Vb_po")
    return V


def _joints(hand: HandObjectSystem, x: ArrayLike, name: str) -> FloatArray:
    t = as_array(x, name, (hand.n,), batch=False)
    check_finite(t, name)
    return t


def contact_frames_finger(hand: HandObjectSystem, theta: ArrayLike, *, contacts: GraspState | None = None
                          ) -> FloatArray:
    r"""The contact frames on the finger side, :math:`g_{pt_i}(\theta_i)g_{t_ic_i}`, shape (..., k, 4, 4).

    Broadcasts over leading batch axes of ``theta`` (..., N) and of the grasp state ``contacts``.
    """
    check_instance(hand, HandObjectSystem, "hand")
    t = as_array(theta, "theta", (hand.n,))
    check_finite(t, "theta")
    g_pt = forward_kinematics(hand.fingers, t)
    return g_pt @ _state(hand, contacts).g_tc


def contact_frames_object(hand: HandObjectSystem, g_po: ArrayLike, *, contacts: GraspState | None = None
                          ) -> FloatArray:
    r"""The contact frames on the object side, :math:`g_{po}g_{oc_i}`, shape (..., k, 4, 4) (lifted for planar).

    Broadcasts over leading batch axes of ``g_po`` (..., 4, 4) and of the grasp state ``contacts``.
    """
    check_instance(hand, HandObjectSystem, "hand")
    g = as_array(g_po, "g_po", hand.pose_shape)
    check_finite(g, "g_po")
    if hand.planar:
        check_se2(g, "g_po")
        g = lift_se2(g)
    else:
        check_se3(g, "g_po")
    return g[..., None, :, :] @ _state(hand, contacts).g_oc


def grasp_residual(hand: HandObjectSystem, theta: ArrayLike, g_po: ArrayLike, *,
                   contacts: GraspState | None = None) -> FloatArray:
    """Distance (metres) between the finger-side and object-side contact points of each contact, shape (..., k).

    Orientations are not compared: point and soft contacts leave the relative rotation (or most of it) free.
    Broadcasts over leading batch axes of ``theta``, ``g_po`` and ``contacts`` (e.g. many candidate contact
    placements for one hand).
    """
    check_instance(hand, HandObjectSystem, "hand")
    gf = contact_frames_finger(hand, theta, contacts=contacts)
    go = contact_frames_object(hand, g_po, contacts=contacts)
    return np.linalg.norm(gf[..., :3, 3] - go[..., :3, 3], axis=-1)


def _check_grasp(hand: HandObjectSystem, theta: FloatArray, g4: FloatArray, cs: GraspState | None = None) -> None:
    cs = hand.nominal if cs is None else cs
    gf = forward_kinematics(hand.fingers, theta) @ cs.g_tc
    go = g4 @ cs.g_oc
    d = np.linalg.norm(gf[:, :3, 3] - go[:, :3, 3], axis=-1)
    bad = np.flatnonzero(d > hand.atol)
    if bad.size:
        i = int(bad[0])
        raise ConstraintViolationError(
            f"theta, g_po: not a consistent grasp: the contact point of finger {i} is {d[i]:.3g} m from its contact "
            f"on the object (tolerance {hand.atol:g} m)"
        )
    for i, c in enumerate(hand.contacts):
        if c.model == "rigid":  # a weld fixes the relative orientation too
            ang = float(np.linalg.norm(log_so3(go[i, :3, :3].T @ gf[i, :3, :3], check=False)))
            if ang > hand.atol:
                raise ConstraintViolationError(
                    f"theta, g_po: not a consistent grasp: the welded frames of finger {i} differ by a rotation of "
                    f"{ang:.3g} rad (tolerance {hand.atol:g})"
                )


# ---------------------------------------------------------------------------------------------- Jacobians
def _jh(hand: HandObjectSystem, Js: FloatArray, g_pc: FloatArray) -> FloatArray:
    """J_h from the block-diagonal spatial Jacobian (6k, N) and the contact frames (k, 4, 4)."""
    Ai = adjoint_inv(g_pc)  # (..., k, 6, 6)
    J = np.zeros(np.broadcast_shapes(Ai.shape[:-3], Js.shape[:-2]) + (hand.m, hand.n))
    for i, (sl, rows) in enumerate(zip(hand.fingers.slices(), hand.rows)):
        r0 = hand.row_offsets[i]
        J[..., r0 : r0 + len(rows), sl] = Ai[..., i, list(rows), :] @ Js[..., 6 * i : 6 * i + 6, sl]
    return J


def hand_jacobian(hand: HandObjectSystem, theta: ArrayLike, g_po: ArrayLike | None = None, *,
                  contacts: GraspState | None = None) -> FloatArray:
    r"""The hand Jacobian :math:`J_h(\theta, g_{po})`, shape (..., Σm, N) (MLS (5.?), §6.2).

    Rows: for each contact, the components :math:`B_{c_i}^T` of the velocity of finger *i*'s body at the contact
    frame, :math:`\mathrm{Ad}^{-1}_{g_{pc_i}}V^s_{pf_i}`, in contact-frame coordinates.

    Parameters
    ----------
    hand : HandObjectSystem
    theta : array-like, shape (N,)
    g_po : array-like, shape (4, 4), optional
        With the object pose, the contact frames are the object's, :math:`g_{po}g_{oc_i}` (the definition used by
        the dynamics); without it, the finger-side frames :math:`g_{pt_i}(\theta)g_{t_ic_i}`, which equal them at a
        consistent grasp whose g_tc orientations match the object's contact frames.
    contacts : GraspState, optional
        The contact frames (default: the model's nominal ones).

    Broadcasts over leading batch axes of ``theta`` (..., N), ``g_po`` and ``contacts``.
    """
    check_instance(hand, HandObjectSystem, "hand")
    t = as_array(theta, "theta", (hand.n,))
    check_finite(t, "theta")
    g_pc = (contact_frames_finger(hand, t, contacts=contacts) if g_po is None
            else contact_frames_object(hand, g_po, contacts=contacts))
    return _jh(hand, spatial_jacobian(hand.fingers, t), g_pc)


def _jh_dot(hand: HandObjectSystem, Js: FloatArray, dJs: FloatArray, g_pc: FloatArray, Vs_po: FloatArray
            ) -> FloatArray:
    Ai = adjoint_inv(g_pc)
    adV = ad(Vs_po)
    Jd = np.zeros((hand.m, hand.n))
    for i, (sl, rows) in enumerate(zip(hand.fingers.slices(), hand.rows)):
        r0 = hand.row_offsets[i]
        blk = dJs[6 * i : 6 * i + 6, sl] - adV @ Js[6 * i : 6 * i + 6, sl]
        Jd[r0 : r0 + len(rows), sl] = Ai[i][list(rows)] @ blk
    return Jd


def hand_jacobian_dot(
    hand: HandObjectSystem, theta: ArrayLike, dtheta: ArrayLike, g_po: ArrayLike, Vb_po: ArrayLike, *,
    contacts: GraspState | None = None,
) -> FloatArray:
    r"""The exact time derivative of :math:`J_h(\theta, g_{po})` along (θ̇, V^b_po), shape (Σm, N).

    :math:`\dot J_h = \mathrm{diag}(B_{c_i}^T\mathrm{Ad}^{-1}_{g_{pc_i}}(\dot J^s_{pf_i}-\mathrm{ad}_{V^s_{po}}
    J^s_{pf_i}))` with :math:`V^s_{po} = \mathrm{Ad}_{g_{po}}V^b_{po}`.
    """
    check_instance(hand, HandObjectSystem, "hand")
    t = _joints(hand, theta, "theta")
    dt = _joints(hand, dtheta, "dtheta")
    g4 = _pose(hand, g_po)
    V = _twist(hand, Vb_po)
    V6 = lift_se2_twist(V) if hand.planar else V
    return _jh_dot(hand, spatial_jacobian(hand.fingers, t), spatial_jacobian_dot(hand.fingers, t, dt),
                   g4 @ _single(hand, contacts).g_oc, adjoint(g4) @ V6)

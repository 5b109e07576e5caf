r"""The grasp map, the hand Jacobian and the kinematic properties of a grasp (MLS §5.2 and §5.5).

**Grasp map.** A contact force :math:`f_{c_i}` (components in the contact frame, see :class:`handdyn.Contact`)
applies the object wrench :math:`F_o = \mathrm{Ad}^T_{g_{oc_i}^{-1}} B_{c_i} f_{c_i}` (force first, object body
coordinates, at the origin of *o*), so that for *k* contacts

.. math:: F_o = G f_c, \qquad
   G = \begin{bmatrix}\mathrm{Ad}^T_{g_{oc_1}^{-1}} B_{c_1} & \cdots & \mathrm{Ad}^T_{g_{oc_k}^{-1}} B_{c_k}
   \end{bmatrix} \in \mathbb R^{6\times\sum m_i},
   \qquad \mathrm{Ad}^T_{g^{-1}} = \begin{bmatrix} R & 0\\ \hat p R & R\end{bmatrix}

(MLS §5.2). Dually, :math:`G^T V^b_{po}` is the velocity of the object at the contact frames, in contact
coordinates, restricted to the directions the contacts constrain.

**Hand Jacobian.** Finger *i* is an open chain (:class:`handdyn.Chain`) whose base frame is the palm *p* and whose
last link carries the contact. With :math:`g_{pc_i} = g_{po}\,g_{oc_i}` the contact frame in palm coordinates,

.. math:: J_{h,i}(\theta_i) = B_{c_i}^T\,\mathrm{Ad}^{-1}_{g_{pc_i}}\,J^s_{pf_i}(\theta_i)
   \;(= B_{c_i}^T\,\mathrm{Ad}^{-1}_{g_{f_ic_i}} J^b_{pf_i}), \qquad
   J_h = \mathrm{diag}(J_{h,1}, \ldots, J_{h,k})

is the velocity of the finger's material point at the contact, in contact coordinates, restricted by
:math:`B_{c_i}` (MLS §5.5), and the grasp constraint is :math:`J_h\dot\theta = G^T V^b_{po}` (MLS §5.5).
``hd.hand_jacobian(hand, theta)`` of the hand-dynamics layer calls :func:`hand_jacobian_from_chains`.

**Properties** (MLS §5.5): a grasp is *manipulable* if every object motion can be produced by the fingers,
:math:`\mathcal R(G^T) \subseteq \mathcal R(J_h)`; *redundant* if :math:`\mathcal N(J_h) \ne 0` (finger motions
that leave the object at rest); :math:`\mathcal N(G)` are the internal forces, :math:`\mathcal N(J_h^T)` the contact
forces that the finger structure resists without joint torques.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array, check_finite, check_se2, check_se3, renamed
from ..chains import Chain, spatial_jacobian
from ..errors import InputError, ShapeError
from ..lie import adjoint_inv, lift_se2
from ._cones import _check_model
from ._contacts import Contact, _as_contact, _grasp_map_frames, as_contacts

__all__ = [
    "GraspProperties",
    "contact_frames",
    "contact_jacobian",
    "grasp_map",
    "grasp_properties",
    "hand_jacobian_from_chains",
]

RANK_RTOL = 1e-9  # singular values below RANK_RTOL * sigma_max count as zero


# ============================================================================================ grasp map
def _models(model: str | Sequence[str] | None, k: int, planar: bool) -> tuple[str, ...]:
    if model is None:
        raise InputError("model: needed with an array of contact frames ('frictionless', 'point', 'soft' or 'rigid')")
    if not isinstance(model, (str, Sequence)):
        raise InputError(f"model: expected a contact model name or one per contact frame, got {model!r}")
    models = (model,) * k if isinstance(model, str) else tuple(model)
    if len(models) != k:
        raise ShapeError(f"model: expected one model or {k} (one per contact frame), got {len(models)}")
    return tuple(_check_model(m, planar) for m in models)


def grasp_map(
    contacts: Sequence[Contact] | ArrayLike,
    model: str | Sequence[str] | None = None,
    *,
    check: bool = True,
) -> FloatArray:
    r"""The grasp map :math:`G = [\mathrm{Ad}^T_{g_{oc_1}^{-1}}B_{c_1} \cdots]` (MLS §5.2).

    Parameters
    ----------
    contacts : sequence of Contact, or array-like of shape (..., k, 4, 4) or (..., k, 3, 3)
        The contacts, or (batched) contact frames :math:`g_{oc_i}`; 3×3 frames are planar contacts.
    model : str or sequence of k str
        With frames only: the contact model of every frame (or of each).
    check : bool
        Validate the frames (SE(3)/SE(2)); pass False in hot loops.

    Returns
    -------
    ndarray, shape (..., 6, Σm) (planar (..., 3, Σm))
        :math:`F_o = G f_c`, object wrench in object body coordinates, force first.

    Examples
    --------
    Two antipodal point contacts on a unit-width box (normals along ±x):

    >>> import handdyn as hd
    >>> R1 = np.array([[0.0, 0, 1], [0, 1, 0], [-1, 0, 0]])   # z axis = +x
    >>> c1 = hd.Contact(hd.make_se3(R1, [-0.5, 0, 0]), mu=0.5)
    >>> c2 = hd.Contact(hd.make_se3(R1.T, [0.5, 0, 0]), mu=0.5)
    >>> G = hd.grasp_map([c1, c2]); G.shape, int(np.linalg.matrix_rank(G))
    ((6, 6), 5)
    """
    if isinstance(contacts, Contact) or (
        isinstance(contacts, Sequence) and len(contacts) > 0 and isinstance(contacts[0], Contact)
    ):
        cs = as_contacts(contacts) if check else tuple(contacts)  # type: ignore[arg-type]
        if model is not None:
            raise InputError("model: only with an array of frames; a Contact carries its own model")
        return np.concatenate([c.G for c in cs], axis=1) if len(cs) > 1 else cs[0].G.copy()
    if isinstance(contacts, Sequence) and len(contacts) == 0:
        raise InputError("contacts: expected at least one contact, got an empty list")
    g = as_array(contacts, "contacts")  # type: ignore[arg-type]
    if g.ndim < 3 or g.shape[-2:] not in ((4, 4), (3, 3)):
        raise ShapeError(
            f"contacts: expected Contacts or frames of shape (..., k, 4, 4) or (..., k, 3, 3), got {g.shape}"
        )
    planar = g.shape[-1] == 3
    k = g.shape[-3]
    if k == 0:
        raise InputError("contacts: expected at least one contact frame, got k = 0")
    models = _models(model, k, planar)
    if check:
        (check_se2 if planar else check_se3)(g, "contacts")
    return _grasp_map_frames(g, models, planar)


def contact_frames(g_po: ArrayLike, contacts: Sequence[Contact]) -> FloatArray:
    r"""The contact frames in palm coordinates, :math:`g_{pc_i} = g_{po}\,g_{oc_i}`, shape (..., k, 4, 4)
    (planar (..., k, 3, 3)).

    Parameters
    ----------
    g_po : array-like, shape (..., 4, 4) (planar (..., 3, 3))
        The object pose in the palm frame.
    contacts : sequence of Contact
    """
    cs = as_contacts(contacts)
    planar = cs[0].planar
    g = as_array(g_po, "g_po", (3, 3) if planar else (4, 4))
    (check_se2 if planar else check_se3)(g, "g_po")
    g_oc = np.stack([c.g_oc for c in cs])
    return g[..., None, :, :] @ g_oc


# ============================================================================================ hand Jacobian
def _contact_rows(contact: Contact) -> tuple[int, ...]:
    # rows of Ad^{-1}_{g_pc} J^s that B_c^T keeps; a planar contact uses (v_x, v_y) (and ω_z if rigid) of the
    # lifted frame
    if not contact.planar:
        return contact.columns
    return {"point": (0, 1), "frictionless": (1,), "rigid": (0, 1, 5)}[contact.model]


def contact_jacobian(
    chain: Chain, theta: ArrayLike, g_pc: ArrayLike, contact: Contact, *, check: bool = True
) -> FloatArray:
    r"""The contact Jacobian of one finger, :math:`B_c^T\,\mathrm{Ad}^{-1}_{g_{pc}}\,J^s_{pf}(\theta)` (MLS §5.5).

    The velocity of the finger's material point at the contact frame *c*, and the finger's angular velocity, in
    *c* coordinates, restricted to the components the contact transmits. For a planar contact the rows are
    :math:`(v_x, v_y)` (point) or :math:`v_y` (frictionless) of the planar contact frame lifted to SE(3).

    Parameters
    ----------
    chain : Chain
        The finger, base frame = palm *p*; the contact is on its last link.
    theta : array-like, shape (..., n)
    g_pc : array-like, shape (..., 4, 4) (planar (..., 3, 3))
        The contact frame in palm coordinates, oriented like the object's contact frame: :math:`g_{po} g_{oc}`.
    contact : Contact
        Supplies the model (the contact's own ``g_oc`` is not used).
    check : bool
        Validate the arguments; pass False in hot loops.

    Returns
    -------
    ndarray, shape (..., m, n)
    """
    if check:
        if not isinstance(chain, Chain):
            raise InputError(f"chain: expected a handdyn.Chain, got {type(chain).__name__}")
        contact = _as_contact(contact)
        g = as_array(g_pc, "g_pc", (3, 3) if contact.planar else (4, 4))
        (check_se2 if contact.planar else check_se3)(g, "g_pc")
    else:
        g = np.asarray(g_pc, dtype=np.float64)
    if contact.planar:
        g = lift_se2(g)
    Js = spatial_jacobian(chain, theta)
    rows = list(_contact_rows(contact))
    return (adjoint_inv(g)[..., rows, :]) @ Js


def hand_jacobian_from_chains(
    chains: Sequence[Chain],
    thetas: Sequence[ArrayLike],
    g_pcs: ArrayLike | Sequence[ArrayLike],
    contacts: Sequence[Contact],
    *,
    check: bool = True,
) -> FloatArray:
    r"""The hand Jacobian :math:`J_h = \mathrm{diag}(B_{c_i}^T\mathrm{Ad}^{-1}_{g_{pc_i}} J^s_{pf_i}(\theta_i))`
    (MLS §5.5), one finger per contact.

    Parameters
    ----------
    chains : sequence of k Chain
        Finger *i* touches the object at contact *i* with its last link.
    thetas : sequence of k array-like, shapes (..., n_i)
        Joint angles of every finger (a common batch shape).
    g_pcs : array-like (..., k, 4, 4), or a sequence of k poses
        Contact frames in palm coordinates (:func:`contact_frames`); planar (3, 3).
    contacts : sequence of k Contact
    check : bool

    Returns
    -------
    ndarray, shape (..., Σm_i, Σn_i)
        Block diagonal; the grasp constraint is :math:`J_h\dot\theta = G^T V^b_{po}`.
    """
    cs = as_contacts(contacts) if check else tuple(contacts)
    k = len(cs)
    if check:
        if not isinstance(chains, Sequence) or not isinstance(thetas, Sequence):
            raise InputError("chains, thetas: expected a sequence of chains and one of joint angles")
        if len(chains) != k or len(thetas) != k:
            raise ShapeError(
                f"chains, thetas: expected one finger per contact ({k}), got {len(chains)} and {len(thetas)} "
                "(one per entry of contacts)"
            )
    if isinstance(g_pcs, np.ndarray) and g_pcs.ndim >= 3:
        if g_pcs.shape[-3] != k:
            raise ShapeError(f"g_pcs: expected {k} contact frames (..., {k}, 4, 4), got shape {g_pcs.shape}")
        frames = [g_pcs[..., i, :, :] for i in range(k)]
    else:
        frames = list(g_pcs)  # type: ignore[arg-type]
        if len(frames) != k:
            raise ShapeError(f"g_pcs: expected {k} contact frames, got {len(frames)}")
    with renamed(g_pc="g_pcs", chain="chains", theta="thetas", contact="contacts"):
        blocks = [contact_jacobian(ch, th, gp, c, check=check) for ch, th, gp, c in zip(chains, thetas, frames, cs)]
    batch = np.broadcast_shapes(*(b.shape[:-2] for b in blocks))
    M = sum(b.shape[-2] for b in blocks)
    N = sum(b.shape[-1] for b in blocks)
    J = np.zeros(batch + (M, N))
    r = c0 = 0
    for b in blocks:
        J[..., r : r + b.shape[-2], c0 : c0 + b.shape[-1]] = b
        r += b.shape[-2]
        c0 += b.shape[-1]
    return J


# ============================================================================================ properties
def _svd_spaces(A: FloatArray, rtol: float) -> tuple[int, FloatArray, FloatArray, FloatArray, FloatArray]:
    """rank, orthonormal bases of range(A), N(A^T), range(A^T), N(A)."""
    U, s, Vt = np.linalg.svd(A, full_matrices=True)
    tol = rtol * (s[0] if s.size else 0.0)
    r = int(np.sum(s > tol)) if s.size and s[0] > 0 else 0
    return r, U[:, :r], U[:, r:], Vt[:r].T, Vt[r:].T


def _intersection(A: FloatArray, B: FloatArray, rtol: float = 1e-9) -> FloatArray:
    """Orthonormal basis of range(A) ∩ range(B) for orthonormal A, B (principal angles equal to zero)."""
    if A.shape[1] == 0 or B.shape[1] == 0:
        return np.zeros((A.shape[0], 0))
    U, s, _ = np.linalg.svd(A.T @ B)
    n = int(np.sum(s > 1 - rtol))
    return A @ U[:, :n]


@dataclass(frozen=True)
class GraspProperties:
    r"""The kinematic properties of a grasp (MLS §5.5), from :func:`grasp_properties`.

    Attributes
    ----------
    rank_G, rank_J_h : int
    internal_forces : ndarray (m, ·)
        Orthonormal basis of :math:`\mathcal N(G)`: contact forces that exert no net wrench.
    uncontrolled_motions : ndarray (p, ·)
        Basis of :math:`\mathcal N(G^T)`: object twists the contacts do not constrain (G not surjective).
    internal_motions : ndarray (n, ·)
        Basis of :math:`\mathcal N(J_h)`: joint motions that leave the contacts (and the object) at rest.
    structural_forces : ndarray (m, ·)
        Basis of :math:`\mathcal N(J_h^T)`: contact forces the finger structure holds without joint torques.
    controllable_internal_forces : ndarray (m, ·)
        Basis of :math:`\mathcal N(G)\cap\mathcal R(J_h)`: internal forces the joint torques can set.
    manipulable : bool
        :math:`\mathcal R(G^T)\subseteq\mathcal R(J_h)`: the fingers can produce every object motion.
    redundant : bool
        :math:`\mathcal N(J_h)\ne 0`.
    unreachable_motions : ndarray (p, ·)
        Basis of the object twists (in the row space of G) that no finger motion produces; empty iff manipulable.
    """

    rank_G: int
    rank_J_h: int
    internal_forces: FloatArray
    uncontrolled_motions: FloatArray
    internal_motions: FloatArray
    structural_forces: FloatArray
    controllable_internal_forces: FloatArray
    manipulable: bool
    redundant: bool
    unreachable_motions: FloatArray

    def describe(self) -> str:
        """The properties in words."""
        p = self.uncontrolled_motions.shape[0]
        m = self.internal_forces.shape[0]
        n = self.internal_motions.shape[0]
        lines = [
            f"grasp map G: {p}x{m}, rank {self.rank_G}"
            + (
                " (surjective: the contacts can resist wrenches in every direction)"
                if self.rank_G == p
                else f" (not surjective: {p - self.rank_G} object twist direction(s) unconstrained by the contacts)"
            ),
            f"internal forces N(G): dimension {self.internal_forces.shape[1]}",
            f"hand Jacobian J_h: {m}x{n}, rank {self.rank_J_h}",
            (
                f"redundant: yes, N(J_h) has dimension {self.internal_motions.shape[1]} (finger motions that keep "
                "the object still)"
                if self.redundant
                else "redundant: no (N(J_h) = 0)"
            ),
            (
                "manipulable: yes, range(G^T) is in range(J_h) (every object motion can be produced)"
                if self.manipulable
                else f"manipulable: no, {self.unreachable_motions.shape[1]} object motion direction(s) cannot be "
                "produced by the fingers"
            ),
            f"structural contact forces N(J_h^T): dimension {self.structural_forces.shape[1]}"
            + (" (held by the finger structure without joint torques)" if self.structural_forces.shape[1] else ""),
            f"controllable internal forces N(G) ∩ range(J_h): dimension {self.controllable_internal_forces.shape[1]}",
        ]
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.describe()


def grasp_properties(G: ArrayLike, J_h: ArrayLike, *, rtol: float = RANK_RTOL) -> GraspProperties:
    r"""Manipulability, redundancy and the null spaces of a grasp (MLS §5.5).

    Parameters
    ----------
    G : array-like, shape (p, m)
        Grasp map (p = 6, or 3 in the plane).
    J_h : array-like, shape (m, n)
        Hand Jacobian.
    rtol : float
        Singular values below ``rtol`` · σ_max are zero.

    Returns
    -------
    GraspProperties
        With :meth:`GraspProperties.describe` for a report in words.
    """
    G = as_array(G, "G", (None, None), batch=False)
    J = as_array(J_h, "J_h", (None, None), batch=False)
    if J.shape[0] != G.shape[1]:
        raise ShapeError(f"G, J_h: J_h must have one row per contact force component of G (G is {G.shape}, "
                         f"so J_h is ({G.shape[1]}, n)), got J_h of shape {J.shape}")
    check_finite(G, "G")
    check_finite(J, "J_h")
    rG, _, nGt, _, nG = _svd_spaces(G, rtol)
    rJ, rangeJ, nJt, _, nJ = _svd_spaces(J, rtol)
    # range(G^T) ⊆ range(J_h)  <=>  N(J_h^T)^T G^T = 0; its row space holds the object twists no finger motion
    # produces (those V with G^T V outside range(J_h), modulo the reachable ones)
    Mr = nJt.T @ G.T
    if Mr.size:
        _, sm, Vt = np.linalg.svd(Mr)
        sg = float(np.linalg.norm(G, 2))
        q = int(np.sum(sm > 1e-7 * max(sg, 1e-300)))
        unreachable = Vt[:q].T
    else:
        unreachable = np.zeros((G.shape[0], 0))
    return GraspProperties(
        rank_G=rG,
        rank_J_h=rJ,
        internal_forces=nG,
        uncontrolled_motions=nGt,
        internal_motions=nJ,
        structural_forces=nJt,
        controllable_internal_forces=_intersection(nG, rangeJ),
        manipulable=unreachable.shape[1] == 0,
        redundant=nJ.shape[1] > 0,
        unreachable_motions=unreachable,
    )

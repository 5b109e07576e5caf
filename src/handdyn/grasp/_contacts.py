r"""Contacts on the object: frame, model and friction, the wrench basis (MLS §5.2).

A contact is a frame :math:`c` fixed on the object, given by its pose ``g_oc`` in the object frame *o*, a contact
model and its friction coefficients (the models and their friction cones: :class:`handdyn.grasp.FrictionCone`).
Conventions (MLS): the **z axis of** ``g_oc`` **is the contact normal pointing into the object**; the contact force
:math:`f_c` has its components in the contact frame: :math:`f_1, f_2` tangential, :math:`f_3` normal,
:math:`f_4` the torsion about the normal (soft finger), and for a rigid contact :math:`f_4, f_5, f_6` the torque
about the contact frame's axes.

The wrench basis :math:`B_c` (6×m) maps :math:`f_c` to the wrench (force first) applied at the origin of *c*, in
*c* coordinates: :math:`B_c = [e_3]` (frictionless), :math:`[e_1\ e_2\ e_3]` (point),
:math:`[e_1\ e_2\ e_3\ e_6]` (soft), :math:`I_6` (rigid).


A **rigid** contact is a weld (MLS §6.2: a robot that holds an object, or a tool, rigidly, two arms lifting a
box): it transmits the full wrench, :math:`f_c = (f, \tau)` in contact coordinates (force first, f_3 the force
along the z axis), and has no friction cone: every wrench is admissible. Its cone is the whole space, with cone
margin :math:`+\infty` (its dual cone is :math:`\{0\}`); it takes no friction coefficients. Its grasp-map block
is :math:`\mathrm{Ad}^T_{g_{oc}^{-1}}`, and the hand Jacobian rows are the whole finger twist at the contact, so
the relative orientation of the finger and the object matters (unlike point and soft contacts). The force-closure
tools treat it accordingly: a grasp with a rigid contact is force-closure (:math:`G` is surjective and nothing
bounds the internal forces), and its margin program only constrains the friction contacts.

**Planar contacts** (MLS's planar examples) are given by a 3×3 pose ``g_oc`` in SE(2): the **y axis of the planar
contact frame is the inward normal** and *x* the tangent; wrenches are :math:`(f_x, f_y, \tau_z)`, a planar point
contact with friction transmits :math:`(f_1, f_2)` (tangential, normal) with :math:`|f_1| \le \mu f_2`, a planar
frictionless contact :math:`(f_2)`, a planar rigid contact :math:`(f_x, f_y, \tau_z)` (:math:`B_c = I_3`).
Planar friction cones are polyhedral, so every polyhedral approximation of them
is exact.

The cone margins of a grasp's contact forces: :func:`cone_margins` (see :meth:`FrictionCone.margin`).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array, check_finite, check_se2, check_se3
from ..errors import InputError, ShapeError
from ..lie import hat_so3
from ._cones import (
    _PLANAR_COLUMNS,
    _SPATIAL_COLUMNS,
    FrictionCone,
    _check_coefficients,
    _check_model,
    _readonly,
)

__all__ = [
    "Contact",
    "as_contacts",
    "cone_margins",
    "friction_cone",
    "in_friction_cones",
    "wrench_basis",
]


# ============================================================================================ contacts
@dataclass(frozen=True, eq=False, init=False)
class Contact:
    r"""A contact on the object: frame, model and friction (MLS §5.2).

    Parameters
    ----------
    g_oc : array-like, shape (4, 4) or (3, 3)
        Pose of the contact frame *c* in the object frame *o*. Its z axis is the contact normal pointing into the
        object. A 3×3 SE(2) pose makes a planar contact (y axis = inward normal).
    model : {"point", "frictionless", "soft", "rigid"}
        Contact model; default "point" (point contact with friction). "rigid" welds the finger (or arm, or tool
        holder) to the object: it transmits every wrench, :math:`B_c = I_6` (planar :math:`I_3`), no friction.
    mu : float
        Coulomb friction coefficient μ > 0 ("point" and "soft").
    gamma : float
        Torsional friction coefficient γ > 0 in metres ("soft" only): :math:`|f_4| \le \gamma f_3`.
    name : str, optional

    Attributes
    ----------
    m : int
        Number of force components (1, 3, 4 or 6; planar 1, 2 or 3).
    B : ndarray, shape (6, m) or (3, m)
        Wrench basis :math:`B_c`.
    G : ndarray, shape (6, m) or (3, m)
        This contact's block of the grasp map, :math:`\mathrm{Ad}^T_{g_{oc}^{-1}} B_c`.
    cone : FrictionCone

    Examples
    --------
    >>> import handdyn as hd
    >>> g_oc = hd.make_se3(np.diag([1.0, -1.0, -1.0]), [0.0, 0.0, 0.1])  # on top, normal pointing down
    >>> c = hd.Contact(g_oc, model="point", mu=0.5)
    >>> c.m, hd.wrench_basis(c).shape
    (3, (6, 3))
    """

    g_oc: FloatArray
    model: str
    mu: float
    gamma: float
    name: str
    planar: bool
    cone: FrictionCone = field(repr=False)
    B: FloatArray = field(repr=False)
    G: FloatArray = field(repr=False)

    def __init__(
        self,
        g_oc: ArrayLike,
        model: str = "point",
        mu: float | None = None,
        gamma: float | None = None,
        *,
        name: str = "",
        check: bool = True,
    ) -> None:
        g = as_array(g_oc, "g_oc")  # refuses complex, text and object arrays by name
        if g.shape not in ((4, 4), (3, 3)):
            raise ShapeError(f"g_oc: expected shape (4, 4), or (3, 3) for a planar contact, got {g.shape}")
        planar = g.shape == (3, 3)
        model = _check_model(model, planar)
        mu_v, gamma_v = _check_coefficients(model, mu, gamma)
        if check:
            (check_se2 if planar else check_se3)(g, "g_oc")
        object.__setattr__(self, "g_oc", _readonly(g))
        object.__setattr__(self, "model", model)
        object.__setattr__(self, "mu", mu_v)
        object.__setattr__(self, "gamma", gamma_v)
        object.__setattr__(self, "name", str(name))
        object.__setattr__(self, "planar", planar)
        object.__setattr__(self, "cone", FrictionCone(model, mu_v, gamma_v, planar))
        cols = (_PLANAR_COLUMNS if planar else _SPATIAL_COLUMNS)[model]
        B = np.eye(3 if planar else 6)[:, cols]
        object.__setattr__(self, "B", _readonly(B))
        object.__setattr__(self, "G", _readonly(_grasp_map_frames(g[None], (model,), planar)))

    @property
    def m(self) -> int:
        """Number of force components of this contact."""
        return int(self.B.shape[1])

    @property
    def position(self) -> FloatArray:
        """The contact point in object coordinates, shape (3,) (planar (2,))."""
        return self.g_oc[:2, 2] if self.planar else self.g_oc[:3, 3]

    @property
    def normal(self) -> FloatArray:
        """The inward unit normal in object coordinates (z axis of c; planar: y axis)."""
        return self.g_oc[:2, 1] if self.planar else self.g_oc[:3, 2]

    @cached_property
    def columns(self) -> tuple[int, ...]:
        """The columns of the 6×6 (planar 3×3) identity that :math:`B_c` selects."""
        return (_PLANAR_COLUMNS if self.planar else _SPATIAL_COLUMNS)[self.model]

    def with_frame(self, g_oc: ArrayLike, *, check: bool = True) -> Contact:
        """The same model and friction at another contact frame."""
        return Contact(
            g_oc,
            self.model,
            self.mu if self.model not in ("frictionless", "rigid") else None,
            self.gamma if self.model == "soft" else None,
            name=self.name,
            check=check,
        )

    def __repr__(self) -> str:
        coeffs = {"frictionless": "", "rigid": "", "point": f", mu={self.mu:g}",
                  "soft": f", mu={self.mu:g}, gamma={self.gamma:g}"}
        label = f" {self.name!r}" if self.name else ""
        p = np.array2string(self.position, precision=4, suppress_small=True)
        n = np.array2string(self.normal, precision=4, suppress_small=True)
        kind = "planar " if self.planar else ""
        return f"<Contact{label}: {kind}{self.model}{coeffs[self.model]} at {p}, normal {n}>"


def _grasp_map_frames(g: FloatArray, models: tuple[str, ...], planar: bool) -> FloatArray:
    """G of batched frames (..., k, 4, 4) (planar (..., k, 3, 3)): only the columns the models keep, computed
    directly: force columns R e_j, torque columns p × R e_j (plus R e_3 for the torsion of a soft finger and
    R e_1, R e_2, R e_3 for the torques of a rigid contact)."""
    table = _PLANAR_COLUMNS if planar else _SPATIAL_COLUMNS
    sizes = [len(table[mo]) for mo in models]
    out = np.zeros(g.shape[:-3] + ((3 if planar else 6), sum(sizes)))
    o = 0
    for i, mo in enumerate(models):
        cols = table[mo]
        if planar:
            R = g[..., i, :2, :2]
            p = g[..., i, :2, 2]
            for j, col in enumerate(cols):
                if col == 2:  # the torque of a planar rigid contact
                    out[..., 2, o + j] = 1.0
                    continue
                r = R[..., :, col]
                out[..., :2, o + j] = r
                out[..., 2, o + j] = p[..., 0] * r[..., 1] - p[..., 1] * r[..., 0]
        else:
            R = g[..., i, :3, :3]
            p = g[..., i, :3, 3]
            force = [c for c in cols if c < 3]
            if force:
                F = R[..., :, force]  # (..., 3, f)
                out[..., :3, o : o + len(force)] = F
                px, py, pz = p[..., 0, None], p[..., 1, None], p[..., 2, None]  # p × (R e_j), column by column
                out[..., 3, o : o + len(force)] = py * F[..., 2, :] - pz * F[..., 1, :]
                out[..., 4, o : o + len(force)] = pz * F[..., 0, :] - px * F[..., 2, :]
                out[..., 5, o : o + len(force)] = px * F[..., 1, :] - py * F[..., 0, :]
            for j, col in enumerate(c for c in cols if c >= 3):  # torques: soft (torsion, col 5), rigid (3, 4, 5)
                out[..., 3:, o + len(force) + j] = R[..., :, col - 3]
        o += sizes[i]
    return out


def _wrench_transform(g: FloatArray) -> FloatArray:
    r""":math:`\mathrm{Ad}^T_{g^{-1}} = \begin{bmatrix} R & 0\\ \hat p R & R\end{bmatrix}`, batched (..., 6, 6):
    maps a wrench in frame *c* (at its origin) to the same wrench in frame *o*, for ``g = g_oc``."""
    R = g[..., :3, :3]
    out = np.zeros(g.shape[:-2] + (6, 6))
    out[..., :3, :3] = R
    out[..., 3:, 3:] = R
    out[..., 3:, :3] = hat_so3(g[..., :3, 3]) @ R
    return out


def _planar_wrench_transform(g: FloatArray) -> FloatArray:
    r"""The planar :math:`\mathrm{Ad}^T_{g^{-1}}` for wrenches (f_x, f_y, τ_z), batched (..., 3, 3):
    :math:`(R f,\ \tau + p \times R f)`."""
    R = g[..., :2, :2]
    p = g[..., :2, 2]
    out = np.zeros(g.shape[:-2] + (3, 3))
    out[..., :2, :2] = R
    out[..., 2, :2] = -p[..., 1, None] * R[..., 0, :] + p[..., 0, None] * R[..., 1, :]
    out[..., 2, 2] = 1.0
    return out


def _as_contact(c: object, name: str = "contact") -> Contact:
    if not isinstance(c, Contact):
        raise InputError(f"{name}: expected a handdyn.Contact, got {type(c).__name__}")
    return c


def as_contacts(contacts: object, name: str = "contacts") -> tuple[Contact, ...]:
    """Validate a non-empty sequence of contacts, all spatial or all planar."""
    if isinstance(contacts, Contact):
        return (contacts,)
    if isinstance(contacts, np.ndarray) or not isinstance(contacts, Sequence):
        raise InputError(f"{name}: expected a sequence of handdyn.Contact, got {type(contacts).__name__}")
    if len(contacts) == 0:
        raise InputError(f"{name}: expected at least one contact, got an empty list")
    out = tuple(_as_contact(c, f"{name}[{i}]") for i, c in enumerate(contacts))
    if len({c.planar for c in out}) > 1:
        raise InputError(f"{name}: cannot mix planar (3x3) and spatial (4x4) contacts")
    return out


def wrench_basis(contact: Contact | str, *, planar: bool = False) -> FloatArray:
    r"""The wrench basis :math:`B_c` of a contact (the contact-model table of MLS §5.2), shape (6, m) (planar (3, m)).

    :math:`F_c = B_c f_c` is the wrench (force first) that the contact force :math:`f_c` applies at the origin of
    the contact frame, in contact coordinates.

    Parameters
    ----------
    contact : Contact or str
        A contact, or a model name ("frictionless", "point", "soft", "rigid").
    planar : bool
        With a model name: the planar basis.

    Examples
    --------
    >>> wrench_basis("soft").astype(int)
    array([[1, 0, 0, 0],
           [0, 1, 0, 0],
           [0, 0, 1, 0],
           [0, 0, 0, 0],
           [0, 0, 0, 0],
           [0, 0, 0, 1]])
    """
    if isinstance(contact, Contact):
        return contact.B.copy()
    model = _check_model(contact, planar)
    cols = (_PLANAR_COLUMNS if planar else _SPATIAL_COLUMNS)[model]
    return np.eye(3 if planar else 6)[:, cols]


def friction_cone(contact: Contact) -> FrictionCone:
    """The friction cone :math:`FC_c` of a contact."""
    return _as_contact(contact).cone


def _split(contacts: tuple[Contact, ...], f: ArrayLike, name: str = "f") -> tuple[FloatArray, list[int]]:
    m = sum(c.m for c in contacts)
    a = as_array(f, name, (m,))
    check_finite(a, name)
    offsets = list(itertools.accumulate([0] + [c.m for c in contacts]))
    return a, offsets


def cone_margins(contacts: Sequence[Contact], f: ArrayLike, *, check: bool = True) -> FloatArray:
    r"""The cone margin of every contact force of a grasp, shape (..., k).

    ``f`` stacks the contact forces (..., Σm) in the order of ``contacts``; entry *i* is the largest :math:`t` with
    :math:`f_{c_i} - t\,e_{c_i} \in FC_{c_i}` (see :meth:`FrictionCone.margin`).
    """
    cs = as_contacts(contacts) if check else tuple(contacts)
    if check:
        a, off = _split(cs, f)
    else:
        a, off = np.asarray(f, dtype=np.float64), list(itertools.accumulate([0] + [c.m for c in cs]))
    return np.stack([c.cone._margin(a[..., off[i] : off[i + 1]]) for i, c in enumerate(cs)], axis=-1)


def in_friction_cones(contacts: Sequence[Contact], f: ArrayLike, tol: float = 0.0) -> np.ndarray | bool:
    """Whether every contact force of ``f`` (..., Σm) is in its friction cone (margin ≥ −tol)."""
    out = np.all(cone_margins(contacts, f) >= -tol, axis=-1)
    return bool(out) if out.ndim == 0 else out

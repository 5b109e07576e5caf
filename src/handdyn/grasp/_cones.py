r"""Contact models and their friction cones (MLS §5.2).

A contact force :math:`f_c` has its components in the contact frame *c* (z axis: the inward normal; see
:mod:`handdyn.grasp` and :class:`handdyn.Contact`):

==================  ===  ==========================  ==========================================================
model               m    :math:`f_c`                 friction cone :math:`FC_c`
==================  ===  ==========================  ==========================================================
``"frictionless"``  1    :math:`(f_3)`               :math:`f_3 \ge 0`
``"point"``         3    :math:`(f_1, f_2, f_3)`     :math:`\|(f_1, f_2)\| \le \mu f_3`
``"soft"``          4    :math:`(f_1, \ldots, f_4)`  :math:`\|(f_1, f_2)\| \le \mu f_3,\ |f_4| \le \gamma f_3`
``"rigid"``         6    :math:`(f_1, \ldots, f_6)`  :math:`\mathbb R^6` (every wrench)
==================  ===  ==========================  ==========================================================

with :math:`f_1, f_2` tangential, :math:`f_3` normal and :math:`f_4` the torsion about the normal (a rigid
contact: :math:`f_4, f_5, f_6` the torque about the contact frame's axes). The soft-finger
cone is the one of MLS §5.2: a circular cone in the forces times an interval in the torsion, both scaled by the
normal force (some texts use an elliptic cone :math:`f_t^2/\mu^2 + f_4^2/\gamma^2 \le f_3^2` instead; handdyn
follows MLS). γ has units of length (N·m of torsion per N of normal force). A rigid contact's cone is the whole
space, with cone margin :math:`+\infty` (its dual cone is :math:`\{0\}`).

Planar friction cones (a planar point contact transmits :math:`(f_1, f_2)`, tangential and normal, with
:math:`|f_1| \le \mu f_2`) are polyhedral, so every polyhedral approximation of them is exact.

**Cone margin.** With :math:`e_c` the unit normal-force direction (:math:`f_3 = 1`, the rest 0), the margin of a
force is the largest :math:`t` with :math:`f_c - t\,e_c \in FC_c`:
:math:`t = f_3 - \max(\|f_t\|/\mu, |f_4|/\gamma)` — the normal force the contact could lose before slipping
(negative outside the cone). The force-closure quality of :func:`handdyn.force_closure` is the smallest margin.
:meth:`FrictionCone.distance` is the signed *Euclidean* distance to the cone boundary instead.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array, check_finite
from ..errors import InputError

__all__ = ["CONTACT_MODELS", "FrictionCone"]

#: The contact models of MLS §5.2 (the wrench bases B_c of :func:`wrench_basis`), ``model=`` values.
CONTACT_MODELS: tuple[str, ...] = ("frictionless", "point", "soft", "rigid")

# Columns of the 6x6 identity (spatial) or 3x3 identity (planar) that B_c selects, per model.
_SPATIAL_COLUMNS: dict[str, tuple[int, ...]] = {
    "frictionless": (2,),
    "point": (0, 1, 2),
    "soft": (0, 1, 2, 5),
    "rigid": (0, 1, 2, 3, 4, 5),
}
_PLANAR_COLUMNS: dict[str, tuple[int, ...]] = {"frictionless": (1,), "point": (0, 1), "rigid": (0, 1, 2)}
# Index of the normal component inside f_c.
_NORMAL_INDEX: dict[tuple[str, bool], int] = {
    ("frictionless", False): 0,
    ("point", False): 2,
    ("soft", False): 2,
    ("rigid", False): 2,
    ("frictionless", True): 0,
    ("point", True): 1,
    ("rigid", True): 1,
}


def _readonly(a: np.ndarray) -> FloatArray:
    a = np.array(a, dtype=np.float64)
    a.setflags(write=False)
    return a


def _check_model(model: object, planar: bool) -> str:
    if not isinstance(model, str) or model not in CONTACT_MODELS:
        raise InputError(
            f"model: expected one of 'frictionless', 'point', 'soft', got {model!r} (or 'rigid' for a welded "
            "contact that transmits every wrench)"
        )
    if planar and model == "soft":
        raise InputError(
            "model: a planar contact cannot be 'soft' (the torsion about an in-plane normal is not a planar "
            "wrench); use 'point' or 'frictionless'"
        )
    return model


def _check_coefficients(model: str, mu: float | None, gamma: float | None) -> tuple[float, float]:
    """Validated (mu, gamma); 0.0 stands for 'not used by this model'."""

    def positive(x: object, name: str, what: str) -> float:
        if isinstance(x, (str, bytes, complex, np.complexfloating)):
            raise InputError(f"{name}: expected a number > 0 {what}, got {x!r}")
        try:
            v = float(x)  # type: ignore[arg-type]
        except (TypeError, ValueError):
            raise InputError(f"{name}: expected a number > 0 {what}, got {x!r}") from None
        if not np.isfinite(v) or v <= 0:
            raise InputError(f"{name}: expected {what} > 0, got {x!r}")
        return v

    if model in ("frictionless", "rigid"):
        for name, x in (("mu", mu), ("gamma", gamma)):
            if x is not None and float(x) != 0.0:
                raise InputError(f"{name}: a {model} contact has no friction coefficient, got {name}={x!r}")
        return 0.0, 0.0
    if mu is None:
        raise InputError(f"mu: a {model!r} contact needs a friction coefficient mu > 0")
    m = positive(mu, "mu", f"a friction coefficient mu for a {model!r} contact")
    if model == "point":
        if gamma is not None and float(gamma) != 0.0:
            raise InputError(
                f"gamma: only a 'soft' contact has a torsional coefficient, got gamma={gamma!r} for 'point'"
            )
        return m, 0.0
    if gamma is None:
        raise InputError("gamma: a 'soft' contact needs a torsional friction coefficient gamma > 0 (in metres)")
    return m, positive(gamma, "gamma", "a torsional friction coefficient gamma (metres) for a 'soft' contact")


# ============================================================================================ friction cones
def _reduced_rows(model: str, planar: bool, mu: float, gamma: float, dual: bool) -> tuple[FloatArray, int]:
    r"""The reduced polyhedral description ``A u >= 0`` of a cone and the number of 'axis' rows.

    Reduced coordinates: spatial point (ρ, z), soft (ρ, z, w), with ρ = ‖(f_1, f_2)‖, z = f_3, w = f_4; planar
    point (w, z) = (f_1, f_2); frictionless (z). Every cone of this module is rotationally symmetric in (f_1, f_2), so
    in these coordinates it is polyhedral, exactly. The first ``n_axis`` rows (ρ ≥ 0) are not boundaries of the
    original cone (ρ = 0 is its axis).
    """
    if model == "rigid":  # the whole space (dual: {0}); no polyhedral rows, handled by the callers
        return np.zeros((0, 3 if planar else 6)), 0
    if model == "frictionless":
        return np.array([[1.0]]), 0
    if planar:  # (w, z): |w| <= mu z ; dual |w| mu <= z
        if dual:
            return np.array([[-mu, 1.0], [mu, 1.0]]), 0
        return np.array([[-1.0, mu], [1.0, mu]]), 0
    if model == "point":  # (rho, z)
        if dual:
            return np.array([[1.0, 0.0], [-mu, 1.0]]), 1
        return np.array([[1.0, 0.0], [-1.0, mu]]), 1
    # soft: (rho, z, w)
    if dual:  # mu rho + gamma |w| <= z
        return np.array([[1.0, 0.0, 0.0], [-mu, 1.0, -gamma], [-mu, 1.0, gamma]]), 1
    return np.array([[1.0, 0.0, 0.0], [-1.0, mu, 0.0], [0.0, gamma, -1.0], [0.0, gamma, 1.0]]), 1


def _face_projectors(A: FloatArray) -> FloatArray:
    """Orthogonal projectors onto {u : A_S u = 0} for every subset S of rows with independent rows (and S = ∅)."""
    d = A.shape[1]
    out = [np.eye(d)]
    for size in range(1, d + 1):
        for S in itertools.combinations(range(A.shape[0]), size):
            As = A[list(S)]
            if np.linalg.matrix_rank(As) < size:
                continue
            out.append(np.eye(d) - As.T @ np.linalg.solve(As @ As.T, As))
    return np.array(out)


@dataclass(frozen=True, eq=False)
class FrictionCone:
    r"""The friction cone :math:`FC_c` of a contact model, or its dual cone (MLS §5.2).

    Parameters
    ----------
    model : {"frictionless", "point", "soft", "rigid"}
        A rigid contact's "cone" is the whole wrench space (every wrench is admissible: margin +inf, distance
        +inf) and its dual cone is :math:`\{0\}`.
    mu : float
        Coulomb friction coefficient (0 for frictionless and rigid).
    gamma : float
        Torsional friction coefficient in metres (soft fingers only, else 0).
    planar : bool
        A planar cone, forces (f_1 tangential, f_2 normal).
    dual : bool
        The dual cone :math:`FC^* = \{y : y^T f \ge 0\ \forall f \in FC\}`: for a point contact
        :math:`\mu\|(y_1, y_2)\| \le y_3`, for a soft finger :math:`\mu\|(y_1, y_2)\| + \gamma |y_4| \le y_3`
        (the dual of an intersection is the sum of the duals), planar :math:`\mu |y_1| \le y_2`, frictionless
        :math:`y \ge 0`.

    Examples
    --------
    >>> cone = FrictionCone("point", mu=0.5)
    >>> cone.contains([0.1, 0.2, 1.0]), cone.margin([0.3, 0.4, 2.0])
    (True, 1.0)
    >>> cone.dual().contains([1.0, 0.0, 0.4])
    False
    """

    model: str
    mu: float = 0.0
    gamma: float = 0.0
    planar: bool = False
    dual_cone: bool = False
    _A: FloatArray = field(init=False, repr=False)
    _n_axis: int = field(init=False, repr=False)

    def __post_init__(self) -> None:
        _check_model(self.model, self.planar)
        mu, gamma = _check_coefficients(
            self.model,
            self.mu if self.model not in ("frictionless", "rigid") else None,
            self.gamma if self.model == "soft" else None,
        )
        object.__setattr__(self, "mu", mu)
        object.__setattr__(self, "gamma", gamma)
        A, n_axis = _reduced_rows(self.model, self.planar, mu, gamma, self.dual_cone)
        object.__setattr__(self, "_A", _readonly(A))
        object.__setattr__(self, "_n_axis", n_axis)

    # ---------------------------------------------------------------------------------------- structure
    @property
    def m(self) -> int:
        """Number of force components."""
        return len((_PLANAR_COLUMNS if self.planar else _SPATIAL_COLUMNS)[self.model])

    @property
    def normal_index(self) -> int:
        """Index of the normal component in :math:`f_c`."""
        return _NORMAL_INDEX[(self.model, self.planar)]

    @property
    def normal_direction(self) -> FloatArray:
        """:math:`e_c`, the unit normal force, shape (m,): an interior direction of the cone and of its dual."""
        e = np.zeros(self.m)
        e[self.normal_index] = 1.0
        return e

    def dual(self) -> FrictionCone:
        """The dual cone (the dual of the dual is the cone)."""
        return FrictionCone(self.model, self.mu, self.gamma, self.planar, not self.dual_cone)

    def __repr__(self) -> str:
        kind = "dual of " if self.dual_cone else ""
        coeffs = {"frictionless": "", "rigid": "", "point": f", mu={self.mu:g}",
                  "soft": f", mu={self.mu:g}, gamma={self.gamma:g}"}
        return f"<FrictionCone {kind}{'planar ' if self.planar else ''}{self.model}{coeffs[self.model]}>"

    # ---------------------------------------------------------------------------------------- geometry
    def _reduce(self, f: FloatArray) -> FloatArray:
        if self.model == "frictionless":
            return f
        if self.planar:
            return f  # (w, z)
        rho = np.hypot(f[..., 0], f[..., 1])
        if self.model == "point":
            return np.stack([rho, f[..., 2]], axis=-1)
        return np.stack([rho, f[..., 2], f[..., 3]], axis=-1)

    def _forces(self, f: ArrayLike, name: str) -> FloatArray:
        a = as_array(f, name, (self.m,))
        check_finite(a, name)
        return a

    def margin(self, f: ArrayLike) -> FloatArray | float:
        r"""The largest :math:`t` with :math:`f - t\,e_c` in the cone, shape (...,).

        Primal: :math:`f_3 - \max(\|f_t\|/\mu, |f_4|/\gamma)`; dual: :math:`y_3 - \mu\|y_t\| - \gamma|y_4|`.
        Positive strictly inside, zero on the boundary, negative outside. In force units.
        """
        a = self._forces(f, "f")
        out = self._margin(a)
        return float(out) if out.ndim == 0 else out

    def _margin(self, a: FloatArray) -> FloatArray:
        z = a[..., self.normal_index]
        if self.model == "rigid":
            if not self.dual_cone:
                return np.full(z.shape, np.inf)
            # the dual cone is {0}: y - t e = 0 only for t = y_normal and every other component zero
            others = np.delete(a, self.normal_index, axis=-1)
            return np.where(np.all(others == 0.0, axis=-1), z, -np.inf)
        if self.model == "frictionless":
            return z
        mu, gamma = self.mu, self.gamma
        t = np.abs(a[..., 0]) if self.planar else np.hypot(a[..., 0], a[..., 1])
        if self.dual_cone:
            out = z - mu * t
            if self.model == "soft":
                out = out - gamma * np.abs(a[..., 3])
            return out
        out = t / mu
        if self.model == "soft":
            out = np.maximum(out, np.abs(a[..., 3]) / gamma)
        return z - out

    def contains(self, f: ArrayLike, tol: float = 0.0) -> np.ndarray | bool:
        """Whether ``f`` (shape (..., m)) is in the cone: margin ≥ −tol. Returns bool or a bool array."""
        a = self._forces(f, "f")
        if self.model == "rigid" and self.dual_cone:  # {0} does not contain e_c: test the norm, not the margin
            out = np.linalg.norm(a, axis=-1) <= tol
        else:
            out = self._margin(a) >= -tol
        return bool(out) if out.ndim == 0 else out

    def distance(self, f: ArrayLike) -> FloatArray | float:
        r"""The signed Euclidean distance from ``f`` to the cone boundary, shape (...,).

        Positive inside (the radius of the largest ball around *f* in the cone), negative outside (minus the
        distance to the cone, i.e. to the Euclidean projection onto it). Computed exactly: in the reduced
        coordinates (ρ = ‖(f_1, f_2)‖, f_3, f_4) the cone is polyhedral, and the projection is the nearest
        feasible projection onto the linear span of one of its faces.
        """
        a = self._forces(f, "f")
        if self.model == "rigid":  # the whole space (no boundary), or {0} for the dual
            out = np.full(a.shape[:-1], np.inf) if not self.dual_cone else -np.linalg.norm(a, axis=-1)
            return float(out) if out.ndim == 0 else out
        u = self._reduce(a)
        A = self._A
        norms = np.linalg.norm(A, axis=1)
        vals = u @ A.T  # (..., rows)
        inside = np.all(vals >= 0, axis=-1)
        real = vals[..., self._n_axis :] / norms[self._n_axis :]
        d_in = np.min(real, axis=-1)
        proj = self._projectors()
        cand = np.einsum("sij,...j->...si", proj, u)  # (..., S, d)
        feas = np.all(np.einsum("ri,...si->...sr", A, cand) >= -1e-12 * (1.0 + np.abs(u).max(-1))[..., None, None], -1)
        dist = np.linalg.norm(cand - u[..., None, :], axis=-1)
        d_out = np.min(np.where(feas, dist, np.inf), axis=-1)
        out = np.where(inside, d_in, -d_out)
        return float(out) if out.ndim == 0 else out

    def _projectors(self) -> FloatArray:
        return _projectors_cached(self.model, self.planar, self.mu, self.gamma, self.dual_cone)

    # ---------------------------------------------------------------------------------------- polyhedral
    def edges(self, k: int = 8, *, inscribed: bool = True) -> FloatArray:
        r"""Generators of a polyhedral approximation of the (primal) cone, shape (E, m), normal component 1.

        Point contact: :math:`(\rho\cos\phi_j, \rho\sin\phi_j, 1)`, :math:`\phi_j = 2\pi j/k`, with
        :math:`\rho = \mu` (``inscribed``: the pyramid lies inside the cone) or :math:`\rho = \mu/\cos(\pi/k)`
        (circumscribed: the cone lies inside the pyramid). Soft finger: the same edges with :math:`f_4 = \pm\gamma`
        (2k edges; the torsion interval is exact). Planar point :math:`(\pm\mu, 1)` and frictionless contacts are
        exact (``k`` is ignored).
        """
        if self.dual_cone:
            raise InputError("edges: only implemented for a friction cone, not for its dual")
        if self.model == "rigid":
            raise InputError(
                "edges: a rigid contact's cone is the whole wrench space, it has no polyhedral approximation "
                "with finitely many edges"
            )
        if self.model == "frictionless":
            return np.ones((1, 1))
        if self.planar:
            return np.array([[-self.mu, 1.0], [self.mu, 1.0]])
        if not isinstance(k, (int, np.integer)) or k < 3:
            raise InputError(f"k: expected an integer number of pyramid edges >= 3, got {k!r}")
        rho = self.mu if inscribed else self.mu / np.cos(np.pi / k)
        phi = 2 * np.pi * np.arange(k) / k
        E = np.stack([rho * np.cos(phi), rho * np.sin(phi), np.ones(k)], axis=-1)
        if self.model == "point":
            return E
        return np.concatenate(
            [np.concatenate([E, np.full((k, 1), s * self.gamma)], axis=1) for s in (1.0, -1.0)], axis=0
        )


_PROJ_CACHE: dict[tuple[Any, ...], FloatArray] = {}


def _projectors_cached(model: str, planar: bool, mu: float, gamma: float, dual: bool) -> FloatArray:
    key = (model, planar, mu, gamma, dual)
    P = _PROJ_CACHE.get(key)
    if P is None:
        A, _ = _reduced_rows(model, planar, mu, gamma, dual)
        P = _readonly(_face_projectors(A))
        if len(_PROJ_CACHE) < 4096:
            _PROJ_CACHE[key] = P
    return P


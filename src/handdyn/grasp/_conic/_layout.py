r"""Friction cones as standard cones, for the conic programs of the grasp layer (private).

Every friction cone of :class:`handdyn.grasp.FrictionCone` is the preimage of a product of standard cones (3-dimensional
second-order cones :math:`Q^3 = \{(u_0, \bar u): \|\bar u\| \le u_0\}` and nonnegative orthants) under a linear map
Φ of the contact force:

============  ===========================================  ==========================================
model         rows of Φ f (primal cone FC)                 rows of Ψ y (dual cone FC*)
============  ===========================================  ==========================================
point         Q³: (μ f₃, f₁, f₂)                           Q³: (y₃, μ y₁, μ y₂)
soft          Q³: (μ f₃, f₁, f₂); ℝ²₊: γ f₃ ∓ f₄           Q³: (y₃ − γ y₄, μ y₁, μ y₂), (y₃ + γ y₄, μ y₁, μ y₂)
frictionless  ℝ₊: f₃                                       ℝ₊: y₃
planar point  ℝ²₊: μ f₂ ∓ f₁                               ℝ²₊: y₂ ∓ μ y₁
rigid         none (every wrench is admissible)            {0} (not representable here, see below)
============  ===========================================  ==========================================

A rigid contact's force block is a free variable of the conic programs: it has no rows in Φ, and its normal
component is left out of the interior direction ``e`` (which normalises the friction contacts' normal forces only).
The dual description Ψ has no rows for a rigid contact either; its dual cone {0} would need equality rows, and the
batched dual path (:func:`handdyn.grasp.force_closure_quality`) sends grasps with rigid contacts to the primal program.

Rows are ordered second-order blocks first (all contacts), then the linear rows, which is the layout of the batched
solver ``_socp_batch``; :func:`clarabel_order` gives the per-contact order Clarabel is given.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..._validation import FloatArray
from .._cones import _NORMAL_INDEX, _PLANAR_COLUMNS, _SPATIAL_COLUMNS
from .._contacts import Contact


@dataclass(frozen=True)
class ConeLayout:
    """Cone structure of a grasp: models and where each contact's components and cone rows sit."""

    models: tuple[str, ...]
    planar: bool
    sizes: tuple[int, ...]  # m_i
    offsets: tuple[int, ...]  # start of f_i in f
    normal: tuple[int, ...]  # index of the normal component of contact i in f

    @property
    def k(self) -> int:
        return len(self.models)

    @property
    def m(self) -> int:
        return sum(self.sizes)

    @property
    def p(self) -> int:
        return 3 if self.planar else 6

    @property
    def e(self) -> FloatArray:
        """Interior direction: 1 at every normal component of a contact with a friction cone (0 for rigid ones)."""
        e = np.zeros(self.m)
        e[[n for n, mo in zip(self.normal, self.models) if mo != "rigid"]] = 1.0
        return e

    @property
    def n_rigid(self) -> int:
        return sum(1 for m in self.models if m == "rigid")

    @property
    def n_soc(self) -> int:
        return sum(1 for m in self.models if m in ("point", "soft")) if not self.planar else 0

    @property
    def n_lin(self) -> int:
        return sum(self._lin_rows(m) for m in self.models)

    @property
    def n_soft(self) -> int:
        return sum(1 for m in self.models if m == "soft")

    def _lin_rows(self, model: str) -> int:
        if model == "rigid":
            return 0
        if model == "frictionless":
            return 1
        if self.planar:
            return 2
        return 2 if model == "soft" else 0

    # ------------------------------------------------------------------------------------------------ primal
    def primal_map(self, mu: FloatArray, gamma: FloatArray) -> FloatArray:
        """Φ, shape (..., R, m), for friction coefficients of shape (..., k): f ∈ FC ⟺ Φ f ∈ K."""
        batch = np.broadcast_shapes(mu.shape[:-1], gamma.shape[:-1])
        R = 3 * self.n_soc + self.n_lin
        Phi = np.zeros(batch + (R, self.m))
        q = 0  # next second-order row
        lin = 3 * self.n_soc
        for i, model in enumerate(self.models):
            o = self.offsets[i]
            mi = mu[..., i]
            gi = gamma[..., i]
            if model == "rigid":
                continue
            if model == "frictionless":
                Phi[..., lin, o] = 1.0
                lin += 1
            elif self.planar:  # (f1, f2): mu f2 - f1, mu f2 + f1
                Phi[..., lin, o], Phi[..., lin, o + 1] = -1.0, mi
                Phi[..., lin + 1, o], Phi[..., lin + 1, o + 1] = 1.0, mi
                lin += 2
            else:
                Phi[..., q, o + 2] = mi
                Phi[..., q + 1, o] = 1.0
                Phi[..., q + 2, o + 1] = 1.0
                q += 3
                if model == "soft":
                    Phi[..., lin, o + 2], Phi[..., lin, o + 3] = gi, -1.0
                    Phi[..., lin + 1, o + 2], Phi[..., lin + 1, o + 3] = gi, 1.0
                    lin += 2
        return Phi

    def clarabel_order(self) -> tuple[list[int], list[tuple[str, int]]]:
        """A permutation of the rows of Φ that groups them per contact, and the matching cone list."""
        perm: list[int] = []
        cones: list[tuple[str, int]] = []
        q = 0
        lin = 3 * self.n_soc
        for model in self.models:
            if not self.planar and model in ("point", "soft"):
                perm += [q, q + 1, q + 2]
                cones.append(("soc", 3))
                q += 3
            n = self._lin_rows(model)
            if n:
                perm += list(range(lin, lin + n))
                cones.append(("lin", n))
                lin += n
        return perm, cones

    # ------------------------------------------------------------------------------------------------ dual
    @property
    def n_soc_dual(self) -> int:
        """Second-order blocks of the dual description: one per point contact, two per soft finger."""
        return 0 if self.planar else sum({"point": 1, "soft": 2}.get(m, 0) for m in self.models)

    def dual_map(self, mu: FloatArray, gamma: FloatArray) -> FloatArray:
        """Ψ, shape (..., R*, m): y ∈ FC* ⟺ Ψ y ∈ K*, with ``n_soc_dual`` Q³ blocks first, then linear rows.

        Soft finger: μ‖(y₁, y₂)‖ + γ|y₄| ≤ y₃ ⟺ (y₃ ∓ γ y₄, μ y₁, μ y₂) ∈ Q³ (two blocks).
        """
        batch = np.broadcast_shapes(mu.shape[:-1], gamma.shape[:-1])
        nq = self.n_soc_dual
        n_lin = sum(self._lin_rows(m) if m != "soft" else 0 for m in self.models if m == "frictionless" or self.planar)
        Psi = np.zeros(batch + (3 * nq + n_lin, self.m))
        q = 0
        lin = 3 * nq
        for i, model in enumerate(self.models):
            o = self.offsets[i]
            mi = mu[..., i]
            gi = gamma[..., i]
            if model == "rigid":  # FC* = {0}: no rows here (the callers do not use Ψ for rigid contacts)
                continue
            if model == "frictionless":
                Psi[..., lin, o] = 1.0
                lin += 1
            elif self.planar:  # y2 - mu y1, y2 + mu y1
                Psi[..., lin, o], Psi[..., lin, o + 1] = -mi, 1.0
                Psi[..., lin + 1, o], Psi[..., lin + 1, o + 1] = mi, 1.0
                lin += 2
            else:
                for sign in (-1.0, 1.0) if model == "soft" else (0.0,):
                    Psi[..., q, o + 2] = 1.0
                    if model == "soft":
                        Psi[..., q, o + 3] = sign * gi
                    Psi[..., q + 1, o] = mi
                    Psi[..., q + 2, o + 1] = mi
                    q += 3
        return Psi


@functools.lru_cache(maxsize=256)
def _layout(models: tuple[str, ...], planar: bool) -> ConeLayout:
    table = _PLANAR_COLUMNS if planar else _SPATIAL_COLUMNS
    sizes = tuple(len(table[m]) for m in models)
    offsets = tuple(int(x) for x in np.concatenate([[0], np.cumsum(sizes)[:-1]]))
    normal = tuple(o + _NORMAL_INDEX[(m, planar)] for o, m in zip(offsets, models))
    return ConeLayout(tuple(models), planar, sizes, offsets, normal)


def layout_of(models: Sequence[str], planar: bool) -> ConeLayout:
    """The (cached) cone layout of a list of contact models."""
    return _layout(tuple(models), bool(planar))


def layout_of_contacts(contacts: Sequence[Contact]) -> ConeLayout:
    return layout_of([c.model for c in contacts], contacts[0].planar)


def coefficients(contacts: Sequence[Contact]) -> tuple[FloatArray, FloatArray]:
    return np.array([c.mu for c in contacts]), np.array([c.gamma for c in contacts])

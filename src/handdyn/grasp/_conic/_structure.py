"""The conic data of a grasp structure (private): what the contact-force and margin programs need that depends only
on the contact models and friction coefficients (cached), and the cone margins computed from the cone definitions.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence

import numpy as np

from ... import _compiled as _k
from ..._validation import FloatArray
from .._contacts import Contact
from . import _clarabel
from ._layout import layout_of


class ConeStructure:
    """What the margin program needs that depends only on the contact models and coefficients (cached)."""

    def __init__(self, models: tuple[str, ...], planar: bool, mu: tuple[float, ...], gamma: tuple[float, ...]):
        self.layout = layout = layout_of(models, planar)
        self.mu = np.array(mu, dtype=np.float64)
        self.gamma = np.array(gamma, dtype=np.float64)
        perm, cones = layout.clarabel_order()
        Phi_b = layout.primal_map(self.mu[None], self.gamma[None])[0]
        self.Phi_b = np.ascontiguousarray(Phi_b)  # Q³ blocks first, then the linear rows (the compiled solvers)
        self.n_soc = layout.n_soc
        self.Phi = Phi_b[perm]  # per contact, the order of the Clarabel cones
        self.e = layout.e
        self.Phi_e = self.Phi @ self.e
        self.cones = _clarabel.cone_list(cones)
        self.R = self.Phi.shape[0]
        # index arrays for the cone margins
        off = np.array(layout.offsets)
        self.normal = np.array(layout.normal)
        self.rolled = np.array([(not planar) and m in ("point", "soft") for m in models])
        self.has_t = np.array([m not in ("frictionless", "rigid") for m in models])
        self.soft = np.array([m == "soft" for m in models])
        self.rigid = np.array([m == "rigid" for m in models])
        self.t1 = off  # first tangential component (planar: the only one)
        self.t2 = np.where(self.rolled, off + 1, off)
        self.f4 = np.where(self.soft, off + 3, off)
        self.inv_mu = np.where(self.has_t, 1.0 / np.where(self.has_t, self.mu, 1.0), 0.0)
        self.inv_gamma = np.where(self.soft, 1.0 / np.where(self.soft, self.gamma, 1.0), 0.0)

    def dual_margin(self, i: int, y: FloatArray) -> float:
        """Dual-cone margin of a multiplier y of contact i: y₃ − μ‖(y₁, y₂)‖ − γ|y₄| (planar y₂ − μ|y₁|)."""
        model, mu, gamma = self.layout.models[i], float(self.mu[i]), float(self.gamma[i])
        if model == "rigid":  # FC* = {0}
            return 0.0 if not np.any(y) else -math.inf
        if model == "frictionless":
            return float(y[0])
        if self.layout.planar:
            return float(y[1] - mu * abs(y[0]))
        out = float(y[2] - mu * np.hypot(y[0], y[1]))
        return out - gamma * abs(float(y[3])) if model == "soft" else out

    def min_margin(self, f: FloatArray) -> float:
        """The smallest cone margin of f (compiled; the same definitions as :meth:`margins`)."""
        return float(_k.cone_margins_min(f, self.t1, self.t2, self.f4, self.normal, self.rolled, self.inv_mu,
                                         self.inv_gamma, self.rigid))

    def margins(self, f: FloatArray) -> FloatArray:
        """Cone margins (k,) of the stacked contact forces f (m,), from the cone definitions."""
        t1 = f[self.t1]
        tang = np.where(self.rolled, np.hypot(t1, f[self.t2]), np.abs(t1)) * self.inv_mu
        tang = np.maximum(tang, np.abs(f[self.f4]) * self.inv_gamma)
        out = f[self.normal] - tang
        return np.where(self.rigid, np.inf, out) if self.layout.n_rigid else out


@functools.lru_cache(maxsize=512)
def structure(models: tuple[str, ...], planar: bool, mu: tuple[float, ...], gamma: tuple[float, ...]) -> ConeStructure:
    return ConeStructure(models, planar, mu, gamma)


def structure_of(contacts: Sequence[Contact]) -> ConeStructure:
    """The cached :class:`ConeStructure` of a grasp's contacts."""
    return structure(
        tuple(c.model for c in contacts),
        contacts[0].planar,
        tuple(c.mu for c in contacts),
        tuple(c.gamma for c in contacts),
    )

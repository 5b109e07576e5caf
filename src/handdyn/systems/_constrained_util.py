"""Argument checks and small helpers shared by the constrained systems of :mod:`handdyn.systems.constrained`."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_scalar
from ..errors import InputError

#: The named constraints of MLS's (r, s) example (:func:`handdyn.systems.rs_example`).
_RS_PRESETS = ("nonintegrable", "integrable")


def _positive(x: float, name: str) -> float:
    v = as_scalar(x, name, finite=False)  # refuses text, complex and bool (float() would take "1.0")
    if not (np.isfinite(v) and v > 0):
        raise InputError(f"{name}: expected a positive number, got {x!r}")
    return v


def _nonneg(x: float, name: str) -> float:
    v = as_scalar(x, name, finite=False)
    if not (np.isfinite(v) and v >= 0):
        raise InputError(f"{name}: expected a non-negative number, got {x!r}")
    return v


def _q(x: ArrayLike) -> FloatArray:
    return np.asarray(x, dtype=float)


def _zeros_nn(n: int) -> Any:
    z = np.zeros((n, n))
    z.setflags(write=False)  # one array for every call: read-only, so no caller can change the next call's value
    return lambda q, dq: z


def _constant_inertia(Mm: FloatArray, potential: Any = None, forces: FloatArray | None = None) -> dict[str, Any]:
    r"""The fields of a :class:`~handdyn.constrained.ConstrainedSystem` with a constant mass matrix ``Mm`` (n, n):
    no Coriolis terms, the constant generalized force ``forces`` (default 0; gravity as ∂V/∂q), and the energy
    :math:`\tfrac12\dot q^TM\dot q + V(q)` with the potential ``potential(q)`` (default none). The systems give the
    rest (constraints, coordinates, name, their own parameters)."""
    n = Mm.shape[0]
    Mm = np.array(Mm, dtype=np.float64)
    Nv = np.zeros(n) if forces is None else np.array(forces, dtype=np.float64)
    for arr in (Mm, Nv):  # returned by every call: read-only, so no caller can change the next call's value
        arr.setflags(write=False)

    def energy(q: ArrayLike, dq: ArrayLike) -> FloatArray:
        d = _q(dq)
        T = 0.5 * np.einsum("...i,ij,...j->...", d, Mm, d)
        return T if potential is None else T + potential(q)

    return dict(mass=lambda q: Mm, coriolis=_zeros_nn(n), forces=lambda q, dq: Nv, n=n, energy=energy,
                vectorized=True)

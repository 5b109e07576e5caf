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
    return lambda q, dq: z

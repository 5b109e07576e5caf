"""The compile options every kernel shares (one place, so that no module drifts)."""

from __future__ import annotations

#: ``@nb.njit(**OPTS)`` for the entry points called from Python: cached on disk, GIL released, strict IEEE
#: arithmetic (no fastmath), NumPy's error model (a division by zero gives inf/nan instead of raising).
OPTS = {"cache": True, "nogil": True, "fastmath": False, "error_model": "numpy"}
#: ``@nb.njit(**INLINE)`` for the helpers: the same options, inlined into their callers at the Numba IR level.
INLINE = {**OPTS, "inline": "always"}
#: Below this angle the series of the SE(3) exponential / logarithm coefficients is used.
SERIES = 0.1

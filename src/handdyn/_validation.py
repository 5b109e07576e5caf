"""Argument checks for the public API.

Every public function converts its array arguments with :func:`as_array`, which names the argument and the expected
shape in its error message. Hot loops may pass ``check=False`` to the functions that offer it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import InputError, ShapeError

FloatArray = NDArray[np.float64]

__all__ = [
    "FloatArray",
    "as_array",
    "as_state",
    "check_finite",
    "check_rotation",
    "check_se2",
    "check_se3",
    "fmt_shape",
]


def fmt_shape(shape: Sequence[int | None]) -> str:
    """``(..., 4, 4)`` style text for an expected trailing shape (``None`` is any size)."""
    inner = ", ".join("n" if s is None else str(s) for s in shape)
    return f"(..., {inner})" if inner else "(...)"


def as_array(
    x: ArrayLike,
    name: str,
    tail: Sequence[int | None] = (),
    *,
    batch: bool = True,
    dtype: Any = np.float64,
) -> FloatArray:
    """Convert ``x`` to a float64 array whose trailing axes are ``tail``.

    Parameters
    ----------
    x : array-like
        The argument.
    name : str
        Its name, for the error message.
    tail : sequence of int or None
        The expected trailing shape; ``None`` matches any size.
    batch : bool
        Whether leading batch axes are allowed. If False the shape must equal ``tail`` exactly.
    """
    try:
        a = np.asarray(x, dtype=dtype)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name}: expected a numeric array of shape {fmt_shape(tail)}, got {x!r}") from exc
    k = len(tail)
    ok = a.ndim >= k if batch else a.ndim == k
    if ok and k:
        ok = all(t is None or t == s for t, s in zip(tail, a.shape[a.ndim - k :], strict=True))
    if not ok:
        exact = tuple("n" if t is None else str(t) for t in tail)
        want = fmt_shape(tail) if batch else "(" + ", ".join(exact) + ("," if len(exact) == 1 else "") + ")"
        raise ShapeError(f"{name}: expected shape {want}, got {a.shape}")
    return a


def as_state(x: ArrayLike, name: str, shape: tuple[int, ...]) -> FloatArray:
    """A fixed-shape float64 argument of a hot path: returned as it is when it already is a C-contiguous float64
    array of exactly ``shape`` (no copy, no checks beyond the shape), else converted by :func:`as_array` (which
    names the argument in its error). Finiteness is left to the caller (the compiled kernels check it)."""
    if isinstance(x, np.ndarray) and x.shape == shape and x.dtype == np.float64 and x.flags.c_contiguous:
        return x
    return np.ascontiguousarray(as_array(x, name, shape, batch=False))


def check_finite(a: np.ndarray, name: str) -> None:
    """Raise if ``a`` has a NaN or an infinity."""
    if not np.all(np.isfinite(a)):
        raise InputError(f"{name}: expected finite values, got NaN or inf")


def check_rotation(R: FloatArray, name: str, atol: float = 1e-9) -> None:
    """Raise unless every ``R`` in the batch is in SO(3): ``R^T R = I`` to ``atol`` and ``det R = +1``."""
    check_finite(R, name)
    err = np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3))
    worst = float(err.max()) if err.size else 0.0
    if worst > atol:
        raise InputError(f"{name}: rotation part is not orthonormal (max |R^T R - I| = {worst:.3g} > {atol:g})")
    if R.size and float(np.min(np.linalg.det(R))) <= 0:
        raise InputError(f"{name}: rotation part has det R <= 0 (a reflection, not a rotation)")


def check_se3(g: FloatArray, name: str, atol: float = 1e-9) -> None:
    """Raise unless every ``g`` in the batch is a homogeneous transform in SE(3)."""
    bottom = g[..., 3, :]
    if bottom.size and float(np.abs(bottom - np.array([0.0, 0.0, 0.0, 1.0])).max()) > atol:
        raise InputError(f"{name}: not in SE(3), the last row must be [0, 0, 0, 1]")
    check_rotation(g[..., :3, :3], name, atol)


def check_se2(g: FloatArray, name: str, atol: float = 1e-9) -> None:
    """Check that ``g`` (..., 3, 3) is a planar rigid motion: finite, last row [0, 0, 1], R orthonormal, det R = +1."""
    check_finite(g, name)
    if float(np.abs(g[..., 2, :] - np.array([0.0, 0.0, 1.0])).max()) > atol:
        raise InputError(f"{name}: not in SE(2), the last row must be [0, 0, 1]")
    R = g[..., :2, :2]
    err = float(np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(2)).max())
    if err > atol:
        raise InputError(f"{name}: rotation part is not orthonormal (max |R^T R - I| = {err:.3g} > {atol:g})")
    if float(np.min(np.linalg.det(R))) <= 0:
        raise InputError(f"{name}: rotation part has det R <= 0 (a reflection, not a rotation)")

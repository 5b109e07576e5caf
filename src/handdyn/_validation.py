"""Argument checks for the public API.

Every public function converts its array arguments with :func:`as_array`, which names the argument and the expected
shape in its error message. Hot loops may pass ``check=False`` to the functions that offer it.
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import InputError, ShapeError

FloatArray = NDArray[np.float64]

__all__ = [
    "SE3_ATOL",
    "FloatArray",
    "as_array",
    "as_indices",
    "as_int",
    "as_path",
    "as_positive",
    "as_scalar",
    "as_se3",
    "as_state",
    "check_choice",
    "check_count",
    "check_finite",
    "check_instance",
    "check_pose",
    "check_rotation",
    "check_se2",
    "check_se3",
    "check_spd",
    "check_symmetric",
    "fmt_shape",
    "renamed",
]


def fmt_shape(shape: Sequence[int | None]) -> str:
    """``(..., 4, 4)`` style text for an expected trailing shape (``None`` is any size)."""
    inner = ", ".join("n" if s is None else str(s) for s in shape)
    return f"(..., {inner})" if inner else "(...)"


_NUMERIC_KINDS = frozenset("fiub")  # float, signed and unsigned integer, bool: converted to float64 exactly
_KIND_NAMES = {"c": "complex", "U": "text", "S": "bytes", "O": "object", "V": "structured", "M": "datetime",
               "m": "timedelta"}


def _kind_error(x: Any, a: np.ndarray, name: str, tail: Sequence[int | None]) -> InputError:
    what = _KIND_NAMES.get(a.dtype.kind, str(a.dtype))
    what = ("an " if what[0] in "aeiou" else "a ") + what
    shown = repr(x) if len(repr(x)) <= 80 else repr(x)[:77] + "..."
    return InputError(f"{name}: expected a numeric array of shape {fmt_shape(tail)} (real numbers), got {what} array "
                      f"(dtype {a.dtype}): {shown}")


def _convert(x: Any, name: str, tail: Sequence[int | None], dtype: Any) -> np.ndarray:
    """``x`` as an array of ``dtype``; complex, text, object and other non-real inputs are refused by name (the same
    rule for NumPy arrays and for lists: NumPy itself would truncate complex values and raise its own error for
    text)."""
    if type(x) is np.ndarray and x.dtype == dtype:  # the common case: no copy, no further test
        return x
    try:
        a = x if isinstance(x, np.ndarray) else np.asarray(x)
    except (TypeError, ValueError) as exc:  # ragged nested sequences
        raise InputError(f"{name}: expected a numeric array of shape {fmt_shape(tail)}, got {x!r}") from exc
    if a.dtype.kind not in _NUMERIC_KINDS:
        if a.dtype.kind == "O" and not isinstance(x, np.ndarray):  # a list mixing number types (Fraction, SymPy)
            try:
                if any(v is None for v in a.flat):  # NumPy would turn None into NaN; rare path, so a loop is fine
                    raise TypeError("None")
                with warnings.catch_warnings():
                    warnings.simplefilter("error", np.exceptions.ComplexWarning)
                    return np.array(a, dtype=dtype)
            except (TypeError, ValueError, np.exceptions.ComplexWarning):
                pass
        raise _kind_error(x, a, name, tail)
    return a.astype(dtype, copy=False)


def as_array(
    x: ArrayLike,
    name: str,
    tail: Sequence[int | None] = (),
    *,
    batch: bool = True,
    dtype: Any = np.float64,
    finite: bool = False,
) -> FloatArray:
    """Convert ``x`` to a float64 array whose trailing axes are ``tail``.

    Complex, text, object and other non-real arrays are refused (NumPy would silently drop the imaginary part), for
    NumPy arrays and lists alike.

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
    finite : bool
        Also refuse NaN and infinities.
    """
    a = _convert(x, name, tail, dtype)
    k = len(tail)
    ok = a.ndim >= k if batch else a.ndim == k
    if ok and k:
        ok = all(t is None or t == s for t, s in zip(tail, a.shape[a.ndim - k :], strict=True))
    if not ok:
        exact = tuple("n" if t is None else str(t) for t in tail)
        want = fmt_shape(tail) if batch else "(" + ", ".join(exact) + ("," if len(exact) == 1 else "") + ")"
        raise ShapeError(f"{name}: expected shape {want}, got {a.shape}")
    if finite:
        check_finite(a, name)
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


#: Tolerance of the rigid-motion checks: max |R^T R - I| (an orthonormal matrix rounded to float64 is ~1e-16 off;
#: poses composed over a long simulation drift by ~1e-13; a user's hand-written rotation to 10 digits passes).
SE3_ATOL = 1e-9


def _rotation_defect3(r: list[list[float]]) -> tuple[float, float]:
    """(max |R^T R - I|, det R) of one 3×3 rotation given as nested lists (pure Python: faster than NumPy for one
    matrix; a NaN gives a NaN defect)."""
    (a, b, c), (d, e, f), (h, i, j) = r
    if not math.isfinite(a + b + c + d + e + f + h + i + j):  # max() below would drop a NaN
        return float("nan"), 0.0
    err = max(abs(a * a + d * d + h * h - 1.0), abs(b * b + e * e + i * i - 1.0), abs(c * c + f * f + j * j - 1.0),
              abs(a * b + d * e + h * i), abs(a * c + d * f + h * j), abs(b * c + e * f + i * j))
    return err, a * (e * j - f * i) - b * (d * j - f * h) + c * (d * i - e * h)


def _raise_rotation(name: str, err: float, det: float, atol: float) -> None:
    if not np.isfinite(err):
        raise InputError(f"{name}: expected finite values, got NaN or inf")
    if err > atol:
        raise InputError(f"{name}: rotation part is not orthonormal (max |R^T R - I| = {err:.3g} > {atol:g})")
    if det <= 0:
        raise InputError(f"{name}: rotation part has det R <= 0 (det R = {det:.3g}: a reflection, not a rotation)")


def check_rotation(R: FloatArray, name: str, atol: float = SE3_ATOL) -> None:
    """Raise unless every ``R`` in the batch is in SO(3): finite, ``R^T R = I`` to ``atol`` and ``det R = +1``."""
    if R.shape == (3, 3):
        err, det = _rotation_defect3(R.tolist())
        if not err <= atol or det <= 0:
            _raise_rotation(name, err, det, atol)
        return
    check_finite(R, name)
    if not R.size:
        return
    err = float(np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3)).max())
    det = float(np.min(np.linalg.det(R)))
    if err > atol or det <= 0:
        _raise_rotation(name, err, det, atol)


_LAST_ROW = np.array([0.0, 0.0, 0.0, 1.0])


def check_se3(g: FloatArray, name: str, atol: float = SE3_ATOL) -> None:
    """Raise unless every ``g`` in the batch is a homogeneous transform in SE(3): shape (..., 4, 4), finite, last row
    exactly [0, 0, 0, 1], rotation part orthonormal to ``atol`` (:data:`SE3_ATOL`) with det +1."""
    if g.shape[-2:] != (4, 4):
        raise ShapeError(f"{name}: expected shape (..., 4, 4), got {g.shape}")
    if g.shape == (4, 4):
        r = g.tolist()
        if r[3] != [0.0, 0.0, 0.0, 1.0]:
            raise InputError(f"{name}: not in SE(3), the last row must be [0, 0, 0, 1] exactly, got {r[3]}")
        if not np.isfinite(r[0][3] + r[1][3] + r[2][3]):
            raise InputError(f"{name}: expected finite values, got NaN or inf")
        check_rotation(g[:3, :3], name, atol)
        return
    if g.size and not bool((g[..., 3, :] == _LAST_ROW).all()):
        raise InputError(f"{name}: not in SE(3), the last row must be [0, 0, 0, 1] exactly")
    check_finite(g[..., :3, 3], name)
    check_rotation(g[..., :3, :3], name, atol)


def check_se2(g: FloatArray, name: str, atol: float = SE3_ATOL) -> None:
    """Check that ``g`` (..., 3, 3) is a planar rigid motion: finite, last row [0, 0, 1] exactly, R orthonormal to
    ``atol``, det R = +1."""
    if g.shape[-2:] != (3, 3):
        raise ShapeError(f"{name}: expected shape (..., 3, 3), got {g.shape}")
    if g.shape == (3, 3):  # one pose: pure Python, a few microseconds
        (a, b, x), (c, d, y), last = g.tolist()
        if not math.isfinite(a + b + x + c + d + y):
            raise InputError(f"{name}: expected finite values, got NaN or inf")
        if last != [0.0, 0.0, 1.0]:
            raise InputError(f"{name}: not in SE(2), the last row must be [0, 0, 1] exactly, got {last}")
        err = max(abs(a * a + c * c - 1.0), abs(b * b + d * d - 1.0), abs(a * b + c * d))
        if not err <= atol:
            raise InputError(f"{name}: rotation part is not orthonormal (max |R^T R - I| = {err:.3g} > {atol:g})")
        if a * d - b * c <= 0:
            raise InputError(f"{name}: rotation part has det R <= 0 (a reflection, not a rotation)")
        return
    check_finite(g, name)
    if g.size and not bool((g[..., 2, :] == np.array([0.0, 0.0, 1.0])).all()):
        raise InputError(f"{name}: not in SE(2), the last row must be [0, 0, 1] exactly")
    if not g.size:
        return
    R = g[..., :2, :2]
    err = float(np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(2)).max())
    if err > atol:
        raise InputError(f"{name}: rotation part is not orthonormal (max |R^T R - I| = {err:.3g} > {atol:g})")
    if float(np.min(np.linalg.det(R))) <= 0:
        raise InputError(f"{name}: rotation part has det R <= 0 (a reflection, not a rotation)")


def as_se3(x: ArrayLike, name: str, *, batch: bool = True, atol: float = SE3_ATOL) -> FloatArray:
    """``x`` as a float64 array of shape (..., 4, 4) (exactly (4, 4) if not ``batch``) checked by :func:`check_se3`."""
    g = as_array(x, name, (4, 4), batch=batch)
    check_se3(g, name, atol)
    return g


def check_spd(M: FloatArray, name: str, rtol: float = 1e-9) -> None:
    """Raise unless every ``M`` in the batch (..., n, n) is finite, symmetric to ``rtol`` relative to its largest entry,
    and positive definite (a Cholesky factorisation exists)."""
    check_symmetric(M, name, rtol)
    if not M.size:
        return
    try:
        np.linalg.cholesky(M)
    except np.linalg.LinAlgError:
        raise InputError(f"{name}: expected a symmetric positive definite matrix, it is not positive definite") \
            from None


def check_symmetric(M: FloatArray, name: str, rtol: float = 1e-9) -> None:
    """Raise unless every ``M`` in the batch (..., n, n) is square, finite and symmetric to ``rtol`` relative to its
    largest entry (rounding in a product such as J^T M J leaves ~1e-16 relative asymmetry)."""
    if M.ndim < 2 or M.shape[-1] != M.shape[-2]:
        raise ShapeError(f"{name}: expected a square matrix of shape (..., n, n), got {M.shape}")
    check_finite(M, name)
    if not M.size:
        return
    scale = float(np.abs(M).max())
    asym = float(np.abs(M - np.swapaxes(M, -1, -2)).max())
    if asym > rtol * max(scale, 1.0):
        raise InputError(f"{name}: expected a symmetric matrix, max |M - M^T| = {asym:.3g}")


def as_scalar(x: Any, name: str, *, positive: bool = False, nonnegative: bool = False, finite: bool = True,
              allow_inf: bool = False) -> float:
    """A real number argument as a float: text, bool, complex, arrays of more than one value and NaN are refused
    (``float('1')`` would accept text); ``positive`` / ``nonnegative`` check the range; inf only if ``allow_inf``;
    ``finite=False`` checks the type only."""
    if isinstance(x, (str, bytes, bool, np.bool_)) or np.iscomplexobj(x):
        raise InputError(f"{name}: expected a real number, got {x!r}")
    try:
        v = float(np.asarray(x, dtype=np.float64).reshape(()))
    except (TypeError, ValueError):
        raise InputError(f"{name}: expected a real number, got {x!r}") from None
    if not finite:  # the type only: the caller checks the range with its own message
        return v
    if v != v or (not allow_inf and v in (np.inf, -np.inf)):
        raise InputError(f"{name}: expected a finite number, got {v}")
    if positive and not v > 0:
        raise InputError(f"{name}: expected a number > 0, got {v:g}")
    if nonnegative and not v >= 0:
        raise InputError(f"{name}: expected a number >= 0, got {v:g}")
    return v


def as_positive(x: ArrayLike, name: str, tail: Sequence[int | None] = (), *, batch: bool = False,
                strict: bool = True, what: str = "") -> FloatArray:
    """A float64 array of physical sizes (lengths, masses, radii, half-extents): shape ``tail`` (exactly, unless
    ``batch``), finite, every entry > 0 (>= 0 if not ``strict``); ``what`` names the quantity in the message
    (plural: ``"side lengths"``)."""
    a = as_array(x, name, tail, batch=batch, finite=True)
    bad = a <= 0 if strict else a < 0
    if bad.any():
        sign = "positive" if strict else "non-negative"
        raise InputError(f"{name}: expected {sign} {what or 'values'}, got {a.tolist()}")
    return a


def as_int(x: Any, name: str, *, minimum: int | None = None) -> int:
    """An integer argument (a Python or NumPy integer, or a float with an integer value); ``minimum`` bounds it."""
    if isinstance(x, (bool, np.bool_)) or not isinstance(x, (int, np.integer, float, np.floating)):
        raise InputError(f"{name}: expected an integer, got {x!r}")
    if isinstance(x, (float, np.floating)) and not (np.isfinite(x) and float(x).is_integer()):
        raise InputError(f"{name}: expected an integer, got {x!r}")
    v = int(x)
    if minimum is not None and v < minimum:
        raise InputError(f"{name}: expected an integer >= {minimum}, got {v}")
    return v


def as_indices(x: Any, name: str, n: int, *, minimum: int = 1) -> tuple[int, ...]:
    """A sequence of distinct indices into ``range(n)`` (Python or NumPy integers; floats, text, bool, NaN and
    object arrays of non-integers are refused), at least ``minimum`` of them, as a tuple of int."""
    if isinstance(x, (str, bytes)) or not isinstance(x, (Sequence, np.ndarray)):
        raise InputError(f"{name}: expected a sequence of integer indices in [0, {n}), got {x!r}")
    try:
        vals = (x if isinstance(x, np.ndarray) else np.asarray(x, dtype=object)).tolist()
    except ValueError:
        vals = None
    ints = isinstance(vals, list) and all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) for v in vals)
    if not ints:
        raise InputError(f"{name}: expected a sequence of integer indices in [0, {n}), got {x!r}")
    ind = tuple(int(v) for v in vals)
    if len(ind) < minimum:
        raise InputError(f"{name}: expected at least {minimum} indices in [0, {n}), got {x!r}")
    if len(set(ind)) != len(ind) or any(i < 0 or i >= n for i in ind):
        raise InputError(f"{name}: expected distinct indices in [0, {n}), got {ind}")
    return ind


def as_path(x: Any, name: str, *, exists: bool = False, kind: str = "file or folder") -> Path:
    """A path argument (str or os.PathLike) as a :class:`pathlib.Path`; ``exists`` also checks that it exists."""
    if not isinstance(x, (str, os.PathLike)) or isinstance(x, bytes):
        raise InputError(f"{name}: expected a path (str or os.PathLike), got {type(x).__name__} {x!r}")
    p = Path(x)
    if exists and not p.exists():
        raise InputError(f"{name}: expected an existing {kind}, got {str(p)!r} (no such path)")
    return p


def as_output_path(x: Any, name: str, *, directory: bool = False) -> Path:
    """A path to write (a file, or a folder if ``directory``) as a :class:`pathlib.Path`: refused by name when it
    cannot be created because it, or its nearest existing ancestor, is a file where a folder is needed (checked
    before any work is done, so a long run does not fail at its end)."""
    p = as_path(x, name)
    if directory and p.exists() and not p.is_dir():
        raise InputError(f"{name}: expected a folder to write into, got {str(p)!r} (a file)")
    anc = p.parent
    while not anc.exists() and anc != anc.parent:
        anc = anc.parent
    if not anc.is_dir():
        raise InputError(f"{name}: cannot write {str(p)!r}: {str(anc)!r} is a file, not a folder")
    return p


def check_choice(x: Any, name: str, choices: Sequence[Any]) -> None:
    """Raise unless ``x`` is one of ``choices`` (a method or backend name)."""
    try:
        ok = x in choices
    except TypeError:
        ok = False
    if not ok:
        raise InputError(f"{name}: expected one of {', '.join(repr(c) for c in choices)}, got {x!r}")


def check_instance(x: Any, cls: type | tuple[type, ...], name: str) -> None:
    """Raise unless ``x`` is an instance of ``cls`` (a model passed where another model is expected)."""
    if not isinstance(x, cls):
        want = " or ".join(c.__name__ for c in (cls if isinstance(cls, tuple) else (cls,)))
        raise InputError(f"{name}: expected a {want}, got {type(x).__name__}")


def check_count(name: str, given: int, expected: int, what: str = "items") -> None:
    """Raise unless ``given == expected`` (one contact frame per contact, one chain per finger)."""
    if given != expected:
        raise ShapeError(f"{name}: expected {expected} {what}, got {given}")


class renamed:
    """Report an inner function's argument under the name the caller wrote: inside ``with renamed(q="q0"):`` an
    :class:`InputError` whose message starts with ``q:`` (or lists ``q`` among the names before the colon) is re-raised
    with ``q0`` in its place. Costs nothing unless an error is raised (a wrapper's prelude stays cheap)."""

    __slots__ = ("names",)

    def __init__(self, **names: str) -> None:
        self.names = names

    def __enter__(self) -> renamed:
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None, tb: Any) -> None:
        if exc is None or not isinstance(exc, InputError) or not exc.args or not isinstance(exc.args[0], str):
            return
        msg = exc.args[0]
        head, sep, rest = msg.partition(":")
        if not sep:
            return
        parts = [p.strip() for p in head.split(",")]
        if not all(p.isidentifier() for p in parts):  # "F(t, q, dq): ..." names a callable's output, not q
            return
        new = [self.names.get(p, p) for p in parts]
        if new != parts:
            exc.args = (", ".join(new) + sep + rest, *exc.args[1:])
        return


def check_pose(g: FloatArray, name: str, planar: bool) -> None:
    """:func:`check_se2` for a planar model's (3, 3) pose, :func:`check_se3` otherwise."""
    (check_se2 if planar else check_se3)(g, name)

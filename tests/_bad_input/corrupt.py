"""Bad-input strategies: from one valid argument, hypothesis draws a corrupted one of a given kind.

Each *kind* of argument (a real array, a pose in SE(3), an inertia, a positive scalar, a model object, ...) has the
list of corruptions that make it invalid; :func:`infer_kind` guesses the kind from the valid value and the parameter
name, and a registry entry may state it instead.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from hypothesis import strategies as st

# ------------------------------------------------------------------------------------------------ kinds
#: corruptions of each kind of argument
CORRUPTIONS: dict[str, tuple[str, ...]] = {
    "array": ("shape", "nan", "inf", "empty", "text", "complex", "object"),
    "vector": ("shape", "nan", "inf", "empty", "text", "complex", "object"),  # like array, for a (n,) argument
    "scalar_array": ("nan", "inf", "text", "complex", "object"),  # broadcast scalars (t, theta of exp_twist)
    "se3": ("shape", "nan", "inf", "text", "complex", "scaled", "reflection", "last_row", "sheared"),
    "se2": ("shape", "nan", "inf", "text", "complex", "scaled", "reflection", "last_row"),
    "spd": ("shape", "nan", "inf", "text", "complex", "nonsymmetric", "indefinite"),
    "symmetric": ("shape", "nan", "inf", "text", "complex", "nonsymmetric"),
    "scalar": ("nan", "inf", "text", "complex"),
    "positive": ("nan", "inf", "text", "complex", "negative", "zero"),
    "nonnegative": ("nan", "inf", "text", "complex", "negative"),
    "int": ("text", "fractional", "negative"),
    "count": ("text", "fractional", "negative", "zero"),
    "choice": ("bogus", "not_text"),
    "model": ("none", "wrong_object"),
    "any_model": ("none", "opaque"),  # an argument that takes many handdyn model types (as_robot): no other model
    "models": ("wrong_item", "not_sequence"),  # a sequence of models whose length is free
    "counted_models": ("short", "wrong_item", "not_sequence"),  # ... whose length must match another argument
    "matrix": ("nan", "inf", "empty", "text", "complex", "object"),  # a matrix whose trailing size is free
    "upper_bound": ("shape", "nan", "text", "complex", "object"),  # inf is meaningful (no bound)
    "path": ("missing", "not_path"),
    "out_path": ("under_file", "not_path"),  # a file to write: its parent is a regular file (root can create dirs)
    "callable": ("not_callable",),
    "sym_A": ("dependent_rows", "zero_rows", "text"),  # a SymPy constraint matrix
    "sym_matrix": ("text", "opaque"),  # a SymPy matrix whose rank is free (a mass matrix, A for pfaffian/is_holonomic)
    "sym_expr": ("opaque",),  # any SymPy expression is valid: only a non-expression is bad input
}

ARRAY_KINDS = frozenset({"array", "vector", "scalar_array", "se3", "se2", "spd", "symmetric", "matrix", "upper_bound"})
POSE_NAMES = ("g", "g_po", "g_d", "g0", "g1", "g_ab", "g_oc", "g_tc", "g_pc", "g_pb", "g_wo", "g_po0", "palm_pose",
              "g_st0", "link_frames", "g_pcs", "x_d")
SPD_NAMES = ("inertia", "M", "link_inertias", "I")
POSITIVE_NAMES = ("mass", "m", "l", "length", "radius", "t_final", "dt", "T", "duration", "tol", "h", "margin",
                  "width", "height", "timestep", "max_step", "rtol", "atol", "frame_dt", "tip_radius", "mu",
                  "move_time", "separation", "table_dt")
NONNEG_NAMES = ("settle", "squeeze_force", "gamma", "alpha")
CHOICE_NAMES = ("method", "backend", "model", "objective", "norm", "integrator", "solver", "dependent", "side", "form",
                "fmt", "plant", "on_infeasible", "scaling", "object_shape", "cone", "constraint")


def _is_rigid(a: np.ndarray, k: int) -> bool:
    if a.shape[-2:] != (k, k) or not np.all(np.isfinite(a)):
        return False
    R = a[..., : k - 1, : k - 1]
    last = np.zeros(k)
    last[-1] = 1.0
    return bool(np.allclose(np.swapaxes(R, -1, -2) @ R, np.eye(k - 1)) and np.all(a[..., k - 1, :] == last))


def infer_kind(name: str, value: Any) -> str | None:
    """The kind of a valid argument value, or None when the harness has no corruption for it (a flag, None, a
    free-text name)."""
    if value is None or isinstance(value, (bool, np.bool_)) or name in ("name", "title", "description", "prefix"):
        return None
    if isinstance(value, (str, Path)) and (isinstance(value, Path) or "/" in value):
        return "path" if Path(value).exists() else None
    if isinstance(value, str):
        return "choice" if name in CHOICE_NAMES else None
    if isinstance(value, (int, np.integer)):
        return "count" if name in ("n", "k", "p", "n_joints", "dim") else "int"
    if isinstance(value, (float, np.floating)):
        if name in POSITIVE_NAMES:
            return "positive"
        return "nonnegative" if name in NONNEG_NAMES else "scalar"
    if isinstance(value, np.ndarray) and value.dtype.kind == "f":
        if name in POSE_NAMES and _is_rigid(value, 4):
            return "se3"
        if name in POSE_NAMES and _is_rigid(value, 3):
            return "se2"
        if name in SPD_NAMES and value.ndim >= 2 and value.shape[-1] == value.shape[-2]:
            return "spd"
        return "array" if value.ndim else "scalar_array"
    if callable(value) and not dataclasses.is_dataclass(value) and type(value).__module__ in ("builtins",
                                                                                              "functools"):
        return "callable"
    if isinstance(value, (list, tuple)) and value and all(type(v).__module__.startswith("handdyn") for v in value):
        return "models"
    if type(value).__module__.startswith("handdyn"):
        return "model"
    return None


# ------------------------------------------------------------------------------------------------ strategies
class Opaque:
    """An object of no handdyn type (what a user passes by mistake)."""

    def __repr__(self) -> str:
        return "Opaque()"


def _at(data: st.DataObject, a: np.ndarray, fill: float) -> np.ndarray:
    b = np.array(a, dtype=np.float64, copy=True)
    if b.size:
        i = data.draw(st.integers(0, b.size - 1), label="index")
        b.flat[i] = fill
    else:
        b = np.full((1,), fill)
    return b


def _wrong_shape(data: st.DataObject, a: np.ndarray) -> np.ndarray:
    if a.ndim == 0:
        return np.zeros((2, 3))
    extra = data.draw(st.sampled_from([1, -1]) if a.shape[-1] > 1 else st.just(1), label="extra")
    n = a.shape[-1] + extra
    return np.resize(a, a.shape[:-1] + (n,)).astype(np.float64)


def draw_corruption(data: st.DataObject, kind: str, how: str, valid: Any, other_model: Any) -> Any:
    """A corrupted version ``how`` of the ``valid`` argument of kind ``kind``."""
    a = np.asarray(valid, dtype=np.float64) if kind in ARRAY_KINDS else None
    if how == "shape" and a is not None:
        return _wrong_shape(data, a)
    if how in ("nan", "inf"):
        fill = np.nan if how == "nan" else data.draw(st.sampled_from([np.inf, -np.inf]), label="sign")
        if a is not None:
            return _at(data, a, fill)
        return fill
    if how == "empty":
        return np.zeros((0,))
    if how == "text":
        if a is not None:
            return np.full(a.shape, "a")
        return data.draw(st.sampled_from(["1.0", "one"]), label="text")
    if how == "complex":
        if a is not None:
            return a + 0.5j
        return complex(float(valid), 0.5)
    if how == "object":
        return np.array(a, dtype=object)
    if how == "scaled":
        k = a.shape[-1]
        b = a.copy()
        b[..., : k - 1, : k - 1] *= data.draw(st.sampled_from([0.5, 1.1, 2.0]), label="scale")
        return b
    if how == "reflection":
        b = a.copy()
        b[..., :, 0] *= -1.0
        b[..., -1, 0] = 0.0
        return b
    if how == "last_row":
        b = a.copy()
        b[..., -1, -1] = 2.0
        return b
    if how == "sheared":
        b = a.copy()
        b[..., 0, 1] += 0.3
        return b
    if how == "nonsymmetric":
        b = a.copy()
        b[..., 0, -1] += 1.0 + abs(float(np.max(np.abs(b))))
        return b
    if how == "indefinite":
        return -a
    if how == "negative":
        return -abs(valid) - 1 if not isinstance(valid, float) else -abs(valid) - 1.0
    if how == "zero":
        return 0 if isinstance(valid, (int, np.integer)) else 0.0
    if how == "fractional":
        return float(valid) + 0.5
    if how == "bogus":
        return "bogus"
    if how == "not_text":
        return 3
    if how == "none":
        return None
    if how == "wrong_object":
        return data.draw(st.sampled_from([Opaque(), "chain", other_model]), label="object")
    if how == "short":
        return type(valid)(list(valid)[:-1])
    if how == "wrong_item":
        items = list(valid)
        items[-1] = Opaque()
        return type(valid)(items)
    if how in ("not_sequence", "opaque"):
        return Opaque()
    if how == "missing":
        return Path("/nonexistent/handdyn-missing.file")
    if how == "under_file":
        return Path(__file__) / "handdyn-cannot-write.out"
    if how == "not_path":
        return 3
    if how == "not_callable":
        return 3
    if how == "dependent_rows":
        return valid.col_join(2 * valid)
    if how == "zero_rows":
        return 0 * valid
    raise AssertionError(f"no corruption {how!r} for kind {kind!r}")


Builder = Callable[[Any], tuple[Callable[..., Any], dict[str, Any]]]

"""The result of a synthesis: :class:`GraspSet` (n grasps as arrays) and its Parquet round trip."""

from __future__ import annotations

import json
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from .._validation import FloatArray, as_path
from ..errors import InputError

__all__ = ["ARRAY_FIELDS", "GraspSet", "read_parquet"]

# name: trailing shape as a function of (k, N) -- the per-grasp arrays of a GraspSet
ARRAY_FIELDS: dict[str, Any] = {
    "g_po": lambda k, N: (4, 4),
    "theta": lambda k, N: (N,),
    "g_oc": lambda k, N: (k, 4, 4),
    "g_tc": lambda k, N: (k, 4, 4),
    "is_force_closure": lambda k, N: (),
    "quality": lambda k, N: (),
    "epsilon": lambda k, N: (),
    "penetration": lambda k, N: (),
    "tip_distance": lambda k, N: (k,),
    "joint_slack": lambda k, N: (N,),
    "cond_J_h": lambda k, N: (),
    "seed": lambda k, N: (),
}


@dataclass(frozen=True, eq=False)
class GraspSet:
    r"""n synthesized grasps of one hand on one object.

    Attributes
    ----------
    g_po : ndarray (n, 4, 4)
        The object's pose in the palm frame.
    theta : ndarray (n, N)
        Joint angles.
    g_oc : ndarray (n, k, 4, 4)
        Contact frames on the object (origin on the surface, z the inward normal).
    g_tc : ndarray (n, k, 4, 4)
        The same contact frames in the fingertip (tool) frames: :math:`g_{tc} = g_{pt}^{-1} g_{po} g_{oc}`.
    is_force_closure : ndarray (n,) bool
        ``quality > MARGIN_TOL``, the exact verdict of :func:`handdyn.force_closure`.
    quality : ndarray (n,)
        :func:`handdyn.grasp.force_closure_quality` of the contacts (= ``force_closure(...).quality``).
    epsilon : ndarray (n,)
        Ferrari–Canny ε (L1, inscribed 8-edge pyramids; NaN when not computed).
    penetration : ndarray (n,)
        The deepest a fingertip sphere, link point or palm point sinks into the object (m, ≥ 0).
    tip_distance : ndarray (n, k)
        Signed distance of each fingertip sphere to the surface (m; negative: sunk in).
    joint_slack : ndarray (n, N)
        min(θ − lower, upper − θ) per joint (≥ 0 within the limits).
    cond_J_h : ndarray (n,)
        Condition number σ_max/σ_min of the hand Jacobian J_h (MLS §5.5) at the contacts.
    seed : ndarray (n,) int
        The seed of the candidate batch each grasp came from.
    hand, shape : str / dict
        The hand's name and the object's geometry (``shape.geometry()``).
    contact_model : str
    mu, gamma : float
    attempts : int
        Candidates tried.
    reason : str
        Why the set is empty (or a summary).
    """

    g_po: FloatArray
    theta: FloatArray
    g_oc: FloatArray
    g_tc: FloatArray
    is_force_closure: np.ndarray
    quality: FloatArray
    epsilon: FloatArray
    penetration: FloatArray
    tip_distance: FloatArray
    joint_slack: FloatArray
    cond_J_h: FloatArray
    seed: np.ndarray
    hand: str = ""
    shape: dict[str, Any] = field(default_factory=dict)
    contact_model: str = "point"
    mu: float = 0.5
    gamma: float = 0.0
    attempts: int = 0
    reason: str = ""

    def __len__(self) -> int:
        return int(self.g_po.shape[0])

    @property
    def k(self) -> int:
        return int(self.g_oc.shape[1])

    def __getitem__(self, idx: Any) -> GraspSet:
        """The grasps at ``idx`` (an index array, a mask or a slice) as a GraspSet."""
        if isinstance(idx, (int, np.integer)):
            idx = [int(idx)]
        return replace(self, **{f: getattr(self, f)[idx] for f in ARRAY_FIELDS})

    def best(self, count: int = 1) -> GraspSet:
        """The ``count`` force-closure grasps of highest quality."""
        order = np.argsort(-np.where(self.is_force_closure, self.quality, -np.inf), kind="stable")
        order = order[self.is_force_closure[order]][:count]
        return self[order]

    @staticmethod
    def concatenate(sets: list[GraspSet]) -> GraspSet:
        """One set from several of the same hand and object (attempts add up)."""
        if not sets:
            raise InputError("sets: expected at least one GraspSet")
        arrays: dict[str, Any] = {f: np.concatenate([getattr(s, f) for s in sets]) for f in ARRAY_FIELDS}
        reasons = "; ".join(dict.fromkeys(s.reason for s in sets if s.reason))
        return replace(sets[0], **arrays, attempts=sum(s.attempts for s in sets), reason=reasons)

    def metadata(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in fields(self) if f.name not in ARRAY_FIELDS}

    def to_parquet(self, path: str | Path) -> Path:
        """Write one row per grasp (arrays flattened, shapes and the set's metadata in the file's metadata)."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        cols = {}
        for f in ARRAY_FIELDS:
            a = getattr(self, f)
            if a.ndim > 1:
                flat = a.reshape(len(self), int(np.prod(a.shape[1:])))
                cols[f] = pa.array(list(flat), type=pa.list_(pa.float64()))
            else:
                cols[f] = pa.array(a)
        shapes = {f: list(getattr(self, f).shape[1:]) for f in ARRAY_FIELDS}
        meta = {"handdyn.graspset": json.dumps({"meta": self.metadata(), "shapes": shapes})}
        table = pa.table(cols).replace_schema_metadata(meta)
        p = Path(path)
        pq.write_table(table, p)
        return p


def read_parquet(path: str | Path) -> GraspSet:
    """Read a :class:`GraspSet` written by :meth:`GraspSet.to_parquet`."""
    import pyarrow.parquet as pq

    p = as_path(path, "path", exists=True, kind="parquet file")
    table = pq.read_table(p)
    raw = (table.schema.metadata or {}).get(b"handdyn.graspset")
    if raw is None:
        raise InputError(f"path: {path} is not a GraspSet written by GraspSet.to_parquet (no handdyn metadata)")
    info = json.loads(raw)
    n = table.num_rows
    arrays: dict[str, Any] = {}
    for f in ARRAY_FIELDS:
        col = table.column(f)
        tail = tuple(info["shapes"][f])
        if tail:
            a = np.array(col.to_pylist(), dtype=float).reshape((n, *tail)) if n else np.zeros((0, *tail))
        else:
            a = col.to_numpy(zero_copy_only=False)
        arrays[f] = a
    arrays["is_force_closure"] = arrays["is_force_closure"].astype(bool)
    arrays["seed"] = arrays["seed"].astype(np.int64)
    return GraspSet(**arrays, **info["meta"])


def __dir__() -> list[str]:
    return list(__all__)

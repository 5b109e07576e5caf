"""Shapes of the scene's objects, as :mod:`handdyn.shapes` solids (volumes, inertias, closest points, meshes through
trimesh), and their contact frames through :func:`handdyn.contact_frame`.

Contact frames follow handdyn's convention (MLS ch. 5): the z axis is the inward normal (planar: the y axis), the
first tangent axis the scene's ``x_axis`` or, by default, the next object axis in cyclic order for box faces (as
:class:`handdyn.mujoco.BoxFingertips`), the eastward direction on a sphere and the cylinder's axis on its side.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .. import shapes as hs
from .._validation import FloatArray
from ..errors import HanddynError
from ..grasp import contact_frame as _frame
from ._errors import SceneError

__all__ = ["Shape", "contact_frame", "pose_matrix", "rpy_matrix"]

_FACES = {"+x": (0, 1.0), "-x": (0, -1.0), "+y": (1, 1.0), "-y": (1, -1.0), "+z": (2, 1.0), "-z": (2, -1.0)}


def rpy_matrix(rpy: Any) -> FloatArray:
    """R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = (float(v) for v in rpy)
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    Rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    Ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    Rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    return Rz @ Ry @ Rx


def pose_matrix(pose: Any) -> FloatArray:
    """The 4×4 pose of a :class:`Pose` (``xyz``, ``rpy``)."""
    g = np.eye(4)
    g[:3, :3] = rpy_matrix(pose.rpy)
    g[:3, 3] = pose.xyz
    return g


class Shape:
    """An object's shape: ``kind`` box, sphere, cylinder or mesh, centred on the object frame (a mesh on its centre
    of mass), with ``solid`` the :mod:`handdyn.shapes` solid that answers its queries."""

    def __init__(self, spec: Any, planar: bool, base: Path, file: str) -> None:
        self.kind: str = spec.shape
        self.planar = planar
        self.size = np.array(spec.size, dtype=float) if self.kind == "box" else np.zeros(3)
        self.radius = float(getattr(spec, "radius", 0.0))
        self.height = float(getattr(spec, "height", 0.0))
        if planar and self.kind not in ("box", "sphere"):
            raise SceneError(file, "object.shape", "'box' or 'sphere' in a planar scene", repr(self.kind))
        self.solid: hs.Shape
        if self.kind == "box":
            self.solid = hs.Box(self.size)
        elif self.kind == "sphere":
            self.solid = hs.Sphere(self.radius)
        elif self.kind == "cylinder":
            self.solid = hs.Cylinder(self.radius, self.height)
        else:
            self.solid = _mesh(base / spec.file, spec.scale, file)
        self.vertices = self.solid.vertices if isinstance(self.solid, hs.Mesh) else np.zeros((0, 3))
        self.faces = self.solid.faces if isinstance(self.solid, hs.Mesh) else np.zeros((0, 3), dtype=np.int64)
        # a planar box is a prism along z: its queries in the x-y plane never choose a ±z face
        self._query = self.solid
        if planar and self.kind == "box":
            self._query = hs.Box(np.array([*self.size[:2], 4 * self.size[:2].max()]))

    def volume(self) -> float:
        """m³ (planar scenes: of the 3D solid)."""
        return self.solid.volume

    def unit_inertia(self) -> FloatArray:
        """Rotational inertia per kilogram about the centre, object frame (3, 3)."""
        return self.solid.unit_inertia()

    def closest(self, p: FloatArray) -> tuple[FloatArray, FloatArray, float]:
        """The surface point nearest ``p`` (object frame), the inward normal there and the signed distance of p
        (positive outside)."""
        q, n = self._query.closest_point(p)
        return q, -n, float(self._query.signed_distance(p))

    @property
    def query(self) -> hs.Shape:
        """The solid that answers the scene's surface queries (a planar box's prism)."""
        return self._query


def _mesh(path: Path, scale: float, file: str) -> hs.Mesh:
    """The OBJ (or any trimesh-readable) mesh, watertight, recentred on its centre of mass."""
    if not path.is_file():
        raise SceneError(file, "object.file", "an existing OBJ mesh file", f"{str(path)!r} (not found)")
    try:
        return hs.Mesh.from_file(path, scale=scale)
    except HanddynError as exc:
        raise SceneError(file, "object.file", "a closed (watertight) triangle mesh with outward faces",
                         str(exc)) from None


def contact_frame(p: FloatArray, n_in: FloatArray, x_axis: FloatArray | None, default_x: FloatArray,
                  file: str, field: str) -> FloatArray:
    """The 4×4 contact frame at p with z = the inward normal, x = ``x_axis`` (or ``default_x``, or where that is
    along the normal :func:`handdyn.contact_frame`'s default) made orthogonal."""
    if x_axis is not None:
        try:
            return _frame(p, n_in, x_axis)
        except HanddynError:
            raise SceneError(file, f"{field}.x_axis", "a direction not along the contact normal",
                             str(list(np.asarray(x_axis, dtype=float)))) from None
    z = n_in / np.linalg.norm(n_in)
    along = np.linalg.norm(default_x - (default_x @ z) * z) < 1e-9
    return _frame(p, n_in, None if along else default_x)

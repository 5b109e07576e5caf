"""Shapes of the scene's objects: volumes, solid inertias, surface points and frames, closest points, OBJ meshes.

Contact frames follow handdyn's convention (MLS ch. 5): the z axis is the inward normal (planar: the y axis), the
first tangent axis the scene's ``x_axis`` or, by default, the next object axis in cyclic order for box faces (as
:class:`handdyn.mujoco.BoxFingertips`), the eastward direction on a sphere and the cylinder's axis on its side.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .._validation import FloatArray
from ._errors import SceneError

__all__ = ["Shape", "contact_frame", "pose_matrix", "read_obj", "rpy_matrix"]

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


def read_obj(path: Path, scale: float, file: str, field: str) -> tuple[FloatArray, np.ndarray]:
    """Vertices (V, 3) and triangles (F, 3) of a Wavefront OBJ file (polygons fanned into triangles)."""
    if not path.is_file():
        raise SceneError(file, field, "an existing OBJ mesh file", f"{str(path)!r} (not found)")
    verts, faces = [], []
    for line in path.read_text(errors="replace").splitlines():
        parts = line.split()
        try:
            if parts and parts[0] == "v":
                verts.append([float(v) for v in parts[1:4]])
            elif parts and parts[0] == "f":
                idx = [int(p.split("/")[0]) for p in parts[1:]]
                idx = [i - 1 if i > 0 else len(verts) + i for i in idx]
                faces += [[idx[0], idx[j], idx[j + 1]] for j in range(1, len(idx) - 1)]
        except ValueError:
            raise SceneError(file, field, "an OBJ file of 'v x y z' and 'f i j k' lines", repr(line)) from None
    V, F = np.array(verts, dtype=float).reshape(-1, 3) * scale, np.array(faces, dtype=np.int64).reshape(-1, 3)
    if len(F) < 4 or F.min() < 0 or F.max() >= len(V):
        raise SceneError(file, field, "a closed triangle mesh (at least 4 faces, valid vertex indices)",
                         f"{len(V)} vertices, {len(F)} faces")
    return V, F


class Shape:
    """An object's shape: ``kind`` box, sphere, cylinder or mesh, centred on the object frame."""

    def __init__(self, spec: Any, planar: bool, base: Path, file: str) -> None:
        self.kind: str = spec.shape
        self.planar = planar
        self.size = np.array(spec.size, dtype=float) if self.kind == "box" else np.zeros(3)
        self.radius = float(getattr(spec, "radius", 0.0))
        self.height = float(getattr(spec, "height", 0.0))
        self.vertices, self.faces = np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)
        if self.kind == "mesh":
            self.vertices, self.faces = read_obj(base / spec.file, spec.scale, file, "object.file")
        if planar and self.kind not in ("box", "sphere"):
            raise SceneError(file, "object.shape", "'box' or 'sphere' in a planar scene", repr(self.kind))

    # ------------------------------------------------------------------ mass properties
    def _mesh_integrals(self) -> tuple[float, FloatArray, FloatArray]:
        """Volume, centroid and second moments ∫ x xᵀ dV of the closed mesh (signed tetrahedra)."""
        a, b, c = (self.vertices[self.faces[:, i]] for i in range(3))
        vol = np.einsum("ij,ij->i", a, np.cross(b, c)) / 6.0
        V = float(vol.sum())
        com = (vol[:, None] * (a + b + c) / 4.0).sum(axis=0) / V if V else np.zeros(3)
        S = np.zeros((3, 3))
        for w, x, y, z in zip(vol, a, b, c):
            s = x + y + z
            S += w / 20.0 * (np.outer(x, x) + np.outer(y, y) + np.outer(z, z) + np.outer(s, s))
        return V, com, S

    def volume(self) -> float:
        """m³ (planar scenes: of the 3D solid)."""
        if self.kind == "box":
            return float(np.prod(self.size))
        if self.kind == "sphere":
            return 4.0 / 3.0 * np.pi * self.radius**3
        if self.kind == "cylinder":
            return np.pi * self.radius**2 * self.height
        return self._mesh_integrals()[0]

    def unit_inertia(self) -> FloatArray:
        """Rotational inertia per kilogram about the centre, object frame (3, 3)."""
        if self.kind == "box":
            a, b, c = self.size
            return np.diag([b * b + c * c, a * a + c * c, a * a + b * b]) / 12.0
        if self.kind == "sphere":
            return 0.4 * self.radius**2 * np.eye(3)
        if self.kind == "cylinder":
            r, h = self.radius, self.height
            return np.diag([(3 * r * r + h * h) / 12.0, (3 * r * r + h * h) / 12.0, r * r / 2.0])
        V, com, S = self._mesh_integrals()
        S = S / V - np.outer(com, com)
        return np.trace(S) * np.eye(3) - S

    def mesh_centroid(self) -> FloatArray:
        return self._mesh_integrals()[1]

    # ------------------------------------------------------------------ surface
    def closest(self, p: FloatArray) -> tuple[FloatArray, FloatArray, float]:
        """The surface point nearest ``p`` (object frame), the inward normal there and the signed distance of p
        (positive outside)."""
        if self.kind == "sphere":
            r = np.linalg.norm(p)
            u = p / r if r > 1e-12 else np.array([1.0, 0.0, 0.0])
            return self.radius * u, -u, float(r - self.radius)
        if self.kind == "box":
            half = self.size / 2
            if self.planar:
                half = np.array([half[0], half[1], np.inf])
            q = np.abs(p) - half
            if np.all(q < 0):  # inside: the nearest face
                a = int(np.argmax(q))
                s = np.sign(p[a]) or 1.0
                c = p.copy()
                c[a] = s * half[a]
                n = np.zeros(3)
                n[a] = -s
                return c, n, float(q[a])
            c = np.clip(p, -half, half)
            d = p - c
            return c, -d / np.linalg.norm(d), float(np.linalg.norm(d))
        if self.kind == "cylinder":
            r, h = np.hypot(p[0], p[1]), self.height / 2
            u = np.array([p[0], p[1], 0.0]) / r if r > 1e-12 else np.array([1.0, 0.0, 0.0])
            side = r - self.radius
            cap = abs(p[2]) - h
            if side >= cap:
                return self.radius * u + np.array([0.0, 0.0, np.clip(p[2], -h, h)]), -u, float(side)
            c = np.array([p[0], p[1], np.sign(p[2]) * h]) if r <= self.radius else np.append(
                self.radius * u[:2], np.sign(p[2]) * h)
            return c, np.array([0.0, 0.0, -np.sign(p[2]) or -1.0]), float(cap)
        return self._closest_mesh(p)

    def _closest_mesh(self, p: FloatArray) -> tuple[FloatArray, FloatArray, float]:
        a, b, c = (self.vertices[self.faces[:, i]] for i in range(3))
        n = np.cross(b - a, c - a)
        area = np.linalg.norm(n, axis=1)
        n = n / np.where(area > 0, area, 1.0)[:, None]
        best = (np.inf, p, n[0])
        for j in range(len(self.faces)):
            q = _closest_on_triangle(p, a[j], b[j], c[j])
            d = float(np.linalg.norm(p - q))
            if d < best[0]:
                best = (d, q, n[j])
        d, q, nj = best
        return q, -nj, d if (p - q) @ nj >= 0 else -d


def _closest_on_triangle(p: FloatArray, a: FloatArray, b: FloatArray, c: FloatArray) -> FloatArray:
    """Nearest point of triangle abc to p (Ericson, Real-Time Collision Detection, 5.1.5)."""
    ab, ac, ap = b - a, c - a, p - a
    d1, d2 = ab @ ap, ac @ ap
    if d1 <= 0 and d2 <= 0:
        return a
    bp = p - b
    d3, d4 = ab @ bp, ac @ bp
    if d3 >= 0 and d4 <= d3:
        return b
    vc = d1 * d4 - d3 * d2
    if vc <= 0 and d1 >= 0 and d3 <= 0:
        return a + d1 / (d1 - d3) * ab
    cp = p - c
    d5, d6 = ab @ cp, ac @ cp
    if d6 >= 0 and d5 <= d6:
        return c
    vb = d5 * d2 - d1 * d6
    if vb <= 0 and d2 >= 0 and d6 <= 0:
        return a + d2 / (d2 - d6) * ac
    va = d3 * d6 - d5 * d4
    if va <= 0 and (d4 - d3) >= 0 and (d5 - d6) >= 0:
        return b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b)
    den = 1.0 / (va + vb + vc)
    return a + ab * vb * den + ac * vc * den


def contact_frame(p: FloatArray, n_in: FloatArray, x_axis: FloatArray | None, default_x: FloatArray,
                  file: str, field: str) -> FloatArray:
    """The 4×4 contact frame at p with z = the inward normal, x = ``x_axis`` (or ``default_x``) made orthogonal."""
    z = n_in / np.linalg.norm(n_in)
    x0 = default_x if x_axis is None else np.asarray(x_axis, dtype=float)
    x = x0 - (x0 @ z) * z
    if np.linalg.norm(x) < 1e-9:
        if x_axis is not None:
            raise SceneError(file, f"{field}.x_axis", "a direction not along the contact normal", str(list(x0)))
        ref = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        x = ref - (ref @ z) * z
    x /= np.linalg.norm(x)
    g = np.eye(4)
    g[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    g[:3, 3] = p
    return g

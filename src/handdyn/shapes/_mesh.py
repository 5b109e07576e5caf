"""Closed triangle meshes through trimesh: loading, closest points, signed distance, normals, watertightness and
mass properties (trimesh is imported on first use, not by ``import handdyn``)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array, as_path, check_finite
from ..errors import InputError
from ._base import ClosestPoint, Shape, SurfaceSample, as_points, positive

__all__ = ["Mesh", "closest_on_triangles"]


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a)
    a.setflags(write=False)
    return a


def _check_closed(tm: Any, what: str) -> None:
    """Reject what cannot bound a solid, naming the defect."""
    if len(tm.faces) < 4:
        raise InputError(f"{what}: expected a closed triangle mesh (at least 4 faces), got {len(tm.faces)} faces")
    if not tm.is_watertight:
        edges = len(tm.edges_unique) if hasattr(tm, "edges_unique") else 0
        raise InputError(
            f"{what}: expected a watertight mesh (every edge shared by exactly two faces), got an open or "
            f"non-manifold mesh ({len(tm.vertices)} vertices, {len(tm.faces)} faces, {edges} edges): a solid's "
            "volume, inside and inertia are undefined; close the holes (e.g. trimesh's fill_holes) first"
        )
    if not tm.is_winding_consistent:
        raise InputError(f"{what}: expected consistently wound faces, got a mesh whose neighbouring faces disagree")
    if not tm.volume > 0:
        raise InputError(f"{what}: expected outward-wound faces (positive volume), got a volume of {tm.volume:.6g} m³;"
                         " invert the faces")


def _safe_div(num: FloatArray, den: FloatArray) -> FloatArray:
    return num / np.where(den != 0, den, 1.0)


def closest_on_triangles(p: FloatArray, a: FloatArray, b: FloatArray, c: FloatArray) -> FloatArray:
    """The point of each triangle (a, b, c) nearest p, all (M, 3): Ericson, *Real-Time Collision Detection*
    (2005), §5.1.5, by Voronoi regions, vectorised and without tolerances (trimesh's version compares products of
    dot products, m⁴, with an absolute 1e-12 and so snaps points within about 1 % of an edge onto it for
    centimetre-sized faces)."""
    ab, ac = b - a, c - a
    dot = lambda u, v: np.einsum("ij,ij->i", u, v)  # noqa: E731
    ap, bp, cp = p - a, p - b, p - c
    d1, d2, d3, d4, d5, d6 = dot(ab, ap), dot(ac, ap), dot(ab, bp), dot(ac, bp), dot(ab, cp), dot(ac, cp)
    va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2
    den = va + vb + vc
    v_in, w_in = _safe_div(vb, den)[:, None], _safe_div(vc, den)[:, None]
    w_bc = _safe_div(d4 - d3, (d4 - d3) + (d5 - d6))[:, None]
    cond = [(d1 <= 0) & (d2 <= 0), (d3 >= 0) & (d4 <= d3), (vc <= 0) & (d1 >= 0) & (d3 <= 0),
            (d6 >= 0) & (d5 <= d6), (vb <= 0) & (d2 >= 0) & (d6 <= 0),
            (va <= 0) & ((d4 - d3) >= 0) & ((d5 - d6) >= 0)]
    choice = [a, b, a + _safe_div(d1, d1 - d3)[:, None] * ab, c, a + _safe_div(d2, d2 - d6)[:, None] * ac,
              b + w_bc * (c - b)]
    return np.select([k[:, None] for k in cond], choice, default=a + v_in * ab + w_in * ac)


def _interior(p: FloatArray, a: FloatArray, b: FloatArray, c: FloatArray) -> np.ndarray:
    """Whether the nearest point of each triangle to p lies strictly inside it (not on an edge or a vertex): the
    barycentric coordinates of p's projection are all positive."""
    ab, ac, ap = b - a, c - a, p - a
    dot = lambda u, v: np.einsum("ij,ij->i", u, v)  # noqa: E731
    d00, d01, d11, d20, d21 = dot(ab, ab), dot(ab, ac), dot(ac, ac), dot(ap, ab), dot(ap, ac)
    den = d00 * d11 - d01 * d01
    v = _safe_div(d11 * d20 - d01 * d21, den)
    w = _safe_div(d00 * d21 - d01 * d20, den)
    return (den > 0) & (v > 0) & (w > 0) & (v + w < 1)


@dataclass(frozen=True, eq=False, init=False)
class Mesh(Shape):
    r"""A solid bounded by a closed (watertight) triangle mesh, its object frame at the centre of mass.

    The vertices are translated so that the centre of mass of the uniform solid is the origin; the axes are those
    of the input (not the principal axes: :meth:`unit_inertia` is then a full 3×3 matrix). ``offset`` is the centre
    of mass in the input coordinates: an input point x is ``x - offset`` in the object frame.

    Parameters
    ----------
    vertices : array-like, shape (V, 3)
        Metres.
    faces : array-like of int, shape (F, 3)
        Counter-clockwise seen from outside (outward normals).
    name : str, optional

    Raises
    ------
    InputError
        For a mesh that is not watertight, not consistently wound or wound inward (negative volume).

    Notes
    -----
    Queries go to trimesh (its R-tree for the candidate faces; the closest point of each candidate face is computed
    exactly, see ``closest_on_triangles``; the sign from the nearest face where the nearest point is inside
    one, else ``Trimesh.contains``); the outward
    normal at a query point off the surface is the unit vector from the closest point to it (inside: from it to the
    closest point), which is the gradient of the signed distance; on the surface it is the normal of the nearest
    face.
    """

    vertices: FloatArray
    faces: np.ndarray
    offset: FloatArray
    name: str
    kind: str = field(default="mesh", init=False, repr=False)
    _tm: Any = field(repr=False)

    def __init__(self, vertices: ArrayLike, faces: ArrayLike, *, name: str = "") -> None:
        import trimesh

        V = as_array(vertices, "vertices", (None, 3), batch=False)
        check_finite(V, "vertices")
        F = np.asarray(faces)
        if F.ndim != 2 or F.shape[1:] != (3,) or not np.issubdtype(F.dtype, np.integer):
            raise InputError(f"faces: expected an integer array of shape (F, 3), got {F.dtype} {F.shape}")
        if F.size and (F.min() < 0 or F.max() >= len(V)):
            raise InputError(f"faces: expected vertex indices in [0, {len(V) - 1}], got [{F.min()}, {F.max()}]")
        tm = trimesh.Trimesh(vertices=V, faces=F, process=True)
        _check_closed(tm, "faces" if not name else f"mesh {name!r}")
        com = np.array(tm.center_mass, dtype=float)
        tm.apply_translation(-com)
        object.__setattr__(self, "vertices", _readonly(tm.vertices))
        object.__setattr__(self, "faces", _readonly(tm.faces))
        object.__setattr__(self, "offset", _readonly(com))
        object.__setattr__(self, "name", str(name))
        object.__setattr__(self, "_tm", tm)

    @classmethod
    def from_file(cls, path: str | Path, *, scale: float = 1.0, name: str | None = None) -> Mesh:
        """A mesh from a file trimesh reads (OBJ, STL, PLY, OFF, glTF…), vertices times ``scale`` (0.001 for mm).

        Several bodies in one file are merged into one mesh, which must be watertight.
        """
        import trimesh

        p = as_path(path, "path")
        if not p.is_file():
            raise InputError(f"path: expected an existing mesh file, got {str(p)!r} (not found)")
        s = positive(scale, "scale")
        try:
            tm = trimesh.load(p, force="mesh", process=True)
        except Exception as exc:  # trimesh raises many kinds for unreadable files
            raise InputError(f"path: expected a mesh file trimesh can read, got {str(p)!r} "
                             f"({type(exc).__name__}: {exc})") from None
        if not isinstance(tm, trimesh.Trimesh) or len(tm.faces) == 0:
            raise InputError(f"path: expected a triangle mesh, got {str(p)!r} with no faces")
        return cls(np.asarray(tm.vertices) * s, np.asarray(tm.faces), name=p.stem if name is None else name)

    @classmethod
    def from_trimesh(cls, mesh: Any, *, name: str = "") -> Mesh:
        """A mesh from a ``trimesh.Trimesh`` (copied; recentred on its centre of mass)."""
        if not (hasattr(mesh, "vertices") and hasattr(mesh, "faces")):
            raise InputError(f"mesh: expected a trimesh.Trimesh (with vertices and faces), got {type(mesh).__name__}")
        return cls(np.asarray(mesh.vertices), np.asarray(mesh.faces), name=name)

    # ------------------------------------------------------------------ queries
    def _query(self, p: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray, tuple[int, ...]]:
        """Closest points (P, 3), signed distances (P,), outward normals (P, 3) and the batch shape."""
        pts = as_points(p)
        batch = pts.shape[:-1]
        flat = pts.reshape(-1, 3)
        if len(flat) == 0:
            return np.zeros((0, 3)), np.zeros(0), np.zeros((0, 3)), batch
        q, dist, tri = self._closest(flat)
        tol = 1e-12 * max(1.0, self.bounding_radius)  # m: closer than this, a point is on the surface
        off = dist > tol
        # the sign: a point whose nearest point is inside a face is on that face's side (exact for a closed mesh);
        # only nearest points on edges and vertices go to trimesh's ray test
        t = self._tm.triangles[tri]
        face = _interior(flat, t[:, 0], t[:, 1], t[:, 2])
        inside = face & (np.einsum("ij,ij->i", flat - q, self._tm.face_normals[tri]) < 0)
        ray = off & ~face
        if np.any(ray):
            inside[ray] = self._tm.contains(flat[ray])
        sd = np.where(inside, -dist, dist)
        d = flat - q
        n = np.where(off[:, None], d / np.where(off, sd, 1.0)[:, None], self._tm.face_normals[tri])
        return q, sd, n, batch

    def _closest(self, flat: FloatArray) -> tuple[FloatArray, FloatArray, np.ndarray]:
        """Closest points (P, 3), distances (P,) and faces (P,): trimesh's candidate faces (an R-tree of the face
        boxes around each point's nearest vertex), each tested exactly."""
        import trimesh

        cands = trimesh.proximity.nearby_faces(self._tm, flat)
        qi = np.repeat(np.arange(len(flat)), [len(c) for c in cands])
        fi = np.concatenate(cands).astype(np.int64)
        t = self._tm.triangles[fi]
        c = closest_on_triangles(flat[qi], t[:, 0], t[:, 1], t[:, 2])
        d2 = np.einsum("ij,ij->i", c - flat[qi], c - flat[qi])
        order = np.lexsort((d2, qi))  # by query, then by distance: the first of each query is its nearest
        first = order[np.searchsorted(qi[order], np.arange(len(flat)))]
        return c[first], np.sqrt(d2[first]), fi[first]

    def signed_distance(self, p: ArrayLike) -> FloatArray:
        _, sd, _, batch = self._query(p)
        return sd.reshape(batch)

    def closest_point(self, p: ArrayLike) -> ClosestPoint:
        q, _, n, batch = self._query(p)
        return ClosestPoint(q.reshape((*batch, 3)), n.reshape((*batch, 3)))

    def _sample(self, n: int, rng: np.random.Generator) -> SurfaceSample:
        tri = rng.choice(len(self.faces), size=n, p=self._tm.area_faces / self._tm.area)
        a, b = rng.uniform(size=(2, n))
        flip = a + b > 1  # fold the unit square onto the triangle: uniform barycentric coordinates
        a, b = np.where(flip, 1 - a, a), np.where(flip, 1 - b, b)
        t = self._tm.triangles[tri]
        pts = t[:, 0] + a[:, None] * (t[:, 1] - t[:, 0]) + b[:, None] * (t[:, 2] - t[:, 0])
        return SurfaceSample(pts, np.array(self._tm.face_normals[tri], dtype=float))

    # ------------------------------------------------------------------ solid
    @property
    def volume(self) -> float:
        return float(self._tm.volume)

    def unit_inertia(self) -> FloatArray:
        """trimesh's inertia of the uniform solid about its centre of mass, per kilogram."""
        return np.array(self._tm.moment_inertia, dtype=float) / float(self._tm.mass)

    @property
    def bounding_radius(self) -> float:
        return float(np.linalg.norm(self.vertices, axis=1).max())

    def to_trimesh(self) -> Any:
        """A copy of the mesh (object frame)."""
        return self._tm.copy()

    def geometry(self) -> dict[str, Any]:
        return {"shape": "mesh", "vertices": self.vertices.tolist(), "faces": self.faces.tolist()}

    def __repr__(self) -> str:
        label = f" {self.name!r}" if self.name else ""
        return f"<Mesh{label}: {len(self.vertices)} vertices, {len(self.faces)} faces, volume {self.volume:.4g} m³>"

r"""The primitive solids in closed form: sphere, box, cylinder and capsule, each centred on its centre of mass.

Axis conventions (the object frame *o*): a :class:`Box` has its edges along x, y, z with full lengths ``size``; a
:class:`Cylinder` and a :class:`Capsule` have their axis along z, symmetric about the x-y plane. The closed-form
inertias are the textbook ones (e.g. Meriam & Kraige, *Engineering Mechanics: Dynamics*, table D/4; the capsule's
by the parallel-axis theorem on its two hemispheres, whose centres of mass sit 3r/8 from their flat faces).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array, check_finite
from ..errors import InputError
from ._base import ClosestPoint, Shape, SurfaceSample, as_points, positive, sample_sphere_directions

__all__ = ["Box", "Capsule", "Cylinder", "Sphere"]

# A query point closer than _EPS × (the shape's size) to the surface counts as on it, and one that close to a centre,
# an axis or a segment takes the default direction: below it the direction of p − c is rounding noise.
_EPS = 1e-12
_X = np.array([1.0, 0.0, 0.0])


def _unit_or(d: FloatArray, fallback: FloatArray, tol: float) -> FloatArray:
    """d / |d| over the last axis; ``fallback`` where |d| <= tol."""
    r = np.linalg.norm(d, axis=-1, keepdims=True)
    return np.where(r > tol, d / np.where(r > tol, r, 1.0), fallback)


def _sign(x: FloatArray) -> FloatArray:
    """sign(x) with sign(0) = +1."""
    return np.where(x < 0, -1.0, 1.0)


def _trimesh() -> Any:
    import trimesh

    return trimesh


@dataclass(frozen=True)
class Sphere(Shape):
    r"""A solid ball of ``radius`` (m) centred on the object frame.

    At the centre (every direction ties) :meth:`closest_point` returns the point on +x.

    Examples
    --------
    >>> import handdyn as hd
    >>> s = hd.shapes.Sphere(0.05)
    >>> float(s.signed_distance([0.1, 0.0, 0.0])), s.closest_point([0.0, 0.2, 0.0]).normal.tolist()
    (0.05, [0.0, 1.0, 0.0])
    """

    radius: float
    kind: str = field(default="sphere", init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", positive(self.radius, "radius"))

    def signed_distance(self, p: ArrayLike) -> FloatArray:
        return np.linalg.norm(as_points(p), axis=-1) - self.radius

    def closest_point(self, p: ArrayLike) -> ClosestPoint:
        u = _unit_or(as_points(p), _X, _EPS * self.radius)
        return ClosestPoint(self.radius * u, u)

    def _sample(self, n: int, rng: np.random.Generator) -> SurfaceSample:
        u = sample_sphere_directions(rng, n)
        return SurfaceSample(self.radius * u, u)

    @property
    def volume(self) -> float:
        return 4.0 / 3.0 * np.pi * self.radius**3

    def unit_inertia(self) -> FloatArray:
        """:math:`\tfrac25 r^2 I`."""
        return 0.4 * self.radius**2 * np.eye(3)

    @property
    def bounding_radius(self) -> float:
        return self.radius

    def to_trimesh(self, subdivisions: int = 4) -> Any:
        """An icosphere with its vertices on the sphere (inscribed), ``subdivisions`` times refined."""
        return _trimesh().creation.icosphere(subdivisions=subdivisions, radius=self.radius)

    def geometry(self) -> dict[str, Any]:
        return {"shape": "sphere", "radius": self.radius}


@dataclass(frozen=True, eq=False)
class Box(Shape):
    r"""A solid box with full edge lengths ``size`` = (a, b, c) along x, y, z (m), centred on the object frame.

    Inside, the nearest face wins; ties between faces go to the lowest axis (x before y before z) and, at the
    centre plane of that axis, to its + face.

    Examples
    --------
    >>> import handdyn as hd
    >>> b = hd.shapes.Box([0.1, 0.2, 0.3])
    >>> float(b.signed_distance([0.0, 0.0, 0.0])), b.closest_point([0.2, 0.0, 0.0]).point.tolist()
    (-0.05, [0.05, 0.0, 0.0])
    """

    size: FloatArray
    kind: str = field(default="box", init=False, repr=False)

    def __post_init__(self) -> None:
        s = as_array(self.size, "size", (3,), batch=False)
        check_finite(s, "size")
        if np.any(s <= 0):
            raise InputError(f"size: expected 3 positive edge lengths (m), got {s.tolist()}")
        s = s.copy()
        s.setflags(write=False)
        object.__setattr__(self, "size", s)

    @property
    def half(self) -> FloatArray:
        """Half edge lengths (3,)."""
        return self.size / 2

    def signed_distance(self, p: ArrayLike) -> FloatArray:
        q = np.abs(as_points(p)) - self.half
        return np.linalg.norm(np.maximum(q, 0.0), axis=-1) + np.minimum(q.max(axis=-1), 0.0)

    def closest_point(self, p: ArrayLike) -> ClosestPoint:
        p = as_points(p)
        h = self.half
        q = np.abs(p) - h
        outside = np.any(q > 0, axis=-1, keepdims=True)
        a = np.argmax(q, axis=-1)  # the nearest face (the first of tied ones)
        e = np.eye(3)[a]
        s = _sign(np.take_along_axis(p, a[..., None], axis=-1))
        c_in = p * (1 - e) + e * s * h
        c_out = np.clip(p, -h, h)
        n_out = _unit_or(p - c_out, e * s, _EPS * self.bounding_radius)
        return ClosestPoint(np.where(outside, c_out, c_in), np.where(outside, n_out, e * s))

    def _sample(self, n: int, rng: np.random.Generator) -> SurfaceSample:
        h = self.half
        area = np.array([h[1] * h[2], h[0] * h[2], h[0] * h[1]])
        face = rng.choice(6, size=n, p=np.tile(area, 2) / (2 * area.sum()))  # faces 0-2 the +, 3-5 the − ones
        axis, s = face % 3, np.where(face < 3, 1.0, -1.0)
        pts = rng.uniform(-1.0, 1.0, (n, 3)) * h
        e = np.eye(3)[axis]
        pts = pts * (1 - e) + e * (s[:, None] * h)
        return SurfaceSample(pts, e * s[:, None])

    @property
    def volume(self) -> float:
        return float(np.prod(self.size))

    def unit_inertia(self) -> FloatArray:
        r""":math:`\tfrac1{12}\,\mathrm{diag}(b^2 + c^2,\ a^2 + c^2,\ a^2 + b^2)`."""
        a, b, c = self.size**2
        return np.diag([b + c, a + c, a + b]) / 12.0

    @property
    def bounding_radius(self) -> float:
        return float(np.linalg.norm(self.half))

    def to_trimesh(self) -> Any:
        """The box's 12 triangles (exact)."""
        return _trimesh().creation.box(extents=self.size)

    def geometry(self) -> dict[str, Any]:
        return {"shape": "box", "size": self.size.tolist()}


def _radial(p: FloatArray, tol: float) -> tuple[FloatArray, FloatArray]:
    """ρ = |(x, y)| (...) and the radial unit vector (..., 3) (+x on the axis)."""
    rho = np.hypot(p[..., 0], p[..., 1])
    return rho, _unit_or(p * np.array([1.0, 1.0, 0.0]), _X, tol)


@dataclass(frozen=True)
class Cylinder(Shape):
    r"""A solid cylinder of ``radius`` and ``height`` (m), axis along z, from z = −height/2 to +height/2.

    Inside, the nearest of the side and the caps wins (the side on a tie); on the axis the side point is on +x.

    Examples
    --------
    >>> import handdyn as hd
    >>> c = hd.shapes.Cylinder(0.05, 0.2)
    >>> float(c.signed_distance([0.0, 0.0, 0.0])), c.closest_point([0.0, 0.0, 0.3]).normal.tolist()
    (-0.05, [0.0, 0.0, 1.0])
    """

    radius: float
    height: float
    kind: str = field(default="cylinder", init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", positive(self.radius, "radius"))
        object.__setattr__(self, "height", positive(self.height, "height"))

    def signed_distance(self, p: ArrayLike) -> FloatArray:
        p = as_points(p)
        dr = np.hypot(p[..., 0], p[..., 1]) - self.radius
        dz = np.abs(p[..., 2]) - self.height / 2
        return np.minimum(np.maximum(dr, dz), 0.0) + np.hypot(np.maximum(dr, 0.0), np.maximum(dz, 0.0))

    def closest_point(self, p: ArrayLike) -> ClosestPoint:
        p = as_points(p)
        R, H = self.radius, self.height / 2
        tol = _EPS * self.bounding_radius
        rho, e = _radial(p, tol)
        dr, dz = rho - R, np.abs(p[..., 2]) - H
        ez = np.array([0.0, 0.0, 1.0])
        side = (dr >= dz)[..., None]
        c_side = e * R + ez * p[..., 2:3]
        sz = _sign(p[..., 2:3])
        c_cap = p * np.array([1.0, 1.0, 0.0]) + ez * sz * H
        c_in, n_in = np.where(side, c_side, c_cap), np.where(side, e, ez * sz)
        outside = ((dr > 0) | (dz > 0))[..., None]
        c_out = e * np.minimum(rho, R)[..., None] + ez * np.clip(p[..., 2], -H, H)[..., None]
        n_out = _unit_or(p - c_out, n_in, tol)
        return ClosestPoint(np.where(outside, c_out, c_in), np.where(outside, n_out, n_in))

    def _sample(self, n: int, rng: np.random.Generator) -> SurfaceSample:
        R, h = self.radius, self.height
        on_side = rng.uniform(size=n) < h / (h + R)  # side area 2πRh, caps 2πR²
        a = rng.uniform(0.0, 2 * np.pi, n)
        u = np.stack([np.cos(a), np.sin(a), np.zeros(n)], axis=-1)
        z = rng.uniform(-h / 2, h / 2, n)
        r = R * np.sqrt(rng.uniform(size=n))
        s = np.where(rng.uniform(size=n) < 0.5, 1.0, -1.0)
        side_p = R * u + np.outer(z, [0.0, 0.0, 1.0])
        cap_p = r[:, None] * u + np.outer(s * h / 2, [0.0, 0.0, 1.0])
        cap_n = np.outer(s, [0.0, 0.0, 1.0])
        m = on_side[:, None]
        return SurfaceSample(np.where(m, side_p, cap_p), np.where(m, u, cap_n))

    @property
    def volume(self) -> float:
        return np.pi * self.radius**2 * self.height

    def unit_inertia(self) -> FloatArray:
        r""":math:`\mathrm{diag}\big(\tfrac{3r^2 + h^2}{12},\ \tfrac{3r^2 + h^2}{12},\ \tfrac{r^2}2\big)`."""
        r2, h2 = self.radius**2, self.height**2
        return np.diag([(3 * r2 + h2) / 12.0, (3 * r2 + h2) / 12.0, r2 / 2.0])

    @property
    def bounding_radius(self) -> float:
        return float(np.hypot(self.radius, self.height / 2))

    def to_trimesh(self, sections: int = 128) -> Any:
        """A prism on a regular polygon of ``sections`` sides inscribed in the circle."""
        return _trimesh().creation.cylinder(radius=self.radius, height=self.height, sections=sections)

    def geometry(self) -> dict[str, Any]:
        return {"shape": "cylinder", "radius": self.radius, "height": self.height}


@dataclass(frozen=True)
class Capsule(Shape):
    r"""A capsule: the points within ``radius`` of the segment of length ``height`` on the z axis, from
    z = −height/2 to +height/2 (so its total length is height + 2 radius; MuJoCo's capsule ``size`` is
    (radius, height/2)).

    On the segment itself the closest point is on +x.

    Examples
    --------
    >>> import handdyn as hd
    >>> c = hd.shapes.Capsule(0.02, 0.1)
    >>> float(c.signed_distance([0.0, 0.0, 0.1])), c.closest_point([0.0, 0.0, 0.1]).point.tolist()
    (0.03, [0.0, 0.0, 0.07])
    """

    radius: float
    height: float
    kind: str = field(default="capsule", init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", positive(self.radius, "radius"))
        object.__setattr__(self, "height", positive(self.height, "height"))

    def _axis_point(self, p: FloatArray) -> FloatArray:
        H = self.height / 2
        return np.clip(p[..., 2:3], -H, H) * np.array([0.0, 0.0, 1.0])

    def signed_distance(self, p: ArrayLike) -> FloatArray:
        p = as_points(p)
        return np.linalg.norm(p - self._axis_point(p), axis=-1) - self.radius

    def closest_point(self, p: ArrayLike) -> ClosestPoint:
        p = as_points(p)
        c = self._axis_point(p)
        u = _unit_or(p - c, _X, _EPS * self.bounding_radius)
        return ClosestPoint(c + self.radius * u, u)

    def _sample(self, n: int, rng: np.random.Generator) -> SurfaceSample:
        R, h = self.radius, self.height
        on_side = rng.uniform(size=n) < h / (h + 2 * R)  # side 2πRh, the two hemispheres 4πR²
        a = rng.uniform(0.0, 2 * np.pi, n)
        u_side = np.stack([np.cos(a), np.sin(a), np.zeros(n)], axis=-1)
        z = rng.uniform(-h / 2, h / 2, n)
        u_cap = sample_sphere_directions(rng, n)
        c_cap = np.outer(_sign(u_cap[:, 2]) * h / 2, [0.0, 0.0, 1.0])
        m = on_side[:, None]
        u = np.where(m, u_side, u_cap)
        c = np.where(m, np.outer(z, [0.0, 0.0, 1.0]), c_cap)
        return SurfaceSample(c + R * u, u)

    @property
    def volume(self) -> float:
        return np.pi * self.radius**2 * (self.height + 4.0 / 3.0 * self.radius)

    def unit_inertia(self) -> FloatArray:
        r"""Cylinder (mass :math:`m_c`) plus two hemispheres (together :math:`m_s`):
        :math:`I_{zz} = m_c r^2/2 + 2 m_s r^2/5`,
        :math:`I_{xx} = m_c (h^2/12 + r^2/4) + m_s (2r^2/5 + h^2/4 + 3hr/8)`, per unit mass."""
        r, h = self.radius, self.height
        mc, ms = np.pi * r**2 * h, 4.0 / 3.0 * np.pi * r**3
        Izz = mc * r**2 / 2 + ms * 2 * r**2 / 5
        Ixx = mc * (h**2 / 12 + r**2 / 4) + ms * (2 * r**2 / 5 + h**2 / 4 + 3 * h * r / 8)
        return np.diag([Ixx, Ixx, Izz]) / (mc + ms)

    @property
    def bounding_radius(self) -> float:
        return self.height / 2 + self.radius

    def to_trimesh(self, count: int = 64) -> Any:
        """trimesh's capsule with ``count`` segments around and along its hemispheres (vertices on the surface)."""
        return _trimesh().creation.capsule(height=self.height, radius=self.radius, count=[count, count])

    def geometry(self) -> dict[str, Any]:
        return {"shape": "capsule", "radius": self.radius, "height": self.height}

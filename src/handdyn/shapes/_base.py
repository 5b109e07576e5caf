"""What every shape has: the queries (signed distance, closest point with its outward normal, surface samples),
the mass properties from density or mass, and the argument checks they share."""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array, check_finite
from ..chains import RigidBody
from ..errors import InputError

__all__ = ["ClosestPoint", "Shape", "SurfaceSample", "as_points", "positive"]


class ClosestPoint(NamedTuple):
    """The result of :meth:`Shape.closest_point`: ``point`` (..., 3) on the surface and ``normal`` (..., 3), the unit
    outward normal there (the gradient of the signed distance at the query point)."""

    point: FloatArray
    normal: FloatArray


class SurfaceSample(NamedTuple):
    """The result of :meth:`Shape.sample_surface`: ``points`` (n, 3) on the surface, ``normals`` (n, 3) the unit
    outward normals there."""

    points: FloatArray
    normals: FloatArray


def positive(value: Any, name: str) -> float:
    """A finite float > 0, or an InputError naming ``name`` (text such as ``"0.03"``, bool and complex refused:
    ``float()`` alone would take the text)."""
    if isinstance(value, (str, bytes, bool, np.bool_)) or np.iscomplexobj(value):
        raise InputError(f"{name}: expected a positive number (m), got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name}: expected a positive number (m), got {value!r}") from None
    if not np.isfinite(v) or v <= 0:
        raise InputError(f"{name}: expected a positive number (m), got {value!r}")
    return v


def as_points(p: ArrayLike, name: str = "p") -> FloatArray:
    """Query points (..., 3), finite."""
    a = as_array(p, name, (3,))
    check_finite(a, name)
    return a


def _rng_samples(n: Any, seed: Any) -> tuple[int, np.random.Generator]:
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 0:
        raise InputError(f"n: expected a number of samples >= 0, got {n!r}")
    return int(n), np.random.default_rng(seed)


class Shape:
    r"""Base class of the object shapes. The object frame *o* is at the centre of mass (uniform density); every
    query takes and returns coordinates in *o*, batched over leading axes.

    Subclasses define :meth:`signed_distance`, :meth:`closest_point`, :meth:`sample_surface`, :attr:`volume`,
    :meth:`unit_inertia`, :attr:`bounding_radius` and :meth:`to_trimesh`.
    """

    kind: str = "shape"

    # ------------------------------------------------------------------ geometry (subclasses)
    def signed_distance(self, p: ArrayLike) -> FloatArray:
        """Signed distance (m) of points ``p`` (..., 3) to the surface: negative inside, shape (...)."""
        raise NotImplementedError

    def closest_point(self, p: ArrayLike) -> ClosestPoint:
        """The surface point nearest ``p`` (..., 3) and the unit outward normal there.

        For every p, ``p - point == signed_distance(p) * normal`` (the normal is the gradient of the signed
        distance); on ties (the centre of a sphere, the medial axis of a box) a documented deterministic choice.
        """
        raise NotImplementedError

    def _sample(self, n: int, rng: np.random.Generator) -> SurfaceSample:
        raise NotImplementedError

    @property
    def volume(self) -> float:
        """m³."""
        raise NotImplementedError

    def unit_inertia(self) -> FloatArray:
        """Rotational inertia per kilogram about the centre of mass, in *o* (3, 3), m²."""
        raise NotImplementedError

    @property
    def bounding_radius(self) -> float:
        """The largest distance of a surface point from the centre of mass (m)."""
        raise NotImplementedError

    def to_trimesh(self) -> Any:
        """The shape as a ``trimesh.Trimesh`` (a tessellation for the primitives, whose resolution is a keyword
        argument), in *o*."""
        raise NotImplementedError

    # ------------------------------------------------------------------ shared
    def normal(self, p: ArrayLike) -> FloatArray:
        """The unit outward normal at the surface point nearest ``p`` (..., 3)."""
        return self.closest_point(p).normal

    def contains(self, p: ArrayLike) -> np.ndarray:
        """Whether points ``p`` (..., 3) are strictly inside, bool (...)."""
        return self.signed_distance(p) < 0

    def sample_surface(self, n: int, seed: Any = None) -> SurfaceSample:
        """``n`` points uniformly distributed over the surface area, with their unit outward normals.

        Parameters
        ----------
        n : int
        seed : int or numpy Generator, optional
            The same seed gives the same points.

        Returns
        -------
        SurfaceSample
            ``points`` (n, 3) and ``normals`` (n, 3).
        """
        k, rng = _rng_samples(n, seed)
        return self._sample(k, rng)

    def inertia(self, density: float) -> FloatArray:
        """Rotational inertia (3, 3) about the centre of mass of the solid of uniform ``density`` (kg/m³)."""
        return positive(density, "density") * self.volume * self.unit_inertia()

    def mass_properties(self, *, density: float | None = None, mass: float | None = None, name: str = "object"
                        ) -> RigidBody:
        """The solid as a :class:`handdyn.RigidBody` of uniform density: give exactly one of ``density`` (kg/m³)
        and ``mass`` (kg).

        Its frame is the object frame *o* (at the centre of mass): ``mass_properties(mass=m).inertia`` is
        ``m * unit_inertia()``.
        """
        if (density is None) == (mass is None):
            raise InputError(f"density, mass: give exactly one, got density={density!r} and mass={mass!r}")
        m = positive(density, "density") * self.volume if mass is None else positive(mass, "mass")
        return RigidBody(m, m * self.unit_inertia(), name=name)

    def geometry(self) -> dict[str, Any]:
        """The shape's parameters as plain data (JSON-ready), with ``shape`` its kind."""
        raise NotImplementedError


def sample_sphere_directions(rng: np.random.Generator, n: int) -> FloatArray:
    """n unit vectors uniform on the sphere (normalised Gaussians, Muller 1959)."""
    u = rng.standard_normal((n, 3))
    r = np.linalg.norm(u, axis=1, keepdims=True)
    return u / np.where(r > 0, r, 1.0)

"""Objects with geometry: the solids a hand grasps (sphere, box, cylinder, capsule, closed triangle meshes), each
with its object frame at the centre of mass.

Every shape answers, in its object frame *o* and batched over leading axes: ``signed_distance(p)`` (negative
inside), ``closest_point(p)`` (the surface point and the unit outward normal there), ``sample_surface(n, seed)``
(points uniform over the area, with normals); and, as a solid of uniform density, ``volume``, ``unit_inertia()``,
``inertia(density)`` and ``mass_properties(density=... | mass=...)`` (a :class:`handdyn.RigidBody`). The primitives
are closed forms; :class:`Mesh` goes through trimesh (imported on first use) and must be watertight.
The contact frame of a point on a surface is :func:`handdyn.grasp.contact_frame` (z = the inward normal, the
negated outward normal these shapes return).
"""

from ._base import ClosestPoint, Shape, SurfaceSample
from ._mesh import Mesh
from ._primitives import Box, Capsule, Cylinder, Sphere

__all__ = ["Box", "Capsule", "ClosestPoint", "Cylinder", "Mesh", "Shape", "Sphere", "SurfaceSample"]


def __dir__() -> list[str]:  # dir() lists the API, not the imports
    return sorted(__all__)

"""Triangle meshes: loading (a shipped OBJ and generated meshes, no downloads), recentring on the centre of mass,
queries against the closed forms of the same solids, mass properties, and the rejection of open meshes."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import handdyn as hd
from handdyn.shapes import Box, Mesh, Sphere

from ..conftest import BATCH_SHAPES

L_BLOCK = Path(__file__).parent / "data" / "l_block.obj"


def _l_block_reference() -> tuple[float, np.ndarray, np.ndarray]:
    """Volume, centre of mass and inertia per kg of the L (2×1×1 cm plus 1×1×1 cm boxes), by the parallel-axis
    theorem on two boxes (MLS (4.26) for the shift)."""
    parts = [((0.02, 0.01, 0.01), np.array([0.01, 0.005, 0.005])),
             ((0.01, 0.01, 0.01), np.array([0.005, 0.015, 0.005]))]
    vols = [np.prod(s) for s, _ in parts]
    V = sum(vols)
    com = sum(v * c for v, (_, c) in zip(vols, parts)) / V
    I = np.zeros((3, 3))
    for v, (s, c) in zip(vols, parts):
        d = c - com
        I += v * (Box(s).unit_inertia() + d @ d * np.eye(3) - np.outer(d, d))
    return V, com, I / V


def test_shipped_obj_is_recentred_with_its_mass_properties() -> None:
    m = Mesh.from_file(L_BLOCK, scale=0.01)
    V, com, I = _l_block_reference()
    assert m.name == "l_block"
    np.testing.assert_allclose(m.volume, V, rtol=1e-12)
    np.testing.assert_allclose(m.offset, com, atol=1e-15)  # the centre of mass in the file's coordinates
    np.testing.assert_allclose(m.unit_inertia(), I, rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(m.vertices.mean(axis=0) + m.offset, [0.01, 0.01, 0.005], atol=1e-15)  # the file's
    rb = m.mass_properties(density=1000.0)
    np.testing.assert_allclose(rb.mass, 1000.0 * V, rtol=1e-12)
    np.testing.assert_allclose(rb.inertia, rb.mass * I, rtol=1e-9, atol=1e-18)


def test_non_convex_queries() -> None:
    m = Mesh.from_file(L_BLOCK, scale=0.01)
    notch = np.array([0.015, 0.015, 0.005]) - m.offset  # in the L's missing corner: outside, 5 mm from both arms
    np.testing.assert_allclose(m.signed_distance(notch), 0.005, atol=1e-15)
    inner = np.array([0.005, 0.005, 0.005]) - m.offset  # inside the corner cube, 5 mm below its top face
    np.testing.assert_allclose(m.signed_distance(inner), -0.005, atol=1e-15)
    q, n = m.closest_point(np.array([0.005, 0.005, 0.02]) - m.offset)  # above the top face
    np.testing.assert_allclose(q + m.offset, [0.005, 0.005, 0.01], atol=1e-15)
    np.testing.assert_allclose(n, [0.0, 0.0, 1.0], atol=1e-15)


@pytest.mark.parametrize("batch", BATCH_SHAPES)
def test_a_box_mesh_answers_as_the_closed_form(batch: tuple[int, ...], rng: np.random.Generator) -> None:
    """12 triangles are exactly the box: distances, closest points and normals agree to rounding (points near the
    box's medial planes, where ties are broken differently, are measure zero)."""
    b = Box([0.04, 0.06, 0.1])
    m = Mesh.from_trimesh(b.to_trimesh())
    np.testing.assert_allclose(m.offset, 0.0, atol=1e-15)
    p = rng.normal(size=(*batch, 3)) * 0.06
    np.testing.assert_allclose(m.signed_distance(p), b.signed_distance(p), atol=1e-15)
    q, n = m.closest_point(p)
    qb, nb = b.closest_point(p)
    assert q.shape == n.shape == (*batch, 3)
    np.testing.assert_allclose(q, qb, atol=1e-15)
    np.testing.assert_allclose(n, nb, atol=1e-12)


def test_identities_on_a_sphere_mesh(rng: np.random.Generator) -> None:
    s = Sphere(0.05)
    m = Mesh.from_trimesh(s.to_trimesh(subdivisions=4))
    p = rng.normal(size=(200, 3)) * 0.05
    d = m.signed_distance(p)
    q, n = m.closest_point(p)
    np.testing.assert_allclose(p - q, d[:, None] * n, atol=1e-15)  # the normal is the gradient direction
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-14)
    np.testing.assert_allclose(m.signed_distance(q), 0.0, atol=1e-15)
    np.testing.assert_allclose(d, s.signed_distance(p), atol=1.1e-4)  # the chord error of subdivision 4: r·2.2e-3
    # finite differences of the distance give the normal outside (where the distance to a convex polyhedron is C¹;
    # inside, the bisector planes between faces are kinks); central differences, h = 1e-7 m
    far = d > 1e-4
    h = 1e-7
    fd = np.stack([(m.signed_distance(p[far] + h * e) - m.signed_distance(p[far] - h * e)) / (2 * h)
                   for e in np.eye(3)], axis=-1)
    bad = np.linalg.norm(fd - n[far], axis=-1) > 1e-6  # a point within h of the medial axis may differ: 1 in 200
    assert bad.sum() <= 1
    pts, nrm = m.sample_surface(500, seed=2)
    np.testing.assert_allclose(m.signed_distance(pts), 0.0, atol=1e-15)
    np.testing.assert_allclose(np.einsum("ij,ij->i", nrm, pts / np.linalg.norm(pts, axis=1)[:, None]), 1.0,
                               atol=3e-3)  # face normals of the icosphere: within its facet angle of radial
    np.testing.assert_array_equal(m.sample_surface(20, seed=5).points, m.sample_surface(20, seed=5).points)


def test_mass_properties_match_trimesh_and_survive_an_offset(tmp_path: Path) -> None:
    trimesh = pytest.importorskip("trimesh")
    tm = trimesh.creation.capsule(height=0.08, radius=0.02, count=[32, 32])
    tm.apply_translation([0.3, -0.2, 0.1])
    path = tmp_path / "capsule.stl"
    tm.export(path)
    m = Mesh.from_file(path)
    # STL stores float32 vertices: relative rounding 6e-8 per coordinate, a few 1e-7 in volume and inertia
    np.testing.assert_allclose(m.offset, [0.3, -0.2, 0.1], atol=1e-7)
    np.testing.assert_allclose(m.volume, tm.volume, rtol=1e-6)
    np.testing.assert_allclose(m.unit_inertia(), tm.moment_inertia / tm.mass, rtol=1e-5, atol=1e-12)
    # and the closed-form capsule, within the tessellation's O(h²) error (< 2e-3 at 32 segments)
    ref = hd.shapes.Capsule(0.02, 0.08)
    np.testing.assert_allclose(m.volume, ref.volume, rtol=8e-3)
    np.testing.assert_allclose(np.diag(m.unit_inertia()), np.diag(ref.unit_inertia()), rtol=8e-3)


def test_not_watertight_is_rejected(tmp_path: Path) -> None:
    tm = Box([0.1, 0.1, 0.1]).to_trimesh()
    with pytest.raises(hd.InputError, match="expected a watertight mesh"):
        Mesh(tm.vertices, tm.faces[:-1])
    path = tmp_path / "open.obj"
    lines = [f"v {x} {y} {z}" for x, y, z in tm.vertices] + [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in tm.faces[2:]]
    path.write_text("\n".join(lines))
    with pytest.raises(hd.InputError, match="mesh 'open': expected a watertight mesh"):
        Mesh.from_file(path)
    with pytest.raises(hd.InputError, match="positive volume"):
        Mesh(tm.vertices, tm.faces[:, ::-1])
    with pytest.raises(hd.InputError, match="path: expected an existing mesh file"):
        Mesh.from_file(tmp_path / "missing.obj")
    with pytest.raises(hd.InputError, match=r"faces: expected vertex indices in \[0, 7\]"):
        Mesh(tm.vertices, tm.faces + 5)
    with pytest.raises(hd.InputError, match="faces: expected an integer array"):
        Mesh(tm.vertices, tm.faces.astype(float))


def test_frozen() -> None:
    m = Mesh.from_file(L_BLOCK, scale=0.01)
    with pytest.raises(AttributeError):
        m.name = "x"  # type: ignore[misc]
    with pytest.raises(ValueError):
        m.vertices[0, 0] = 1.0
    assert "l_block" in repr(m) and m.geometry()["shape"] == "mesh"


def test_signs_agree_with_trimesh_on_a_non_convex_mesh(rng: np.random.Generator) -> None:
    """The sign from the nearest face (or trimesh's ray test on edges and vertices) is trimesh's own inside test,
    and the distance its (trimesh's triangle routine snaps within ~1e-6 m here: tolerance 1e-5 m)."""
    trimesh = pytest.importorskip("trimesh")
    m = Mesh.from_file(L_BLOCK, scale=0.01)
    p = rng.uniform(-0.02, 0.02, size=(400, 3))
    d = m.signed_distance(p)
    np.testing.assert_array_equal(d < 0, m.to_trimesh().contains(p))
    np.testing.assert_allclose(d, -trimesh.proximity.signed_distance(m.to_trimesh(), p), atol=1e-5)

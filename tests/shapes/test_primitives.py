"""The primitive shapes: closed-form mass properties against MuJoCo, trimesh on fine tessellations and published
formulas; the signed distance against finite differences and trimesh; identities of the queries (hypothesis)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import handdyn as hd
from handdyn.shapes import Box, Capsule, Cylinder, Sphere

from ..conftest import BATCH_SHAPES

SHAPES = [Sphere(0.05), Box([0.04, 0.06, 0.1]), Cylinder(0.03, 0.14), Capsule(0.02, 0.1)]
IDS = ["sphere", "box", "cylinder", "capsule"]


def _points(rng: np.random.Generator, shape: hd.shapes.Shape, batch: tuple[int, ...]) -> np.ndarray:
    """Points inside, near and outside the shape."""
    return rng.normal(size=(*batch, 3)) * shape.bounding_radius * rng.choice([0.3, 1.0, 2.0], size=(*batch, 1))


# ------------------------------------------------------------------ mass properties
def test_published_formulas() -> None:
    # Meriam & Kraige, table D/4: box m(b² + c²)/12; sphere 2mr²/5; cylinder m(3r² + h²)/12 and mr²/2
    np.testing.assert_allclose(Box([1.0, 2.0, 3.0]).mass_properties(mass=6.0).inertia, np.diag([6.5, 5.0, 2.5]))
    np.testing.assert_allclose(Sphere(0.5).mass_properties(mass=2.0).inertia, 0.2 * np.eye(3))
    np.testing.assert_allclose(Cylinder(1.0, 2.0).mass_properties(mass=3.0).inertia, np.diag([1.75, 1.75, 1.5]))
    # a capsule of height 0 is a sphere; hd.RigidBody.box is the same formula written elsewhere
    np.testing.assert_allclose(Capsule(0.5, 1e-12).unit_inertia(), Sphere(0.5).unit_inertia(), rtol=1e-9)
    np.testing.assert_allclose(Box([0.1, 0.2, 0.3]).mass_properties(mass=2.0).inertia,
                               hd.RigidBody.box(2.0, [0.1, 0.2, 0.3]).inertia, rtol=1e-14)


def test_mass_properties_against_mujoco() -> None:
    """MuJoCo computes the mass and principal inertia of its geoms from their sizes and a density, independently."""
    mujoco = pytest.importorskip("mujoco")
    geoms = ["type='sphere' size='0.05'", "type='box' size='0.02 0.03 0.05'", "type='cylinder' size='0.03 0.07'",
             "type='capsule' size='0.02 0.05'"]  # MuJoCo: half sizes, and a capsule's half height
    bodies = "".join(f"<body><freejoint/><geom {g} density='700'/></body>" for g in geoms)
    m = mujoco.MjModel.from_xml_string(f"<mujoco><worldbody>{bodies}</worldbody></mujoco>")
    for i, s in enumerate(SHAPES, start=1):
        rb = s.mass_properties(density=700.0)
        np.testing.assert_allclose(rb.mass, m.body_mass[i], rtol=1e-12)  # both closed forms: rounding only
        np.testing.assert_allclose(np.diag(rb.inertia), m.body_inertia[i], rtol=1e-12)
        np.testing.assert_allclose(s.inertia(700.0), rb.inertia, rtol=1e-14)


@pytest.mark.parametrize(("shape", "fine", "coarse"), [
    (SHAPES[0], {"subdivisions": 5}, {"subdivisions": 4}),
    (SHAPES[2], {"sections": 512}, {"sections": 256}),
    (SHAPES[3], {"count": 64}, {"count": 32}),
], ids=["sphere", "cylinder", "capsule"])
def test_mass_properties_against_trimesh_tessellations(shape: hd.shapes.Shape, fine: dict, coarse: dict) -> None:
    """trimesh's volume and inertia of an inscribed tessellation converge to the closed form as O(h²): the error
    of the finer mesh is below 2e-3 and about a quarter of the coarser one's (halving the edge length)."""
    errs = []
    for res in (coarse, fine):
        tm = shape.to_trimesh(**res)
        assert tm.is_watertight
        err_v = abs(tm.volume / shape.volume - 1)
        err_i = np.abs(tm.moment_inertia / tm.mass - shape.unit_inertia()).max() / shape.unit_inertia().max()
        errs.append(max(err_v, err_i))
    assert errs[1] < 2e-3
    assert 0.15 < errs[1] / errs[0] < 0.35  # second-order convergence: the ratio is 1/4


def test_box_tessellation_is_exact() -> None:
    b = SHAPES[1]
    tm = b.to_trimesh()
    np.testing.assert_allclose(tm.volume, b.volume, rtol=1e-12)  # 12 triangles represent a box exactly
    np.testing.assert_allclose(tm.moment_inertia / tm.mass, b.unit_inertia(), rtol=1e-10, atol=1e-18)


# ------------------------------------------------------------------ distances and normals
@pytest.mark.parametrize("shape", SHAPES, ids=IDS)
def test_finite_differences_of_the_distance_give_the_normal(shape: hd.shapes.Shape, rng: np.random.Generator
                                                             ) -> None:
    p = _points(rng, shape, (200,))
    n = shape.closest_point(p).normal
    h = 1e-7 * shape.bounding_radius
    fd = np.stack([(shape.signed_distance(p + h * e) - shape.signed_distance(p - h * e)) / (2 * h)
                   for e in np.eye(3)], axis=-1)
    # central differences: O(h² κ) truncation plus rounding 1e-17 / h ~ 1e-8; points on the medial axis (where the
    # distance has a kink) are measure zero, but a sample can land within h of it: allow 1 in 200 to differ
    bad = np.linalg.norm(fd - n, axis=-1) > 1e-6
    assert bad.sum() <= 1, np.linalg.norm(fd - n, axis=-1)[bad]


@pytest.mark.parametrize("shape", SHAPES, ids=IDS)
def test_distance_agrees_with_trimesh(shape: hd.shapes.Shape, rng: np.random.Generator) -> None:
    """trimesh's signed distance (positive inside, its convention) to a fine tessellation, which lies within the
    chord error of the true surface (< 5e-4 of the size for these resolutions)."""
    trimesh = pytest.importorskip("trimesh")
    res = {"sphere": {"subdivisions": 5}, "cylinder": {"sections": 512}, "capsule": {"count": 64}}.get(shape.kind, {})
    tm = shape.to_trimesh(**res)
    p = _points(rng, shape, (300,))
    np.testing.assert_allclose(-trimesh.proximity.signed_distance(tm, p), shape.signed_distance(p),
                               atol=5e-4 * shape.bounding_radius)


@pytest.mark.parametrize("shape", SHAPES, ids=IDS)
@pytest.mark.parametrize("batch", BATCH_SHAPES)
def test_queries_broadcast(shape: hd.shapes.Shape, batch: tuple[int, ...], rng: np.random.Generator) -> None:
    p = _points(rng, shape, batch)
    d = shape.signed_distance(p)
    q, n = shape.closest_point(p)
    assert d.shape == batch and q.shape == n.shape == (*batch, 3)
    flat = shape.signed_distance(p.reshape(-1, 3))
    np.testing.assert_array_equal(d.reshape(-1), flat)


@st.composite
def _shape_and_points(draw: st.DrawFn) -> tuple[hd.shapes.Shape, np.ndarray]:
    i = draw(st.integers(0, len(SHAPES) - 1))
    seed = draw(st.integers(0, 2**31))
    batch = draw(st.sampled_from(BATCH_SHAPES))
    return SHAPES[i], _points(np.random.default_rng(seed), SHAPES[i], batch)


@given(_shape_and_points())
def test_closest_point_identities(sp: tuple[hd.shapes.Shape, np.ndarray]) -> None:
    shape, p = sp
    d = shape.signed_distance(p)
    q, n = shape.closest_point(p)
    size = shape.bounding_radius
    np.testing.assert_allclose(np.linalg.norm(n, axis=-1), 1.0, atol=1e-14)  # unit normals
    np.testing.assert_allclose(shape.signed_distance(q), 0.0, atol=1e-14 * size)  # on the surface
    np.testing.assert_allclose(p - q, d[..., None] * n, atol=1e-14 * size)  # p − q along the normal, by d
    q2, n2 = shape.closest_point(q)  # the closest point of a surface point is itself
    np.testing.assert_allclose(q2, q, atol=1e-14 * size)
    # with the same normal where the surface is smooth; at an edge or corner (box, cylinder rim) the normal of a
    # point outside is one of the normal cone there and the surface point gets a face's: within 90° (convex shapes)
    if shape.kind in ("sphere", "capsule"):
        np.testing.assert_allclose(n2, n, atol=1e-12)
    assert np.all(np.sum(n2 * n, axis=-1) > 0)
    np.testing.assert_array_equal(shape.contains(p), d < 0)


@given(_shape_and_points(), st.integers(0, 2**31))
def test_distance_is_1_lipschitz(sp: tuple[hd.shapes.Shape, np.ndarray], seed: int) -> None:
    shape, p = sp
    p2 = p + np.random.default_rng(seed).normal(size=p.shape) * 0.01
    gap = np.abs(shape.signed_distance(p) - shape.signed_distance(p2))
    assert np.all(gap <= np.linalg.norm(p - p2, axis=-1) + 1e-15)


@pytest.mark.parametrize("shape", SHAPES, ids=IDS)
def test_surface_samples(shape: hd.shapes.Shape) -> None:
    pts, nrm = shape.sample_surface(4000, seed=7)
    assert pts.shape == nrm.shape == (4000, 3)
    np.testing.assert_allclose(shape.signed_distance(pts), 0.0, atol=1e-15)
    np.testing.assert_allclose(shape.normal(pts), nrm, atol=1e-12)  # no sample sits on an edge (measure zero)
    np.testing.assert_array_equal(shape.sample_surface(50, seed=3).points, shape.sample_surface(50, seed=3).points)
    # uniform over the area: the sample mean is the centroid of the surface, the origin by symmetry
    # (standard error ~ size / sqrt(4000) = 0.016 size; 5 sigma)
    assert np.abs(pts.mean(axis=0)).max() < 0.08 * shape.bounding_radius
    assert shape.sample_surface(0).points.shape == (0, 3)


def test_area_weighting_of_samples() -> None:
    """A flat box: the two big faces hold 2·(0.1·0.1) / (2·(0.01 + 0.001 + 0.001)) = 83.3 % of the area."""
    _, nrm = Box([0.1, 0.1, 0.01]).sample_surface(20000, seed=1)
    frac = np.mean(np.abs(nrm[:, 2]) == 1.0)
    assert abs(frac - 0.01 / 0.012) < 0.01  # binomial standard error 0.0026


def test_tie_breaks_are_the_documented_ones() -> None:
    o = np.zeros(3)
    np.testing.assert_array_equal(Sphere(1.0).closest_point(o).normal, [1.0, 0.0, 0.0])
    np.testing.assert_array_equal(Box([1.0, 1.0, 1.0]).closest_point(o).normal, [1.0, 0.0, 0.0])
    np.testing.assert_array_equal(Box([1.0, 2.0, 2.0]).closest_point([0.0, 0.0, -0.1]).normal, [1.0, 0.0, 0.0])
    np.testing.assert_array_equal(Cylinder(1.0, 4.0).closest_point(o).normal, [1.0, 0.0, 0.0])
    np.testing.assert_array_equal(Cylinder(1.0, 1.0).closest_point([0.0, 0.0, -0.1]).normal, [0.0, 0.0, -1.0])
    np.testing.assert_array_equal(Capsule(1.0, 1.0).closest_point([0.0, 0.0, 0.3]).normal, [1.0, 0.0, 0.0])


def test_frozen_and_validated() -> None:
    s = Sphere(0.1)
    with pytest.raises(AttributeError):
        s.radius = 0.2  # type: ignore[misc]
    with pytest.raises(ValueError):
        Box([0.1, 0.1, 0.1]).size[0] = 1.0
    with pytest.raises(hd.InputError, match="radius: expected a positive number"):
        Sphere(-1.0)
    with pytest.raises(hd.InputError, match="height: expected a positive number"):
        Cylinder(0.1, float("nan"))
    with pytest.raises(hd.ShapeError, match="size"):
        Box([0.1, 0.2])
    with pytest.raises(hd.InputError, match="size: expected 3 positive edge lengths"):
        Box([0.1, 0.0, 0.2])
    with pytest.raises(hd.ShapeError, match="p"):
        s.signed_distance([1.0, 2.0])
    with pytest.raises(hd.InputError, match="p: "):
        s.closest_point([np.nan, 0.0, 0.0])
    with pytest.raises(hd.InputError, match="n: expected a number of samples"):
        s.sample_surface(-1)
    with pytest.raises(hd.InputError, match="density, mass: give exactly one"):
        s.mass_properties()
    with pytest.raises(hd.InputError, match="density, mass: give exactly one"):
        s.mass_properties(density=1.0, mass=1.0)
    with pytest.raises(hd.InputError, match="mass: expected a positive number"):
        s.mass_properties(mass=0.0)
    assert Sphere(0.1) == Sphere(0.1) and hash(Sphere(0.1)) == hash(Sphere(0.1))

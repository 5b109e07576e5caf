"""The mesh surface proxy of the descent (issue 14): the grid's lower bound and side, checked against trimesh's
exact signed distance (nobody here wrote it) on a non-convex mesh with a hole; and the best-grasp scene writer's
input check."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh

import handdyn as hd
from handdyn import synthesis as sy


@pytest.fixture(scope="module")
def ring() -> hd.shapes.Mesh:
    # a thick ring (non-convex, with a hole), radii 2 and 4 cm, 3 cm high
    return hd.shapes.Mesh.from_trimesh(trimesh.creation.annulus(r_min=0.02, r_max=0.04, height=0.03, sections=48))


def test_grid_lower_bound_and_side_agree_with_trimesh(ring: hd.shapes.Mesh) -> None:
    proxy = sy.SurfaceProxy(ring)
    rng = np.random.default_rng(0)
    p = rng.uniform(-0.08, 0.08, size=(3000, 3))
    sd, _, _, bound = proxy.lookup(p)
    true = -trimesh.proximity.signed_distance(ring.to_trimesh(), p)  # trimesh: positive inside
    # the bound is a lower bound of the distance to the surface; 1e-9 m: rounding of the two computations
    assert np.all(bound <= np.abs(true) + 1e-9)
    far = bound > 0
    assert far.mean() > 0.5  # most of these points are answered without a search
    assert np.all(np.sign(sd[far]) == np.sign(true[far]))  # the side of every far point is right
    assert np.all(np.abs(sd[far]) >= bound[far])
    # near the surface the tangent plane of the cell's sample: within a cell diagonal + h of the true distance
    near = ~far & np.all(np.abs(p) < 0.07, axis=1)
    err = np.abs(sd[near] - true[near])
    assert err.max() < np.sqrt(3.0) * proxy.cell + 2 * proxy.spacing + 1e-3, err.max()


def test_best_grasp_scene_refuses_an_empty_set(tmp_path: Path) -> None:
    scene = hd.load_scene(hd.scene.scene_path("allegro-sphere"))
    hand, shape, mass = hd.scene.synthesis_hand_and_shape(scene)
    assert hand.name == "allegro_right" and isinstance(shape, hd.shapes.Sphere) and mass == 0.2
    empty = sy.synthesize_grasps(hand, shape, 1, seed=0, epsilon=False)[np.zeros(0, dtype=int)]
    with pytest.raises(hd.InputError, match="grasps: expected at least one grasp"):
        hd.scene.write_best_grasp_scene(scene, empty, tmp_path / "best.toml")

"""hd.contact_frame: a valid SE(3) pose with z the inward normal, the documented tangent choice, broadcasting, and
errors that name the argument; with the shapes' outward normals."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import handdyn as hd

from ..conftest import BATCH_SHAPES


@given(st.sampled_from(BATCH_SHAPES), st.integers(0, 2**31))
def test_a_right_handed_frame_with_z_the_normal(batch: tuple[int, ...], seed: int) -> None:
    rng = np.random.default_rng(seed)
    p, n = rng.normal(size=(*batch, 3)), rng.normal(size=(*batch, 3))
    g = hd.contact_frame(p, n)
    assert g.shape == (*batch, 4, 4)
    R = g[..., :3, :3]
    np.testing.assert_allclose(np.swapaxes(R, -1, -2) @ R, np.broadcast_to(np.eye(3), R.shape), atol=1e-14)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-14)
    np.testing.assert_allclose(R[..., 2], n / np.linalg.norm(n, axis=-1, keepdims=True), atol=1e-15)
    np.testing.assert_array_equal(g[..., :3, 3], p)
    np.testing.assert_array_equal(g[..., 3, :], np.broadcast_to([0.0, 0.0, 0.0, 1.0], (*batch, 4)))
    # one call for the batch is the calls one by one
    flat = hd.contact_frame(p.reshape(-1, 3), n.reshape(-1, 3))
    for i in range(flat.shape[0]):
        np.testing.assert_array_equal(hd.contact_frame(p.reshape(-1, 3)[i], n.reshape(-1, 3)[i]), flat[i])
    np.testing.assert_allclose(hd.contact_frame(p, -n, outward=True), g, atol=0)


def test_the_documented_tangent_choice() -> None:
    # x is +x projected on the tangent plane, unless |z_x| >= 0.9: then +y
    g = hd.contact_frame([0.0, 0.0, 0.05], [0.0, 0.0, -1.0])
    np.testing.assert_allclose(g[:3, 0], [1.0, 0.0, 0.0])
    np.testing.assert_allclose(g[:3, 1], [0.0, -1.0, 0.0])  # y = z × x
    g = hd.contact_frame([0.05, 0.0, 0.0], [-1.0, 0.0, 0.0])
    np.testing.assert_allclose(g[:3, 0], [0.0, 1.0, 0.0])
    n = np.array([-0.8, 0.6, 0.0])
    x = hd.contact_frame(np.zeros(3), n)[:3, 0]
    np.testing.assert_allclose(x, [0.36, 0.48, 0.0] / np.linalg.norm([0.36, 0.48, 0.0]), atol=1e-15)
    x = hd.contact_frame(np.zeros(3), [0.0, 0.0, 1.0], x_axis=[1.0, 1.0, 5.0])[:3, 0]
    np.testing.assert_allclose(x, np.array([1.0, 1.0, 0.0]) / np.sqrt(2), atol=1e-15)
    # a point, a batch of normals: broadcast
    assert hd.contact_frame(np.zeros(3), np.eye(3)).shape == (3, 4, 4)
    assert hd.grasp.contact_frame is hd.contact_frame


def test_bad_normals_are_named() -> None:
    with pytest.raises(hd.InputError, match=r"normal: expected nonzero directions, got a zero vector at index \(1,\)"):
        hd.contact_frame(np.zeros(3), [[0.0, 0.0, 1.0], [0.0, 0.0, 0.0]])
    with pytest.raises(hd.InputError, match="normal: expected finite directions, got a NaN"):
        hd.contact_frame(np.zeros(3), [np.nan, 0.0, 1.0])
    with pytest.raises(hd.InputError, match="x_axis: expected a direction not along the contact normal"):
        hd.contact_frame(np.zeros(3), [0.0, 0.0, 1.0], x_axis=[0.0, 0.0, -2.0])
    with pytest.raises(hd.ShapeError, match="point"):
        hd.contact_frame(np.zeros(2), [0.0, 0.0, 1.0])


def test_frames_on_shapes_point_into_them() -> None:
    """With a shape's outward normal the frame's z axis points inside: a small step along z from the contact point
    is inside the solid, and two opposed soft fingers there are force-closure (as in force_closure's example)."""
    box = hd.shapes.Box([0.1, 0.1, 0.1])
    q, n = box.closest_point(np.array([[0.2, 0.0, 0.0], [-0.2, 0.0, 0.0]]))
    g = hd.contact_frame(q, n, outward=True)
    assert np.all(box.signed_distance(q + 1e-3 * g[:, :3, 2]) < 0)
    cs = [hd.Contact(gi, "soft", mu=0.5, gamma=0.01) for gi in g]
    assert hd.force_closure(cs).is_force_closure

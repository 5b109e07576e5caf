"""Screw calculus: group identities over batch shapes (hypothesis), the exponential against SciPy's matrix
exponential, accuracy near θ = 0 and θ = π, and input checking."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import handdyn as hd

from ..conftest import BATCH_SHAPES

shapes = st.sampled_from(BATCH_SHAPES)
seeds = st.integers(0, 2**32 - 1)


def _twists(rng: np.random.Generator, shape: tuple[int, ...], max_angle: float = 3.0) -> np.ndarray:
    """Random twist coordinates ξθ with rotation angle below ``max_angle``."""
    w = rng.normal(size=shape + (3,))
    w *= (rng.uniform(0, max_angle, size=shape) / np.linalg.norm(w, axis=-1))[..., None]
    v = rng.normal(size=shape + (3,))
    return np.concatenate([v, w], axis=-1)


def _poses(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    return hd.exp_se3(_twists(rng, shape, max_angle=np.pi))


# ------------------------------------------------------------------------------------------- hat / vee
@given(shapes, seeds)
def test_hat_vee_roundtrip(shape: tuple[int, ...], seed: int) -> None:
    rng = np.random.default_rng(seed)
    w = rng.normal(size=shape + (3,))
    xi = rng.normal(size=shape + (6,))
    W = hd.hat_so3(w)
    assert W.shape == shape + (3, 3)
    np.testing.assert_array_equal(hd.lie.vee_so3(W), w)
    np.testing.assert_array_equal(hd.lie.vee_se3(hd.hat_se3(xi)), xi)
    x = rng.normal(size=shape + (3,))
    np.testing.assert_allclose(np.einsum("...ij,...j->...i", W, x), np.cross(w, x), atol=1e-14)


# ------------------------------------------------------------------------------------------- exp / log
@given(shapes, seeds)
def test_exp_equals_matrix_exponential(shape: tuple[int, ...], seed: int) -> None:
    rng = np.random.default_rng(seed)
    xt = _twists(rng, shape, max_angle=6.0)
    g = hd.exp_se3(xt)
    assert g.shape == shape + (4, 4)
    ref = np.array([scipy.linalg.expm(X) for X in hd.hat_se3(xt).reshape(-1, 4, 4)]).reshape(g.shape)
    np.testing.assert_allclose(g, ref, atol=1e-12)  # expm (Padé) is accurate to a few ulps times ‖X‖


@given(shapes, seeds)
def test_log_inverts_exp(shape: tuple[int, ...], seed: int) -> None:
    rng = np.random.default_rng(seed)
    xt = _twists(rng, shape, max_angle=np.pi - 1e-6)
    np.testing.assert_allclose(hd.log_se3(hd.exp_se3(xt)), xt, atol=1e-9)  # log conditioning ~ 1/(π − θ)


@given(shapes, seeds)
def test_exp_inverts_log(shape: tuple[int, ...], seed: int) -> None:
    g = _poses(np.random.default_rng(seed), shape)
    np.testing.assert_allclose(hd.exp_se3(hd.log_se3(g)), g, atol=1e-12)


@pytest.mark.parametrize("angle", [0.0, 1e-12, 1e-8, 1e-5, 1e-3, 0.0999, 0.1001, 1.0])
def test_small_angles_accurate(angle: float) -> None:
    rng = np.random.default_rng(3)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    xt = np.concatenate([rng.normal(size=3), axis * angle])
    ref = scipy.linalg.expm(hd.hat_se3(xt))
    np.testing.assert_allclose(hd.exp_se3(xt), ref, rtol=0, atol=2e-16 * 8)  # a few ulps
    np.testing.assert_allclose(hd.log_se3(ref), xt, rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize("gap", [0.0, 1e-12, 1e-9, 1e-6, 1e-3, 0.3])
def test_log_near_pi(gap: float) -> None:
    rng = np.random.default_rng(4)
    for _ in range(20):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        w = axis * (np.pi - gap)
        R = hd.exp_so3(w)
        w_back = hd.lie.log_so3(R)
        # The rotation is recovered to machine precision everywhere; the vector itself too, except at θ = π
        # exactly, where ±axis are both logarithms.
        np.testing.assert_allclose(hd.exp_so3(w_back), R, atol=1e-14)
        if gap > 0:
            np.testing.assert_allclose(w_back, w, atol=1e-12)
        else:
            assert np.allclose(w_back, w, atol=1e-12) or np.allclose(w_back, -w, atol=1e-12)


def test_exp_twist_scaling_and_revolute_example() -> None:
    xi = hd.revolute_twist([0, 0, 1], [1, 0, 0])
    g = hd.exp_twist(xi, np.pi / 2)
    # Rotating the origin by 90° about the vertical line through (1, 0, 0) takes it to (1, -1, 0).
    np.testing.assert_allclose(g[:3, 3], [1, -1, 0], atol=1e-15)
    # A non-unit twist is the same as a unit one with a scaled angle.
    np.testing.assert_allclose(hd.exp_twist(2 * xi, 0.3), hd.exp_twist(xi, 0.6), atol=1e-15)
    # Batched angles against one twist.
    gs = hd.exp_twist(xi, np.array([[0.1, 0.2, 0.3]]))
    assert gs.shape == (1, 3, 4, 4)
    # Prismatic: a pure translation by θ v (MLS (2.32)).
    np.testing.assert_allclose(hd.exp_twist(hd.lie.prismatic_twist([0, 1, 0]), 0.7)[:3, 3], [0, 0.7, 0])


# ------------------------------------------------------------------------------------------- adjoints
@given(shapes, seeds)
def test_adjoint_homomorphism(shape: tuple[int, ...], seed: int) -> None:
    rng = np.random.default_rng(seed)
    g, h = _poses(rng, shape), _poses(rng, shape)
    np.testing.assert_allclose(hd.adjoint(g) @ hd.adjoint(h), hd.adjoint(g @ h), atol=1e-12)
    np.testing.assert_allclose(hd.adjoint_inv(g), np.linalg.inv(hd.adjoint(g)), atol=1e-11)
    np.testing.assert_allclose(hd.adjoint_inv(g), hd.adjoint(hd.inv_se3(g)), atol=1e-14)
    np.testing.assert_allclose(hd.inv_se3(g) @ g, np.broadcast_to(np.eye(4), g.shape), atol=1e-14)


@given(shapes, seeds)
def test_adjoint_of_bracket(shape: tuple[int, ...], seed: int) -> None:
    rng = np.random.default_rng(seed)
    g = _poses(rng, shape)
    xi = rng.normal(size=shape + (6,))
    Ad = hd.adjoint(g)
    lhs = Ad @ hd.lie.ad(xi) @ hd.adjoint_inv(g)
    rhs = hd.lie.ad(np.einsum("...ij,...j->...i", Ad, xi))
    np.testing.assert_allclose(lhs, rhs, atol=1e-11)


@given(shapes, seeds)
def test_adjoint_maps_twists_like_conjugation(shape: tuple[int, ...], seed: int) -> None:
    """(Ad_g ξ)^ = g ξ̂ g⁻¹ (MLS (2.57)) and ad_ξ η = [ξ̂, η̂]^∨."""
    rng = np.random.default_rng(seed)
    g = _poses(rng, shape)
    xi, eta = rng.normal(size=shape + (6,)), rng.normal(size=shape + (6,))
    lhs = hd.hat_se3(np.einsum("...ij,...j->...i", hd.adjoint(g), xi))
    np.testing.assert_allclose(lhs, g @ hd.hat_se3(xi) @ hd.inv_se3(g), atol=1e-12)
    X, Y = hd.hat_se3(xi), hd.hat_se3(eta)
    np.testing.assert_allclose(
        np.einsum("...ij,...j->...i", hd.lie.ad(xi), eta), hd.lie.vee_se3(X @ Y - Y @ X), atol=1e-12
    )


def test_wrench_transform_preserves_power() -> None:
    """F_b = Ad_gᵀ F_s (MLS (2.67)): the power V·F is the same in both frames."""
    rng = np.random.default_rng(5)
    g = _poses(rng, (10,))
    Vb = rng.normal(size=(10, 6))
    Fs = rng.normal(size=(10, 6))
    Vs = np.einsum("...ij,...j->...i", hd.adjoint(g), Vb)
    Fb = np.einsum("...ji,...j->...i", hd.adjoint(g), Fs)
    np.testing.assert_allclose(np.sum(Vs * Fs, -1), np.sum(Vb * Fb, -1), atol=1e-12)


@given(arrays(np.float64, 3, elements=st.floats(-10, 10)), arrays(np.float64, 3, elements=st.floats(-10, 10)))
def test_revolute_twist_fixes_its_axis(axis: np.ndarray, point: np.ndarray) -> None:
    if np.linalg.norm(axis) < 1e-3:
        return
    axis = axis / np.linalg.norm(axis)
    g = hd.exp_twist(hd.revolute_twist(axis, point), 0.9)
    for p in (point, point + 2.5 * axis):  # points on the axis do not move
        np.testing.assert_allclose(g[:3, :3] @ p + g[:3, 3], p, atol=1e-12)


# ------------------------------------------------------------------------------------------- bad input
def test_bad_shapes() -> None:
    with pytest.raises(hd.ShapeError, match=r"xi: expected shape \(\.\.\., 6\), got \(5,\)"):
        hd.exp_twist(np.zeros(5), 1.0)
    with pytest.raises(hd.ShapeError, match=r"g: expected shape \(\.\.\., 4, 4\), got \(3, 3\)"):
        hd.adjoint(np.eye(3))
    with pytest.raises(hd.ShapeError, match=r"w: expected shape \(\.\.\., 3\)"):
        hd.hat_so3([1.0, 2.0])
    with pytest.raises(hd.InputError, match="expected a numeric array"):
        hd.hat_so3(["a", "b", "c"])


def test_non_unit_axis() -> None:
    with pytest.raises(hd.InputError, match=r"axis: expected a unit vector .* got norm 2"):
        hd.revolute_twist([0, 0, 2], [0, 0, 0])
    with pytest.raises(hd.InputError, match="axis: expected a unit vector"):
        hd.lie.prismatic_twist([1, 1, 0])


def test_not_in_se3() -> None:
    g = np.eye(4)
    g[:3, :3] *= 1.1
    with pytest.raises(hd.InputError, match=r"g: rotation part is not orthonormal"):
        hd.log_se3(g)
    g = np.eye(4)
    g[3, 0] = 1.0
    with pytest.raises(hd.InputError, match=r"g: not in SE\(3\), the last row must be \[0, 0, 0, 1\]"):
        hd.log_se3(g)
    g = np.diag([1.0, 1.0, -1.0, 1.0])
    with pytest.raises(hd.InputError, match="det R <= 0"):
        hd.log_se3(g)
    with pytest.raises(hd.InputError, match="expected finite values"):
        hd.lie.log_so3(np.full((3, 3), np.nan))

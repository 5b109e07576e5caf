"""Trajectories and SE(3) tracking errors: boundary conditions, derivatives against finite differences (central
differences of the positions, of the poses through the log map), the exact error kinematics on SE(3)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import handdyn as hd

BATCH_SHAPES = [(), (1,), (3, 1, 2, 1)]
H = 1e-5  # central-difference step: truncation h²·|f'''| ~ 1e-9, rounding 1e-16/h ~ 1e-11


def _fd(f, t: np.ndarray, h: float = H) -> np.ndarray:  # type: ignore[no-untyped-def]
    return (f(t + h) - f(t - h)) / (2 * h)


def _body_fd(traj, t: np.ndarray, h: float = H) -> np.ndarray:  # type: ignore[no-untyped-def]
    """V^b by central differences of the pose: (log(g⁻¹g₊) − log(g⁻¹g₋))/2h."""
    g = traj(t)[0]
    gi = hd.inv_se3(g)
    return (hd.log_se3(gi @ traj(t + h)[0]) - hd.log_se3(gi @ traj(t - h)[0])) / (2 * h)


# -------------------------------------------------------------------------------------------- quintic
def test_quintic_boundary_conditions_and_derivatives(rng: np.random.Generator) -> None:
    """q, q̇, q̈ take the given values at 0 and T (1e-12), and q̇, q̈ are the derivatives of q, q̇ (central
    differences, 1e-7 relative)."""
    n, T = 4, 1.7
    q0, q1, v0, v1, a0, a1 = (rng.normal(size=n) for _ in range(6))
    q, dq, ddq = hd.lie.quintic(np.array([0.0, T]), T, q0, q1, v0, v1, a0, a1)
    for got, want in ((q, [q0, q1]), (dq, [v0, v1]), (ddq, [a0, a1])):
        np.testing.assert_allclose(got, want, atol=1e-12)
    t = np.linspace(0.01, T - 0.01, 17)

    def f(i: int):  # type: ignore[no-untyped-def]
        return lambda s: hd.lie.quintic(s, T, q0, q1, v0, v1, a0, a1)[i]

    scale = float(np.abs(ddq).max())
    np.testing.assert_allclose(_fd(f(0), t), hd.lie.quintic(t, T, q0, q1, v0, v1, a0, a1)[1], atol=1e-7 * scale)
    np.testing.assert_allclose(_fd(f(1), t), hd.lie.quintic(t, T, q0, q1, v0, v1, a0, a1)[2], atol=1e-7 * scale)
    # a quintic: its sixth finite difference on a uniform grid vanishes
    tt = np.linspace(0, T, 7)
    assert np.abs(np.diff(hd.lie.quintic(tt, T, q0, q1, v0, v1, a0, a1)[0], 6, axis=0)).max() < 1e-12


@given(shape=st.sampled_from(BATCH_SHAPES))
def test_min_jerk_shapes_and_symmetry(shape: tuple[int, ...]) -> None:
    """min_jerk = the rest-to-rest quintic; s(τ) + s(1 − τ) = 1; held before 0 and after T; batched over t."""
    rng = np.random.default_rng(1)
    T = 2.0
    t = rng.uniform(-0.5, 2.5, shape)
    q0, q1 = rng.normal(size=3), rng.normal(size=3)
    q, dq, ddq = hd.min_jerk(t, T, q0, q1)
    assert q.shape == dq.shape == ddq.shape == shape + (3,)
    for a, b in zip((q, dq, ddq), hd.lie.quintic(t, T, q0, q1)):
        np.testing.assert_allclose(a, b, atol=1e-13)
    s, _, _ = hd.lie.min_jerk_scaling(t, T)
    s2, _, _ = hd.lie.min_jerk_scaling(T - t, T)
    np.testing.assert_allclose(s + s2, 1.0, atol=1e-14)
    out = (t < 0) | (t > T)
    np.testing.assert_array_equal(dq[out], 0.0)
    np.testing.assert_allclose(q[t > T], np.broadcast_to(q1, q[t > T].shape), atol=1e-15)


def test_min_jerk_minimises_jerk(rng: np.random.Generator) -> None:
    """Adding any perturbation that keeps the rest-to-rest boundary conditions (τ³(1−τ)³ p(τ)) increases ∫ jerk²
    (the quintic is the Euler–Lagrange solution, q⁽⁶⁾ = 0)."""
    T = 1.0
    t = np.linspace(0, T, 4001)
    q = hd.min_jerk(t, T, [0.0], [1.0])[0][:, 0]
    dt = t[1] - t[0]

    def cost(x: np.ndarray) -> float:
        j = np.diff(x, 3) / dt**3
        return float(np.sum(j**2) * dt)

    base = cost(q)
    for _ in range(5):
        c = rng.normal(size=3)
        pert = 0.05 * t**3 * (1 - t) ** 3 * (c[0] + c[1] * t + c[2] * t**2) * 20
        assert cost(q + pert) > base


def test_quintic_errors() -> None:
    with pytest.raises(hd.InputError, match=r"T: expected a positive duration, got 0\.0"):
        hd.lie.quintic(0.5, 0.0, [0.0], [1.0])
    with pytest.raises(hd.InputError, match=r"t: a quintic with non-zero end velocity .* defined on \[0, T\]"):
        hd.lie.quintic(1.5, 1.0, [0.0], [1.0], dq1=[1.0])
    with pytest.raises(hd.InputError, match="t: expected finite values"):
        hd.min_jerk(np.nan, 1.0, [0.0], [1.0])
    with pytest.raises(hd.ShapeError, match=r"q1: expected shape \(2,\), got \(3,\)"):
        hd.min_jerk(0.5, 1.0, [0.0, 0.0], [1.0, 1.0, 1.0])


# ---------------------------------------------------------------------------------------- via points
def test_via_points(rng: np.random.Generator) -> None:
    """Through every via point at its time (1e-13), C² at the knots (q, q̇, q̈ at t_k ∓ 1e-9 agree to 1e-6: the
    jerk jumps there, by ~100/s³ here, which moves q̈ by 1e-7), q̇, q̈ the derivatives of q, q̇ (1e-6), zero
    velocity at an interior extremum."""
    times = np.array([0.0, 0.7, 1.5, 2.0])
    points = np.array([[0.0, 1.0], [1.0, 2.0], [0.5, 3.0], [2.0, 3.5]])
    q, dq, ddq = hd.lie.via_points(times, times, points)
    np.testing.assert_allclose(q, points, atol=1e-13)
    np.testing.assert_allclose(dq[1, 0], 0.0)  # joint 0 turns back at the second via point
    np.testing.assert_allclose(dq[[0, -1]], 0.0)
    np.testing.assert_allclose(ddq, 0.0, atol=1e-12)
    np.testing.assert_allclose(dq[1, 1], 0.5 * (1.0 / 0.7 + 1.0 / 0.8))  # mean of the adjacent slopes
    for tk in times[1:-1]:
        left = hd.lie.via_points(tk - 1e-9, times, points)
        right = hd.lie.via_points(tk + 1e-9, times, points)
        for a, b in zip(left, right):
            np.testing.assert_allclose(a, b, atol=1e-6)
    t = rng.uniform(0.05, 1.95, 20)
    t = t[np.min(np.abs(t[:, None] - times[None]), axis=1) > 1e-3]  # away from the knots
    np.testing.assert_allclose(_fd(lambda s: hd.lie.via_points(s, times, points)[0], t),
                               hd.lie.via_points(t, times, points)[1], atol=1e-6)
    np.testing.assert_allclose(_fd(lambda s: hd.lie.via_points(s, times, points)[1], t),
                               hd.lie.via_points(t, times, points)[2], atol=1e-6)
    # given velocities, and errors
    V = rng.normal(size=points.shape)
    np.testing.assert_allclose(hd.lie.via_points(times[1:3], times, points, V)[1], V[1:3], atol=1e-12)
    with pytest.raises(hd.InputError, match="times: expected strictly increasing times"):
        hd.lie.via_points(0.5, [0.0, 1.0, 1.0], np.zeros((3, 2)))
    with pytest.raises(hd.ShapeError, match="times: expected at least 2 via points, got 1"):
        hd.lie.via_points(0.5, [0.0], np.zeros((1, 2)))
    with pytest.raises(hd.InputError, match=r"t: outside \[times\[0\], times\[-1\]\]"):
        hd.lie.via_points(3.0, times, points, V)


# ---------------------------------------------------------------------------------------------- SE(3)
@pytest.mark.parametrize("kind", ["screw", "decoupled"])
def test_se3_trajectories_against_finite_differences(rng: np.random.Generator, kind: str) -> None:
    """g_d(0) = g0, g_d(T) = g1 (1e-12); V^b_d against central differences of the pose through the log map and
    V̇^b_d against central differences of V^b_d (1e-7 relative, truncation h² ≈ 1e-10 times the third
    derivative)."""
    g0, g1 = hd.exp_se3(rng.normal(size=6)), hd.exp_se3(rng.normal(size=6))
    T = 1.3
    fn = hd.se3_trajectory if kind == "screw" else hd.se3_decoupled_trajectory

    def traj(t):  # type: ignore[no-untyped-def]
        return fn(t, T, g0, g1)

    g_end = traj(np.array([0.0, T]))[0]
    np.testing.assert_allclose(g_end[0], g0, atol=1e-12)
    np.testing.assert_allclose(g_end[1], g1, atol=1e-12)
    t = np.linspace(0.05, T - 0.05, 9)
    g, V, dV = traj(t)
    scale = float(np.abs(dV).max())
    np.testing.assert_allclose(_body_fd(traj, t), V, atol=1e-7 * scale)
    np.testing.assert_allclose(_fd(lambda s: traj(s)[1], t), dV, atol=1e-7 * scale)
    if kind == "decoupled":  # the origin on the straight line, the rotation on the geodesic
        s = hd.lie.min_jerk_scaling(t, T)[0]
        np.testing.assert_allclose(g[:, :3, 3], g0[:3, 3] + s[:, None] * (g1[:3, 3] - g0[:3, 3]), atol=1e-14)
    else:  # a constant body twist direction ξ = log(g0⁻¹g1)
        xi = hd.log_se3(hd.inv_se3(g0) @ g1)
        np.testing.assert_allclose(np.cross(V[:, 3:], xi[3:]), 0.0, atol=1e-12)


@given(shape=st.sampled_from(BATCH_SHAPES))
def test_se3_trajectory_batch_and_custom_scaling(shape: tuple[int, ...]) -> None:
    """Batched over t; a linear scaling s = t/T gives the constant twist ξ/T and zero acceleration."""
    rng = np.random.default_rng(3)
    g0, g1 = hd.exp_se3(rng.normal(size=6)), hd.exp_se3(rng.normal(size=6))
    t = rng.uniform(0, 1, shape)
    g, V, dV = hd.se3_trajectory(t, 1.0, g0, g1, scaling=lambda s: (s, np.ones_like(s), np.zeros_like(s)))
    assert g.shape == shape + (4, 4) and V.shape == dV.shape == shape + (6,)
    np.testing.assert_allclose(V, np.broadcast_to(hd.log_se3(hd.inv_se3(g0) @ g1), shape + (6,)), atol=1e-14)
    np.testing.assert_array_equal(dV, 0.0)
    gd, Vd, _ = hd.se3_decoupled_trajectory(t, 1.0, g0, g1)
    assert gd.shape == shape + (4, 4) and Vd.shape == shape + (6,)


def test_se3_trajectory_errors() -> None:
    g = np.eye(4)
    bad = np.diag([2.0, 1.0, 1.0, 1.0])
    with pytest.raises(hd.InputError, match="g1: rotation part is not orthonormal"):
        hd.se3_trajectory(0.5, 1.0, g, bad)
    with pytest.raises(hd.ShapeError, match=r"scaling: ds must have the shape of t, \(3,\), got \(\)"):
        hd.se3_trajectory(np.zeros(3), 1.0, g, g, scaling=lambda s: (s, np.float64(1.0), np.zeros_like(s)))


# ------------------------------------------------------------------------------------- tracking errors
def test_tracking_errors_zero_on_the_trajectory(rng: np.random.Generator) -> None:
    g, V, dV = hd.se3_trajectory(0.4, 1.0, hd.exp_se3(rng.normal(size=6)), hd.exp_se3(rng.normal(size=6)))
    err = hd.se3_tracking_errors(g, V, g, V, dV)
    np.testing.assert_allclose(err.e_g, 0.0, atol=1e-14)
    np.testing.assert_allclose(err.e_V, 0.0, atol=1e-14)
    np.testing.assert_allclose(err.a_d, dV, atol=1e-14)


def test_tracking_error_kinematics_against_finite_differences(rng: np.random.Generator) -> None:
    """Actual and desired motions are two screw trajectories (exact g, V, V̇): along them, ė_g (central
    differences) = dlog(e_g) e_V and ė_V = V̇ − a_d, to 1e-7 relative."""
    a = hd.exp_se3(rng.normal(size=6)), hd.exp_se3(rng.normal(size=6))
    b = hd.exp_se3(rng.normal(size=6) * 0.3) @ a[0], hd.exp_se3(rng.normal(size=6) * 0.3) @ a[1]

    def errs(t):  # type: ignore[no-untyped-def]
        g, V, dV = hd.se3_trajectory(t, 1.0, *b)
        gd, Vd, dVd = hd.se3_trajectory(t, 1.0, *a, scaling=lambda s: (s, np.ones_like(s), np.zeros_like(s)))
        return hd.se3_tracking_errors(g, V, gd, Vd, dVd), dV

    t = np.linspace(0.1, 0.9, 7)
    e, dV = errs(t)
    de_g = _fd(lambda s: errs(s)[0].e_g, t)
    de_V = _fd(lambda s: errs(s)[0].e_V, t)
    scale = float(np.abs(de_g).max())
    np.testing.assert_allclose(de_g, np.einsum("...ij,...j->...i", hd.lie.dlog_se3(e.e_g), e.e_V), atol=1e-7 * scale)
    np.testing.assert_allclose(de_V, dV - e.a_d, atol=1e-7 * float(np.abs(de_V).max()))


def test_error_dynamics_to_first_order(rng: np.random.Generator) -> None:
    """ė_g = e_V + ½ ad_{e_g} e_V + O(‖e_g‖²‖e_V‖): scaling both errors by ε, the remainder over ‖e_g‖²‖e_V‖ stays
    constant (to 5 %: its next term is another factor ε² smaller), so the first-order formula is right."""
    xi0, V0 = rng.normal(size=6), rng.normal(size=6)
    ratios = []
    for eps in (1e-1, 5e-2, 2.5e-2):
        xi, V = eps * xi0, eps * V0
        lin = hd.lie.dlog_se3(xi) @ V - V - 0.5 * hd.lie.ad(xi) @ V
        ratios.append(np.linalg.norm(lin) / (np.linalg.norm(xi) ** 2 * np.linalg.norm(V)))
    assert max(ratios) < 1.0 and np.ptp(ratios) < 0.05 * max(ratios)


def test_dlog_se3(rng: np.random.Generator) -> None:
    """dlog against central differences of log(g exp(hV̂)) (1e-8), its series I + ½ad + ad²/12 for a small ξ
    (1e-9, next term ad⁴/720), dlog(ξ)ξ = ξ; batched."""
    for _ in range(5):
        xi = rng.normal(size=6)
        xi[3:] *= 2.5 / max(np.linalg.norm(xi[3:]), 2.5)  # a rotation angle below π, where log is smooth
        V = rng.normal(size=6)
        g = hd.exp_se3(xi)
        fd = (hd.log_se3(g @ hd.exp_se3(H * V)) - hd.log_se3(g @ hd.exp_se3(-H * V))) / (2 * H)
        np.testing.assert_allclose(hd.lie.dlog_se3(xi) @ V, fd, atol=1e-8 * np.abs(fd).max())
        np.testing.assert_allclose(hd.lie.dlog_se3(xi) @ xi, xi, atol=1e-12)
    small = 1e-3 * rng.normal(size=6)
    A = hd.lie.ad(small)
    np.testing.assert_allclose(hd.lie.dlog_se3(small), np.eye(6) + 0.5 * A + A @ A / 12, atol=1e-12)
    batch = rng.normal(size=(3, 1, 2, 6))
    assert hd.lie.dlog_se3(batch).shape == (3, 1, 2, 6, 6)
    np.testing.assert_allclose(hd.lie.dlog_se3(batch)[1, 0, 1], hd.lie.dlog_se3(batch[1, 0, 1]), atol=1e-14)
    with pytest.raises(hd.ShapeError, match=r"xi: expected shape \(\.\.\., 6\), got \(3,\)"):
        hd.lie.dlog_se3(np.zeros(3))


def test_tracking_errors_bad_input() -> None:
    with pytest.raises(hd.InputError, match="g_d: not in SE"):
        hd.se3_tracking_errors(np.eye(4), np.zeros(6), np.ones((4, 4)), np.zeros(6))
    with pytest.raises(hd.ShapeError, match=r"Vb_d: expected shape \(\.\.\., 6\), got \(3,\)"):
        hd.se3_tracking_errors(np.eye(4), np.zeros(6), np.eye(4), np.zeros(3))

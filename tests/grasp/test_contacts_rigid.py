"""The rigid (welded) contact model: B = I_6 (planar I_3), no friction cone (every wrench admissible), and how the
grasp layer handles it (grasp map, hand Jacobian, force closure, optimal contact forces).

References: the adjoint of handdyn.screw (G block = Ad^T of g_oc^-1, a formula independent of the column-by-column
grasp-map code), closed-form optima (a weld makes the friction contacts independent of each other), cvxpy as an
oracle for the mixed rigid / point-contact programs, and the body Jacobian for the hand Jacobian rows.
"""

from __future__ import annotations

import cvxpy as cp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import handdyn as hd

R_X = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # contact z axis = +x


def _rigid(p: list[float], R: np.ndarray = R_X) -> hd.Contact:
    return hd.Contact(hd.make_se3(R, p), "rigid")


def test_wrench_basis_and_grasp_map(rng: np.random.Generator) -> None:
    """B = I_6 and the grasp-map block is Ad^T_{g_oc^-1} (the spatial adjoint of screw.py, to rounding)."""
    for _ in range(20):
        g = hd.make_se3(hd.exp_so3(rng.normal(size=3)), rng.normal(size=3) * 0.1)
        c = hd.Contact(g, "rigid")
        assert c.m == 6 and c.columns == (0, 1, 2, 3, 4, 5)
        np.testing.assert_array_equal(hd.wrench_basis(c), np.eye(6))
        np.testing.assert_allclose(c.G, hd.adjoint_inv(g).T, atol=1e-15)
    np.testing.assert_array_equal(hd.wrench_basis("rigid", planar=True), np.eye(3))
    # planar: (f_x, f_y, tau_z) at the contact -> (R f, tau + p x R f) at the object origin
    a = 0.4
    g2 = np.array([[np.cos(a), -np.sin(a), 0.1], [np.sin(a), np.cos(a), 0.2], [0.0, 0.0, 1.0]])
    c2 = hd.Contact(g2, "rigid")
    f = np.array([0.3, -1.2, 0.05])
    Rf = g2[:2, :2] @ f[:2]
    expect = np.array([Rf[0], Rf[1], f[2] + 0.1 * Rf[1] - 0.2 * Rf[0]])
    np.testing.assert_allclose(c2.G @ f, expect, atol=1e-15)
    # batched frames through grasp_map(frames, model="rigid") agree with the Contact blocks
    frames = np.stack([hd.make_se3(hd.exp_so3(rng.normal(size=3)), rng.normal(size=3)) for _ in range(3)])
    G = hd.grasp_map(frames, "rigid")
    np.testing.assert_allclose(G, np.hstack([hd.adjoint_inv(x).T for x in frames]), atol=1e-14)
    assert "rigid" in hd.grasp.CONTACT_MODELS and "rigid" in repr(c)


def test_cone_of_a_rigid_contact() -> None:
    """The whole space: margin and distance +inf everywhere; the dual cone is {0}."""
    cone = hd.FrictionCone("rigid")
    f = np.array([[1.0, -2.0, -3.0, 0.1, 0.0, 5.0], [0.0] * 6])
    np.testing.assert_array_equal(cone.margin(f), [np.inf, np.inf])
    np.testing.assert_array_equal(cone.distance(f), [np.inf, np.inf])
    assert np.all(cone.contains(f))
    dual = cone.dual()
    y = np.zeros(6)
    assert dual.contains(y) and not dual.contains(np.eye(6)[2]) and dual.margin(y) == 0.0
    assert dual.margin(f[0]) == -np.inf
    np.testing.assert_allclose(dual.distance(f[0]), -np.linalg.norm(f[0]))
    with pytest.raises(hd.InputError, match="rigid contact's cone is the whole wrench space"):
        cone.edges(8)
    with pytest.raises(hd.InputError, match=r"a rigid contact has no friction coefficient, got mu=0\.5"):
        hd.Contact(np.eye(4), "rigid", mu=0.5)
    with pytest.raises(hd.InputError, match=r"got 'weld' \(or 'rigid' for a welded contact"):
        hd.Contact(np.eye(4), "weld")
    cs = [_rigid([-0.05, 0, 0]), hd.Contact(hd.make_se3(R_X.T, [0.05, 0, 0]), "point", mu=0.5)]
    m = hd.cone_margins(cs, np.concatenate([np.ones(6), [0.1, 0.0, 1.0]]))
    np.testing.assert_allclose(m, [np.inf, 0.8])
    assert hd.grasp.in_friction_cones(cs, np.concatenate([-np.ones(6), [0.1, 0.0, 1.0]]))


def test_force_closure_with_rigid_contacts() -> None:
    """A weld alone is force-closure with quality +inf; with friction contacts the rigid block balances them, so
    the friction contacts decouple: max t = 1/k_f (each pushes 1/k_f straight along its normal)."""
    r1 = _rigid([-0.05, 0.0, 0.0])
    res = hd.force_closure([r1])
    assert res.is_force_closure and res.quality == np.inf
    both = hd.force_closure([r1, _rigid([0.05, 0.0, 0.0], R_X.T)])
    assert both.is_force_closure and both.quality == np.inf
    pts = [hd.Contact(hd.make_se3(R_X.T, [0.05, y, 0.0]), "point", mu=0.3) for y in (-0.02, 0.02)]
    res = hd.force_closure([r1, *pts])
    assert res.is_force_closure
    np.testing.assert_allclose(res.quality, 0.5, atol=1e-9)  # interior-point tolerance 1e-10 on the margin
    f = res.internal_force
    assert f is not None
    np.testing.assert_allclose(hd.grasp_map([r1, *pts]) @ f, 0.0, atol=1e-12)
    np.testing.assert_allclose(f[[8, 11]], 0.5, atol=1e-9)  # the normals of the point contacts
    # the batched quality sends rigid layouts to the primal program and agrees
    frames = np.stack([c.g_oc for c in (r1, *pts)])
    q = hd.grasp.force_closure_quality(np.stack([frames, frames]), model=["rigid", "point", "point"], mu=0.3)
    np.testing.assert_allclose(q, [0.5, 0.5], atol=1e-9)
    # no finite set of primitive wrenches: the hull test and Ferrari-Canny report an unbounded wrench space
    hull = hd.grasp.force_closure_hull([r1, *pts])
    assert hull.is_force_closure and hull.depth == np.inf
    assert hd.ferrari_canny([r1, *pts]) == np.inf
    with pytest.raises(hd.InputError, match="no finite set of primitive wrenches"):
        hd.grasp.primitive_wrenches([r1, *pts])


def test_optimal_forces_with_rigid_contacts(rng: np.random.Generator) -> None:
    """min ‖f‖ with only welds is the pseudo-inverse solution G⁺F_o; with a point contact too, equal to cvxpy
    (1e-6: the oracle's interior-point accuracy at active cone constraints); max_margin pushes the point contact to
    its bound while the weld balances."""
    cs = [_rigid([-0.05, 0.0, 0.0]), _rigid([0.05, 0.0, 0.0], R_X.T)]
    G = hd.grasp_map(cs)
    for _ in range(5):
        F_o = rng.normal(size=6)
        f = hd.optimal_contact_forces(cs, F_o)
        np.testing.assert_allclose(f, np.linalg.pinv(G) @ F_o, atol=1e-8)
    mixed = [cs[0], hd.Contact(hd.make_se3(R_X.T, [0.05, 0.0, 0.0]), "point", mu=0.3)]
    Gm = hd.grasp_map(mixed)
    for _ in range(5):
        F_o = rng.normal(size=6)
        f = hd.optimal_contact_forces(mixed, F_o)
        x = cp.Variable(9)
        prob = cp.Problem(cp.Minimize(0.5 * cp.sum_squares(x)),
                          [Gm @ x == F_o, cp.norm(x[6:8]) <= 0.3 * x[8]])
        prob.solve(solver=cp.CLARABEL)
        np.testing.assert_allclose(f, x.value, atol=1e-6 * (1 + np.abs(x.value).max()))
    f = hd.optimal_contact_forces(mixed, [0.0, 0.0, 1.0, 0.0, 0.0, 0.0], objective="max_margin", max_normal=4.0)
    np.testing.assert_allclose(hd.cone_margins(mixed, f), [np.inf, 4.0], atol=1e-7)  # solver tolerance
    with pytest.raises(hd.InputError, match="'max_margin' needs at least one contact with a friction cone"):
        hd.grasp.ContactForceSolver(cs, objective="max_margin", max_normal=1.0)


def test_hand_jacobian_rows_of_a_weld(ur5: hd.Chain) -> None:
    """A rigid contact keeps every row: J_h = Ad⁻¹_{g_tc} J^b_{pt} (the body Jacobian of the tool frame moved to
    the contact frame), and the planar weld keeps (v_x, v_y, ω_z)."""
    theta = np.array([0.3, -1.2, 1.5, -0.4, 1.1, 0.2])
    g_tc = hd.make_se3(hd.exp_so3([0.1, 0.2, 0.3]), [0.0, 0.02, 0.1])
    g_pc = hd.forward_kinematics(ur5, theta) @ g_tc
    c = hd.Contact(np.eye(4), "rigid")
    J = hd.grasp.hand_jacobian_from_chains([ur5], [theta], g_pc[None], [c])
    np.testing.assert_allclose(J, hd.adjoint_inv(g_tc) @ hd.body_jacobian(ur5, theta), atol=1e-12)
    arm = hd.planar_chain([0.3, 0.25, 0.1], [1.0, 0.8, 0.3])
    th = np.array([0.4, -0.7, 0.5])
    g = hd.forward_kinematics(arm, th)
    g_pc2 = np.array([[g[0, 0], g[0, 1], g[0, 3]], [g[1, 0], g[1, 1], g[1, 3]], [0.0, 0.0, 1.0]])
    c2 = hd.Contact(np.eye(3), "rigid")
    J2 = hd.grasp.hand_jacobian_from_chains([arm], [th], g_pc2[None], [c2])
    np.testing.assert_allclose(J2, hd.body_jacobian(arm, th)[[0, 1, 5]], atol=1e-12)


@settings(max_examples=20)
@given(st.sampled_from([(), (1,), (3, 1, 2, 1)]), st.integers(0, 2**31 - 1))
def test_batched_rigid_margins_and_grasp_maps(shape: tuple[int, ...], seed: int) -> None:
    """Batch shapes (), (1,), (3, 1, 2, 1): margins of a weld are +inf everywhere, mixed margins keep the friction
    contact's finite margin, and batched grasp maps of welds are the stacked adjoints (to rounding)."""
    r = np.random.default_rng(seed)
    f = r.normal(size=shape + (9,))
    cs = [_rigid([-0.05, 0.0, 0.0]), hd.Contact(hd.make_se3(R_X.T, [0.05, 0.0, 0.0]), "point", mu=0.5)]
    m = hd.cone_margins(cs, f)
    assert m.shape == shape + (2,)
    assert np.all(m[..., 0] == np.inf)
    np.testing.assert_allclose(m[..., 1], f[..., 8] - np.hypot(f[..., 6], f[..., 7]) / 0.5, atol=1e-15)
    frames = hd.make_se3(hd.exp_so3(r.normal(size=shape + (2, 3))), r.normal(size=shape + (2, 3)))
    G = hd.grasp_map(frames, "rigid")
    A = np.swapaxes(hd.adjoint_inv(frames), -1, -2)
    np.testing.assert_allclose(G, np.concatenate([A[..., 0, :, :], A[..., 1, :, :]], axis=-1), atol=1e-14)

"""Contact models and friction cones: wrench bases against the contact models of MLS §5.2, cone margins and
membership, the signed distance against an independent projection (cvxpy), the dual cone by its definition, the
polyhedral approximations, and the input checks."""

from __future__ import annotations

import cvxpy as cp
import numpy as np
import pytest
import scipy.optimize as so
from hypothesis import given
from hypothesis import strategies as st

import handdyn as hd

BATCH_SHAPES = [(), (1,), (3, 1, 2, 1)]
CONES = [
    ("frictionless", {}, False),
    ("point", {"mu": 0.4}, False),
    ("soft", {"mu": 0.7, "gamma": 0.02}, False),
    ("frictionless", {}, True),
    ("point", {"mu": 0.3}, True),
]


def _cone(model: str, kw: dict[str, float], planar: bool) -> hd.FrictionCone:
    return hd.FrictionCone(model, kw.get("mu", 0.0), kw.get("gamma", 0.0), planar)


# ------------------------------------------------------------------------------------------- wrench bases
def test_wrench_bases_are_the_mls_contact_models() -> None:
    I6 = np.eye(6)
    np.testing.assert_array_equal(hd.wrench_basis("frictionless"), I6[:, [2]])
    np.testing.assert_array_equal(hd.wrench_basis("point"), I6[:, :3])
    np.testing.assert_array_equal(hd.wrench_basis("soft"), I6[:, [0, 1, 2, 5]])  # torsion about the normal z
    np.testing.assert_array_equal(hd.wrench_basis("point", planar=True), np.eye(3)[:, :2])
    np.testing.assert_array_equal(hd.wrench_basis("frictionless", planar=True), np.eye(3)[:, [1]])
    c = hd.Contact(np.eye(4), "soft", mu=0.5, gamma=0.01)
    assert c.m == 4 and hd.wrench_basis(c).shape == (6, 4)
    assert hd.Contact(np.eye(3), "point", mu=0.5).m == 2


def test_contact_block_is_the_wrench_of_the_contact_force(rng: np.random.Generator) -> None:
    """c.G f_c equals the wrench computed from first principles: force R f, torque p x R f + torsion n."""
    R = hd.exp_so3(rng.normal(size=3))
    p = rng.normal(size=3)
    c = hd.Contact(hd.make_se3(R, p), "soft", mu=0.5, gamma=0.01)
    f = rng.normal(size=4)
    force = R @ f[:3]
    torque = np.cross(p, force) + f[3] * R[:, 2]
    np.testing.assert_allclose(c.G @ f, np.concatenate([force, torque]), atol=1e-14)  # rounding of 3x3 products
    assert np.allclose(c.normal, R[:, 2]) and np.allclose(c.position, p)


# ------------------------------------------------------------------------------------------- margins
@pytest.mark.parametrize(("model", "kw", "planar"), CONES)
@given(shape=st.sampled_from(BATCH_SHAPES), seed=st.integers(0, 2**32 - 1))
def test_margin_is_the_normal_force_to_spare(
    model: str, kw: dict[str, float], planar: bool, shape: tuple[int, ...], seed: int
) -> None:
    """f − margin·e is on the cone boundary; f − (margin ± δ)·e is inside / outside."""
    rng = np.random.default_rng(seed)
    cone = _cone(model, kw, planar)
    f = rng.normal(size=shape + (cone.m,))
    t = np.asarray(cone.margin(f))
    assert t.shape == shape
    on = f - t[..., None] * cone.normal_direction
    np.testing.assert_allclose(cone.margin(on), 0.0, atol=1e-12)  # margin is exact up to rounding
    d = 1e-6
    assert np.all(cone.contains(f - (t - d)[..., None] * cone.normal_direction))
    assert not np.any(cone.contains(f - (t + d)[..., None] * cone.normal_direction))
    assert np.array_equal(np.asarray(cone.contains(f)), t >= 0)


def test_cone_margins_of_a_grasp(rng: np.random.Generator) -> None:
    cs = hd.systems.three_soft_finger_grasp().contacts
    f = rng.normal(size=(5, 12))
    m = hd.cone_margins(cs, f)
    assert m.shape == (5, 3)
    for i, c in enumerate(cs):
        np.testing.assert_array_equal(m[:, i], c.cone.margin(f[:, 4 * i : 4 * i + 4]))
    np.testing.assert_array_equal(hd.grasp.in_friction_cones(cs, f), np.all(m >= 0, axis=1))


# ------------------------------------------------------------------------------------------- distance
def _cvxpy_cone(model: str, kw: dict[str, float], planar: bool, x: cp.Variable) -> list[cp.Constraint]:
    if model == "frictionless":
        return [x[0] >= 0]
    if planar:
        return [cp.abs(x[0]) <= kw["mu"] * x[1]]
    cons = [cp.norm(x[:2]) <= kw["mu"] * x[2]]
    if model == "soft":
        cons.append(cp.abs(x[3]) <= kw["gamma"] * x[2])
    return cons


@pytest.mark.parametrize(("model", "kw", "planar"), CONES)
def test_distance_outside_is_the_projection_distance(
    model: str, kw: dict[str, float], planar: bool, rng: np.random.Generator
) -> None:
    """Outside the cone, −distance equals ‖f − Π(f)‖ with Π the Euclidean projection computed by cvxpy."""
    cone = _cone(model, kw, planar)
    x = cp.Variable(cone.m)
    par = cp.Parameter(cone.m)
    prob = cp.Problem(cp.Minimize(cp.sum_squares(x - par)), _cvxpy_cone(model, kw, planar, x))
    n = 0
    for _ in range(60):
        f = rng.normal(size=cone.m)
        if cone.contains(f):
            continue
        par.value = f
        prob.solve(solver=cp.CLARABEL, tol_gap_abs=1e-12, tol_gap_rel=1e-12, tol_feas=1e-12)
        ref = float(np.linalg.norm(f - x.value))
        assert cone.distance(f) == pytest.approx(-ref, abs=1e-6)  # cvxpy's projection is accurate to ~1e-7
        n += 1
    assert n >= 10


@pytest.mark.parametrize(("model", "kw", "planar"), CONES)
def test_distance_inside_is_the_largest_ball(
    model: str, kw: dict[str, float], planar: bool, rng: np.random.Generator
) -> None:
    """Inside, the ball of radius distance stays in the cone (sampled) and a slightly larger one does not."""
    cone = _cone(model, kw, planar)
    e = cone.normal_direction
    for _ in range(20):
        f = 3 * e + 0.5 * rng.normal(size=cone.m) * (kw.get("mu", 1.0) if cone.m > 1 else 1.0)
        if not cone.contains(f):
            continue
        d = float(cone.distance(f))
        assert d > 0
        u = rng.normal(size=(4000, cone.m))
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        assert np.all(cone.margin(f + (d * (1 - 1e-9)) * u) >= -1e-12)
        # and the ball of radius d (1 + 1e-3) leaves the cone: minimise the margin over its surface (a local
        # search over directions from the best sampled ones)
        r = d * (1 + 1e-3)

        def worst(x: np.ndarray, r: float = r, f: np.ndarray = f) -> float:
            return float(cone.margin(f + r * x / np.linalg.norm(x))) if np.linalg.norm(x) > 0 else 1.0

        vals = np.asarray(cone.margin(f + r * u))
        starts = u[np.argsort(vals)[:5]]
        best = min(
            float(so.minimize(worst, x0, method="Nelder-Mead", options={"xatol": 1e-10, "fatol": 1e-14}).fun)
            for x0 in starts
        )
        assert best < 0


def test_distance_on_the_axis_of_a_point_cone() -> None:
    cone = hd.FrictionCone("point", mu=0.5)
    # the cone's half-angle is atan(0.5): distance from (0, 0, z) is z sin(atan 0.5) = z 0.5 / sqrt(1.25)
    assert cone.distance([0.0, 0.0, 2.0]) == pytest.approx(2 * 0.5 / np.sqrt(1.25), rel=1e-15)
    assert cone.distance([0.0, 0.0, -2.0]) == pytest.approx(-2.0, rel=1e-15)  # below the apex: to the apex


# ------------------------------------------------------------------------------------------- dual cone
@pytest.mark.parametrize(("model", "kw", "planar"), CONES)
def test_dual_cone_by_definition(model: str, kw: dict[str, float], planar: bool, rng: np.random.Generator) -> None:
    """y ∈ FC* ⟺ yᵀf ≥ 0 for every f ∈ FC (checked on a dense set of cone generators)."""
    cone = _cone(model, kw, planar)
    dual = cone.dual()
    assert dual.dual().dual_cone is False and dual.dual_cone is True
    E = cone.edges(720, inscribed=True)  # generators on the boundary of the cone, 0.5° apart
    for _ in range(300):
        y = rng.normal(size=cone.m)
        worst = float(np.min(E @ y))
        if dual.margin(y) > 1e-3:
            assert worst >= 0
        elif dual.margin(y) < -1e-3:
            assert worst < 0


# ------------------------------------------------------------------------------------------- polyhedral
def test_pyramids_inscribed_and_circumscribed() -> None:
    for cone in (hd.FrictionCone("point", mu=0.6), hd.FrictionCone("soft", mu=0.6, gamma=0.01)):
        Ein = cone.edges(6, inscribed=True)
        Eout = cone.edges(6, inscribed=False)
        assert Ein.shape == ((6, 3) if cone.model == "point" else (12, 4))
        np.testing.assert_allclose(cone.margin(Ein), 0.0, atol=1e-15)  # on the boundary: inside
        assert np.all(np.asarray(cone.margin(Eout)) < 0)  # outside
        # the circumscribed pyramid contains the cone: every boundary generator is a nonnegative combination
        for f in cone.edges(97, inscribed=True):
            _, resid = so.nnls(Eout.T, f)
            assert resid < 1e-12
    planar = hd.FrictionCone("point", mu=0.3, planar=True)
    np.testing.assert_array_equal(planar.edges(4), planar.edges(100, inscribed=False))  # exact in the plane


# ------------------------------------------------------------------------------------------- input checks
def test_contact_errors() -> None:
    g = np.eye(4)
    with pytest.raises(hd.InputError, match="mu: expected a friction coefficient mu for a 'point' contact > 0"):
        hd.Contact(g, "point", mu=-0.5)
    with pytest.raises(hd.InputError, match="mu: a 'point' contact needs a friction coefficient"):
        hd.Contact(g, "point")
    with pytest.raises(hd.InputError, match="model: expected one of 'frictionless', 'point', 'soft', got 'sticky'"):
        hd.Contact(g, "sticky", mu=0.5)
    bad = np.eye(4)
    bad[:3, :3] = [[1.0, 0.1, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    with pytest.raises(hd.InputError, match="g_oc: rotation part is not orthonormal"):
        hd.Contact(bad, "point", mu=0.5)
    refl = np.diag([1.0, 1.0, -1.0, 1.0])
    with pytest.raises(hd.InputError, match="g_oc: rotation part has det R <= 0"):
        hd.Contact(refl, "point", mu=0.5)
    with pytest.raises(hd.ShapeError, match=r"g_oc: expected shape \(4, 4\), or \(3, 3\) for a planar contact"):
        hd.Contact(np.eye(5), "point", mu=0.5)
    with pytest.raises(hd.InputError, match="gamma: a 'soft' contact needs a torsional friction coefficient"):
        hd.Contact(g, "soft", mu=0.5)
    with pytest.raises(hd.InputError, match="gamma: only a 'soft' contact has a torsional coefficient"):
        hd.Contact(g, "point", mu=0.5, gamma=0.01)
    with pytest.raises(hd.InputError, match="mu: a frictionless contact has no friction coefficient"):
        hd.Contact(g, "frictionless", mu=0.5)
    with pytest.raises(hd.InputError, match="a planar contact cannot be 'soft'"):
        hd.Contact(np.eye(3), "soft", mu=0.5, gamma=0.01)
    with pytest.raises(hd.ShapeError, match=r"f: expected shape \(\.\.\., 3\), got \(4,\)"):
        hd.FrictionCone("point", mu=0.5).margin(np.zeros(4))
    with pytest.raises(hd.InputError, match="k: expected an integer number of pyramid edges >= 3"):
        hd.FrictionCone("point", mu=0.5).edges(2)


def test_contact_repr_and_with_frame() -> None:
    c = hd.Contact(hd.make_se3(np.eye(3), [0.0, 0.0, -0.05]), "soft", mu=0.5, gamma=0.01, name="thumb")
    assert "thumb" in repr(c) and "soft" in repr(c) and "mu=0.5" in repr(c)
    c2 = c.with_frame(hd.make_se3(np.eye(3), [0.0, 0.0, 0.05]))
    assert c2.model == "soft" and c2.gamma == 0.01 and c2.position[2] == 0.05
    assert repr(hd.FrictionCone("soft", 0.5, 0.01).dual()).startswith("<FrictionCone dual of soft")

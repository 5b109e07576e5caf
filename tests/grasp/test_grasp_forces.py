"""Internal and optimal contact forces: G f = F_o and the cones, equality with a cvxpy solution of the same
program, the reusable solver against cold solves, infeasible wrenches with their certificate, internal-force
bases, controllable internal forces of the SCARA grasp, and input checks."""

from __future__ import annotations

import cvxpy as cp
import numpy as np
import pytest

import handdyn as hd


def _kw(model: str, mu: float = 0.5, gamma: float = 0.01) -> dict[str, float]:
    return {"frictionless": {}, "point": {"mu": mu}, "soft": {"mu": mu, "gamma": gamma}}[model]


def _fc_grasps(rng: np.random.Generator, n: int) -> list[list[hd.Contact]]:
    """Random force-closure grasps of mixed models."""
    out: list[list[hd.Contact]] = []
    while len(out) < n:
        models = rng.choice(["point", "soft", "point"], size=rng.integers(3, 5))
        g = hd.systems.random_grasp_frames(rng, 1, len(models), spread=0.3)[0]
        cs = [hd.Contact(x, m, **_kw(m, mu=rng.uniform(0.3, 1.0), gamma=0.005)) for x, m in zip(g, models)]
        if hd.force_closure(cs).quality > 0.05:
            out.append(cs)
    return out


def _cvxpy_cones(cs: list[hd.Contact], f: cp.Variable, t: cp.Variable | float = 0.0) -> list[cp.Constraint]:
    cons, o = [], 0
    for c in cs:
        if c.model == "frictionless":
            cons.append(f[o] - t >= 0)
        elif c.planar:
            cons.append(cp.abs(f[o]) <= c.mu * (f[o + 1] - t))
        else:
            cons.append(cp.norm(f[o : o + 2]) <= c.mu * (f[o + 2] - t))
            if c.model == "soft":
                cons.append(cp.abs(f[o + 3]) <= c.gamma * (f[o + 2] - t))
        o += c.m
    return cons


def _normals(cs: list[hd.Contact]) -> list[int]:
    return list(np.cumsum([0] + [c.m for c in cs])[:-1] + [c.cone.normal_index for c in cs])


# cvxpy's Clarabel at 1e-12: with active friction constraints an interior-point solution is accurate only to about
# the square root of its tolerance, so the oracle needs a tight one; it may then report "optimal_inaccurate", and
# its answer is checked for feasibility instead.
_CVX = {"solver": cp.CLARABEL, "tol_gap_abs": 1e-12, "tol_gap_rel": 1e-12, "tol_feas": 1e-12, "max_iter": 400}


def _solve_oracle(prob: cp.Problem) -> None:
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # "Solution may be inaccurate"
        prob.solve(**_CVX)
    assert prob.status in ("optimal", "optimal_inaccurate")


# ------------------------------------------------------------------------------------------- optimal forces
def test_min_norm_forces_equal_cvxpy(rng: np.random.Generator) -> None:
    """Equal to the cvxpy solution to 1e-6; where not (cvxpy stalls near degenerate optima and then reports
    "optimal_inaccurate", ~1e-5 off), ours must be demonstrably better: a strictly lower objective."""
    agree = total = 0
    for cs in _fc_grasps(rng, 12):
        G = hd.grasp_map(cs)
        F_o = rng.normal(size=6) * np.array([1, 1, 1, 0.03, 0.03, 0.03])  # N and N·m at a 5 cm object
        w = rng.uniform(0.5, 2.0, size=G.shape[1])
        for weights in (None, w):
            f = hd.optimal_contact_forces(cs, F_o, weights=weights)
            np.testing.assert_allclose(G @ f, F_o, atol=1e-8)
            assert np.all(hd.cone_margins(cs, f) >= -1e-9)
            x = cp.Variable(G.shape[1])
            W = np.ones(G.shape[1]) if weights is None else weights
            prob = cp.Problem(
                cp.Minimize(0.5 * cp.sum_squares(cp.multiply(W, x))), [G @ x == F_o, *_cvxpy_cones(cs, x)]
            )
            _solve_oracle(prob)
            ours = 0.5 * float(np.sum((W * f) ** 2))
            assert prob.value >= ours - 1e-9 * max(1.0, ours)  # ours is at least as good, up to rounding
            total += 1
            if np.abs(f - x.value).max() <= 1e-6:  # strictly convex: the solutions are unique
                agree += 1
            else:
                assert prob.value > ours + 1e-13 * max(1.0, ours)  # the oracle is the suboptimal one (beyond rounding)
    assert agree >= 0.9 * total


def test_max_margin_forces_equal_cvxpy(rng: np.random.Generator) -> None:
    for cs in _fc_grasps(rng, 8):
        G = hd.grasp_map(cs)
        F_o = rng.normal(size=6) * np.array([1, 1, 1, 0.03, 0.03, 0.03])
        solver = hd.grasp.ContactForceSolver(cs, objective="max_margin", max_normal=10.0)
        x, t = cp.Variable(G.shape[1]), cp.Variable()
        cons = [G @ x == F_o, *_cvxpy_cones(cs, x, t), x[_normals(cs)] <= 10.0]
        prob = cp.Problem(cp.Maximize(t), cons)
        _solve_oracle(prob)
        try:
            f = solver.solve(F_o)
        except hd.InfeasibleError:  # the normal-force bounds are too tight for this wrench: the oracle agrees
            assert float(t.value) < 0
            continue
        # the maximiser need not be unique: compare the optimal margin, and check f attains it
        assert float(hd.cone_margins(cs, f).min()) == pytest.approx(float(t.value), abs=1e-6)
        np.testing.assert_allclose(G @ f, F_o, atol=1e-8)
        assert np.all(f[_normals(cs)] <= 10.0 + 1e-8)


def test_holding_the_three_finger_box_against_gravity() -> None:
    grasp = hd.systems.three_soft_finger_grasp()
    F_o = -grasp.gravity_wrench()
    f = hd.optimal_contact_forces(grasp.contacts, F_o)
    np.testing.assert_allclose(grasp.G @ f, F_o, atol=1e-9)
    # by symmetry the thumb carries half the weight, the two fingers a quarter each, all at the friction limit
    w = 0.2 * 9.81
    np.testing.assert_allclose(f[[0, 4, 8]], [w / 2, w / 4, w / 4], atol=1e-8)
    np.testing.assert_allclose(hd.cone_margins(grasp.contacts, f), 0.0, atol=1e-8)


def test_reusable_solver_equals_cold_solves(rng: np.random.Generator) -> None:
    cs = _fc_grasps(rng, 1)[0]
    solver = hd.grasp.ContactForceSolver(cs)
    polished = hd.grasp.ContactForceSolver(cs, polish=True)
    for _ in range(5):
        # a new grasp map each tick: the object (and its contact frames) rotates a little
        g = hd.exp_se3(0.05 * rng.normal(size=6))
        moved = [c.with_frame(g @ c.g_oc) for c in cs]
        F_o = rng.normal(size=6) * 0.5
        Gm = hd.grasp_map(moved)
        f = solver.solve(F_o, Gm)
        fp = polished.solve(F_o, Gm)
        exact = hd.optimal_contact_forces(moved, F_o)  # a cold one-shot solve, polished to the exact optimum
        np.testing.assert_allclose(fp, exact, atol=1e-9)  # both polished: the same KKT point
        # unpolished, the interior-point answer is within its gap (1e-9 relative) of the optimal objective, hence
        # (strong convexity, modulus 1) within sqrt(2 gap) of the optimum
        scale = max(1.0, float(np.abs(exact).max()))
        assert 0.5 * f @ f - 0.5 * exact @ exact <= 1e-8 * scale**2
        np.testing.assert_allclose(f, exact, atol=2e-4 * scale)
        assert solver.info["status"] in ("Solved", "AlmostSolved") and polished.info["polished"]
    # without G the last one given stays in place
    np.testing.assert_allclose(solver.solve(F_o, check=False), f, atol=1e-12)


def test_planar_forces() -> None:
    grasp = hd.systems.planar_two_finger_grasp()
    F_o = -grasp.gravity_wrench()
    f = hd.optimal_contact_forces(grasp.contacts, F_o)
    np.testing.assert_allclose(grasp.G @ f, F_o, atol=1e-9)
    # each finger carries half the weight tangentially and squeezes with weight / (2 mu)
    np.testing.assert_allclose(np.abs(f), [0.1 * 9.81 / 2, 0.1 * 9.81 / 2 / 0.5] * 2, atol=1e-8)


def test_infeasible_wrench_raises_with_a_certificate() -> None:
    face = [
        hd.Contact(hd.make_se3(np.eye(3), [x, y, -0.05]), "point", mu=0.5) for x in (-0.03, 0.03) for y in (-0.03, 0.03)
    ]
    F_o = np.array([0.0, 0.0, -1.0, 0.0, 0.0, 0.0])  # pulling the box down, away from the fingers pushing up
    with pytest.raises(
        hd.InfeasibleError, match="no forces inside the friction cones produce the wanted wrench"
    ) as err:
        hd.optimal_contact_forces(face, F_o)
    d = err.value.direction  # the tendon solver's sign: d . (G f) <= 0 for every f in the cones, d . F_o > 0
    assert d is not None and float(d @ F_o) > 0  # the certificate separates F_o ...
    Gt_d = hd.grasp_map(face).T @ d
    for i, c in enumerate(face):  # ... from G(FC): -G^T d lies in the dual cones
        assert c.cone.dual().margin(-Gt_d[3 * i : 3 * i + 3]) >= -1e-7
    # too much tangential force for the normal-force bounds
    pair = hd.systems.scara_two_finger_grasp().contacts
    with pytest.raises(hd.InfeasibleError, match="normal-force bounds"):
        hd.optimal_contact_forces(pair, [0, 0, 50.0, 0, 0, 0], max_normal=1.0)
    with pytest.raises(hd.InfeasibleError, match="needs forces outside the friction cones"):
        hd.optimal_contact_forces(face, F_o, objective="max_margin", max_normal=5.0)


def test_contact_force_errors() -> None:
    cs = hd.systems.three_soft_finger_grasp().contacts
    with pytest.raises(hd.InputError, match="max_normal: the 'max_margin' objective needs bounds"):
        hd.grasp.ContactForceSolver(cs, objective="max_margin")
    with pytest.raises(hd.InputError, match="objective: expected 'min_norm' or 'max_margin'"):
        hd.grasp.ContactForceSolver(cs, objective="min_work")
    with pytest.raises(hd.ShapeError, match=r"weights: expected shape \(12,\) or \(12, 12\)"):
        hd.grasp.ContactForceSolver(cs, weights=np.ones(3))
    with pytest.raises(hd.ShapeError, match=r"F_o: expected shape \(6,\)"):
        hd.optimal_contact_forces(cs, np.zeros(3))
    with pytest.raises(hd.InputError, match="contacts: expected at least one contact"):
        hd.optimal_contact_forces([], np.zeros(6))


# ------------------------------------------------------------------------------------------- internal forces
def test_internal_forces(rng: np.random.Generator) -> None:
    grasp = hd.systems.three_soft_finger_grasp()
    N = hd.internal_force_basis(grasp.G)
    assert N.shape == (12, 6)
    np.testing.assert_allclose(N.T @ N, np.eye(6), atol=1e-14)
    np.testing.assert_allclose(grasp.G @ N, 0.0, atol=1e-15)
    f, t = hd.grasp.max_margin_internal_force(grasp.contacts)
    r = hd.force_closure(grasp.contacts)
    np.testing.assert_allclose(f, r.internal_force, atol=0)
    assert t == pytest.approx(r.quality, abs=1e-15) and t > 0
    with pytest.raises(hd.InfeasibleError, match="no strictly internal force exists"):
        hd.grasp.max_margin_internal_force(
            [hd.Contact(hd.make_se3(np.eye(3), [0.01 * i, 0, 0]), "point", mu=0.5) for i in range(3)]
        )


def test_controllable_internal_forces_of_the_scara_grasp() -> None:
    grasp = hd.systems.scara_two_finger_grasp()
    G, J = grasp.G, grasp.J_h()
    C = hd.controllable_internal_forces(G, J)
    assert hd.internal_force_basis(G).shape == (8, 2) and C.shape == (8, 1)
    np.testing.assert_allclose(G @ C, 0.0, atol=1e-14)  # internal ...
    P = J @ np.linalg.pinv(J)
    np.testing.assert_allclose(P @ C, C, atol=1e-12)  # ... and produced by joint torques (in range J_h)
    # it is the squeeze: equal normal forces, no tangential force or torsion
    np.testing.assert_allclose(np.abs(C[:, 0]), np.array([0, 0, 1, 0, 0, 0, 1, 0]) / np.sqrt(2), atol=1e-12)

"""The compiled single-call cone programs against Clarabel: the force-closure margin program
(``_compiled.fc_margin``, the path of ``force_closure``) on random grasps of every contact model."""

from __future__ import annotations

import numpy as np
import pytest

import handdyn as hd
from handdyn import _compiled as _k
from handdyn.grasp._closure import _max_margin, _max_margin_clarabel
from handdyn.grasp._conic._structure import structure_of
from handdyn.grasp._map import RANK_RTOL


def _kw(model: str, rng: np.random.Generator) -> dict[str, float]:
    mu = float(rng.uniform(0.3, 1.0))
    return {"frictionless": {}, "point": {"mu": mu}, "soft": {"mu": mu, "gamma": 0.01}}[model]


def _random_grasps(rng: np.random.Generator, n: int, planar: bool = False) -> list[list[hd.Contact]]:
    out = []
    for _ in range(n):
        k = int(rng.integers(3, 6))
        models = rng.choice(["point", "soft", "frictionless"] if not planar else ["point", "frictionless"], size=k)
        if planar:
            frames = []
            for _ in range(k):
                a, r = rng.uniform(-np.pi, np.pi), rng.uniform(0.02, 0.1)
                th = a + np.pi / 2 + rng.normal(scale=0.3)  # contact y axis (normal) roughly inwards
                c, s = np.cos(th), np.sin(th)
                frames.append(np.array([[s, c, r * np.cos(a)], [-c, s, r * np.sin(a)], [0, 0, 1.0]]))
        else:
            frames = list(hd.systems.random_grasp_frames(rng, 1, k, spread=0.5)[0])
        out.append([hd.Contact(g, str(m), **_kw(str(m), rng)) for g, m in zip(frames, models)])
    return out


def test_compiled_margin_program_equals_clarabel(rng: np.random.Generator) -> None:
    """Same t* as Clarabel to 1e-8 (both solve to 1e-10; a soft finger's torsion margin |f₄|/γ amplifies the
    feasibility error by 1/γ = 100), and a certificate that holds from the definitions: G f = 0 to rounding
    (1e-14 relative: f is built in a basis of N(G)), normal forces summing to 1, margins ≥ the reported t*."""
    used = 0
    for planar in (False, True):
        for cs in _random_grasps(rng, 60, planar):
            G = hd.grasp_map(cs)
            st = structure_of(cs)
            r1, f1, t1, m1 = _max_margin(G, st)
            r2, _, t2, _ = _max_margin_clarabel(G, st)
            assert r1 == r2
            if t2 == -np.inf:
                assert t1 == -np.inf
                continue
            assert abs(t1 - t2) <= 1e-8 * max(1.0, abs(t2)), (t1, t2)
            assert f1 is not None and m1 is not None
            assert np.linalg.norm(G @ f1) <= 1e-14 * np.linalg.norm(G) * np.linalg.norm(f1) + 1e-300
            assert abs(float(st.e @ f1) - 1.0) < 1e-13
            np.testing.assert_allclose(m1, hd.cone_margins(cs, f1), atol=1e-15)
            f = np.empty(st.layout.m)
            _, status, _ = _k.fc_margin(G, st.Phi_b, st.e, st.n_soc, st.layout.k, RANK_RTOL, f)
            used += status == 0
    assert used >= 60  # the compiled path decides most of them (the rest: rank-deficient G, Clarabel)


def test_force_closure_verdicts_unchanged_by_the_compiled_path(rng: np.random.Generator) -> None:
    for cs in _random_grasps(rng, 40):
        r = hd.force_closure(cs)
        _, _, t2, _ = _max_margin_clarabel(hd.grasp_map(cs), structure_of(cs))
        if abs(t2 - hd.grasp.MARGIN_TOL) > 1e-7:  # away from the boundary the verdicts agree
            assert r.is_force_closure == (r.surjective and t2 > hd.grasp.MARGIN_TOL)


# ------------------------------------------------------------------------------------------- contact forces
def _fc_grasp(rng: np.random.Generator) -> list[hd.Contact]:
    while True:
        models = rng.choice(["point", "soft"], size=int(rng.integers(3, 5)))
        g = hd.systems.random_grasp_frames(rng, 1, len(models), spread=0.3)[0]
        cs = [hd.Contact(x, str(m), **_kw(str(m), rng)) for x, m in zip(g, models)]
        if hd.force_closure(cs).quality > 0.05:
            return cs


def _clarabel_forces(solver: hd.grasp.ContactForceSolver, F_o: np.ndarray) -> np.ndarray:
    """The same program by Clarabel alone (the fallback path), polished to its exact optimum."""
    qp = solver._qp
    solver._qp = None
    try:
        return solver.solve(F_o)
    finally:
        solver._qp = qp


def test_compiled_contact_forces_equal_clarabel(rng: np.random.Generator) -> None:
    """The compiled path (interior point, then Newton on its active set) equals Clarabel's answer polished to
    the exact optimum to 1e-9 (both are KKT points of the same strictly convex program, exact to 1e-11 relative;
    the rest is the conditioning of the KKT system); warm re-solves (a moved grasp, a new wrench) equal cold ones."""
    exact = 0
    for _ in range(15):
        cs = _fc_grasp(rng)
        F_o = rng.normal(size=6) * np.array([1, 1, 1, 0.03, 0.03, 0.03])
        for kw in ({}, {"max_normal": 200.0}, {"weights": rng.uniform(0.5, 2.0, size=sum(c.m for c in cs))}):
            solver = hd.grasp.ContactForceSolver(cs, polish=True, **kw)  # type: ignore[arg-type]
            f = solver.solve(F_o)
            exact += solver.info["solver"] == "interior point (compiled)" and solver.info["polished"]
            ref = _clarabel_forces(hd.grasp.ContactForceSolver(cs, polish=True, **kw), F_o)  # type: ignore[arg-type]
            scale = max(1.0, float(np.abs(ref).max()))
            np.testing.assert_allclose(f, ref, atol=1e-9 * scale)
            for _ in range(3):  # warm: the object turns a little, the wrench changes
                g = hd.exp_se3(0.05 * rng.normal(size=6))  # the object frame moves: still force-closure
                moved = [c.with_frame(g @ c.g_oc) for c in cs]
                G = hd.grasp_map(moved)
                F2 = F_o + 0.05 * rng.normal(size=6)
                fw = solver.solve(F2, G)
                cold = hd.grasp.ContactForceSolver(moved, polish=True, **kw).solve(F2)  # type: ignore[arg-type]
                np.testing.assert_allclose(fw, cold, atol=1e-9 * scale)
                np.testing.assert_allclose(G @ fw, F2, atol=1e-10 * scale)
    assert exact >= 40  # of 45: the compiled path, not the fallback, answers


def _check_certificate(cs: list[hd.Contact], G: np.ndarray, F_o: np.ndarray, d: np.ndarray,
                       max_normal: float | None) -> None:
    """d . (G_i g) <= 0 for every generator g of every cone (64-edge circumscribed pyramids, unit normal force, and
    the torsion interval; the circumscribed pyramid contains the cone), and d . F_o > the largest d . (G f) of an
    admissible f (0 without bounds; with bounds, from the same generators scaled to the bound)."""
    assert d is not None and abs(float(np.linalg.norm(d)) - 1.0) < 1e-12
    o = 0
    best = 0.0
    for c in cs:
        E = c.cone.edges(64, inscribed=False)  # generators with normal component 1
        vals = E @ (G[:, o : o + c.m].T @ d)
        if max_normal is None:
            assert float(vals.max()) <= 1e-7, (c.model, float(vals.max()))
        best += max_normal * max(0.0, float(vals.max())) if max_normal is not None else 0.0
        o += c.m
    assert float(d @ F_o) > best + 1e-9


def test_infeasible_contact_forces_report_a_certificate(rng: np.random.Generator) -> None:
    """Wrenches no cone combination produces: pulling a box away from fingers on one face, and random grasps
    asked for a wrench outside their cone image (a grasp of 2-3 contacts on one side); with normal-force bounds, a
    wrench beyond what the bounds allow. The error's direction is checked from the definitions, and the
    controller's warm cone program (WarmConeQP) reports the same."""
    face = [hd.Contact(hd.make_se3(np.eye(3), [x, y, -0.05]), "point", mu=0.5)
            for x in (-0.03, 0.03) for y in (-0.03, 0.03)]
    cases: list[tuple[list[hd.Contact], np.ndarray, float | None]] = [
        (face, np.array([0.0, 0.0, -1.0, 0.0, 0.0, 0.0]), None),
        (face, np.array([3.0, 0.0, 1.0, 0.0, 0.0, 0.0]), None),  # too much tangential force for μ = 0.5
        (face, np.array([0.0, 0.0, 9.0, 0.0, 0.0, 0.0]), 2.0),  # 4 × 2 N < 9 N
    ]
    for _ in range(6):  # a few contacts whose normals all point up: a downward pull is infeasible
        k = int(rng.integers(2, 4))
        cs = [hd.Contact(hd.make_se3(hd.exp_so3(0.2 * rng.normal(size=3)), rng.uniform(-0.05, 0.05, 3)),
                         str(m), **_kw(str(m), rng)) for m in rng.choice(["point", "soft"], size=k)]
        cases.append((cs, np.r_[rng.normal(size=2) * 0.1, -1.0, rng.normal(size=3) * 0.01], None))
    for cs, F_o, fmax in cases:
        G = hd.grasp_map(cs)
        with pytest.raises(hd.InfeasibleError, match=r"along the wrench direction d = .* d \. F_o = ") as err:
            hd.optimal_contact_forces(cs, F_o, max_normal=fmax)
        _check_certificate(cs, G, F_o, err.value.direction, fmax)
        offsets = list(np.cumsum([0] + [c.m for c in cs]))
        qp = hd.grasp.WarmConeQP(cs, offsets, fmax, hd.grasp.ContactForceSolver(cs, max_normal=fmax))
        with pytest.raises(hd.InfeasibleError, match="along the wrench direction") as err2:
            qp.solve(F_o, G, np.zeros(offsets[-1]))
        _check_certificate(cs, G, F_o, err2.value.direction, fmax)


# ------------------------------------------------------------------------------------------- threads
@pytest.mark.parametrize("model, k, kw", [("point", 4, {"mu": 0.5}), ("soft", 3, {"mu": 0.5, "gamma": 0.005})])
def test_threaded_quality_equals_single_threaded_bit_for_bit(model: str, k: int, kw: dict,
                                                             rng: np.random.Generator) -> None:
    """threads=2 and 3 give the same bits as one thread: each grasp's arithmetic does not depend on its chunk."""
    frames = hd.systems.random_grasp_frames(rng, 700, k)
    q1 = hd.grasp.force_closure_quality(frames, model, **kw)
    for threads in (2, 3):
        np.testing.assert_array_equal(hd.grasp.force_closure_quality(frames, model, threads=threads, **kw), q1)
    with pytest.raises(hd.InputError, match="threads: expected a positive int or None, got 0"):
        hd.grasp.force_closure_quality(frames, model, threads=0, **kw)

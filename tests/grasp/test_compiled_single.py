"""The compiled single-call cone programs against Clarabel: the force-closure margin program
(``_compiled.fc_margin``, the path of ``force_closure``) on random grasps of every contact model."""

from __future__ import annotations

import numpy as np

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

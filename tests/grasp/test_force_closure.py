"""Force closure: the known verdicts of the issue, certificates checked from their definitions, the margin against
cvxpy, the exact test against the independent convex-hull test on > 1,000 random grasps, the batched quality
against the single-grasp function, the Ferrari–Canny ε against closed forms and the support function, input
checks."""

from __future__ import annotations

import cvxpy as cp
import numpy as np
import pytest

import handdyn as hd
from handdyn.grasp._map import RANK_RTOL

RX = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # contact z axis along +x


def _pair(model: str, **kw: float) -> list[hd.Contact]:
    """Two antipodal contacts on the ±x faces of a box of width 0.1 m."""
    return [
        hd.Contact(hd.make_se3(RX, [-0.05, 0, 0]), model, **kw),
        hd.Contact(hd.make_se3(RX.T, [0.05, 0, 0]), model, **kw),
    ]


def _se2(angle: float, p: list[float]) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, p[0]], [s, c, p[1]], [0.0, 0.0, 1.0]])


def _kw(model: str, mu: float = 0.5, gamma: float = 0.01) -> dict[str, float]:
    return {"frictionless": {}, "point": {"mu": mu}, "soft": {"mu": mu, "gamma": gamma}}[model]


def _check_certificate(cs: list[hd.Contact], r: hd.grasp.ForceClosureResult) -> None:
    """The certificate, checked from the definitions: G f = 0 to 1e-9 and every force strictly inside its cone."""
    f = r.internal_force
    assert f is not None
    assert np.linalg.norm(hd.grasp_map(cs) @ f) < 1e-9
    margins = hd.cone_margins(cs, f)
    assert np.all(margins > 0)
    assert min(float(c.cone.distance(f[o : o + c.m])) for c, o in zip(cs, np.cumsum([0] + [c.m for c in cs]))) > 0
    normals = [f[o + c.cone.normal_index] for c, o in zip(cs, np.cumsum([0] + [c.m for c in cs]))]
    assert sum(normals) == pytest.approx(1.0, abs=1e-9)  # the normalisation of the margin program
    assert float(margins.min()) == pytest.approx(r.margin, abs=1e-12)


# ------------------------------------------------------------------------------------------- known verdicts
def test_two_antipodal_soft_fingers_are_force_closure() -> None:
    cs = _pair("soft", mu=0.5, gamma=0.01)
    r = hd.force_closure(cs)
    assert r.is_force_closure and r.rank == 6
    assert r.quality == pytest.approx(0.5, abs=1e-8)  # pure squeeze: each normal force 1/2, no tangential force
    _check_certificate(cs, r)
    assert hd.grasp.force_closure_hull(cs, 8).is_force_closure


def test_two_antipodal_point_contacts_are_not_force_closure_in_space_but_are_in_the_plane() -> None:
    r = hd.force_closure(_pair("point", mu=0.5))
    assert not r.is_force_closure and r.rank == 5  # the object can spin about the line through the contacts
    assert r.quality == 0.0 and r.margin > 0.4  # yet a strictly internal force (the squeeze) exists
    assert "rank 5 < 6" in r.reason
    assert not hd.grasp.force_closure_hull(_pair("point", mu=0.5)).is_force_closure
    planar = [
        hd.Contact(_se2(-np.pi / 2, [-0.05, 0.0]), "point", mu=0.5),
        hd.Contact(_se2(np.pi / 2, [0.05, 0.0]), "point", mu=0.5),
    ]
    rp = hd.force_closure(planar)
    assert rp.is_force_closure and rp.rank == 3 and rp.quality == pytest.approx(0.5, abs=1e-8)
    _check_certificate(planar, rp)
    assert hd.grasp.force_closure_hull(planar).is_force_closure


def test_two_frictionless_fingers_are_not_force_closure() -> None:
    r = hd.force_closure(_pair("frictionless"))
    assert not r.is_force_closure and r.rank == 1
    planar = [
        hd.Contact(_se2(-np.pi / 2, [-0.05, 0.0]), "frictionless"),
        hd.Contact(_se2(np.pi / 2, [0.05, 0.0]), "frictionless"),
    ]
    assert not hd.force_closure(planar).is_force_closure


def test_four_contacts_on_one_face_are_not_force_closure() -> None:
    cs = [
        hd.Contact(hd.make_se3(np.eye(3), [x, y, -0.05]), "point", mu=0.8) for x in (-0.03, 0.03) for y in (-0.03, 0.03)
    ]
    r = hd.force_closure(cs)
    assert r.rank == 6  # G is surjective: friction resists every wrench direction locally ...
    assert not r.is_force_closure and r.quality == -np.inf  # ... but nothing can pull the box off the face
    assert r.internal_force is None
    assert not hd.grasp.force_closure_hull(cs).is_force_closure
    soft = [c.with_frame(c.g_oc) for c in cs]
    assert not hd.force_closure(soft).is_force_closure


def test_three_soft_fingers_around_a_box_are_force_closure() -> None:
    grasp = hd.systems.three_soft_finger_grasp()
    r = hd.force_closure(grasp.contacts)
    assert r.is_force_closure and r.quality > 0.2
    _check_certificate(list(grasp.contacts), r)
    assert hd.grasp.force_closure_hull(grasp.contacts).is_force_closure
    assert "yes" in str(r)


# ------------------------------------------------------------------------------------------- against cvxpy
def _cvxpy_margin(cs: list[hd.Contact]) -> float:
    """The margin program written directly in cvxpy: variables f and t, constraints from the cone definitions."""
    G = hd.grasp_map(cs)
    f = cp.Variable(G.shape[1])
    t = cp.Variable()
    cons = [G @ f == 0]
    normals = []
    o = 0
    for c in cs:
        if c.model == "frictionless":
            n = f[o]
            cons.append(n - t >= 0)
        elif c.planar:
            n = f[o + 1]
            cons.append(cp.abs(f[o]) <= c.mu * (n - t))
        else:
            n = f[o + 2]
            cons.append(cp.norm(f[o : o + 2]) <= c.mu * (n - t))
            if c.model == "soft":
                cons.append(cp.abs(f[o + 3]) <= c.gamma * (n - t))
        normals.append(n)
        o += c.m
    cons.append(sum(normals) == 1)
    prob = cp.Problem(cp.Maximize(t), cons)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # tight tolerances may end in "optimal_inaccurate" (~1e-9)
        prob.solve(solver=cp.CLARABEL, tol_gap_abs=1e-10, tol_gap_rel=1e-10, tol_feas=1e-10)
    assert prob.status in ("optimal", "optimal_inaccurate")
    return float(t.value)


def test_margin_equals_cvxpy(rng: np.random.Generator) -> None:
    for i in range(30):
        model = ("point", "soft", "frictionless")[i % 3]
        k = {"point": 3, "soft": 2, "frictionless": 7}[model]
        frames = hd.systems.random_grasp_frames(rng, 1, k)[0]
        cs = [hd.Contact(g, model, **_kw(model, mu=rng.uniform(0.2, 1.0))) for g in frames]
        r = hd.force_closure(cs)
        if r.margin == -np.inf:
            continue
        assert r.margin == pytest.approx(_cvxpy_margin(cs), abs=1e-6)  # both solvers converge to ~1e-9


# ------------------------------------------------------------------------------------------- cross-check
def test_exact_and_convex_hull_tests_agree_on_random_grasps(rng: np.random.Generator) -> None:
    """The exact test (SOCP, Clarabel) against the convex hull of the primitive wrenches (Qhull): inscribed
    pyramids closed ⇒ closed ⇒ circumscribed pyramids closed, on every grasp; on the grasps where both pyramids
    agree (away from the boundary), the verdicts are equal. Planar and frictionless cones are polyhedral, so
    there every grasp away from the boundary must agree."""
    cases = [
        ("point", 3, False, 700),
        ("soft", 2, False, 150),
        ("frictionless", 7, False, 150),
        ("point", 2, True, 150),
        ("point", 3, True, 100),
    ]
    decided = fc = 0
    for model, k, planar, n in cases:
        frames = hd.systems.random_grasp_frames(rng, n, k, planar=planar, spread=0.5)
        mus = rng.uniform(0.2, 1.0, size=n)
        for g, mu in zip(frames, mus):
            cs = [hd.Contact(x, model, **_kw(model, mu=mu, gamma=0.002)) for x in g]
            exact = hd.force_closure(cs)
            inner = hd.grasp.force_closure_hull(cs, 6, inscribed=True)
            if inner.is_force_closure:
                assert exact.is_force_closure
            outer = (
                hd.grasp.force_closure_hull(cs, 6, inscribed=False)
                if model in ("point", "soft") and not planar
                else inner
            )
            if not outer.is_force_closure:
                assert not exact.is_force_closure
            if inner.is_force_closure == outer.is_force_closure and abs(exact.quality) > 1e-6:
                decided += 1
                fc += exact.is_force_closure
                assert exact.is_force_closure == inner.is_force_closure
    assert decided >= 1000
    assert 100 < fc < decided - 100  # both verdicts are well represented


# ------------------------------------------------------------------------------------------- batched
@pytest.mark.parametrize(
    ("model", "k", "planar", "kw"),
    [
        ("point", 4, False, {"mu": 0.5}),
        ("soft", 3, False, {"mu": 0.4, "gamma": 0.004}),
        (["soft", "point", "frictionless", "point"], 4, False, {"mu": [0.5, 0.7, 0.0, 0.3], "gamma": [0.01, 0, 0, 0]}),
        ("point", 3, True, {"mu": 0.3}),
        ("frictionless", 8, False, {}),
    ],
)
def test_batched_quality_equals_single(model: object, k: int, planar: bool, kw: dict, rng: np.random.Generator) -> None:
    frames = hd.systems.random_grasp_frames(rng, 120, k, planar=planar)
    if not planar:  # add items that take the other paths: antipodal contacts (rank-deficient G) and one face
        frames[0, :2] = np.array([hd.make_se3(RX, [-0.05, 0, 0]), hd.make_se3(RX.T, [0.05, 0, 0])])
        frames[0, 2:] = frames[0, [i % 2 for i in range(k - 2)]]
        frames[1] = hd.make_se3(np.eye(3), [0.0, 0.0, -0.05])
        frames[1, :, 0, 3] = np.linspace(-0.03, 0.03, k)
    q = hd.grasp.force_closure_quality(frames.reshape((4, 30) + frames.shape[1:]), model, **kw)
    assert q.shape == (4, 30)
    models = [model] * k if isinstance(model, str) else model
    mus = np.broadcast_to(kw.get("mu", 0.0), (k,))
    gammas = np.broadcast_to(kw.get("gamma", 0.0), (k,))
    for i, g in enumerate(frames):
        cs = [
            hd.Contact(
                x,
                m,
                **{
                    n: v
                    for n, v in (("mu", mu), ("gamma", ga))
                    if (n == "mu" and m != "frictionless") or (n == "gamma" and m == "soft")
                },
            )
            for x, m, mu, ga in zip(g, models, mus, gammas)
        ]
        ref = hd.force_closure(cs).quality
        got = q.reshape(-1)[i]
        if ref == -np.inf:
            assert got == -np.inf
        else:
            assert got == pytest.approx(ref, abs=1e-7)  # IPM vs Clarabel, both to ~1e-9 on the duality gap
    assert q.reshape(-1)[1] in (-np.inf, 0.0) or planar
    # a single grasp returns a float
    single = hd.grasp.force_closure_quality(frames[5], model, **kw)
    assert isinstance(single, float)


def _contacts_of(frames: np.ndarray, models: list[str], mus: np.ndarray, gammas: np.ndarray) -> list[hd.Contact]:
    out = []
    for g, m, mu, ga in zip(frames, models, mus, gammas):
        kw = {"frictionless": {}, "point": {"mu": mu}, "soft": {"mu": mu, "gamma": ga}}[m]
        out.append(hd.Contact(g, m, **kw))
    return out


@pytest.mark.parametrize(
    ("models", "planar", "n", "per_item"),
    [
        (["point"] * 3, False, 500, False),
        (["soft", "point", "frictionless", "point"], False, 500, True),
        (["soft"] * 2, False, 300, True),
        (["point", "frictionless", "point"], True, 400, True),
        (["frictionless"] * 7, False, 300, False),
    ],
)
def test_compiled_batch_equals_single_on_a_large_random_batch(
    models: list[str], planar: bool, n: int, per_item: bool, rng: np.random.Generator, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Every item of a large random batch, with rank-deficient items (all contacts at two antipodal points, or at
    one point) and items without an internal force of positive normal sum (all contacts on one face), against
    force_closure on Contact objects; and the compiled interior-point method, not the Clarabel fallback, must be
    what solved every full-rank item."""
    k = len(models)
    frames = hd.systems.random_grasp_frames(rng, n, k, planar=planar, spread=0.5)
    special = rng.choice(n, size=3 * (n // 20), replace=False).reshape(3, -1)
    if planar:
        pair = np.array([_se2(-np.pi / 2, [-0.05, 0.0]), _se2(np.pi / 2, [0.05, 0.0])])
        face = np.array([_se2(0.0, [x, -0.05]) for x in np.linspace(-0.03, 0.03, k)])
    else:
        pair = np.array([hd.make_se3(RX, [-0.05, 0, 0]), hd.make_se3(RX.T, [0.05, 0, 0])])
        a = 2 * np.pi * np.arange(k) / k
        face = np.array([hd.make_se3(np.eye(3), [0.03 * np.cos(t), 0.03 * np.sin(t), -0.05]) for t in a])
    frames[special[0]] = pair[[i % 2 for i in range(k)]]  # two antipodal points (rank 5 for point contacts)
    frames[special[1]] = frames[special[1], :1]  # every contact at one frame: rank-deficient, no internal force
    frames[special[2]] = face  # one face: nothing can pull the object off it
    shape = (n, k) if per_item else (k,)
    mus = np.where([m == "frictionless" for m in models], 0.0, rng.uniform(0.2, 1.0, size=shape))
    gammas = np.where([m == "soft" for m in models], rng.uniform(0.005, 0.05, size=shape), 0.0)
    from handdyn.grasp import _closure as closure

    calls = {"n": 0}
    single = closure._max_margin

    def counted(*args: object) -> object:
        calls["n"] += 1
        return single(*args)  # type: ignore[arg-type]

    monkeypatch.setattr(closure, "_max_margin", counted)
    batch = (2, n // 2)
    coeff = (lambda a: a.reshape(batch + (k,))) if per_item else (lambda a: a)
    q = hd.grasp.force_closure_quality(
        frames.reshape(batch + frames.shape[1:]), models, mu=coeff(mus), gamma=coeff(gammas)
    )
    monkeypatch.undo()
    assert q.shape == (2, n // 2)
    q = q.reshape(-1)
    mu_b = np.broadcast_to(mus, (n, k))
    ga_b = np.broadcast_to(gammas, (n, k))
    rank_deficient = n_inf = fallback = 0
    for i in range(n):
        r = hd.force_closure(_contacts_of(frames[i], models, mu_b[i], ga_b[i]))
        rank_deficient += not r.surjective
        fallback += not r.surjective or r.margin == -np.inf
        if r.quality == -np.inf:
            n_inf += 1
            assert q[i] == -np.inf
        else:
            # IPM (duality gap 1e-9) vs Clarabel (1e-10); the single path reports the smallest margin of Clarabel's
            # f, whose torsion term |f4|/γ carries Clarabel's feasibility error amplified by 1/γ (≤ 200 here)
            assert q[i] == pytest.approx(r.quality, abs=1e-7)
    # the Clarabel path took the rank-deficient items, those without an internal force (where the dual program that
    # the compiled method solves is unbounded, so that it cannot converge) and at most 1 % of the others (badly
    # scaled items with t* of some -100 can stall above the stopping tolerances; the fallback solves them exactly)
    assert fallback <= calls["n"] <= fallback + n // 100
    assert rank_deficient >= n // 20 and n_inf >= n // 20  # the special items are there ...
    assert np.sum(q > hd.grasp.MARGIN_TOL) >= n // 20 or models == ["frictionless"] * 7  # ... and closed grasps too


def test_batched_quality_of_moved_rank_deficient_grasps(rng: np.random.Generator) -> None:
    """Antipodal point-contact pairs (rank 5: the object can spin about the line through them) moved by random rigid
    motions, so that no entry of G is exactly zero: the batch must find the rank deficiency for every one (quality
    min(t*, 0) = 0, not the t* > 0 of the squeeze), as force_closure does."""
    n = 200
    g_oc = np.array([hd.make_se3(RX, [-0.05, 0, 0]), hd.make_se3(RX.T, [0.05, 0, 0])])[[0, 1, 0]]
    spin = hd.exp_se3(np.concatenate([np.zeros((n, 3)), rng.uniform(-np.pi, np.pi, size=(n, 1)) * [[0, 0, 1]]], 1))
    move = hd.exp_se3(np.concatenate([0.02 * rng.normal(size=(n, 3)), rng.normal(size=(n, 3))], axis=1))
    frames = move[:, None] @ g_oc[None] @ spin[:, None]  # tangent axes spun about each normal
    q = hd.grasp.force_closure_quality(frames, "point", mu=0.5)
    assert np.all(q == 0.0)
    for g in frames[:20]:
        r = hd.force_closure([hd.Contact(x, "point", mu=0.5) for x in g])
        assert r.rank == 5 and r.quality == 0.0 and r.margin > 0.2  # the squeeze exists


def test_full_row_rank_equals_the_singular_value_test(rng: np.random.Generator) -> None:
    """The compiled rank test (QR and two bounds, singular values when undecided) against numpy's SVD on matrices
    with singular values spread log-uniformly over 1e-12..1 (times a random scale), so that all three branches
    (certainly full, certainly deficient, undecided) are taken."""
    from handdyn.grasp._conic._rank import _rank_kernel, full_row_rank

    for p, m in ((6, 12), (6, 7), (3, 5)):
        B = 4000
        U = np.linalg.qr(rng.normal(size=(B, p, p)))[0]
        V = np.linalg.qr(rng.normal(size=(B, m, p)))[0]
        sv = np.sort(10.0 ** rng.uniform(-12, 0, size=(B, p)), axis=1)[:, ::-1]
        G = (U * sv[:, None, :]) @ np.swapaxes(V, 1, 2) * 10.0 ** rng.uniform(-3, 3, size=(B, 1, 1))
        s = np.linalg.svd(G, compute_uv=False)
        ratio = s[:, -1] / s[:, 0]
        away = np.abs(np.log(ratio / RANK_RTOL)) > 1e-6  # rounding decides within 1e-6 of the threshold
        assert np.array_equal(full_row_rank(G, RANK_RTOL)[away], (ratio > RANK_RTOL)[away])
        code = np.empty(B, dtype=np.int8)
        _rank_kernel(G, RANK_RTOL, code)
        assert all(np.sum(code == c) > 100 for c in (-1, 0, 1))
    assert not full_row_rank(np.ones((2, 6, 4)), RANK_RTOL).any()  # fewer columns than rows


def test_batched_quality_of_the_book_grasps() -> None:
    grasp = hd.systems.three_soft_finger_grasp()
    frames = np.stack([c.g_oc for c in grasp.contacts])
    q = hd.grasp.force_closure_quality(np.stack([frames, frames]), "soft", mu=0.6, gamma=0.005)
    np.testing.assert_allclose(q, hd.force_closure(grasp.contacts).quality, atol=1e-8)


def test_batched_quality_errors() -> None:
    g = np.tile(np.eye(4), (3, 2, 1, 1))
    with pytest.raises(hd.InputError, match="mu: needed for the point/soft contacts"):
        hd.grasp.force_closure_quality(g, "point")
    with pytest.raises(hd.InputError, match="mu: expected values > 0"):
        hd.grasp.force_closure_quality(g, "point", mu=-1.0)
    with pytest.raises(hd.ShapeError, match="g_oc: expected contact frames of shape"):
        hd.grasp.force_closure_quality(np.eye(4), "point", mu=0.5)


# ------------------------------------------------------------------------------------------- Ferrari-Canny
def _support_min_planar(W_sets: list[np.ndarray], minkowski: bool, n: int = 200_000) -> float:
    """min over unit directions u of the support function of the grasp wrench space, by dense sampling of the
    sphere in R³ refined by a local search: L1 h(u) = max_ij u·w_ij, L∞ h(u) = Σ_i max(0, max_j u·w_ij)."""
    import scipy.optimize as so

    def h(u: np.ndarray) -> np.ndarray:
        u = u / np.linalg.norm(u, axis=-1, keepdims=True)
        per = [np.max(u @ W.T, axis=-1) for W in W_sets]
        return sum(np.maximum(p, 0) for p in per) if minkowski else np.max(per, axis=0)

    rng = np.random.default_rng(0)
    U = rng.normal(size=(n, 3))
    vals = h(U)
    best = U[np.argsort(vals)[:20]]
    return min(
        float(
            so.minimize(
                lambda x: float(h(x)),
                b,
                method="Nelder-Mead",
                options={"xatol": 1e-12, "fatol": 1e-14, "maxiter": 4000},
            ).fun
        )
        for b in best
    )


def test_ferrari_canny_planar_antipodal_pair() -> None:
    """Two antipodal planar point contacts at (±a, 0): the primitive wrenches (torques / a) are (±1, ∓μ, ±μ)-type
    vertices of a tetrahedron whose facets are all at distance μ/√(μ² + 2) from the origin."""
    mu = 0.5
    cs = [
        hd.Contact(_se2(-np.pi / 2, [-0.05, 0.0]), "point", mu=mu),
        hd.Contact(_se2(np.pi / 2, [0.05, 0.0]), "point", mu=mu),
    ]
    assert hd.ferrari_canny(cs, norm="L1") == pytest.approx(mu / np.sqrt(mu**2 + 2), rel=1e-12)
    W, owner, rho = hd.grasp.primitive_wrenches(cs)
    assert rho == pytest.approx(0.05)
    sets = [W[owner == i] for i in range(2)]
    assert hd.ferrari_canny(cs, norm="L1") == pytest.approx(_support_min_planar(sets, False), abs=1e-7)
    zero = np.zeros((1, 3))
    ref_inf = _support_min_planar([np.vstack([zero, s]) for s in sets], True)
    assert hd.ferrari_canny(cs, norm="Linf") == pytest.approx(ref_inf, abs=1e-7)  # local search accuracy


def test_ferrari_canny_properties(rng: np.random.Generator) -> None:
    grasp = hd.systems.three_soft_finger_grasp()
    cs = list(grasp.contacts)
    e1 = hd.ferrari_canny(cs, 6)
    einf = hd.ferrari_canny(cs, 6, norm="Linf")
    assert 0 < e1 <= einf  # total normal force <= 1 is a subset of every normal force <= 1
    assert e1 <= hd.ferrari_canny(cs, 6, inscribed=False)  # larger pyramids, larger wrench space
    # invariant under a rotation of the whole grasp about the object origin
    R = hd.exp_so3(rng.normal(size=3))
    g = hd.make_se3(R, [0.0, 0.0, 0.0])
    moved = [c.with_frame(g @ c.g_oc) for c in cs]
    assert hd.ferrari_canny(moved, 6) == pytest.approx(e1, rel=1e-9)
    # the ball of radius ε is inside W_L1: the support function is at least ε in every direction
    W, _, _ = hd.grasp.primitive_wrenches(cs, 6)
    U = rng.normal(size=(20000, 6))
    U /= np.linalg.norm(U, axis=1, keepdims=True)
    assert np.min(np.max(U @ W.T, axis=1)) >= e1 - 1e-12
    # torque scale: halving ρ doubles the scaled torques, which can only enlarge the wrench space here
    assert hd.ferrari_canny(cs, 6, torque_scale=hd.grasp.characteristic_length(cs) / 2) >= e1 - 1e-12
    assert hd.ferrari_canny(_pair("point", mu=0.5)) == 0.0  # not force-closure


def test_force_closure_errors() -> None:
    with pytest.raises(hd.InputError, match="contacts: expected at least one contact, got an empty list"):
        hd.force_closure([])
    with pytest.raises(hd.InputError, match=r"contacts\[1\]: expected a handdyn.Contact, got str"):
        hd.force_closure([_pair("point", mu=0.5)[0], "finger"])  # type: ignore[list-item]
    with pytest.raises(hd.InputError, match="torque_scale: expected a length > 0"):
        hd.ferrari_canny(_pair("point", mu=0.5), torque_scale=-1.0)
    with pytest.raises(hd.InputError, match="norm: expected 'L1' or 'Linf'"):
        hd.ferrari_canny(_pair("point", mu=0.5), norm="L2")

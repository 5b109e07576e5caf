"""Tension distribution (MLS 6.4.3): tendon_tensions and elastic_extensions against cvxpy (Clarabel) solutions of
the same problems, the fast paths against the generic solvers, and infeasibility certificates checked by hand.
"""

from __future__ import annotations

import cvxpy as cp
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import handdyn as hd

BATCH_SHAPES = [(), (1,), (3, 1, 2, 1)]


def solve_cvx(P, tau, lo, hi, method):
    """The reference: cvxpy + Clarabel at tight tolerances, on the problem scaled so that P is O(1)."""
    p = P.shape[1]
    s = float(np.abs(P).max())
    Ps, ts = P / s, np.asarray(tau) / s
    lo = np.broadcast_to(lo, (p,))
    hi = None if hi is None else np.broadcast_to(hi, (p,))
    kw = {"solver": cp.CLARABEL, "tol_gap_abs": 1e-12, "tol_gap_rel": 1e-12, "tol_feas": 1e-12}
    f = cp.Variable(p)
    cons = [Ps @ f == ts, f >= lo] + ([] if hi is None else [f <= hi])
    if method == "min_norm":
        cp.Problem(cp.Minimize(cp.sum_squares(f)), cons).solve(**kw)
        return f.value
    if method == "min_max":
        t = cp.Variable()
        cp.Problem(cp.Minimize(t), [*cons, f <= t]).solve(**kw)
        tstar = float(t.value)
        g = cp.Variable(p)
        cons2 = [Ps @ g == ts, g >= lo, g <= tstar + 1e-10 * (1 + abs(tstar))] + ([] if hi is None else [g <= hi])
        cp.Problem(cp.Minimize(cp.sum_squares(g)), cons2).solve(**kw)
        return g.value
    # internal: P+ tau + alpha f_N, f_N the min-norm internal tension with entries >= 1, alpha smallest for f_min
    fN = cp.Variable(p)
    cp.Problem(cp.Minimize(cp.sum_squares(fN)), [Ps @ fN == 0, fN >= 1]).solve(**kw)
    f0 = np.linalg.pinv(P) @ tau
    alpha = np.max((lo - f0) / fN.value)
    return f0 + alpha * fN.value


def fc_network(rng, n, p):
    """A random force-closure pulley network: P = M - (M f_N) f_N^T / |f_N|^2 has the positive null vector f_N."""
    M = rng.normal(size=(n, p)) * 0.01
    fN = rng.uniform(0.5, 2.0, p)
    P = M - np.outer(M @ fN, fN) / (fN @ fN)
    return hd.TendonNetwork.from_pulleys(P.T)


@pytest.fixture(scope="module")
def finger():
    return hd.systems.planar_tendon_finger()


def cases(rng, finger):
    """(network, theta or None, tau) covering every fast path: closed form (N+1, 2N blocks), enumeration (the book
    finger, the elastic finger, coupled 3x6) and the generic fallback (a dense 6x14 block)."""
    out = []
    for th in ([0.3, -0.4], [1.1, 0.8]):
        out.append((finger.network, np.array(th), rng.uniform(-0.1, 0.1, 2)))
    out.append((hd.systems.elastic_tendon_finger().network, None, rng.uniform(-0.1, 0.1, 2)))
    out.append(
        (
            hd.tendons.n_plus_one_network(rng.uniform(0.005, 0.015, 3), rng.uniform(0.005, 0.015, 3)),
            None,
            rng.uniform(-0.1, 0.1, 3),
        )
    )
    out.append(
        (
            hd.tendons.two_n_network(rng.uniform(0.005, 0.015, 4), rng.uniform(0.005, 0.015, 4)),
            None,
            rng.uniform(-0.1, 0.1, 4),
        )
    )
    out.append((fc_network(rng, 3, 6), None, rng.uniform(-0.05, 0.05, 3)))
    out.append((fc_network(rng, 2, 5), None, rng.uniform(-0.05, 0.05, 2)))
    out.append((fc_network(rng, 6, 14), None, rng.uniform(-0.05, 0.05, 6)))
    return out


@pytest.mark.parametrize("method", ["min_norm", "min_max", "internal"])
@pytest.mark.parametrize("f_min", [0.0, 2.0])
def test_tensions_equal_cvxpy(rng, finger, method, f_min):
    for net, th, tau in cases(rng, finger):
        f = hd.tendon_tensions(net, th, tau, f_min=f_min, method=method)
        P = hd.coupling_matrix(net, th)
        np.testing.assert_allclose(P @ f, tau, rtol=0, atol=1e-14)  # the equality holds to rounding
        assert np.all(f >= f_min - 1e-12)
        ref = solve_cvx(P, tau, f_min, None, method)
        # Clarabel at 1e-12 gaps on the scaled problem: ~1e-8 of the tension scale (tensions are O(10) N).
        np.testing.assert_allclose(f, ref, rtol=0, atol=1e-6 * (1 + np.abs(ref).max()), err_msg=f"{net} {method}")


@pytest.mark.parametrize("method", ["min_norm", "min_max"])
def test_tensions_with_f_max_equal_cvxpy(rng, finger, method):
    for net, th, tau in cases(rng, finger):
        P = hd.coupling_matrix(net, th)
        loose = hd.tendon_tensions(net, th, tau, f_min=1.0, method="min_max")
        f_max = 0.5 * (loose.max() + hd.tendon_tensions(net, th, tau, f_min=1.0).max()) + 0.5
        f = hd.tendon_tensions(net, th, tau, f_min=1.0, f_max=f_max, method=method)
        assert np.all(f <= f_max + 1e-12) and np.all(f >= 1.0 - 1e-12)
        np.testing.assert_allclose(P @ f, tau, atol=1e-14)
        ref = solve_cvx(P, tau, 1.0, f_max, method)
        np.testing.assert_allclose(f, ref, rtol=0, atol=1e-6 * (1 + np.abs(ref).max()), err_msg=f"{net} {method}")


@pytest.mark.parametrize("method", ["min_norm", "min_max", "internal"])
def test_fast_paths_equal_the_generic_solvers(rng, finger, method):
    """Closed forms and vectorised enumerations against NNLS / HiGHS, posture by posture, on batches."""
    for net, th, _ in cases(rng, finger):
        n = net.n_joints
        tau = rng.uniform(-0.08, 0.08, (25, n))
        if th is not None:
            th = np.stack([rng.uniform(0.05, 1.5, 25), rng.uniform(-0.8, 1.2, 25)], axis=-1)
        for f_max in (None, 200.0):
            if method == "internal" and f_max is not None:
                continue
            fa = hd.tendon_tensions(net, th, tau, f_min=1.5, f_max=f_max, method=method)
            fg = hd.tendon_tensions(net, th, tau, f_min=1.5, f_max=f_max, method=method, solver="generic")
            # Both exact up to rounding, except that HiGHS's vertex is recomputed from its active set and the
            # tie-break QP of min_max is solved by NNLS on a nearly degenerate box: ~1e-9 of the tensions.
            np.testing.assert_allclose(fa, fg, rtol=0, atol=1e-8 * (1 + np.abs(fg).max()), err_msg=f"{net}")


def test_one_dimensional_null_space_closed_forms_agree(rng):
    """N+1: f = P+ tau + alpha n with n > 0; all three methods take the smallest alpha meeting f_min (alpha >= 0,
    since P+ tau is orthogonal to n > 0): the componentwise smallest tensions, one tendon at f_min. 2N: min_norm
    and min_max do so for each joint's pair, internal with one alpha for the whole network (so it pulls harder)."""
    net = hd.tendons.n_plus_one_network(rng.uniform(0.005, 0.015, 4))
    tau = rng.uniform(-0.1, 0.1, (50, 4))
    f = {m: hd.tendon_tensions(net, None, tau, f_min=1.0, method=m) for m in ("min_norm", "min_max", "internal")}
    np.testing.assert_allclose(f["min_max"], f["internal"], rtol=1e-12)
    np.testing.assert_allclose(f["min_norm"], f["internal"], rtol=1e-12)
    np.testing.assert_allclose(f["min_max"].min(axis=-1), 1.0, rtol=1e-12)
    net2 = hd.tendons.two_n_network(rng.uniform(0.005, 0.015, 4))
    tau = rng.uniform(-0.1, 0.1, (50, 4))
    g = {m: hd.tendon_tensions(net2, None, tau, f_min=1.0, method=m) for m in ("min_norm", "min_max", "internal")}
    np.testing.assert_allclose(g["min_norm"], g["min_max"], rtol=1e-12)
    np.testing.assert_allclose(g["min_norm"].reshape(50, 4, 2).min(axis=-1), 1.0, rtol=1e-12)  # one per pair
    assert np.all(g["internal"] >= g["min_norm"] - 1e-12) and np.any(g["internal"] > g["min_norm"] + 1e-3)


@pytest.mark.parametrize("shape", BATCH_SHAPES)
def test_batch_shapes(finger, rng, shape):
    net = finger.network
    th = np.stack([rng.uniform(0.05, 1.5, shape), rng.uniform(-0.8, 1.2, shape)], axis=-1)
    tau = rng.uniform(-0.1, 0.1, shape + (2,))
    for method in ("min_norm", "min_max", "internal"):
        f = hd.tendon_tensions(net, th, tau, f_min=1.0, method=method)
        assert f.shape == shape + (4,)
        for k in range(int(np.prod(shape, dtype=int))):
            t1, u1 = th.reshape(-1, 2)[k], tau.reshape(-1, 2)[k]
            np.testing.assert_allclose(
                f.reshape(-1, 4)[k], hd.tendon_tensions(net, t1, u1, f_min=1.0, method=method), rtol=1e-12
            )
    # one posture, many torques
    f = hd.tendon_tensions(net, [0.4, 0.2], rng.uniform(-0.1, 0.1, (3, 2)), f_min=1.0)
    assert f.shape == (3, 4)


@given(
    th=st.tuples(st.floats(0.0, 2.0), st.floats(-1.5, 1.5)),
    tau=st.tuples(st.floats(-1.0, 1.0, allow_subnormal=False), st.floats(-1.0, 1.0, allow_subnormal=False)),
    f_min=st.floats(0.0, 20.0, allow_subnormal=False),
    method=st.sampled_from(["min_norm", "min_max", "internal"]),
)
def test_every_result_is_admissible(finger, th, tau, f_min, method):
    f = hd.tendon_tensions(finger.network, th, tau, f_min=f_min, method=method)
    P = hd.coupling_matrix(finger.network, th)
    # rounding: tensions up to ~1e3 N (1 N m over 6 mm), P ~ 1e-2 m
    np.testing.assert_allclose(P @ f, tau, rtol=0, atol=1e-12 * (1 + np.abs(f).max()))
    assert np.all(f >= f_min)  # exactly: the result is clipped after the rounding-level tolerance of the solvers


_NETS = [
    hd.tendons.n_plus_one_network([0.01, 0.007, 0.012]),
    hd.tendons.two_n_network([0.01, 0.007, 0.012], [0.005, 0.01, 0.01]),
    fc_network(np.random.default_rng(1), 3, 6),
    hd.systems.elastic_tendon_finger().network,
    hd.TendonNetwork.from_pulleys(np.diag([0.01, 0.01])),  # not force-closure: infeasible for half the torques
]


@given(
    k=st.integers(0, len(_NETS) - 1),
    tau=st.lists(st.floats(-1.0, 1.0, allow_subnormal=False), min_size=3, max_size=3),
    f_min=st.floats(0.0, 20.0, allow_subnormal=False),
    f_span=st.one_of(st.none(), st.floats(0.0, 2000.0, allow_subnormal=False)),
    method=st.sampled_from(["min_norm", "min_max"]),
)
def test_fast_and_generic_agree_with_bounds(k, tau, f_min, f_span, method):
    """Every path, with and without f_max: the same verdict (tensions or InfeasibleError) and the same tensions."""
    net = _NETS[k]
    tau = np.asarray(tau[: net.n_joints])
    f_max = None if f_span is None else f_min + f_span
    try:
        fg = hd.tendon_tensions(net, None, tau, f_min=f_min, f_max=f_max, method=method, solver="generic")
    except hd.InfeasibleError:
        with pytest.raises(hd.InfeasibleError):
            hd.tendon_tensions(net, None, tau, f_min=f_min, f_max=f_max, method=method)
        return
    f = hd.tendon_tensions(net, None, tau, f_min=f_min, f_max=f_max, method=method)
    assert np.all(f >= f_min) and (f_max is None or np.all(f <= f_max))
    np.testing.assert_allclose(hd.coupling_matrix(net, None) @ f, tau, rtol=0, atol=1e-12 * (1 + np.abs(f).max()))
    # min_max ties are broken by a QP on the tight box [f_min, t*] that NNLS solves to ~1e-7 of the tensions
    np.testing.assert_allclose(f, fg, rtol=0, atol=1e-6 * (1 + np.abs(fg).max()))


# ---------------------------------------------------------------------------------------------------------------
# No tensions: the certificates
# ---------------------------------------------------------------------------------------------------------------


def check_certificate(exc, P, tau, lo, hi):
    """d . P f <= c for every admissible f and d . tau > c, with c = max over the box of d . P f."""
    d = np.asarray(exc.direction)
    assert d.shape == (P.shape[0],) and abs(np.linalg.norm(d) - 1) < 1e-12
    w = P.T @ d
    p = P.shape[1]
    lo, hi = np.broadcast_to(lo, (p,)), np.broadcast_to(hi, (p,))
    assert np.all((w <= 1e-12) | np.isfinite(hi))  # bounded above over the admissible set
    c = np.sum(np.where(w > 0, w * np.where(np.isfinite(hi), hi, 0.0), w * lo))
    assert d @ tau > c + 1e-12


def test_n_tendons_cannot_pull_both_ways():
    net = hd.TendonNetwork.from_pulleys(np.diag([0.01, 0.01]))  # N = 2 tendons: never force-closure
    tau = np.array([-0.01, 0.02])
    with pytest.raises(hd.InfeasibleError, match=r"no tensions with f_min <= f produce the wanted torque") as ei:
        hd.tendon_tensions(net, None, tau, f_min=0.5)
    check_certificate(ei.value, hd.coupling_matrix(net, None), tau, 0.5, np.inf)
    # produced torques are fine
    np.testing.assert_allclose(hd.tendon_tensions(net, None, [0.01, 0.02], f_min=0.5), [1.0, 2.0])
    # and the minimum tension alone can make a torque unreachable
    with pytest.raises(hd.InfeasibleError) as ei:
        hd.tendon_tensions(net, None, [0.001, 0.02], f_min=0.5, method="min_max")
    check_certificate(ei.value, hd.coupling_matrix(net, None), np.array([0.001, 0.02]), 0.5, np.inf)


def test_degenerate_routing_has_no_tensions_off_its_range():
    net = hd.TendonNetwork.from_pulleys([[0.01, 0.02], [0.02, 0.04], [-0.01, -0.02]])
    with pytest.raises(hd.InfeasibleError, match=r"P\(theta\) has rank 1 < n = 2 \(a degenerate routing\)") as ei:
        hd.tendon_tensions(net, None, [0.01, 0.0])
    d = np.asarray(ei.value.direction)
    np.testing.assert_allclose(hd.coupling_matrix(net, None).T @ d, 0, atol=1e-16)
    assert abs(d @ [0.01, 0.0]) > 1e-3
    # a torque in the range is distributed
    f = hd.tendon_tensions(net, None, [0.01, 0.02], f_min=1.0)
    np.testing.assert_allclose(hd.coupling_matrix(net, None) @ f, [0.01, 0.02], atol=1e-15)


def test_f_max_too_small(finger):
    th, tau = np.array([0.5, 0.3]), np.array([0.3, -0.1])
    with pytest.raises(hd.InfeasibleError, match=r"f_min <= f <= f_max") as ei:
        hd.tendon_tensions(finger.network, th, tau, f_min=1.0, f_max=20.0)
    check_certificate(ei.value, hd.coupling_matrix(finger.network, th), tau, 1.0, 20.0)
    with pytest.raises(hd.InfeasibleError, match=r"at batch index \(1,\)"):
        hd.tendon_tensions(finger.network, th, [[0.01, 0.0], [0.3, -0.1]], f_min=1.0, f_max=20.0)


def test_internal_form_needs_force_closure_and_respects_f_max(finger):
    net = hd.TendonNetwork.from_pulleys(np.diag([0.01, 0.01]))
    with pytest.raises(hd.NotForceClosureError, match=r"method='internal' needs a force-closure network"):
        hd.tendon_tensions(net, None, [0.01, 0.01], method="internal")
    th, tau = np.array([0.5, 0.3]), np.array([0.05, -0.02])
    f = hd.tendon_tensions(finger.network, th, tau, f_min=1.0, method="min_max")
    f_int = hd.tendon_tensions(finger.network, th, tau, f_min=1.0, method="internal")
    assert f_int.max() > f.max() + 0.01
    with pytest.raises(hd.InfeasibleError, match=r"use method='min_max' or 'min_norm'"):
        hd.tendon_tensions(finger.network, th, tau, f_min=1.0, f_max=f.max() + 1e-3, method="internal")


def test_bad_arguments(finger):
    with pytest.raises(hd.InputError, match=r"method: expected one of \('min_norm', 'min_max', 'internal'\)"):
        hd.tendon_tensions(finger.network, [0.1, 0.1], [0, 0], method="lp")
    with pytest.raises(hd.InputError, match=r"f_min: expected finite minimum tensions >= 0 \(tendons only pull\)"):
        hd.tendon_tensions(finger.network, [0.1, 0.1], [0, 0], f_min=-1.0)
    with pytest.raises(hd.InputError, match=r"f_max: expected maximum tensions >= f_min"):
        hd.tendon_tensions(finger.network, [0.1, 0.1], [0, 0], f_min=2.0, f_max=1.0)
    with pytest.raises(hd.InputError, match=r"solver: expected 'auto' or 'generic'"):
        hd.tendon_tensions(finger.network, [0.1, 0.1], [0, 0], solver="cvxpy")
    f = hd.tendon_tensions(finger.network, [0.1, 0.1], [0, 0], f_min=[1.0, 2.0, 3.0, 4.0])  # per-tendon minimum
    assert np.all(f >= [1.0, 2.0, 3.0, 4.0])


# ---------------------------------------------------------------------------------------------------------------
# Elastic tendons: commanded extensions
# ---------------------------------------------------------------------------------------------------------------


def test_elastic_extensions_internal_is_the_book_formula(rng):
    fing = hd.systems.elastic_tendon_finger(stiffness=(4000.0, 5000.0, 6000.0, 7000.0))
    net = fing.network
    k = net.stiffness
    for _ in range(5):
        th, tau = rng.uniform(-1, 1, 2), rng.uniform(-0.1, 0.1, 2)
        e = hd.tendons.elastic_extensions(net, th, tau, f_min=2.0)
        f = hd.tendons.elastic_tensions(net, th, e)
        P = hd.coupling_matrix(net, th)
        np.testing.assert_allclose(P @ f, tau, atol=1e-14)
        assert np.all(f >= 2.0 - 1e-10) and np.isclose(f.min(), 2.0)
        # e = (PK)+ (tau + S) + alpha K^-1 f_N, from numpy's pinv and cvxpy's internal tension
        S = hd.tendons.tendon_stiffness_torque(net, th)
        e1 = np.linalg.pinv(P * k) @ (tau + S)
        fN = solve_cvx(P, np.zeros(2), 1.0, None, "internal")  # tau = 0, f_min = 1: the internal tension itself
        f1 = k * (e1 + 0.2 - hd.tendons.tendon_extensions(net, th))
        alpha = np.max((2.0 - f1) / fN)
        np.testing.assert_allclose(e, e1 + alpha * fN / k, rtol=0, atol=1e-9)  # cvxpy's f_N to ~1e-8
        # Q e = tau + S: the elastic dynamics then read M ddtheta + C dtheta + N = tau
        np.testing.assert_allclose(hd.tendons.elastic_coupling_matrix(net, th) @ e, tau + S, atol=1e-14)
        dd = hd.tendons.elastic_forward_dynamics(fing.chain, net, th, [0.3, -0.2], e)
        np.testing.assert_allclose(dd, hd.forward_dynamics(fing.chain, th, [0.3, -0.2], tau), atol=1e-9)


def test_elastic_extensions_other_methods_and_batches(rng, finger):
    net = finger.network.with_stiffness([3000.0, 4000.0, 5000.0, 6000.0])
    th = np.stack([rng.uniform(0.05, 1.5, 6), rng.uniform(-0.8, 1.2, 6)], axis=-1)
    tau = rng.uniform(-0.1, 0.1, (6, 2))
    for method in ("internal", "min_norm", "min_max"):
        e = hd.tendons.elastic_extensions(net, th, tau, f_min=1.0, method=method)
        f = hd.tendons.elastic_tensions(net, th, e)
        np.testing.assert_allclose(np.einsum("bji,bi->bj", hd.coupling_matrix(net, th), f), tau, atol=1e-13)
        assert np.all(f >= 1.0 - 1e-9)
        if method != "internal":
            np.testing.assert_allclose(f, hd.tendon_tensions(net, th, tau, f_min=1.0, method=method), rtol=1e-9)
    with pytest.raises(hd.InputError, match=r"has no tendon stiffnesses"):
        hd.tendons.elastic_extensions(finger.network, th[0], tau[0])

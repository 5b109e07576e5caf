"""hd.tendons.tendon_remedies: the changes it proposes are re-checked by an LP written here (scipy's HiGHS on the
plain definitions of MLS §6.4.3), and the single-entry changes it leaves out are checked to fail the same test."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.optimize import linprog

import handdyn as hd

T = hd.tendons


def _is_force_closure(P: np.ndarray) -> bool:
    """Independent test: P surjective and some f >= 1 with P f = 0 (scale-free form of f > 0)."""
    n, p = P.shape
    if np.linalg.matrix_rank(P, tol=1e-10 * np.abs(P).max()) < n:
        return False
    res = linprog(np.zeros(p), A_eq=P, b_eq=np.zeros(n), bounds=[(1.0, None)] * p, method="highs")
    return res.status == 0


def _tensions_exist(P: np.ndarray, tau: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> bool:
    res = linprog(np.zeros(P.shape[1]), A_eq=P, b_eq=tau, bounds=list(zip(lo, hi, strict=True)), method="highs")
    return res.status == 0


FAULTY = np.array([[0.010, 0.0], [-0.010, 0.008], [0.0, 0.006]])  # r_ij, tendon i on joint j: joint 2 not extended


def test_faulty_routing_remedies_are_exactly_the_working_single_changes() -> None:
    net = T.TendonNetwork.from_pulleys(FAULTY, tendon_names=["t1", "t2", "t3"])
    assert not _is_force_closure(FAULTY.T)
    remedies = T.tendon_remedies(net)
    assert remedies, "a faulty routing must get at least one remedy"
    for r in remedies:
        assert r.kind in T.REMEDY_KINDS
        assert _is_force_closure(r.moment_arms), r.description
    reversals = {(r.tendons[0], r.joint) for r in remedies if r.kind == "reverse moment arm"}
    assert reversals == {(1, 1), (2, 1)}  # t2 or t3 reversed on joint 2, as the tutorial derives by hand
    assert any("t2" in r.description and "joint 2" in r.description for r in remedies)
    # Completeness over reversals: every sign flip of one non-zero moment arm that works is among the remedies.
    P = FAULTY.T
    for j, i in itertools.product(range(2), range(3)):
        if P[j, i] == 0:
            continue
        Q = P.copy()
        Q[j, i] = -Q[j, i]
        assert _is_force_closure(Q) == ((i, j) in reversals), (i, j)
    added = [r for r in remedies if r.kind == "add tendon"]
    assert len(added) == 1 and added[0].moment_arms.shape == (2, 4)


def test_force_closure_network_needs_nothing() -> None:
    assert T.tendon_remedies(T.n_plus_one_network([0.01, 0.012])) == ()
    assert T.tendon_remedies(T.two_n_network([0.01, 0.012])) == ()


def test_degenerate_routing_gets_tendons_along_the_missing_direction() -> None:
    net = T.TendonNetwork.from_pulleys([[0.01, 0.0], [-0.01, 0.0], [0.01, 0.0]])  # nothing acts on joint 2
    remedies = T.tendon_remedies(net)
    assert remedies
    for r in remedies:
        assert _is_force_closure(r.moment_arms), r.description
    # One tendon over joint 2 cannot do it (that joint needs a pull each way): no single route is proposed, and
    # none would work; the two added tendons (one along the missing direction, one balancing) do.
    assert [r.kind for r in remedies] == ["add tendon"] and remedies[0].moment_arms.shape == (2, 5)
    P = T.coupling_matrix(net, None)
    for i, sign in itertools.product(range(3), (1.0, -1.0)):
        Q = P.copy()
        Q[1, i] = sign * 0.01
        assert not _is_force_closure(Q)


def test_posture_dependent_network_remedies_hold_at_the_posture() -> None:
    """The book's finger with its extensor cut away (tendons 1-3 of 4): not force-closure at this posture."""
    finger = hd.systems.planar_tendon_finger()
    theta = np.array([0.3, 0.4])
    P = T.coupling_matrix(finger.network, theta)
    assert _is_force_closure(P)
    assert T.tendon_remedies(finger.network, theta) == ()
    cut = T.TendonNetwork.from_pulleys(P[:, :3].T, tendon_names=finger.network.tendon_names[:3])
    remedies = T.tendon_remedies(cut)
    assert remedies and not _is_force_closure(P[:, :3])
    for r in remedies:
        assert _is_force_closure(r.moment_arms), r.description


def test_tension_limits_raised_to_what_the_torque_needs() -> None:
    net = T.n_plus_one_network([0.01, 0.01])
    tau, lo, hi = np.array([0.5, -0.2]), np.ones(3), np.full(3, 20.0)
    P = T.coupling_matrix(net, None)
    assert not _tensions_exist(P, tau, lo, hi)
    with pytest.raises(hd.InfeasibleError):
        hd.tendon_tensions(net, None, tau, f_min=1.0, f_max=20.0)
    remedies = {r.kind: r for r in T.tendon_remedies(net, tau=tau, f_min=1.0, f_max=20.0)}
    assert set(remedies) == {"raise f_max", "scale moment arms"}
    raised = remedies["raise f_max"]
    assert raised.f_max is not None and _tensions_exist(P, tau, lo, raised.f_max)
    # By hand: 0.01 (f2 - f3) = -0.2 and f2 >= 1 give f3 >= 21; 0.01 (f1 - f3) = 0.5 gives f1 >= 71. The uniform
    # factor along each certificate (2 % past the bound) lands within 5 % of those least limits.
    assert raised.tendons == (0, 2)
    assert 71.0 <= raised.f_max[0] <= 71.0 * 1.05 and 21.0 <= raised.f_max[2] <= 21.0 * 1.05
    assert raised.f_max[1] == 20.0
    assert "flexor_1" in raised.description and "common_extensor" in raised.description
    scaled = remedies["scale moment arms"]
    assert _tensions_exist(scaled.moment_arms, tau, lo, hi)
    assert np.all(scaled.moment_arms[:, 1] == P[:, 1])  # flexor_2 was not touched
    assert T.tendon_remedies(net, tau=[0.05, -0.02], f_min=1.0, f_max=20.0) == ()


def test_bad_input_is_named() -> None:
    net = T.n_plus_one_network([0.01, 0.01])
    with pytest.raises(hd.ShapeError, match="tau"):
        T.tendon_remedies(net, tau=[1.0, 2.0, 3.0])
    with pytest.raises(hd.InputError, match="tau"):
        T.tendon_remedies(net, tau=[np.nan, 0.0])
    with pytest.raises(hd.InputError, match="f_max"):
        T.tendon_remedies(net, f_max=10.0)

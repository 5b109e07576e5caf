"""The numeric constrained-dynamics core (MLS §6.1): the KKT/Schur solve, multipliers, forces, reduction, projection.

References: a dense solve of the KKT system [[M, A^T], [A, 0]] (NumPy's LU, an algorithm independent of the
Cholesky + SVD one under test), the textbook formula (6.6) with explicit inverses, finite differences, and
d'Alembert's principle (constraint forces do no work on admissible velocities).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import handdyn as hd
from handdyn.errors import (
    ConstraintViolationError,
    InputError,
    RankDeficientError,
    ShapeError,
    SingularConfigurationError,
)

BATCH_SHAPES = [(), (1,), (3, 1, 2, 1)]


def _spd(rng: np.random.Generator, batch: tuple[int, ...], n: int) -> np.ndarray:
    X = rng.standard_normal(batch + (n, n))
    return X @ np.swapaxes(X, -1, -2) + n * np.eye(n)


def _kkt_reference(M, A, rhs, c):  # type: ignore[no-untyped-def]
    """Dense KKT solve, one state at a time: [[M, A^T], [A, 0]] [ddq; lam] = [rhs; -c]."""
    n, k = M.shape[-1], A.shape[-2]
    batch = np.broadcast_shapes(M.shape[:-2], A.shape[:-2], rhs.shape[:-1], c.shape[:-1])
    M, A = np.broadcast_to(M, batch + (n, n)), np.broadcast_to(A, batch + (k, n))
    rhs, c = np.broadcast_to(rhs, batch + (n,)), np.broadcast_to(c, batch + (k,))
    ddq, lam = np.empty(batch + (n,)), np.empty(batch + (k,))
    for idx in np.ndindex(*batch):
        K = np.block([[M[idx], A[idx].T], [A[idx], np.zeros((k, k))]])
        x = np.linalg.solve(K, np.concatenate([rhs[idx], -c[idx]]))
        ddq[idx], lam[idx] = x[:n], x[n:]
    return ddq, lam


@given(
    batch=st.sampled_from(BATCH_SHAPES),
    n=st.integers(1, 6),
    data=st.data(),
    seed=st.integers(0, 2**31),
)
def test_solve_constrained_matches_dense_kkt(batch, n, data, seed):  # type: ignore[no-untyped-def]
    k = data.draw(st.integers(0, n))
    rng = np.random.default_rng(seed)
    M = _spd(rng, batch, n)
    A = rng.standard_normal(batch + (k, n))
    rhs = rng.standard_normal(batch + (n,))
    c = rng.standard_normal(batch + (k,))
    ddq, lam = hd.solve_constrained(M, A, rhs, c)
    ddq_ref, lam_ref = _kkt_reference(M, A, rhs, c)
    assert ddq.shape == batch + (n,) and lam.shape == batch + (k,)
    # random Gaussian A can be badly conditioned (cond up to ~1e4 here): 1e-8 relative to the solution size
    scale = 1.0 + np.abs(ddq_ref).max() + (np.abs(lam_ref).max() if k else 0.0)
    np.testing.assert_allclose(ddq, ddq_ref, rtol=0, atol=1e-8 * scale)
    np.testing.assert_allclose(lam, lam_ref, rtol=0, atol=1e-8 * scale)
    # the two equations hold
    np.testing.assert_allclose(
        np.einsum("...ij,...j->...i", M, ddq) + np.einsum("...ki,...k->...i", A, lam), rhs, rtol=0, atol=1e-8 * scale
    )
    if k:
        np.testing.assert_allclose(np.einsum("...ki,...i->...k", A, ddq), -c, rtol=0, atol=1e-8 * scale)


def test_solve_constrained_equals_formula_6_6(rng):  # type: ignore[no-untyped-def]
    """λ = (A M⁻¹ Aᵀ)⁻¹ (A M⁻¹ (F − C q̇ − N) + Ȧ q̇) with explicit inverses, as printed in MLS (6.6)."""
    n, k = 5, 2
    M = _spd(rng, (), n)
    A = rng.standard_normal((k, n))
    r = rng.standard_normal(n)  # F - C dq - N
    Adq = rng.standard_normal(k)
    Mi = np.linalg.inv(M)
    lam_formula = np.linalg.inv(A @ Mi @ A.T) @ (A @ Mi @ r + Adq)
    ddq, lam = hd.solve_constrained(M, A, r, Adq)
    np.testing.assert_allclose(lam, lam_formula, rtol=1e-12, atol=1e-12)  # well-conditioned: round-off only
    np.testing.assert_allclose(ddq, Mi @ (r - A.T @ lam_formula), rtol=1e-12, atol=1e-12)


def test_solve_constrained_broadcasts_between_arguments(rng):  # type: ignore[no-untyped-def]
    M = _spd(rng, (), 3)  # one M for all states
    A = rng.standard_normal((4, 1, 1, 3))  # batch (4, 1), k = 1
    rhs = rng.standard_normal((2, 3))
    c = rng.standard_normal((4, 2, 1))
    ddq, lam = hd.solve_constrained(M, A, rhs, c)
    assert ddq.shape == (4, 2, 3) and lam.shape == (4, 2, 1)
    ref = _kkt_reference(M, A, rhs, c)
    np.testing.assert_allclose(ddq, ref[0], rtol=0, atol=1e-10)  # round-off of well-conditioned 4x4 solves


def test_point_mass_on_a_line_doctest_numbers():
    """A unit mass on x = y pushed along x by 1 N accelerates at (½, ½) with λ = ½ (by hand)."""
    ddq, lam = hd.solve_constrained(np.eye(2), [[1.0, -1.0]], [1.0, 0.0], [0.0])
    np.testing.assert_allclose(ddq, [0.5, 0.5], rtol=0, atol=1e-15)
    np.testing.assert_allclose(lam, [0.5], rtol=0, atol=1e-15)


def test_no_constraints_is_forward_dynamics(rng):  # type: ignore[no-untyped-def]
    M = _spd(rng, (2,), 4)
    r = rng.standard_normal((2, 4))
    ddq, lam = hd.solve_constrained(M, np.zeros((2, 0, 4)), r, np.zeros((2, 0)))
    np.testing.assert_allclose(ddq, np.linalg.solve(M, r[..., None])[..., 0], rtol=0, atol=1e-12)
    assert lam.shape == (2, 0)


# ----------------------------------------------------------------------------------------------------------- ranks


def test_dependent_constraints_are_rejected_by_default(rng):  # type: ignore[no-untyped-def]
    M = _spd(rng, (), 3)
    a = rng.standard_normal(3)
    A = np.stack([a, 2.0 * a])  # the second row repeats the first
    with pytest.raises(RankDeficientError, match=r"the 2 constraints are dependent \(rank 1 < 2"):
        hd.solve_constrained(M, A, np.ones(3), np.zeros(2))
    batch_A = np.stack([np.stack([a, rng.standard_normal(3)]), A])
    with pytest.raises(RankDeficientError, match="at 1 of 2 states"):
        hd.solve_constrained(M, batch_A, np.ones(3), np.zeros(2))


def test_dependent_constraints_least_squares(rng):  # type: ignore[no-untyped-def]
    """With dependent="lstsq": the motion of the single constraint, minimum-norm multipliers, reported rank."""
    M = _spd(rng, (), 3)
    a = rng.standard_normal(3)
    r = rng.standard_normal(3)
    c1 = 0.7
    ddq1, lam1 = hd.solve_constrained(M, a[None], r, [c1])
    A = np.stack([a, a])  # the same constraint twice (consistent: same c)
    with pytest.warns(hd.constrained.RankDeficientWarning, match="minimum-norm"):
        sol = hd.solve_constrained(M, A, r, [c1, c1], dependent="lstsq", full_output=True)
    assert int(sol.rank) == 1
    np.testing.assert_allclose(sol.ddq, ddq1, rtol=0, atol=1e-12)
    # A^T lam must equal a lam1 and the minimum-norm split of lam1 over two equal rows is (lam1/2, lam1/2)
    np.testing.assert_allclose(sol.lam, [lam1[0] / 2, lam1[0] / 2], rtol=0, atol=1e-12)


def test_zero_row_is_dependent(rng):  # type: ignore[no-untyped-def]
    with pytest.raises(RankDeficientError):
        hd.solve_constrained(np.eye(2), [[1.0, 0.0], [0.0, 0.0]], [0.0, 0.0], [0.0, 0.0])


def test_full_output_rank_full(rng):  # type: ignore[no-untyped-def]
    sol = hd.solve_constrained(np.eye(3), rng.standard_normal((4, 2, 3)), np.ones(3), np.zeros(2), full_output=True)
    assert isinstance(sol, hd.constrained.KKTSolution)
    np.testing.assert_array_equal(sol.rank, np.full(4, 2))


def test_mass_not_positive_definite():
    with pytest.raises(SingularConfigurationError, match="not symmetric positive definite"):
        hd.solve_constrained(np.diag([1.0, -1.0]), [[1.0, 0.0]], [0.0, 0.0], [0.0])


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ((np.eye(2)[:, :1], [[1.0, 0.0]], [0.0, 0.0], [0.0]), r"M: expected a square matrix"),
        ((np.eye(2), [[1.0, 0.0, 0.0]], [0.0, 0.0], [0.0]), r"A: expected shape \(\.\.\., n, 2\)"),
        ((np.eye(2), [[1.0, 0.0]], [0.0, 0.0, 0.0], [0.0]), r"rhs: expected shape \(\.\.\., 2\)"),
        ((np.eye(2), [[1.0, 0.0]], [0.0, 0.0], [0.0, 1.0]), r"Adot_dq: expected shape \(\.\.\., 1\)"),
        ((np.eye(2), np.zeros((3, 1, 2)), np.zeros((2, 2)), [0.0]), "do not broadcast"),
        ((np.eye(2), [[1.0, 0.0]], ["a", "b"], [0.0]), "rhs: expected a numeric array"),
    ],
)
def test_solve_constrained_bad_shapes(args, match):  # type: ignore[no-untyped-def]
    with pytest.raises(ShapeError if "numeric" not in match else InputError, match=match):
        hd.solve_constrained(*args)


def test_solve_constrained_bad_options():
    with pytest.raises(InputError, match="dependent: expected one of"):
        hd.solve_constrained(np.eye(1), [[1.0]], [0.0], [0.0], dependent="ignore")
    with pytest.raises(InputError, match="rcond"):
        hd.solve_constrained(np.eye(1), [[1.0]], [0.0], [0.0], rcond=-1.0)


# ----------------------------------------------------------------------------------------------------- the model


def _slider(vectorized: bool) -> hd.ConstrainedSystem:
    """A bead of mass 2 on the rotating-free parabola y = x²/2 (A = [-x, 1]), gravity along −y."""

    def A(q):  # type: ignore[no-untyped-def]
        q = np.asarray(q, dtype=float)
        return np.stack([-q[..., 0], np.ones_like(q[..., 0])], axis=-1)[..., None, :]

    def Ad(q, dq):  # type: ignore[no-untyped-def]
        dq = np.asarray(dq, dtype=float)
        return np.stack([-dq[..., 0], np.zeros_like(dq[..., 0])], axis=-1)[..., None, :]

    return hd.ConstrainedSystem(
        mass=lambda q: 2.0 * np.eye(2),
        coriolis=lambda q, dq: np.zeros((2, 2)),
        forces=lambda q, dq: np.array([0.0, 2.0 * 9.81]),
        constraint=A,
        constraint_dot=Ad,
        holonomic=lambda q: np.asarray(q)[..., 1:2] - np.asarray(q)[..., 0:1] ** 2 / 2,
        energy=lambda q, dq: np.sum(np.asarray(dq) ** 2, axis=-1) + 2.0 * 9.81 * np.asarray(q)[..., 1],
        vectorized=vectorized,
        n=2,
        k=1,
        name="bead on a parabola",
    )


def test_bead_on_parabola_by_hand():
    """x'' = -(g + x'^2) x / (1 + x^2) for the bead on y = x^2/2 (its Lagrangian in x alone, derived by hand)."""
    sys_ = _slider(True)
    x, dx = 0.7, -1.3
    q, dq = np.array([x, x**2 / 2]), np.array([dx, x * dx])
    ddq = hd.constrained_accelerations(sys_, q, dq)
    ddx = -(9.81 + dx**2) * x / (1 + x**2)
    np.testing.assert_allclose(ddq, [ddx, dx**2 + x * ddx], rtol=1e-13)


@pytest.mark.parametrize("batch", BATCH_SHAPES)
def test_non_vectorized_callables_are_looped(batch, rng):  # type: ignore[no-untyped-def]
    q = rng.standard_normal(batch + (2,))
    dq = rng.standard_normal(batch + (2,))
    F = rng.standard_normal(2)
    a = hd.constrained_dynamics(_slider(True), q, dq, F)
    b = hd.constrained_dynamics(_slider(False), q, dq, F)
    assert a[0].shape == batch + (2,) and a[1].shape == batch + (1,)
    np.testing.assert_allclose(a[0], b[0], rtol=0, atol=1e-14)
    np.testing.assert_allclose(a[1], b[1], rtol=0, atol=1e-14)
    np.testing.assert_allclose(hd.multipliers(_slider(False), q, dq, F), a[1], rtol=0, atol=1e-14)
    e = hd.constrained.mechanical_energy(_slider(False), q, dq)
    assert e.shape == batch


def test_constraint_forces_do_no_work(rng):  # type: ignore[no-untyped-def]
    """d'Alembert: q̇·Aᵀλ = 0 when A q̇ = 0, and Aᵀλ = F − Cq̇ − N − M q̈ (the equation itself)."""
    disk = hd.systems.rolling_disk(m=1.3, radius=0.4)
    q = rng.standard_normal((20, 4))
    dq1 = rng.standard_normal((20, 2))
    P = np.zeros((20, 4, 2))
    P[:, 2, 0] = P[:, 3, 1] = 1.0
    P[:, 0, 1] = 0.4 * np.cos(q[:, 2])
    P[:, 1, 1] = 0.4 * np.sin(q[:, 2])
    dq = np.einsum("tim,tm->ti", P, dq1)
    F = rng.standard_normal((20, 4))
    G = hd.constraint_forces(disk, q, dq, F)
    np.testing.assert_allclose(np.einsum("ti,ti->t", dq, G), 0.0, rtol=0, atol=1e-12)
    t = hd.constrained.constrained_terms(disk, q, dq)
    ddq = hd.constrained_accelerations(disk, q, dq, F)
    np.testing.assert_allclose(G, F - np.einsum("tij,tj->ti", t.M, ddq) - t.N, rtol=0, atol=1e-12)


@pytest.mark.parametrize("batch", BATCH_SHAPES)
@pytest.mark.parametrize(
    "system",
    [hd.systems.planar_pendulum(), hd.systems.rolling_disk(), hd.systems.four_bar(), hd.systems.knife_edge()],
    ids=lambda s: s.name,
)
def test_book_systems_broadcast_over_batches(system, batch, rng):  # type: ignore[no-untyped-def]
    """Batched multipliers, accelerations, residuals and energies equal the state-by-state values."""
    q = rng.uniform(-2, 2, batch + (system.n,))
    dq = rng.uniform(-2, 2, batch + (system.n,))
    ddq, lam = hd.constrained_dynamics(system, q, dq)
    assert ddq.shape == batch + (system.n,) and lam.shape == batch + (system.k,)
    E = hd.constrained.mechanical_energy(system, q, dq)
    vel = hd.constrained.constraint_residuals(system, q, dq)[1]
    assert E.shape == batch and vel.shape == batch
    for idx in np.ndindex(*batch):
        a, b = hd.constrained_dynamics(system, q[idx], dq[idx])
        np.testing.assert_allclose(ddq[idx], a, rtol=0, atol=1e-12)  # batched and single-state code paths
        np.testing.assert_allclose(lam[idx], b, rtol=0, atol=1e-12)
        assert abs(E[idx] - hd.constrained.mechanical_energy(system, q[idx], dq[idx])) < 1e-12


@pytest.mark.parametrize(
    "system",
    [
        hd.systems.planar_pendulum(m=1.5, l=0.8),
        hd.systems.rolling_disk(m=2.0, radius=0.3),
        hd.systems.four_bar(),
        hd.systems.knife_edge(),
        hd.systems.rs_example("nonintegrable"),
        hd.systems.rs_example("integrable"),
    ],
    ids=lambda s: s.name,
)
def test_constraint_dot_is_the_time_derivative_of_A(system, rng):  # type: ignore[no-untyped-def]
    """Ȧ against central differences of A(q + t q̇) (step 1e-6: truncation ~1e-12, round-off ~1e-10)."""
    q = rng.uniform(-2, 2, (10, system.n))
    dq = rng.standard_normal((10, system.n))
    eps = 1e-6
    fd = (system.constraint(q + eps * dq) - system.constraint(q - eps * dq)) / (2 * eps)
    np.testing.assert_allclose(system.constraint_dot(q, dq), fd, rtol=0, atol=1e-8)


@pytest.mark.parametrize(
    "system",
    [hd.systems.planar_pendulum(), hd.systems.four_bar(), hd.systems.rs_example("integrable")],
    ids=lambda s: s.name,
)
def test_holonomic_jacobian_is_A(system, rng):  # type: ignore[no-untyped-def]
    """∂h/∂q (central differences) equals the rows of A declared holonomic."""
    q = rng.uniform(-2, 2, (5, system.n))
    eps = 1e-6
    J = np.stack(
        [(system.holonomic(q + eps * e) - system.holonomic(q - eps * e)) / (2 * eps) for e in np.eye(system.n)], -1
    )
    np.testing.assert_allclose(J, system.constraint(q), rtol=0, atol=1e-8)  # truncation ~1e-12, round-off ~1e-10


def test_accelerations_satisfy_the_acceleration_constraint(rng):  # type: ignore[no-untyped-def]
    fb = hd.systems.four_bar()
    q = fb.assemble(rng.uniform(-np.pi, np.pi, 30))
    dq = fb.velocity(q, rng.standard_normal(30))
    ddq = hd.constrained_accelerations(fb, q, dq)
    t = hd.constrained.constrained_terms(fb, q, dq)
    res = np.einsum("tki,ti->tk", t.A, ddq) + np.einsum("tki,ti->tk", t.Adot, dq)
    np.testing.assert_allclose(res, 0.0, rtol=0, atol=1e-10)  # accelerations of order 10-100: round-off


# ------------------------------------------------------------------------------------------------- bad inputs


def test_system_argument_errors():
    pend = hd.systems.planar_pendulum()
    with pytest.raises(ShapeError, match=r"q: expected shape \(\.\.\., 2\), got \(3,\)"):
        hd.multipliers(pend, [0.0, 1.0, 2.0], [0.0, 0.0])
    with pytest.raises(ShapeError, match=r"dq: expected shape \(\.\.\., 2\), got \(3,\)"):
        hd.multipliers(pend, [0.0, 1.0], [0.0, 0.0, 1.0])
    with pytest.raises(ShapeError, match="q, dq: batch shapes"):
        hd.multipliers(pend, np.zeros((3, 2)), np.zeros((4, 2)))
    with pytest.raises(ShapeError, match=r"F: expected shape \(\.\.\., 2\)"):
        hd.multipliers(pend, [0.0, 1.0], [0.0, 0.0], F=[1.0, 2.0, 3.0])
    with pytest.raises(ShapeError, match="F: expected shape"):
        hd.multipliers(pend, np.zeros((3, 2)), np.zeros((3, 2)), F=np.zeros((4, 2)))
    with pytest.raises(InputError, match="system: expected a ConstrainedSystem"):
        hd.multipliers("pendulum", [0.0, 1.0], [0.0, 0.0])  # type: ignore[arg-type]


def test_callable_output_shapes_are_checked():
    bad = hd.ConstrainedSystem(
        mass=lambda q: np.eye(3),
        coriolis=lambda q, dq: np.zeros((2, 2)),
        forces=lambda q, dq: np.zeros(2),
        constraint=lambda q: np.ones((1, 2)),
        constraint_dot=lambda q, dq: np.zeros((1, 2)),
    )
    with pytest.raises(ShapeError, match=r"mass\(q\): expected shape \(\.\.\., 2, 2\), got \(3, 3\)"):
        hd.constrained_accelerations(bad, [0.0, 0.0], [0.0, 0.0])
    bad2 = hd.ConstrainedSystem(
        mass=lambda q: np.eye(2),
        coriolis=lambda q, dq: np.zeros((2, 2)),
        forces=lambda q, dq: np.zeros(2),
        constraint=lambda q: np.ones((1, 2)),
        constraint_dot=lambda q, dq: np.zeros((2, 2)),
    )
    with pytest.raises(ShapeError, match=r"constraint_dot\(q, dq\): expected shape \(\.\.\., 1, 2\)"):
        hd.constrained_accelerations(bad2, [0.0, 0.0], [0.0, 0.0])
    bad3 = hd.ConstrainedSystem(
        mass=lambda q: np.eye(2),
        coriolis=lambda q, dq: np.zeros((2, 2)),
        forces=lambda q, dq: np.zeros(2),
        constraint=lambda q: np.ones((1, 2)),
        constraint_dot=lambda q, dq: np.zeros((1, 2)),
        k=2,
    )
    with pytest.raises(ShapeError, match=r"constraint\(q\): expected shape \(\.\.\., 2, 2\), got \(1, 2\)"):
        hd.constrained_accelerations(bad3, [0.0, 0.0], [0.0, 0.0])


def test_nan_is_never_silent():
    pend = hd.systems.planar_pendulum()
    with pytest.raises(InputError, match="q: expected finite values"):
        hd.multipliers(pend, [np.nan, -1.0], [0.0, 0.0])
    with pytest.raises(InputError, match="F: expected finite values"):
        hd.multipliers(pend, [0.0, -1.0], [0.0, 0.0], F=[np.inf, 0.0])
    with pytest.raises(InputError, match="M: expected finite values"):
        hd.solve_constrained([[np.nan]], [[1.0]], [0.0], [0.0])
    bad = hd.ConstrainedSystem(
        mass=lambda q: np.eye(1) / q[0],  # singular at q = 0: inf
        coriolis=lambda q, dq: np.zeros((1, 1)),
        forces=lambda q, dq: np.zeros(1),
        constraint=lambda q: np.zeros((0, 1)),
        constraint_dot=lambda q, dq: np.zeros((0, 1)),
    )
    with np.errstate(divide="ignore"), pytest.raises(InputError, match=r"mass\(q\): expected finite values"):
        hd.constrained_accelerations(bad, [0.0], [0.0])


def test_constructor_errors():
    z = lambda *a: np.zeros(1)  # noqa: E731
    with pytest.raises(InputError, match="mass: expected a callable"):
        hd.ConstrainedSystem(mass=np.eye(2), coriolis=z, forces=z, constraint=z, constraint_dot=z)
    with pytest.raises(InputError, match="dependent: expected one of"):
        hd.ConstrainedSystem(mass=z, coriolis=z, forces=z, constraint=z, constraint_dot=z, dependent="no")
    with pytest.raises(InputError, match="n: expected a non-negative int"):
        hd.ConstrainedSystem(mass=z, coriolis=z, forces=z, constraint=z, constraint_dot=z, n=-1)
    with pytest.raises(InputError, match="holonomic_rows: given without"):
        hd.ConstrainedSystem(mass=z, coriolis=z, forces=z, constraint=z, constraint_dot=z, holonomic_rows=(0,))
    with pytest.raises(InputError, match="coordinates: expected 2 names"):
        hd.ConstrainedSystem(mass=z, coriolis=z, forces=z, constraint=z, constraint_dot=z, n=2, coordinates=("x",))


def test_mechanical_energy_needs_energy():
    sys_ = hd.ConstrainedSystem(
        mass=lambda q: np.eye(1),
        coriolis=lambda q, dq: np.zeros((1, 1)),
        forces=lambda q, dq: np.zeros(1),
        constraint=lambda q: np.zeros((0, 1)),
        constraint_dot=lambda q, dq: np.zeros((0, 1)),
    )
    with pytest.raises(InputError, match="has no energy callable"):
        hd.constrained.mechanical_energy(sys_, [0.0], [0.0])


# -------------------------------------------------------------------------------------------------- reduction


def test_numeric_reduction_equals_multiplier_form(rng):  # type: ignore[no-untyped-def]
    """Lagrange–d'Alembert accelerations of q1 equal those of the multiplier form, for the disk and the four-bar."""
    disk = hd.systems.rolling_disk(m=1.1, radius=0.35)
    red = hd.reduce_system(disk, disk.independent)
    q = rng.standard_normal((25, 4))
    dq1 = rng.standard_normal((25, 2))
    dq = np.einsum("tim,tm->ti", red.velocity_map(q), dq1)
    F = rng.standard_normal((25, 4))
    np.testing.assert_allclose(hd.constrained.constraint_residuals(disk, q, dq)[1], 0.0, rtol=0, atol=1e-14)
    np.testing.assert_allclose(
        hd.constrained.reduced_accelerations(red, q, dq1, F),
        hd.constrained_accelerations(disk, q, dq, F)[:, 2:],
        rtol=0,
        atol=1e-12,
    )
    fb = hd.systems.four_bar()
    red4 = hd.reduce_system(fb, [0])
    q = fb.assemble(rng.uniform(-np.pi, np.pi, 25))
    dq = fb.velocity(q, rng.standard_normal(25))
    F = rng.standard_normal((25, 4))
    np.testing.assert_allclose(
        hd.constrained.reduced_accelerations(red4, q, dq[:, :1], F),
        hd.constrained_accelerations(fb, q, dq, F)[:, :1],
        rtol=1e-9,  # A2^-1 of the linkage has condition ~10: round-off amplified
        atol=1e-9,
    )


def test_reduction_errors():
    disk = hd.systems.rolling_disk()
    with pytest.raises(InputError, match=r"independent: expected n - k = 2 indices, got 3"):
        hd.reduce_system(disk, [0, 1, 2])
    with pytest.raises(InputError, match="independent: expected distinct indices"):
        hd.reduce_system(disk, [2, 2])
    red = hd.reduce_system(disk, [0, 1])  # A2 = columns (theta, phi): singular everywhere
    with pytest.raises(SingularConfigurationError, match=r"A2 \(the columns \(2, 3\) of A\) is singular"):
        hd.constrained.reduced_accelerations(red, np.zeros(4), np.zeros(2))
    red = hd.reduce_system(disk, [2, 3])
    with pytest.raises(ShapeError, match=r"dq1: expected shape \(\.\.\., 2\)"):
        hd.constrained.reduced_accelerations(red, np.zeros(4), np.zeros(3))


# ------------------------------------------------------------------------------------------------- projection


def test_projection_onto_the_manifold(rng):  # type: ignore[no-untyped-def]
    fb = hd.systems.four_bar()
    q0 = fb.assemble(0.4)
    dq0 = fb.velocity(q0, 1.0)
    q, dq = q0 + 1e-3 * rng.standard_normal(4), dq0 + 1e-2 * rng.standard_normal(4)
    qp, dqp = hd.project(fb, q, dq)
    pos, vel = hd.constrained.constraint_residuals(fb, qp, dqp)
    assert float(pos) < 1e-12 and float(vel) < 1e-12
    # the velocity correction is M-orthogonal to the admissible velocities: it lies in M^-1 A^T
    t = hd.constrained.constrained_terms(fb, qp, dq)
    corr = dq - dqp
    coeff = np.linalg.lstsq(np.linalg.solve(t.M, t.A.T), corr, rcond=None)[0]
    np.testing.assert_allclose(np.linalg.solve(t.M, t.A.T) @ coeff, corr, rtol=0, atol=1e-12)


def test_projection_failure():
    pend = hd.systems.planar_pendulum()
    with pytest.raises(ConstraintViolationError, match="did not converge"):
        hd.project(pend, [3.0, 4.0], [0.0, 0.0], max_iter=1)

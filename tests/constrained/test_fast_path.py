"""The one-state path of ``constrained_dynamics`` (float64 arrays: the callables once, then the compiled
``_compiled.kkt_dynamics_one``) against the checked NumPy path, and its errors: every check of the checked path
still fires, naming the argument, when the input comes as arrays."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

import handdyn as hd
from handdyn import _compiled as _k
from handdyn.errors import InputError, RankDeficientError, ShapeError, SingularConfigurationError


def _system(mass: Any = None, constraint: Any = None, **kw: Any) -> hd.ConstrainedSystem:
    """A point mass in the plane on the line x = y, with replaceable callables (Ȧ = 0 of A's shape)."""
    constraint = constraint or (lambda q: np.array([[1.0, -1.0]]))
    return hd.ConstrainedSystem(
        mass=mass or (lambda q: np.eye(2)),
        coriolis=lambda q, dq: np.zeros((2, 2)),
        forces=lambda q, dq: np.array([0.0, 9.81]),
        constraint=constraint,
        constraint_dot=lambda q, dq: np.zeros(np.shape(constraint(q))),
        **kw,
    )


def _book_states(system: hd.ConstrainedSystem, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    if isinstance(system, hd.systems.FourBar):
        q = system.assemble(rng.uniform(-3, 3))
        return q, system.velocity(q, rng.normal())
    n = 4 if system.n is None else system.n
    return rng.normal(size=n), rng.normal(size=n)


@pytest.mark.parametrize(
    "make",
    [hd.systems.four_bar, hd.systems.planar_pendulum, hd.systems.rolling_disk, hd.systems.knife_edge,
     lambda: hd.systems.four_bar_symbolic((0.3, 1.0, 0.8, 1.0), (1, 1, 1, 1), 9.81).numeric()],
)
def test_one_state_path_equals_the_checked_path(make: Any, rng: np.random.Generator) -> None:
    system = make()
    for _ in range(5):
        q, dq = _book_states(system, rng)
        F = rng.normal(size=q.shape)
        for force in (None, F):
            ddq, lam = hd.constrained_dynamics(system, q, dq, force)
            # lists take the checked path (as_array, the NumPy KKT): the same equations, another summation order;
            # the matrices are well conditioned here, so 1e-10 relative
            Fl = None if force is None else F.tolist()
            ddq_c, lam_c = hd.constrained_dynamics(system, q.tolist(), dq.tolist(), Fl)
            scale = max(1.0, float(np.abs(ddq_c).max()), float(np.abs(lam_c).max()))
            np.testing.assert_allclose(ddq, ddq_c, atol=1e-10 * scale)
            np.testing.assert_allclose(lam, lam_c, atol=1e-10 * scale)
            assert ddq.shape == q.shape and lam.shape == lam_c.shape


def test_the_compiled_dynamics_kernel_is_the_kkt_solve_of_r_and_c(rng: np.random.Generator) -> None:
    n, k = 6, 3
    B = rng.normal(size=(n, n))
    M, C, N = B @ B.T + n * np.eye(n), rng.normal(size=(n, n)), rng.normal(size=n)
    A, Ad, dq, F = rng.normal(size=(k, n)), rng.normal(size=(k, n)), rng.normal(size=n), rng.normal(size=n)
    out = np.empty(n + k)
    assert _k.kkt_dynamics_one(M, C, N, A, Ad, dq, F, 1e-10, out) == 0
    K = np.block([[M, A.T], [A, np.zeros((k, k))]])  # LAPACK on the dense KKT system, MLS (6.5)
    x = np.linalg.solve(K, np.concatenate([F - C @ dq - N, -Ad @ dq]))
    np.testing.assert_allclose(out, x, atol=1e-10 * max(1.0, float(np.abs(x).max())))  # condition ~1e2
    assert _k.kkt_dynamics_one(M, C, N, A, Ad, dq, np.zeros(0), 1e-10, out) == 0  # F of length 0: F = 0
    x0 = np.linalg.solve(K, np.concatenate([-C @ dq - N, -Ad @ dq]))
    np.testing.assert_allclose(out, x0, atol=1e-10 * max(1.0, float(np.abs(x0).max())))
    for bad in (C, N, A, Ad):
        saved = bad.flat[0]
        bad.flat[0] = np.nan
        assert _k.kkt_dynamics_one(M, C, N, A, Ad, dq, F, 1e-10, out) == 3
        bad.flat[0] = saved


def test_the_callables_are_called_once_a_state() -> None:
    calls = {"mass": 0}

    def mass(q: np.ndarray) -> np.ndarray:
        calls["mass"] += 1
        return np.eye(2)

    sys = _system(mass=mass)
    hd.constrained_accelerations(sys, np.zeros(2), np.zeros(2))
    assert calls["mass"] == 1
    dep = _system(mass=mass, constraint=lambda q: np.array([[1.0, -1.0], [2.0, -2.0]]), dependent="lstsq")
    with pytest.warns(hd.constrained.RankDeficientWarning):  # the kernel hands back; the SVD path reuses the terms
        hd.constrained_accelerations(dep, np.zeros(2), np.zeros(2))
    assert calls["mass"] == 2


def test_array_inputs_are_still_checked() -> None:
    z = np.zeros(2)
    with pytest.raises(InputError, match="q: expected finite values"):
        hd.constrained_accelerations(_system(), np.array([np.nan, 0.0]), z)
    with pytest.raises(InputError, match="dq: expected finite values"):
        hd.constrained_accelerations(_system(), z, np.array([0.0, np.inf]))
    with pytest.raises(InputError, match="F: expected finite values"):
        hd.constrained_accelerations(_system(), z, z, np.array([np.inf, 0.0]))
    with pytest.raises(InputError, match=r"mass\(q\): expected finite values"):
        hd.constrained_accelerations(_system(mass=lambda q: np.full((2, 2), np.nan)), z, z)
    with pytest.raises(InputError, match=r"mass\(q\).*symmetric"):
        hd.constrained_accelerations(_system(mass=lambda q: np.array([[1.0, 0.5], [0.0, 1.0]])), z, z)
    with pytest.raises(SingularConfigurationError, match="not symmetric positive definite"):
        hd.constrained_accelerations(_system(mass=lambda q: -np.eye(2)), z, z)
    with pytest.raises(ShapeError, match=r"mass\(q\): expected shape \(\.\.\., 2, 2\), got \(3, 3\)"):
        hd.constrained_accelerations(_system(mass=lambda q: np.eye(3)), z, z)
    with pytest.raises(ShapeError, match=r"constraint\(q\): expected shape \(\.\.\., 2, 2\), got \(1, 2\)"):
        hd.constrained_accelerations(_system(k=2), z, z)
    with pytest.raises(InputError, match=r"constraint\(q\): expected finite values"):
        hd.constrained_accelerations(_system(constraint=lambda q: np.array([[np.nan, 1.0]])), z, z)
    with pytest.raises(RankDeficientError, match="dependent"):
        hd.constrained_accelerations(_system(constraint=lambda q: np.array([[1.0, -1.0], [2.0, -2.0]])), z, z)
    with pytest.raises(ShapeError, match=r"q: expected shape \(\.\.\., 2\), got \(3,\)"):
        hd.constrained_accelerations(hd.systems.planar_pendulum(), np.zeros(3), np.zeros(3))


def test_other_dtypes_and_layouts_take_the_checked_path(rng: np.random.Generator) -> None:
    fb = hd.systems.four_bar()
    q = fb.assemble(0.4)
    dq = fb.velocity(q, 0.9)
    ref = hd.constrained_accelerations(fb, q, dq)
    # float32 input and a strided view: the same numbers up to float32's rounding of q (1e-6 relative)
    np.testing.assert_allclose(hd.constrained_accelerations(fb, q.astype(np.float32), dq), ref, rtol=1e-4, atol=1e-4)
    wide = np.stack([q, q], axis=-1)[:, 0]  # non-contiguous view, the same values
    np.testing.assert_array_equal(hd.constrained_accelerations(fb, wide, dq), ref)


@pytest.mark.parametrize("batch", [(), (1,), (3, 1, 2, 1)])
def test_four_bar_compiled_terms_equal_its_numpy_callables(batch: tuple[int, ...], rng: np.random.Generator) -> None:
    fb = hd.systems.four_bar((0.4, 0.9, 0.7, 1.1), (1.0, 1.5, 0.8, 1.2), 9.81)
    q = rng.uniform(-3, 3, batch + (4,))
    dq = rng.normal(size=batch + (4,))
    M, C, N, A, Ad = fb.terms(q, dq)
    # the NumPy _PlanarChain and loop formulas (einsums over masks) and the compiled loops: the same closed forms,
    # summed in another order, so agreement to rounding (entries are O(1))
    for got, want in ((M, fb.mass(q)), (C, fb.coriolis(q, dq)), (N, fb.forces(q, dq)), (A, fb.constraint(q)),
                      (Ad, fb.constraint_dot(q, dq))):
        assert got.shape == want.shape
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    Mb, *_ = fb.terms(q, dq[..., :1, :] if batch else dq)  # broadcasting between q and dq
    np.testing.assert_allclose(Mb, M, atol=1e-12)

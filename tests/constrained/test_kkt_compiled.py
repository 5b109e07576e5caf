"""The compiled single-state KKT solve (``_compiled.kkt_solve_one``, the path of ``solve_constrained`` for one
state) against the batched NumPy path (Cholesky + SVD) and the dense KKT system solved by LAPACK."""

from __future__ import annotations

import numpy as np
import pytest

import handdyn as hd
from handdyn import _compiled as _k


def _random(rng: np.random.Generator, n: int, k: int) -> tuple[np.ndarray, ...]:
    B = rng.normal(size=(n, n))
    M = B @ B.T + n * np.eye(n)
    return M, rng.normal(size=(k, n)), rng.normal(size=n), rng.normal(size=k)


@pytest.mark.parametrize("n, k", [(1, 0), (2, 1), (4, 3), (6, 2), (12, 9), (16, 16)])
def test_compiled_kkt_equals_the_dense_system_and_the_batched_path(n: int, k: int, rng: np.random.Generator) -> None:
    for _ in range(10):
        M, A, r, c = _random(rng, n, k)
        ddq, lam = np.empty(n), np.empty(k)
        assert _k.kkt_solve_one(M, A, r, c, 1e-10, ddq, lam) == 0
        # [M Aᵀ; A 0] (ddq, λ) = (r, −c), LAPACK: agreement to 1e-10 relative (condition numbers ~1e2 here)
        K = np.block([[M, A.T], [A, np.zeros((k, k))]])
        x = np.linalg.solve(K, np.concatenate([r, -c]))
        scale = max(1.0, float(np.abs(x).max()))
        np.testing.assert_allclose(ddq, x[:n], atol=1e-10 * scale)
        np.testing.assert_allclose(lam, x[n:], atol=1e-10 * scale)
        ddq_b, lam_b = hd.solve_constrained(M[None], A[None], r[None], c[None])  # the batched NumPy path
        np.testing.assert_allclose(ddq, ddq_b[0], atol=1e-12 * scale)
        np.testing.assert_allclose(lam, lam_b[0], atol=1e-12 * scale)
        ddq_1, lam_1 = hd.solve_constrained(M, A, r, c)
        np.testing.assert_array_equal(ddq_1, ddq)
        np.testing.assert_array_equal(lam_1, lam)


def test_compiled_kkt_hands_dependent_constraints_and_singular_inertia_back(rng: np.random.Generator) -> None:
    M, A, r, c = _random(rng, 5, 3)
    A[2] = A[0] + A[1]  # dependent: the SVD path decides (and raises by default)
    ddq, lam = np.empty(5), np.empty(3)
    assert _k.kkt_solve_one(M, A, r, c, 1e-10, ddq, lam) == 2
    with pytest.raises(hd.errors.RankDeficientError):
        hd.solve_constrained(M, A, r, c)
    assert _k.kkt_solve_one(-M, A[:2], r, c[:2], 1e-10, ddq, lam[:2]) == 1
    with pytest.raises(hd.SingularConfigurationError):
        hd.solve_constrained(-M, A[:2], r, c[:2])

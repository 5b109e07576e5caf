"""Thin helpers around Clarabel's Python API (private): dense-to-CSC conversion, settings, status handling."""

from __future__ import annotations

from typing import Any

import clarabel
import numpy as np
from scipy import sparse

from ..._validation import FloatArray
from ...errors import SolverError

OK_STATUSES = ("Solved", "AlmostSolved")
INFEASIBLE_STATUSES = ("PrimalInfeasible", "AlmostPrimalInfeasible")


def settings(*, updatable: bool = False, tol: float = 1e-10) -> Any:
    """Quiet settings with tighter tolerances than Clarabel's defaults (1e-8).

    ``updatable``: presolve off and structural zeros kept, which Clarabel's data-update API requires
    (``DefaultSolver.update(P=, q=, A=, b=)`` refuses otherwise).
    """
    st = clarabel.DefaultSettings()
    st.verbose = False
    st.tol_gap_abs = tol
    st.tol_gap_rel = tol
    st.tol_feas = tol
    st.tol_ktratio = 1e-7
    if updatable:
        st.presolve_enable = False
        st.input_sparse_dropzeros = False
        st.chordal_decomposition_enable = False
    return st


_DEFAULT = settings()


def default_settings() -> Any:
    return _DEFAULT


def dense_csc(A: FloatArray) -> sparse.csc_matrix:
    """A CSC matrix with every entry of the dense ``A`` as a structural entry (so its values can be updated)."""
    r, c = A.shape
    indices = np.tile(np.arange(r, dtype=np.int32), c)
    indptr = np.arange(0, r * c + 1, r, dtype=np.int32)
    return sparse.csc_matrix((np.asarray(A, dtype=np.float64).ravel(order="F"), indices, indptr), shape=(r, c))


_ZERO: dict[int, sparse.csc_matrix] = {}


def zero_csc(n: int) -> sparse.csc_matrix:
    """The n×n zero matrix in CSC form (cached: Clarabel copies its inputs, so sharing it is safe)."""
    Z = _ZERO.get(n)
    if Z is None:
        Z = _ZERO[n] = sparse.csc_matrix(
            (np.zeros(0), np.zeros(0, dtype=np.int32), np.zeros(n + 1, dtype=np.int32)), shape=(n, n)
        )
    return Z


def cone_list(cones: list[tuple[str, int]], n_eq: int = 0) -> list[Any]:
    out: list[Any] = [clarabel.ZeroConeT(n_eq)] if n_eq else []
    for kind, n in cones:
        if kind == "soc":
            out.append(clarabel.SecondOrderConeT(n))
        elif kind == "lin":
            out.append(clarabel.NonnegativeConeT(n))
        else:  # pragma: no cover
            raise AssertionError(kind)
    return out


def status_name(sol: Any) -> str:
    return str(sol.status).split(".")[-1]


def require_solved(sol: Any, what: str) -> None:
    name = status_name(sol)
    if name not in OK_STATUSES:
        raise SolverError(f"{what}: Clarabel stopped with status {name} after {sol.iterations} iterations")

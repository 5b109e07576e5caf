"""The package's one way into Clarabel (private): settings, CSC data, cones, one-shot and updatable programs, and
Clarabel's status turned into handdyn errors.

Every Clarabel call of handdyn goes through this module. Two entry points:

* :func:`solve_once` builds a program, solves it and returns its primal solution, raising
  :class:`handdyn.errors.SolverError` unless Clarabel reports it solved (the margin program of force closure);
* :class:`UpdatableProgram` keeps one Clarabel solver for a fixed sparsity pattern and re-solves it after its
  data (``q``, the values of ``A``, ``b``) changed in place, through Clarabel's data-update API
  (``DefaultSolver.update(q=, A=, b=)``, which needs presolve off and structural zeros kept:
  ``settings(updatable=True)``): the symbolic factorisation and every allocation are reused (the contact-force
  program of a control loop).

Both return a :class:`Solution` (status name, iterations, x, z); :meth:`Solution.raise_for_status` maps
Clarabel's status to :class:`handdyn.InfeasibleError` (with the certificate's separating direction) or
:class:`handdyn.errors.SolverError`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import clarabel
import numpy as np

from ..._validation import FloatArray
from ...errors import InfeasibleError, SolverError

if TYPE_CHECKING:
    from scipy import sparse

OK_STATUSES = ("Solved", "AlmostSolved")
INFEASIBLE_STATUSES = ("PrimalInfeasible", "AlmostPrimalInfeasible")


# ============================================================================================ settings and data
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
_UPDATABLE: dict[float, Any] = {}


def updatable_settings(tol: float) -> Any:
    """The shared ``settings(updatable=True, tol=tol)`` (cached per tolerance; Clarabel copies its settings)."""
    st = _UPDATABLE.get(tol)
    if st is None:
        st = _UPDATABLE[tol] = settings(updatable=True, tol=tol)
    return st


def default_settings() -> Any:
    """The shared settings of :func:`settings` (tolerance 1e-10, not updatable)."""
    return _DEFAULT


def dense_csc(A: FloatArray) -> sparse.csc_matrix:
    """A CSC matrix with every entry of the dense ``A`` as a structural entry (so its values can be updated)."""
    r, c = A.shape
    indices = np.tile(np.arange(r, dtype=np.int32), c)
    indptr = np.arange(0, r * c + 1, r, dtype=np.int32)
    from scipy import sparse  # deferred: scipy.sparse costs a visible share of import handdyn

    return sparse.csc_matrix((np.asarray(A, dtype=np.float64).ravel(order="F"), indices, indptr), shape=(r, c))


_ZERO: dict[int, sparse.csc_matrix] = {}


def zero_csc(n: int) -> sparse.csc_matrix:
    """The n×n zero matrix in CSC form (cached: Clarabel copies its inputs, so sharing it is safe)."""
    Z = _ZERO.get(n)
    if Z is None:
        from scipy import sparse

        Z = _ZERO[n] = sparse.csc_matrix(
            (np.zeros(0), np.zeros(0, dtype=np.int32), np.zeros(n + 1, dtype=np.int32)), shape=(n, n)
        )
    return Z


def cone_list(cones: list[tuple[str, int]], n_eq: int = 0) -> list[Any]:
    """Clarabel cones for ``[(kind, size), ...]`` (kind "soc" or "lin"), after a zero cone of ``n_eq`` rows."""
    out: list[Any] = [clarabel.ZeroConeT(n_eq)] if n_eq else []
    for kind, n in cones:
        if kind == "soc":
            out.append(clarabel.SecondOrderConeT(n))
        elif kind == "lin":
            out.append(clarabel.NonnegativeConeT(n))
        else:  # pragma: no cover
            raise AssertionError(kind)
    return out


# ============================================================================================ solutions
def status_name(sol: Any) -> str:
    """Clarabel's status of a raw solution as a string ("Solved", "PrimalInfeasible", ...)."""
    return str(sol.status).split(".")[-1]


class Solution:
    """A Clarabel solution: ``status`` (name), ``iterations``, ``x`` (primal, ndarray) and ``z`` (dual, ndarray,
    converted on first use)."""

    __slots__ = ("_raw", "_z", "iterations", "status", "x")

    def __init__(self, raw: Any) -> None:
        self._raw = raw
        self.status = status_name(raw)
        self.iterations = int(raw.iterations)
        self.x: FloatArray = np.asarray(raw.x)
        self._z: FloatArray | None = None

    @property
    def z(self) -> FloatArray:
        if self._z is None:
            self._z = np.asarray(self._raw.z)
        return self._z

    @property
    def solved(self) -> bool:
        return self.status in OK_STATUSES

    @property
    def infeasible(self) -> bool:
        return self.status in INFEASIBLE_STATUSES

    def raise_for_status(self, what: str, *, infeasible: str | None = None, direction_rows: int = 0) -> None:
        """Raise unless Clarabel solved the program.

        With ``infeasible`` (a message), a primal-infeasible status raises :class:`handdyn.InfeasibleError` with
        that message and, as ``direction``, the first ``direction_rows`` entries of Clarabel's certificate *z*
        normalised (a separating direction of the equality rows; None if zero); every other status that is not
        "Solved" / "AlmostSolved" raises :class:`handdyn.errors.SolverError`.
        """
        if infeasible is not None and self.status in INFEASIBLE_STATUSES:
            z = self.z[:direction_rows]
            nz = float(np.linalg.norm(z))
            raise InfeasibleError(f"{infeasible} (Clarabel status {self.status})",
                                  direction=z / nz if nz > 0 else None)
        if self.status not in OK_STATUSES:
            raise SolverError(f"{what}: Clarabel stopped with status {self.status} after {self.iterations} iterations")


# ============================================================================================ programs
def solve_once(P: sparse.csc_matrix, q: FloatArray, A: sparse.csc_matrix, b: FloatArray, cones: list[Any],
               what: str, st: Any = None) -> FloatArray:
    """min ½xᵀPx + qᵀx s.t. b − Ax ∈ cones (P upper triangular, CSC), solved once: the primal solution x.

    Raises :class:`handdyn.errors.SolverError` (naming ``what``) unless Clarabel reports the program solved. ``st``:
    Clarabel settings, default :func:`default_settings`.
    """
    sol = Solution(clarabel.DefaultSolver(P, q, A, b, cones, _DEFAULT if st is None else st).solve())
    sol.raise_for_status(what)
    return sol.x


class UpdatableProgram:
    """One Clarabel program re-solved after its data changed in place (Clarabel's data-update API).

    Parameters
    ----------
    P : scipy.sparse.csc_matrix
        Upper triangle of the quadratic term (fixed).
    q, b : ndarray
        Owned by the program: change their entries in place (``prog.q[:] = ...``) before :meth:`solve`.
    A_data : ndarray
        The values of the CSC matrix A (pattern ``indices``, ``indptr``, ``shape``), owned likewise; every entry the
        caller will change must be a structural entry of the pattern.
    indices, indptr : ndarray
    shape : tuple of int
    cones : list
        Clarabel cones (:func:`cone_list`).
    st : clarabel.DefaultSettings
        Settings with ``updatable=True`` (:func:`settings`).

    The Clarabel solver is built on the first :meth:`solve`; later calls pass the new ``A_data`` and ``b`` (and
    ``q`` when told it changed) to ``DefaultSolver.update``.
    """

    def __init__(self, P: sparse.csc_matrix, q: FloatArray, A_data: FloatArray, indices: np.ndarray,
                 indptr: np.ndarray, shape: tuple[int, int], b: FloatArray, cones: list[Any], st: Any) -> None:
        self.P = P
        self.q = q
        self.A_data = A_data
        self.b = b
        self._pattern = (indices, indptr, shape)
        self._cones = cones
        self._settings = st
        self._solver: Any = None

    def solve(self, *, q_changed: bool = False) -> Solution:
        """Solve with the current data; ``q_changed``: ``q`` was changed since the last solve."""
        if self._solver is None:
            from scipy import sparse

            indices, indptr, shape = self._pattern
            A = sparse.csc_matrix((self.A_data.copy(), indices, indptr), shape=shape)
            self._solver = clarabel.DefaultSolver(self.P, self.q, A, self.b, self._cones, self._settings)
            if not self._solver.is_data_update_allowed():  # pragma: no cover - settings make it allowed
                raise SolverError("Clarabel refuses data updates with these settings")
        elif q_changed:
            self._solver.update(q=self.q, A=self.A_data, b=self.b)
        else:
            self._solver.update(A=self.A_data, b=self.b)
        return Solution(self._solver.solve())

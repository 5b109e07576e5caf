r"""Internal forces and optimal contact forces (MLS §5.3 and §6.2/§6.5, where the hand controller needs them).

**Internal forces** are contact forces that exert no net wrench on the object, :math:`f \in \mathcal N(G)`
(MLS §5.3); they squeeze the object without moving it. :func:`internal_force_basis` gives an orthonormal basis,
:func:`max_margin_internal_force` the strictly internal force whose smallest cone margin is largest (normal forces
summing to one; the certificate of :func:`handdyn.force_closure`), and :func:`controllable_internal_forces` the
internal forces the joint torques can set, :math:`\mathcal N(G) \cap \mathcal R(J_h)`: with
:math:`\tau = J_h^T f`, the part of *f* in :math:`\mathcal N(J_h^T)` produces no torque and is held by the finger
structure (it is determined by the compliance, not by the actuators; Bicchi, "On the closure properties of robotic
grasping", IJRR 1995).

**Optimal contact forces** for a wanted object wrench :math:`F_o` (object body coordinates, force first):

.. math:: \min_f\ \tfrac12\|W f\|^2 \quad\text{or}\quad \max_{f,t}\ t
   \qquad\text{s.t.}\quad G f = F_o,\quad f_{c_i} - t\,e_{c_i} \in FC_{c_i},\quad f_{i,\mathrm{normal}} \le f_{\max}

(for the norm objective *t* = 0, i.e. plain cone membership). Both are second-order cone programs.
:class:`ContactForceSolver` is built once for a grasp structure (number and models of the contacts, friction,
objective) and re-solved with a new *G* and :math:`F_o` every control tick. The ``min_norm`` program is solved by
compiled code (``grasp._conic._qp``): warm, by Newton's method on the KKT equations of the last active set (one
or two steps when the set is unchanged); cold, by a compiled interior-point method with the structure-exploiting
reduction of Boyd and Wegbreit (2007), whose answer the same Newton method refines to the exact optimum (KKT
residual ≤ 1e-11 relative). Clarabel (through ``grasp._conic``, the package's one way into it) solves the
``max_margin`` program and whatever the compiled path does not converge on (re-solved through Clarabel's
data-update API, ``DefaultSolver.update(A=..., b=...)``, which reuses the symbolic factorisation). An infeasible
wrench raises :class:`handdyn.InfeasibleError` with a certificate, never a wrong force: ``direction`` is a unit
wrench *d* with :math:`d^T G f \le \beta` for every admissible *f* and :math:`d^T F_o > \beta` (β = 0 without
normal-force bounds: *d* has a non-positive inner product with every generator of every cone's image
:math:`G_i\,FC_i`), from the Farkas alternative of Clarabel's dual (``grasp._conic._certificate``), and the
message gives β and :math:`d^T F_o`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array, check_finite
from ..errors import FrictionConeViolation, InfeasibleError, InputError, ShapeError, SolverError
from ._closure import MARGIN_TOL, _max_margin
from ._conic import _clarabel
from ._conic._certificate import infeasible_error as _infeasible_error
from ._conic._polish import polish as _polish
from ._conic._qp import CompiledQP as _CompiledQP
from ._conic._qp import compiled_qp as _compiled_qp
from ._conic._structure import structure_of as _structure_of
from ._contacts import Contact, as_contacts
from ._map import RANK_RTOL, _intersection, _svd_spaces, grasp_map

if TYPE_CHECKING:
    from scipy import sparse

__all__ = [
    "ContactForceSolver",
    "controllable_internal_forces",
    "internal_force_basis",
    "max_margin_internal_force",
    "optimal_contact_forces",
]


# ============================================================================================ internal forces
def internal_force_basis(G: ArrayLike, *, rtol: float = RANK_RTOL) -> FloatArray:
    r"""An orthonormal basis of the internal forces :math:`\mathcal N(G)`, shape (m, d) (MLS §5.3).

    Parameters
    ----------
    G : array-like, shape (p, m)
        Grasp map.
    rtol : float
        Singular values below ``rtol`` · σ_max count as zero.
    """
    Gm = as_array(G, "G", (None, None), batch=False)
    check_finite(Gm, "G")
    return _svd_spaces(Gm, rtol)[4]


def max_margin_internal_force(contacts: Sequence[Contact]) -> tuple[FloatArray, float]:
    r"""The strictly internal force with the largest smallest cone margin, and that margin.

    Solves :math:`\max t` s.t. :math:`Gf = 0`, :math:`\sum_i f_{i,\mathrm{normal}} = 1`,
    :math:`f_{c_i} - t\,e_{c_i} \in FC_{c_i}` (the program of :func:`handdyn.force_closure`).

    Returns
    -------
    f : ndarray, shape (Σm,)
        Normal forces sum to 1; scale it to the squeeze you want.
    margin : float
        Its smallest cone margin, > 0.

    Raises
    ------
    InfeasibleError
        No strictly internal force exists.
    """
    cs = as_contacts(contacts)
    _, f, t, _ = _max_margin(grasp_map(cs, check=False), _structure_of(cs))
    if f is None or t <= MARGIN_TOL:
        detail = "no internal force has a positive total normal force" if f is None else f"best margin {t:.3g}"
        raise InfeasibleError(f"max_margin_internal_force: no strictly internal force exists ({detail})")
    return f, t


def controllable_internal_forces(G: ArrayLike, J_h: ArrayLike, *, rtol: float = RANK_RTOL) -> FloatArray:
    r"""An orthonormal basis of the internal forces the fingers can control, :math:`\mathcal N(G)\cap\mathcal R(J_h)`.

    Parameters
    ----------
    G : array-like, shape (p, m)
    J_h : array-like, shape (m, n)
        Hand Jacobian (:func:`handdyn.grasp.hand_jacobian_from_chains`).

    Returns
    -------
    ndarray, shape (m, d_c)
        Equal to :func:`internal_force_basis` (up to a rotation of the basis) when :math:`J_h` is surjective.
    """
    Gm = as_array(G, "G", (None, None), batch=False)
    J = as_array(J_h, "J_h", (None, None), batch=False)
    if J.shape[0] != Gm.shape[1]:
        raise ShapeError(f"G, J_h: J_h must have one row per contact force component of G (G is {Gm.shape}, "
                         f"so J_h is ({Gm.shape[1]}, n)), got J_h of shape {J.shape}")
    check_finite(Gm, "G")
    check_finite(J, "J_h")
    return _intersection(_svd_spaces(Gm, rtol)[4], _svd_spaces(J, rtol)[1])


# ============================================================================================ optimal forces
_OBJECTIVES = ("min_norm", "max_margin")


class _ForceStructure(NamedTuple):
    """The parts of a contact-force program that depend only on its structure (cached)."""

    P: sparse.csc_matrix
    q: FloatArray
    A_data: FloatArray
    indices: np.ndarray
    indptr: np.ndarray
    shape: tuple[int, int]
    g_pos: np.ndarray
    b: FloatArray
    cones: list[Any]


def _weight_matrix(weights: ArrayLike, m: int) -> FloatArray:
    w = np.asarray(weights, dtype=np.float64)
    if w.shape == (m,):
        if np.any(~np.isfinite(w)) or np.any(w <= 0):
            raise InputError("weights: expected positive weights")
        return np.diag(w * w)
    if w.shape == (m, m):
        check_finite(w, "weights")
        if np.linalg.matrix_rank(w) < m:
            raise InputError("weights: expected a nonsingular weight matrix")
        return w.T @ w
    raise ShapeError(f"weights: expected shape ({m},) or ({m}, {m}), got {w.shape}")


_FS_CACHE: dict[tuple[Any, ...], _ForceStructure] = {}


def _force_structure(
    st: Any, objective: str, key_w: bytes | None, P_dense: FloatArray, max_normal: FloatArray | None
) -> _ForceStructure:
    key = (id(st), objective, key_w, None if max_normal is None else max_normal.tobytes())
    fs = _FS_CACHE.get(key)
    if fs is not None:
        return fs
    layout = st.layout
    m, p = layout.m, layout.p
    n = m + (1 if objective == "max_margin" else 0)
    if objective == "min_norm":
        from scipy import sparse  # deferred: scipy.sparse costs a visible share of import handdyn

        P = sparse.triu(sparse.csc_matrix(P_dense)).tocsc()
    else:
        P = _clarabel.zero_csc(n)
    q = np.zeros(n)
    if objective == "max_margin":
        q[m] = -1.0
    # A = [G; cone rows; normal bounds], every entry of the G block structural so that G can be updated
    Phi = st.Phi  # (R, m), per-contact order
    R = Phi.shape[0]
    rows = [np.zeros((p, n)), np.zeros((R, n))]
    rows[1][:, :m] = -Phi
    if objective == "max_margin":
        rows[1][:, m] = st.Phi_e
    bounded = np.flatnonzero(~st.rigid)  # a rigid contact's normal force is not bounded
    if max_normal is not None and bounded.size:
        Bn = np.zeros((bounded.size, n))
        Bn[np.arange(bounded.size), st.normal[bounded]] = 1.0
        rows.append(Bn)
    A = np.vstack(rows)
    mask = A != 0
    mask[:p, :m] = True
    cols, rws = np.nonzero(mask.T)  # column by column: CSC order
    indptr = np.concatenate([[0], np.cumsum(mask.sum(axis=0))]).astype(np.int32)
    pos = -np.ones(mask.shape, dtype=np.int64)
    pos[rws, cols] = np.arange(rws.size)
    b = np.zeros(A.shape[0])
    if max_normal is not None and bounded.size:
        b[p + R :] = max_normal[bounded]
    cone_rows = layout.clarabel_order()[1]
    if max_normal is not None and bounded.size:
        cone_rows = cone_rows + [("lin", int(bounded.size))]
    cones = _clarabel.cone_list(cone_rows, n_eq=p)
    fs = _ForceStructure(
        P, q, A[rws, cols].copy(), rws.astype(np.int32), indptr, A.shape, pos[:p, :m].ravel(order="F"), b, cones
    )
    if len(_FS_CACHE) < 1024:
        _FS_CACHE[key] = fs
    return fs


class ContactForceSolver:
    r"""A reusable second-order cone program for the contact forces of one grasp structure (see module docstring).

    Parameters
    ----------
    contacts : sequence of Contact
        Fix the structure: number, order and models of the contacts and their friction coefficients. Their
        frames give the default grasp map.
    objective : {"min_norm", "max_margin"}
        Minimise :math:`\tfrac12\|Wf\|^2`, or maximise the smallest cone margin *t* (needs ``max_normal``).
    weights : array-like, shape (Σm,) or (Σm, Σm), optional
        *W* of the norm objective: positive diagonal weights or a nonsingular matrix; default the identity.
    max_normal : float or array-like (k,), optional
        Upper bounds on the normal forces (actuator limits), N; not applied to rigid contacts (a weld's force
        along its z axis is not a unilateral normal force).
    polish : bool
        ``min_norm`` only. The compiled path always refines its interior-point answer to the exact optimum of its
        active set when the compiled Newton method proves it (``info["polished"]``); ``polish`` adds the Python
        polishing of the answers it does not prove (contacts at the apex of their cone) and of Clarabel's, used
        only when it passes every optimality check. Without it such an answer is accurate only to about the
        square root of ``tol`` (a few 1e-6 relative here), far below any physical precision; it costs a few
        hundred µs, so it is off by default in this reusable (control-loop) solver and on in
        :func:`optimal_contact_forces`.
    tol : float
        The interior-point methods' (compiled and Clarabel's) feasibility and gap tolerances.

    Examples
    --------
    >>> import handdyn as hd
    >>> grasp = hd.systems.three_soft_finger_grasp()
    >>> solver = hd.grasp.ContactForceSolver(grasp.contacts)
    >>> F_o = np.array([0.0, 0.0, 2.0, 0.0, 0.0, 0.0])
    >>> f = solver.solve(F_o)
    >>> bool(np.allclose(hd.grasp_map(grasp.contacts) @ f, F_o, atol=1e-8))
    True
    """

    def __init__(
        self,
        contacts: Sequence[Contact],
        *,
        objective: str = "min_norm",
        weights: ArrayLike | None = None,
        max_normal: ArrayLike | None = None,
        polish: bool = False,
        tol: float = 1e-9,
    ) -> None:
        cs = as_contacts(contacts)
        if objective not in _OBJECTIVES:
            raise InputError(f"objective: expected 'min_norm' or 'max_margin', got {objective!r}")
        self.contacts = cs
        self.objective = objective
        st = _structure_of(cs)
        self._st = st
        if objective == "max_margin" and st.layout.n_rigid == st.layout.k:
            raise InputError(
                "objective: 'max_margin' needs at least one contact with a friction cone (rigid contacts have "
                "an infinite margin)"
            )
        layout = st.layout
        self.p, self.m, self.k = layout.p, layout.m, layout.k
        m, k = self.m, self.k
        if max_normal is None:
            if objective == "max_margin":
                raise InputError(
                    "max_normal: the 'max_margin' objective needs bounds on the normal forces (else the margin "
                    "grows without bound along an internal force)"
                )
            self.max_normal: FloatArray | None = None
        else:
            fmax = np.broadcast_to(np.asarray(max_normal, dtype=np.float64), (k,)).copy()
            if not np.all(np.isfinite(fmax)) or np.any(fmax <= 0):
                raise InputError(f"max_normal: expected positive bounds on the normal forces, got {fmax}")
            self.max_normal = fmax
        if objective == "min_norm":
            P_dense = np.eye(m) if weights is None else _weight_matrix(weights, m)
            key_w = None if weights is None else P_dense.tobytes()
        else:
            if weights is not None:
                raise InputError("weights: only used by the 'min_norm' objective")
            P_dense, key_w = np.zeros((m, m)), None
        self._key_w = key_w
        self._P_dense = P_dense
        self.polish = bool(polish) and objective == "min_norm"
        self._f_ref = np.zeros(m)
        self._q = np.zeros(m)  # −P f_ref
        self._Fo = np.zeros(self.p)
        self._prog: Any = None  # the Clarabel program, built when first needed
        self._q_changed = False
        self.tol = float(tol)
        self._qp: _CompiledQP | None = None
        if objective == "min_norm":
            offsets = list(layout.offsets) + [m]
            self._qp = _compiled_qp(cs, offsets, self.max_normal, P_dense, st)
        self.G0 = grasp_map(cs, check=False)
        self.info: dict[str, Any] = {}
        self._set_G(self.G0)

    # -------------------------------------------------------------------------------------------- internals
    def _set_G(self, G: FloatArray) -> None:
        self._Gd = np.array(G, dtype=np.float64)  # C order, for the compiled path
        self._g_dirty = True  # Clarabel's copy is written when Clarabel is needed

    def _G(self) -> FloatArray:
        return self._Gd

    def _clarabel(self) -> Any:
        """The Clarabel program (built on first use) with the current G, F_o and f_ref written into its data."""
        if self._prog is None:
            fs = _force_structure(self._st, self.objective, self._key_w, self._P_dense, self.max_normal)
            self._g_pos = fs.g_pos
            self._prog = _clarabel.UpdatableProgram(fs.P, fs.q.copy(), fs.A_data.copy(), fs.indices, fs.indptr,
                                                    fs.shape, fs.b.copy(), fs.cones,
                                                    _clarabel.updatable_settings(self.tol))
        prog = self._prog
        prog.A_data[self._g_pos] = self._Gd.ravel(order="F")
        prog.b[: self.p] = self._Fo
        if self.objective == "min_norm":
            prog.q[: self.m] = self._q
        return prog

    def _set_data(self, F_o: ArrayLike, G: ArrayLike | None, f_ref: ArrayLike | None, check: bool) -> FloatArray:
        """Write F_o, G and f_ref into the program's data (validated if ``check``; sets ``_q_changed``); returns
        F_o as an array."""
        p, m = self.p, self.m
        if check:
            Fo = as_array(F_o, "F_o", (p,), batch=False)
            check_finite(Fo, "F_o")
            if G is not None:
                Gm = as_array(G, "G", (p, m), batch=False)
                check_finite(Gm, "G")
                self._set_G(Gm)
        else:
            Fo = np.asarray(F_o, dtype=np.float64)
            if G is not None:
                self._set_G(np.asarray(G, dtype=np.float64))
        self._Fo = Fo
        if f_ref is not None:
            if self.objective != "min_norm":
                raise InputError("f_ref: only used by the 'min_norm' objective")
            fr = as_array(f_ref, "f_ref", (m,), batch=False) if check else np.asarray(f_ref, dtype=np.float64)
            self._f_ref = fr.copy()
            self._q = -(self._P_dense @ fr)
        return Fo

    def _verify(self, f: FloatArray, Fo: FloatArray) -> None:
        """The checks of ``solve(check=True)``: G f = F_o and every force in its cone."""
        r = self._G() @ f - Fo
        res = math.sqrt(float(r @ r))  # = np.linalg.norm, without its dispatch
        if not res <= 1e-6 * (1.0 + math.sqrt(float(Fo @ Fo))):
            raise SolverError(f"contact forces: G f = F_o holds only to {res:.3g}")
        worst = self._st.min_margin(f)
        if not worst >= -1e-7 * (1.0 + float(np.abs(f).max())):
            raise FrictionConeViolation(f"contact forces: a force leaves its friction cone by {-worst:.3g} N")

    # -------------------------------------------------------------------------------------------- public
    def solve(
        self, F_o: ArrayLike, G: ArrayLike | None = None, *, f_ref: ArrayLike | None = None, check: bool = True
    ) -> FloatArray:
        r"""Contact forces with :math:`Gf = F_o` inside the cones, optimal for the objective.

        Parameters
        ----------
        F_o : array-like, shape (p,)
            Wanted object wrench (object body coordinates, force first; to hold the object against an external
            wrench :math:`F_e`, pass :math:`-F_e`).
        G : array-like, shape (p, Σm), optional
            The current grasp map (same contact structure); default: the one of the contacts given at
            construction. Consecutive calls keep the last one given.
        f_ref : array-like, shape (Σm,), optional
            For ``min_norm``: minimise :math:`\tfrac12\|W(f - f_{\mathrm{ref}})\|^2` instead, e.g. to track a
            desired internal (squeezing) force; kept for the next calls; default zero.
        check : bool
            Validate the inputs and verify the answer (:math:`\|Gf - F_o\| \le 10^{-6}(1 + \|F_o\|)` and every cone
            margin ≥ −1e-7 (1 + ``max |f|``)); pass False in a control loop once the setup is tested.

        Returns
        -------
        ndarray, shape (Σm,)

        Raises
        ------
        InfeasibleError
            No contact forces in the cones (within the normal-force bounds) produce :math:`F_o`, or, for
            ``max_margin``, only forces outside the cones do. ``err.direction`` is a unit wrench *d* (p,) with
            :math:`d^T G f \le \beta` for every admissible *f* and :math:`d^T F_o > \beta` (β = 0 without
            normal-force bounds; the message gives β and :math:`d^T F_o`), when available (module docstring).
        """
        m = self.m
        Fo = self._set_data(F_o, G, f_ref, check)
        if self._qp is not None:
            fc = self._qp.solve(self._Gd, Fo, self._f_ref, self._q, self.tol, self.polish, self.info)
            if fc is not None:
                if check:
                    self._verify(fc, Fo)
                return fc
        sol = self._clarabel().solve(q_changed=True)
        self.info = {"status": sol.status, "iterations": sol.iterations, "solver": "clarabel"}
        bounds = " and normal-force bounds" if self.max_normal is not None else ""
        what = f"contact forces: no forces inside the friction cones{bounds} produce the wanted wrench F_o"
        if sol.infeasible:
            raise _infeasible_error(sol.z[: self.p], self._Gd, Fo, self._st, self.max_normal,
                                    f"{what} (Clarabel status {sol.status})")
        sol.raise_for_status("contact forces")
        x = sol.x
        f = x[:m].copy()
        self.info["polished"] = False
        if self.polish:
            fp = _polish(f, self._G(), Fo, self._P_dense, self._f_ref, self._st)
            if fp is not None and (self.max_normal is None or np.all(fp[self._st.normal] <= self.max_normal)):
                f = fp
                self.info["polished"] = True
        if self.objective == "max_margin":
            t = float(x[m])
            if t < -1e-7 * (1.0 + float(np.abs(f).max())):
                raise InfeasibleError(
                    f"contact forces: the wanted wrench needs forces outside the friction cones (best cone margin "
                    f"{t:.3g} N < 0)"
                )
        if check:
            self._verify(f, Fo)
        return f

    def margins(self, f: ArrayLike) -> FloatArray:
        """Cone margins (k,) of a solution (see :func:`handdyn.cone_margins`)."""
        return self._st.margins(as_array(f, "f", (self.m,), batch=False, finite=True))

    def __repr__(self) -> str:
        models = [c.model for c in self.contacts]
        return f"<ContactForceSolver {self.objective}: {self.k} contacts {models}, m={self.m}>"


def optimal_contact_forces(
    contacts: Sequence[Contact],
    F_o: ArrayLike,
    *,
    objective: str = "min_norm",
    weights: ArrayLike | None = None,
    max_normal: ArrayLike | None = None,
    f_ref: ArrayLike | None = None,
    polish: bool = True,
) -> FloatArray:
    r"""Contact forces with :math:`G f = F_o` inside the friction cones, optimal for ``objective`` (one-shot).

    Builds a :class:`ContactForceSolver` and solves once; in a loop, build the solver once and call
    :meth:`ContactForceSolver.solve`.

    Parameters
    ----------
    contacts : sequence of Contact
    F_o : array-like, shape (6,) (planar (3,))
        Wanted object wrench, object body coordinates, force first.
    objective : {"min_norm", "max_margin"}
    weights : array-like, optional
        Weights of the norm objective.
    max_normal : float or array-like (k,), optional
        Upper bounds on the normal forces (required for "max_margin").
    f_ref : array-like (Σm,), optional
        Reference forces of the norm objective, :math:`\tfrac12\|W(f - f_{\mathrm{ref}})\|^2`.
    polish : bool
        Refine the ``min_norm`` answer to the exact optimum (see :class:`ContactForceSolver`).

    Returns
    -------
    ndarray, shape (Σm,)

    Raises
    ------
    InfeasibleError
        When no admissible contact forces produce :math:`F_o`.

    Examples
    --------
    >>> import handdyn as hd
    >>> R = np.array([[0.0, 0, 1], [0, 1, 0], [-1, 0, 0]])
    >>> pair = [hd.Contact(hd.make_se3(R, [-0.05, 0, 0]), "soft", mu=0.5, gamma=0.01),
    ...         hd.Contact(hd.make_se3(R.T, [0.05, 0, 0]), "soft", mu=0.5, gamma=0.01)]
    >>> f = hd.optimal_contact_forces(pair, [0.0, 0.0, 1.0, 0.0, 0.0, 0.0])   # lift 1 N along z
    >>> np.round(f, 6)
    array([-0.5, 0. , 1. , 0. ,  0.5, 0. , 1. , 0. ])
    """
    solver = ContactForceSolver(contacts, objective=objective, weights=weights, max_normal=max_normal, polish=polish)
    return solver.solve(F_o, f_ref=f_ref)

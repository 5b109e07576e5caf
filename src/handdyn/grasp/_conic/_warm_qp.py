r"""A warm-started cone QP for the contact forces of a control loop (private; public as
:class:`handdyn.grasp.WarmConeQP`).

.. math:: \min_f\ \tfrac12\|f - f_{\mathrm{ref}}\|^2 \quad\text{s.t.}\quad G f = W,\quad f \in FC
   \ (\text{the friction cones}),\quad f_{i,\mathrm{normal}} \le f_{\max}

is the program of the grasp controller's method 1 (MLS §6.5: the contact forces that produce the wanted object
wrench *W* closest to a reference internal force), re-solved every tick with a new *G* and *W*. From one tick to
the next its active set (which friction, torsion and normal-force constraints hold with equality) rarely changes,
so Newton's method on the KKT equations of the previous active set converges in one or two iterations; the compiled
kernel (``cone_qp_active_set`` in :mod:`handdyn._compiled`) corrects a changed set by adding the most violated or
dropping the most negative multiplier, a few times, and proves the KKT conditions of its answer.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ... import _compiled as _k
from ..._validation import FloatArray, as_array, check_count
from ...errors import InputError
from .._contacts import Contact, as_contacts


class ActiveSetQP:
    r"""Newton's method on the KKT equations of an active set of
    :math:`\min \tfrac12 (f - r)^T P (f - r)` s.t. :math:`Gf = W`, *f* in the cones, normal forces below their
    bounds (the compiled kernel ``cone_qp_active_set``), with the last solution kept to warm-start the next.

    ``bounded`` (k,) bool: the contacts whose normal force is bounded by ``max_normal`` (default all)."""

    def __init__(self, contacts: Sequence[Contact], row_offsets: Sequence[int], max_normal: Any,
                 P: FloatArray | None = None, bounded: Sequence[bool] | None = None) -> None:
        nidx, nlen, ncoef, nnorm, ln, lsign, lb, ncon, lcon = [], [], [], [], [], [], [], [], []
        k = len(contacts)
        fmax = None if max_normal is None else np.broadcast_to(np.asarray(max_normal, dtype=float), (k,))
        kinds = {"point": 0, "soft": 1, "frictionless": 2, "rigid": 4}
        self.cinfo = np.array([[row_offsets[i], c.m, 3 if (c.planar and c.model == "point") else kinds[c.model]]
                               for i, c in enumerate(contacts)], dtype=np.int64).reshape(-1, 3)
        self.ccoef = np.array([[c.mu, c.gamma] for c in contacts], dtype=float).reshape(-1, 2)
        for i, c in enumerate(contacts):
            o = row_offsets[i]
            ni = o + c.cone.normal_index
            if c.model in ("point", "soft"):
                tang = [o] if c.planar else [o, o + 1]
                nidx.append(tang + [-1] * (2 - len(tang)))
                nlen.append(len(tang))
                ncoef.append(c.mu)
                nnorm.append(ni)
                ncon.append(i)
            if c.model == "soft":
                nidx.append([o + 3, -1])
                nlen.append(1)
                ncoef.append(c.gamma)
                nnorm.append(ni)
                ncon.append(i)
            if c.model == "frictionless":
                ln.append(ni)
                lsign.append(-1.0)
                lb.append(0.0)
                lcon.append(-1)  # never at an apex
            if fmax is not None and (bounded is None or bounded[i]):
                ln.append(ni)
                lsign.append(1.0)
                lb.append(float(fmax[i]))
                lcon.append(i)
        self.ncon = np.array(ncon, dtype=np.int64)
        self.lcon = np.array(lcon, dtype=np.int64)
        self.nidx = np.array(nidx, dtype=np.int64).reshape(-1, 2)
        self.nlen = np.array(nlen, dtype=np.int64)
        self.ncoef = np.array(ncoef, dtype=float)
        self.nnorm = np.array(nnorm, dtype=np.int64)
        self.ln = np.array(ln, dtype=np.int64)
        self.lsign = np.array(lsign, dtype=float)
        self.lb = np.array(lb, dtype=float)
        self.m = row_offsets[-1]
        self.P = np.eye(self.m) if P is None else np.ascontiguousarray(P, dtype=float)
        self.f: FloatArray = np.zeros(self.m)
        self.lam: FloatArray = np.zeros(0)
        self.nu_n: FloatArray = np.zeros(len(self.nlen))
        self.nu_l: FloatArray = np.zeros(len(self.ln))
        self.act_n: np.ndarray = np.zeros(len(self.nlen), dtype=bool)
        self.act_l: np.ndarray = np.zeros(len(self.ln), dtype=bool)
        self.act_a: np.ndarray = np.zeros(k, dtype=bool)
        self.nu_a: FloatArray = np.zeros((k, 4))
        self.warm = False
        self._spare: tuple[Any, ...] | None = None  # solve_warm's second set of the state arrays

    def constraints(self, f: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The constraint values (≤ 0 when satisfied): norm constraints ‖f_t‖ − μ f_n, then the linear ones."""
        fe = np.append(f, 0.0)  # the padding index −1 of nidx reads the appended zero
        cn = np.sqrt(np.sum(fe[self.nidx] ** 2, axis=1)) - self.ncoef * f[self.nnorm]
        cl = self.lsign * f[self.ln] - self.lb
        return cn, cl

    def _newton(self, G: FloatArray, W: FloatArray, r: FloatArray, f: FloatArray, lam: FloatArray,
                nu_n: FloatArray, nu_l: FloatArray, act_n: np.ndarray, act_l: np.ndarray, act_a: np.ndarray,
                nu_a: FloatArray) -> bool:
        scale = 1.0 + float(np.abs(W).max()) + float(np.abs(r).max())
        ok = _k.cone_qp_active_set(self.P, G, W, r, self.nidx, self.nlen, self.ncoef, self.nnorm, self.ln,
                                   self.lsign, self.lb, self.cinfo, self.ccoef, self.ncon, self.lcon, act_n, act_l,
                                   act_a, f, lam, nu_n, nu_l, nu_a, 1e-11 * scale, 8, 4) == 0
        if ok:
            self.f, self.lam, self.nu_n, self.nu_l, self.act_n, self.act_l = f, lam, nu_n, nu_l, act_n, act_l
            self.act_a, self.nu_a = act_a, nu_a
            self.warm = True
        return ok

    def solve_warm(self, G: FloatArray, W: FloatArray, r: FloatArray) -> FloatArray | None:
        """The exact optimum from the last active set and solution, or None (no warm state, or Newton failed)."""
        if not self.warm:
            return None
        # one compiled call: the last state copied into the spare arrays, the tolerance, the Newton steps
        state = (self.f, self.lam, self.nu_n, self.nu_l, self.nu_a, self.act_n, self.act_l, self.act_a)
        spare = self._spare
        if spare is None or spare[1].shape != self.lam.shape or spare[0].shape != self.f.shape:
            spare = tuple(a.copy() for a in state)
        if _k.cone_qp_warm_step(self.P, G, W, r, self.nidx, self.nlen, self.ncoef, self.nnorm, self.ln, self.lsign,
                                self.lb, self.cinfo, self.ccoef, self.ncon, self.lcon, state, spare, 8, 4):
            self._spare = spare
            return None
        self.f, self.lam, self.nu_n, self.nu_l, self.nu_a, self.act_n, self.act_l, self.act_a = spare
        self._spare = state
        return self.f.copy()

    def solve_from(self, f0: FloatArray, G: FloatArray, W: FloatArray, r: FloatArray) -> FloatArray | None:
        """The exact optimum from an approximate solution ``f0`` (its active set: the constraints within 1e-6
        relative of equality), or None; on failure the warm state is dropped."""
        tol = 1e-6 * (1.0 + float(np.abs(f0).max()))
        act_n, act_l = np.empty(len(self.nlen), dtype=bool), np.empty(len(self.ln), dtype=bool)
        act_a = np.empty(len(self.cinfo), dtype=bool)
        _k.cone_active_set_of(f0, self.nidx, self.nlen, self.ncoef, self.nnorm, self.ln, self.lsign, self.lb,
                              self.cinfo, tol, act_n, act_l, act_a)
        if self._newton(G, W, r, f0.copy(), np.zeros(W.shape[0]), np.zeros(len(act_n)), np.zeros(len(act_l)),
                        act_n, act_l, act_a, np.zeros((len(act_a), 4))):
            return self.f.copy()
        self.warm = False
        return None


class WarmConeQP:
    r"""The contact-force program :math:`\min \tfrac12\|f - f_{\mathrm{ref}}\|^2` s.t. :math:`Gf = W`, *f* in the
    cones (and normal forces below their bounds), re-solved every tick from the last solution.

    Newton's method on the KKT equations of the previous tick's active set (which friction, torsion and
    normal-force constraints hold with equality) converges in one or two iterations when the set is unchanged; a
    changed set is corrected by adding the most violated or dropping the most negative multiplier (a few times),
    and if that fails Clarabel solves the program cold (``fallback``, a :class:`handdyn.grasp.ContactForceSolver`) and
    its answer, polished the same way, seeds the next tick. The result is the exact optimum (KKT residual below
    1e-11 relative), not an interior-point approximation.

    Parameters
    ----------
    contacts : sequence of Contact
        The contacts (their models and friction coefficients; the frames are not used: *G* is given to
        :meth:`solve`).
    row_offsets : sequence of int, length k + 1
        Where every contact's force block starts in *f* (0 first, Σm last).
    max_normal : float or array-like (k,), optional
        Upper bounds on the normal forces (applied to every contact, as given).
    fallback : ContactForceSolver
        The cold solver for the same contacts and bounds (``min_norm`` objective); called as
        ``fallback.solve(W, G, f_ref=f_ref, check=False)``.

    Attributes
    ----------
    last_exact : bool
        The last answer came from the Newton path (its KKT conditions are proven); False when it is the
        fallback's (interior-point) answer, which the caller may want to check.
    solves, cold_solves : int
        Calls of :meth:`solve`, and those that needed the fallback.

    Examples
    --------
    >>> import handdyn as hd
    >>> cs = hd.systems.three_soft_finger_grasp().contacts
    >>> offsets = [0]
    >>> for c in cs:
    ...     offsets.append(offsets[-1] + c.m)
    >>> qp = hd.grasp.WarmConeQP(cs, offsets, None, hd.grasp.ContactForceSolver(cs))
    >>> G = hd.grasp_map(cs)
    >>> f_ref = 5.0 * hd.grasp.max_margin_internal_force(cs)[0]      # a squeeze
    >>> for lift in (2.0, 2.1):                                  # two ticks: a cold solve, then a warm one
    ...     W = np.array([0.0, 0.0, lift, 0.0, 0.0, 0.0])
    ...     f = qp.solve(W, G, f_ref)
    >>> bool(np.allclose(G @ f, W, atol=1e-9)), qp.last_exact, qp.solves, qp.cold_solves
    (True, True, 2, 1)
    """

    def __init__(self, contacts: Sequence[Contact], row_offsets: Sequence[int], max_normal: Any, fallback: Any
                 ) -> None:
        contacts = as_contacts(contacts)
        off = as_array(row_offsets, "row_offsets", (None,), batch=False, finite=True)
        check_count("row_offsets", off.size, len(contacts) + 1, "offsets (one per contact, and the total)")
        want = np.concatenate([[0], np.cumsum([c.m for c in contacts])])
        if not np.array_equal(off, want):
            raise InputError(f"row_offsets: expected the force blocks' starts {want.tolist()} of these contacts, "
                             f"got {off.tolist()}")
        row_offsets = [int(v) for v in want]
        self._qp = ActiveSetQP(contacts, row_offsets, max_normal)
        self.fallback = fallback
        self.m = row_offsets[-1]
        self.last_exact = False
        self.cold_solves = 0
        self.solves = 0

    def solve(self, W: FloatArray, G: FloatArray, r: FloatArray) -> FloatArray:
        r"""The optimal contact forces (Σm,) for the object wrench ``W`` (p,), grasp map ``G`` (p, Σm) and
        reference ``r`` (Σm,); no input checks (a control loop's inner call).

        Raises
        ------
        InfeasibleError
            From the fallback, when no admissible forces produce ``W``: its ``direction`` *d* (p,) is a unit
            wrench with :math:`d^T G f \le \beta` for every admissible *f* and :math:`d^T W > \beta`
            (:math:`\beta = 0` without normal-force bounds), the message says both numbers.
        """
        self.solves += 1
        W = np.ascontiguousarray(W, dtype=float)
        G = np.ascontiguousarray(G, dtype=float)
        r = np.ascontiguousarray(r, dtype=float)
        f = self._qp.solve_warm(G, W, r)
        if f is not None:
            self.last_exact = True
            return f
        self.cold_solves += 1
        self.last_exact = False
        f0 = np.asarray(self.fallback.solve(W, G, f_ref=r, check=False), dtype=float)
        f = self._qp.solve_from(f0, G, W, r)
        if f is not None:
            self.last_exact = True
            return f
        return f0

r"""The compiled path of :class:`handdyn.grasp.ContactForceSolver` (private): the contact-force program

.. math:: \min_f\ \tfrac12 (f - f_r)^T P (f - f_r) \quad\text{s.t.}\quad Gf = F_o,\quad \Phi f \in K,
   \quad f_{i,n} \le f_{\max,i}

solved warm by Newton's method on the last active set (:class:`ActiveSetQP`, one or two steps when the set is
unchanged), else cold by the compiled interior-point method ``_compiled.coneqp`` (the reduction of Boyd and
Wegbreit: *H* = P + MᵀM per cone block, then the 6×6 Schur complement of *G*), whose answer is then refined to
the exact KKT point of its active set by the same Newton method. The result is exact when that Newton method
converges (KKT residual ≤ 1e-11 relative, multipliers of the right sign, every inactive constraint satisfied);
otherwise the interior-point answer (accurate to about the square root of ``tol`` where friction constraints are
active) is returned, polished in Python when asked. None when the interior-point method does not converge (an
infeasible program, a rank-deficient *G*): the caller then asks Clarabel, which certifies infeasibility.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from typing import Any

import numpy as np

from ... import _compiled as _k
from ..._validation import FloatArray
from .._contacts import Contact
from ._polish import polish as _polish
from ._structure import ConeStructure
from ._warm_qp import ActiveSetQP

_CACHE: dict[tuple[Any, ...], CompiledQP] = {}


def compiled_qp(contacts: Sequence[Contact], row_offsets: Sequence[int], max_normal: FloatArray | None,
                P: FloatArray, st: ConeStructure) -> CompiledQP:
    """A fresh :class:`CompiledQP` (no warm state), its fixed data shared through a cache per structure."""
    key = (id(st), None if max_normal is None else max_normal.tobytes(), P.tobytes())
    tpl = _CACHE.get(key)
    if tpl is None or tpl.st is not st:
        tpl = CompiledQP(contacts, row_offsets, max_normal, P, st)
        if len(_CACHE) < 256:
            _CACHE[key] = tpl
    return tpl.fresh()


class CompiledQP:
    """The program's fixed data (P, the cone rows Φ and the normal-force bound rows) and its warm state."""

    def __init__(self, contacts: Sequence[Contact], row_offsets: Sequence[int], max_normal: FloatArray | None,
                 P: FloatArray, st: ConeStructure) -> None:
        self.st = st
        self.P = np.ascontiguousarray(P, dtype=np.float64)
        bounded = ~st.rigid
        self.max_normal = max_normal
        self.bounded, self.bounded_normal = bounded, st.normal[bounded]
        rows = [-st.Phi_b]
        h = [np.zeros(st.Phi_b.shape[0])]
        if max_normal is not None and bounded.any():
            B = np.zeros((int(bounded.sum()), st.layout.m))
            B[np.arange(B.shape[0]), st.normal[bounded]] = 1.0
            rows.append(B)
            h.append(np.asarray(max_normal, dtype=np.float64)[bounded])
        self.Gc = np.ascontiguousarray(np.vstack(rows))
        self.h = np.concatenate(h)
        self.nq = st.n_soc
        self.aset = ActiveSetQP(contacts, row_offsets, max_normal, P=self.P, bounded=list(bounded))

    def fresh(self) -> CompiledQP:
        """A copy sharing the fixed data, with its own iterates and no warm state."""
        out = copy.copy(self)
        out.aset = copy.copy(self.aset)
        out.aset.warm = False
        return out

    def solve(self, G: FloatArray, F_o: FloatArray, f_ref: FloatArray, q: FloatArray, tol: float, polish: bool,
              info: dict[str, Any]) -> FloatArray | None:
        """The optimal forces, or None (module docstring); ``q`` = −P f_ref; ``info`` is filled in place."""
        info.clear()
        f = self.aset.solve_warm(G, F_o, f_ref)
        if f is not None:
            info.update(status="Solved", iterations=0, solver="active set (warm)", polished=True)
            return f
        R = self.Gc.shape[0]
        x, y, z, s = np.zeros(self.P.shape[0]), np.zeros(G.shape[0]), np.zeros(R), np.zeros(R)
        qc = np.ascontiguousarray(q)
        # to 1e-7 first: enough to read the active set, which Newton's method then solves exactly
        status, its = _k.coneqp(self.P, qc, G, F_o, self.Gc, self.h, self.nq, max(tol, 1e-7), max(tol, 1e-7), 50,
                                x, y, z, s)
        if status == 0:
            f = self.aset.solve_from(x, G, F_o, f_ref)
            if f is not None:
                info.update(status="Solved", iterations=int(its), solver="interior point (compiled)", polished=True)
                return f
        if tol < 1e-7 or status != 0:
            status, its = _k.coneqp(self.P, qc, G, F_o, self.Gc, self.h, self.nq, tol, tol, 50, x, y, z, s)
        if status != 0:
            return None
        info.update(status="Solved", iterations=int(its), solver="interior point (compiled)")
        f = self.aset.solve_from(x, G, F_o, f_ref)
        if f is not None:
            info["polished"] = True
            return f
        info["polished"] = False
        if polish:
            fp = _polish(x.copy(), G, F_o, self.P, f_ref, self.st)
            if fp is not None and (self.max_normal is None or np.all(fp[self.bounded_normal] <= self.max_normal[
                    self.bounded])):
                info["polished"] = True
                return fp
        return x.copy()

r"""Certificates of infeasible contact-force programs (private): a wrench direction that no admissible contact
forces produce, from the Farkas alternative of the program's dual.

For :math:`Gf = F_o`, :math:`f \in FC` (and :math:`f_{i,n} \le f_{\max,i}`), infeasibility is certified by a
wrench *d* with :math:`d^T G f \le \beta` for every admissible *f* and :math:`d^T F_o > \beta`. Per contact, with
:math:`y_i = G_i^T d`, the largest :math:`y_i^T f_i` over :math:`f_i \in FC_i`, :math:`f_{i,n} \le 1` is
:math:`\sigma_i = \max(0, y_n + \mu\|y_t\| + \gamma|y_4|)` (soft finger; drop γ for a point contact, planar
:math:`y_n + \mu|y_t|`, frictionless :math:`\max(0, y_n)`), so :math:`\beta = \sum_i f_{\max,i}\,\sigma_i` with
bounds and :math:`\beta = 0` without them, where every :math:`y_n + \mu\|y_t\| + \ldots \le 0` (``d`` has a
non-positive inner product with every generator of every cone's image :math:`G_i\,FC_i`). Clarabel's dual ray
gives *d*: for the rows :math:`F_o - Gf \in \{0\}` its part :math:`z_{eq}` has :math:`z_{eq}^T G f \ge \ldots`,
so :math:`d = -z_{eq}/\|z_{eq}\|`.
"""

from __future__ import annotations

import math

import numpy as np

from ..._validation import FloatArray
from ...errors import InfeasibleError
from ._structure import ConeStructure


def unit_supports(d: FloatArray, G: FloatArray, st: ConeStructure) -> FloatArray:
    r"""(k,) the support :math:`y_n + \mu\|y_t\| + \gamma|y_4|` of every contact's unit-normal-force cone section
    along :math:`y_i = G_i^T d` (not clipped at 0; +inf for a rigid contact with :math:`y_i \ne 0`)."""
    y = G.T @ d
    lay = st.layout
    out = np.empty(lay.k)
    for i, model in enumerate(lay.models):
        o, mi = lay.offsets[i], lay.sizes[i]
        yi = y[o : o + mi]
        if model == "rigid":
            out[i] = math.inf if np.any(np.abs(yi) > 1e-12 * max(1.0, float(np.abs(y).max()))) else 0.0
        elif model == "frictionless":
            out[i] = float(yi[0])
        elif lay.planar:
            out[i] = float(yi[1] + st.mu[i] * abs(yi[0]))
        else:
            out[i] = float(yi[2] + st.mu[i] * math.hypot(yi[0], yi[1]))
            if model == "soft":
                out[i] += float(st.gamma[i] * abs(yi[3]))
    return out


def infeasible_error(z_eq: FloatArray, G: FloatArray, F_o: FloatArray, st: ConeStructure,
                     max_normal: FloatArray | None, what: str) -> InfeasibleError:
    """The :class:`handdyn.InfeasibleError` of an infeasible contact-force program, from Clarabel's dual ray
    ``z_eq`` on the rows G f = F_o: ``direction`` the unit wrench d (None if z_eq = 0), the message the bound
    β of d·(G f) over the admissible forces and d·F_o (module docstring)."""
    nz = float(np.linalg.norm(z_eq))
    if not nz > 0:
        return InfeasibleError(f"{what} (no certificate)", direction=None)
    d = -z_eq / nz
    sup = unit_supports(d, G, st)
    if max_normal is None:
        beta = 0.0
        bound = f"d . (G f) <= 0 for every f in the cones (worst unit-normal-force support {float(sup.max()):.3g})"
    else:
        bounded = ~st.rigid
        beta = float(np.sum(np.where(bounded, np.maximum(sup, 0.0) * np.where(bounded, max_normal, 0.0), 0.0)))
        bound = f"d . (G f) <= {beta:.4g} for every admissible f"
    fmt = np.array2string(d, precision=4, suppress_small=True)
    return InfeasibleError(
        f"{what}: along the wrench direction d = {fmt}, {bound}, but the wanted wrench has d . F_o = "
        f"{float(d @ F_o):.4g}", direction=d)

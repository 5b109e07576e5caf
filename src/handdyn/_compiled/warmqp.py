r"""The warm re-solve of the contact-force cone QP in one compiled call (issue 15: the Python wrapper of
:class:`handdyn.grasp.WarmConeQP` cost as much as its Newton steps).

:func:`cone_qp_warm_step` copies the last solution and active set (``f, lam, nu_n, nu_l, nu_a, act_n, act_l,
act_a``) into a spare set of the same arrays, computes the tolerance 1e-11 (1 + max|W| + max|r|) and runs
:func:`.cone.cone_qp_active_set` on the spare set: the caller swaps the two sets when the status is 0 and keeps the
last one otherwise — the same arithmetic as the wrapper's copies, reductions and call.
"""

from __future__ import annotations

import numpy as np

from .cone import cone_qp_active_set
from .options import INLINE, OPTS, nb


@nb.njit(**INLINE)
def _abs_max(x):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """max |x_i| as NumPy's np.abs(x).max() gives it: NaN if any x_i is NaN."""
    out = 0.0 if x.shape[0] else np.nan
    for i in range(x.shape[0]):
        a = abs(x[i])
        if a != a:
            return np.nan
        out = max(out, a)
    return out


@nb.njit(**OPTS)
def cone_qp_warm_step(P, G, W, r, nidx, nlen, ncoef, nnorm, ln, lsign, lb, cinfo, ccoef, ncon, lcon, state, spare,
                      maxit, maxchanges):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """One warm re-solve (module docstring). ``state``, ``spare``: (f, lam, nu_n, nu_l, nu_a, act_n, act_l, act_a)
    of the same shapes. Returns the status of :func:`.cone.cone_qp_active_set`."""
    f0, lam0, nn0, nl0, na0, an0, al0, aa0 = state
    f, lam, nu_n, nu_l, nu_a, act_n, act_l, act_a = spare
    f[:] = f0
    lam[:] = lam0
    nu_n[:] = nn0
    nu_l[:] = nl0
    nu_a[:, :] = na0
    act_n[:] = an0
    act_l[:] = al0
    act_a[:] = aa0
    scale = 1.0 + _abs_max(W) + _abs_max(r)
    return cone_qp_active_set(P, G, W, r, nidx, nlen, ncoef, nnorm, ln, lsign, lb, cinfo, ccoef, ncon, lcon, act_n,
                              act_l, act_a, f, lam, nu_n, nu_l, nu_a, 1e-11 * scale, maxit, maxchanges)

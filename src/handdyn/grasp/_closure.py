r"""Force closure: the exact test with its certificate, an independent convex-hull test, the Ferrari–Canny ε
metric, and a batched quality for many grasps (MLS §5.3).

**Exact test** (MLS §5.3): a grasp is force-closure iff the grasp map is surjective and a *strictly internal*
force exists, :math:`f \in \mathcal N(G)` with every :math:`f_{c_i}` in the interior of its friction cone.
:func:`force_closure` decides both: the rank of *G* from its singular values (below ``RANK_RTOL`` · σ_max counts as
zero), and the second-order cone program

.. math:: t^* = \max_{f, t}\ t \quad\text{s.t.}\quad G f = 0,\quad \textstyle\sum_i f_{i,\mathrm{normal}} = 1,
   \quad f_{c_i} - t\,e_{c_i} \in FC_{c_i}\ (i = 1..k),

solved over a basis of :math:`\mathcal N(G)` (so that :math:`Gf = 0` holds to rounding) by a compiled
interior-point method (``handdyn._compiled.fc_margin``: a Householder QR of :math:`G^T` for the basis, then the
cone QP ``coneqp``), with Clarabel as the fallback (a G not certainly of full row rank, rigid contacts, no
convergence) and as the cross-check of the tests (equal margins to 1e-8). The optimal
*f* is the strictly internal force that maximises the smallest cone margin (the normal force each contact could
lose before slipping, as a fraction of the total normal force); a strictly internal force exists iff
:math:`t^* > 0`. The **quality** is :math:`t^*` if *G* is surjective and :math:`\min(t^*, 0)` otherwise, so that a
grasp is force-closure iff its quality exceeds ``MARGIN_TOL`` (1e-9); it is :math:`-\infty` when :math:`\mathcal N(G)`
has no force with positive total normal force. The certificate is checked, not trusted: :math:`\|Gf\|` and the cone
margins of *f* are recomputed from their definitions before the result is returned.

**Independent test** (:func:`force_closure_hull`): with the friction cones replaced by pyramids with *k* edges
(inscribed: a conservative test; circumscribed: an optimistic one), a grasp is force-closure iff the origin lies
strictly inside the convex hull of the primitive wrenches (the wrenches of the pyramid edges), computed with Qhull.
Since inscribed pyramid ⊂ cone ⊂ circumscribed pyramid, "inscribed closed ⇒ closed ⇒ circumscribed closed".

**Ferrari–Canny ε** (:func:`ferrari_canny`): the radius of the largest ball around the origin inside the grasp
wrench space built from the pyramids, L1 (convex hull of the union of the primitive wrenches: total normal force
≤ 1) or L∞ (Minkowski sum of the per-contact hulls with the origin: every normal force ≤ 1). Torques are divided
by a characteristic length ρ (default: the largest distance of a contact from the object origin) so that forces and
torques are commensurable; ε is in newtons per newton of normal force, 0 when the grasp is not force-closure.

**Rigid contacts** (model ``"rigid"``, a weld that transmits every wrench) have no cone: their force blocks are
free in the margin program, the normalisation and the margins count the friction contacts only, and a grasp with a
rigid contact is force-closure (G is surjective and the rigid contact balances any friction force). A grasp of
rigid contacts only has quality :math:`+\infty` and the zero force as certificate. The pyramid-based tests have no
finite set of primitive wrenches for them: :func:`force_closure_hull` and :func:`ferrari_canny` return a
force-closure verdict with depth / ε = +inf as soon as one contact is rigid (the grasp wrench space is unbounded
in every direction), and :func:`primitive_wrenches` raises.

**Batched** (:func:`force_closure_quality`): the same quality :math:`t^*` for many grasps at once, from arrays of
contact frames, computed through the dual program
:math:`t^* = \min_w\ \nu(w)` s.t. :math:`\nu(w)\,e - G^T w \in FC^*`, :math:`\nu(w) = (1 + e^T G^T w)/k`
(strong duality holds: the primal is strictly feasible and its optimal set bounded) by a compiled interior-point
method (Numba, many grasps side by side in vector lanes); items with a rank-deficient *G* or that do not converge
(among them those without an internal force, whose dual program is unbounded) are solved with :func:`force_closure`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .. import _compiled as _k
from .._compiled.threads import map_chunks
from .._validation import FloatArray, as_array, renamed
from ..errors import InputError, ShapeError, SolverError
from ._conic import _clarabel
from ._conic._layout import ConeLayout, layout_of
from ._conic._rank import full_row_rank
from ._conic._socp_batch import solve_batch
from ._conic._structure import ConeStructure, structure, structure_of
from ._contacts import Contact, as_contacts
from ._map import RANK_RTOL, _models, grasp_map

__all__ = [
    "MARGIN_TOL",
    "ForceClosureResult",
    "HullResult",
    "characteristic_length",
    "ferrari_canny",
    "force_closure",
    "force_closure_hull",
    "force_closure_quality",
    "primitive_wrenches",
]

#: A grasp is force-closure iff its quality exceeds this (margins are per unit total normal force).
MARGIN_TOL = 1e-9  # a grasp is force-closure iff its quality exceeds this (margins are per unit total normal force)


# ============================================================================================ exact test
@dataclass(frozen=True)
class ForceClosureResult:
    r"""Outcome of :func:`force_closure`.

    Attributes
    ----------
    is_force_closure : bool
    internal_force : ndarray (Σm,) or None
        The strictly internal force with the largest smallest cone margin (normal forces summing to 1), when one
        exists (also for a non-surjective G); else None.
    quality : float
        :math:`t^*` if G is surjective, else :math:`\min(t^*, 0)`; force-closure iff > ``MARGIN_TOL``.
    margin : float
        :math:`t^*`, the largest smallest cone margin of an internal force (−inf if none has positive normal sum).
    margins : ndarray (k,) or None
        The cone margin of every contact force of ``internal_force``.
    rank : int
        Rank of G.
    wrench_dim : int
        6 in space, 3 in the plane.
    reason : str
        The verdict in words.
    """

    is_force_closure: bool
    internal_force: FloatArray | None
    quality: float
    margin: float
    margins: FloatArray | None
    rank: int
    wrench_dim: int
    reason: str

    @property
    def surjective(self) -> bool:
        return self.rank == self.wrench_dim

    def __str__(self) -> str:
        return f"force closure: {'yes' if self.is_force_closure else 'no'} (quality {self.quality:.6g}); {self.reason}"


def _null_space(G: FloatArray, rtol: float = RANK_RTOL) -> tuple[int, FloatArray]:
    _, s, Vt = np.linalg.svd(G, full_matrices=True)
    r = int(np.sum(s > rtol * s[0])) if s.size and s[0] > 0 else 0
    return r, Vt[r:].T


def _complement(a: FloatArray) -> FloatArray:
    """Orthonormal basis (d, d-1) of the orthogonal complement of the unit vector ``a`` (a Householder reflection
    that maps ``a`` to ∓e₁)."""
    u = a.copy()
    u[0] += 1.0 if a[0] >= 0 else -1.0
    return (np.eye(a.shape[0]) - (2.0 / (u @ u)) * np.outer(u, u))[:, 1:]


def _max_margin(G: FloatArray, st: ConeStructure, solver: str = "compiled"
                ) -> tuple[int, FloatArray | None, float, FloatArray | None]:
    """rank, argmax f (or None), t*, per-contact margins of f: the primal margin program over an orthonormal basis
    N of N(G) (f = N z, so that G f = 0 to rounding), by the compiled cone QP (``_compiled.fc_margin``) when G
    certainly has full row rank and no contact is rigid, else (or when it does not converge) by Clarabel."""
    lay = st.layout
    if solver == "compiled" and not lay.n_rigid and lay.m > lay.p:
        f = np.empty(lay.m)
        r, status, _ = _k.fc_margin(np.ascontiguousarray(G), st.Phi_b, st.e, st.n_soc, lay.k, RANK_RTOL, f)
        if status == 0:
            margins = st.margins(f)
            return r, f, float(margins.min()), margins
        if status == 3:
            return r, None, -math.inf, None
    return _max_margin_clarabel(G, st)


def _max_margin_clarabel(G: FloatArray, st: ConeStructure) -> tuple[int, FloatArray | None, float, FloatArray | None]:
    """:func:`_max_margin` by Clarabel (the fallback and the cross-check of the compiled path)."""
    r, N = _null_space(G)
    lay = st.layout
    if lay.n_rigid == lay.k:  # only rigid contacts: every internal force is strictly admissible
        return r, np.zeros(lay.m), math.inf, np.full(lay.k, math.inf)
    if lay.n_rigid and N.shape[1]:
        # internal forces among the rigid contacts alone leave t unchanged: keep N(G) orthogonal to them, so that
        # the program is bounded and the rigid components of f are the smallest ones that balance the others
        friction = np.concatenate([np.arange(o, o + mi) for o, mi, mo in zip(lay.offsets, lay.sizes, lay.models)
                                   if mo != "rigid"])
        _, sv, Wt = np.linalg.svd(N[friction], full_matrices=True)
        keep = int(np.sum(sv > RANK_RTOL * max(1.0, float(sv[0]) if sv.size else 1.0)))
        N = N @ Wt[:keep].T
    d = N.shape[1]
    if d == 0:
        return r, None, -math.inf, None
    a = N.T @ st.e
    if float(np.linalg.norm(a)) <= 1e-12 * math.sqrt(st.layout.k):
        return r, None, -math.inf, None
    # f = f0 + NP y with f0 = N a / |a|^2 (normal forces summing to 1) and NP an orthonormal basis of the rest of
    # N(G);  x = (y, t):  s = Phi (f - t e) = b - A x  in K
    na = float(np.linalg.norm(a))
    f0 = N @ (a / na**2)
    NP = N @ _complement(a / na)
    A = np.empty((st.R, d))
    A[:, : d - 1] = -(st.Phi @ NP)
    A[:, d - 1] = st.Phi_e
    q = np.zeros(d)
    q[d - 1] = -1.0
    x = _clarabel.solve_once(_clarabel.zero_csc(d), q, _clarabel.dense_csc(A), st.Phi @ f0, st.cones,
                             "force_closure (margin program)")
    f = f0 + NP @ x[: d - 1]
    margins = st.margins(f)
    return r, f, float(margins.min()), margins


def _verdict(rank: int, p: int, t: float) -> tuple[float, bool, str]:
    quality = t if rank == p else min(t, 0.0)
    fc = rank == p and t > MARGIN_TOL
    if rank < p:
        reason = f"G has rank {rank} < {p}: the contacts cannot resist wrenches in {p - rank} direction(s)" + (
            " (though a strictly internal force exists)" if t > MARGIN_TOL else ""
        )
    elif t == -math.inf:
        reason = "no internal force has a positive total normal force, so none is strictly inside the cones"
    elif not fc:
        reason = (
            f"G is surjective but no strictly internal force exists: the best internal force has smallest cone "
            f"margin {t:.3g} (normal forces summing to 1)"
        )
    else:
        reason = f"G is surjective and a strictly internal force exists (smallest cone margin {t:.3g})"
    return quality, fc, reason


def force_closure(contacts: Sequence[Contact], *, check: bool = True) -> ForceClosureResult:
    r"""The exact force-closure test (MLS §5.3) with certificate and quality; see the module docstring.

    Parameters
    ----------
    contacts : sequence of Contact
    check : bool
        Validate the contacts and re-check the certificate (``‖G f‖ ≤ 1e-12 ‖G‖_F ‖f‖``, margins > 0); the
        certificate of a returned force-closure result always satisfies both.

    Returns
    -------
    ForceClosureResult

    Examples
    --------
    Two antipodal soft fingers on a box of width 0.1 m are force-closure:

    >>> import handdyn as hd
    >>> R = np.array([[0.0, 0, 1], [0, 1, 0], [-1, 0, 0]])   # contact z axis along +x
    >>> fingers = [hd.Contact(hd.make_se3(R, [-0.05, 0, 0]), "soft", mu=0.5, gamma=0.01),
    ...            hd.Contact(hd.make_se3(R.T, [0.05, 0, 0]), "soft", mu=0.5, gamma=0.01)]
    >>> r = hd.force_closure(fingers)
    >>> r.is_force_closure, round(r.quality, 6)
    (True, 0.5)
    """
    cs = as_contacts(contacts) if check else tuple(contacts)
    G = grasp_map(cs, check=False)
    st = structure_of(cs)
    rank, f, t, margins = _max_margin(G, st)
    quality, fc, reason = _verdict(rank, st.layout.p, t)
    internal = f if (f is not None and t > MARGIN_TOL) else None
    if internal is not None:
        res = float(np.linalg.norm(G @ internal))
        if res > 1e-12 * max(1.0, float(np.linalg.norm(G))) * float(np.linalg.norm(internal)):  # Frobenius norm
            raise SolverError(f"force_closure: the internal force violates G f = 0 (|G f| = {res:.3g})")
        if margins is None or float(margins.min()) <= 0:  # pragma: no cover - t > 0 implies this
            raise SolverError("force_closure: the internal force is not strictly inside the cones")
    return ForceClosureResult(
        is_force_closure=fc,
        internal_force=internal,
        quality=quality,
        margin=t,
        margins=margins if internal is not None else None,
        rank=rank,
        wrench_dim=st.layout.p,
        reason=reason,
    )


# ============================================================================================ convex hull
def characteristic_length(contacts: Sequence[Contact]) -> float:
    """ρ: the largest distance of a contact point from the object origin (1 if all contacts are at the origin)."""
    cs = as_contacts(contacts)
    rho = max(float(np.linalg.norm(c.position)) for c in cs)
    return rho if rho > 0 else 1.0


def _torque_scale(contacts: tuple[Contact, ...], torque_scale: float | None) -> float:
    if torque_scale is None:
        return characteristic_length(contacts)
    try:
        rho = float(torque_scale)
    except (TypeError, ValueError):
        raise InputError(f"torque_scale: expected a length > 0 in metres, got {torque_scale!r}") from None
    if not np.isfinite(rho) or rho <= 0:
        raise InputError(f"torque_scale: expected a length > 0 in metres, got {torque_scale!r}")
    return rho


def primitive_wrenches(
    contacts: Sequence[Contact], k: int = 8, *, inscribed: bool = True, torque_scale: float | None = None
) -> tuple[FloatArray, FloatArray, float]:
    r"""The primitive wrenches :math:`G_i\,\epsilon_{ij}` of the pyramid edges :math:`\epsilon_{ij}` (unit normal
    force), torques divided by ρ.

    Returns
    -------
    W : ndarray, shape (E, 6) (planar (E, 3))
    owner : ndarray, shape (E,)
        The contact of every wrench.
    rho : float
        The torque scale used.
    """
    cs = as_contacts(contacts)
    if any(c.model == "rigid" for c in cs):
        raise InputError(
            "contacts: a rigid contact transmits every wrench; it has no finite set of primitive wrenches "
            "(force_closure_hull and ferrari_canny treat such grasps as force-closure with depth +inf)"
        )
    rho = _torque_scale(cs, torque_scale)
    p = 3 if cs[0].planar else 6
    scale = np.ones(p)
    scale[2 if cs[0].planar else slice(3, 6)] = 1.0 / rho
    Ws, owner = [], []
    for i, c in enumerate(cs):
        E = c.cone.edges(k, inscribed=inscribed)
        Ws.append((E @ c.G.T) * scale)
        owner.append(np.full(E.shape[0], i))
    return np.concatenate(Ws), np.concatenate(owner), rho


@dataclass(frozen=True)
class HullResult:
    """Outcome of :func:`force_closure_hull`.

    Attributes
    ----------
    is_force_closure : bool
        The origin is strictly inside the hull of the primitive wrenches (depth > tol).
    depth : float
        The smallest distance from the origin to a facet plane of the hull, positive inside (= the L1
        Ferrari–Canny ε when positive); −inf when the wrenches do not span the wrench space.
    n_wrenches, n_facets : int
    """

    is_force_closure: bool
    depth: float
    n_wrenches: int
    n_facets: int


def _hull_depth(W: FloatArray) -> tuple[float, int]:
    from scipy.spatial import ConvexHull, QhullError  # deferred: ~0.2 s at import handdyn

    p = W.shape[1]
    if W.shape[0] <= p or np.linalg.matrix_rank(W, tol=1e-10 * max(1.0, float(np.abs(W).max()))) < p:
        return -math.inf, 0
    try:
        hull = ConvexHull(W)
    except QhullError:
        return -math.inf, 0
    return float(np.min(-hull.equations[:, -1])), int(hull.equations.shape[0])


def force_closure_hull(
    contacts: Sequence[Contact],
    k: int = 8,
    *,
    inscribed: bool = True,
    torque_scale: float | None = None,
    tol: float = 1e-9,
) -> HullResult:
    r"""Force closure of the pyramid-approximated grasp: is the origin strictly inside conv{primitive wrenches}?

    An independent check of :func:`force_closure` (Qhull instead of an optimisation solver). With
    ``inscribed=True`` (pyramids inside the cones) a positive verdict implies force closure of the real grasp;
    with ``inscribed=False`` (circumscribed pyramids) a negative verdict implies that the real grasp is not
    force-closure.

    Parameters
    ----------
    contacts : sequence of Contact
    k : int
        Pyramid edges per cone (soft fingers: 2k).
    inscribed : bool
    torque_scale : float, optional
        ρ in metres (default :func:`characteristic_length`).
    tol : float
        Depth threshold for "strictly inside".
    """
    if any(c.model == "rigid" for c in as_contacts(contacts)):  # the wrench space is everything
        return HullResult(True, math.inf, 0, 0)
    W, _, _ = primitive_wrenches(contacts, k, inscribed=inscribed, torque_scale=torque_scale)
    depth, nf = _hull_depth(W)
    return HullResult(depth > tol, depth, W.shape[0], nf)


def _minkowski_vertices(sets: list[FloatArray]) -> FloatArray:
    """Vertices (a superset, when degenerate) of the Minkowski sum of the convex hulls of ``sets``."""
    from scipy.spatial import ConvexHull, QhullError  # deferred: ~0.2 s at import handdyn

    S = sets[0]
    for T in sets[1:]:
        P = (S[:, None, :] + T[None, :, :]).reshape(-1, S.shape[1])
        try:
            S = P[ConvexHull(P).vertices]
        except QhullError:  # not full-dimensional yet: keep every point
            S = np.unique(P.round(15), axis=0)
    return S


def ferrari_canny(
    contacts: Sequence[Contact],
    k: int = 8,
    *,
    norm: str = "L1",
    inscribed: bool = True,
    torque_scale: float | None = None,
) -> float:
    r"""The Ferrari–Canny ε metric on pyramid-approximated cones (Ferrari and Canny, ICRA 1992).

    .. math:: \varepsilon = \min_{w \in \partial W} \|w\|, \qquad
       W_{L1} = \mathrm{conv}\Big(\bigcup_i \{w_{i1}, \ldots, w_{iE}\}\Big), \qquad
       W_{L\infty} = \bigoplus_i \mathrm{conv}(\{0, w_{i1}, \ldots, w_{iE}\})

    with :math:`w_{ij}` the primitive wrenches (unit normal force, torques divided by ρ). :math:`W_{L1}` is the set of
    wrenches produced with total normal force ≤ 1, :math:`W_{L\infty}` with every normal force ≤ 1 (the origin is
    included in each contact's hull, i.e. a contact may push less than its bound; some texts sum the hulls without
    it, which fixes every normal force to exactly 1).

    Parameters
    ----------
    contacts : sequence of Contact
    k : int
        Pyramid edges per cone.
    norm : {"L1", "Linf"}
    inscribed : bool
        Inscribed pyramids (ε is then a lower bound for the one of the real cones' wrench space).
    torque_scale : float, optional
        ρ in metres; default the largest contact distance from the object origin.

    Returns
    -------
    float
        ε ≥ 0 (0 when the approximated grasp is not force-closure), in N per N of normal force.
    """
    if norm not in ("L1", "Linf"):
        raise InputError(f"norm: expected 'L1' or 'Linf', got {norm!r}")
    if any(c.model == "rigid" for c in as_contacts(contacts)):  # a weld resists every wrench without bound
        return math.inf
    W, owner, _ = primitive_wrenches(contacts, k, inscribed=inscribed, torque_scale=torque_scale)
    if norm == "L1":
        depth, _ = _hull_depth(W)
    else:
        sets = [np.vstack([np.zeros((1, W.shape[1])), W[owner == i]]) for i in range(int(owner.max()) + 1)]
        depth, _ = _hull_depth(_minkowski_vertices(sets))
    return max(depth, 0.0) if depth > MARGIN_TOL else 0.0


# ============================================================================================ batched
def _broadcast_coeff(x: ArrayLike | None, name: str, batch: tuple[int, ...], models: tuple[str, ...]) -> FloatArray:
    k = len(models)
    needs = [(m in ("point", "soft")) if name == "mu" else (m == "soft") for m in models]
    if x is None:
        if any(needs):
            raise InputError(f"{name}: needed for the {'point/soft' if name == 'mu' else 'soft'} contacts")
        return np.zeros(batch + (k,))
    a = as_array(x, name)
    try:
        a = np.broadcast_to(a[..., None] if a.ndim == 0 or a.shape[-1:] != (k,) else a, batch + (k,))
    except ValueError:
        raise ShapeError(f"{name}: expected a scalar, shape (k,) = ({k},) or (..., {k}), got {a.shape}") from None
    a = np.where(np.array(needs), a, 0.0)
    if np.any(~np.isfinite(a)) or np.any(np.where(np.array(needs), a, 1.0) <= 0):
        raise InputError(f"{name}: expected values > 0 for the contacts that use it, got min {float(a.min()):g}")
    return a


def force_closure_quality(
    g_oc: ArrayLike,
    model: str | Sequence[str] = "point",
    mu: ArrayLike | None = None,
    gamma: ArrayLike | None = None,
    *,
    check: bool = True,
    threads: int | None = None,
) -> FloatArray | float:
    r"""The force-closure quality of many grasps at once: ``force_closure(contacts).quality`` for each.

    Parameters
    ----------
    g_oc : array-like, shape (..., k, 4, 4) or (..., k, 3, 3)
        Contact frames of every grasp (3×3: planar).
    model : str or sequence of k str
        Contact model of every contact (the same for all grasps).
    mu, gamma : array-like, broadcastable to (..., k)
        Friction coefficients (``gamma`` for soft fingers only).
    check : bool
        Validate the frames.
    threads : int, optional
        Solve the batch in this many threads (chunks of grasps, the compiled kernels release the GIL); default
        one (no threads). The results are the same bit for bit: every grasp is solved by the same arithmetic
        whatever lane or chunk it lands in.

    Returns
    -------
    ndarray, shape (...,), or float for a single grasp of shape (k, 4, 4)
        :math:`t^*` (surjective G) or :math:`\min(t^*, 0)`; force-closure iff > ``MARGIN_TOL``.

    Notes
    -----
    Full-rank items are solved by a compiled primal-dual interior-point method on the dual program (module
    docstring; ``grasp._conic._socp_batch``) to a relative duality gap of 1e-9 and residuals of 1e-9; they agree with
    :func:`force_closure` to a few 1e-9 (a verdict can differ only for grasps within that distance of the
    force-closure boundary; for soft fingers with a small γ up to about 1e-10/γ, because :func:`force_closure`
    reports the smallest cone margin of Clarabel's force, whose torsion term is divided by γ). A single grasp,
    rank-deficient grasp maps (a singular value below ``RANK_RTOL`` σ_max, as in :func:`force_closure`) and the
    items that do not converge (those without an internal force of positive normal sum, quality −inf, and rare
    badly scaled ones) use the Clarabel path of :func:`force_closure`.
    """
    g = as_array(g_oc, "g_oc")
    if g.ndim < 3 or g.shape[-2:] not in ((4, 4), (3, 3)):
        raise ShapeError(f"g_oc: expected contact frames of shape (..., k, 4, 4) or (..., k, 3, 3), got {g.shape}")
    planar = g.shape[-1] == 3
    k = g.shape[-3]
    if k == 0:
        raise InputError("g_oc: expected at least one contact frame, got k = 0")
    models = _models(model, k, planar)
    batch = g.shape[:-3]
    mus = _broadcast_coeff(mu, "mu", batch, models)
    gammas = _broadcast_coeff(gamma, "gamma", batch, models)
    with renamed(contacts="g_oc"):
        G = grasp_map(g, models, check=check)
    layout = layout_of(models, planar)
    p, m = layout.p, layout.m
    B = int(np.prod(batch, dtype=np.int64))
    Gf = G.reshape(B, p, m)
    muf, gaf = mus.reshape(B, k), gammas.reshape(B, k)
    if batch == ():
        rank, _, t, _ = _max_margin(Gf[0], structure(models, planar, tuple(muf[0]), tuple(gaf[0])))
        return _verdict(rank, p, t)[0]
    if threads is not None and (not isinstance(threads, int) or threads < 1):
        raise InputError(f"threads: expected a positive int or None, got {threads!r}")
    out = np.empty(B)
    todo = np.ones(B, dtype=bool)
    if m > p and B > 0 and not layout.n_rigid:  # rigid contacts (dual cone {0}) take the primal path below
        idx = np.flatnonzero(full_row_rank(Gf, RANK_RTOL))
        if idx.size:
            tb, ok = _in_threads(lambda sl: _dual_margin_batch(Gf[idx[sl]], layout, muf[idx[sl]], gaf[idx[sl]]),
                                 idx.size, threads)
            out[idx[ok]] = tb[ok]
            todo[idx[ok]] = False
    for b in np.flatnonzero(todo):
        rank, _, t1, _ = _max_margin(Gf[b], structure(models, planar, tuple(muf[b]), tuple(gaf[b])))
        out[b] = _verdict(rank, p, t1)[0]
    return out.reshape(batch)


def _in_threads(fn: Callable[[slice], tuple[FloatArray, np.ndarray]], n: int, threads: int | None
                ) -> tuple[FloatArray, np.ndarray]:
    """fn over n items, in ``threads`` contiguous chunks run by a thread pool (one call without threads)."""
    parts = map_chunks(fn, n, threads)
    if len(parts) == 1:
        return parts[0]
    return np.concatenate([t for t, _ in parts]), np.concatenate([c for _, c in parts])


def _dual_margin_batch(
    G: FloatArray, layout: ConeLayout, mu: FloatArray, gamma: FloatArray
) -> tuple[FloatArray, np.ndarray]:
    """t* for full-rank G (B, p, m) through the dual program; returns (t, converged).

    With y = e/k + Y w, Y = e (Ge)ᵀ/k − Gᵀ, and Ψ the dual cone map: F = Ψ Y = (Ψe/k)(Ge)ᵀ − Ψ Gᵀ, h = Ψe/k,
    c = Ge/k. When every grasp has the same coefficients (the usual case), Ψ is built once.
    """
    B, p, _ = G.shape
    k = layout.k
    normal = list(layout.normal)
    Ge = G[:, :, normal].sum(axis=2)  # G e, (B, p)
    same = B > 0 and bool(np.all(mu == mu[:1]) and np.all(gamma == gamma[:1]))
    if same:
        Psi = layout.dual_map(mu[0], gamma[0])  # (R, m)
        h1 = Psi[:, normal].sum(axis=1) / k  # Ψ e / k
        F = h1[None, :, None] * Ge[:, None, :] - np.matmul(Psi, np.swapaxes(G, 1, 2))
        h = np.broadcast_to(h1, (B, h1.size))
    else:
        Psi = layout.dual_map(mu, gamma)  # (B, R, m)
        h = Psi[:, :, normal].sum(axis=2) / k
        F = h[:, :, None] * Ge[:, None, :] - Psi @ np.swapaxes(G, 1, 2)
    res = solve_batch(Ge / k, F, h, layout.n_soc_dual, np.zeros((B, p)))
    t = (1.0 + np.einsum("bp,bp->b", Ge, res.x)) / k
    return t, res.converged

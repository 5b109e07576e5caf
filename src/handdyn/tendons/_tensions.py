r"""Tension distribution (MLS §6.4.3): :func:`tendon_tensions` and the solvers behind it.

Given P (batch, n, p), wanted torques τ (batch, n) and bounds lo ≤ f ≤ hi, the solvers find the minimum-norm
tensions (a strictly convex QP), the minimum-maximum tensions (an LP, ties broken by the minimum norm) or MLS's
P⁺τ + α f_N, posture by posture but vectorised over the batch:

- the routing is split into blocks, the connected components of its joint–tendon graph (``_blocks._Group``);
  blocks of the same shape are solved together;
- a block whose null space is one-dimensional and spanned by n > 0 has the closed form f = P⁺τ + α n
  (``_blocks._closed_form``);
- small blocks enumerate the active sets of the QP (``_min_norm._enum_min_norm``) and the vertices of the LP
  (``_min_max._enum_min_max``), every candidate of every posture at once, and keep the one that satisfies the KKT
  conditions (the least norm / the least maximum);
- anything else, and any posture where those fail, goes to the exact generic solvers, one posture at a time:
  Lawson and Hanson's least-distance programming by NNLS for the QP (``_min_norm._ldp_min_norm``, which also
  returns the Farkas certificate of infeasibility) and HiGHS for the LP (``_min_max._lp_max``).

The P⁺τ + α f_N form (``method="internal"``) and the dispatch over the batch (:func:`_distribute`) are here.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from .._compiled.threads import check_threads, map_chunks
from .._validation import FloatArray, as_array, as_int
from ..errors import InfeasibleError, InputError, NotForceClosureError, ShapeError, SolverError
from ._blocks import _KKT, _TINY, _batch_index, _pinv_apply, _where
from ._kinematics import _P
from ._min_max import _fast_min_max, _lp_max
from ._min_norm import _fast_internal_tension, _fast_min_norm, _ldp_min_norm
from ._network import TendonNetwork, _as_net, _need_theta

TENSION_METHODS: tuple[str, ...] = ("min_norm", "min_max", "internal")
"""The distributions :func:`tendon_tensions` (and :func:`elastic_extensions`) offer, for ``method=``."""


def tension_bounds(f_min: ArrayLike, f_max: ArrayLike | None, p: int) -> tuple[FloatArray, FloatArray]:
    r"""The tension bounds :math:`f_{min} \le f \le f_{max}` of *p* tendons, validated, as arrays of shape (p,).

    What :func:`tendon_tensions` does with its ``f_min`` and ``f_max``; a caller that keeps bounds for later calls
    (:class:`handdyn.TendonDrive`) checks them early with it. Subnormal bounds are zero (the solvers rescale by
    them).

    Parameters
    ----------
    f_min : float or array-like, shape (p,)
        Smallest tensions, finite and ≥ 0 (N): tendons only pull.
    f_max : float or array-like, shape (p,), or None
        Largest tensions, ≥ ``f_min`` (may be inf); None for no upper bound.
    p : int
        The number of tendons.

    Returns
    -------
    lo, hi : ndarray, shape (p,)

    Raises
    ------
    InputError
        Naming ``f_min`` or ``f_max`` when a bound is negative, not finite (``f_min``), NaN or below ``f_min``
        (``f_max``).

    Examples
    --------
    >>> import handdyn as hd
    >>> hd.tendons.tension_bounds(1.0, [5.0, 5.0, 8.0], 3)
    (array([1., 1., 1.]), array([5., 5., 8.]))
    """
    p = as_int(p, "p", minimum=1)
    if f_max is None and isinstance(f_min, float | int) and not isinstance(f_min, bool):
        if not math.isfinite(f_min) or f_min < 0:
            raise InputError(f"f_min: expected finite minimum tensions >= 0 (tendons only pull), got {f_min!r}")
        return np.full(p, float(f_min) if f_min >= _TINY else 0.0), np.full(p, np.inf)
    lo = as_array(f_min, "f_min", ()) if np.ndim(f_min) == 0 else as_array(f_min, "f_min", (p,), batch=False)
    lo = np.broadcast_to(lo, (p,)).astype(np.float64)
    if not np.all(np.isfinite(lo)) or np.any(lo < 0):
        raise InputError(f"f_min: expected finite minimum tensions >= 0 (tendons only pull), got {f_min!r}")
    if f_max is None:
        hi = np.full(p, np.inf)
    else:
        hi = np.asarray(
            as_array(f_max, "f_max", ()) if np.ndim(f_max) == 0 else as_array(f_max, "f_max", (p,), batch=False)
        )
        hi = np.broadcast_to(hi, (p,)).astype(np.float64)
        if np.any(np.isnan(hi)) or np.any(hi < lo):
            raise InputError(f"f_max: expected maximum tensions >= f_min = {lo}, got {f_max!r}")
    return np.where(lo < _TINY, 0.0, lo), np.where(np.abs(hi) < _TINY, 0.0, hi)


def tendon_tensions(
    net: TendonNetwork,
    theta: ArrayLike | None,
    tau: ArrayLike,
    f_min: ArrayLike = 0.0,
    *,
    f_max: ArrayLike | None = None,
    method: str = "min_norm",
    solver: str = "auto",
    threads: int | None = None,
) -> FloatArray:
    r"""Tendon tensions that produce the wanted joint torques with every tendon pulling (MLS §6.4.3).

    Finds *f* with :math:`P(\theta) f = \tau` and :math:`f_{min} \le f` (:math:`\le f_{max}` when given):

    - ``method="min_norm"`` (default): the minimum-norm tensions, :math:`\min |f|^2` (a strictly convex QP, so a
      unique answer that varies continuously with τ);
    - ``method="min_max"``: the smallest largest tension, :math:`\min \max_i f_i` (an LP), ties broken by the
      minimum norm among the minimisers (a second QP), so the answer is unique;
    - ``method="internal"``: MLS's form :math:`f = P^+\tau + \alpha f_N`, with :math:`f_N` the network's
      internal tension (:attr:`TendonForceClosure.internal_tension`) and α the smallest value that meets
      :math:`f_{min}`; requires a force-closure network.

    On a routing with a one-dimensional null space spanned by :math:`n > 0` (N+1 networks) the three coincide:
    :math:`f = P^+\tau + \alpha n` with the smallest α meeting :math:`f_{min}` (α ≥ 0 since :math:`P^+\tau \perp n`),
    the componentwise-smallest tensions. On a 2N network ``min_norm`` and ``min_max`` take the smallest α for each
    joint's antagonistic pair, ``internal`` one α for the whole network.

    How it is computed (``solver="auto"``): the routing is split into independent blocks (connected components of
    its joint–tendon graph); blocks with a one-dimensional null space use the closed form, small blocks a
    vectorised enumeration of active sets / LP vertices (the tie-break of ``min_max`` is closed-form when the
    optimal face is a point or an edge), and the rest (or any posture where those fail) the generic exact solvers,
    Lawson–Hanson NNLS for the QP and HiGHS for the LP (``solver="generic"`` forces them). Tolerances are relative
    (1e-11 of the tension scale) and the result is clipped to the bounds, so f ≥ f_min holds exactly.

    Parameters
    ----------
    net : TendonNetwork
    theta : array-like, shape (..., n), or None
        None only for pulley networks.
    tau : array-like, shape (..., n)
        Wanted joint torques (N·m), broadcast against θ.
    f_min : float or array-like, shape (p,)
        Smallest tensions, ≥ 0 (N).
    f_max : float or array-like, shape (p,), optional
        Largest tensions (actuator limits).
    method : {"min_norm", "min_max", "internal"}
    solver : {"auto", "generic"}
    threads : int, optional
        Solve the batch of postures in this many threads (contiguous chunks; NumPy's array loops and the solvers
        release the GIL). Default one. The results are the same bit for bit: every posture is solved by the same
        arithmetic whatever chunk it lands in.

    Returns
    -------
    ndarray, shape (..., p)

    Raises
    ------
    InfeasibleError
        When no such tensions exist; ``direction`` is a unit torque d with :math:`d\cdot P f \le c` for every
        admissible *f* while :math:`d\cdot\tau > c` (the message gives both numbers).
    NotForceClosureError
        ``method="internal"`` on a network with no strictly positive internal tension.

    Examples
    --------
    >>> import handdyn as hd
    >>> net = hd.tendons.n_plus_one_network([0.01, 0.01])
    >>> f = hd.tendon_tensions(net, None, [0.05, -0.02], f_min=1.0, method="min_max")
    >>> f
    array([8., 1., 3.])
    >>> hd.tendon_torques(net, None, f)
    array([ 0.05, -0.02])
    """
    net = _as_net(net)
    if method not in TENSION_METHODS:
        raise InputError(f"method: expected one of {TENSION_METHODS}, got {method!r}")
    if solver not in ("auto", "generic"):
        raise InputError(f"solver: expected 'auto' or 'generic', got {solver!r}")
    n, p = net.n_joints, net.n_tendons
    t = _need_theta(net, theta)
    tq = as_array(tau, "tau", (n,))
    atq = np.abs(tq)
    if not (atq < np.inf).all():  # NaN and inf both fail
        raise InputError("tau: expected finite values, got NaN or inf")
    if (atq < _TINY).any():
        tq = np.where(atq < _TINY, 0.0, tq)  # subnormal torques are zero (the solvers rescale by them)
    lo, hi = tension_bounds(f_min, f_max, p)
    check_threads(threads)
    tbatch = () if t is None else t.shape[:-1]
    try:
        batch = np.broadcast_shapes(tbatch, tq.shape[:-1])
    except ValueError as exc:
        raise ShapeError(f"tau: batch shape {tq.shape[:-1]} does not broadcast against theta's {tbatch}") from exc
    B = math.prod(batch)
    if net.radii is not None:
        Pb = net.radii.T[None]
    else:
        assert t is not None
        P = _P(net, t)
        Pb = P.reshape(1, n, p) if tbatch == () else np.broadcast_to(P, batch + (n, p)).reshape(B, n, p)
    tb = np.broadcast_to(tq, batch + (n,)).reshape(B, n)
    parts = map_chunks(lambda sl: _distribute(net, Pb[sl] if Pb.shape[0] > 1 else Pb, tb[sl], lo, hi, method, solver,
                                              batch, sl.start), B, threads)
    f = parts[0] if len(parts) == 1 else np.concatenate(parts)
    return f.reshape(batch + (p,))


def _fast_pinv(net: TendonNetwork, Pb: FloatArray, tb: FloatArray) -> tuple[FloatArray, np.ndarray]:
    """P⁺τ blockwise (P⁺ of a block-diagonal routing is block-diagonal)."""
    B = max(Pb.shape[0], tb.shape[0])
    f = np.zeros((B, net.n_tendons))
    ok = np.ones(B, dtype=bool)
    for grp in net._groups:
        J, T = grp.joints, grp.tendons
        nb, pb = J.shape[1], T.shape[1]
        if nb == 0:
            continue
        tg = tb[:, J]
        if pb == 0:
            ok &= (np.abs(tg) == 0).all(axis=(-1, -2))
            continue
        if grp.pinv is not None:
            fg, okg = (grp.pinv @ tg[..., None])[..., 0], np.ones(tg.shape[:2], dtype=bool)
        else:
            fg, okg = _pinv_apply(grp.P if grp.P is not None else Pb[:, J[:, :, None], T[:, None, :]], tg)
        f[:, T] = fg
        ok &= okg.all(axis=-1)
    return f, ok


def _one(
    P: FloatArray, tau: FloatArray, lo: FloatArray, hi: FloatArray, method: str, index: tuple[int, ...] | None
) -> FloatArray:
    """Tensions for one posture by the generic solvers (NNLS least-distance QP, HiGHS LP)."""
    if method == "min_norm":
        return _ldp_min_norm(P, tau, lo, hi, index)
    if method == "min_max":
        # HiGHS's tolerances are absolute: solve the LP in units of unit moment arms and unit tensions.
        sP = float(np.abs(P).max()) or 1.0
        f0 = np.linalg.lstsq(P, tau, rcond=None)[0]
        fin = np.isfinite(hi)
        sF = max(float(np.abs(f0).max(initial=0.0)), float(lo.max()), float(hi[fin].max(initial=0.0))) or 1.0
        t = _lp_max(P / sP, tau / sP / sF, lo / sF, hi / sF, index)
        if t is None:
            _ldp_min_norm(P, tau, lo, hi, index)  # raises with the certificate
            raise SolverError(f"tendon_tensions: HiGHS found the min-max LP infeasible, NNLS did not{_where(index)}")
        # The tie-break QP on the box [f_min, t*], which is tight (a single point when the LP optimum is unique):
        # NNLS may fail on it at the first slack.
        for slack in (1e-12, 1e-10, 1e-8):
            try:
                return _ldp_min_norm(P, tau, lo, np.minimum(hi, (t + slack * max(1.0, t)) * sF), index)
            except (InfeasibleError, SolverError):
                continue
        return _ldp_min_norm(P, tau, lo, np.minimum(hi, (t + 1e-6 * max(1.0, t)) * sF), index)
    n, p = P.shape
    try:
        fN = _ldp_min_norm(P, np.zeros(n), np.ones(p), np.full(p, np.inf), index)
    except InfeasibleError as exc:
        raise NotForceClosureError(
            f"tendon_tensions: method='internal' needs a force-closure network, and this one has no strictly "
            f"positive internal tension{_where(index)}; "
            f"direction {np.array2string(np.asarray(exc.direction), precision=4)}",
            direction=exc.direction,
        ) from exc
    f0 = np.linalg.lstsq(P, tau, rcond=None)[0]
    if float(np.linalg.norm(P @ f0 - tau)) > 1e-9 * (float(np.linalg.norm(tau)) + 1e-300):  # pragma: no cover
        _ldp_min_norm(P, tau, lo, hi, index)
    alpha = float(np.max((lo - f0) / fN))
    f = f0 + alpha * fN
    if np.any(f > hi + _KKT * float(np.abs(f).max())):
        _ldp_min_norm(P, tau, lo, hi, index)  # raises if no tensions exist at all
        raise InfeasibleError(
            f"tendon_tensions: the P+ tau + alpha f_N form exceeds f_max{_where(index)} (the smallest alpha "
            f"meeting f_min gives max f = {float(f.max()):.4g}); tensions within the bounds exist: use "
            "method='min_max' or 'min_norm'",
            direction=None,
        )
    return f


def _distribute(
    net: TendonNetwork,
    Pb: FloatArray,
    tb: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    method: str,
    solver: str,
    batch: tuple[int, ...],
    start: int = 0,
) -> FloatArray:
    """Tensions (B, p) of every posture: the blockwise solvers of the method, then the generic exact ones
    (:func:`_one`) wherever those fail (everywhere with ``solver="generic"``). ``start``: the index of the first
    posture in the whole ``batch`` (for the error messages of a chunk)."""
    B = tb.shape[0]
    p = net.n_tendons
    if solver == "generic":
        f = np.empty((B, p))
        ok = np.zeros(B, dtype=bool)
    elif method == "min_norm":
        f, ok = _fast_min_norm(net, Pb, tb, lo[None], hi[None])
    elif method == "min_max":
        f, ok = _fast_min_max(net, Pb, tb, lo[None], hi[None])
    else:
        fN, ok1 = _fast_internal_tension(net, Pb)
        f0, ok2 = _fast_pinv(net, Pb, tb)
        fN_s = np.where(ok1[:, None], fN, 1.0)
        alpha = np.max((lo - f0) / fN_s, axis=-1)
        f = f0 + alpha[:, None] * fN_s
        ok = ok1 & ok2 & np.all(f <= hi + _KKT * np.abs(f).max(axis=-1, keepdims=True), axis=-1)
    for b in np.flatnonzero(~ok):
        index = _batch_index(start + int(b), batch)
        f[b] = _one(Pb[b if Pb.shape[0] > 1 else 0], tb[b], lo, hi, method, index)
    # The solvers accept bounds violated by rounding (a relative 1e-11 at most); clip, so that f >= f_min exactly.
    return np.clip(f, lo, hi, out=f)

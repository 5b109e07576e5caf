r"""What to change when a tendon network cannot do its job: from a certificate to a tendon and a moment arm.

The certificates of :func:`~handdyn.tendons.tendon_force_closure` and of :func:`~handdyn.tendons.tendon_tensions`
are joint torque directions d. Tendon *i* adds :math:`(P^T d)_i f_i` to :math:`d\cdot\tau` (MLS §6.4.1,
:math:`\tau = P f`), so d says which tendons work along it and which against it; :func:`tendon_remedies` turns that
into concrete changes (reverse the moment arm :math:`P_{ji}` of tendon *i* on joint *j*, route tendon *i* over a
joint it does not cross, add a tendon, raise the tension limits or the moment arms of the tendons that push along
d) and keeps only the ones it has **verified**: the changed network (at this posture) passes the same exact test.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array
from ..errors import InfeasibleError, InputError, ShapeError
from ._closure import tendon_force_closure
from ._kinematics import _P
from ._network import TendonNetwork, _as_net, _need_theta
from ._tensions import tendon_tensions, tension_bounds

#: The kinds of change :func:`tendon_remedies` proposes, in the order it lists them.
REMEDY_KINDS = ("reverse moment arm", "route over joint", "add tendon", "raise f_max", "scale moment arms")


@dataclass(frozen=True)
class TendonRemedy:
    """One verified change that makes a tendon network do what was asked (see :func:`tendon_remedies`)."""

    kind: str
    """One of ``REMEDY_KINDS``."""
    tendons: tuple[int, ...]
    """The tendons (indices into the network's tendons) changed; empty for ``"add tendon"``."""
    joint: int | None
    """The joint whose moment arm changes (``"reverse moment arm"``, ``"route over joint"``), else None."""
    moment_arms: FloatArray
    """(n, p') the coupling matrix P(θ) after the change (m): p' = p + 1 (or + 2) when tendons are added."""
    f_max: FloatArray | None
    """(p,) the tension limits after the change (``"raise f_max"``), else None."""
    description: str
    """A sentence naming the tendon(s) and joint by name, the old and new moment arm or limit."""


def _fc(P: FloatArray) -> bool:
    return tendon_force_closure(TendonNetwork.from_pulleys(P.T)).is_force_closure


def _arm(P: FloatArray) -> float:
    nz = np.abs(P[np.abs(P) > 0])
    return float(np.mean(nz)) if nz.size else 0.01


def _closure_remedies(net: TendonNetwork, P: FloatArray, at: str) -> list[TendonRemedy]:
    n, p = P.shape
    verdict = tendon_force_closure(TendonNetwork.from_pulleys(P.T))
    if verdict.is_force_closure:
        return []
    assert verdict.direction is not None
    d = verdict.direction
    tn = net.tendon_names
    tol = 1e-9 * (float(np.abs(P).max()) or 1.0)
    out: list[TendonRemedy] = []
    for j in range(n):
        if abs(d[j]) < 1e-9:
            continue
        for i in range(p):
            Q = P.copy()
            if P[j, i] * d[j] < -tol:
                Q[j, i] = -P[j, i]
                kind, text = "reverse moment arm", f"reverse tendon {tn[i]}'s moment arm on joint {j + 1}"
                text += f" ({P[j, i]:+.4g} m -> {Q[j, i]:+.4g} m{at})"
            elif abs(P[j, i]) <= tol:
                Q[j, i] = np.sign(d[j]) * _arm(P)
                kind, text = "route over joint", f"route tendon {tn[i]} over joint {j + 1}"
                text += f" with moment arm {Q[j, i]:+.4g} m{at}"
            else:
                continue
            if _fc(Q):
                out.append(TendonRemedy(kind, (i,), j, Q, None, text + ": the network becomes force-closure"))
    out.sort(key=lambda r: r.kind != "reverse moment arm")  # stable: reversals first, then new routes
    if verdict.rank == n:  # a common tendon pulling back against all the others: P' [1; 1] = 0
        c = -P @ np.ones(p)
        Q = np.hstack([P, c[:, None]])
        text = f"add a tendon with moment arms {np.array2string(c, precision=4)} m{at} (it balances all the others)"
    else:  # the missing directions first, then a balancing tendon
        U = np.linalg.svd(P)[0]
        miss = U[:, verdict.rank :] * _arm(P)
        c = -(P @ np.ones(p) + miss.sum(axis=1))
        Q = np.hstack([P, miss, c[:, None]])
        cols = "; ".join(np.array2string(col, precision=4) for col in Q[:, p:].T)
        text = f"add {miss.shape[1] + 1} tendons, moment arms {cols} m{at} (one along each missing direction, one "
        text += "balancing all the others)"
    if _fc(Q):
        out.append(TendonRemedy("add tendon", (), None, Q, None, text + ": the network becomes force-closure"))
    return out


def _certificate(P: FloatArray, tau: FloatArray, lo: FloatArray, hi: FloatArray) -> FloatArray | None:
    """None when tensions exist, else the certificate d of tendon_tensions (NaN when it has none)."""
    try:
        tendon_tensions(TendonNetwork.from_pulleys(P.T), None, tau, f_min=lo, f_max=hi)
    except InfeasibleError as exc:
        return np.full(P.shape[0], np.nan) if exc.direction is None else np.asarray(exc.direction, dtype=float)
    return None


def _grow(
    P: FloatArray, tau: FloatArray, lo: FloatArray, hi: FloatArray, arms: bool
) -> tuple[FloatArray, FloatArray, set[int]] | None:
    """Raise the limits (or scale the moment arms) of the tendons that push along each successive certificate d,
    by the least factor that reaches d . tau along it, until the tensions exist (None when they cannot)."""
    P, hi = P.copy(), hi.copy()
    changed: set[int] = set()
    for _ in range(4 * P.shape[1] + 4):
        d = _certificate(P, tau, lo, hi)
        if d is None:
            return P, hi, changed
        if not np.all(np.isfinite(d)):
            return None
        reach = P.T @ d
        reach = np.where(np.abs(reach) > 1e-12 * (float(np.abs(reach).max()) or 1.0), reach, 0.0)
        push = np.nonzero((reach > 0) & np.isfinite(hi))[0]
        if push.size == 0:
            return None
        need = float(d @ tau) - float(np.sum(np.where(reach < 0, reach * lo, 0.0)))
        k = max(need / float(np.sum(reach[push] * hi[push])), 1.0) * 1.02  # 2 % past the bound along d
        if arms:
            P[:, push] *= k
        else:
            hi[push] *= k
        changed.update(int(i) for i in push)
    return None


def _tension_remedies(
    net: TendonNetwork, P: FloatArray, tau: FloatArray, lo: FloatArray, hi: FloatArray, at: str
) -> list[TendonRemedy]:
    d = _certificate(P, tau, lo, hi)
    if d is None:
        return []
    if np.all(np.isfinite(d)) and not np.any((P.T @ d > 0) & np.isfinite(hi)) and not np.any(np.isinf(hi)):
        return _closure_remedies(net, P, at)  # no tendon works along d: the routing itself must change
    tn, out = net.tendon_names, []
    grown = _grow(P, tau, lo, hi, arms=False)
    if grown is not None:
        _, h2, ch = grown
        idx = tuple(sorted(ch))
        out.append(
            TendonRemedy(
                "raise f_max",
                idx,
                None,
                P,
                h2,
                "raise f_max of "
                + ", ".join(f"{tn[i]} ({hi[i]:.4g} -> {h2[i]:.4g} N)" for i in idx)
                + ": the tensions then exist",
            )
        )
    grown = _grow(P, tau, lo, hi, arms=True)
    if grown is not None:
        Q, _, ch = grown
        idx = tuple(sorted(ch))
        scale = [float(np.max(np.abs(Q[:, i])) / np.max(np.abs(P[:, i]))) for i in idx]
        out.append(
            TendonRemedy(
                "scale moment arms",
                idx,
                None,
                Q,
                None,
                f"scale the moment arms (pulley radii{at}) of "
                + ", ".join(f"{tn[i]} by {c:.4g}" for i, c in zip(idx, scale, strict=True))
                + ": the tensions then exist",
            )
        )
    return out


def tendon_remedies(
    net: TendonNetwork,
    theta: ArrayLike | None = None,
    *,
    tau: ArrayLike | None = None,
    f_min: ArrayLike = 0.0,
    f_max: ArrayLike | None = None,
) -> tuple[TendonRemedy, ...]:
    r"""Verified changes (which tendon, which joint, which moment arm or limit) that make a network do its job.

    Without ``tau``, the job is force closure (MLS §6.4.3): when :func:`~handdyn.tendons.tendon_force_closure`
    says no, its certificate d (:math:`P^T d \le 0`) shows the tendons that work against d on each joint; the
    candidates are reversing the moment arm :math:`P_{ji}` of a tendon with :math:`P_{ji} d_j < 0`, routing a
    tendon over a joint it does not cross (moment arm of the sign of :math:`d_j`, the network's mean size), and
    adding a tendon :math:`c = -P\mathbf 1` that balances all the others (force-closure whenever P is
    surjective: :math:`[P\ c]\mathbf 1 = 0` with rank n); a degenerate P first gets a tendon along each missing
    direction. With ``tau``, the job is :func:`~handdyn.tendons.tendon_tensions` (f_min ≤ f ≤ f_max, P f = τ): its
    certificate d bounds :math:`d\cdot P f \le \sum_i \max((P^Td)_i f_{\max,i}, (P^Td)_i f_{\min,i})`, so the
    candidates are raising f_max of the tendons with :math:`(P^T d)_i > 0`, uniformly, to the least that reaches
    :math:`d\cdot\tau`, or scaling their moment arms by the same factor (the bound along d is necessary, not
    sufficient, so the factor is grown until the tensions exist).

    Every returned remedy is verified by the exact test on the changed coupling matrix at this posture (for a
    posture-dependent routing the new moment arms hold at θ only). The empty tuple means nothing needs changing.

    Parameters
    ----------
    net : TendonNetwork
    theta : array-like, shape (n,), optional
        The posture; may be omitted for pulley networks.
    tau : array-like, shape (n,), optional
        The wanted joint torque (N·m); omitted: force closure is the job.
    f_min, f_max : float or array-like, shape (p,)
        Tension bounds (N), as :func:`~handdyn.tendons.tendon_tensions` takes them.

    Returns
    -------
    tuple of TendonRemedy
        Moment-arm reversals first, then new routes (each in joint, then tendon order), then added tendons;
        or raised limits, then scaled moment arms.

    Examples
    --------
    >>> import handdyn as hd
    >>> faulty = hd.tendons.TendonNetwork.from_pulleys([[0.01, 0.0], [-0.01, 0.008], [0.0, 0.006]])
    >>> for r in hd.tendons.tendon_remedies(faulty)[:2]:
    ...     print(r.kind, r.tendons, r.joint)
    reverse moment arm (1,) 1
    reverse moment arm (2,) 1
    """
    net = _as_net(net)
    t = _need_theta(net, theta)
    if t is not None and t.ndim != 1:
        raise ShapeError(f"theta: expected shape ({net.n_joints},), one posture, got {t.shape}")
    P = np.array(_P(net, t), dtype=float)
    at = "" if t is None else " at this posture"
    if tau is None:
        if f_max is not None:
            raise InputError("f_max: only meaningful with tau (the tension job); force closure has no limits")
        return tuple(_closure_remedies(net, P, at))
    tq = as_array(tau, "tau", (net.n_joints,), batch=False)
    if not np.all(np.isfinite(tq)):
        raise InputError(f"tau: expected finite torques (N·m), got {tq}")
    lo, hi = tension_bounds(f_min, f_max, net.n_tendons)
    return tuple(_tension_remedies(net, P, tq, lo, hi, at))

r"""Force-closure tendon networks (MLS §6.4.3): the verdict :func:`tendon_force_closure` with its certificate,
the fewest tendons a force-closure network can have, and the book's "N+1" and "2N" configurations.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array
from ..errors import InfeasibleError, InputError, ShapeError, SolverError
from ._blocks import _linprog
from ._kinematics import _P
from ._min_norm import _ldp_min_norm
from ._network import TendonNetwork, _as_net, _need_theta


@dataclass(frozen=True, eq=False)
class TendonForceClosure:
    """The verdict of :func:`tendon_force_closure` and its certificate."""

    is_force_closure: bool
    """P is surjective and some strictly positive internal tension f_N has P f_N = 0."""
    internal_tension: FloatArray | None
    """(p,) the certificate when force-closure: the minimum-norm f_N with P f_N = 0 and every f_N,i ≥ 1 (so its
    smallest entry is 1); unique. None otherwise."""
    rank: int
    """The rank of P(θ)."""
    n_joints: int
    n_tendons: int
    margin: float
    """The LP optimum: the largest smallest tension of an internal tension whose mean is 1 (in (0, 1] when
    force-closure, 0 when not)."""
    direction: FloatArray | None
    """(n,) the certificate when not force-closure: a unit joint torque d that no pulling tensions produce,
    d·(P f) ≤ 0 for every f ≥ 0 (for a degenerate P, d is orthogonal to every producible torque). None when
    force-closure."""
    configuration: str
    """"N+1", "2N" (an antagonistic pair on each joint), "force-closure" (other force-closure routings),
    "not force-closure", "too few tendons" (p ≤ n) or "degenerate" (P loses rank)."""
    reason: str
    """A sentence explaining the verdict."""

    @property
    def is_degenerate(self) -> bool:
        """Whether P(θ) loses rank (rank < n): some joint torques cannot be produced at all."""
        return self.rank < self.n_joints


def fewest_tendons(n_joints: int) -> int:
    r"""The fewest tendons a force-closure network on *n* joints can have: N + 1 (MLS §6.4.3).

    Force closure needs P (n×p) surjective, so p ≥ n, and a non-zero :math:`f_N` in its null space, whose dimension
    is p − rank P = p − n; so p ≥ n + 1, and the "N+1" configuration (:func:`n_plus_one_network`) attains it.
    """
    if isinstance(n_joints, bool) or not isinstance(n_joints, int | np.integer) or n_joints < 1:
        raise InputError(f"n_joints: expected a positive integer, got {n_joints!r}")
    return int(n_joints) + 1


def _is_two_n(P: FloatArray) -> bool:
    n, p = P.shape
    if p != 2 * n:
        return False
    nz = np.abs(P) > 1e-12 * max(float(np.abs(P).max()), 1e-300)
    if not np.all(nz.sum(axis=0) == 1) or not np.all(nz.sum(axis=1) == 2):
        return False
    return all(float(np.prod(P[j, nz[j]])) < 0 for j in range(n))


def tendon_force_closure(net: TendonNetwork, theta: ArrayLike | None = None) -> TendonForceClosure:
    r"""Whether a tendon network is force-closure at θ, with its certificate (MLS §6.4.3).

    A network is force-closure if every joint torque is :math:`\tau = P f` with every :math:`f_i > 0`; equivalently
    P is surjective and there is an internal tension :math:`f_N > 0` with :math:`P f_N = 0`. The test: the rank of
    P (SVD), then the linear program

    .. math:: \max_{f, s}\ s \quad\text{s.t.}\quad P f = 0,\ f_i \ge s,\ \textstyle\sum_i f_i = p,

    whose optimum (``margin``) is positive exactly when a strictly positive internal tension exists. When it is
    not, Stiemke's alternative gives a torque direction d with :math:`P^T d \le 0`, :math:`P^T d \ne 0` (a second
    LP): no pulling tensions push the joints along d. The certificate of a force-closure network is the
    minimum-norm internal tension with every entry at least 1 (a least-distance QP solved exactly by NNLS).

    Parameters
    ----------
    net : TendonNetwork
    theta : array-like, shape (n,), optional
        The posture; may be omitted for pulley networks (P constant).

    Returns
    -------
    TendonForceClosure
    """
    net = _as_net(net)
    t = _need_theta(net, theta)
    if t is not None and t.ndim != 1:
        raise ShapeError(f"theta: expected shape ({net.n_joints},), one posture, got {t.shape}")
    P = np.array(_P(net, t))
    n, p = P.shape
    scale = float(np.abs(P).max())
    if scale == 0.0:
        d = np.zeros(n)
        d[0] = 1.0
        return TendonForceClosure(False, None, 0, n, p, 0.0, d, "degenerate", "P(theta) = 0: no tendon acts on a joint")
    Pn = P / scale
    U, s, _ = np.linalg.svd(Pn)
    rank = int(np.sum(s > 1e-10 * max(n, p) * s[0]))
    if rank < n:
        return _degenerate_verdict(U, rank, p)
    margin, x = _internal_margin(Pn)
    if margin > 1e-9:
        return _closure_verdict(P, rank, margin, x)
    return _stiemke_verdict(Pn, rank)


def _degenerate_verdict(U: FloatArray, rank: int, p: int) -> TendonForceClosure:
    """P loses rank: the certificate is the last left singular vector (orthogonal to every producible torque)."""
    n = U.shape[0]
    d = U[:, -1] * np.sign(U[np.argmax(np.abs(U[:, -1])), -1])
    return TendonForceClosure(
        False,
        None,
        rank,
        n,
        p,
        0.0,
        d,
        "degenerate",
        f"P(theta) has rank {rank} < n = {n} (a degenerate routing): no tensions produce a joint torque along "
        f"d = {np.array2string(d, precision=4)}",
    )


def _internal_margin(Pn: FloatArray) -> tuple[float, FloatArray | None]:
    """The LP max s s.t. Pn f = 0, f_i − s ≥ 0, Σ f = p, f ≥ 0, s ≤ 1: its optimum (0 when infeasible, i.e. no
    non-zero f ≥ 0 has P f = 0) and its solution (f, s)."""
    n, p = Pn.shape
    c = np.zeros(p + 1)
    c[-1] = -1.0
    A_ub = np.hstack([-np.eye(p), np.ones((p, 1))])
    A_eq = np.vstack([np.hstack([Pn, np.zeros((n, 1))]), np.hstack([np.ones((1, p)), np.zeros((1, 1))])])
    b_eq = np.concatenate([np.zeros(n), [float(p)]])
    res = _linprog(c, A_ub=A_ub, b_ub=np.zeros(p), A_eq=A_eq, b_eq=b_eq, bounds=[(0, None)] * p + [(None, 1.0)])
    if res.status not in (0, 2):
        raise SolverError(f"tendon_force_closure: the LP failed: {res.message}")
    if res.status != 0:
        return 0.0, None
    return float(-res.fun), res.x


def _closure_verdict(P: FloatArray, rank: int, margin: float, x: FloatArray | None) -> TendonForceClosure:
    """Force-closure: the certificate is the minimum-norm internal tension with every entry at least 1."""
    n, p = P.shape
    try:
        fN = _ldp_min_norm(P, np.zeros(n), np.ones(p), np.full(p, np.inf), None)
    except InfeasibleError:  # pragma: no cover - the LP said a positive null vector exists
        assert x is not None
        fN = x[:p] / float(x[:p].min())
    if p == n + 1:
        conf = "N+1"
    elif _is_two_n(P):
        conf = "2N"
    else:
        conf = "force-closure"
    return TendonForceClosure(
        True,
        fN,
        rank,
        n,
        p,
        margin,
        None,
        conf,
        f"force-closure{'' if conf == 'force-closure' else f' ({conf})'}: P(theta) has rank n = {n} and the "
        "internal tension "
        f"f_N = {np.array2string(fN, precision=4)} > 0 has P f_N = 0",
    )


def _stiemke_verdict(Pn: FloatArray, rank: int) -> TendonForceClosure:
    """Not force-closure: Stiemke's alternative, max Σ(Pnᵀy) s.t. Pnᵀy ≥ 0, Σ(Pnᵀy) ≤ 1, gives the certificate
    d = −y/|y|, a torque direction no pulling tensions produce."""
    n, p = Pn.shape
    w = Pn @ np.ones(p)
    res2 = _linprog(
        -w,
        A_ub=np.vstack([-Pn.T, w[None, :]]),
        b_ub=np.concatenate([np.zeros(p), [1.0]]),
        bounds=[(None, None)] * n,
    )
    if res2.status != 0 or -res2.fun < 0.5:  # pragma: no cover - the alternative must hold
        raise SolverError(f"tendon_force_closure: no certificate found ({res2.message})")
    d = -res2.x / float(np.linalg.norm(res2.x))
    if p <= n:
        conf = "too few tendons"
        why = (
            f"p = {p} tendons on n = {n} joints: an internal tension needs a null space of P, so at least "
            f"N+1 = {n + 1} tendons (MLS 6.4.3)"
        )
    else:
        conf = "not force-closure"
        why = "no strictly positive internal tension exists"
    return TendonForceClosure(
        False,
        None,
        rank,
        n,
        p,
        0.0,
        d,
        conf,
        f"{why}: every pulling tension gives d . tau <= 0 for d = {np.array2string(d, precision=4)}",
    )


def classify_tendon_network(net: TendonNetwork, theta: ArrayLike | None = None) -> str:
    """The configuration of a network at θ: "N+1", "2N", "force-closure", "not force-closure", "too few tendons"
    or "degenerate" (see :func:`tendon_force_closure`)."""
    return tendon_force_closure(net, theta).configuration


def _positive(a: ArrayLike, name: str) -> FloatArray:
    r = as_array(a, name, (None,), batch=False)
    if r.size == 0 or not np.all(np.isfinite(r)) or np.any(r <= 0):
        raise InputError(f"{name}: expected positive pulley radii (m), got {r}")
    return r


def _radii_pair(radii: ArrayLike, name: str, other: ArrayLike | None, other_name: str) -> tuple[FloatArray, FloatArray]:
    """Positive pulley radii (n,) and a second set of the same shape, by default the first."""
    r = _positive(radii, name)
    n = r.shape[0]
    c = r if other is None else _positive(other, other_name)
    if c.shape != (n,):
        raise ShapeError(f"{other_name}: expected shape ({n},), got {c.shape}")
    return r, c


def n_plus_one_network(
    radii: ArrayLike,
    common_radii: ArrayLike | None = None,
    *,
    lengths: ArrayLike | None = None,
    name: str = "N+1",
) -> TendonNetwork:
    r"""The "N+1" configuration (MLS §6.4.3): N tendons pulling the joints one way, one pulling all of them back.

    Tendon *j* (j = 1…n) wraps the pulley of joint *j* only, :math:`h_j = l_j + r_j\theta_j`; tendon n+1 wraps every
    joint the other way, :math:`h_{n+1} = l_{n+1} - \sum_j c_j\theta_j`. So
    :math:`P = [\mathrm{diag}(r)\ |\ -c]`, force-closure with the internal tension
    :math:`f_N = (c_1/r_1, \dots, c_n/r_n, 1)`. N+1 is the fewest tendons a force-closure network can have
    (:func:`fewest_tendons`).

    Parameters
    ----------
    radii : array-like, shape (n,)
        :math:`r_j > 0` (m).
    common_radii : array-like, shape (n,), optional
        :math:`c_j > 0` of the common tendon; default ``radii``.
    lengths : array-like, shape (n + 1,), optional
    name : str
    """
    r, c = _radii_pair(radii, "radii", common_radii, "common_radii")
    n = r.shape[0]
    R = np.vstack([np.diag(r), -c[None, :]])
    names = [f"flexor_{j + 1}" for j in range(n)] + ["common_extensor"]
    return TendonNetwork.from_pulleys(R, lengths, tendon_names=names, name=name)


def two_n_network(
    flexor_radii: ArrayLike,
    extensor_radii: ArrayLike | None = None,
    *,
    lengths: ArrayLike | None = None,
    stiffness: ArrayLike | None = None,
    name: str = "2N",
) -> TendonNetwork:
    r"""The "2N" configuration (MLS §6.4.3): an antagonistic pair of tendons on each joint.

    Tendons 2j−1 and 2j act on joint *j* only: :math:`h_{2j-1} = l + r_j\theta_j` (flexor),
    :math:`h_{2j} = l - r'_j\theta_j` (extensor). Force-closure; every joint is an independent block, which the
    tension solvers exploit.

    Parameters
    ----------
    flexor_radii : array-like, shape (n,)
    extensor_radii : array-like, shape (n,), optional
        Default ``flexor_radii``.
    lengths : array-like, shape (2n,), optional
    stiffness : array-like, shape (2n,), optional
    name : str
    """
    r, rx = _radii_pair(flexor_radii, "flexor_radii", extensor_radii, "extensor_radii")
    n = r.shape[0]
    R = np.zeros((2 * n, n))
    R[0::2] = np.diag(r)
    R[1::2] = -np.diag(rx)
    names = [nm for j in range(n) for nm in (f"flexor_{j + 1}", f"extensor_{j + 1}")]
    return TendonNetwork.from_pulleys(R, lengths, tendon_names=names, stiffness=stiffness, name=name)

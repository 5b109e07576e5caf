r"""Elastic tendons (MLS §6.4.2): tensions f = K(e + h(0) − h(θ)) of commanded extensions *e*, the stiffness term
S(θ), Q = P K, the joint stiffness, the forward dynamics and rest postures of a finger, and the commanded extensions
that produce wanted joint torques with every tendon taut (MLS §6.4.3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array, check_finite
from ..chains import Chain, forward_dynamics, gravity_forces
from ..errors import InfeasibleError, InputError, SolverError
from ._blocks import _KKT, _batch_index, _pinv_apply, _where
from ._kinematics import _P, _check_pair, _hessians, coupling_matrix, tendon_extensions, tendon_torques
from ._min_norm import _fast_internal_tension, _ldp_min_norm
from ._network import TendonNetwork, _as_net, _check_stiffness, _eval, _theta
from ._tensions import TENSION_METHODS, _one, tendon_tensions, tension_bounds


def _stiffness(net: TendonNetwork, stiffness: ArrayLike | None) -> FloatArray:
    if stiffness is not None:
        return _check_stiffness(stiffness, net.n_tendons)
    if net.stiffness is None:
        raise InputError(
            f"stiffness: tendon network {net.name!r} has no tendon stiffnesses; pass stiffness=(k_1, ..., k_p) or "
            "build it with stiffness="
        )
    return net.stiffness


def _h0(net: TendonNetwork) -> FloatArray:
    zero = np.zeros(net.n_joints)
    if net.domain_fn is not None and not bool(np.all(net.domain_fn(zero))):
        raise InputError(
            f"net: elastic tendons need h(0), but theta = 0 is outside the domain of tendon network {net.name!r} "
            f"({net.domain_text})"
        )
    return _eval(net, net.h_fn, zero, (net.n_tendons,), "h(0)")


def elastic_tensions(
    net: TendonNetwork, theta: ArrayLike, e: ArrayLike, stiffness: ArrayLike | None = None
) -> FloatArray:
    r"""Tensions of elastic tendons, :math:`f = K(e + h(0) - h(\theta))`, shape (..., p) (MLS §6.4.2).

    *e* is the extension commanded by the actuators (how far each actuator has pulled its end of the series spring
    in), :math:`K = \mathrm{diag}(k_i)`. A negative entry means the tendon would have to push: it is slack, and the
    linear model no longer holds (keep tendons taut with :func:`elastic_extensions`).

    Parameters
    ----------
    net : TendonNetwork
    theta : array-like, shape (..., n)
    e : array-like, shape (..., p)
    stiffness : array-like, shape (p,), optional
        :math:`k_i > 0` (N/m); default ``net.stiffness``.
    """
    net = _as_net(net)
    k = _stiffness(net, stiffness)
    ee = as_array(e, "e", (net.n_tendons,), finite=True)
    return k * (ee + _h0(net) - tendon_extensions(net, theta))


def tendon_stiffness_torque(net: TendonNetwork, theta: ArrayLike, stiffness: ArrayLike | None = None) -> FloatArray:
    r"""The stiffness term of the tendon network, :math:`S(\theta) = P K (h(\theta) - h(0))`, shape (..., n).

    With it the dynamics of a finger with position-controlled elastic tendons read
    :math:`M\ddot\theta + C\dot\theta + N + S(\theta) = Q e` (MLS §6.4.2).
    """
    net = _as_net(net)
    k = _stiffness(net, stiffness)
    P = coupling_matrix(net, theta)
    dh = tendon_extensions(net, theta) - _h0(net)
    return np.einsum("...ji,...i->...j", P, k * dh)


def elastic_coupling_matrix(
    net: TendonNetwork, theta: ArrayLike | None, stiffness: ArrayLike | None = None
) -> FloatArray:
    r"""The coupling matrix of commanded extensions, :math:`Q(\theta) = P(\theta) K`, shape (..., n, p)."""
    net = _as_net(net)
    k = _stiffness(net, stiffness)
    return coupling_matrix(net, theta) * k


def elastic_forward_dynamics(
    chain: Chain,
    net: TendonNetwork,
    theta: ArrayLike,
    dtheta: ArrayLike,
    e: ArrayLike,
    stiffness: ArrayLike | None = None,
) -> FloatArray:
    r"""Joint accelerations of a finger with position-controlled elastic tendons (MLS §6.4.2),

    .. math:: M(\theta)\ddot\theta + C(\theta, \dot\theta)\dot\theta + N(\theta, \dot\theta) + S(\theta) = Q(\theta) e,

    i.e. :math:`M\ddot\theta + C\dot\theta + N = P f` with :math:`f = K(e + h(0) - h(\theta))`.

    Parameters
    ----------
    chain : Chain
    net : TendonNetwork
    theta, dtheta : array-like, shape (..., n)
    e : array-like, shape (..., p)
        Commanded extensions.
    stiffness : array-like, shape (p,), optional
    """
    chain, net = _check_pair(chain, net)
    f = elastic_tensions(net, theta, e, stiffness)
    return forward_dynamics(chain, theta, dtheta, tendon_torques(net, theta, f))


def joint_stiffness(
    net: TendonNetwork, theta: ArrayLike, e: ArrayLike, stiffness: ArrayLike | None = None
) -> FloatArray:
    r"""The joint stiffness an elastic tendon network gives at fixed commanded extensions, shape (..., n, n).

    Derivation: the tendon torque is :math:`\tau(\theta) = P(\theta) f(\theta)` with
    :math:`f(\theta) = K(e + h(0) - h(\theta))`, so

    .. math::
        K_\theta = -\frac{\partial\tau}{\partial\theta}
        = P K P^T - \sum_i f_i\, \frac{\partial^2 h_i}{\partial\theta^2},

    symmetric. The first term is the springs' stiffness seen through the routing (for pulley routings it is the
    whole answer, and :math:`S(\theta) = P K P^T\theta` as on MLS's example); the second is the geometric stiffness
    of a nonlinear routing (the :math:`\partial P/\partial\theta` term), which loaded tendons contribute even when
    the springs are rigid.

    Parameters
    ----------
    net : TendonNetwork
        Must have second derivatives (pulley or SymPy networks, or callables with ``hessian``).
    theta : array-like, shape (..., n)
    e : array-like, shape (..., p)
    stiffness : array-like, shape (p,), optional
    """
    net = _as_net(net)
    k = _stiffness(net, stiffness)
    t = _theta(net, theta)
    P = _P(net, t)
    f = elastic_tensions(net, t, e, k)
    H = _hessians(net, t)
    return np.einsum("...ji,i,...ki->...jk", P, k, P) - np.einsum("...i,...ijk->...jk", f, H)


class ElasticEquilibrium(NamedTuple):
    """A rest posture of a finger with elastic tendons, from :func:`elastic_equilibrium`."""

    theta: FloatArray
    """(n,) the equilibrium posture."""
    tensions: FloatArray
    """(p,) the tendon tensions there, K(e + h(0) − h(θ))."""
    stiffness: FloatArray
    """(n, n) the total joint stiffness −∂(P f + τ_ext − G)/∂θ: the network's plus gravity's."""
    is_stable: bool
    """Whether the stiffness is positive definite (an isolated minimum of the potential energy)."""
    taut: bool
    """Whether every tension is positive (the linear elastic model assumes taut tendons)."""
    iterations: int
    residual: float
    """``max |P f + τ_ext − G(θ)|``, N·m."""


def elastic_equilibrium(
    net: TendonNetwork,
    e: ArrayLike,
    stiffness: ArrayLike | None = None,
    *,
    chain: Chain | None = None,
    tau_ext: ArrayLike | None = None,
    theta0: ArrayLike | None = None,
    tol: float = 1e-12,
    max_iter: int = 100,
) -> ElasticEquilibrium:
    r"""The rest posture of a finger with commanded extensions *e* (MLS §6.4.2): solves

    .. math:: Q(\theta) e - S(\theta) + \tau_{ext} = P(\theta) K (e + h(0) - h(\theta)) + \tau_{ext} = G(\theta),

    with *G* the gravity torques of ``chain`` (zero without one), by Newton's method with a backtracking line
    search. The Newton matrix is the total stiffness, :func:`joint_stiffness` plus :math:`\partial G/\partial\theta`
    by central differences (that only affects the convergence rate, not the root); networks without Hessians use
    central differences of the whole residual.

    Parameters
    ----------
    net : TendonNetwork
    e : array-like, shape (p,)
    stiffness : array-like, shape (p,), optional
    chain : Chain, optional
        For gravity (and must match ``net``).
    tau_ext : array-like, shape (n,), optional
        Other joint torques applied (N·m).
    theta0 : array-like, shape (n,), optional
        Starting posture, default 0.
    tol : float
        Stop when the torque residual is below ``tol`` times the size of the torques involved.
    max_iter : int

    Raises
    ------
    SolverError
        If Newton's method does not converge.
    """
    net = _as_net(net)
    n, p = net.n_joints, net.n_tendons
    k = _stiffness(net, stiffness)
    ee = as_array(e, "e", (p,), batch=False)
    check_finite(ee, "e")
    if chain is not None:
        chain, net = _check_pair(chain, net)
    text = np.zeros(n) if tau_ext is None else as_array(tau_ext, "tau_ext", (n,), batch=False)
    th = np.zeros(n) if theta0 is None else as_array(theta0, "theta0", (n,), batch=False).copy()
    _theta(net, th, "theta0")
    rest = _RestProblem(net, k, ee, _h0(net), text, chain)
    th, f, P, r, it = _newton(rest, th, tol, max_iter)
    Kt = rest.stiffness(th, f, P)
    Ks = 0.5 * (Kt + Kt.T)
    return ElasticEquilibrium(
        theta=th,
        tensions=f,
        stiffness=Ks,
        is_stable=bool(np.linalg.eigvalsh(Ks).min() > 0),
        taut=bool(np.all(f > 0)),
        iterations=it - 1,
        residual=float(np.abs(r).max()),
    )


@dataclass(frozen=True)
class _RestProblem:
    """The residual r(θ) = P f + τ_ext − G(θ) of :func:`elastic_equilibrium`, f = K(e + h(0) − h(θ)), and the
    total stiffness −∂r/∂θ."""

    net: TendonNetwork
    k: FloatArray
    e: FloatArray
    h0: FloatArray
    tau_ext: FloatArray
    chain: Chain | None

    def in_domain(self, t: FloatArray) -> bool:
        return self.net.domain_fn is None or bool(np.all(self.net.domain_fn(t)))

    def parts(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """f, P and r at θ."""
        net = self.net
        n, p = net.n_joints, net.n_tendons
        f = self.k * (self.e + self.h0 - _eval(net, net.h_fn, t, (p,), "h(theta)"))
        P = np.swapaxes(_eval(net, net.jacobian_fn, t, (p, n), "jacobian(theta)"), -1, -2)
        G = gravity_forces(self.chain, t) if self.chain is not None else np.zeros(n)
        return f, P, P @ f + self.tau_ext - G

    def stiffness(self, t: FloatArray, f: FloatArray, P: FloatArray) -> FloatArray:
        """:func:`joint_stiffness` plus ∂G/∂θ by central differences; networks without Hessians: central
        differences of the whole residual (one-sided at the domain's boundary)."""
        net, n, eps = self.net, self.net.n_joints, 1e-6
        if net.hessian_fn is not None:
            Kt = (P * self.k) @ P.T - np.einsum("i,ijk->jk", f, _hessians(net, t))
            if self.chain is not None:
                dG = np.empty((n, n))
                for j in range(n):
                    d = np.zeros(n)
                    d[j] = eps
                    dG[:, j] = (gravity_forces(self.chain, t + d) - gravity_forces(self.chain, t - d)) / (2 * eps)
                Kt = Kt + dG
            return Kt
        Kt = np.empty((n, n))
        for j in range(n):
            d = np.zeros(n)
            d[j] = eps
            lo_t = t - d if self.in_domain(t - d) else t
            hi_t = t + d if self.in_domain(t + d) else t
            Kt[:, j] = -(self.parts(hi_t)[2] - self.parts(lo_t)[2]) / float(hi_t[j] - lo_t[j])
        return Kt


def _newton(
    rest: _RestProblem, th: FloatArray, tol: float, max_iter: int
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, int]:
    """Newton's method with a backtracking line search on r(θ) = 0 from θ: the root θ, f, P and r there, and the
    iteration count (one more than the Newton steps taken)."""
    f, P, r = rest.parts(th)
    it = 0
    for it in range(1, max_iter + 1):  # noqa: B007 (it is reported after the loop)
        scale = 1.0 + float(np.abs(P @ f).max(initial=0.0)) + float(np.abs(rest.tau_ext).max(initial=0.0))
        if float(np.abs(r).max()) <= tol * scale:
            break
        Kt = rest.stiffness(th, f, P)
        try:
            step = np.linalg.solve(Kt, r)
        except np.linalg.LinAlgError as exc:
            raise SolverError("elastic_equilibrium: the joint stiffness is singular at an iterate") from exc
        lam, nr = 1.0, float(np.linalg.norm(r))
        while lam > 1e-8:
            cand = th + lam * step
            if rest.in_domain(cand):
                fc, Pc, rc = rest.parts(cand)
                if float(np.linalg.norm(rc)) < nr or lam < 1e-6:
                    th, f, P, r = cand, fc, Pc, rc
                    break
            lam *= 0.5
        else:
            raise SolverError("elastic_equilibrium: the line search failed (the iterate left the routing's domain?)")
    else:
        raise SolverError(
            f"elastic_equilibrium: Newton's method did not converge in {max_iter} iterations "
            f"(residual {float(np.abs(r).max()):.3g} N m)"
        )
    return th, f, P, r, it


def elastic_extensions(
    net: TendonNetwork,
    theta: ArrayLike,
    tau: ArrayLike,
    stiffness: ArrayLike | None = None,
    f_min: ArrayLike = 0.0,
    *,
    f_max: ArrayLike | None = None,
    method: str = "internal",
) -> FloatArray:
    r"""Commanded extensions of elastic tendons that produce the joint torques τ with every tendon taut (MLS §6.4.3).

    Solves :math:`P K (e + h(0) - h(\theta)) = \tau` with tensions :math:`f = K(e + h(0) - h(\theta)) \ge f_{min}`;
    in the dynamics :math:`M\ddot\theta + C\dot\theta + N + S(\theta) = Q e` this makes the right-hand side
    :math:`Q e = \tau + S(\theta)`, so that :math:`M\ddot\theta + C\dot\theta + N = \tau`.

    - ``method="internal"`` (default, MLS's form): :math:`e = (PK)^+(\tau + S(\theta)) + \alpha e_N` with
      :math:`e_N = K^{-1} f_N` (so :math:`PK e_N = 0`, :math:`e_N > 0`) and α the smallest value that keeps every
      tension at least :math:`f_{min}` (MLS suggests "a very large" :math:`e_N`; the smallest is the least
      internal load). MLS writes :math:`e = (PK)^+\tau + e_N` with τ the torque :math:`Qe` on the right of the
      dynamics, which is our :math:`\tau + S(\theta)`.
    - ``method="min_norm"`` / ``"min_max"``: the tensions of :func:`tendon_tensions`, then
      :math:`e = K^{-1} f - h(0) + h(\theta)`.

    Parameters
    ----------
    net : TendonNetwork
    theta : array-like, shape (..., n)
    tau : array-like, shape (..., n)
    stiffness : array-like, shape (p,), optional
    f_min, f_max
        As for :func:`tendon_tensions`.
    method : {"internal", "min_norm", "min_max"}

    Returns
    -------
    ndarray, shape (..., p)
    """
    net = _as_net(net)
    if method not in TENSION_METHODS:
        raise InputError(f"method: expected one of {TENSION_METHODS}, got {method!r}")
    k = _stiffness(net, stiffness)
    t = _theta(net, theta)
    h = tendon_extensions(net, t)
    h0 = _h0(net)
    if method != "internal":
        f = tendon_tensions(net, t, tau, f_min, f_max=f_max, method=method)
        return f / k - h0 + h
    n, p = net.n_joints, net.n_tendons
    tq = as_array(tau, "tau", (n,))
    check_finite(tq, "tau")
    lo, hi = tension_bounds(f_min, f_max, p)
    P = _P(net, t)
    batch = np.broadcast_shapes(t.shape[:-1], tq.shape[:-1])
    B = math.prod(batch)
    Pb = np.broadcast_to(P, batch + (n, p)).reshape(B, n, p)
    Qb = Pb * k
    hb = np.broadcast_to(h, batch + (p,)).reshape(B, p)
    rhs = np.broadcast_to(tq, batch + (n,)).reshape(B, n) + np.einsum("bji,bi->bj", Qb, hb - h0)
    e1, okq = _pinv_apply(Qb, rhs)
    fN, okN = _fast_internal_tension(net, Pb)
    for bb in np.flatnonzero(~(okq & okN)):
        b = int(bb)
        index = _batch_index(b, batch)
        fN[b] = _one(Pb[b], np.zeros(n), np.ones(p), np.full(p, np.inf), "internal", index)
        e1[b] = np.linalg.pinv(Qb[b]) @ rhs[b]
    f1 = k * (e1 + h0 - hb)
    alpha = np.max((lo - f1) / fN, axis=-1)
    f = f1 + alpha[:, None] * fN
    bad = np.any(f > hi + _KKT * np.abs(f).max(axis=-1, keepdims=True), axis=-1)
    if bad.any():
        b = int(np.flatnonzero(bad)[0])
        index = _batch_index(b, batch)
        _ldp_min_norm(Pb[b], rhs[b] - np.einsum("ji,i->j", Qb[b], hb[b] - h0), lo, hi, index)
        raise InfeasibleError(
            f"elastic_extensions: the (PK)+ (tau + S) + alpha e_N form exceeds f_max{_where(index)}; tensions "
            "within the bounds exist: use method='min_max' or 'min_norm'"
        )
    e = e1 + alpha[:, None] * (fN / k)
    return e.reshape(batch + (p,))

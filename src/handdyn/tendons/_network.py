r"""Tendon actuation (MLS §6.4): extension functions, the coupling matrix, elastic tendons, force-closure tendon
networks and tension distribution.

A :class:`TendonNetwork` holds the extension functions :math:`h(\theta)\in\mathbb R^p` of *p* tendons routed over
the *n* joints of a finger (MLS §6.4.1), from pulley radii (:meth:`TendonNetwork.from_pulleys`), from SymPy
expressions whose derivatives are taken exactly (:meth:`TendonNetwork.from_sympy`) or from NumPy callables with
their Jacobian (:meth:`TendonNetwork.from_callables`). Everything is a pure function of (network, state),
broadcasting over leading batch axes: ``theta`` (..., n) gives ``P`` (..., n, p).

Sign convention
---------------
:math:`h_i(\theta)` is the *extension* of tendon *i* in MLS's sense: the displacement of its actuator end, counted
positive in the direction the actuator pulls, i.e. the length of tendon drawn out of the finger towards the
actuator. A joint motion that shortens the tendon's path through the finger increases :math:`h_i`. Tensions are
pulls, :math:`f_i \ge 0`. The power the actuators put into the tendons is :math:`f\cdot\dot e` with
:math:`\dot e = \frac{\partial h}{\partial\theta}\dot\theta = P^T\dot\theta`; inelastic, massless tendons pass it on
to the joints, :math:`\tau\cdot\dot\theta = f\cdot\dot e` for every :math:`\dot\theta`, hence

.. math:: \tau = P(\theta) f, \qquad P(\theta) = \frac{\partial h^T}{\partial\theta}(\theta)\ (n\times p),

exactly as MLS writes it: a pulling tendon drives its joints in the direction that draws it in. The same convention
makes MLS's elastic law :math:`f = K(e + h(0) - h(\theta))` the stretch of the series spring: *e* is how far the
actuator has pulled its end of the spring in, :math:`h(\theta) - h(0)` how far the mechanism has drawn the tendon
end in. In terms of the routed length :math:`L_i(\theta)` of the tendon through the finger (MuJoCo's
``ten_length``), :math:`h_i = c_i - L_i`: MuJoCo's ``ten_J`` is :math:`\partial L/\partial\theta = -P^T`, and a
pulling tension :math:`f_i` is the MuJoCo tendon force :math:`-f_i` (MuJoCo counts tendon forces positive when
they lengthen the tendon), whose joint torque ``ten_J^T (-f)`` is :math:`P f`. The tests check all three statements
on MuJoCo models. The pulley builder :meth:`TendonNetwork.from_pulleys` takes signed radii in this convention:
:math:`h_i = l_i + \sum_j r_{ij}\theta_j`, and :math:`r_{ij} > 0` means that tendon *i* pulls joint *j* towards
positive :math:`\theta_j`.

Force closure and tensions (MLS §6.4.3)
---------------------------------------
A network is force-closure at θ if every joint torque is produced by strictly positive tensions; equivalently *P* is
surjective and some :math:`f_N > 0` has :math:`P f_N = 0`. :func:`tendon_force_closure` decides it by a linear
program and returns the certificate either way (an internal tension, or a joint torque direction no pulling
tensions can produce). :func:`tendon_tensions` distributes a wanted torque over the tendons with
:math:`f \ge f_{min}` (and optionally :math:`f \le f_{max}`): the minimum-norm solution (a QP), the
minimum-maximum solution (an LP, ties broken by the minimum norm) or MLS's :math:`P^+\tau + f_N` form; it uses
closed forms and small vectorised active-set enumerations that exploit the block structure of the routing, with an
exact generic solver (Lawson–Hanson NNLS for the QP, HiGHS for the LP) as the fallback (all in the private
module ``handdyn._tension_solvers``), and raises :class:`~handdyn.errors.InfeasibleError` with the violating torque
direction when no tensions exist.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array, check_finite
from ..chains import Chain, as_chain, forward_dynamics, gravity_forces
from ..errors import InfeasibleError, InputError, ShapeError, SolverError
from ._tension_solvers import (
    _KKT,
    _TINY,
    _constant_groups,
    _distribute,
    _fast_min_norm,
    _Group,
    _groups_of,
    _ldp_min_norm,
    _linprog,
    _one,
    _pinv_apply,
    _where,
)

__all__ = [
    "ElasticEquilibrium",
    "TendonFinger",
    "TendonForceClosure",
    "TendonNetwork",
    "classify_tendon_network",
    "coupling_matrix",
    "coupling_matrix_derivative",
    "elastic_coupling_matrix",
    "elastic_equilibrium",
    "elastic_extensions",
    "elastic_forward_dynamics",
    "elastic_tensions",
    "fewest_tendons",
    "joint_stiffness",
    "n_plus_one_network",
    "tendon_extensions",
    "tendon_force_closure",
    "tendon_forward_dynamics",
    "tendon_stiffness_torque",
    "tendon_tensions",
    "tendon_torques",
    "tendon_velocities",
    "two_n_network",
]

ThetaFn = Callable[[FloatArray], ArrayLike]


# ----------------------------------------------------------------------------------------------------------------
# The model
# ----------------------------------------------------------------------------------------------------------------


def _readonly(a: ArrayLike, dtype: Any = np.float64) -> np.ndarray:
    out = np.array(a, dtype=dtype)
    out.setflags(write=False)
    return out


def _check_stiffness(k: ArrayLike, p: int, name: str = "stiffness") -> FloatArray:
    kk = as_array(k, name, (p,), batch=False)
    if not np.all(np.isfinite(kk)) or np.any(kk <= 0):
        raise InputError(f"{name}: expected positive tendon stiffnesses k_i > 0 (N/m), got {kk}")
    return kk


@dataclass(frozen=True, eq=False, init=False)
class TendonNetwork:
    r"""The routing of *p* tendons over the *n* joints of a finger: extension functions h(θ) (MLS §6.4.1).

    The general constructor takes NumPy callables (also available as :meth:`from_callables`); the builders
    :meth:`from_pulleys` and :meth:`from_sympy` cover pulley routings and nonlinear routings written symbolically.
    See the module docstring for the sign convention (h is the actuator-end displacement, τ = P f with pulling
    tensions f ≥ 0).

    Parameters
    ----------
    h : callable
        ``h(theta)`` with ``theta`` of shape (..., n) returns the extensions, shape (..., p), in metres.
    jacobian : callable
        ``jacobian(theta)`` returns :math:`\partial h/\partial\theta`, shape (..., p, n) (row *i* is the gradient of
        :math:`h_i`), so that :math:`P = \partial h^T/\partial\theta` is its transpose.
    n_joints, n_tendons : int
    hessian : callable, optional
        ``hessian(theta)`` returns :math:`\partial^2 h_i/\partial\theta_j\partial\theta_k`, shape (..., p, n, n). Needed
        by :func:`coupling_matrix_derivative` and :func:`joint_stiffness` (the :math:`\partial P/\partial\theta`
        term of nonlinear routings); pulley and SymPy networks have it exactly.
    domain : callable, optional
        ``domain(theta)`` returns a boolean array of shape (...,): where the routing (and so h) is valid. Every
        function that takes ``theta`` checks it and raises :class:`~handdyn.errors.InputError` outside.
    domain_text : str
        How the domain reads, for error messages (``"theta_1 >= 0"``).
    tendon_names : sequence of str, optional
    stiffness : array-like, shape (p,), optional
        Tendon stiffnesses :math:`k_i > 0` (N/m) of elastic tendons (MLS §6.4.2); the elastic functions use them
        when they are not passed explicitly.
    pattern : array-like of bool, shape (n, p), optional
        Structural non-zeros of P (``pattern[j, i]``: tendon *i* acts on joint *j*). The tension solvers split the
        network into independent blocks along it. Default: dense.
    name : str

    Examples
    --------
    The "N+1" network of a two-joint finger: tendon 1 flexes joint 1, tendon 2 joint 2, tendon 3 extends both.

    >>> import handdyn as hd
    >>> net = hd.TendonNetwork.from_pulleys([[0.01, 0.0], [0.0, 0.008], [-0.01, -0.008]], [0.1, 0.1, 0.1])
    >>> net.n_joints, net.n_tendons
    (2, 3)
    >>> hd.coupling_matrix(net, [0.3, 0.2])
    array([[ 0.01 ,  0.   , -0.01 ],
           [ 0.   ,  0.008, -0.008]])
    """

    n_joints: int
    n_tendons: int
    h_fn: ThetaFn = field(repr=False)
    jacobian_fn: ThetaFn = field(repr=False)
    hessian_fn: ThetaFn | None = field(repr=False)
    domain_fn: Callable[[FloatArray], ArrayLike] | None = field(repr=False)
    domain_text: str
    tendon_names: tuple[str, ...]
    stiffness: FloatArray | None
    pattern: np.ndarray = field(repr=False)
    name: str
    radii: FloatArray | None = field(repr=False)
    lengths: FloatArray | None = field(repr=False)
    expressions: tuple[Any, ...] | None = field(repr=False)
    _groups: tuple[_Group, ...] = field(repr=False)

    def __init__(
        self,
        h: ThetaFn,
        jacobian: ThetaFn,
        n_joints: int,
        n_tendons: int,
        *,
        hessian: ThetaFn | None = None,
        domain: Callable[[FloatArray], ArrayLike] | None = None,
        domain_text: str = "",
        tendon_names: Sequence[str] = (),
        stiffness: ArrayLike | None = None,
        pattern: ArrayLike | None = None,
        name: str = "",
    ) -> None:
        for nm, v in (("n_joints", n_joints), ("n_tendons", n_tendons)):
            if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < 1:
                raise InputError(f"{nm}: expected a positive integer, got {v!r}")
        n, p = int(n_joints), int(n_tendons)
        for nm, fn in (("h", h), ("jacobian", jacobian), ("hessian", hessian), ("domain", domain)):
            if fn is not None and not callable(fn):
                raise InputError(f"{nm}: expected a callable of theta, got {type(fn).__name__}")
        names = tuple(str(s) for s in tendon_names) or tuple(f"tendon_{i + 1}" for i in range(p))
        if len(names) != p:
            raise InputError(f"tendon_names: expected {p} names, got {len(names)}")
        if pattern is None:
            pat = np.ones((n, p), dtype=bool)
        else:
            pat = np.asarray(pattern, dtype=bool)
            if pat.shape != (n, p):
                raise ShapeError(f"pattern: expected shape ({n}, {p}), got {pat.shape}")
        pat = _readonly(pat, bool)
        k = None if stiffness is None else _readonly(_check_stiffness(stiffness, p))
        s = object.__setattr__
        s(self, "n_joints", n)
        s(self, "n_tendons", p)
        s(self, "h_fn", h)
        s(self, "jacobian_fn", jacobian)
        s(self, "hessian_fn", hessian)
        s(self, "domain_fn", domain)
        s(self, "domain_text", str(domain_text) or ("(no domain given)" if domain is not None else "all theta"))
        s(self, "tendon_names", names)
        s(self, "stiffness", k)
        s(self, "pattern", pat)
        s(self, "name", str(name))
        s(self, "radii", None)
        s(self, "lengths", None)
        s(self, "expressions", None)
        s(self, "_groups", _groups_of(pat))
        # Probe the callables once at theta = 0 (when it is in the domain): wrong output shapes fail here, early.
        zero = np.zeros(n)
        if domain is None or bool(np.all(domain(zero))):
            for fn, tail, what in ((h, (p,), "h"), (jacobian, (p, n), "jacobian"), (hessian, (p, n, n), "hessian")):
                if fn is not None:
                    try:
                        _eval(self, fn, zero, tail, f"{what}(theta)")
                    except ShapeError:
                        raise
                    except InputError:  # not finite at 0 (a singular point of the routing): only shapes matter
                        pass

    # -- builders --------------------------------------------------------------------------------------------------

    @classmethod
    def from_callables(
        cls, h: ThetaFn, jacobian: ThetaFn, n_joints: int, n_tendons: int, **kwargs: Any
    ) -> TendonNetwork:
        """A network from NumPy callables h(θ), ∂h/∂θ(θ) and optionally the Hessians (same as the constructor)."""
        return cls(h, jacobian, n_joints, n_tendons, **kwargs)

    @classmethod
    def from_pulleys(
        cls,
        radii: ArrayLike,
        lengths: ArrayLike | None = None,
        *,
        tendon_names: Sequence[str] = (),
        stiffness: ArrayLike | None = None,
        name: str = "pulleys",
    ) -> TendonNetwork:
        r"""A pulley routing, :math:`h_i(\theta) = l_i + \sum_j r_{ij}\theta_j` (MLS §6.4.1).

        Parameters
        ----------
        radii : array-like, shape (p, n)
            Signed pulley radii :math:`r_{ij}` (m): tendon *i* wraps the pulley of joint *j*; :math:`r_{ij} > 0` when
            it pulls joint *j* towards positive :math:`\theta_j` (its extension grows with :math:`\theta_j`), 0 when
            it does not cross joint *j*.
        lengths : array-like, shape (p,), optional
            Nominal extensions :math:`l_i = h_i(0)`; default 0.
        tendon_names, stiffness, name
            As for :class:`TendonNetwork`.

        Returns
        -------
        TendonNetwork
            With the constant coupling matrix :math:`P = r^T` (attribute ``radii``) and zero Hessians.
        """
        R = as_array(radii, "radii", (None, None), batch=False)
        check_finite(R, "radii")
        p, n = R.shape
        if p == 0 or n == 0:
            raise ShapeError(f"radii: expected shape (p, n) with p, n >= 1, got {R.shape}")
        l = np.zeros(p) if lengths is None else as_array(lengths, "lengths", (p,), batch=False)
        check_finite(l, "lengths")
        R = _readonly(R)
        l = _readonly(l)
        Rt = _readonly(R.T)
        zeros_h = np.zeros((p, n, n))
        zeros_h.setflags(write=False)

        def h(t: FloatArray) -> FloatArray:
            return l + t @ Rt

        def jac(t: FloatArray) -> FloatArray:
            return np.broadcast_to(R, t.shape[:-1] + (p, n))

        def hess(t: FloatArray) -> FloatArray:
            return np.broadcast_to(zeros_h, t.shape[:-1] + (p, n, n))

        net = cls(
            h, jac, n, p, hessian=hess, tendon_names=tendon_names, stiffness=stiffness, pattern=Rt != 0, name=name
        )
        object.__setattr__(net, "radii", R)
        object.__setattr__(net, "lengths", l)
        object.__setattr__(net, "_groups", _constant_groups(net._groups, Rt))
        return net

    @classmethod
    def from_sympy(
        cls,
        h_exprs: Any,
        theta_symbols: Sequence[Any],
        params: Mapping[Any, float] | None = None,
        *,
        domain: Any = None,
        tendon_names: Sequence[str] = (),
        stiffness: ArrayLike | None = None,
        name: str = "sympy",
    ) -> TendonNetwork:
        r"""A network from SymPy expressions :math:`h_i(\theta)`; P and the Hessians are differentiated exactly.

        Parameters
        ----------
        h_exprs : sequence of sympy expressions, or a sympy Matrix
            The *p* extension functions.
        theta_symbols : sequence of sympy Symbols
            The *n* joint variables, in joint order.
        params : mapping, optional
            Values of the other symbols (keys are Symbols or their names), e.g. ``{a: 0.006, "b": 0.01}``.
        domain : sympy relational, or a sequence of them, optional
            Where the routing is valid, e.g. ``theta1 >= 0`` for the off-axis tendon of MLS §6.4.1; may use the
            parameters. Checked by every function that takes ``theta``.
        tendon_names, stiffness, name
            As for :class:`TendonNetwork`.

        Examples
        --------
        >>> import sympy as sp
        >>> import handdyn as hd
        >>> t, a, b, l = sp.symbols("theta a b l")
        >>> h = l + 2 * sp.sqrt(a**2 + b**2) * sp.cos(sp.atan(a / b) + t / 2) - 2 * b
        >>> net = hd.TendonNetwork.from_sympy([h], [t], {a: 0.006, b: 0.01, l: 0.1}, domain=t >= 0)
        >>> float(hd.coupling_matrix(net, [0.0])[0, 0])  # the moment arm at theta = 0 is -a
        -0.006
        """
        import sympy as sp

        th = tuple(theta_symbols)
        if not th or not all(isinstance(s, sp.Symbol) for s in th):
            raise InputError(f"theta_symbols: expected a sequence of sympy Symbols, got {theta_symbols!r}")
        if isinstance(h_exprs, sp.MatrixBase):
            exprs = list(h_exprs)
        else:
            try:
                exprs = [sp.sympify(e) for e in h_exprs]
            except (TypeError, sp.SympifyError) as exc:
                raise InputError(f"h_exprs: expected a sequence of sympy expressions, got {h_exprs!r}") from exc
        if not exprs:
            raise InputError("h_exprs: expected at least one extension function")
        free_all: set[Any] = set().union(*(e.free_symbols for e in exprs))
        subs: dict[Any, float] = {}
        for key, val in (params or {}).items():
            if isinstance(key, str):
                matches = [s for s in free_all if s.name == key]
                key = matches[0] if matches else sp.Symbol(key)
            subs[key] = float(val)
        exprs = [e.subs(subs) for e in exprs]
        missing = sorted(str(s) for s in set().union(*(e.free_symbols for e in exprs)) - set(th))
        if missing:
            raise InputError(f"h_exprs: symbols {missing} are neither joint variables nor given in params")
        n, p = len(th), len(exprs)
        J = [[sp.diff(e, t) for t in th] for e in exprs]
        H = [[[sp.diff(J[i][j], t) for t in th] for j in range(n)] for i in range(p)]
        pattern = np.array([[J[i][j] != 0 for i in range(p)] for j in range(n)], dtype=bool)
        h_fn = _lambdify(th, exprs, (p,))
        j_fn = _lambdify(th, [J[i][j] for i in range(p) for j in range(n)], (p, n))
        h2_fn = _lambdify(th, [H[i][j][k] for i in range(p) for j in range(n) for k in range(n)], (p, n, n))
        dom_fn = None
        dom_text = ""
        if domain is not None:
            rels = list(domain) if isinstance(domain, list | tuple) else [domain]
            rels = [sp.sympify(r).subs(subs) for r in rels]
            extra = sorted(str(s) for s in set().union(*(r.free_symbols for r in rels)) - set(th))
            if extra:
                raise InputError(f"domain: symbols {extra} are neither joint variables nor given in params")
            cond = sp.And(*rels)
            if cond is sp.false:
                raise InputError(f"domain: {rels} is empty")
            dom_text = " and ".join(str(r) for r in rels)
            box = _box_domain(rels, th)
            if box is not None:
                b_lo, b_hi = box

                def dom_fn(t: FloatArray) -> np.ndarray:
                    return np.asarray(((t >= b_lo) & (t <= b_hi)).all(axis=-1))

            elif cond is not sp.true:
                f_dom = sp.lambdify(th, cond, modules="numpy")

                def dom_fn(t: FloatArray) -> np.ndarray:
                    return np.broadcast_to(np.asarray(f_dom(*(t[..., j] for j in range(n))), dtype=bool), t.shape[:-1])

        net = cls(
            h_fn,
            j_fn,
            n,
            p,
            hessian=h2_fn,
            domain=dom_fn,
            domain_text=dom_text,
            tendon_names=tendon_names,
            stiffness=stiffness,
            pattern=pattern,
            name=name,
        )
        object.__setattr__(net, "expressions", tuple(exprs))
        return net

    # -- small helpers -----------------------------------------------------------------------------------------------

    @property
    def is_linear(self) -> bool:
        """Whether P is constant (a pulley routing built by :meth:`from_pulleys`)."""
        return self.radii is not None

    def with_stiffness(self, stiffness: ArrayLike) -> TendonNetwork:
        """The same routing with elastic tendons of stiffnesses :math:`k_i > 0` (N/m), shape (p,)."""
        out = copy.copy(self)
        object.__setattr__(out, "stiffness", _readonly(_check_stiffness(stiffness, self.n_tendons)))
        return out

    def __repr__(self) -> str:
        kind = "pulleys" if self.is_linear else ("sympy" if self.expressions is not None else "callables")
        el = "" if self.stiffness is None else ", elastic"
        return f"TendonNetwork({self.name!r}, n_joints={self.n_joints}, n_tendons={self.n_tendons}, {kind}{el})"


def _box_domain(rels: list[Any], th: tuple[Any, ...]) -> tuple[FloatArray, FloatArray] | None:
    """Bounds lo <= theta <= hi when every relation is a bound on one joint variable (theta_j >= c, c < theta_j,
    ...), else None. A strict bound c < theta is the bound nextafter(c, +inf) <= theta, exactly."""
    import sympy as sp

    lo, hi = np.full(len(th), -np.inf), np.full(len(th), np.inf)
    for r in rels:
        if not isinstance(r, sp.core.relational.Relational) or isinstance(r, sp.Eq | sp.Ne):
            return None
        lhs, rhs, op = r.lhs, r.rhs, r.rel_op
        if lhs in th and rhs.is_number:
            sym, c, upper = lhs, float(rhs), op in ("<", "<=")
        elif rhs in th and lhs.is_number:
            sym, c, upper = rhs, float(lhs), op in (">", ">=")
        else:
            return None
        j = th.index(sym)
        if upper:
            hi[j] = min(hi[j], np.nextafter(c, -np.inf) if op in ("<", ">") else c)
        else:
            lo[j] = max(lo[j], np.nextafter(c, np.inf) if op in ("<", ">") else c)
    return lo, hi


def _lambdify(th: tuple[Any, ...], exprs: list[Any], tail: tuple[int, ...]) -> ThetaFn:
    """A NumPy function of theta (..., n) -> (..., *tail) from a flat list of expressions; structurally zero
    entries (most of a Hessian) are not evaluated, constant entries are filled in without a call."""
    import sympy as sp

    n = len(th)
    var = [k for k, e in enumerate(exprs) if e.free_symbols]
    const = np.array([0.0 if e.free_symbols else float(e) for e in exprs])
    f = sp.lambdify(th, [exprs[k] for k in var], modules="numpy", cse=True) if var else None
    var_idx = np.array(var, dtype=np.intp)

    def fn(t: FloatArray) -> FloatArray:
        shape = t.shape[:-1]
        out = np.empty(shape + (len(exprs),))
        out[...] = const
        if f is not None:
            vals = f(*(t[..., j] for j in range(n)))
            if len(var) <= 16:
                for k, v in zip(var, vals):
                    out[..., k] = v
            else:
                out[..., var_idx] = np.stack(np.broadcast_arrays(*vals, t[..., 0]), axis=-1)[..., :-1]
        return out.reshape(shape + tail)

    return fn


@dataclass(frozen=True, eq=False)
class TendonFinger:
    """A tendon-driven finger: an open chain (its dynamics M, C, N) and the tendon network that actuates it.

    Parameters
    ----------
    chain : Chain
    network : TendonNetwork
        With ``network.n_joints == chain.n``.
    name : str
    """

    chain: Chain
    network: TendonNetwork
    name: str = ""

    def __post_init__(self) -> None:
        as_chain(self.chain)
        _as_net(self.network)
        if self.chain.n != self.network.n_joints:
            raise InputError(
                f"network: expected a tendon network on the chain's {self.chain.n} joints, got "
                f"{self.network.n_joints} joints"
            )


def _as_net(obj: Any, name: str = "net") -> TendonNetwork:
    if not isinstance(obj, TendonNetwork):
        raise InputError(f"{name}: expected a handdyn.TendonNetwork, got {type(obj).__name__}")
    return obj


def _eval(net: TendonNetwork, fn: ThetaFn, t: FloatArray, tail: tuple[int, ...], what: str) -> FloatArray:
    with np.errstate(all="ignore"):
        out = np.asarray(fn(t), dtype=np.float64)
    want = t.shape[:-1] + tail
    if out.shape != want:
        try:
            out = np.broadcast_to(out, want)
        except ValueError as exc:
            raise ShapeError(
                f"{what} of tendon network {net.name!r}: the callable returned shape {out.shape}, expected {want}"
            ) from exc
    if not np.all(np.isfinite(out)):
        raise InputError(
            f"theta: {what} of tendon network {net.name!r} is not finite: theta is outside the domain of its routing "
            f"({net.domain_text})"
        )
    return out


def _theta(net: TendonNetwork, theta: ArrayLike, name: str = "theta") -> FloatArray:
    t = as_array(theta, name, (net.n_joints,))
    check_finite(t, name)
    if net.domain_fn is not None:
        ok = np.asarray(net.domain_fn(t), dtype=bool)
        if not ok.all():
            ok = np.broadcast_to(ok, t.shape[:-1])
            idx = tuple(int(i) for i in np.argwhere(~ok)[0])
            where = f" at batch index {idx}" if idx else ""
            raise InputError(
                f"{name}: outside the domain of tendon network {net.name!r} ({net.domain_text}); got theta = "
                f"{np.array2string(t[idx], precision=6)}{where}"
            )
    return t


def _need_theta(net: TendonNetwork, theta: ArrayLike | None) -> FloatArray | None:
    if theta is None:
        if not net.is_linear:
            raise InputError(
                f"theta: required, the coupling matrix of tendon network {net.name!r} depends on the posture"
            )
        return None
    return _theta(net, theta)


# ----------------------------------------------------------------------------------------------------------------
# Kinematics and statics of inelastic tendons (MLS §6.4.1)
# ----------------------------------------------------------------------------------------------------------------


def tendon_extensions(net: TendonNetwork, theta: ArrayLike) -> FloatArray:
    r"""The tendon extensions :math:`e = h(\theta)`, shape (..., p), metres (actuator-end displacements).

    Parameters
    ----------
    net : TendonNetwork
    theta : array-like, shape (..., n)

    Raises
    ------
    InputError
        If θ is outside the domain of the routing.
    """
    net = _as_net(net)
    return np.array(_h(net, _theta(net, theta)))


def coupling_matrix(net: TendonNetwork, theta: ArrayLike | None) -> FloatArray:
    r"""The coupling matrix :math:`P(\theta) = \partial h^T/\partial\theta`, shape (..., n, p) (MLS §6.4.1).

    Joint torques are :math:`\tau = P f` for tendon tensions *f* (pulls, f ≥ 0) and tendon velocities
    :math:`\dot e = P^T\dot\theta`.

    Parameters
    ----------
    net : TendonNetwork
    theta : array-like, shape (..., n), or None
        None only for pulley networks, whose P is constant (then the result has shape (n, p)).

    Returns
    -------
    ndarray, shape (..., n, p)
    """
    net = _as_net(net)
    return np.array(_P(net, _need_theta(net, theta)))


def _P(net: TendonNetwork, t: FloatArray | None) -> FloatArray:
    """P for an already validated θ (a read-only view for pulley networks)."""
    if net.radii is not None:
        P0 = net.radii.T
        return P0 if t is None else np.broadcast_to(P0, t.shape[:-1] + P0.shape)
    assert t is not None
    Jh = _eval(net, net.jacobian_fn, t, (net.n_tendons, net.n_joints), "jacobian(theta)")
    return np.swapaxes(Jh, -1, -2)


def _h(net: TendonNetwork, t: FloatArray) -> FloatArray:
    return _eval(net, net.h_fn, t, (net.n_tendons,), "h(theta)")


def coupling_matrix_derivative(net: TendonNetwork, theta: ArrayLike) -> FloatArray:
    r""":math:`\partial P/\partial\theta`, shape (..., n, p, n): entry [j, i, k] is
    :math:`\partial P_{ji}/\partial\theta_k = \partial^2 h_i/\partial\theta_j\partial\theta_k`.

    Zero for pulley routings. Raises :class:`~handdyn.errors.InputError` for a network built from callables without
    ``hessian``.
    """
    net = _as_net(net)
    t = _theta(net, theta)
    H = _hessians(net, t)  # (..., p, n, n)
    return np.array(np.moveaxis(H, -3, -2))


def _hessians(net: TendonNetwork, t: FloatArray) -> FloatArray:
    if net.hessian_fn is None:
        raise InputError(
            f"net: tendon network {net.name!r} has no second derivatives of h; pass hessian= to TendonNetwork(...) "
            "(pulley and SymPy networks have them exactly)"
        )
    p, n = net.n_tendons, net.n_joints
    return _eval(net, net.hessian_fn, t, (p, n, n), "hessian(theta)")


def tendon_velocities(net: TendonNetwork, theta: ArrayLike, dtheta: ArrayLike) -> FloatArray:
    r"""Tendon velocities :math:`\dot e = P^T(\theta)\dot\theta`, shape (..., p)."""
    P = coupling_matrix(net, theta)
    dt = as_array(dtheta, "dtheta", (net.n_joints,))
    return np.einsum("...ji,...j->...i", P, dt)


def tendon_torques(net: TendonNetwork, theta: ArrayLike | None, f: ArrayLike) -> FloatArray:
    r"""Joint torques :math:`\tau = P(\theta) f` of tendon tensions *f* (N, pulls), shape (..., n), N·m."""
    P = coupling_matrix(net, theta)
    ff = as_array(f, "f", (net.n_tendons,))
    return np.einsum("...ji,...i->...j", P, ff)


def _check_pair(chain: Chain, net: TendonNetwork) -> tuple[Chain, TendonNetwork]:
    if not isinstance(chain, Chain):
        raise InputError(f"chain: expected a handdyn.Chain, got {type(chain).__name__}")
    net = _as_net(net)
    if chain.n != net.n_joints:
        raise InputError(f"net: expected a tendon network on the chain's {chain.n} joints, got {net.n_joints} joints")
    return chain, net


def tendon_forward_dynamics(
    chain: Chain, net: TendonNetwork, theta: ArrayLike, dtheta: ArrayLike, f: ArrayLike
) -> FloatArray:
    r"""Joint accelerations of a finger driven by inelastic tendons (MLS §6.4.1),

    .. math:: M(\theta)\ddot\theta + C(\theta, \dot\theta)\dot\theta + N(\theta, \dot\theta) = P(\theta) f.

    Parameters
    ----------
    chain : Chain
        The finger's links (M, C, N from :mod:`handdyn.dynamics`).
    net : TendonNetwork
    theta, dtheta : array-like, shape (..., n)
    f : array-like, shape (..., p)
        Tendon tensions (N); the model is only physical for f ≥ 0 (tendons cannot push), which is not enforced.

    Returns
    -------
    ndarray, shape (..., n)
    """
    chain, net = _check_pair(chain, net)
    return forward_dynamics(chain, theta, dtheta, tendon_torques(net, theta, f))


# ----------------------------------------------------------------------------------------------------------------
# Elastic tendons (MLS §6.4.2)
# ----------------------------------------------------------------------------------------------------------------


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
    ee = as_array(e, "e", (net.n_tendons,))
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
    """max |P f + τ_ext − G(θ)|, N·m."""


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
    h0 = _h0(net)

    def in_domain(t: FloatArray) -> bool:
        return net.domain_fn is None or bool(np.all(net.domain_fn(t)))

    def parts(t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        f = k * (ee + h0 - _eval(net, net.h_fn, t, (p,), "h(theta)"))
        P = np.swapaxes(_eval(net, net.jacobian_fn, t, (p, n), "jacobian(theta)"), -1, -2)
        G = gravity_forces(chain, t) if chain is not None else np.zeros(n)
        return f, P, P @ f + text - G

    def stiff(t: FloatArray, f: FloatArray, P: FloatArray) -> FloatArray:
        eps = 1e-6
        if net.hessian_fn is not None:
            Kt = (P * k) @ P.T - np.einsum("i,ijk->jk", f, _hessians(net, t))
            if chain is not None:
                dG = np.empty((n, n))
                for j in range(n):
                    d = np.zeros(n)
                    d[j] = eps
                    dG[:, j] = (gravity_forces(chain, t + d) - gravity_forces(chain, t - d)) / (2 * eps)
                Kt = Kt + dG
            return Kt
        Kt = np.empty((n, n))
        for j in range(n):
            d = np.zeros(n)
            d[j] = eps
            lo_t = t - d if in_domain(t - d) else t
            hi_t = t + d if in_domain(t + d) else t
            Kt[:, j] = -(parts(hi_t)[2] - parts(lo_t)[2]) / float(hi_t[j] - lo_t[j])
        return Kt

    f, P, r = parts(th)
    it = 0
    for it in range(1, max_iter + 1):  # noqa: B007 (it is reported after the loop)
        scale = 1.0 + float(np.abs(P @ f).max(initial=0.0)) + float(np.abs(text).max(initial=0.0))
        if float(np.abs(r).max()) <= tol * scale:
            break
        Kt = stiff(th, f, P)
        try:
            step = np.linalg.solve(Kt, r)
        except np.linalg.LinAlgError as exc:
            raise SolverError("elastic_equilibrium: the joint stiffness is singular at an iterate") from exc
        lam, nr = 1.0, float(np.linalg.norm(r))
        while lam > 1e-8:
            cand = th + lam * step
            if in_domain(cand):
                fc, Pc, rc = parts(cand)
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
    Kt = stiff(th, f, P)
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


# ----------------------------------------------------------------------------------------------------------------
# Force-closure tendon networks (MLS §6.4.3)
# ----------------------------------------------------------------------------------------------------------------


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
    # max s  s.t.  Pn f = 0, f_i - s >= 0, sum f = p, f >= 0, s <= 1.
    c = np.zeros(p + 1)
    c[-1] = -1.0
    A_ub = np.hstack([-np.eye(p), np.ones((p, 1))])
    A_eq = np.vstack([np.hstack([Pn, np.zeros((n, 1))]), np.hstack([np.ones((1, p)), np.zeros((1, 1))])])
    b_eq = np.concatenate([np.zeros(n), [float(p)]])
    res = _linprog(c, A_ub=A_ub, b_ub=np.zeros(p), A_eq=A_eq, b_eq=b_eq, bounds=[(0, None)] * p + [(None, 1.0)])
    if res.status not in (0, 2):
        raise SolverError(f"tendon_force_closure: the LP failed: {res.message}")
    margin = float(-res.fun) if res.status == 0 else 0.0  # infeasible: no non-zero f >= 0 with P f = 0
    if margin > 1e-9:
        try:
            fN = _ldp_min_norm(P, np.zeros(n), np.ones(p), np.full(p, np.inf), None)
        except InfeasibleError:  # pragma: no cover - the LP said a positive null vector exists
            fN = res.x[:p] / float(res.x[:p].min())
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
    # Stiemke's alternative: max sum(Pn^T y) s.t. Pn^T y >= 0, sum(Pn^T y) <= 1.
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
    r = _positive(radii, "radii")
    n = r.shape[0]
    c = r if common_radii is None else _positive(common_radii, "common_radii")
    if c.shape != (n,):
        raise ShapeError(f"common_radii: expected shape ({n},), got {c.shape}")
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
    r = _positive(flexor_radii, "flexor_radii")
    n = r.shape[0]
    rx = r if extensor_radii is None else _positive(extensor_radii, "extensor_radii")
    if rx.shape != (n,):
        raise ShapeError(f"extensor_radii: expected shape ({n},), got {rx.shape}")
    R = np.zeros((2 * n, n))
    R[0::2] = np.diag(r)
    R[1::2] = -np.diag(rx)
    names = [nm for j in range(n) for nm in (f"flexor_{j + 1}", f"extensor_{j + 1}")]
    return TendonNetwork.from_pulleys(R, lengths, tendon_names=names, stiffness=stiffness, name=name)


# ----------------------------------------------------------------------------------------------------------------
# Tension distribution (MLS §6.4.3)
# ----------------------------------------------------------------------------------------------------------------

_METHODS = ("min_norm", "min_max", "internal")


def _bounds(f_min: ArrayLike, f_max: ArrayLike | None, p: int) -> tuple[FloatArray, FloatArray]:
    """(f_min, f_max) as arrays of shape (p,); subnormal bounds are zero (the solvers rescale by them)."""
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
    if method not in _METHODS:
        raise InputError(f"method: expected one of {_METHODS}, got {method!r}")
    if solver not in ("auto", "generic"):
        raise InputError(f"solver: expected 'auto' or 'generic', got {solver!r}")
    n, p = net.n_joints, net.n_tendons
    t = _need_theta(net, theta)
    tq = as_array(tau, "tau", (n,))
    atq = np.abs(tq)
    if not (atq <= np.inf).all():
        raise InputError("tau: expected finite values, got NaN or inf")
    if (atq < _TINY).any():
        tq = np.where(atq < _TINY, 0.0, tq)  # subnormal torques are zero (the solvers rescale by them)
    lo, hi = _bounds(f_min, f_max, p)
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
    f = _distribute(net, Pb, tb, lo, hi, method, solver, batch)
    return f.reshape(batch + (p,))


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
    if method not in _METHODS:
        raise InputError(f"method: expected one of {_METHODS}, got {method!r}")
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
    lo, hi = _bounds(f_min, f_max, p)
    P = _P(net, t)
    batch = np.broadcast_shapes(t.shape[:-1], tq.shape[:-1])
    B = math.prod(batch)
    Pb = np.broadcast_to(P, batch + (n, p)).reshape(B, n, p)
    Qb = Pb * k
    hb = np.broadcast_to(h, batch + (p,)).reshape(B, p)
    rhs = np.broadcast_to(tq, batch + (n,)).reshape(B, n) + np.einsum("bji,bi->bj", Qb, hb - h0)
    e1, okq = _pinv_apply(Qb, rhs)
    fN, okN = _fast_min_norm(net, Pb, np.zeros((1, n)), np.ones((1, p)), np.full((1, p), np.inf))
    for bb in np.flatnonzero(~(okq & okN)):
        b = int(bb)
        index = tuple(int(i) for i in np.unravel_index(b, batch)) if batch else None
        fN[b] = _one(Pb[b], np.zeros(n), np.ones(p), np.full(p, np.inf), "internal", index)
        e1[b] = np.linalg.pinv(Qb[b]) @ rhs[b]
    f1 = k * (e1 + h0 - hb)
    alpha = np.max((lo - f1) / fN, axis=-1)
    f = f1 + alpha[:, None] * fN
    bad = np.any(f > hi + _KKT * np.abs(f).max(axis=-1, keepdims=True), axis=-1)
    if bad.any():
        b = int(np.flatnonzero(bad)[0])
        index = tuple(int(i) for i in np.unravel_index(b, batch)) if batch else None
        _ldp_min_norm(Pb[b], rhs[b] - np.einsum("ji,i->j", Qb[b], hb[b] - h0), lo, hi, index)
        raise InfeasibleError(
            f"elastic_extensions: the (PK)+ (tau + S) + alpha e_N form exceeds f_max{_where(index)}; tensions "
            "within the bounds exist: use method='min_max' or 'min_norm'"
        )
    e = e1 + alpha[:, None] * (fN / k)
    return e.reshape(batch + (p,))

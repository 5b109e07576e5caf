r"""The model (MLS §6.4.1): :class:`TendonNetwork`, the routing of *p* tendons over *n* joints by its extension
functions h(θ), with its builders, and :class:`TendonFinger`, a chain with the network that actuates it; the
argument checks every function of θ shares.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array, check_finite
from ..chains import Chain, as_chain
from ..errors import InputError, ShapeError
from ._blocks import _constant_groups, _Group, _groups_of, _readonly
from ._sympy import _sympy_routing

ThetaFn = Callable[[FloatArray], ArrayLike]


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
        r = _sympy_routing(h_exprs, theta_symbols, params, domain)
        net = cls(
            r.h,
            r.jacobian,
            r.n,
            r.p,
            hessian=r.hessian,
            domain=r.domain,
            domain_text=r.domain_text,
            tendon_names=tendon_names,
            stiffness=stiffness,
            pattern=r.pattern,
            name=name,
        )
        object.__setattr__(net, "expressions", r.exprs)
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
        as_chain(self.chain, "chain")
        _as_net(self.network, "network")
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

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
exact generic solver (Lawson–Hanson NNLS for the QP, HiGHS for the LP) as the fallback, and raises
:class:`~handdyn.errors.InfeasibleError` with the violating torque direction when no tensions exist.
"""

from __future__ import annotations

import copy
import itertools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ._validation import FloatArray, as_array, check_finite
from .chain import Chain, _as_chain
from .dynamics import forward_dynamics, gravity_forces
from .errors import InfeasibleError, InputError, NotForceClosureError, ShapeError, SolverError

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

# Relative thresholds. _SING: a Gram matrix P_F P_F^T whose |det| is below _SING times the product of its row norms
# (Hadamard's bound) is treated as singular, i.e. that free set does not span the joint torques. _KKT: a bound or a
# multiplier sign may be violated by _KKT times the force scale of the problem (rounding of a few dozen flops).
_SING = 1e-12
_KKT = 1e-11
# The largest number of active sets a vectorised enumeration tries per block before the generic solver takes over.
_ENUM_LIMIT = 2048
# Elements (batch x blocks x candidates x n_b x p_b) one enumeration chunk may allocate.
_CHUNK = 2_000_000
# Subnormal inputs (tensions, torques) are flushed to zero: the solvers divide by their scales.
_TINY = float(np.finfo(np.float64).tiny)


# ----------------------------------------------------------------------------------------------------------------
# The model
# ----------------------------------------------------------------------------------------------------------------


class _Group(NamedTuple):
    """Blocks of the routing with the same numbers of joints and tendons (connected components of the bipartite
    joint–tendon graph of the structural non-zeros of P)."""

    joints: np.ndarray  # (G, n_b) int
    tendons: np.ndarray  # (G, p_b) int
    # For pulley networks (constant P), precomputed per block: P itself (1, G, n_b, p_b) and, for blocks with
    # p_b = n_b + 1, the signed null vector (1, G, p_b) and P⁺ (1, G, p_b, n_b).
    P: np.ndarray | None = None
    nv: np.ndarray | None = None
    pinv: np.ndarray | None = None
    full: bool = False  # a single block holding every joint and tendon in order: no gathers needed


def _constant_groups(groups: tuple[_Group, ...], P: FloatArray) -> tuple[_Group, ...]:
    out = []
    for g in groups:
        nb, pb = g.joints.shape[1], g.tendons.shape[1]
        if nb == 0 or pb == 0:
            out.append(g)
            continue
        Pg = _readonly(P[g.joints[:, :, None], g.tendons[:, None, :]][None])
        nv = pinv = None
        if pb == nb + 1:
            nv = _readonly(_null_vector(Pg))
            pinv = _readonly(np.linalg.pinv(Pg))
        out.append(_Group(g.joints, g.tendons, Pg, nv, pinv, g.full))
    return tuple(out)


def _groups_of(pattern: np.ndarray) -> tuple[_Group, ...]:
    n, p = pattern.shape
    parent = list(range(n + p))

    def find(a: int) -> int:
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    for j, i in np.argwhere(pattern):
        ra, rb = find(int(j)), find(n + int(i))
        if ra != rb:
            parent[rb] = ra
    comps: dict[int, tuple[list[int], list[int]]] = {}
    for v in range(n + p):
        J, T = comps.setdefault(find(v), ([], []))
        (J if v < n else T).append(v if v < n else v - n)
    by_shape: dict[tuple[int, int], tuple[list[list[int]], list[list[int]]]] = {}
    for J, T in comps.values():
        Js, Ts = by_shape.setdefault((len(J), len(T)), ([], []))
        Js.append(sorted(J))
        Ts.append(sorted(T))
    groups = []
    for (nb, pb), (Js, Ts) in sorted(by_shape.items()):
        full = len(Js) == 1 and nb == n and pb == p
        groups.append(
            _Group(
                np.array(Js, dtype=np.intp).reshape(len(Js), nb),
                np.array(Ts, dtype=np.intp).reshape(len(Ts), pb),
                full=full,
            )
        )
    return tuple(groups)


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
        _as_chain(self.chain)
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
    chain = _as_chain(chain)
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


def _linprog(c: FloatArray, **kw: Any) -> Any:
    from scipy.optimize import linprog

    opts = {"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10}
    return linprog(c, method="highs", options=opts, **kw)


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


def _safe_solve(A: FloatArray, b: FloatArray, gram: bool = False) -> tuple[FloatArray, np.ndarray]:
    """Batched solve of A x = b, (..., m, m) and (..., m); ``ok`` is False where A is numerically singular.

    Singular means |det A| below _SING times Hadamard's bound (the product of the row norms; for a Gram matrix,
    ``gram=True``, the product of the diagonal, a tighter bound that is cheaper to compute)."""
    m = A.shape[-1]
    if m == 0:
        return np.zeros(b.shape), np.ones(b.shape[:-1], dtype=bool)
    if m == 1:
        a = A[..., 0, 0]
        ok = np.abs(a) > 0
        return b / np.where(ok, a, 1.0)[..., None], ok
    if m == 2:  # Cramer's rule: much cheaper than a batched LAPACK call for 2x2 systems
        a, bb, c, d = A[..., 0, 0], A[..., 0, 1], A[..., 1, 0], A[..., 1, 1]
        det = a * d - bb * c
        ok = np.abs(det) > _SING * (a * d if gram else np.sqrt((a * a + bb * bb) * (c * c + d * d)))
        inv = 1.0 / np.where(ok, det, 1.0)
        x2: FloatArray = np.empty(np.broadcast_shapes(A.shape[:-1], b.shape))
        x2[..., 0] = (d * b[..., 0] - bb * b[..., 1]) * inv
        x2[..., 1] = (a * b[..., 1] - c * b[..., 0]) * inv
        return x2, ok
    det = np.linalg.det(A)
    bound = np.prod(np.linalg.norm(A, axis=-1), axis=-1)
    ok = np.abs(det) > _SING * bound
    A2 = np.where(ok[..., None, None], A, np.eye(m))
    shape = np.broadcast_shapes(A2.shape[:-1], b.shape)
    A2 = np.broadcast_to(A2, shape + (m,))
    x = np.asarray(np.linalg.solve(A2, np.broadcast_to(b, shape)[..., None])[..., 0], dtype=np.float64)
    return x, ok


def _n_qp(nb: int, pb: int, box: bool) -> int:
    w = 2 if box else 1
    return sum(math.comb(pb, k) * w ** (pb - k) for k in range(nb, pb + 1))


class _QPCands(NamedTuple):
    F: np.ndarray  # (C, p_b) float 1/0: free
    L: np.ndarray  # at the lower bound
    U: np.ndarray  # at the upper bound
    Ub: np.ndarray  # bool U
    S1: np.ndarray  # +1 free, -1 at lower, 0 at upper: (g - lo) S1 >= 0 is feasibility / multiplier sign
    S2: np.ndarray  # +1 free, -1 at upper, 0 at lower: (hi - g) S2 >= 0


@lru_cache(maxsize=64)
def _qp_candidates(nb: int, pb: int, box: bool) -> _QPCands:
    """Active sets of the box QP: each tendon free (0), at its lower bound (1) or at its upper bound (2), with at
    least n_b free tendons."""
    states = (0, 1, 2) if box else (0, 1)
    rows = np.array([s for s in itertools.product(states, repeat=pb) if s.count(0) >= nb], dtype=np.int8)
    F, L, U = (rows == 0).astype(float), (rows == 1).astype(float), (rows == 2).astype(float)
    out = _QPCands(F, L, U, rows == 2, F - L, F - U)
    for a in out:
        a.setflags(write=False)
    return out


def _n_lp(nb: int, pb: int) -> int:
    return math.comb(pb, nb - 1) * (2 ** (pb - nb + 1) - 1)


class _LPCands(NamedTuple):
    Sel: np.ndarray  # (C, p_b, n_b): P @ Sel = [P_F | P_U 1], the vertex system's matrix
    SelT: np.ndarray  # (C, n_b, p_b): (f_F, t) @ SelT puts f_F and t in their tendons' places
    L: np.ndarray  # (C, p_b) float: at the lower bound


@lru_cache(maxsize=64)
def _lp_candidates(nb: int, pb: int) -> _LPCands:
    """Vertices of the min-max LP: n_b − 1 free tendons, a non-empty set at the maximum t and the rest at their
    lower bounds."""
    F_rows, U_rows = [], []
    for F in itertools.combinations(range(pb), nb - 1):
        rest = [i for i in range(pb) if i not in F]
        for bits in range(1, 2 ** len(rest)):
            U = np.zeros(pb, dtype=bool)
            for q, i in enumerate(rest):
                U[i] = bool(bits >> q & 1)
            F_rows.append(F)
            U_rows.append(U)
    C = len(F_rows)
    Sel = np.zeros((C, pb, nb))
    for c in range(C):
        Sel[c, list(F_rows[c]), np.arange(nb - 1)] = 1.0
        Sel[c, :, nb - 1] = U_rows[c]
    L = (Sel.sum(axis=2) == 0).astype(float)
    out = _LPCands(Sel, np.ascontiguousarray(np.swapaxes(Sel, 1, 2)), L)
    for a in out:
        a.setflags(write=False)
    return out


def _chunks(B: int, per: int) -> list[slice]:
    step = max(1, _CHUNK // max(per, 1))
    return [slice(i, min(i + step, B)) for i in range(0, B, step)]


def _sl(a: np.ndarray, s: slice) -> np.ndarray:
    return a if a.shape[0] == 1 else a[s]


def _null_vector(Pg: FloatArray) -> FloatArray:
    """The null vector of n_b × (n_b + 1) blocks by cofactors, n_k = (−1)^k det(P without column k), signed so
    that its entries sum to a non-negative number. Zero where the block loses rank."""
    nb, pb = Pg.shape[-2:]
    if nb == 1:
        nv = np.stack([Pg[..., 0, 1], -Pg[..., 0, 0]], axis=-1)
    else:
        idx = np.array([[c for c in range(pb) if c != k] for k in range(pb)])  # (pb, nb)
        sub = np.moveaxis(Pg[..., idx], -3, -2)  # (..., pb, nb, nb)
        nv = np.linalg.det(sub) * np.where(np.arange(pb) % 2 == 0, 1.0, -1.0)
    sgn = np.where(nv.sum(axis=-1) < 0, -1.0, 1.0)
    return nv * sgn[..., None]


def _pinv_apply(Pg: FloatArray, tg: FloatArray) -> tuple[FloatArray, np.ndarray]:
    """P⁺τ = Pᵀ(PPᵀ)⁻¹τ for full-row-rank blocks, batched; ``ok`` False where P loses rank."""
    A = Pg @ np.swapaxes(Pg, -1, -2)
    lam, ok = _safe_solve(A, tg, gram=True)
    return (np.swapaxes(Pg, -1, -2) @ lam[..., None])[..., 0], ok


def _closed_form(
    Pg: FloatArray,
    tg: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    kind: str,
    nv: FloatArray | None = None,
    pinv: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray, np.ndarray]:
    """Blocks with a one-dimensional null space spanned by a strictly positive n: f = P⁺τ + α n.

    The constraints lo ≤ f ≤ hi give α ∈ [α_lo, α_hi]; the minimum norm is at α = clip(0, α_lo, α_hi) (P⁺τ ⊥ n),
    the minimum maximum (and every other monotone objective, since f is increasing in α) at α_lo. Returns f, the
    block maximum t and ``ok`` (False where n is not strictly positive or the interval is empty)."""
    if nv is None:
        nv = _null_vector(Pg)
    big = _lastmax(np.abs(nv))
    pos = _lastall(nv > 1e-12 * big[..., None]) & (big > 0)
    if pinv is None:
        f0, ok0 = _pinv_apply(Pg, tg)
    else:
        f0, ok0 = (pinv @ tg[..., None])[..., 0], pos
    ns = np.where(pos[..., None], nv, 1.0)
    a_lo = _lastmax((lo - f0) / ns)
    alpha = a_lo
    a_hi = None
    if np.isfinite(hi).any():
        a_hi = _lastmin((hi - f0) / ns)
        if kind != "min_max":
            alpha = np.maximum(a_lo, np.minimum(0.0, a_hi))
    elif kind != "min_max":
        alpha = np.maximum(a_lo, 0.0)  # (a_lo >= 0 anyway when lo >= 0: P+ tau is orthogonal to n > 0)
    f = f0 + alpha[..., None] * ns
    fmax = _lastmax(f)
    ok = pos & ok0
    if a_hi is not None:
        scale = np.maximum(_lastmax(np.abs(f)), _lastmax(lo))
        ok = ok & ((a_lo - a_hi) * _lastmax(ns) <= _KKT * scale)
    return f, fmax, ok


_SHORT_AXIS_MIN_SIZE = 4096


def _lastmax(x: np.ndarray) -> np.ndarray:
    """x.max(axis=-1), as a chain of elementwise maxima when the last axis is short and the array large (a
    reduction over a short last axis of a large batch is several times slower; for small arrays the chain's
    extra calls cost more)."""
    if 1 <= x.shape[-1] <= 8 and x.size >= _SHORT_AXIS_MIN_SIZE:
        out = x[..., 0]
        for i in range(1, x.shape[-1]):
            out = np.maximum(out, x[..., i])
        return out
    return x.max(axis=-1)


def _lastmin(x: np.ndarray) -> np.ndarray:
    if 1 <= x.shape[-1] <= 8 and x.size >= _SHORT_AXIS_MIN_SIZE:
        out = x[..., 0]
        for i in range(1, x.shape[-1]):
            out = np.minimum(out, x[..., i])
        return out
    return x.min(axis=-1)


def _lastsum(x: np.ndarray) -> np.ndarray:
    if 1 <= x.shape[-1] <= 8 and x.size >= _SHORT_AXIS_MIN_SIZE:
        out = x[..., 0]
        for i in range(1, x.shape[-1]):
            out = out + x[..., i]
        return out
    return x.sum(axis=-1)


def _lastall(x: np.ndarray) -> np.ndarray:
    if 1 <= x.shape[-1] <= 8 and x.size >= _SHORT_AXIS_MIN_SIZE:
        out = x[..., 0]
        for i in range(1, x.shape[-1]):
            out = out & x[..., i]
        return out
    return np.asarray(x.all(axis=-1))


def _enum_min_norm(
    Pg: FloatArray, tg: FloatArray, lo: FloatArray, hi: FloatArray, box: bool
) -> tuple[FloatArray, np.ndarray]:
    """The box QP min |f|² s.t. P f = τ, lo ≤ f ≤ hi of small blocks by enumerating active sets, vectorised.

    For an active set (free F, at the lower bound L, at the upper bound U) the KKT point is f_F = P_Fᵀλ with
    (P_F P_Fᵀ)λ = τ − P_L lo − P_U hi; it is the optimum iff lo ≤ f_F ≤ hi, (Pᵀλ)_L ≤ lo and (Pᵀλ)_U ≥ hi (the
    multipliers' signs). Some KKT point always has a spanning free set (move λ along the null space of P_F until
    another bound becomes weakly active), so the enumeration is complete; the QP is strictly convex, so the valid
    candidates all give the same f (the one of least norm is kept)."""
    nb, pb = Pg.shape[-2:]
    cd = _qp_candidates(nb, pb, box)
    B = max(Pg.shape[0], tg.shape[0], lo.shape[0], hi.shape[0])
    G = tg.shape[1]
    f_out = np.empty((B, G, pb))
    ok_out = np.empty((B, G), dtype=bool)
    C = cd.F.shape[0]
    if box:
        fin = np.isfinite(hi)
        hs = np.where(fin, hi, 0.0)
    for s in _chunks(B, G * C * nb * pb):
        P_ = _sl(Pg, s)[:, :, None]  # (b, G, 1, nb, pb)
        Pt = np.swapaxes(P_, -1, -2)
        lo_ = _sl(lo, s)[:, :, None]  # (b, G, 1, pb)
        A = (P_ * cd.F[:, None, :]) @ Pt  # (b, G, C, nb, nb)
        v = cd.L * lo_  # (b, G, C, pb)
        if box:
            hs_ = _sl(hs, s)[:, :, None]
            v = v + cd.U * hs_
        rhs = _sl(tg, s)[:, :, None] - (P_ @ v[..., None])[..., 0]
        lam, okA = _safe_solve(A, rhs, gram=True)
        g = (Pt @ lam[..., None])[..., 0]  # (b, G, C, pb)
        f = cd.F * g + v
        tol = _KKT * np.maximum(_lastmax(np.abs(f)), _lastmax(lo_))[..., None]
        valid = okA & _lastall((g - lo_) * cd.S1 >= -tol)
        if box:
            fin_ = _sl(fin, s)[:, :, None]
            valid &= _lastall(((hs_ - g) * cd.S2 >= -tol) | ~fin_)
            valid &= _lastall(~cd.Ub | fin_)
        obj = np.where(valid, _lastsum(f * f), np.inf)
        k = obj.argmin(axis=-1)
        ib, ig = np.arange(obj.shape[0])[:, None], np.arange(G)[None, :]
        f_out[s] = f[ib, ig, k]
        ok_out[s] = valid[ib, ig, k]
    return f_out, ok_out


def _enum_min_max(
    Pg: FloatArray, tg: FloatArray, lo: FloatArray, hi: FloatArray
) -> tuple[FloatArray, FloatArray, np.ndarray, np.ndarray]:
    """The LP min t s.t. P f = τ, lo ≤ f ≤ min(t, hi) of small blocks by enumerating its vertices, vectorised.

    A vertex has n_b − 1 free tendons, a non-empty set U at the maximum t and the rest at their lower bounds:
    [P_F | P_U 1](f_F, t) = τ − P_L lo, feasible iff lo_F ≤ f_F ≤ min(t, hi_F), t ≥ max lo and t ≤ hi_U. The
    polyhedron is pointed and the objective bounded below, so the optimum is the smallest feasible vertex t.
    Returns the optimal t, tensions f, ``ok``, and ``resolved``: whether the optimal face (the convex hull of the
    optimal vertices) is a point or an edge, in which case f is its minimum-norm point (the tie-break, in closed
    form); otherwise f is an optimal vertex and the tie-break QP remains to be solved."""
    nb, pb = Pg.shape[-2:]
    cd = _lp_candidates(nb, pb)
    B = max(Pg.shape[0], tg.shape[0], lo.shape[0], hi.shape[0])
    G = tg.shape[1]
    C = cd.Sel.shape[0]
    t_out = np.empty((B, G))
    f_out = np.empty((B, G, pb))
    ok_out = np.empty((B, G), dtype=bool)
    un_out = np.empty((B, G), dtype=bool)
    box = bool(np.isfinite(hi).any())
    for s in _chunks(B, G * C * nb * pb):
        P_ = _sl(Pg, s)[:, :, None]  # (b, G, 1, nb, pb)
        lo_ = _sl(lo, s)[:, :, None]  # (b, G, 1, pb)
        A = P_ @ cd.Sel  # (b, G, C, nb, nb)
        v = cd.L * lo_  # (b, G, C, pb)
        rhs = _sl(tg, s)[:, :, None] - (P_ @ v[..., None])[..., 0]
        x, okA = _safe_solve(A, rhs)
        t = x[..., -1]
        f = v + (x[..., None, :] @ cd.SelT)[..., 0, :]  # (b, G, C, pb)
        tol = _KKT * np.maximum(_lastmax(np.abs(f)), _lastmax(lo_))
        tl = tol[..., None]
        good = (f >= lo_ - tl) & (f <= t[..., None] + tl)
        if box:
            good &= f <= _sl(hi, s)[:, :, None] + tl
        valid = okA & _lastall(good)
        tt = np.where(valid, t, np.inf)
        k = tt.argmin(axis=-1)
        ib, ig = np.arange(tt.shape[0])[:, None], np.arange(G)[None, :]
        tbest = tt[ib, ig, k]  # (b, G)
        fbest = f[ib, ig, k]  # (b, G, pb)
        opt = valid & (tt <= (tbest + tol[ib, ig, k])[..., None])
        # The optimal face is the convex hull of the optimal vertices. If they all lie on the segment from fbest
        # to the farthest of them, the face is that point or edge, and its minimum-norm point is on the segment.
        dist = np.where(opt, _lastmax(np.abs(f - fbest[:, :, None])), -1.0)  # (b, G, C)
        far = dist.argmax(axis=-1)
        scale = 1e-7 * _lastmax(np.abs(fbest))
        t_out[s] = tbest
        ok_out[s] = tbest < np.inf
        if (dist[ib, ig, far] <= scale).all():  # every optimal vertex is the same point: no tie to break
            f_out[s] = fbest
            un_out[s] = True
            continue
        d = f[ib, ig, far] - fbest  # (b, G, pb)
        dd = _lastsum(d * d)
        dd_s = np.where(dd > 0, dd, 1.0)
        lam_c = _lastsum((f - fbest[:, :, None]) * d[:, :, None]) / dd_s[..., None]  # (b, G, C)
        off = _lastmax(np.abs(f - fbest[:, :, None] - lam_c[..., None] * d[:, :, None]))
        on_seg = np.where(opt, off <= scale[..., None], True).all(axis=-1)
        lam = np.clip(-_lastsum(fbest * d) / dd_s, 0.0, 1.0)
        f_out[s] = fbest + lam[..., None] * d
        un_out[s] = on_seg
    return t_out, f_out, ok_out, un_out


def _fast_min_norm(
    net: TendonNetwork, Pb: FloatArray, tb: FloatArray, lo: FloatArray, hi: FloatArray
) -> tuple[FloatArray, np.ndarray]:
    """Blockwise minimum-norm tensions; lo, hi of shape (1 or B, p). Returns f (B, p) and ok (B,)."""
    B = max(Pb.shape[0], tb.shape[0], lo.shape[0], hi.shape[0])
    p = net.n_tendons
    f = np.empty((B, p))
    ok = np.ones(B, dtype=bool)
    for grp in net._groups:
        J, T = grp.joints, grp.tendons
        G, nb = J.shape
        pb = T.shape[1]
        if grp.full:  # views instead of gathers
            lo_g, hi_g, tg = lo[:, None], hi[:, None], tb[:, None]
            Pg = grp.P if grp.P is not None else Pb[:, None]
        else:
            lo_g, hi_g = lo[:, T], hi[:, T]
            if nb == 0:
                f[:, T] = np.broadcast_to(lo_g, (B, G, pb))  # a tendon on no joint: as slack as allowed
                continue
            tg = tb[:, J]
            if pb == 0:
                ok &= (tg == 0).all(axis=(-1, -2))  # a joint no tendon acts on
                continue
            Pg = grp.P if grp.P is not None else Pb[:, J[:, :, None], T[:, None, :]]
        box = bool(np.isfinite(hi_g).any())
        if pb == nb + 1:
            fg, _, okg = _closed_form(Pg, tg, lo_g, hi_g, "min_norm", grp.nv, grp.pinv)
        elif _n_qp(nb, pb, box) <= _ENUM_LIMIT:
            fg, okg = _enum_min_norm(Pg, tg, lo_g, hi_g, box)
        else:
            fg, okg = np.full((B, G, pb), np.nan), np.zeros((B, G), dtype=bool)
        if grp.full:
            f[:] = fg[:, 0]
            ok &= okg[:, 0]
        else:
            f[:, T] = fg
            ok &= okg.all(axis=-1)
    return f, ok


def _fast_min_max(
    net: TendonNetwork, Pb: FloatArray, tb: FloatArray, lo: FloatArray, hi: FloatArray
) -> tuple[FloatArray, np.ndarray]:
    """Blockwise min-max tensions, ties broken by the minimum norm. Returns f (B, p) and ok (B,).

    Stage 1: t* = max over blocks of each block's min-max value. Stage 2: the minimum-norm tensions with
    lo ≤ f ≤ min(hi, t*), skipped (per posture) when every block is critical (its value is t*) and its optimal face
    a point or an edge, whose minimum-norm point stage 1 already gives."""
    B = max(Pb.shape[0], tb.shape[0], lo.shape[0], hi.shape[0])
    p = net.n_tendons
    t = np.full(B, -np.inf)
    ok = np.ones(B, dtype=bool)
    f = np.empty((B, p))
    tb_parts: list[tuple[np.ndarray, FloatArray, np.ndarray]] = []
    for grp in net._groups:
        J, T = grp.joints, grp.tendons
        G, nb = J.shape
        pb = T.shape[1]
        if grp.full:
            lo_g, hi_g, tg = lo[:, None], hi[:, None], tb[:, None]
            Pg = grp.P if grp.P is not None else Pb[:, None]
        else:
            lo_g, hi_g = lo[:, T], hi[:, T]
            if nb == 0:
                f[:, T] = np.broadcast_to(lo_g, (B, G, pb))
                t = np.maximum(t, lo_g.max(axis=(-1, -2)))
                tb_parts.append((T, np.broadcast_to(lo_g.max(axis=-1), (B, G)), np.ones((B, G), dtype=bool)))
                continue
            tg = tb[:, J]
            if pb == 0:
                ok &= (tg == 0).all(axis=(-1, -2))
                continue
            Pg = grp.P if grp.P is not None else Pb[:, J[:, :, None], T[:, None, :]]
        if pb == nb + 1:
            fg, tb_g, okg = _closed_form(Pg, tg, lo_g, hi_g, "min_max", grp.nv, grp.pinv)
            un = np.ones(okg.shape, dtype=bool)
        elif _n_lp(nb, pb) <= _ENUM_LIMIT:
            tb_g, fg, okg, un = _enum_min_max(Pg, tg, lo_g, hi_g)
        else:
            tb_g, fg = np.full((B, G), np.nan), np.full((B, G, pb), np.nan)
            okg, un = np.zeros((B, G), dtype=bool), np.zeros((B, G), dtype=bool)
        if grp.full:
            f[:] = fg[:, 0]
        else:
            f[:, T] = fg
        t = np.maximum(t, np.where(okg, tb_g, -np.inf).max(axis=-1))
        ok &= okg.all(axis=-1)
        tb_parts.append((T, tb_g, un))
    done = ok.copy()
    for _T, tb_g, un in tb_parts:
        crit = tb_g >= t[:, None] - _KKT * np.abs(t[:, None])
        done &= (crit & un).all(axis=-1)
    todo = np.flatnonzero(ok & ~done)
    if todo.size:
        hi2 = np.minimum(hi, t[todo, None])
        f2, ok2 = _fast_min_norm(
            net,
            Pb if Pb.shape[0] == 1 else Pb[todo],
            tb if tb.shape[0] == 1 else tb[todo],
            lo if lo.shape[0] == 1 else lo[todo],
            hi2,
        )
        f[todo] = f2
        ok[todo] = ok2
    return f, ok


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


def _where(index: tuple[int, ...] | None) -> str:
    return f" at batch index {index}" if index else ""


def _ldp_min_norm(
    P: FloatArray, tau: FloatArray, lo: FloatArray, hi: FloatArray, index: tuple[int, ...] | None
) -> FloatArray:
    """The generic exact solver of min |f|² s.t. P f = τ, lo ≤ f ≤ hi, for one posture.

    With f = f0 + Z z (f0 = P⁺τ, Z an orthonormal null-space basis) the problem is the least-distance program
    min |z|² s.t. G z ≥ g, which Lawson and Hanson reduce to the NNLS problem min |E u − d|, u ≥ 0, E = [Gᵀ; gᵀ],
    d = (0, …, 0, 1): z = −r_{1:m}/r_{m+1} from the residual r, and r = 0 certifies infeasibility (u ≥ 0 with
    Gᵀu = 0, gᵀu > 0, Farkas). The problem is first scaled to unit moment arms and unit tensions (NNLS's tests are
    absolute), and the result polished by re-solving the KKT system of its active set."""
    from scipy.optimize import nnls

    n, p = P.shape
    sP = float(np.abs(P).max()) or 1.0
    Pn = P / sP
    U, s, Vt = np.linalg.svd(Pn)
    smax = float(s[0]) if s.size else 0.0
    rank = int(np.sum(s > 1e-12 * max(n, p) * smax)) if smax > 0 else 0
    f0 = Vt[:rank].T @ ((U[:, :rank].T @ (tau / sP)) / s[:rank])
    resid = tau - P @ f0
    if float(np.linalg.norm(resid)) > 1e-9 * float(np.linalg.norm(tau)):
        d = resid / float(np.linalg.norm(resid))
        raise InfeasibleError(
            f"tendon_tensions: no tensions produce the wanted torque{_where(index)}: P(theta) has rank {rank} < "
            f"n = {n} (a degenerate routing) and tau has the component {float(d @ tau):.4g} along "
            f"d = {np.array2string(d, precision=4)}, which no tension produces",
            direction=d,
        )
    fin = np.isfinite(hi)
    sF = max(float(np.abs(f0).max(initial=0.0)), float(lo.max()), float(np.abs(hi[fin]).max(initial=0.0))) or 1.0
    f0s, los, his = f0 / sF, lo / sF, hi / sF
    Z = Vt[rank:].T  # (p, m)
    m = Z.shape[1]
    G = np.vstack([Z, -Z[fin]])
    g = np.concatenate([los - f0s, f0s[fin] - his[fin]])
    sc = float(np.abs(g).max(initial=0.0)) or 1.0  # unit-size constraint offsets as well
    E = np.vstack([G.T, (g / sc)[None, :]])
    d_ = np.zeros(m + 1)
    d_[m] = 1.0
    u, _ = nnls(E, d_, maxiter=50 * max(E.shape[1], 1))
    r = E @ u - d_
    if float(np.linalg.norm(r)) < 1e-10 or r[m] >= 0:
        # Infeasible: u >= 0, G^T u = 0, g^T u > 0. w = u_lo - u_hi lies in range(P^T): w = P^T y, and every
        # admissible f has y^T P f = w^T f >= sum_i min(w_i lo_i, w_i hi_i) > y^T tau.
        w = u[:p].copy()
        w[fin] -= u[p:]
        y = np.linalg.lstsq(Pn.T, w / (float(w.max()) or 1.0), rcond=None)[0]  # u may be huge when barely so
        ny = float(np.linalg.norm(y))
        dvec = -y / ny if ny > 0 else np.zeros(n)
        wn = P.T @ dvec
        wn = np.where(np.abs(wn) > 1e-12 * (float(np.abs(wn).max()) or 1.0), wn, 0.0)
        cmax = float(np.sum(np.where(wn > 0, wn * np.where(fin, hi, 0.0), wn * lo)))
        bound = "f_min <= f" + (" <= f_max" if fin.any() else "")
        raise InfeasibleError(
            f"tendon_tensions: no tensions with {bound} produce the wanted torque{_where(index)}: every admissible "
            f"tension gives d . tau <= {cmax:.4g} along d = {np.array2string(dvec, precision=4)}, the wanted torque "
            f"has d . tau = {float(dvec @ tau):.4g}",
            direction=dvec,
        )
    z = -r[:m] / r[m] * sc
    fs = _polish(Pn, tau / sP / sF, los, his, f0s + Z @ z)
    err = max(float(np.abs(Pn @ fs - tau / sP / sF).max()), float(np.max(los - fs)))
    if fin.any():
        err = max(err, float(np.max(fs - his)))
    if err > 1e-8:  # pragma: no cover - NNLS returned a point that is not admissible
        raise SolverError(f"tendon_tensions: the least-distance solver lost accuracy{_where(index)} (error {err:.3g})")
    return fs * sF


def _polish(P: FloatArray, tau: FloatArray, lo: FloatArray, hi: FloatArray, f: FloatArray) -> FloatArray:
    """Re-solve the KKT system of the active set of an approximate box-QP solution (exact bounds, P f = τ to
    rounding); keep the input if that set does not give a valid KKT point."""
    tol = 1e-7 * float(np.abs(f).max())
    L = np.abs(f - lo) <= tol
    Um = np.abs(f - hi) <= tol
    Fm = ~(L | Um)
    v = np.where(L, lo, np.where(Um, hi, 0.0))
    A = (P * Fm) @ P.T
    try:
        lam = np.linalg.solve(A, tau - P @ v)
    except np.linalg.LinAlgError:
        return f
    g = P.T @ lam
    fp = np.where(Fm, g, v)
    t2 = _KKT * float(np.abs(fp).max())
    if (
        np.all(fp >= lo - t2)
        and np.all(fp <= hi + t2)
        and np.all(np.where(L, g <= lo + t2, True))
        and np.all(np.where(Um, g >= hi - t2, True))
    ):
        return fp
    return f


def _lp_max(
    P: FloatArray, tau: FloatArray, lo: FloatArray, hi: FloatArray, index: tuple[int, ...] | None
) -> float | None:
    """t* = min max_i f_i s.t. P f = τ, lo ≤ f ≤ hi by HiGHS (one posture); None if infeasible."""
    n, p = P.shape
    c = np.zeros(p + 1)
    c[-1] = 1.0
    bounds = [(float(lo[i]), None if not np.isfinite(hi[i]) else float(hi[i])) for i in range(p)] + [(None, None)]
    res = _linprog(
        c,
        A_ub=np.hstack([np.eye(p), -np.ones((p, 1))]),
        b_ub=np.zeros(p),
        A_eq=np.hstack([P, np.zeros((n, 1))]),
        b_eq=tau,
        bounds=bounds,
    )
    if res.status == 2:
        return None
    if res.status != 0:
        raise SolverError(f"tendon_tensions: the min-max LP failed{_where(index)}: {res.message}")
    return _refine_vertex(P, tau, lo, hi, res.x[:p], float(res.x[-1]))


def _refine_vertex(P: FloatArray, tau: FloatArray, lo: FloatArray, hi: FloatArray, f: FloatArray, t: float) -> float:
    """Recompute t* exactly from the active constraints of the LP solver's vertex (HiGHS stops at its feasibility
    tolerances): f_L = lo, f_H = hi, f_U = t and P f = τ, solved by least squares for (f_F, t); kept only if the
    refined vertex is feasible and no worse."""
    tol = 1e-6 * abs(t)
    L = np.abs(f - lo) <= tol
    H = ~L & np.isfinite(hi) & (np.abs(f - hi) <= tol)
    U = ~L & ~H & (np.abs(f - t) <= tol)
    F = ~(L | H | U)
    if not U.any():
        return t
    A = np.hstack([P[:, F], P[:, U].sum(axis=1, keepdims=True)])
    rhs = tau - P[:, L] @ lo[L] - P[:, H] @ hi[H]
    x, *_ = np.linalg.lstsq(A, rhs, rcond=None)
    if float(np.linalg.norm(A @ x - rhs)) > 1e-10 * float(np.linalg.norm(tau) + np.abs(P).max() * abs(t)):
        return t
    t2 = float(x[-1])
    fF = x[:-1]
    tl = _KKT * abs(t2)
    ok = bool(np.all(fF >= lo[F] - tl) and np.all(fF <= t2 + tl) and np.all(fF <= hi[F] + tl))
    ok = ok and t2 >= float(lo.max()) - tl
    return t2 if ok and t2 <= t + tol else t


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
) -> FloatArray:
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
        fN, ok1 = _fast_min_norm(net, Pb, np.zeros((1, net.n_joints)), np.ones((1, p)), np.full((1, p), np.inf))
        f0, ok2 = _fast_pinv(net, Pb, tb)
        fN_s = np.where(ok1[:, None], fN, 1.0)
        alpha = np.max((lo - f0) / fN_s, axis=-1)
        f = f0 + alpha[:, None] * fN_s
        ok = ok1 & ok2 & np.all(f <= hi + _KKT * np.abs(f).max(axis=-1, keepdims=True), axis=-1)
    for b in np.flatnonzero(~ok):
        index = tuple(int(i) for i in np.unravel_index(b, batch)) if batch else None
        f[b] = _one(Pb[b if Pb.shape[0] > 1 else 0], tb[b], lo, hi, method, index)
    # The solvers accept bounds violated by rounding (a relative 1e-11 at most); clip, so that f >= f_min exactly.
    return np.clip(f, lo, hi, out=f)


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
    >>> net = hd.n_plus_one_network([0.01, 0.01])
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

r"""The attach operation of MLS §6.5.2: fingers and a payload under :math:`J\dot x_f = G^Tv_p` become one robot in
the payload's coordinates (:func:`attach`, :class:`Attached`), and its formula (:func:`constraint_map`,
:func:`attach_terms`).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from ..._validation import FloatArray, as_array, check_finite, renamed
from ...chains import Chain, ChainSet
from ...errors import InputError, ShapeError, SingularConfigurationError
from ._base import Entry, NodeForces, NodeTerms, Robot, RobotState, _Context, _state_of, _with_law
from ._robots import ChainRobot, Coordinates, Stack, _check_unique, as_robot

_SINGULAR_RTOL = 1e-10  # J is singular when σ_min ≤ 1e-10 σ_max (as hand.py's J_h check)
_RANK_RTOL = 1e-10  # G G^T is singular when λ_min ≤ 1e-10 λ_max (G not of full row rank)
_INTERNAL_RTOL = 1e-9  # |G f_N| ≤ 1e-9 |G| |f_N|: f_N is internal (rounding of a null-space basis is ~1e-15)
_CSTEP = 1e-30  # complex step: the O(h²) truncation error is 1e-60 relative, far below rounding

Matrix = ArrayLike | Callable[["RobotState", "RobotState"], ArrayLike]


# ============================================================================================ the formula
def constraint_map(
    J: ArrayLike, G: ArrayLike, dJ: ArrayLike | None = None, dG: ArrayLike | None = None
) -> tuple[FloatArray, FloatArray]:
    r"""The velocity map of a constraint :math:`J\dot x_f = G^Tv_p` and its exact time derivative.

    .. math:: X = J^{-1}G^T, \qquad \dot X = \tfrac{d}{dt}(J^{-1}G^T) = J^{-1}(\dot G^T - \dot JX).

    Parameters
    ----------
    J : array-like, shape (m, m)
        Square and invertible.
    G : array-like, shape (d, m)
    dJ, dG : array-like, optional
        Time derivatives along the motion (default zero: constant matrices).

    Returns
    -------
    X : ndarray, shape (m, d)
    dX : ndarray, shape (m, d)

    Raises
    ------
    SingularConfigurationError
        If J is singular.
    """
    Jm = as_array(J, "J", (None, None), batch=False, finite=True)
    m = Jm.shape[1]
    if Jm.shape[0] != m:
        raise ShapeError(f"J: expected a square matrix, got shape {Jm.shape}")
    Gm = as_array(G, "G", (None, m), batch=False, finite=True)
    Ji = _inverse(Jm, "J")
    X = Ji @ Gm.T
    dGm = None if dG is None else as_array(dG, "dG", Gm.shape, batch=False, finite=True)
    dJm = None if dJ is None else as_array(dJ, "dJ", Jm.shape, batch=False, finite=True)
    return X, _map_dot(Ji, X, dJm, dGm)


def _map_dot(Ji: FloatArray, X: FloatArray, dJ: FloatArray | None, dG: FloatArray | None) -> FloatArray:
    r""":math:`\dot X = J^{-1}(\dot G^T - \dot JX)` from J⁻¹ and X (a derivative None is zero)."""
    rhs = np.zeros_like(X) if dG is None else dG.T.copy()
    if dJ is not None:
        rhs -= dJ @ X
    return Ji @ rhs


def attach_terms(
    fingers: tuple[ArrayLike, ArrayLike, ArrayLike],
    payload: tuple[ArrayLike, ArrayLike, ArrayLike],
    X: ArrayLike,
    dX: ArrayLike,
) -> NodeTerms:
    r"""The attach formula (MLS §6.5.2): the dynamics of fingers and payload under :math:`\dot x_f = Xv_p`.

    .. math:: \tilde M = M_p + X^TM_fX, \quad \tilde C = C_p + X^T(C_fX + M_f\dot X), \quad \tilde N = N_p + X^TN_f,

    with :math:`X = J^{-1}G^T` and :math:`\dot X` from :func:`constraint_map`; MLS writes
    :math:`\tilde M = M_p + GJ^{-T}M_fJ^{-1}G^T` and
    :math:`\tilde C = C_p + GJ^{-T}C_fJ^{-1}G^T + GJ^{-T}M_f\tfrac{d}{dt}(J^{-1}G^T)`.

    Parameters
    ----------
    fingers : (M_f, C_f, N_f)
        Shapes (n, n), (n, n), (n,).
    payload : (M_p, C_p, N_p)
        Shapes (d, d), (d, d), (d,).
    X, dX : array-like, shape (n, d)

    Returns
    -------
    NodeTerms
        (M̃, C̃, Ñ), shapes (d, d), (d, d), (d,).

    Examples
    --------
    A point mass m_f moved by a massless lever of ratio 2 (x_f = 2 x_p) adds 4 m_f to the payload's mass:

    >>> import numpy as np
    >>> t = attach_terms((np.eye(1), np.zeros((1, 1)), np.zeros(1)), (np.eye(1), np.zeros((1, 1)), np.zeros(1)),
    ...                  [[2.0]], [[0.0]])
    >>> float(t.M[0, 0])
    5.0
    """
    Mf, Cf, Nf = (np.asarray(a, dtype=np.float64) for a in fingers)
    Mp, Cp, Np_ = (np.asarray(a, dtype=np.float64) for a in payload)
    Xm = as_array(X, "X", (Mf.shape[-1], Mp.shape[-1]), batch=False, finite=True)
    dXm = as_array(dX, "dX", Xm.shape, batch=False, finite=True)
    XT = Xm.T
    return NodeTerms(Mp + XT @ Mf @ Xm, Cp + XT @ (Cf @ Xm + Mf @ dXm), Np_ + XT @ Nf)


def _inverse(J: FloatArray, name: str) -> FloatArray:
    """J⁻¹, after checking that J is invertible.

    An explicit inverse (one LAPACK call), then matrix products: scipy's lu_solve with a matrix right-hand side
    goes through OpenBLAS's threaded getrs, which takes 0.1-10 ms on a loaded machine for these small systems
    (the inverse and the products take microseconds). J is checked to have condition number < 1e10 first, so the
    products lose at most cond(J)·eps against an LU solve.
    """
    s = np.linalg.svd(J, compute_uv=False)
    if not np.all(np.isfinite(s)) or s[-1] <= _SINGULAR_RTOL * s[0]:
        cond = s[0] / max(s[-1], 1e-300) if np.all(np.isfinite(s)) else np.inf
        raise SingularConfigurationError(
            f"{name} is singular at this configuration (condition number {cond:.3g}): the fingers cannot follow "
            "every payload motion (a finger singularity, or a nonmanipulable grasp); attach needs an invertible "
            "J (the redundant and nonmanipulable forms are MLS 6.3's)"
        )
    return np.asarray(np.linalg.inv(J), dtype=np.float64)


def _pinv_rows(G: FloatArray, name: str) -> FloatArray:
    """G⁺ = Gᵀ(GGᵀ)⁻¹ for G of full row rank, (m, d)."""
    GGt = G @ G.T
    w = np.linalg.eigvalsh(GGt)
    if w[0] <= _RANK_RTOL * max(w[-1], 1e-300):
        raise SingularConfigurationError(
            f"{name} is not of full row rank (smallest singular value {np.sqrt(max(w[0], 0.0)):.3g}, largest "
            f"{np.sqrt(max(w[-1], 0.0)):.3g}): the constraint forces cannot produce every payload force and the "
            "payload velocity does not follow from the fingers'"
        )
    return np.asarray(np.linalg.solve(GGt, G).T, dtype=np.float64)


# --------------------------------------------------------------------------------------------------- attach
@dataclass(frozen=True, eq=False, init=False, repr=False)
class Attached(Robot):
    r"""A robot built by :func:`attach`: fingers and a payload under :math:`J\dot x_f = G^Tv_p`, in the payload's
    coordinates (see :mod:`handdyn.control.hierarchy` for the formulas). Its configuration is the payload's; its state's
    children are the fingers' and the payload's states."""

    fingers: Robot
    payload: Robot
    G_: Any = field(repr=False)
    J_: Any = field(repr=False)
    dG_: Any = field(repr=False)
    dJ_: Any = field(repr=False)
    pose: Any = field(repr=False)
    name: str
    m: int
    _Gp: FloatArray | None = field(repr=False)
    _Jinv: FloatArray | None = field(repr=False)
    _attached: ClassVar[bool] = True

    @property
    def dim(self) -> int:
        return self.payload.dim

    @property
    def children(self) -> tuple[Robot, ...]:
        return (self.fingers, self.payload)

    # constraint matrices at a configuration
    def _shape(self, which: str) -> tuple[int, int]:
        return (self.m, self.fingers.dim) if which == "J" else (self.payload.dim, self.m)

    def _matrix(self, which: str, fs: RobotState, ps: RobotState) -> FloatArray:
        val = self.J_ if which == "J" else self.G_
        shape = self._shape(which)
        if not callable(val):
            return val
        out = as_array(val(fs, ps), f"{which}(fingers, payload) of {self.name!r}", shape, batch=False)
        check_finite(out, f"{which} of {self.name!r}")
        return out

    def _configure(self, it: Iterator[Entry], measured: bool) -> RobotState:
        fs = self.fingers._configure(it, measured)
        ps = self.payload._configure(it, measured=False)
        if ps.x is None and not ps.children:
            if self.pose is not None:
                ps = replace(ps, x=self.payload._config(self.pose(fs)))
            elif not isinstance(self.payload, Coordinates):
                raise InputError(f"leaves: the configuration of payload {self.payload.name!r} is None and "
                                 f"attach {self.name!r} has no pose map")
        J = self._matrix("J", fs, ps)
        G = self._matrix("G", fs, ps)
        Ji = self._Jinv if self._Jinv is not None else _inverse(J, f"J of {self.name!r}")
        Gp = self._Gp if self._Gp is not None else _pinv_rows(G, f"G of {self.name!r}")
        return RobotState(self, ps.x, None, (fs, ps), J, G, Ji, Gp)

    def _fill_up(self, s: RobotState) -> RobotState:
        fs = self.fingers._fill_up(s.children[0])
        w = s.J @ fs.v
        vp = s.Gp.T @ w
        ps = self.payload._fill_down(s.children[1], vp)
        return replace(s, v=vp, children=(fs, ps), residual=w - s.G.T @ vp)

    def _fill_down(self, s: RobotState, v: FloatArray) -> RobotState:
        dxf = s.Jinv @ (s.G.T @ v)
        fs = self.fingers._fill_down(s.children[0], dxf)
        ps = self.payload._fill_down(s.children[1], v)
        return replace(s, v=v, children=(fs, ps))

    def _derivative(self, which: str, fs: RobotState, ps: RobotState) -> FloatArray | None:
        d = self.dJ_ if which == "J" else self.dG_
        shape = self._shape(which)
        if d is None:
            return None
        if d == "complex-step":
            return _complex_step(self, which, fs, ps, shape)
        out = as_array(d(fs, ps), f"d{which}(fingers, payload) of {self.name!r}", shape, batch=False)
        check_finite(out, f"d{which} of {self.name!r}")
        return out

    def _dX(self, s: RobotState) -> FloatArray:
        fs, ps = s.children
        return _map_dot(s.Jinv, s.X, self._derivative("J", fs, ps), self._derivative("G", fs, ps))

    def _terms(self, s: RobotState) -> NodeTerms:
        fs, ps = s.children
        return attach_terms(fs.terms, ps.terms, s.X, s.dX)

    def _gravity(self, s: RobotState) -> FloatArray:
        fs, ps = s.children
        return ps.gravity + s.X.T @ fs.gravity

    def _errors(self, s: RobotState, x_d: Any, v_d: ArrayLike, a_d: ArrayLike | None
                ) -> tuple[FloatArray, FloatArray, FloatArray]:
        return self.payload._errors(s.children[1], x_d, v_d, a_d)

    def _down(self, s: RobotState, F: FloatArray, ctx: _Context) -> NodeForces:
        F = _with_law(self, s, F, ctx)
        lam = s.Gp @ F
        fN = ctx.internal.get(self)
        if fN is not None:
            lam = lam + self._internal(s, fN, ctx.t)
        fs, ps = s.children
        Ff = s.J.T @ lam
        ch = (self.fingers._down(fs, Ff, ctx), self.payload._down(ps, np.zeros(self.payload.dim), ctx))
        return NodeForces(self, F, ch, f_c=lam)

    def _internal(self, s: RobotState, fN: Any, t: float) -> FloatArray:
        val = fN(s, t) if callable(fN) else fN
        f = as_array(val, f"internal force of {self.name!r}", (self.m,), batch=False)
        check_finite(f, f"internal force of {self.name!r}")
        res = float(np.linalg.norm(s.G @ f))
        scale = float(np.linalg.norm(s.G, 2) * np.linalg.norm(f))
        if res > _INTERNAL_RTOL * max(scale, 1e-300):
            raise InputError(
                f"internal: the force given for {self.name!r} is not internal: |G f_N| = {res:.3g} (it must lie in "
                "the null space of G; see handdyn.internal_force_basis)"
            )
        return f

    def _perturb(self, s: RobotState, h: float) -> RobotState:
        fs = self.fingers._perturb(s.children[0], h)
        ps = self.payload._perturb(s.children[1], h)
        return replace(s, x=ps.x, children=(fs, ps))

    def constraint_forces(self, state: RobotState, finger_forces: ArrayLike) -> FloatArray:
        r"""The constraint forces under given finger forces (the payload moving as its dynamics say):

        .. math:: \lambda = J^{-T}(F_f - M_f\ddot x_f - C_f\dot x_f - N_f), \qquad
                  \ddot x_f = X\dot v_p + \dot Xv_p,\quad \dot v_p = \tilde M^{-1}(X^TF_f - \tilde Cv_p - \tilde N).

        For a hand this is :func:`handdyn.contact_forces`.

        Parameters
        ----------
        state : RobotState
        finger_forces : array-like, shape (n_f,)
            The forces applied in the fingers' coordinates (joint torques for chains).

        Returns
        -------
        ndarray, shape (m,)
        """
        s = _state_of(self, state)
        Ff = as_array(finger_forces, "finger_forces", (self.fingers.dim,), batch=False)
        fs = s.children[0]
        dv = self.forward_dynamics(s, s.X.T @ Ff)
        ddxf = s.X @ dv + s.dX @ s.v
        Mf, Cf, Nf = fs.terms
        Ji = s.Jinv if s.Jinv is not None else np.linalg.inv(s.J)  # hand_robot's state going down keeps X, not J⁻¹
        return Ji.T @ (Ff - Mf @ ddxf - Cf @ fs.v - Nf)


def _complex_step(robot: Attached, which: str, fs: RobotState, ps: RobotState, shape: tuple[int, int]
                  ) -> FloatArray:
    fn = robot.J_ if which == "J" else robot.G_
    fsc, psc = robot.fingers._perturb(fs, _CSTEP), robot.payload._perturb(ps, _CSTEP)
    hint = (f"d{which} of {robot.name!r}: the complex-step derivative needs a {which} callable written in NumPy "
            f"that accepts complex configurations; pass d{which}= explicitly")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", np.exceptions.ComplexWarning)
            out = np.asarray(fn(fsc, psc))
    except (TypeError, ValueError, np.exceptions.ComplexWarning) as exc:
        raise InputError(f"{hint} ({type(exc).__name__}: {exc})") from exc
    if not np.iscomplexobj(out):
        raise InputError(f"{hint} (it returned a real array for a complex configuration)")
    if out.shape != shape:
        raise ShapeError(f"{which}(fingers, payload) of {robot.name!r}: expected shape {shape}, got {out.shape}")
    return np.asarray(out.imag / _CSTEP, dtype=np.float64)



def attach(
    robots: Sequence[Any],
    G: Matrix,
    J: Matrix,
    *,
    dG: Callable[[RobotState, RobotState], ArrayLike] | str | None = None,
    dJ: Callable[[RobotState, RobotState], ArrayLike] | str | None = None,
    pose: Callable[[RobotState], Any] | None = None,
    name: str = "attached",
    _cls: type[Attached] | None = None,
) -> Attached:
    r"""A new robot from robots and a constraint (MLS §6.5.2): fingers and a payload under :math:`J\dot x_f =
    G^Tv_p`, with dynamics :math:`\tilde M\dot v_p + \tilde Cv_p + \tilde N = F` in the payload's coordinates.

    .. math::
        \tilde M = M_p + GJ^{-T}M_fJ^{-1}G^T,\quad
        \tilde C = C_p + GJ^{-T}C_fJ^{-1}G^T + GJ^{-T}M_f\tfrac{d}{dt}(J^{-1}G^T),\quad
        \tilde N = N_p + GJ^{-T}N_f

    (derivation and properties in :mod:`handdyn.control.hierarchy`; :func:`attach_terms` is the formula).

    Parameters
    ----------
    robots : sequence
        The fingers followed by the payload: ``[f_1, ..., f_k, p]``. With k > 1 the fingers are stacked
        (:class:`Stack`, velocities :math:`\dot x_f = (\dot x_1, \dots, \dot x_k)`). Items are robots (attached
        robots included, which builds trees), or a Chain / ChainSet / TendonFinger / RigidBody (wrapped by
        :func:`as_robot`; a RigidBody gets the gravity of the first chain among the fingers, spatial: wrap a planar
        body as ``BodyRobot(body, gravity, planar=True)``).
    G : array-like (d, m) or callable
        Constant, or ``G(fingers_state, payload_state)`` returning (d, m). The callable is evaluated before the
        velocities are known: it must read the configurations (``.x``) only.
    J : array-like (m, n_f) or callable
        Square (m = n_f) and invertible; constant or ``J(fingers_state, payload_state)``.
    dG, dJ : callable or "complex-step", optional
        The time derivatives of callable G and J along the motion, ``dJ(fingers_state, payload_state)`` with the
        velocities filled in (``.v``; a stack's children's states are in ``.children``). Required for callables,
        exactly: handdyn does not difference numerically. ``"complex-step"`` derives them by complex-step
        differentiation (:math:`\dot J = \mathrm{Im}\,J(x + ih\dot x)/h`, h = 1e-30, exact to rounding) for
        callables written in NumPy that accept complex configurations (analytic functions only: no abs, norm,
        comparisons or compiled kernels). Constants have zero derivatives.
    pose : callable, optional
        ``pose(fingers_state)`` returns the payload's configuration (:math:`x_p = g(x_f)`, MLS §6.5.2), used
        when the payload's entry in :meth:`Robot.state_up` is None.
    name : str

    Returns
    -------
    Attached

    Raises
    ------
    ShapeError
        Constant G or J of the wrong shape (J must be (m, n_f) with m = n_f, G (d, m)).
    SingularConfigurationError
        A constant J that is singular or a constant G not of full row rank (callables: at evaluation).

    Examples
    --------
    A lever of inertia 0.5 kg·m² about its axis, seen through massless coordinates x = 0.1 θ at a point 0.1 m from
    the axis (J = 0.1, G = 1), has the effective mass 0.5 / 0.1² = 50 kg:

    >>> import handdyn as hd, numpy as np
    >>> lever = hd.Chain([hd.revolute_twist([0, 0, 1], [0, 0, 0])], np.eye(4), [np.eye(4)],
    ...                  [hd.chains.generalized_inertia(1e-9, 0.5 * np.eye(3))], gravity=(0, 0, 0))
    >>> robot = hd.attach([lever, hd.control.hierarchy.Coordinates(1, "slider")], G=[[1.0]], J=[[0.1]], name="lever")
    >>> s = robot.state_down([[0.0], None], [1.0])
    >>> round(float(s.M[0, 0]), 9)
    50.0
    """
    _cls = Attached if _cls is None else _cls
    rs = list(robots) if isinstance(robots, Sequence) and not isinstance(robots, str) else None
    if rs is None or len(rs) < 2:
        raise InputError("robots: expected the fingers followed by the payload, at least two robots")
    grav = _fingers_gravity(rs[:-1])
    with renamed(obj="robots"):
        fingers_list = [as_robot(r, grav) for r in rs[:-1]]
        payload = as_robot(rs[-1], grav)
    fingers = fingers_list[0] if len(fingers_list) == 1 else Stack(fingers_list, name=f"{name} fingers")
    _check_unique([fingers, payload])
    nf, d = fingers.dim, payload.dim
    m = nf
    _check_derivative("G", G, dG)
    _check_derivative("J", J, dJ)
    if pose is not None and not callable(pose):
        raise InputError(f"pose: expected a callable of the fingers' state, got {type(pose).__name__}")
    Jc = _constant(J, "J", (m, nf), f"a square ({m}, {nf}) matrix (one constraint per finger coordinate), got shape")
    Ji = None if Jc is None else _inverse(Jc, f"J of {name!r}")
    Gc = _constant(G, "G", (d, m), f"shape ({d}, {m}) (payload coordinates x constraints), got")
    Gp = None if Gc is None else _pinv_rows(Gc, f"G of {name!r}")
    robot = _cls.__new__(_cls)
    items: tuple[tuple[str, Any], ...] = (("fingers", fingers), ("payload", payload), ("G_", G if Gc is None else Gc),
                     ("J_", J if Jc is None else Jc), ("dG_", dG), ("dJ_", dJ), ("pose", pose), ("name", str(name)),
                     ("m", m), ("_Gp", Gp), ("_Jinv", Ji))
    for key, val in items:
        object.__setattr__(robot, key, val)
    return robot


def _fingers_gravity(fingers: Sequence[Any]) -> FloatArray | None:
    """The gravity of the first chain among the fingers (for a RigidBody payload given as such), or None."""
    for r in fingers:
        if isinstance(r, Chain | ChainSet):
            return r.gravity
        if isinstance(r, ChainRobot):
            return r.chain.gravity
    return None


def _check_derivative(nm: str, val: Any, deriv: Any) -> None:
    """A callable G or J needs its exact derivative (a callable or "complex-step"); a constant one takes none."""
    if callable(val):
        if deriv is None:
            raise InputError(
                f"d{nm}: {nm} is a callable, so its time derivative is needed for C~ (exactly, not by finite "
                f"differences): pass d{nm}=callable, or d{nm}='complex-step' for a NumPy callable"
            )
        if not (callable(deriv) or deriv == "complex-step"):
            raise InputError(f"d{nm}: expected a callable or 'complex-step', got {deriv!r}")
    elif deriv is not None:
        raise InputError(f"d{nm}: {nm} is constant, its derivative is zero; do not pass d{nm}")


def _constant(val: Any, nm: str, shape: tuple[int, int], expected: str) -> FloatArray | None:
    """A constant G or J as a read-only array of the given shape (None for a callable)."""
    if callable(val):
        return None
    a = as_array(val, nm, (None, None), batch=False)
    check_finite(a, nm)
    if a.shape != shape:
        raise ShapeError(f"{nm}: expected {expected} {a.shape}")
    a = a.copy()
    a.setflags(write=False)
    return a

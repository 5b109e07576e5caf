r"""Simulation of constrained mechanical systems (MLS §6.1): adaptive and fixed-step integration, stabilisation.

The state is :math:`(q, \dot q) \in \mathbb R^{2n}` and the vector field is MLS (6.5) with the multipliers of
(6.6). The index-reduced equations keep :math:`A\dot q = 0` only up to integration error, and a holonomic
constraint h(q) = 0 drifts like the integral of that error. Two remedies are offered:

* **Baumgarte** (1972): the acceleration constraint :math:`A\ddot q + \dot A\dot q = 0` is replaced by

  .. math:: A\ddot q + \dot A\dot q + 2\alpha A\dot q + \beta^2 h(q) = 0,

  so that the residuals obey :math:`\ddot e + 2\alpha\dot e + \beta^2e = 0` and decay (the position term only on
  the rows of A that are :math:`\partial h/\partial q`). Critically damped for α = β.
* **Projection**: after every fixed step, or at every output time of the adaptive integrator, the state is
  projected back onto :math:`h(q) = 0, A(q)\dot q = 0` (:func:`handdyn.project`), and integration restarts.

The result records the trajectory and, at every recorded time, the multipliers, :math:`\|h(q)\|`,
:math:`\|A\dot q\|` and the energy (when the system has an energy callable).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array, check_finite
from ..errors import ConstraintViolationError, InputError
from ._integrate import integrate
from ._kkt import _solve_core, constrained_dynamics
from ._reduce import ReducedSystem, _reduced_core, project
from ._system import (
    ConstrainedSystem,
    _forces_arg,
    _h_rows,
    _holonomic,
    _states,
    _terms,
    constraint_residuals,
    mechanical_energy,
)

__all__ = ["SimulationResult", "simulate"]

_STABILIZATION = (None, "baumgarte", "projection", "baumgarte+projection")
_FIXED = ("rk4",)


@dataclass(frozen=True)
class SimulationResult:
    """A simulated trajectory and its constraint and energy figures.

    Attributes
    ----------
    t : ndarray, shape (T,)
    q, dq : ndarray, shape (T, n)
    lam : ndarray, shape (T, k), or None
        Multipliers along the trajectory (None for a reduced system, which has none).
    energy : ndarray, shape (T,), or None
    position_residual : ndarray, shape (T,), or None
        ‖h(q)‖ (None without a holonomic constraint).
    velocity_residual : ndarray, shape (T,), or None
        ‖A(q) q̇‖ (None for a reduced system, where it vanishes by construction).
    method : str
    stabilization : str or None
    nfev : int
        Number of evaluations of the vector field.
    """

    t: FloatArray
    q: FloatArray
    dq: FloatArray
    lam: FloatArray | None
    energy: FloatArray | None
    position_residual: FloatArray | None
    velocity_residual: FloatArray | None
    method: str
    stabilization: str | None
    nfev: int

    @property
    def energy_drift(self) -> float:
        """Largest relative energy change, :math:`\\max_t |E(t) - E(0)| / |E(0)|`."""
        if self.energy is None:
            raise InputError("energy_drift: the system has no energy callable")
        E0 = float(self.energy[0])
        if E0 == 0.0:
            raise InputError("energy_drift: E(0) = 0, a relative drift is undefined; use the energy array")
        return float(np.max(np.abs(self.energy - E0)) / abs(E0))

    @property
    def max_position_residual(self) -> float:
        """:math:`\\max_t \\|h(q(t))\\|`."""
        if self.position_residual is None:
            raise InputError("max_position_residual: the system has no holonomic constraint h(q)")
        return float(np.max(self.position_residual))

    @property
    def max_velocity_residual(self) -> float:
        """:math:`\\max_t \\|A(q)\\dot q\\|`."""
        if self.velocity_residual is None:
            return 0.0
        return float(np.max(self.velocity_residual))

    def __repr__(self) -> str:
        return (
            f"SimulationResult(T={self.t.shape[0]}, n={self.q.shape[1]}, t_final={self.t[-1]:.4g}, "
            f"method={self.method!r}, stabilization={self.stabilization!r}, nfev={self.nfev})"
        )


def _force_fn(F: Any, n: int) -> Callable[[float, FloatArray, FloatArray], FloatArray]:
    if F is None:
        zero = np.zeros(n)
        return lambda t, q, dq: zero
    if callable(F):

        def f(t: float, q: FloatArray, dq: FloatArray) -> FloatArray:
            v = as_array(F(t, q, dq), "F(t, q, dq)", (n,), batch=False)
            return v

        return f
    Fa = as_array(F, "F", (n,), batch=False)
    check_finite(Fa, "F")
    return lambda t, q, dq: Fa


def _step_grid(t_final: float, dt: float) -> FloatArray:
    """The output times of a fixed-step run: every step, the last one shortened to end at ``t_final``."""
    steps = int(np.ceil(t_final / dt - 1e-12))
    return np.minimum(np.arange(steps + 1) * dt, t_final)


def simulate(
    system: ConstrainedSystem | ReducedSystem,
    q0: ArrayLike,
    dq0: ArrayLike,
    t_final: float,
    *,
    F: ArrayLike | Callable[[float, FloatArray, FloatArray], ArrayLike] | None = None,
    rtol: float = 1e-8,
    atol: float = 1e-10,
    method: str = "DOP853",
    dt: float | None = None,
    t_eval: ArrayLike | None = None,
    samples: int = 501,
    stabilization: str | None = None,
    baumgarte: tuple[float, float] = (10.0, 10.0),
    max_step: float = np.inf,
    initial_tol: float = 1e-8,
    project_tol: float = 1e-12,
) -> SimulationResult:
    r"""Integrate a constrained (or reduced) system from :math:`(q_0, \dot q_0)` over :math:`[0, t_f]`.

    Parameters
    ----------
    system : ConstrainedSystem or ReducedSystem
        A reduced system (:func:`handdyn.reduce_system`, or the symbolic Lagrange–d'Alembert equations) is
        integrated in :math:`(q, \dot q_1)`; ``dq0`` may then be the full velocity (it must be admissible) or
        :math:`\dot q_1`.
    q0, dq0 : array-like, shape (n,)
        Initial state; it must satisfy the constraints to ``initial_tol`` (use :func:`handdyn.project`).
    t_final : float
    F : array-like of shape (n,), or callable ``F(t, q, dq) -> (n,)``, optional
        Applied generalised forces (default zero).
    rtol, atol : float
        Tolerances of the adaptive integrator.
    method : str
        A :func:`scipy.integrate.solve_ivp` method (``"DOP853"``, ``"RK45"``, ``"Radau"``, ...) or ``"rk4"``, the
        classical fixed-step Runge–Kutta method (then ``dt`` is required and every step is recorded).
    dt : float, optional
        Step of ``"rk4"``.
    t_eval : array-like, shape (T,), optional
        Output times of the adaptive integrator (default ``samples`` equispaced times).
    samples : int
    stabilization : {None, "baumgarte", "projection", "baumgarte+projection"}
    baumgarte : (alpha, beta)
        Gains of :math:`A\ddot q + \dot A\dot q + 2\alpha A\dot q + \beta^2 h = 0`, in 1/s (default (10, 10):
        residuals decay critically damped with a time constant of 0.1 s; scale them to the system's time scale).
    max_step : float
        Largest step of the adaptive integrator.
    initial_tol : float
        Largest admissible :math:`\|h(q_0)\|` and :math:`\|A\dot q_0\|/\max(1, \|\dot q_0\|)`.
    project_tol : float
        Tolerance of the projection onto h = 0.

    Returns
    -------
    SimulationResult

    Raises
    ------
    ConstraintViolationError
        If the initial state violates the constraints.
    SolverError
        If the integrator fails.
    """
    if not isinstance(system, ConstrainedSystem | ReducedSystem):
        raise InputError(f"system: expected a ConstrainedSystem or ReducedSystem, got {type(system).__name__}")
    if stabilization not in _STABILIZATION:
        raise InputError(f"stabilization: expected one of {_STABILIZATION}, got {stabilization!r}")
    t_final, fixed, te = _output_times(t_final, method, dt, t_eval, samples)
    if isinstance(system, ReducedSystem):
        if stabilization is not None:
            raise InputError("stabilization: a reduced system satisfies its constraints by construction; use None")
        return _simulate_reduced(system, q0, dq0, te, F, fixed, dt, method, rtol, atol, max_step, initial_tol)

    q0a, dq0a, k = _initial_state(system, q0, dq0, initial_tol)
    n = q0a.shape[0]
    fF = _force_fn(F, n)
    rhs = _vector_field(system, q0a, k, fF, stabilization, baumgarte)
    post = _projector(system, n, project_tol) if stabilization in ("projection", "baumgarte+projection") else None
    y0 = np.concatenate([q0a, dq0a])
    ts, ys, nfev = _run(rhs, y0, te, t_final, fixed, dt, method, rtol, atol, max_step, post)
    q, dq = ys[:, :n], ys[:, n:]
    Fs = (
        np.array([fF(float(t), qi, dqi) for t, qi, dqi in zip(ts, q, dq)])
        if callable(F)
        else _forces_arg(F, (ts.shape[0],), n)
    )
    lam = constrained_dynamics(system, q, dq, Fs)[1] if k else np.zeros((ts.shape[0], 0))
    pos_r, vel_r = constraint_residuals(system, q, dq)
    return _result(system, ts, q, dq, lam, (pos_r, vel_r), method, stabilization, nfev)


def _result(system: Any, ts: FloatArray, q: FloatArray, dq: FloatArray, lam: FloatArray | None,
            residuals: tuple[FloatArray | None, FloatArray | None], method: str, stabilization: str | None,
            nfev: int) -> SimulationResult:
    """The :class:`SimulationResult` of a run, with the mechanical energy along it when the system has one."""
    energy = mechanical_energy(system, q, dq) if system.energy is not None else None
    return SimulationResult(
        t=ts,
        q=q,
        dq=dq,
        lam=lam,
        energy=None if energy is None else np.array(energy, dtype=float),
        position_residual=residuals[0],
        velocity_residual=residuals[1],
        method=method,
        stabilization=stabilization,
        nfev=nfev,
    )


def _output_times(
    t_final: float, method: str, dt: float | None, t_eval: ArrayLike | None, samples: int
) -> tuple[float, bool, FloatArray]:
    """Check the time arguments of :func:`simulate`: ``(t_final, fixed-step?, output times of the adaptive run)``."""
    t_final = float(t_final)
    if not (np.isfinite(t_final) and t_final > 0):
        raise InputError(f"t_final: expected a positive time, got {t_final}")
    fixed = method in _FIXED
    if fixed:
        if dt is None or not (np.isfinite(dt) and dt > 0):
            raise InputError(f"dt: method {method!r} is fixed-step and needs a positive step dt, got {dt!r}")
    elif dt is not None:
        raise InputError(f"dt: only used by the fixed-step methods {_FIXED}, not by {method!r}")
    if t_eval is None:
        if int(samples) < 2:
            raise InputError(f"samples: expected at least 2 output times, got {samples}")
        return t_final, fixed, np.linspace(0.0, t_final, int(samples))
    te = as_array(t_eval, "t_eval", (None,), batch=False)
    if te.shape[0] < 2 or te[0] != 0.0 or abs(te[-1] - t_final) > 1e-12 * max(1.0, t_final) or np.any(np.diff(te) <= 0):
        raise InputError("t_eval: expected increasing times from 0 to t_final, at least two of them")
    return t_final, fixed, te


def _initial_state(
    system: ConstrainedSystem, q0: ArrayLike, dq0: ArrayLike, initial_tol: float
) -> tuple[FloatArray, FloatArray, int]:
    """The checked initial state (one state, on the constraints to ``initial_tol``) and the number k of rows of A."""
    q0a, dq0a = _states(system, q0, dq0, "dq0")
    if q0a.ndim != 1:
        raise InputError(f"q0, dq0: expected one initial state of shape (n,), got batch shape {q0a.shape[:-1]}")
    check_finite(q0a, "q0")
    check_finite(dq0a, "dq0")
    t0 = _terms(system, q0a, dq0a)  # checks every callable's output shape once
    pos, vel = constraint_residuals(system, q0a, dq0a)
    if pos is not None and float(pos) > initial_tol:
        raise ConstraintViolationError(
            f"q0: violates the holonomic constraint, |h(q0)| = {float(pos):.3g} > initial_tol = {initial_tol:g} "
            "(hd.project(system, q0, dq0) gives a consistent state)"
        )
    if float(vel) > initial_tol * max(1.0, float(np.linalg.norm(dq0a))):
        raise ConstraintViolationError(
            f"dq0: violates the velocity constraint, |A(q0) dq0| = {float(vel):.3g} > initial_tol = {initial_tol:g} "
            "(hd.project(system, q0, dq0) gives a consistent state)"
        )
    return q0a, dq0a, t0.A.shape[-2]


def _vector_field(
    system: ConstrainedSystem,
    q0: FloatArray,
    k: int,
    fF: Callable[[float, FloatArray, FloatArray], FloatArray],
    stabilization: str | None,
    baumgarte: tuple[float, float],
) -> Callable[[float, FloatArray], FloatArray]:
    """MLS (6.5)–(6.6) as :math:`\\dot y = f(t, y)` on :math:`y = (q, \\dot q)`, with the Baumgarte terms if asked."""
    n = q0.shape[0]
    baum = stabilization in ("baumgarte", "baumgarte+projection")
    alpha, beta = (float(x) for x in baumgarte)
    rows: list[int] | None = None
    if system.holonomic is not None:
        rows = list(_h_rows(system, k, _holonomic(system, q0).shape[-1]))
    dep, rc = system.dependent, system.rcond

    def rhs(t: float, y: FloatArray) -> FloatArray:
        q, dq = y[:n], y[n:]
        tm = _terms(system, q, dq)
        r = fF(t, q, dq) - tm.C @ dq - tm.N
        c = tm.Adot @ dq
        if baum:
            c = c + 2.0 * alpha * (tm.A @ dq)
            if rows is not None:
                c[rows] += beta**2 * _holonomic(system, q)
        ddq = _solve_core(tm.M, tm.A, r, c, dep, rc).ddq
        return np.concatenate([dq, ddq])

    return rhs


def _projector(system: ConstrainedSystem, n: int, project_tol: float) -> Callable[[FloatArray], FloatArray]:
    """The projection of a state :math:`y = (q, \\dot q)` onto the constraints (:func:`project`)."""

    def post(y: FloatArray) -> FloatArray:
        q, dq = project(system, y[:n], y[n:], tol=project_tol)
        return np.concatenate([q, dq])

    return post


def _run(
    rhs: Callable[[float, FloatArray], FloatArray],
    y0: FloatArray,
    te: FloatArray,
    t_final: float,
    fixed: bool,
    dt: float | None,
    method: str,
    rtol: float,
    atol: float,
    max_step: float,
    post: Callable[[FloatArray], FloatArray] | None = None,
) -> tuple[FloatArray, FloatArray, int]:
    """Integrate: fixed steps recorded at every step up to ``t_final``, or the adaptive method at the times ``te``."""
    if fixed:
        grid = _step_grid(t_final, float(dt))  # type: ignore[arg-type]
        return integrate(rhs, y0, grid, method="rk4", dt=dt, post=post, who="simulate")
    return integrate(rhs, y0, te, method=method, rtol=rtol, atol=atol, max_step=max_step, post=post, who="simulate")


def _simulate_reduced(
    system: ReducedSystem,
    q0: ArrayLike,
    dq0: ArrayLike,
    te: FloatArray,
    F: Any,
    fixed: bool,
    dt: float | None,
    method: str,
    rtol: float,
    atol: float,
    max_step: float,
    initial_tol: float,
) -> SimulationResult:
    n, m, ind = system.n, system.m, list(system.independent)
    q0a = as_array(q0, "q0", (n,), batch=False)
    d = np.asarray(dq0, dtype=float)
    P0 = np.asarray(system.velocity_map(q0a), dtype=float)
    if d.shape == (n,):
        dq1 = d[ind]
        err = float(np.linalg.norm(P0 @ dq1 - d))
        if err > initial_tol * max(1.0, float(np.linalg.norm(d))):
            raise ConstraintViolationError(
                f"dq0: is not an admissible velocity of the reduced system (|P dq0[independent] - dq0| = {err:.3g})"
            )
    elif d.shape == (m,):
        dq1 = d
    else:
        raise InputError(
            f"dq0: expected shape ({n},) (full velocity) or ({m},) (independent velocities), got {d.shape}"
        )
    check_finite(q0a, "q0")
    check_finite(dq1, "dq0")
    fF = _force_fn(F, n)

    def vel(q: FloatArray, dq1: FloatArray) -> FloatArray:
        return np.asarray(system.velocity_map(q), dtype=float) @ dq1

    def rhs(t: float, y: FloatArray) -> FloatArray:
        q, d1 = y[:n], y[n:]
        dq = vel(q, d1)
        dd1 = _reduced_core(system, q, d1, np.asarray(fF(t, q, dq), dtype=float))
        return np.concatenate([dq, dd1])

    ts, ys, nfev = _run(rhs, np.concatenate([q0a, dq1]), te, float(te[-1]), fixed, dt, method, rtol, atol, max_step)
    q = ys[:, :n]
    P = np.asarray(system.velocity_map(q), dtype=float)
    if P.shape != (ts.shape[0], n, m):
        P = np.stack([np.asarray(system.velocity_map(qi), dtype=float) for qi in q])
    dq = np.einsum("tim,tm->ti", P, ys[:, n:])
    return _result(system, ts, q, dq, None, (None, None), method, None, nfev)

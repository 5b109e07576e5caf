r"""The one ODE integrator behind every simulator of handdyn (constrained systems, the hand–object system, redundant
grasps): fixed-step classical Runge–Kutta or SciPy's adaptive :func:`scipy.integrate.solve_ivp`, with an optional
projection of the state after every fixed step or at every output time.

The vector field is :math:`\dot y = f(t, y)` on :math:`\mathbb R^n`; simulators on a Lie group (the object's pose
on SE(3)) integrate in local coordinates and re-base in ``post``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array, as_scalar, check_choice
from ..errors import InputError, SolverError

__all__ = ["ADAPTIVE_METHODS", "Integration", "integrate"]

#: The adaptive methods of :func:`scipy.integrate.solve_ivp` that :func:`integrate` accepts (plus ``"rk4"``).
ADAPTIVE_METHODS: tuple[str, ...] = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")

VectorField = Callable[[float, FloatArray], FloatArray]


class Integration(NamedTuple):
    """What :func:`integrate` returns: the output times ``t`` (T,), the states ``y`` (T, n), and the number of
    evaluations of the vector field ``nfev``."""

    t: FloatArray
    y: FloatArray
    nfev: int


def integrate(
    f: VectorField,
    y0: ArrayLike,
    t_eval: ArrayLike,
    *,
    method: str = "DOP853",
    dt: float | None = None,
    rtol: float = 1e-9,
    atol: float = 1e-11,
    max_step: float = np.inf,
    post: Callable[[FloatArray], FloatArray] | None = None,
    events: Sequence[Callable[[float, FloatArray], float]] = (),
    who: str = "integrate",
) -> Integration:
    r"""Integrate :math:`\dot y = f(t, y)` from ``y0`` at ``t_eval[0]``, recording the state at every ``t_eval``.

    Parameters
    ----------
    f : callable ``f(t, y) -> dy``
    y0 : array-like, shape (n,)
    t_eval : array-like, shape (T,)
        Increasing output times; the first is the initial time.
    method : str
        ``"rk4"`` (classical fourth-order Runge–Kutta with steps of at most ``dt`` that land on every output time)
        or an adaptive method of :func:`scipy.integrate.solve_ivp` (:data:`ADAPTIVE_METHODS`).
    dt : float
        The fixed step of ``"rk4"`` (required there, ignored otherwise).
    rtol, atol, max_step : float
        Tolerances and the largest step of the adaptive methods.
    post : callable ``post(y) -> y``, optional
        A projection applied after every fixed step, or at every output time of an adaptive method (integration then
        restarts from the projected state with the last step size).
    events : sequence of callables ``event(t, y) -> float``
        Event functions of :func:`scipy.integrate.solve_ivp` (adaptive methods only, without ``post``); a terminal
        one (attribute ``terminal = True``) ends the integration at its zero, and the returned ``t`` then stops
        before ``t_eval[-1]``.
    who : str
        The caller's name, used in error messages.

    Returns
    -------
    Integration
        ``(t, y, nfev)`` with ``y`` of shape (T, n).
    """
    if not callable(f):
        raise InputError(f"f: expected a callable f(t, y) -> dy, got {type(f).__name__}")
    y = np.array(as_array(y0, "y0", (None,), batch=False, finite=True))
    if not y.size:
        raise InputError("y0: expected at least one state component, got an empty array")
    te = as_array(t_eval, "t_eval", (None,), batch=False, finite=True)
    if te.shape[0] < 1 or np.any(np.diff(te) <= 0):
        raise InputError(f"t_eval: expected at least one time, increasing, got {te.shape[0]} times")
    check_choice(method, "method", ("rk4", *ADAPTIVE_METHODS))
    if dt is not None:
        dt = as_scalar(dt, "dt", positive=True)
    rtol, atol = as_scalar(rtol, "rtol", positive=True), as_scalar(atol, "atol", positive=True)
    max_step = as_scalar(max_step, "max_step", positive=True, allow_inf=True)
    if method == "rk4":
        if dt is None or not np.isfinite(dt) or dt <= 0:
            raise InputError(f"{who}: method 'rk4' needs a step dt > 0, got {dt!r}")
        if events:
            raise InputError(f"{who}: events need an adaptive method, not 'rk4'")
        return _rk4(f, y, te, float(dt), post)
    if method not in ADAPTIVE_METHODS:
        raise InputError(f"{who}: method expected 'rk4' or one of {ADAPTIVE_METHODS}, got {method!r}")
    if events and post is not None:
        raise InputError(f"{who}: events and a projection (post) cannot be combined")
    return _adaptive(f, y, te, method, rtol, atol, max_step, post, list(events), who)


def _rk4(
    f: VectorField, y: FloatArray, te: FloatArray, dt: float, post: Callable[[FloatArray], FloatArray] | None
) -> Integration:
    ys = np.empty((te.shape[0], y.shape[0]))
    ys[0] = y
    t, nfev = float(te[0]), 0
    for i in range(1, te.shape[0]):
        t_next = float(te[i])
        while t < t_next - 1e-12:
            h = min(dt, t_next - t)
            k1 = f(t, y)
            k2 = f(t + h / 2, y + h / 2 * k1)
            k3 = f(t + h / 2, y + h / 2 * k2)
            k4 = f(t + h, y + h * k3)
            y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            if post is not None:
                y = post(y)
            t = t + h if t + h < t_next - 1e-12 else t_next
            nfev += 4
        ys[i] = y
    return Integration(te, ys, nfev)


def _adaptive(
    f: VectorField,
    y0: FloatArray,
    te: FloatArray,
    method: str,
    rtol: float,
    atol: float,
    max_step: float,
    post: Callable[[FloatArray], FloatArray] | None,
    events: list[Callable[[float, FloatArray], float]],
    who: str,
) -> Integration:
    from scipy.integrate import solve_ivp  # imported here: scipy.integrate costs ~0.3 s at import handdyn

    if post is None:
        sol = solve_ivp(
            f, (te[0], te[-1]), y0, method=method, t_eval=te, rtol=rtol, atol=atol, max_step=max_step,
            events=events or None,
        )
        if sol.status < 0:
            raise SolverError(f"{who}: solve_ivp ({method}) failed: {sol.message}")
        return Integration(sol.t, sol.y.T, int(sol.nfev))
    # Projection: integrate from one output time to the next, project, restart with the last step size.
    ys = np.empty((te.shape[0], y0.shape[0]))
    ys[0] = y0
    y, nfev, h = y0, 0, None
    for i in range(te.shape[0] - 1):
        span = (te[i], te[i + 1])
        kw: dict[str, Any] = {} if h is None else {"first_step": min(h, span[1] - span[0])}
        sol = solve_ivp(f, span, y, method=method, rtol=rtol, atol=atol, max_step=max_step, **kw)
        if not sol.success:
            raise SolverError(f"{who}: solve_ivp ({method}) failed at t = {span[0]:.6g}: {sol.message}")
        nfev += int(sol.nfev)
        if sol.t.shape[0] > 1:
            h = float(sol.t[-1] - sol.t[-2])
        y = post(sol.y[:, -1])
        ys[i + 1] = y
    return Integration(te, ys, nfev)

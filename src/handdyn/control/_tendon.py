r"""Tendon-driven fingers under control (MLS §6.4.3 with §6.5): the joint torques of any controller realised as
tendon tensions with every tendon pulling.

A controller (joint-space computed torque, PD with gravity compensation, the object-space grasp controller, or a
node of a hierarchical controller) asks for joint torques τ; a :class:`TendonDrive` turns them into tensions with
:math:`P(\theta)f = \tau` and :math:`f \ge f_{min}` (:func:`handdyn.tendon_tensions`), or for elastic tendons into
the commanded extensions *e* with :math:`PK(e + h(0) - h(\theta)) = \tau` (:func:`handdyn.elastic_extensions`).
Since :math:`Pf = \tau` exactly, the tendon-driven loop behaves as the ideal loop with joint torques.

When no admissible tensions exist (a torque beyond what the tendons can produce within f_max, or a network that is
not force-closure at the posture), the drive either raises :class:`~handdyn.errors.InfeasibleError`
(``on_infeasible="raise"``, the default) or holds the last feasible tensions and records a :class:`TendonEvent`
(``on_infeasible="hold"``): the fingers then feel :math:`P(\theta)f_{last}`, not the wanted torque, and
``drive.events`` says when and why.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array, check_finite
from ..errors import InfeasibleError, InputError, NotForceClosureError
from ..tendons import (
    TENSION_METHODS,
    TendonNetwork,
    elastic_extensions,
    elastic_tensions,
    tendon_tensions,
    tendon_torques,
    tension_bounds,
)

__all__ = ["TendonDrive", "TendonEvent"]

_POLICIES = ("raise", "hold")


class TendonEvent(NamedTuple):
    """A tick at which the wanted torques could not be realised.

    Attributes
    ----------
    tick : int
        The drive's call count (0 for its first call).
    kind : str
        ``"tensions"`` or ``"extensions"``.
    theta : ndarray, shape (n,), or None
        The posture (None for a constant-P network called without it).
    tau : ndarray, shape (n,)
        The wanted torques.
    held : ndarray, shape (p,)
        What the drive returned: the last feasible tensions (or extensions).
    message : str
        The solver's explanation.
    direction : ndarray or None
        A unit torque direction no admissible tensions can produce as far as τ asks (from
        :class:`~handdyn.errors.InfeasibleError`).
    """

    tick: int
    kind: str
    theta: FloatArray | None
    tau: FloatArray
    held: FloatArray
    message: str
    direction: FloatArray | None


class TendonDrive:
    r"""Realises joint torques as tendon tensions with every tendon pulling (MLS §6.4.3).

    Parameters
    ----------
    network : TendonNetwork
    f_min : float or array-like (p,)
        Smallest tensions, ≥ 0 (N): every tendon stays taut.
    f_max : float or array-like (p,), optional
        Actuator limits.
    method : {"min_norm", "min_max", "internal"}
        As :func:`handdyn.tendon_tensions` (default the minimum-norm tensions, continuous in τ).
    on_infeasible : {"raise", "hold"}
        What to do when no admissible tensions exist: raise :class:`~handdyn.errors.InfeasibleError`, or return
        the last feasible tensions and record a :class:`TendonEvent` in ``events`` (one tick at a time). A
        network that is not force-closure with ``method="internal"`` always raises
        :class:`~handdyn.errors.NotForceClosureError` (a modelling error, not an event).
    stiffness : array-like (p,), optional
        Elastic tendons (:meth:`extensions`): default ``network.stiffness``.
    name : str

    Attributes
    ----------
    events : list of TendonEvent
    last_tensions, last_extensions : ndarray or None
        The last feasible outputs.
    feasible : bool
        Whether the last call realised the wanted torques.

    Examples
    --------
    >>> import handdyn as hd, numpy as np
    >>> finger = hd.systems.planar_tendon_finger()
    >>> drive = hd.TendonDrive(finger.network, f_min=1.0)
    >>> theta = np.array([0.5, 0.3])
    >>> tau = hd.computed_torque(finger.chain, theta, np.zeros(2), theta, np.zeros(2), np.zeros(2), 25.0, 10.0)
    >>> f = drive.tensions(theta, tau)
    >>> bool(np.all(f >= 1.0)), bool(np.allclose(drive.torques(theta, f), tau))
    (True, True)
    """

    def __init__(
        self,
        network: TendonNetwork,
        f_min: ArrayLike = 0.0,
        *,
        f_max: ArrayLike | None = None,
        method: str = "min_norm",
        on_infeasible: str = "raise",
        stiffness: ArrayLike | None = None,
        name: str = "",
    ) -> None:
        if not isinstance(network, TendonNetwork):
            raise InputError(f"network: expected a handdyn.TendonNetwork, got {type(network).__name__}")
        if method not in TENSION_METHODS:
            raise InputError(f"method: expected one of {TENSION_METHODS}, got {method!r}")
        if on_infeasible not in _POLICIES:
            raise InputError(f"on_infeasible: expected one of {_POLICIES}, got {on_infeasible!r}")
        tension_bounds(f_min, f_max, network.n_tendons)  # validates (raises InputError naming f_min / f_max)
        self.network = network
        self.f_min = f_min
        self.f_max = f_max
        self.method = method
        self.on_infeasible = on_infeasible
        self.stiffness = None if stiffness is None else np.asarray(stiffness, dtype=float)
        self.name = str(name) or network.name
        self.events: list[TendonEvent] = []
        self.last_tensions: FloatArray | None = None
        self.last_extensions: FloatArray | None = None
        self.feasible = True
        self.ticks = 0

    def reset(self) -> None:
        """Forget the events, the last feasible outputs and the tick count."""
        self.events.clear()
        self.last_tensions = self.last_extensions = None
        self.feasible = True
        self.ticks = 0

    def _inputs(self, theta: ArrayLike | None, tau: ArrayLike) -> tuple[FloatArray | None, FloatArray]:
        n = self.network.n_joints
        t = None if theta is None else as_array(theta, "theta", (n,))
        tq = as_array(tau, "tau", (n,))
        if t is not None:
            check_finite(t, "theta")
        check_finite(tq, "tau")
        if self.on_infeasible == "hold" and ((t is not None and t.ndim > 1) or tq.ndim > 1):
            raise InputError("theta, tau: on_infeasible='hold' works one tick at a time, got a batch")
        return t, tq

    def _handle(self, kind: str, t: FloatArray | None, tq: FloatArray, exc: InfeasibleError) -> FloatArray:
        tick = self.ticks
        self.ticks += 1
        self.feasible = False
        last = self.last_tensions if kind == "tensions" else self.last_extensions
        where = f"tendon drive {self.name!r}, tick {tick}"
        if self.on_infeasible == "raise":
            raise InfeasibleError(f"{where}: {exc}", direction=exc.direction) from exc
        if last is None:
            raise InfeasibleError(f"{where}: {exc}; no feasible {kind} yet to hold", direction=exc.direction) from exc
        d = None if exc.direction is None else np.array(exc.direction, dtype=float)
        self.events.append(
            TendonEvent(tick, kind, None if t is None else t.copy(), tq.copy(), last.copy(), str(exc), d)
        )
        return last.copy()

    def _realise(self, kind: str, t: FloatArray | None, tq: FloatArray, solve: Callable[[], FloatArray]) -> FloatArray:
        """Run the solver of ``kind`` ("tensions" or "extensions") for one call: on success count the tick and keep
        a single output as the last feasible one; when no admissible output exists, :meth:`_handle` it."""
        try:
            out = solve()
        except NotForceClosureError:
            raise
        except InfeasibleError as exc:
            return self._handle(kind, t, tq, exc)
        self.ticks += 1
        self.feasible = True
        if out.ndim == 1:
            if kind == "tensions":
                self.last_tensions = out.copy()
            else:
                self.last_extensions = out.copy()
        return out

    def tensions(self, theta: ArrayLike | None, tau: ArrayLike) -> FloatArray:
        r"""Tensions f with :math:`P(\theta)f = \tau` and :math:`f_{min} \le f\ (\le f_{max})`, shape (..., p).

        Parameters
        ----------
        theta : array-like, shape (..., n), or None
            None only for pulley networks, whose P is constant.
        tau : array-like, shape (..., n)
            (One state at a time with ``on_infeasible="hold"``.)

        Raises
        ------
        InfeasibleError
            ``on_infeasible="raise"`` and no admissible tensions; or ``"hold"`` with no feasible tensions yet.
        """
        t, tq = self._inputs(theta, tau)
        return self._realise(
            "tensions",
            t,
            tq,
            lambda: tendon_tensions(self.network, t, tq, self.f_min, f_max=self.f_max, method=self.method),
        )

    def extensions(self, theta: ArrayLike, tau: ArrayLike) -> FloatArray:
        r"""Commanded extensions e of elastic tendons with :math:`PK(e + h(0) - h(\theta)) = \tau` and tensions
        :math:`K(e + h(0) - h(\theta)) \ge f_{min}`, shape (..., p) (:func:`handdyn.elastic_extensions`; in the
        dynamics :math:`M\ddot\theta + C\dot\theta + N + S(\theta) = Qe` this makes the joints feel τ)."""
        t, tq = self._inputs(theta, tau)
        if t is None:
            raise InputError("theta: required, the extensions of elastic tendons depend on the posture")
        return self._realise(
            "extensions",
            t,
            tq,
            lambda: elastic_extensions(
                self.network, t, tq, self.stiffness, self.f_min, f_max=self.f_max, method=self.method
            ),
        )

    def torques(self, theta: ArrayLike, f: ArrayLike) -> FloatArray:
        r"""The joint torques tensions produce, :math:`\tau = P(\theta)f`, shape (..., n)."""
        return tendon_torques(self.network, theta, f)

    def elastic_tensions(self, theta: ArrayLike, e: ArrayLike) -> FloatArray:
        r"""The tensions of elastic tendons at commanded extensions e, :math:`f = K(e + h(0) - h(\theta))`."""
        return elastic_tensions(self.network, theta, e, self.stiffness)

    def __repr__(self) -> str:
        return (
            f"<TendonDrive {self.name!r}: {self.network.n_tendons} tendons, f_min={self.f_min!r}, "
            f"method={self.method!r}, on_infeasible={self.on_infeasible!r}, {len(self.events)} events>"
        )

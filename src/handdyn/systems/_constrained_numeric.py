r"""The numeric constrained systems of MLS §6.1 with constant inertia: the planar pendulum in Cartesian coordinates,
the vertical rolling disk, the knife edge and MLS's (r, s) example (see :mod:`handdyn.systems.constrained`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array
from ..constrained import ConstrainedSystem, multipliers
from ..errors import InputError
from ._constrained_util import _RS_PRESETS, _constant_inertia, _nonneg, _positive, _q

__all__ = [
    "KnifeEdge",
    "PlanarPendulum",
    "RollingDisk",
    "knife_edge",
    "planar_pendulum",
    "rolling_disk",
    "rs_example",
]


# --------------------------------------------------------------------------------------------------------------
# The planar pendulum in Cartesian coordinates (MLS Example 6.1)
# --------------------------------------------------------------------------------------------------------------


@dataclass(frozen=True, repr=False)
class PlanarPendulum(ConstrainedSystem):
    """A point mass m on a massless rod of length l about the origin, q = (x, y), y up, gravity −y."""

    m: float = 1.0
    l: float = 1.0
    g: float = 9.81

    def tension(self, q: ArrayLike, dq: ArrayLike, F: ArrayLike | None = None) -> FloatArray:
        r"""The rod tension, positive when the rod pulls the mass towards the pivot, negative when it pushes.

        The constraint force on the mass is :math:`-A^T\lambda = -\lambda(x, y)`, of magnitude
        :math:`|\lambda|\,\|(x, y)\|`, towards the pivot for λ > 0:

        .. math:: T = \lambda\,\|(x, y)\| = \frac{m(\dot x^2 + \dot y^2 - g y)}{l}\ \text{on}\ x^2 + y^2 = l^2,

        i.e. m g hanging at rest and m g + m v²/l at the bottom of a swing with speed v.

        Parameters
        ----------
        q, dq : array-like, shape (..., 2)
        F : array-like, shape (..., 2), optional

        Returns
        -------
        ndarray, shape (...)
        """
        lam = multipliers(self, q, dq, F)
        return lam[..., 0] * np.linalg.norm(np.broadcast_to(_q(q), lam.shape[:-1] + (2,)), axis=-1)


def planar_pendulum(m: float = 1.0, l: float = 1.0, g: float = 9.81) -> PlanarPendulum:
    r"""The planar pendulum in Cartesian coordinates (MLS Example 6.1).

    .. math::
        L = \tfrac12m(\dot x^2 + \dot y^2) - mgy,\qquad h(q) = \tfrac12(x^2 + y^2 - l^2) = 0,\qquad
        A = \partial h/\partial q = [x\ \ y].

    Parameters
    ----------
    m : float
        Mass of the bob, kg.
    l : float
        Rod length, m.
    g : float
        Gravitational acceleration, m/s² (along −y).

    Returns
    -------
    PlanarPendulum
        With ``.tension(q, dq)``, ``holonomic`` = h and ``energy`` = T + V.

    Examples
    --------
    >>> pend = planar_pendulum(m=2.0, l=0.5)
    >>> float(pend.tension([0.0, -0.5], [0.0, 0.0]))  # hanging at rest: m g
    19.62
    """
    m, l = _positive(m, "m"), _positive(l, "l")
    g = _nonneg(g, "g")
    Mm = m * np.eye(2)
    Nv = np.array([0.0, m * g])

    def constraint(q: ArrayLike) -> FloatArray:
        return _q(q)[..., None, :]

    def constraint_dot(q: ArrayLike, dq: ArrayLike) -> FloatArray:
        return np.broadcast_to(_q(dq), np.broadcast_shapes(np.shape(q), np.shape(dq)))[..., None, :]

    def h(q: ArrayLike) -> FloatArray:
        qa = _q(q)
        return (0.5 * (np.sum(qa**2, axis=-1) - l**2))[..., None]

    def potential(q: ArrayLike) -> FloatArray:
        return m * g * _q(q)[..., 1]

    return PlanarPendulum(
        **_constant_inertia(Mm, potential, Nv),
        constraint=constraint,
        constraint_dot=constraint_dot,
        k=1,
        holonomic=h,
        coordinates=("x", "y"),
        name="planar pendulum",
        m=m,
        l=l,
        g=g,
    )


# --------------------------------------------------------------------------------------------------------------
# The vertical rolling disk (MLS Example 6.2)
# --------------------------------------------------------------------------------------------------------------


@dataclass(frozen=True, repr=False)
class RollingDisk(ConstrainedSystem):
    """A vertical disk rolling without slipping, q = (x, y, θ, φ): contact point, heading, rolling angle."""

    m: float = 1.0
    radius: float = 1.0
    I_roll: float = 0.5
    I_steer: float = 0.25

    @property
    def independent(self) -> tuple[int, int]:
        """The partition of the Lagrange–d'Alembert equations: q1 = (θ, φ), q2 = (x, y) (A2 = I)."""
        return (2, 3)

    def generalized_force(self, steer: ArrayLike = 0.0, drive: ArrayLike = 0.0) -> FloatArray:
        """F = (0, 0, τ_steer, τ_drive): a steering torque about the vertical axis and a driving torque about the axle.

        Returns
        -------
        ndarray, shape (..., 4)
        """
        s, d = np.broadcast_arrays(as_array(steer, "steer", finite=True), as_array(drive, "drive", finite=True))
        z = np.zeros_like(s)
        return np.stack([z, z, s, d], axis=-1)


def rolling_disk(
    m: float = 1.0, radius: float = 1.0, I_roll: float | None = None, I_steer: float | None = None
) -> RollingDisk:
    r"""The vertical disk rolling on a plane without slipping (MLS Example 6.2).

    .. math::
        L = \tfrac12m(\dot x^2 + \dot y^2) + \tfrac12I_s\dot\theta^2 + \tfrac12I_r\dot\phi^2,\qquad
        A(q) = \begin{bmatrix}1 & 0 & 0 & -\rho\cos\theta\\ 0 & 1 & 0 & -\rho\sin\theta\end{bmatrix},

    two nonholonomic constraints :math:`\dot x = \rho\cos\theta\,\dot\phi`, :math:`\dot y = \rho\sin\theta\,\dot\phi`.
    The Lagrange–d'Alembert equations for q1 = (θ, φ) are :math:`I_s\ddot\theta = \tau_s`,
    :math:`(I_r + m\rho^2)\ddot\phi = \tau_d`. (Some slide sets swap the labels of the two inertias and torques;
    here θ is the heading, about the vertical, and φ the rolling angle, about the axle.) λ = −m(ẍ, ÿ): the
    ground's horizontal contact force on the disk is −λ.

    Parameters
    ----------
    m : float
        Mass, kg.
    radius : float
        ρ, m.
    I_roll : float, optional
        Inertia about the axle (default m ρ²/2, a uniform disk).
    I_steer : float, optional
        Inertia about the vertical diameter (default m ρ²/4).

    Returns
    -------
    RollingDisk
    """
    m, rho = _positive(m, "m"), _positive(radius, "radius")
    Ir = m * rho**2 / 2 if I_roll is None else _positive(I_roll, "I_roll")
    Is = m * rho**2 / 4 if I_steer is None else _positive(I_steer, "I_steer")
    Mm = np.diag([m, m, Is, Ir])

    def constraint(q: ArrayLike) -> FloatArray:
        th = _q(q)[..., 2]
        A = np.zeros(th.shape + (2, 4))
        A[..., 0, 0] = 1.0
        A[..., 1, 1] = 1.0
        A[..., 0, 3] = -rho * np.cos(th)
        A[..., 1, 3] = -rho * np.sin(th)
        return A

    def constraint_dot(q: ArrayLike, dq: ArrayLike) -> FloatArray:
        th, dth = np.broadcast_arrays(_q(q)[..., 2], _q(dq)[..., 2])
        Ad = np.zeros(th.shape + (2, 4))
        Ad[..., 0, 3] = rho * np.sin(th) * dth
        Ad[..., 1, 3] = -rho * np.cos(th) * dth
        return Ad

    return RollingDisk(
        **_constant_inertia(Mm),
        constraint=constraint,
        constraint_dot=constraint_dot,
        k=2,
        coordinates=("x", "y", "theta", "phi"),
        name="rolling disk",
        m=m,
        radius=rho,
        I_roll=Ir,
        I_steer=Is,
    )


# --------------------------------------------------------------------------------------------------------------
# The knife edge / kinematic car
# --------------------------------------------------------------------------------------------------------------


@dataclass(frozen=True, repr=False)
class KnifeEdge(ConstrainedSystem):
    """A knife edge (skate, sled, the rear axle of a kinematic car) in the plane, q = (x, y, θ)."""

    m: float = 1.0
    inertia: float = 0.1

    def generalized_force(self, q: ArrayLike, push: ArrayLike = 0.0, torque: ArrayLike = 0.0) -> FloatArray:
        """F = (push cos θ, push sin θ, torque): a force along the blade and a torque about the vertical.

        Returns
        -------
        ndarray, shape (..., 3)
        """
        th = as_array(q, "q", (3,), finite=True)[..., 2]
        th, p, t = np.broadcast_arrays(th, as_array(push, "push", finite=True), as_array(torque, "torque", finite=True))
        return np.stack([p * np.cos(th), p * np.sin(th), t], axis=-1)


def knife_edge(m: float = 1.0, inertia: float = 0.1) -> KnifeEdge:
    r"""The knife edge / kinematic car (MLS §6.1): no velocity across the blade.

    .. math::
        L = \tfrac12m(\dot x^2 + \dot y^2) + \tfrac12I\dot\theta^2,\qquad
        A(q) = [-\sin\theta\ \ \cos\theta\ \ 0].

    This is MLS's :math:`\dot y - \dot x\tan\theta = 0` multiplied by cos θ, which is the same constraint where
    cos θ ≠ 0 and stays regular at θ = ±π/2 (the printed form is singular there). Nonholonomic.

    Parameters
    ----------
    m : float
    inertia : float
        I about the vertical axis through the contact point, kg m².

    Returns
    -------
    KnifeEdge
    """
    m, I = _positive(m, "m"), _positive(inertia, "inertia")
    Mm = np.diag([m, m, I])

    def constraint(q: ArrayLike) -> FloatArray:
        th = _q(q)[..., 2]
        return np.stack([-np.sin(th), np.cos(th), np.zeros_like(th)], axis=-1)[..., None, :]

    def constraint_dot(q: ArrayLike, dq: ArrayLike) -> FloatArray:
        th, dth = np.broadcast_arrays(_q(q)[..., 2], _q(dq)[..., 2])
        return np.stack([-np.cos(th) * dth, -np.sin(th) * dth, np.zeros_like(th)], axis=-1)[..., None, :]

    return KnifeEdge(
        **_constant_inertia(Mm),
        constraint=constraint,
        constraint_dot=constraint_dot,
        k=1,
        coordinates=("x", "y", "theta"),
        name="knife edge",
        m=m,
        inertia=I,
    )


# --------------------------------------------------------------------------------------------------------------
# MLS's (r, s) example: the spurious terms
# --------------------------------------------------------------------------------------------------------------


def rs_example(a: Any = "nonintegrable", masses: ArrayLike = (1.0, 1.0, 1.0)) -> ConstrainedSystem:
    r"""MLS's example q = (r, s) ∈ ℝ² × ℝ with :math:`\dot s + a(r)^T\dot r = 0` and L independent of s.

    .. math:: L = \tfrac12(m_1\dot r_1^2 + m_2\dot r_2^2 + m_3\dot s^2),\qquad A = [a_1(r)\ \ a_2(r)\ \ 1].

    Parameters
    ----------
    a : {"nonintegrable", "integrable"} or (a, da)
        ``"nonintegrable"``: a = (0, r1) (:math:`\dot s + r_1\dot r_2 = 0`, not a gradient);
        ``"integrable"``: a = (r2, r1) = ∇(r1 r2), so h = s + r1 r2 (given as ``holonomic``);
        or callables ``a(r) -> (..., 2)`` and ``da(r) -> (..., 2, 2)`` (``da[..., i, j] = ∂a_i/∂r_j``).
    masses : array-like, shape (3,)

    Returns
    -------
    ConstrainedSystem
    """
    ms = as_array(masses, "masses", (3,), batch=False)
    if not np.all(ms > 0) or not np.all(np.isfinite(ms)):
        raise InputError(f"masses: expected positive masses, got {ms}")
    Mm = np.diag(ms)
    hol = None
    if isinstance(a, str):
        if a == "nonintegrable":

            def af(r: FloatArray) -> FloatArray:
                return np.stack([np.zeros_like(r[..., 0]), r[..., 0]], axis=-1)

            def daf(r: FloatArray) -> FloatArray:
                out = np.zeros(r.shape[:-1] + (2, 2))
                out[..., 1, 0] = 1.0
                return out

        elif a == "integrable":

            def af(r: FloatArray) -> FloatArray:
                return np.stack([r[..., 1], r[..., 0]], axis=-1)

            def daf(r: FloatArray) -> FloatArray:
                out = np.zeros(r.shape[:-1] + (2, 2))
                out[..., 0, 1] = out[..., 1, 0] = 1.0
                return out

            def hol(q: ArrayLike) -> FloatArray:
                qa = _q(q)
                return (qa[..., 2] + qa[..., 0] * qa[..., 1])[..., None]

        else:
            raise InputError(f"a: expected one of {_RS_PRESETS} or a pair of callables (a, da), got {a!r}")
        name = f"(r, s) example, {a}"
    else:
        try:
            af, daf = a
        except (TypeError, ValueError) as exc:
            raise InputError(f"a: expected one of {_RS_PRESETS} or a pair of callables (a, da), got {a!r}") from exc
        if not (callable(af) and callable(daf)):
            raise InputError("a: expected a pair of callables (a, da)")
        name = "(r, s) example"

    def constraint(q: ArrayLike) -> FloatArray:
        qa = _q(q)
        av = np.asarray(af(qa[..., :2]), dtype=float)
        return np.concatenate([av, np.ones(av.shape[:-1] + (1,))], axis=-1)[..., None, :]

    def constraint_dot(q: ArrayLike, dq: ArrayLike) -> FloatArray:
        qa, da = np.broadcast_arrays(_q(q), _q(dq))
        adot = np.einsum("...ij,...j->...i", np.asarray(daf(qa[..., :2]), dtype=float), da[..., :2])
        return np.concatenate([adot, np.zeros(adot.shape[:-1] + (1,))], axis=-1)[..., None, :]

    return ConstrainedSystem(
        **_constant_inertia(Mm),
        constraint=constraint,
        constraint_dot=constraint_dot,
        k=1,
        holonomic=hol,
        coordinates=("r1", "r2", "s"),
        name=name,
    )

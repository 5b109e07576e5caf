r"""The constrained systems of MLS §6.1, ready to use: numeric :class:`handdyn.ConstrainedSystem` s with vectorized
NumPy code, and their SymPy models (``*_symbolic()``, a :class:`handdyn.symbolic.LagrangianModel`).

=============================  ==================  =========================================  ===========
system                         q                   constraints                                holonomic
=============================  ==================  =========================================  ===========
:func:`planar_pendulum`        (x, y)              x ẋ + y ẏ = 0  (h = (x² + y² − l²)/2)        yes
:func:`rolling_disk`           (x, y, θ, φ)        ẋ = ρ cos θ φ̇, ẏ = ρ sin θ φ̇                no
:func:`four_bar`               (θ1, θ2, θ3, θ4)    loop closure, three rows (one dof)         yes
:func:`knife_edge`             (x, y, θ)           −sin θ ẋ + cos θ ẏ = 0                     no
:func:`rs_example`             (r1, r2, s)         ṡ + a(r)ᵀṙ = 0                             iff a = ∇φ
=============================  ==================  =========================================  ===========

Every system uses the convention M q̈ + C q̇ + N + Aᵀλ = F of :mod:`handdyn.constrained`, with A as in the table
(the pendulum's A = [x, y] is :math:`\partial h/\partial q`, so its λ is the rod tension divided by l).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array
from ..constrained import ConstrainedSystem, multipliers
from ..errors import InputError, SingularConfigurationError

if TYPE_CHECKING:  # pragma: no cover
    from ..constrained.symbolic import LagrangianModel

__all__ = [
    "FourBar",
    "KnifeEdge",
    "PlanarPendulum",
    "RollingDisk",
    "four_bar",
    "four_bar_symbolic",
    "knife_edge",
    "knife_edge_symbolic",
    "planar_pendulum",
    "planar_pendulum_symbolic",
    "rolling_disk",
    "rolling_disk_symbolic",
    "rs_example",
    "rs_example_symbolic",
]


def _positive(x: float, name: str) -> float:
    v = float(x)
    if not (np.isfinite(v) and v > 0):
        raise InputError(f"{name}: expected a positive number, got {x!r}")
    return v


def _nonneg(x: float, name: str) -> float:
    v = float(x)
    if not (np.isfinite(v) and v >= 0):
        raise InputError(f"{name}: expected a non-negative number, got {x!r}")
    return v


def _q(x: ArrayLike) -> FloatArray:
    return np.asarray(x, dtype=float)


class _PlanarChain:
    r"""Closed-form dynamics of a planar chain of revolute joints (the chain of :func:`handdyn.planar_chain`).

    With joint positions :math:`p_j`, centres of mass :math:`c_i` and :math:`u_{ij} = c_i - p_j` (j ≤ i, else 0):
    :math:`M_{jk} = \sum_i m_iu_{ij}\cdot u_{ik} + I_i[j, k \le i]`, and since
    :math:`\partial u_{ij}/\partial q_l = \hat z\times u_{i,\max(j,l)}` (l ≤ i),
    :math:`\partial M_{jk}/\partial q_l =
    \sum_i m_i\big(u_{i,\max(j,l)}\times u_{ik} + u_{i,\max(k,l)}\times u_{ij}\big)` (planar cross products);
    C from the Christoffel symbols, gravity :math:`N_j = g\sum_i m_i(u_{ij})_x` for
    gravity along −y. A few vectorized NumPy operations, checked against :func:`handdyn.dynamics_terms`.
    """

    def __init__(self, L: FloatArray, m: FloatArray, r: FloatArray, I: FloatArray, g: float) -> None:
        self.L, self.m, self.r, self.I, self.g = L, m, r, I, g
        n = L.shape[0]
        ar = np.arange(n)
        self.mask = (ar[:, None] >= ar[None, :]).astype(float)  # [i, j]: j <= i
        self.imax = np.maximum.outer(ar, ar)  # [j, l] -> max(j, l)
        self.M_rot = np.einsum("i,ij,ik->jk", I, self.mask, self.mask)

    def _u(self, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        phi = np.cumsum(q, axis=-1)
        e = np.stack([np.cos(phi), np.sin(phi)], axis=-1)
        seg = self.L[:, None] * e
        p = np.cumsum(seg, axis=-2) - seg  # joint positions p_j = sum_{a<j} l_a e_a
        c = p + (self.r * self.L)[:, None] * e
        u = (c[..., :, None, :] - p[..., None, :, :]) * self.mask[:, :, None]
        return u, c

    def mass(self, q: FloatArray, u: FloatArray | None = None) -> FloatArray:
        u = self._u(q)[0] if u is None else u
        return np.einsum("i,...ija,...ika->...jk", self.m, u, u) + self.M_rot

    def coriolis(self, q: FloatArray, dq: FloatArray, u: FloatArray | None = None) -> FloatArray:
        u = self._u(q)[0] if u is None else u
        U = u[..., :, self.imax, :]  # [i, j, l] -> u_{i, max(j, l)}
        X = U[..., None, 0] * u[..., :, None, None, :, 1] - U[..., None, 1] * u[..., :, None, None, :, 0]
        dM = np.einsum("i,...ijlk->...jkl", self.m, X) + np.einsum("i,...iklj->...jkl", self.m, X)
        # C_ij = 1/2 sum_k (dM_ij/dq_k + dM_ik/dq_j - dM_kj/dq_i) dq_k   (MLS (4.22))
        a = np.einsum("...ijk,...k->...ij", dM, dq)
        b = np.einsum("...ikj,...k->...ij", dM, dq)
        c = np.einsum("...kji,...k->...ij", dM, dq)
        return 0.5 * (a + b - c)

    def gravity(self, q: FloatArray, u: FloatArray | None = None) -> FloatArray:
        u = self._u(q)[0] if u is None else u
        return self.g * np.einsum("i,...ij->...j", self.m, u[..., 0])

    def potential(self, q: FloatArray) -> FloatArray:
        _, c = self._u(q)
        return self.g * np.einsum("i,...i->...", self.m, c[..., 1])


def _zeros_nn(n: int) -> Any:
    z = np.zeros((n, n))
    return lambda q, dq: z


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

    def energy(q: ArrayLike, dq: ArrayLike) -> FloatArray:
        return 0.5 * m * np.sum(_q(dq) ** 2, axis=-1) + m * g * _q(q)[..., 1]

    return PlanarPendulum(
        mass=lambda q: Mm,
        coriolis=_zeros_nn(2),
        forces=lambda q, dq: Nv,
        constraint=constraint,
        constraint_dot=constraint_dot,
        n=2,
        k=1,
        holonomic=h,
        energy=energy,
        vectorized=True,
        coordinates=("x", "y"),
        name="planar pendulum",
        m=m,
        l=l,
        g=g,
    )


def planar_pendulum_symbolic(m: Any = None, l: Any = None, g: Any = None) -> LagrangianModel:
    """The SymPy model of :func:`planar_pendulum` (symbols m, l, g unless numbers are given)."""
    import sympy as sp

    from ..constrained.symbolic import LagrangianModel

    m_, l_, g_ = (
        sp.Symbol(s, positive=True) if v is None else sp.sympify(v) for s, v in (("m", m), ("l", l), ("g", g))
    )
    x, y, dx, dy = sp.symbols("x y dx dy")
    L = m_ * (dx**2 + dy**2) / 2 - m_ * g_ * y
    h = sp.Matrix([(x**2 + y**2 - l_**2) / 2])
    return LagrangianModel(L, [x, y], [dx, dy], h.jacobian([x, y]), h)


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
        s, d = np.broadcast_arrays(_q(steer), _q(drive))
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

    def energy(q: ArrayLike, dq: ArrayLike) -> FloatArray:
        d = _q(dq)
        return 0.5 * np.einsum("...i,ij,...j->...", d, Mm, d)

    return RollingDisk(
        mass=lambda q: Mm,
        coriolis=_zeros_nn(4),
        forces=lambda q, dq: np.zeros(4),
        constraint=constraint,
        constraint_dot=constraint_dot,
        n=4,
        k=2,
        energy=energy,
        vectorized=True,
        coordinates=("x", "y", "theta", "phi"),
        name="rolling disk",
        m=m,
        radius=rho,
        I_roll=Ir,
        I_steer=Is,
    )


def rolling_disk_symbolic(
    m: Any = None, radius: Any = None, I_roll: Any = None, I_steer: Any = None
) -> LagrangianModel:
    """The SymPy model of :func:`rolling_disk`, with F = (0, 0, tau_s, tau_d) in the symbols ``tau_s``, ``tau_d``."""
    import sympy as sp

    from ..constrained.symbolic import LagrangianModel

    m_ = sp.Symbol("m", positive=True) if m is None else sp.sympify(m)
    r_ = sp.Symbol("rho", positive=True) if radius is None else sp.sympify(radius)
    Ir = sp.Symbol("I_r", positive=True) if I_roll is None else sp.sympify(I_roll)
    Is = sp.Symbol("I_s", positive=True) if I_steer is None else sp.sympify(I_steer)
    x, y, th, ph = sp.symbols("x y theta phi")
    dx, dy, dth, dph = sp.symbols("dx dy dtheta dphi")
    ts, td = sp.symbols("tau_s tau_d")
    L = m_ * (dx**2 + dy**2) / 2 + Is * dth**2 / 2 + Ir * dph**2 / 2
    A = sp.Matrix([[1, 0, 0, -r_ * sp.cos(th)], [0, 1, 0, -r_ * sp.sin(th)]])
    return LagrangianModel(L, [x, y, th, ph], [dx, dy, dth, dph], A, None, sp.Matrix([0, 0, ts, td]))


# --------------------------------------------------------------------------------------------------------------
# The planar four-bar linkage (MLS Figure 6.1)
# --------------------------------------------------------------------------------------------------------------


@dataclass(frozen=True, repr=False)
class FourBar(ConstrainedSystem):
    """The planar four-bar linkage as a 4-link chain with its loop closed; link 4 is the ground link."""

    lengths: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    masses: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    g: float = 9.81

    def assemble(self, theta1: ArrayLike, branch: int = 1) -> FloatArray:
        r"""A configuration on the loop for a crank angle θ1 (circle intersection; ``branch`` = ±1).

        Joint 1 is at the origin and joint 4 at :math:`(-l_4, 0)`; the angles satisfy all three constraints
        exactly (Σθ = 2π).

        Returns
        -------
        ndarray, shape (..., 4)

        Raises
        ------
        SingularConfigurationError
            If the loop cannot close at this θ1.
        """
        if branch not in (1, -1):
            raise InputError(f"branch: expected +1 or -1, got {branch!r}")
        l1, l2, l3, l4 = self.lengths
        t1 = _q(theta1)
        p2 = np.stack([l1 * np.cos(t1), l1 * np.sin(t1)], axis=-1)
        p4 = np.broadcast_to(np.array([-l4, 0.0]), p2.shape)
        d = p4 - p2
        dist = np.linalg.norm(d, axis=-1)
        a = (l2**2 - l3**2 + dist**2) / (2 * dist)
        hh = l2**2 - a**2
        if np.any(hh < 0) or np.any(dist == 0):
            raise SingularConfigurationError(
                f"theta1: the loop does not close at theta1 = {theta1!r} for the lengths {self.lengths}"
            )
        u = d / dist[..., None]
        perp = np.stack([-u[..., 1], u[..., 0]], axis=-1)
        p3 = p2 + a[..., None] * u + branch * np.sqrt(hh)[..., None] * perp
        phi2 = np.arctan2(p3[..., 1] - p2[..., 1], p3[..., 0] - p2[..., 0])
        phi3 = np.arctan2(p4[..., 1] - p3[..., 1], p4[..., 0] - p3[..., 0])
        return np.stack([t1, phi2 - t1, phi3 - phi2, 2 * np.pi - phi3], axis=-1)

    def velocity(self, q: ArrayLike, dtheta1: ArrayLike) -> FloatArray:
        r"""The admissible velocity with crank rate θ̇1: :math:`\dot q_{2:4} = -A_{:,2:4}^{-1}A_{:,1}\dot\theta_1`.

        Returns
        -------
        ndarray, shape (..., 4)
        """
        A = self.constraint(q)
        d1 = _q(dtheta1)
        try:
            rest = -np.linalg.solve(A[..., 1:], (A[..., 0] * d1[..., None])[..., None])[..., 0]
        except np.linalg.LinAlgError as exc:
            raise SingularConfigurationError(
                "q: the linkage is at a singular (toggle) configuration, the crank rate does not fix the velocity"
            ) from exc
        return np.concatenate([np.broadcast_to(d1[..., None], rest.shape[:-1] + (1,)), rest], axis=-1)


def four_bar(
    lengths: ArrayLike = (0.3, 1.0, 0.8, 1.0), masses: ArrayLike = (1.0, 1.0, 1.0, 1.0), g: float = 9.81
) -> FourBar:
    r"""The planar four-bar linkage (MLS Figure 6.1 and §6.1): q = (θ1, θ2, θ3, θ4), one degree of freedom.

    Four uniform rods form a planar chain (:func:`handdyn.planar_chain`, gravity −y in the plane), whose loop is
    closed by the three holonomic constraints, with :math:`\phi_i = \theta_1 + \dots + \theta_i`,

    .. math::
        h(q) = \Big(\sum_i l_i\cos\phi_i,\ \sum_i l_i\sin\phi_i,\ \theta_1 + \theta_2 + \theta_3 + \theta_4 - 2\pi\Big)
        = 0,\qquad A = \partial h/\partial q:

    the tip of link 4 is back at joint 1 with link 4's orientation fixed, so link 4 is the ground link, from
    (−l4, 0) to the origin. The default lengths make a Grashof crank-rocker (link 1 turns fully). M, C, N are
    those of the open chain :func:`handdyn.planar_chain` (uniform rods; closed-form NumPy, equal to
    :func:`handdyn.dynamics_terms` and so to Pinocchio).

    Parameters
    ----------
    lengths, masses : array-like, shape (4,)
    g : float

    Returns
    -------
    FourBar
        With ``assemble(theta1)`` and ``velocity(q, dtheta1)``.
    """
    L = as_array(lengths, "lengths", (4,), batch=False)
    ms = as_array(masses, "masses", (4,), batch=False)
    if np.any(L <= 0) or np.any(ms <= 0):
        raise InputError(f"lengths, masses: expected positive values, got {L} and {ms}")
    g = _nonneg(g, "g")
    kin = _PlanarChain(L, ms, np.full(4, 0.5), ms * L**2 / 12, g)

    tri = np.tril(np.ones((4, 4)))

    def suffix(x: FloatArray) -> FloatArray:  # x[..., j] -> sum_{i >= j} x[..., i]
        return x @ tri

    def _A(c: FloatArray, s: FloatArray) -> FloatArray:  # c, s = l_i cos(phi_i), l_i sin(phi_i)
        A = np.empty(c.shape[:-1] + (3, 4))
        A[..., 0, :] = -suffix(s)
        A[..., 1, :] = suffix(c)
        A[..., 2, :] = 1.0
        return A

    def _Adot(c: FloatArray, s: FloatArray, dphi: FloatArray) -> FloatArray:
        Ad = np.zeros(c.shape[:-1] + (3, 4))
        Ad[..., 0, :] = -suffix(c * dphi)
        Ad[..., 1, :] = -suffix(s * dphi)
        return Ad

    def constraint(q: ArrayLike) -> FloatArray:
        phi = np.cumsum(_q(q), axis=-1)
        return _A(L * np.cos(phi), L * np.sin(phi))

    def constraint_dot(q: ArrayLike, dq: ArrayLike) -> FloatArray:
        qa, da = np.broadcast_arrays(_q(q), _q(dq))
        phi = np.cumsum(qa, axis=-1)
        return _Adot(L * np.cos(phi), L * np.sin(phi), np.cumsum(da, axis=-1))

    def terms(q: ArrayLike, dq: ArrayLike) -> tuple[FloatArray, ...]:  # all five, trigonometry done once
        qa, da = np.broadcast_arrays(_q(q), _q(dq))
        u, _ = kin._u(qa)
        phi = np.cumsum(qa, axis=-1)
        c, s = L * np.cos(phi), L * np.sin(phi)
        return (
            kin.mass(qa, u),
            kin.coriolis(qa, da, u),
            kin.gravity(qa, u),
            _A(c, s),
            _Adot(c, s, np.cumsum(da, axis=-1)),
        )

    def h(q: ArrayLike) -> FloatArray:
        qa = _q(q)
        phi = np.cumsum(qa, axis=-1)
        return np.stack(
            [np.sum(L * np.cos(phi), axis=-1), np.sum(L * np.sin(phi), axis=-1), np.sum(qa, axis=-1) - 2 * np.pi],
            axis=-1,
        )

    def mass(q: ArrayLike) -> FloatArray:
        return kin.mass(_q(q))

    def coriolis(q: ArrayLike, dq: ArrayLike) -> FloatArray:
        return kin.coriolis(_q(q), _q(dq))

    def forces(q: ArrayLike, dq: ArrayLike) -> FloatArray:
        return kin.gravity(_q(q))

    def energy(q: ArrayLike, dq: ArrayLike) -> FloatArray:
        qa, da = np.broadcast_arrays(_q(q), _q(dq))
        return 0.5 * np.einsum("...i,...ij,...j->...", da, kin.mass(qa), da) + kin.potential(qa)

    return FourBar(
        mass=mass,
        coriolis=coriolis,
        forces=forces,
        constraint=constraint,
        constraint_dot=constraint_dot,
        n=4,
        k=3,
        holonomic=h,
        energy=energy,
        vectorized=True,
        coordinates=("theta1", "theta2", "theta3", "theta4"),
        name="four-bar linkage",
        terms=terms,
        lengths=tuple(float(v) for v in L),  # type: ignore[arg-type]
        masses=tuple(float(v) for v in ms),  # type: ignore[arg-type]
        g=g,
    )


def four_bar_symbolic(lengths: Any = None, masses: Any = None, g: Any = None) -> LagrangianModel:
    """The SymPy model of :func:`four_bar` (L of the chain built from the link kinematics, h and A = dh/dq)."""
    import sympy as sp

    from ..constrained.symbolic import LagrangianModel

    ls = list(sp.symbols("l1:5", positive=True)) if lengths is None else [sp.sympify(v) for v in lengths]
    ms = list(sp.symbols("m1:5", positive=True)) if masses is None else [sp.sympify(v) for v in masses]
    g_ = sp.Symbol("g", positive=True) if g is None else sp.sympify(g)
    q = list(sp.symbols("theta1:5"))
    dq = list(sp.symbols("dtheta1:5"))
    T: sp.Expr = sp.Integer(0)
    V: sp.Expr = sp.Integer(0)
    px: sp.Expr = sp.Integer(0)
    py: sp.Expr = sp.Integer(0)
    phi: sp.Expr = sp.Integer(0)
    dphi: sp.Expr = sp.Integer(0)
    for i in range(4):
        phi, dphi = phi + q[i], dphi + dq[i]
        cx, cy = px + ls[i] / 2 * sp.cos(phi), py + ls[i] / 2 * sp.sin(phi)
        vx = sum(sp.diff(cx, v) * w for v, w in zip(q, dq))
        vy = sum(sp.diff(cy, v) * w for v, w in zip(q, dq))
        T = T + ms[i] * (vx**2 + vy**2) / 2 + ms[i] * ls[i] ** 2 / 12 * dphi**2 / 2
        V = V + ms[i] * g_ * cy
        px, py = px + ls[i] * sp.cos(phi), py + ls[i] * sp.sin(phi)
    phis = [sum(q[: i + 1]) for i in range(4)]
    h = sp.Matrix(
        [
            sum(ls[i] * sp.cos(phis[i]) for i in range(4)),
            sum(ls[i] * sp.sin(phis[i]) for i in range(4)),
            sum(q) - 2 * sp.pi,
        ]
    )
    return LagrangianModel(T - V, q, dq, h.jacobian(q), h)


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
        th = _q(q)[..., 2]
        th, p, t = np.broadcast_arrays(th, _q(push), _q(torque))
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

    def energy(q: ArrayLike, dq: ArrayLike) -> FloatArray:
        d = _q(dq)
        return 0.5 * np.einsum("...i,ij,...j->...", d, Mm, d)

    return KnifeEdge(
        mass=lambda q: Mm,
        coriolis=_zeros_nn(3),
        forces=lambda q, dq: np.zeros(3),
        constraint=constraint,
        constraint_dot=constraint_dot,
        n=3,
        k=1,
        energy=energy,
        vectorized=True,
        coordinates=("x", "y", "theta"),
        name="knife edge",
        m=m,
        inertia=I,
    )


def knife_edge_symbolic(m: Any = None, inertia: Any = None, form: str = "regular") -> LagrangianModel:
    """The SymPy model of :func:`knife_edge`; ``form="tan"`` gives MLS's printed ẏ − ẋ tan θ = 0 instead."""
    import sympy as sp

    from ..constrained.symbolic import LagrangianModel

    m_ = sp.Symbol("m", positive=True) if m is None else sp.sympify(m)
    I_ = sp.Symbol("I", positive=True) if inertia is None else sp.sympify(inertia)
    x, y, th, dx, dy, dth = sp.symbols("x y theta dx dy dtheta")
    L = m_ * (dx**2 + dy**2) / 2 + I_ * dth**2 / 2
    if form == "regular":
        A = sp.Matrix([[-sp.sin(th), sp.cos(th), 0]])
    elif form == "tan":
        A = sp.Matrix([[-sp.tan(th), 1, 0]])
    else:
        raise InputError(f"form: expected 'regular' or 'tan', got {form!r}")
    return LagrangianModel(L, [x, y, th], [dx, dy, dth], A)


# --------------------------------------------------------------------------------------------------------------
# MLS's (r, s) example: the spurious terms
# --------------------------------------------------------------------------------------------------------------

_RS_PRESETS = ("nonintegrable", "integrable")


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
    if np.any(ms <= 0):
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

    def energy(q: ArrayLike, dq: ArrayLike) -> FloatArray:
        d = _q(dq)
        return 0.5 * np.einsum("...i,ij,...j->...", d, Mm, d)

    return ConstrainedSystem(
        mass=lambda q: Mm,
        coriolis=_zeros_nn(3),
        forces=lambda q, dq: np.zeros(3),
        constraint=constraint,
        constraint_dot=constraint_dot,
        n=3,
        k=1,
        holonomic=hol,
        energy=energy,
        vectorized=True,
        coordinates=("r1", "r2", "s"),
        name=name,
    )


def rs_example_symbolic(a: Any = "nonintegrable", masses: Any = None) -> LagrangianModel:
    """The SymPy model of :func:`rs_example`; ``a`` may also be a pair of expressions in the symbols r1, r2."""
    import sympy as sp

    from ..constrained.symbolic import LagrangianModel

    r1, r2, s, dr1, dr2, ds = sp.symbols("r1 r2 s dr1 dr2 ds")
    ms = list(sp.symbols("m1:4", positive=True)) if masses is None else [sp.sympify(v) for v in masses]
    h = None
    if isinstance(a, str):
        if a == "nonintegrable":
            av = [sp.Integer(0), r1]
        elif a == "integrable":
            av = [r2, r1]
            h = sp.Matrix([s + r1 * r2])
        else:
            raise InputError(f"a: expected one of {_RS_PRESETS} or two expressions in r1, r2, got {a!r}")
    else:
        av = [sp.sympify(v) for v in a]
        if len(av) != 2:
            raise InputError(f"a: expected two expressions in r1, r2, got {a!r}")
    L = (ms[0] * dr1**2 + ms[1] * dr2**2 + ms[2] * ds**2) / 2
    return LagrangianModel(L, [r1, r2, s], [dr1, dr2, ds], sp.Matrix([[av[0], av[1], 1]]), h)

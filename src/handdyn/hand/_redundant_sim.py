r"""Simulation of redundant and nonmanipulable hand–object systems (MLS §6.3): the reduced equations integrated by
Runge–Kutta on the group (the one integrator of :mod:`handdyn.constrained`)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array, as_scalar, renamed
from ..chains import forward_kinematics
from ..constrained import integrate
from ..errors import InputError
from ..lie import ad, exp_se3, lift_se2_twist, unlift_se2
from ._redundant import (
    GraspCoordinates,
)
from ._redundant_dynamics import (
    _accel,
    _coords,
    _dynamics,
    _forces,
    _split_nu,
)
from ._system import HandObjectSystem, _joints, _pose

__all__ = [
    "RedundantTrajectory",
    "simulate_redundant",
]


# ---------------------------------------------------------------------------------------------- simulation
@dataclass(frozen=True)
class RedundantTrajectory:
    """A simulated trajectory of the reduced equations (:func:`simulate_redundant`).

    Attributes
    ----------
    t : ndarray (T,)
    theta : ndarray (T, N)
    g_po : ndarray (T, 4, 4) (planar (T, 3, 3))
    w : ndarray (T, p)
    v_N : ndarray (T, r)
    dtheta : ndarray (T, N)
    Vb_po : ndarray (T, d)
    f : ndarray (T, m) or None
        Minimum-norm contact forces (``forces=True``).
    grasp_residual : ndarray (T,)
        Largest contact-point mismatch (m), the drift of the integration.
    """

    t: FloatArray
    theta: FloatArray
    g_po: FloatArray
    w: FloatArray
    v_N: FloatArray
    dtheta: FloatArray
    Vb_po: FloatArray
    f: FloatArray | None
    grasp_residual: FloatArray


def _dexpinv(xi: FloatArray, V: FloatArray) -> FloatArray:
    """ξ̇ for g = g_k exp(ξ̂) and g⁻¹ġ = V̂, to the order RK4 needs: V + ½ ad_ξ V + (1/12) ad_ξ² V."""
    a = ad(xi)
    aV = a @ V
    return V + 0.5 * aV + (a @ aV) / 12.0


def simulate_redundant(
    hand: HandObjectSystem,
    theta0: ArrayLike,
    g_po0: ArrayLike,
    w0: ArrayLike,
    v_N0: ArrayLike,
    t_final: float,
    dt: float,
    *,
    tau: ArrayLike | Callable[..., ArrayLike] | None = None,
    coords: GraspCoordinates | None = None,
    forces: bool = False,
) -> RedundantTrajectory:
    r"""Integrate the reduced equations of a redundant / nonmanipulable grasp with fixed-step RK4.

    The state is (θ, g_po, w, v_N); θ̇ = X̄ν, :math:`\dot g_{po} = g_{po}\widehat{Hw}` (integrated on SE(3) by the
    Runge–Kutta–Munthe-Kaas method: g = g_k exp(ξ̂) within a step), ν̇ from :func:`redundant_acceleration`. The
    grasp constraint holds at the velocity level by construction; its position drift is the integration error
    (recorded as ``grasp_residual``).

    Parameters
    ----------
    hand : HandObjectSystem
    theta0, g_po0 : initial consistent state
    w0, v_N0 : array-like, shape (p,), (r,)
        Initial reduced velocities.
    t_final, dt : float
        Duration and step (s).
    tau : array-like (N,), or callable ``tau(t, theta, g_po, w, v_N) -> (N,)``, optional
        Joint torques (default zero).
    coords : GraspCoordinates, optional
        Default: built at the initial state.
    forces : bool
        Also record the contact forces.

    Raises
    ------
    SingularConfigurationError
        If the motion changes the ranks of the grasp (see the module docstring).
    """
    t_final, dt = as_scalar(t_final, "t_final", finite=False), as_scalar(dt, "dt", finite=False)
    if not (np.isfinite(t_final) and t_final > 0 and np.isfinite(dt) and dt > 0):
        raise InputError(f"t_final, dt: expected positive times, got {t_final!r}, {dt!r}")
    with renamed(theta="theta0", g_po="g_po0", w="w0", v_N="v_N0"):  # the caller's names in the messages
        cs = _coords(hand, theta0, g_po0, coords)
        th = _joints(hand, theta0, "theta0").copy()
        g = _pose(hand, g_po0).copy()
        w, vN = _split_nu(cs, w0, v_N0)
    nu = np.concatenate([w, vN])
    planar = hand.planar
    tau_fn = _torque_fn(hand, tau, cs.p)

    def field(t: float, th_: FloatArray, g_: FloatArray, nu_: FloatArray) -> tuple[FloatArray, FloatArray,
                                                                                   FloatArray, Any]:
        rd = _dynamics(hand, th_, _unlift(g_, planar), nu_[: cs.p], nu_[cs.p:], cs, "general", check=False)
        tq = tau_fn(t, th_, g_, nu_)
        dnu = _accel(rd, nu_, tq)
        V6 = lift_se2_twist(rd.Vb_po) if planar else rd.Vb_po
        return rd.dtheta, V6, dnu, (rd, tq)

    ts = np.minimum(np.arange(int(np.ceil(t_final / dt - 1e-12)) + 1) * dt, t_final)
    out_th, out_g, out_nu, out_dth, out_V, out_f, out_res = [], [], [], [], [], [], []

    def record(t: float, th_: FloatArray, g_: FloatArray, nu_: FloatArray) -> None:
        dth, _, dnu, (rd, tq) = field(t, th_, g_, nu_)
        out_th.append(th_.copy())
        out_g.append(_unlift(g_, planar))
        out_nu.append(nu_.copy())
        out_dth.append(dth)
        out_V.append(rd.Vb_po)
        if forces:
            out_f.append(_forces(hand, rd, nu_, dnu, tq, cs.rtol).f)
        gf = forward_kinematics(hand.fingers, th_) @ hand.g_tc
        out_res.append(float(np.max(np.linalg.norm(gf[:, :3, 3] - (g_ @ hand.g_oc)[:, :3, 3], axis=-1))))

    # Runge–Kutta on the group (Munthe-Kaas): the state is (θ, ξ, ν) with g = g_base exp(ξ̂); every step re-bases
    # g_base and restarts from ξ = 0.
    n, base = th.shape[0], [g]

    def rhs(t: float, y: FloatArray) -> FloatArray:
        xi_s = y[n : n + 6]
        dth, V6, dnu, _ = field(t, y[:n], base[-1] @ exp_se3(xi_s), y[n + 6 :])
        return np.concatenate([dth, _dexpinv(xi_s, V6), dnu])

    def rebase(y: FloatArray) -> FloatArray:
        g_new = base[-1] @ exp_se3(y[n : n + 6])
        if planar:  # keep the lifted pose exactly planar
            g_new[2, :3] = [0.0, 0.0, 1.0]
            g_new[:2, 2] = 0.0
            g_new[2, 3] = 0.0
        base.append(g_new)
        return np.concatenate([y[:n], np.zeros(6), y[n + 6 :]])

    ys = integrate(rhs, np.concatenate([th, np.zeros(6), nu]), ts, method="rk4", dt=dt, post=rebase,
                   who="simulate_redundant").y
    for t, y, g_k in zip(ts, ys, base):
        record(float(t), y[:n], g_k, y[n + 6 :])
    nus = np.array(out_nu)
    return RedundantTrajectory(
        t=ts,
        theta=np.array(out_th),
        g_po=np.array(out_g),
        w=nus[:, : cs.p],
        v_N=nus[:, cs.p:],
        dtheta=np.array(out_dth),
        Vb_po=np.array(out_V),
        f=np.array(out_f) if forces else None,
        grasp_residual=np.array(out_res),
    )


def _torque_fn(hand: HandObjectSystem, tau: Any, p: int) -> Callable[..., FloatArray]:
    """``tau_fn(t, theta, g (lifted), nu)`` for constant, zero or callable torques ``tau(t, theta, g_po, w, v_N)``."""
    if tau is None:
        tq0 = np.zeros(hand.n)
        return lambda t, th_, g_, nu_: tq0
    if callable(tau):
        planar = hand.planar

        def tau_fn(t: float, th_: FloatArray, g_: FloatArray, nu_: FloatArray) -> FloatArray:
            return as_array(tau(t, th_, _unlift(g_, planar), nu_[:p], nu_[p:]), "tau(t, ...)", (hand.n,), batch=False)

        return tau_fn
    tq_c = _joints(hand, tau, "tau")
    return lambda t, th_, g_, nu_: tq_c


def _unlift(g4: FloatArray, planar: bool) -> FloatArray:
    return unlift_se2(g4) if planar else g4

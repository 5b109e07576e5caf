"""The TriFinger hand holding a ball (MLS 6.2): the object-space dynamics, then a simulation of the full constrained
system under object-space computed torque, with the contact forces against their friction cones."""

from __future__ import annotations

from typing import TextIO

import numpy as np

TITLE = "Hand dynamics: three fingers holding a ball, object-space dynamics and a constrained simulation"


def _fmt(a: np.ndarray) -> str:
    return np.array2string(np.asarray(a), formatter={"float_kind": lambda x: f"{x: .4g}"}, max_line_width=110)


def run(out: TextIO) -> bool:
    import handdyn as hd

    hand, g0 = hd.systems.trifinger_grasp()
    theta = hd.systems.TRIFINGER_THETA
    print(f"{hand}: ball of {hand.body.mass} kg at {_fmt(g0[:3, 3])} m (palm frame)", file=out)
    V = np.array([0.0, 0.0, 0.01, 0.0, 0.0, 0.5])
    M, _C, N = hd.object_dynamics(hand, theta, g0, V)
    print(f"object-space inertia M~ (6x6; fingers included), eigenvalues {_fmt(np.linalg.eigvalsh(M))}", file=out)
    extra = M[0, 0] - hand.body.mass
    print(f"  M_o alone: mass {hand.body.mass} kg, so the fingers add {extra:.4g} kg along x", file=out)
    print(f"N~ (gravity of ball and fingers, body frame) = {_fmt(N)}", file=out)
    ok = bool(np.all(np.linalg.eigvalsh(M) > 0))

    # Move the ball 1 cm along x and up while turning it 0.3 rad about z in 1 s, then hold it: object-space
    # computed torque with a constant squeeze, simulated as the full constrained system (contact forces are the
    # Lagrange multipliers).
    g1 = g0 @ hd.exp_se3(np.array([0.01, 0.0, 0.01, 0.0, 0.0, 0.3]))
    ctrl = hd.GraspController(hand, Kp=100.0, Kv=20.0, method="feedback", squeeze=0.5)

    def tau(t: float, th: np.ndarray, dth: np.ndarray, g: np.ndarray, Vb: np.ndarray) -> np.ndarray:
        g_d, V_d, dV_d = hd.se3_trajectory(min(t, 1.0), 1.0, g0, g1)
        return ctrl.torques(th, dth, g, Vb, g_d, V_d, dV_d, check=False)

    sim = hd.simulate_grasp(hand, theta, g0, np.zeros(6), 1.5, tau, method="full", samples=7)
    print("\n  t [s]   ball position [mm]            turned [deg]  contact forces (f1, f2, f3) [N] per finger"
          "          smallest cone margin [N]", file=out)
    for k in range(len(sim.t)):
        p = (sim.g_po[k][:3, 3] - g0[:3, 3]) * 1e3
        ang = np.degrees(np.linalg.norm(hd.lie.log_so3(g0[:3, :3].T @ sim.g_po[k][:3, :3])))
        f = sim.contact_forces[k].reshape(3, 3)
        fs = "  ".join(_fmt(fi) for fi in f)
        print(f"  {sim.t[k]:4.2f}  {_fmt(p):28s}  {ang:6.2f}        {fs}  {sim.margins[k].min():.3f}", file=out)
    err = np.linalg.norm(hd.log_se3(hd.inv_se3(g1) @ sim.g_po[-1]))
    print(f"\n  final pose error |log(g_d^-1 g)| = {err:.2e}; every contact force inside its friction cone: "
          f"{sim.min_margin > 0} (smallest margin {sim.min_margin:.3f} N); constraint residual "
          f"{sim.max_position_residual:.1e} m; slip/open events: {sim.events or 'none'}", file=out)
    ok &= bool(err < 1e-3 and sim.min_margin > 0 and not sim.events and sim.max_position_residual < 1e-8)
    return ok


__all__ = ["TITLE", "run"]


def __dir__() -> list[str]:  # dir() lists the API, not the imports
    return sorted(__all__)

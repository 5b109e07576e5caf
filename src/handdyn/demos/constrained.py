"""Constrained Lagrangian mechanics (MLS §6.1): the pendulum's rod tension over a swing against its physical
value, energy and constraint residuals, the holonomy verdicts of the book's systems, and the rolling disk's
Lagrange–d'Alembert equations against the multiplier form."""

from __future__ import annotations

from typing import TextIO

import numpy as np

__all__ = ["TITLE", "run"]

TITLE = "Constrained systems (MLS 6.1): pendulum tension, holonomy of the book's systems, rolling disk"


def _pendulum(out: TextIO) -> bool:
    import handdyn as hd

    m, l, g, a0 = 1.0, 1.0, 9.81, np.deg2rad(60.0)
    pend = hd.systems.planar_pendulum(m=m, l=l, g=g)
    q0 = np.array([l * np.sin(a0), -l * np.cos(a0)])
    res = hd.simulate(pend, q0, np.zeros(2), 4.0, rtol=1e-10, atol=1e-12, samples=401)
    T = pend.tension(res.q, res.dq)
    # the physical tension: centripetal force plus the radial part of gravity, with v^2 from energy conservation
    y, y0 = res.q[:, 1], q0[1]
    T_phys = m * 2 * g * (y0 - y) / l + m * g * (-y / l)
    print(f"Planar pendulum in Cartesian coordinates, m = {m} kg, l = {l} m, released at rest from 60 deg:", file=out)
    print("    t [s]   angle [deg]   speed [m/s]   tension [N]   physical [N]   difference [N]", file=out)
    for i in range(0, 401, 25):
        ang = np.rad2deg(np.arctan2(res.q[i, 0], -res.q[i, 1]))
        v = np.linalg.norm(res.dq[i])
        d = T[i] - T_phys[i]
        print(f"  {res.t[i]:6.2f}   {ang:11.3f}   {v:11.6f}   {T[i]:11.6f}   {T_phys[i]:12.6f}   {d:14.2e}", file=out)
    err = float(np.max(np.abs(T - T_phys)))
    print(
        f"  at rest hanging: {float(pend.tension([0.0, -l], [0.0, 0.0])):.6f} N = m g = {m * g:.6f} N; "
        f"bottom of this swing: m g (3 - 2 cos 60 deg) = {m * g * (3 - 2 * np.cos(a0)):.6f} N, "
        f"largest sampled tension {T.max():.6f} N",
        file=out,
    )
    print(
        f"  max |tension - physical| = {err:.2e} N; relative energy drift {res.energy_drift:.2e}; "
        f"max |h(q)| = {res.max_position_residual:.2e} m; max |A dq| = {res.max_velocity_residual:.2e} m^2/s "
        f"(unstabilised, DOP853 rtol 1e-10, {res.nfev} evaluations)",
        file=out,
    )
    proj = hd.simulate(pend, q0, np.zeros(2), 4.0, rtol=1e-10, atol=1e-12, stabilization="projection")
    baum = hd.simulate(pend, q0, np.zeros(2), 4.0, rtol=1e-10, atol=1e-12, stabilization="baumgarte")
    rk4 = hd.simulate(pend, q0, np.zeros(2), 4.0, method="rk4", dt=1e-3, stabilization="projection")
    for name, r in (("projection", proj), ("Baumgarte (10, 10)", baum), ("RK4 dt = 1 ms + projection", rk4)):
        print(
            f"  {name:28s}: max |h| = {r.max_position_residual:.1e}, max |A dq| = {r.max_velocity_residual:.1e}, "
            f"energy drift {r.energy_drift:.1e}",
            file=out,
        )
    ok = err < 1e-6 and res.energy_drift < 1e-8 and proj.max_position_residual < 1e-9
    return ok and proj.max_velocity_residual < 1e-9


def _holonomy(out: TextIO) -> bool:
    from handdyn import symbolic as hs
    from handdyn import systems as S

    print("\nHolonomy (Frobenius test on the distribution annihilated by A(q)) and h(q) where found:", file=out)
    cases = [
        ("planar pendulum", S.planar_pendulum_symbolic(), True),
        ("four-bar linkage", S.four_bar_symbolic(), True),
        ("rolling disk", S.rolling_disk_symbolic(), False),
        ("knife edge", S.knife_edge_symbolic(), False),
        ("(r, s) example, a = (r2, r1)", S.rs_example_symbolic("integrable"), True),
        ("(r, s) example, a = (0, r1)", S.rs_example_symbolic("nonintegrable"), False),
    ]
    ok = True
    for name, mdl, expected in cases:
        hol = hs.is_holonomic(mdl.A, mdl.q)
        h = hs.holonomic_constraint(mdl.A, mdl.q) if hol and mdl.A.shape[0] == 1 else None
        extra = f", h = {h[0]}" if h is not None else (", h: the three loop-closure equations" if hol else "")
        print(f"  {name:30s} q = {tuple(mdl.q)}: {'holonomic' if hol else 'nonholonomic'}{extra}", file=out)
        ok = ok and hol is expected
    for a in ("integrable", "nonintegrable"):
        mdl = S.rs_example_symbolic(a)
        Sp = hs.spurious_terms(mdl.L, mdl.q, mdl.dq, mdl.A, mdl.q[:2])
        print(f"  spurious terms of substituting the constraint into L, a {a}: {list(Sp)}", file=out)
        ok = ok and hs.is_zero(Sp) is (a == "integrable")
    return ok


def _disk(out: TextIO) -> bool:
    import handdyn as hd
    from handdyn import symbolic as hs
    from handdyn import systems as S

    mdl = S.rolling_disk_symbolic()
    red = hs.lagrange_dalembert(mdl.L, mdl.q, mdl.dq, mdl.A, mdl.q[2:], mdl.F)
    print("\nRolling disk, Lagrange-d'Alembert equations for q1 = (theta, phi):", file=out)
    print(f"  M_r = {red.M_red.tolist()}, b = {list(red.bias)}, F_r = {list(red.F_red)}", file=out)
    print(f"  dq2 = B dq1 with B = {red.B.tolist()}", file=out)
    disk = S.rolling_disk(m=1.0, radius=0.5)
    q0 = np.array([0.0, 0.0, 0.3, 0.0])
    dq0 = np.array([0.5 * np.cos(0.3) * 2.0, 0.5 * np.sin(0.3) * 2.0, 0.5, 2.0])

    def torques(t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        return disk.generalized_force(steer=0.1 * np.sin(2 * t), drive=0.2)

    full = hd.simulate(disk, q0, dq0, 5.0, F=torques, rtol=1e-10, atol=1e-12)
    numeric = S.rolling_disk_symbolic(1.0, 0.5, 0.125, 0.0625)  # = rolling_disk(m=1, radius=0.5): a uniform disk
    red_n = hs.lagrange_dalembert(numeric.L, numeric.q, numeric.dq, numeric.A, numeric.q[2:]).numeric()
    reduced = hd.simulate(red_n, q0, dq0, 5.0, F=torques, rtol=1e-10, atol=1e-12)
    diff = float(np.max(np.abs(full.q - reduced.q)))
    print(
        f"  simulated 5 s with steering and driving torques: multiplier form vs reduced (generated code): "
        f"max |q difference| = {diff:.1e}; final contact point {full.q[-1, :2]}",
        file=out,
    )
    return diff < 1e-7


def run(out: TextIO) -> bool:
    ok = _pendulum(out)
    ok = _holonomy(out) and ok
    ok = _disk(out) and ok
    return ok


def __dir__() -> list[str]:
    return list(__all__)

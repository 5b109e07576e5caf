"""A tendon analysis of the book's fingers (MLS 6.4): coupling matrix, force closure, tension distribution and
commanded extensions of elastic tendons."""

from __future__ import annotations

from typing import TYPE_CHECKING, TextIO

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from ..tendons import TendonFinger

__all__ = ["TITLE", "run"]

TITLE = "Tendons (MLS 6.4): coupling matrix, force closure, tensions with every tendon pulling, elastic tendons"


class _Checks:
    """Prints each check as it is made and remembers whether all passed."""

    def __init__(self, out: TextIO) -> None:
        self.out = out
        self.ok = True

    def __call__(self, cond: bool, what: str) -> None:
        self.ok = self.ok and bool(cond)
        print(f"  [{'ok' if cond else 'FAILED'}] {what}", file=self.out)


def run(out: TextIO) -> bool:
    import handdyn as hd

    np.set_printoptions(precision=5, suppress=True, linewidth=110)
    check = _Checks(out)
    fing = hd.systems.planar_tendon_finger()
    th = np.array([0.6, 0.4])
    tau = np.array([-0.05, 0.03])  # a torque where the three distributions differ
    f_min = 2.0
    _planar_finger(out, check, fing, th, tau, f_min)
    _other_routings(out, check)
    _elastic_finger(out, check, th, tau, f_min)
    return check.ok


def _planar_finger(
    out: TextIO, check: _Checks, fing: TendonFinger, th: np.ndarray, tau: np.ndarray, f_min: float
) -> None:
    """The planar two-joint finger with four tendons, tendon 1 crossing joint 1 off its axis."""
    import handdyn as hd

    net, chain = fing.network, fing.chain
    a, b, R1, R2 = 0.006, 0.010, 0.008, 0.006
    print("Planar finger with four tendons (MLS 6.4.1), default dimensions:", file=out)
    print("  h1 = l1 + 2 sqrt(a^2+b^2) cos(atan(a/b) + th1/2) - 2b - R2 th2,  h2 = l2 - R1 th1,", file=out)
    print("  h3 = l3 + R1 th1,  h4 = l4 + R1 th1 + R2 th2;  a = 6 mm, b = 10 mm, R1 = 8 mm, R2 = 6 mm", file=out)
    P = hd.coupling_matrix(net, th)
    print(f"\ntheta = {th} rad\nP(theta) = dh^T/dtheta [m]:\n{P}", file=out)
    s = -np.hypot(a, b) * np.sin(np.arctan(a / b) + th[0] / 2)
    printed = np.array([[s, -R1, R1, R1], [-R2, 0, 0, R2]])
    check(np.abs(P - printed).max() < 1e-15, "P equals the printed matrix of MLS 6.4.1")

    fc = hd.tendon_force_closure(net, th)
    fN = fc.internal_tension if fc.internal_tension is not None else np.zeros(4)
    print(f"\nforce closure: {fc.is_force_closure} ({fc.configuration}); rank P = {fc.rank}", file=out)
    print(f"  internal tension f_N (min-norm with f_N >= 1): {fN}", file=out)
    print(f"  P f_N = {P @ fN}  (LP margin {fc.margin:.4f})", file=out)
    check(fc.is_force_closure and np.abs(P @ fN).max() < 1e-15, "force-closure, P f_N = 0, f_N > 0")

    print(f"\nwanted joint torque tau = {tau} N m, every tension at least f_min = {f_min} N:", file=out)
    for method in ("min_norm", "min_max", "internal"):
        f = hd.tendon_tensions(net, th, tau, f_min=f_min, method=method)
        err = float(np.abs(P @ f - tau).max())
        print(f"  {method:9s} f = {f} N  (|P f - tau| = {err:.1e}, max f = {f.max():.3f} N)", file=out)
        check(err < 1e-14 and f.min() >= f_min, f"{method}: P f = tau, f >= f_min")

    # the finger driven along a posture by computed torque: tensions along the way
    M, C, N = hd.dynamics_terms(chain, th, np.array([0.5, -0.3]))
    tau_ct = M @ np.array([2.0, -1.0]) + C @ np.array([0.5, -0.3]) + N
    f = hd.tendon_tensions(net, th, tau_ct, f_min=f_min)
    print(f"\ncomputed torque M ddth + C dth + N = {tau_ct} N m needs tensions {f} N", file=out)
    dd = hd.tendons.tendon_forward_dynamics(chain, net, th, np.array([0.5, -0.3]), f)
    check(np.abs(dd - [2.0, -1.0]).max() < 1e-9, "M ddtheta + C dtheta + N = P f gives the wanted acceleration")


def _other_routings(out: TextIO, check: _Checks) -> None:
    """Verdicts on other routings of two joints."""
    import handdyn as hd

    print("\nother routings on two joints:", file=out)
    nets = {
        "N+1 (two flexors, one common extensor)": hd.tendons.n_plus_one_network([0.01, 0.008]),
        "2N (an antagonistic pair per joint)": hd.tendons.two_n_network([0.01, 0.008]),
        "N (two tendons only)": hd.TendonNetwork.from_pulleys([[0.01, 0.0], [-0.01, -0.008]]),
        "degenerate (proportional rows)": hd.TendonNetwork.from_pulleys([[0.01, 0.02], [0.02, 0.04], [-0.01, -0.02]]),
    }
    want = {"N+1": True, "2N": True, "N": False, "degenerate": False}
    for name, nw in nets.items():
        r = hd.tendon_force_closure(nw)
        print(f"  {name:42s} -> {r.configuration}: {r.reason}", file=out)
        check(r.is_force_closure == want[name.split(" ")[0]], f"{name.split(' ')[0]} verdict")
    print(
        f"  the fewest tendons a force-closure network on 2 joints can have: {hd.tendons.fewest_tendons(2)}", file=out
    )
    try:
        hd.tendon_tensions(nets["N (two tendons only)"], None, [-0.05, 0.02], f_min=1.0)
        check(False, "N tendons cannot produce every torque")
    except hd.InfeasibleError as exc:
        print(f"  N tendons asked for tau = [-0.05, 0.02]: InfeasibleError: {exc}", file=out)
        check(exc.direction is not None, "no tensions: InfeasibleError with the violating direction")


def _elastic_finger(out: TextIO, check: _Checks, th: np.ndarray, tau: np.ndarray, f_min: float) -> None:
    """The finger with four position-controlled elastic tendons: Q, S, the joint stiffness, the commanded extensions
    of a wanted torque and the rest posture they hold under gravity."""
    import handdyn as hd

    el = hd.systems.elastic_tendon_finger()
    en = el.network
    print("\nPlanar finger with four elastic tendons (MLS 6.4.2), k_i = 5 kN/m:", file=out)
    Q = hd.tendons.elastic_coupling_matrix(en, th)
    Kt = hd.tendons.joint_stiffness(en, th, np.zeros(4))
    print(
        f"  Q = P K [N]:\n{Q}\n  S(theta) = P K (h(theta) - h(0)) = {hd.tendons.tendon_stiffness_torque(en, th)} N m",
        file=out,
    )
    print(f"  joint stiffness P K P^T [N m/rad]:\n{Kt}", file=out)
    e = hd.tendons.elastic_extensions(en, th, tau, f_min=f_min)
    fe = hd.tendons.elastic_tensions(en, th, e)
    print(f"  commanded extensions for tau = {tau}: e = (PK)^+ (tau + S) + e_N = {e * 1e3} mm", file=out)
    print(f"  tendon tensions K (e + h(0) - h(theta)) = {fe} N", file=out)
    check(
        np.abs(hd.tendon_torques(en, th, fe) - tau).max() < 1e-14 and fe.min() >= f_min - 1e-9,
        "elastic: P f = tau with every tendon taut (f >= f_min)",
    )
    eq = hd.tendons.elastic_equilibrium(en, e, chain=el.chain, theta0=th)
    print(
        f"  with these extensions held, under gravity the finger rests at theta = {eq.theta} rad "
        f"(stable: {eq.is_stable}, taut: {eq.taut})",
        file=out,
    )
    check(eq.residual < 1e-12, "elastic equilibrium found")


def __dir__() -> list[str]:  # dir() lists the API, not the imports
    return sorted(__all__)

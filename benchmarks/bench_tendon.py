"""Tendons (MLS 6.4): the coupling matrix and the tension distribution, one posture and 10,000 postures batched,
against a Python loop of single calls and against the generic per-posture solvers (NNLS / HiGHS)."""

from __future__ import annotations

import time

import numpy as np
import sympy as sp

import handdyn as hd
from _timing import fmt_time, per_call, table
from handdyn.systems.tendons import off_axis_extension

TITLE = "Tendons (MLS 6.4): coupling matrix and tension distribution"
N_BATCH = 10_000
TARGET_SPEEDUP = 10.0
TARGET_SINGLE = 200e-6


def _loop_time(fn, items) -> float:
    """Wall time of one pass of a Python loop of single calls (best of two passes after a warm-up call)."""
    fn(*items[0])
    best = np.inf
    for _ in range(2):
        t0 = time.perf_counter()
        for it in items:
            fn(*it)
        best = min(best, time.perf_counter() - t0)
    return best


def _networks(rng):
    """(name, network, postures (N_BATCH, n), torques (N_BATCH, n))."""
    finger = hd.systems.planar_tendon_finger().network
    th_f = np.stack([rng.uniform(0.05, 1.5, N_BATCH), rng.uniform(-0.8, 1.2, N_BATCH)], axis=-1)
    n = 16
    r = rng.uniform(0.006, 0.012, n)
    hand = hd.tendons.two_n_network(r, rng.uniform(0.006, 0.012, n), name="2N hand (pulleys)")
    t = sp.symbols(f"t1:{n + 1}")
    exprs = []
    for j in range(n):  # every flexor crosses its joint off the axis (a = r_j, b = 1.5 r_j), every extensor on a pulley
        exprs += [0.2 - off_axis_extension(t[j], float(r[j]), 1.5 * float(r[j])), 0.2 - float(r[j]) * t[j]]
    hand_nl = hd.TendonNetwork.from_sympy(exprs, t, domain=[tj >= 0 for tj in t], name="2N hand (off-axis flexors)")
    th_h = rng.uniform(0.0, 1.2, (N_BATCH, n))
    return [
        ("book finger (2 joints, 4 tendons, SymPy)", finger, th_f, rng.uniform(-0.1, 0.1, (N_BATCH, 2))),
        ("2N hand (16 joints, 32 tendons, pulleys)", hand, th_h, rng.uniform(-0.1, 0.1, (N_BATCH, n))),
        (
            "2N hand (16 joints, 32 tendons, off-axis flexors, SymPy)",
            hand_nl,
            th_h,
            rng.uniform(-0.1, 0.1, (N_BATCH, n)),
        ),
    ]


def run() -> str:
    rng = np.random.default_rng(5)
    nets = _networks(rng)
    out = [
        "Single calls are best-of-repeats wall times of one posture; *batched* is one call on 10,000 postures; "
        "*loop* is a Python loop of 10,000 single calls (best of two passes). The tension distribution uses "
        "f_min = 1 N. The generic column is the exact per-posture fallback (Lawson–Hanson NNLS for the QPs, HiGHS "
        "for the LP) that the structured solvers replace.",
        "",
        "### Coupling matrix P(θ)",
        "",
    ]
    rows = []
    ok_speed = True
    for name, net, th, _tau in nets:
        single = per_call(lambda net=net, th=th: hd.coupling_matrix(net, th[0]))
        batched = per_call(lambda net=net, th=th: hd.coupling_matrix(net, th), min_time=0.5, repeats=3)
        loop = _loop_time(lambda t, net=net: hd.coupling_matrix(net, t), [(t,) for t in th])
        sp_ = loop / batched
        ok_speed &= sp_ >= TARGET_SPEEDUP
        rows.append([name, fmt_time(single), fmt_time(batched), fmt_time(loop), f"{sp_:.0f}×"])
    out.append(table(["network", "single", "batched (10,000)", "loop (10,000)", "loop / batched"], rows))
    out += ["", "### Tension distribution (P f = τ, f ≥ f_min)", ""]
    rows = []
    ok_single = True
    for name, net, th, tau in nets:
        for method in ("min_norm", "min_max", "internal"):

            def one(net=net, th=th, tau=tau, method=method):
                return hd.tendon_tensions(net, th[0], tau[0], f_min=1.0, method=method)

            def generic(net=net, th=th, tau=tau, method=method):
                return hd.tendon_tensions(net, th[0], tau[0], f_min=1.0, method=method, solver="generic")

            single = per_call(one)
            gen = per_call(generic, min_time=0.1, repeats=3)
            batched = per_call(
                lambda net=net, th=th, tau=tau, method=method: hd.tendon_tensions(
                    net, th, tau, f_min=1.0, method=method
                ),
                min_time=0.5,
                repeats=3,
            )
            loop = _loop_time(
                lambda t, u, net=net, method=method: hd.tendon_tensions(net, t, u, f_min=1.0, method=method),
                list(zip(th, tau)),
            )
            # the batched result is the loop's, posture by posture
            fb = hd.tendon_tensions(net, th[:200], tau[:200], f_min=1.0, method=method)
            fl = np.array(
                [hd.tendon_tensions(net, t, u, f_min=1.0, method=method) for t, u in zip(th[:200], tau[:200])]
            )
            assert np.abs(fb - fl).max() <= 1e-9 * (1 + np.abs(fl).max())
            sp_ = loop / batched
            ok_speed &= sp_ >= TARGET_SPEEDUP
            ok_single &= single <= TARGET_SINGLE
            rows.append(
                [
                    name,
                    method,
                    fmt_time(single),
                    fmt_time(gen),
                    fmt_time(batched),
                    fmt_time(batched / N_BATCH),
                    fmt_time(loop),
                    f"{sp_:.0f}×",
                ]
            )
    out.append(
        table(
            [
                "network",
                "method",
                "single",
                "generic single",
                "batched (10,000)",
                "per posture",
                "loop (10,000)",
                "loop / batched",
            ],
            rows,
        )
    )
    out += [
        "",
        f"Targets: batched ≥ {TARGET_SPEEDUP:.0f}× the loop — **{'met' if ok_speed else 'NOT met'}**; one tension "
        f"distribution ≤ {TARGET_SINGLE * 1e6:.0f} µs — **{'met' if ok_single else 'NOT met'}** "
        "(every row of the single column).",
        "",
        "How: the routing is split into independent blocks (connected components of its joint–tendon graph); "
        "blocks with a one-dimensional null space (each antagonistic pair of a 2N network, N+1 networks) use the "
        "closed form f = P⁺τ + α n; small blocks (the book finger's 2×4) a vectorised enumeration of QP active sets "
        "and LP vertices over all postures at once; pulley networks precompute P, its blocks, null vectors and P⁺.",
    ]
    return "\n".join(out)


if __name__ == "__main__":
    print(run())

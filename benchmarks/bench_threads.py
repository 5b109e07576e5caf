"""Threads (issue 15): the batched kernels with ``threads=2`` against ``threads=1`` (the default) on this machine's
2 cores, each pair measured in turn (best of 3 rounds of each): forward kinematics, body Jacobians, M, C and N,
inverse dynamics (RNEA) of the Allegro hand over 20,000 states; the force-closure quality of 4,000 grasps; the
tension distribution of 20,000 postures. Target: >= 1.7x the one-thread throughput. The results are checked equal
bit for bit before timing. On a shared machine the speed-up is bounded by the other processes' load (reported:
the load average at the start and the end).
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

import handdyn as hd
from _timing import best_once, fmt_time, table

TITLE = "Threads: batched kernels on 2 cores (issue 15)"
TARGET = 1.7
N_STATES = 20_000
N_GRASPS = 4_000


def _cases() -> list[tuple[str, int, Callable[[int], object]]]:
    rng = np.random.default_rng(0)
    hand = hd.ChainSet(hd.allegro_hand())
    Q, V, A = (rng.uniform(-1, 1, (N_STATES, hand.n)) for _ in range(3))
    frames = hd.systems.random_grasp_frames(np.random.default_rng(11), N_GRASPS, 4)
    finger = hd.systems.planar_tendon_finger().network
    th = np.stack([rng.uniform(0.05, 1.5, N_STATES), rng.uniform(-0.8, 1.2, N_STATES)], axis=-1)
    tq = rng.uniform(-0.1, 0.1, (N_STATES, 2))
    return [
        ("forward kinematics, Allegro hand", N_STATES, lambda k: hd.forward_kinematics(hand, Q, threads=k)),
        ("body Jacobians", N_STATES, lambda k: hd.body_jacobian(hand, Q, threads=k)),
        ("M (mass_matrix)", N_STATES, lambda k: hd.mass_matrix(hand, Q, threads=k)),
        ("M, C, N (dynamics_terms)", N_STATES, lambda k: hd.dynamics_terms(hand, Q, V, threads=k)),
        ("inverse dynamics (RNEA)", N_STATES, lambda k: hd.inverse_dynamics(hand, Q, V, A, threads=k)),
        ("force-closure quality, 4 point contacts", N_GRASPS,
         lambda k: hd.grasp.force_closure_quality(frames, "point", mu=0.5, threads=k)),
        ("tensions min_norm, planar finger", N_STATES,
         lambda k: hd.tendon_tensions(finger, th, tq, f_min=1.0, threads=k)),
        ("tensions min_max, planar finger", N_STATES,
         lambda k: hd.tendon_tensions(finger, th, tq, f_min=1.0, method="min_max", threads=k)),
    ]


def _flat(x: object) -> np.ndarray:
    parts = x if isinstance(x, tuple) else (x,)
    return np.concatenate([np.asarray(p).ravel() for p in parts])


def run() -> str:
    load0 = os.getloadavg()
    rows = []
    ratios = []
    for name, n, fn in _cases():
        assert np.array_equal(_flat(fn(1)), _flat(fn(2)), equal_nan=True), name  # also the warm-up
        best1 = best2 = np.inf
        for _ in range(3):  # in turn, so that both see the same load
            best1 = min(best1, best_once(lambda fn=fn: fn(1), rounds=1))
            best2 = min(best2, best_once(lambda fn=fn: fn(2), rounds=1))
        ratios.append(best1 / best2)
        rows.append([name, f"{n:,}", fmt_time(best1 / n), fmt_time(best2 / n), f"**{best1 / best2:.2f}×**"])
    load1 = os.getloadavg()
    met = sum(r >= TARGET for r in ratios)
    out = [
        f"Load average (1 min) at the start {load0[0]:.1f}, at the end {load1[0]:.1f}, on {os.cpu_count()} cores.",
        "",
        table(["batched call", "batch", "per item, 1 thread", "per item, 2 threads", "speed-up"], rows),
        "",
        f"Target ≥ {TARGET}× the one-thread throughput: met by {met} of {len(ratios)} (worst {min(ratios):.2f}×, "
        f"best {max(ratios):.2f}×). `threads=N` splits the batch into N contiguous chunks run by a thread pool; "
        "the compiled kernels release the GIL (`nogil`), every item is computed by the same arithmetic as in one "
        "call, so the results are equal bit for bit (checked above and in tests/chains/test_threads.py, "
        "tests/tendons/test_tendons_threads.py). Default: one thread. What bounds the speed-up: the second core "
        "is shared with the other processes of the machine (the load average above), and the parts of a call "
        "that stay serial — argument checks and reshapes, and for the tensions and the force-closure quality the "
        "NumPy code that holds the GIL between its array loops (small per-item arrays: the interpreter's share).",
    ]
    return "\n".join(out)


if __name__ == "__main__":
    print(run())

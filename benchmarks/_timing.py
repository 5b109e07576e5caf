"""Timing helpers shared by the benchmarks: best-of-repeats wall time per call, and a markdown table."""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence


def per_call(fn: Callable[[], object], *, min_time: float = 0.2, repeats: int = 5) -> float:
    """Seconds per call of ``fn``: the best of ``repeats`` runs of a loop that lasts at least ``min_time``."""
    fn()  # warm up (imports, caches, JIT of the BLAS kernels)
    n = 1
    while True:
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        dt = time.perf_counter() - t0
        if dt >= min_time / repeats or n >= 1 << 20:
            break
        n *= 2
    best = dt / n
    for _ in range(repeats - 1):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        best = min(best, (time.perf_counter() - t0) / n)
    return best


def side_by_side(*fns: Callable[[], object], rounds: int = 3) -> list[float]:
    """:func:`per_call` of each function, measured in turn ``rounds`` times; the best of each (the ratios of the
    targets compare functions measured at the same moments of a shared machine)."""
    best = [math.inf] * len(fns)
    for _ in range(rounds):
        for i, fn in enumerate(fns):
            best[i] = min(best[i], per_call(fn))
    return best


def best_once(fn: Callable[[], object], rounds: int = 3) -> float:
    """Seconds of one call of ``fn`` (a long one: a whole batch), the best of ``rounds`` calls."""
    best = math.inf
    for _ in range(rounds):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def fmt_time(seconds: float) -> str:
    """A time with a unit that keeps three significant digits."""
    if seconds < 1e-6:
        return f"{seconds * 1e9:.3g} ns"
    if seconds < 1e-3:
        return f"{seconds * 1e6:.3g} µs"
    if seconds < 1:
        return f"{seconds * 1e3:.3g} ms"
    return f"{seconds:.3g} s"


def table(header: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    """A markdown table."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)

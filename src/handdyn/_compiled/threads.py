"""Threads over a batch, when the user asks for them (``threads=N`` of the batched public functions).

The batched kernels release the GIL (``nogil``, :mod:`.options`), so a batch split into ``N`` contiguous chunks runs
in a pool of ``N`` threads, each chunk written into its own slice of the output. Every item is computed by the same
arithmetic as in one call over the whole batch (the kernels loop over the items independently), so the results are
the same bit for bit. Single-threaded by default (``threads=None`` or 1), and for batches too small to share
(fewer than two items a thread). One pool per call: creating it costs ~0.1 ms, small against the batches worth
sharing, and no pool is left behind (issue 15: a persistent pool and Numba's ``prange`` were erratic under load).
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from typing import TypeVar

from ..errors import InputError

__all__ = ["check_threads", "map_chunks", "run_chunks"]

T = TypeVar("T")


def check_threads(threads: object, name: str = "threads") -> int:
    """``threads`` as a positive int (None is 1); an :class:`~handdyn.errors.InputError` naming ``name`` if not."""
    if threads is None:
        return 1
    if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
        raise InputError(f"{name}: expected a positive int or None, got {threads!r}")
    return threads


def map_chunks(fn: Callable[[slice], T], n: int, threads: int | None) -> list[T]:
    """``fn`` over ``n`` items, in ``threads`` contiguous chunks run by a thread pool: the list of the chunks'
    results in order (one call ``fn(slice(0, n))`` without threads or for fewer than two items a thread)."""
    k = check_threads(threads)
    if k == 1 or n < 2 * k:
        return [fn(slice(0, n))]
    from concurrent.futures import ThreadPoolExecutor  # deferred: only a threaded call needs it

    bounds = [n * i // k for i in range(k + 1)]
    with ThreadPoolExecutor(k) as pool:
        return list(pool.map(fn, [slice(a, b) for a, b in itertools.pairwise(bounds)]))


def run_chunks(fn: Callable[[slice], int], n: int, threads: int | None) -> int:
    """:func:`map_chunks` for kernels that return a status: the first non-zero status of the chunks, in order
    (0: every chunk ok). Without threads, one direct call (the single-state calls pay nothing for the option)."""
    if threads is None:
        return fn(slice(0, n))
    return next((s for s in map_chunks(fn, n, threads) if s), 0)

"""The compile options every kernel shares (one place, so that no module drifts), and the lazy stand-in for Numba.

The kernel modules say ``from .options import nb`` instead of ``import numba as nb`` and decorate as usual
(``@nb.njit(**OPTS)``). ``nb.njit`` records the Python function in a :class:`Kernel` and imports nothing, so that
``import handdyn`` and a command that computes a few things once (``handdyn analyze``) never pay for Numba's
import (~0.7 s here) and its first cached-kernel load (~1 s: LLVM's initialisation). On the first call of any
kernel, :func:`materialise` imports Numba, makes the real dispatcher of every kernel (lazily compiled or loaded
from the cache, as before) and replaces each :class:`Kernel` in the globals of every ``handdyn`` module by its
dispatcher, so that kernels calling kernels see dispatchers and the callers' ``_k.name(...)`` pays nothing
after the first call. With :func:`use_jit` ``(False)`` (or ``HANDDYN_JIT=0`` in the environment) the kernels
run as the plain Python functions they are written as (NumPy arrays, scalar loops): the same arithmetic,
slower per call, no Numba at all.
"""

from __future__ import annotations

import os
import sys
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

__all__ = ["INLINE", "OPTS", "SERIES", "Kernel", "interpreted", "jit_enabled", "materialise", "nb", "use_jit"]

#: ``@nb.njit(**OPTS)`` for the entry points called from Python: cached on disk, GIL released, strict IEEE
#: arithmetic (no fastmath), NumPy's error model (a division by zero gives inf/nan instead of raising).
OPTS = {"cache": True, "nogil": True, "fastmath": False, "error_model": "numpy"}
#: ``@nb.njit(**INLINE)`` for the helpers: the same options, inlined into their callers at the Numba IR level.
INLINE = {**OPTS, "inline": "always"}
#: Below this angle the series of the SE(3) exponential / logarithm coefficients is used.
SERIES = 0.1

_KERNELS: list[Kernel] = []
_STATE: dict[str, Any] = {"jit": os.environ.get("HANDDYN_JIT", "1").strip().lower() not in ("0", "false", "no"),
                          "numba": None}
_LOCK = threading.RLock()  # the first calls may come from several threads at once (force_closure_quality(threads=))


class Kernel:
    """A kernel before its first call: the Python function and its compile options. Called, it materialises every
    kernel (:func:`materialise`) and runs its dispatcher, or, with the JIT off, the Python function itself."""

    __slots__ = ("__dict__", "dispatcher", "opts", "py_func")

    def __init__(self, py_func: Callable[..., Any], opts: dict[str, Any]) -> None:
        self.py_func, self.opts, self.dispatcher = py_func, opts, None
        self.__dict__.update({"__name__": py_func.__name__, "__qualname__": py_func.__qualname__,
                              "__module__": py_func.__module__, "__doc__": py_func.__doc__, "__wrapped__": py_func})

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        if self.dispatcher is None:
            if not _STATE["jit"]:
                return self.py_func(*args, **kwargs)
            materialise()
        return self.dispatcher(*args, **kwargs)

    def __getattr__(self, name: str) -> Any:  # a dispatcher's attributes (signatures, py_func, ...)
        materialise()
        return getattr(self.dispatcher, name)

    def __repr__(self) -> str:
        return f"<handdyn kernel {self.__qualname__} ({'compiled' if self.dispatcher is not None else 'lazy'})>"


class _LazyNumba:
    """``nb`` in the kernel modules: ``nb.njit(**options)`` records a :class:`Kernel` (or, once Numba is
    loaded, returns the real dispatcher)."""

    def njit(self, **opts: Any) -> Callable[[Callable[..., Any]], Any]:
        def decorate(fn: Callable[..., Any]) -> Any:
            if _STATE["numba"] is not None:
                return _STATE["numba"].njit(**opts)(fn)
            k = Kernel(fn, opts)
            _KERNELS.append(k)
            return k

        return decorate


nb = _LazyNumba()


def materialise() -> None:
    """Import Numba, make every kernel's dispatcher (compiled or loaded from the cache on its first call) and put
    the dispatchers in place of the kernels in the globals of every loaded ``handdyn`` module."""
    with _LOCK:
        if _STATE["numba"] is None:
            import numba

            for k in _KERNELS:
                k.dispatcher = numba.njit(**k.opts)(k.py_func)
            _STATE["numba"] = numba
        for name, mod in list(sys.modules.items()):
            if mod is None or not (name == "handdyn" or name.startswith("handdyn.")):
                continue
            g = vars(mod)
            for key, v in list(g.items()):
                if isinstance(v, Kernel) and v.dispatcher is not None:
                    g[key] = v.dispatcher


def use_jit(on: bool = True) -> None:
    """Run the kernels compiled by Numba (the default) or, ``on=False``, as plain Python (no Numba import: for a
    process that computes a few things once, such as ``handdyn analyze``). Once Numba is loaded the kernels stay
    compiled."""
    _STATE["jit"] = bool(on)


def jit_enabled() -> bool:
    """Whether the kernels run compiled (Numba loaded, or loaded on the first kernel call)."""
    return bool(_STATE["jit"]) or _STATE["numba"] is not None


@contextmanager
def interpreted() -> Iterator[None]:
    """Within the block, kernels not yet compiled run as plain Python (:func:`use_jit` ``(False)``); the setting
    before it is restored after it (so a caller in a long-lived process, such as a test calling the command line,
    keeps its compiled kernels afterwards)."""
    before = _STATE["jit"]
    _STATE["jit"] = False
    try:
        yield
    finally:
        _STATE["jit"] = before

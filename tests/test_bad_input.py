"""Bad input, everywhere (issue 13): every public callable of every subpackage's ``__all__`` rejects a corrupted
argument with a handdyn error that names it.

The registry (tests/_bad_input/registry.py) holds one valid call per public callable, built from the ready systems of
``hd.systems``; hypothesis corrupts one argument at a time with the strategies of tests/_bad_input/corrupt.py (wrong
shape, NaN, inf, empty, text, complex, object arrays, 4x4s that are not rigid motions, non-symmetric or indefinite
inertias, negative or zero physical parameters, wrong model objects, short sequences, missing files). A case passes
when the call raises a :class:`handdyn.errors.HanddynError` whose message names the argument as the caller wrote it
(for a singular or infeasible case that is the documented class: SingularConfigurationError, InfeasibleError, ...).
It fails when the call returns (silently accepted, or a NaN returned), raises anything else (a raw NumPy, SciPy,
SymPy, Pinocchio or MuJoCo error), or names another argument. A public callable with no registry entry fails
:func:`test_every_public_callable_is_registered`; the exceptions are listed in the registry with their reasons.
"""

from __future__ import annotations

import importlib
import inspect
import json
import os
import pkgutil
import re
import signal
import warnings
from collections import Counter
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

import handdyn as hd
from handdyn.errors import HanddynError

from ._bad_input.corrupt import CORRUPTIONS, Opaque, draw_corruption, infer_kind
from ._bad_input.known_gaps import KNOWN_GAPS
from ._bad_input.registry import (
    ENTRIES,
    EXCEPTIONS,
    METHOD_EXCEPTIONS,
    METHOD_PENDING,
    MODULE_EXCLUSIONS,
    PENDING,
    Entry,
)
from ._bad_input.world import WORLD

#: hypothesis examples per public callable; each example corrupts every argument in every way of its kind once, with
#: freshly drawn details (which element is NaN, the sign of inf, the scale of a rotation, ...). Derandomized: the
#: same cases on every run (CI stability).
EXAMPLES = 2
TIMEOUT = 20.0  # seconds for one corrupted call: a call that takes longer is reported as a hang

RUN: Counter[str] = Counter()
RECORD = os.environ.get("HANDDYN_BAD_INPUT_RECORD")


# ------------------------------------------------------------------------------------------------ the public API
def public_modules() -> Iterator[str]:
    """``handdyn`` and every public (sub)package under it, new ones included."""
    yield "handdyn"
    for info in pkgutil.walk_packages(hd.__path__, "handdyn."):
        parts = info.name.split(".")
        if any(p.startswith("_") for p in parts) or info.name in MODULE_EXCLUSIONS:
            continue
        yield info.name


def public_callables() -> dict[str, Any]:
    """``{"subpackage.name": object}`` for every callable in a public module's ``__all__`` (exception classes
    excluded: they are raised, not called with user input); a top-level name that a subpackage exports is reported
    under the subpackage."""
    found: dict[str, Any] = {}
    seen: dict[int, str] = {}
    mods = sorted(public_modules(), key=lambda m: (m == "handdyn", m))
    for mod_name in mods:
        mod = importlib.import_module(mod_name)
        for n in getattr(mod, "__all__", ()):
            obj = getattr(mod, n)
            if not callable(obj) or inspect.ismodule(obj):
                continue
            if inspect.isclass(obj) and issubclass(obj, BaseException):
                continue
            key = mod_name.removeprefix("handdyn").lstrip(".")
            qual = f"{key}.{n}" if key else n
            if id(obj) in seen:
                continue
            seen[id(obj)] = qual
            found[qual] = obj
    return found


PUBLIC = public_callables()


def test_every_public_callable_is_registered() -> None:
    """A new public function, class or subpackage fails here until it has a registry entry (or a stated exception)."""
    covered = set(ENTRIES) | set(EXCEPTIONS) | set(PENDING)
    missing = sorted(set(PUBLIC) - covered)
    assert not missing, (
        "public callables with no bad-input registry entry (add one to tests/_bad_input/registry.py, or an exception "
        "with its reason): " + ", ".join(missing)
    )
    stale = sorted(n for n in set(EXCEPTIONS) | set(PENDING) if n not in PUBLIC)
    assert not stale, "registry exceptions for names that are not public (remove them): " + ", ".join(stale)
    for n in ENTRIES:  # methods are registered under their class: the class must be public
        assert n in PUBLIC or n.rsplit(".", 1)[0] in PUBLIC, f"registry entry {n!r} names no public callable"
    assert not set(ENTRIES) & (set(EXCEPTIONS) | set(PENDING)), "a name is both registered and excepted"


def public_methods() -> dict[str, Any]:
    """``{"subpackage.Class.method": function}`` for every public method (class methods and static methods included)
    that a public class defines itself (inherited ones are registered under the class that defines them); classes
    excepted as a whole (result records, abstract bases) are skipped."""
    found: dict[str, Any] = {}
    for qual, obj in PUBLIC.items():
        if not inspect.isclass(obj) or qual in EXCEPTIONS or qual in PENDING:
            continue
        for n, m in vars(obj).items():
            f = m.__func__ if isinstance(m, (classmethod, staticmethod)) else m
            if not n.startswith("_") and inspect.isfunction(f):
                found[f"{qual}.{n}"] = f
    return found


def test_every_public_method_is_registered() -> None:
    """A new public method of a public class fails here until it has a registry entry (or a stated exception)."""
    methods = public_methods()
    covered = set(ENTRIES) | set(METHOD_EXCEPTIONS) | set(METHOD_PENDING)
    missing = sorted(set(methods) - covered)
    assert not missing, "public methods with no bad-input registry entry: " + ", ".join(missing)
    stale = sorted(n for n in set(METHOD_EXCEPTIONS) | set(METHOD_PENDING) if n not in methods)
    assert not stale, "method exceptions for names that are not public methods (remove them): " + ", ".join(stale)
    assert not set(ENTRIES) & (set(METHOD_EXCEPTIONS) | set(METHOD_PENDING)), "a method is registered and excepted"


# ------------------------------------------------------------------------------------------------ running one case
class _Timeout(Exception):
    pass


def _alarm(signum: int, frame: Any) -> None:
    raise _Timeout


def _has_nan(x: Any) -> bool:
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        return isinstance(x, tuple) and any(_has_nan(v) for v in x)
    return bool(a.size) and bool(np.any(np.isnan(a)))  # inf can be a meaningful output (an absent upper bound)


def _names(message: str, arg: str) -> bool:
    return re.search(rf"(?<![A-Za-z0-9_]){re.escape(arg)}(?![A-Za-z0-9_])", message) is not None


def run_case(entry: Entry, f: Callable[..., Any], kwargs: dict[str, Any], arg: str, how: str) -> str | None:
    """None if the corrupted call was rejected by name, else what went wrong."""
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, TIMEOUT)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", RuntimeWarning)
            warnings.simplefilter("error", np.exceptions.ComplexWarning)
            out = f(**kwargs)
    except _Timeout:
        return f"took more than {TIMEOUT:g} s"
    except HanddynError as exc:
        allowed = entry.allow.get((arg, how))
        if allowed is not None and isinstance(exc, allowed):
            return None
        if _names(str(exc), arg):
            return None
        return f"{type(exc).__name__} does not name {arg!r}: {exc}"
    except Exception as exc:
        return f"raw {type(exc).__module__}.{type(exc).__name__}: {str(exc)[:200]}"
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, old)
    return "returned NaN" if _has_nan(out) else "accepted silently"


def _cases(entry: Entry, kwargs: dict[str, Any]) -> list[tuple[str, str, str]]:
    out = []
    for arg, value in kwargs.items():
        kind = entry.kinds[arg] if arg in entry.kinds else infer_kind(arg, value)
        if kind is None:
            continue
        out.extend((arg, kind, how) for how in CORRUPTIONS[kind])
    return out


REGISTERED = sorted(n for n in ENTRIES if n in PUBLIC or n.rsplit(".", 1)[0] in PUBLIC)


@pytest.mark.parametrize("name", REGISTERED)
def test_bad_input(name: str) -> None:
    entry = ENTRIES[name]
    f, kwargs = entry.build(WORLD)
    if entry.verify:  # the valid call must succeed, or the corrupted ones prove nothing
        f(**kwargs)
    cases = _cases(entry, kwargs)
    assert cases, f"{name}: no argument the harness can corrupt (state its kinds in the registry)"
    failures: dict[tuple[str, str], str] = {}
    gaps_seen: set[tuple[str, str]] = set()
    problems: dict[tuple[str, str], str] = {}  # every case that got through, known gaps included (for RECORD)

    @settings(max_examples=EXAMPLES, derandomize=True, deadline=None, phases=(Phase.explicit, Phase.generate),
              suppress_health_check=list(HealthCheck), database=None)
    @given(data=st.data())
    def check(data: st.DataObject) -> None:
        for arg, kind, how in cases:
            bad = draw_corruption(data, kind, how, kwargs[arg], _other_model(kwargs[arg]))
            problem = run_case(entry, f, {**kwargs, arg: bad}, arg, how)
            RUN["cases"] += 1
            if problem is not None:
                problems.setdefault((arg, how), problem)
            if problem is not None and (name, arg, how) in KNOWN_GAPS:
                gaps_seen.add((arg, how))
            elif problem is not None:
                failures.setdefault((arg, how), problem)

    check()
    RUN["names"] += 1
    if RECORD:  # regenerating tests/_bad_input/known_gaps.py (see gaps.py): record every case that got through
        with open(RECORD, "a", encoding="utf-8") as fh:
            for (arg, how), p in sorted(problems.items()):
                fh.write(json.dumps([name, arg, how, p]) + "\n")
        return
    assert not failures, f"{name}: {len(failures)} bad inputs not rejected by name:\n" + "\n".join(
        f"  {arg} <- {how}: {p}" for (arg, how), p in sorted(failures.items())
    )
    fixed = sorted(k[1:] for k in KNOWN_GAPS if k[0] == name and k[1:] not in gaps_seen)
    assert not fixed, f"{name}: known gaps now rejected by name (delete them from _bad_input/known_gaps.py): {fixed}"


def _other_model(value: Any) -> Any:
    """A handdyn model of another type than ``value`` (a chain where a hand is expected, and vice versa)."""
    return WORLD.body if isinstance(value, hd.Chain) else (WORLD.finger if type(value).__module__.startswith(
        "handdyn") else Opaque())


def test_zz_cases_run(capsys: pytest.CaptureFixture[str]) -> None:
    """Print how many corrupted calls the harness ran (last in the file: pytest runs a file in order)."""
    line = (f"bad-input harness: {RUN['cases']} corrupted calls over {RUN['names']} public callables; "
            f"{len(KNOWN_GAPS)} known gaps, {len(PENDING)} names and {len(METHOD_PENDING)} methods pending, "
            f"{len(EXCEPTIONS) + len(METHOD_EXCEPTIONS)} exceptions")
    with capsys.disabled():
        print("\n" + line)
    if RUN["names"]:  # not when this test is selected alone
        assert RUN["cases"] > 0

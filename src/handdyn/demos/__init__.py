"""The built-in examples that ``handdyn demo`` runs, one module per part of the library.

Each module defines ``TITLE`` and ``run(out) -> bool`` (write a report to the text stream ``out``; return False
if a check in it failed). ``ORDER`` is the order ``handdyn demo`` runs them in; ``SECTIONS`` the ones present.
"""

from __future__ import annotations

import importlib
import importlib.util
from types import ModuleType

ORDER: tuple[str, ...] = ("foundation", "constrained", "grasp", "tendon", "hand", "control", "report")
SECTIONS: tuple[str, ...] = tuple(n for n in ORDER if importlib.util.find_spec(f"{__name__}.{n}") is not None)


def load(name: str) -> ModuleType:
    """The demo module of a section."""
    if name not in SECTIONS:
        raise KeyError(f"section: expected one of {SECTIONS}, got {name!r}")
    return importlib.import_module(f"{__name__}.{name}")

"""The built-in examples that ``handdyn demo`` runs, one module per part of the library.

Each module defines ``TITLE`` and ``run(out) -> bool`` (write a report to the text stream ``out``; return False
if a check in it failed). ``SECTIONS`` is the order ``handdyn demo`` runs them in.
"""

from __future__ import annotations

import importlib
from types import ModuleType

SECTIONS: tuple[str, ...] = ("foundation",)


def load(name: str) -> ModuleType:
    """The demo module of a section."""
    if name not in SECTIONS:
        raise KeyError(f"section: expected one of {SECTIONS}, got {name!r}")
    return importlib.import_module(f"{__name__}.{name}")

"""Scenes: a hand, an object, contacts, tendons, a controller, a trajectory and a simulation in one TOML file.

``hd.load_scene(path)`` validates a file against the schema (:func:`schema`, pydantic v2), checks it for physical
nonsense (negative masses, non-positive-definite inertias, contacts off the object, unreachable grasps) and returns a
:class:`Scene` holding the library objects it describes. Every ``handdyn`` command is a function of a scene:
:func:`analyze` (the dict ``handdyn analyze --json`` prints), :func:`simulate_scene` (a run folder, written by
:func:`handdyn.report.write_run`) and :func:`derive` (the symbolic equations of a constrained system). Errors in a
file are one-line :class:`SceneError` exceptions naming the file, the field, what was expected and what was given.
"""

from __future__ import annotations

from ._errors import SceneError
from ._scene import BUILTIN_DIR, Scene, builtin_scenes, load_scene, scene_from_dict, scene_path
from ._reference import reference_markdown, schema
from ._analyze import analyze, format_analysis, has_problems

import importlib
from typing import Any

#: Loaded on first use, so that ``handdyn analyze`` does not import the simulation layer (plants, MuJoCo runner,
#: the report's run folders), the symbolic one or the synthesis one.
_LAZY = {"RunResult": "._simulate", "simulate_scene": "._simulate", "write_analysis_html": "._simulate",
         "derive": "._derive", "synthesis_hand_and_shape": "._synthesis", "write_best_grasp_scene": "._synthesis"}

__all__ = [
    "BUILTIN_DIR",
    "RunResult",
    "Scene",
    "SceneError",
    "analyze",
    "builtin_scenes",
    "derive",
    "format_analysis",
    "has_problems",
    "load_scene",
    "reference_markdown",
    "scene_from_dict",
    "scene_path",
    "schema",
    "simulate_scene",
    "synthesis_hand_and_shape",
    "write_analysis_html",
    "write_best_grasp_scene",
]


def __dir__() -> list[str]:  # dir() lists the API, not the imports
    return sorted(__all__)


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name], __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

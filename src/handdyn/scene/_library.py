"""The one place that names the library's MuJoCo scene builders (``trifinger_box_scene`` and its siblings), for the
tests that compare the built-in scene files with them. They live in
:mod:`handdyn.systems` (``_HOME``)."""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

__all__ = ["MUJOCO_SCENES", "mujoco_scene"]

_HOME = "handdyn.systems"
MUJOCO_SCENES = ("trifinger_box_scene", "trifinger_ball_scene", "planar_box_scene", "planar_ball_scene")


def mujoco_scene(name: str) -> Callable[..., Any]:
    """The library's scene builder ``name`` (one of :data:`MUJOCO_SCENES`), returning a ``GraspScene``."""
    if name not in MUJOCO_SCENES:
        raise KeyError(f"{name!r}: expected one of {MUJOCO_SCENES}")
    return getattr(importlib.import_module(_HOME), name)  # type: ignore[no-any-return]

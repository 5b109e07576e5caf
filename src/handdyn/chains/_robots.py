"""Real robot models shipped by the ``example-robot-data`` package (Allegro hand, TriFinger finger, UR5, ...).

``example-robot-data`` from PyPI installs its URDFs under ``<site-packages>/cmeel.prefix/share/example-robot-data``
and has no Python module; :func:`example_robot_data_dir` finds that folder from the package's metadata.
"""

from __future__ import annotations

import os
from functools import cache
from importlib import metadata
from pathlib import Path

from ..errors import InputError
from ._chain import Chain

__all__ = [
    "ALLEGRO_FINGERS",
    "ALLEGRO_RIGHT_TIPS",
    "allegro_hand",
    "allegro_hand_urdf",
    "example_robot_data_dir",
    "finger_edu_urdf",
    "robot_urdf",
    "ur5_urdf",
]

#: The Allegro hand's fingers, in the order of :func:`allegro_hand`.
ALLEGRO_FINGERS = ("index", "middle", "ring", "thumb")
#: The fingertip links of the right Allegro hand's URDF, one per finger of :data:`ALLEGRO_FINGERS`.
ALLEGRO_RIGHT_TIPS = ("link_3.0_tip", "link_7.0_tip", "link_11.0_tip", "link_15.0_tip")


@cache
def example_robot_data_dir() -> Path:
    """The ``robots`` folder of the installed example-robot-data package."""
    env = os.environ.get("EXAMPLE_ROBOT_DATA_DIR")
    if env:
        return Path(env)
    try:
        dist = metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError as exc:  # pragma: no cover - a dependency of handdyn
        raise InputError("example-robot-data is not installed (pip install example-robot-data)") from exc
    for f in dist.files or ():
        parts = Path(str(f)).parts
        if "example-robot-data" in parts and "robots" in parts:
            i = parts.index("robots")
            return Path(str(dist.locate_file(Path(*parts[: i + 1]))))
    raise InputError("example-robot-data: could not find its robots folder")  # pragma: no cover


def robot_urdf(relative: str) -> Path:
    """The path of a URDF inside example-robot-data's ``robots`` folder, checked to exist."""
    if not isinstance(relative, str):
        raise InputError(f"relative: expected a path relative to example-robot-data's robots folder, got {relative!r}")
    p = example_robot_data_dir() / relative
    if not p.is_file():
        raise InputError(f"relative: no file {relative!r} in example-robot-data ({example_robot_data_dir()})")
    return p


def allegro_hand_urdf(side: str = "right") -> Path:
    """URDF of the Allegro hand (``side`` = "right" or "left")."""
    if side not in ("right", "left"):
        raise InputError(f"side: expected 'right' or 'left', got {side!r}")
    return robot_urdf(f"allegro_hand_description/urdf/allegro_{side}_hand.urdf")


def finger_edu_urdf() -> Path:
    """URDF of one TriFinger finger (``finger_edu``): three revolute joints."""
    return robot_urdf("finger_edu_description/robots/finger_edu.urdf")


def ur5_urdf() -> Path:
    """URDF of the UR5 arm."""
    return robot_urdf("ur_description/urdf/ur5_robot.urdf")


def allegro_hand(side: str = "right", **kwargs: object) -> list[Chain]:
    """The four fingers of the Allegro hand (index, middle, ring, thumb) as chains from the palm.

    Extra keyword arguments go to :func:`handdyn.hand_from_urdf`.
    """
    from ._urdf import hand_from_urdf

    tips = ALLEGRO_RIGHT_TIPS
    return hand_from_urdf(allegro_hand_urdf(side), tips, names=ALLEGRO_FINGERS, **kwargs)  # type: ignore[arg-type]

"""The book's systems, ready to use: constrained mechanical systems (MLS 6.1), grasps (MLS 5 and 6.3) and
tendon-driven fingers (MLS 6.4). Each submodule defines ``__all__``; everything is re-exported here, so
``hd.systems.planar_pendulum()`` works.
"""

from __future__ import annotations

# --- MLS 6.1 constrained systems: handdyn.systems.constrained
from .constrained import *


# --- MLS 5 / 6.3 grasps: handdyn.systems.grasps
from .grasps import *


# --- MLS 6.4 tendon-driven fingers: handdyn.systems.tendons
from . import tendons
from .tendons import *


# --- MLS 6.2 cooperative systems (two arms lifting a box, a robot holding a tool, writing on a table)
from .cooperative import *


# --- MLS 6.2 hands holding objects (TriFinger, Allegro)
from .hands import *

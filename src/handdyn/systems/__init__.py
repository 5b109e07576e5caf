"""The book's systems, ready to use: constrained mechanical systems (MLS 6.1), grasps (MLS 5 and 6.3),
tendon-driven fingers (MLS 6.4), cooperative systems and hands (MLS 6.2) and MuJoCo grasp scenes (MLS 6.5).
Each submodule defines ``__all__``; everything is re-exported here, so ``hd.systems.planar_pendulum()`` and
``hd.systems.trifinger_box_scene()`` work.
"""

# --- MLS 6.1 constrained systems: handdyn.systems.constrained
from . import constrained
from .constrained import *


# --- MLS 5 / 6.3 grasps: handdyn.systems.grasps
from . import grasps
from .grasps import *


# --- MLS 6.4 tendon-driven fingers: handdyn.systems.tendons
from . import tendons
from .tendons import *


# --- MLS 6.2 cooperative systems (two arms lifting a box, a robot holding a tool, writing on a table)
from . import cooperative
from .cooperative import *


# --- MLS 6.2 hands holding objects (TriFinger, Allegro)
from . import hands
from .hands import *


# --- MLS 6.5 MuJoCo grasp scenes (a plant, the matching hand model and the contact geometry)
from . import mujoco_scenes
from .mujoco_scenes import *


__all__ = [
    *constrained.__all__,
    *grasps.__all__,
    "tendons",
    *tendons.__all__,
    *cooperative.__all__,
    *hands.__all__,
    *mujoco_scenes.__all__,
]


def __dir__() -> list[str]:  # dir() lists the API, not the imports
    return sorted(__all__)

"""Grasp synthesis (issue 14): where a hand should put its fingers on an object.

Hands with fingertip geometry (:class:`SynthesisHand`; :func:`allegro`, :func:`trifinger`,
:func:`planar_two_finger`, :func:`hand_from_urdf_tips`), batched synthesis with the exact force-closure verdict
(:func:`synthesize_grasps` returning a :class:`GraspSet`, which round-trips through Parquet), validation of the grasps
on MuJoCo (:func:`validate_grasps`), and sharded datasets, on Ray when there are several workers
(:func:`synthesize_dataset`). Imported on first use (``hd.synthesis``, ``hd.synthesize_grasps``), not by
``import handdyn``.
"""

from ._dataset import DatasetResult, read_dataset, shard_seeds, synthesize_dataset
from ._graspset import GraspSet, read_parquet
from ._hands import SynthesisHand, allegro, hand_from_urdf_tips, planar_two_finger, trifinger
from ._optimize import DescentOptions, StepTimes, SurfaceProxy
from ._system import grasp_system
from ._synthesize import as_synthesis_hand, contact_frames_from_normals, evaluate_grasps, synthesize_grasps
from ._validate import DIRECTIONS, ValidationResult, validate_grasps

__all__ = [
    "DIRECTIONS",
    "DatasetResult",
    "DescentOptions",
    "GraspSet",
    "StepTimes",
    "SurfaceProxy",
    "SynthesisHand",
    "ValidationResult",
    "allegro",
    "as_synthesis_hand",
    "contact_frames_from_normals",
    "evaluate_grasps",
    "grasp_system",
    "hand_from_urdf_tips",
    "planar_two_finger",
    "read_dataset",
    "read_parquet",
    "shard_seeds",
    "synthesize_dataset",
    "synthesize_grasps",
    "trifinger",
    "validate_grasps",
]


def __dir__() -> list[str]:  # dir() lists the API, not the imports
    return sorted(__all__)

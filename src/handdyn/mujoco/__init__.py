"""MuJoCo as an independent plant: MJCF from chains, the plant's state and force conventions, slip, contact
estimators and the closed-loop grasp runner.

The ready-made MuJoCo scenes (``planar_box_scene``, ``trifinger_box_scene``, ... and ``GraspScene``) are in
:mod:`handdyn.systems`.
"""

from ._conventions import (
    EqualityError,
    FingerContacts,
    PlantState,
    body_acceleration_from_qacc,
    free_joint_from_pose,
    pose_from_free_joint,
    qacc_from_body_acceleration,
    quat_to_rotation,
    rotation_to_quat,
)
from ._estimators import BoxFingertips, SphereFingertips
from ._mjcf import mjcf_chain, mjcf_hand
from ._plant import MujocoPlant, mujoco_plant
from ._run import GraspRun, RunEvent
from ._runner import object_trajectory, run_grasp
from ._slip import SlipMeter

__all__ = [
    "BoxFingertips",
    "EqualityError",
    "FingerContacts",
    "GraspRun",
    "MujocoPlant",
    "PlantState",
    "RunEvent",
    "SlipMeter",
    "SphereFingertips",
    "body_acceleration_from_qacc",
    "free_joint_from_pose",
    "mjcf_chain",
    "mjcf_hand",
    "mujoco_plant",
    "object_trajectory",
    "pose_from_free_joint",
    "qacc_from_body_acceleration",
    "quat_to_rotation",
    "rotation_to_quat",
    "run_grasp",
]


def __dir__() -> list[str]:  # dir() lists the API, not the imports
    return sorted(__all__)

"""MuJoCo as an independent plant: MJCF from chains, the plant's state and force conventions, slip, contact
estimators and the closed-loop grasp runner.
"""

from __future__ import annotations

from ._plant import (
    EqualityError,
    FingerContacts,
    MujocoPlant,
    PlantState,
    SlipMeter,
    body_acceleration_from_qacc,
    free_joint_from_pose,
    mjcf_chain,
    mjcf_hand,
    mujoco_plant,
    pose_from_free_joint,
    qacc_from_body_acceleration,
    quat_to_rotation,
    rotation_to_quat,
)
from ._runner import (
    BoxFingertips,
    GraspRun,
    GraspScene,
    RunEvent,
    SphereFingertips,
    object_trajectory,
    planar_ball_scene,
    planar_box_scene,
    run_grasp,
    trifinger_ball_scene,
    trifinger_box_scene,
)

__all__ = [
    "BoxFingertips",
    "EqualityError",
    "FingerContacts",
    "GraspRun",
    "GraspScene",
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
    "planar_ball_scene",
    "planar_box_scene",
    "pose_from_free_joint",
    "qacc_from_body_acceleration",
    "quat_to_rotation",
    "rotation_to_quat",
    "run_grasp",
    "trifinger_ball_scene",
    "trifinger_box_scene",
]

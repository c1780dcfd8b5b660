"""Skeletons: the 31-joint Xia/CMU source skeleton, the 21-joint model skeleton and the 22 SMPL joints of HumanML3D.

The model works on world positions of 21 joints, taken from the 31-joint CMU skeleton of the Xia dataset by dropping
the joints whose offset to their parent is zero (duplicates that add no motion). Positions are computed by FK on all
31 joints first; then the 21 are selected (``MODEL_SOURCE_INDICES``).
"""

from __future__ import annotations

SOURCE_NAMES: tuple[str, ...] = (
    "Hips",                                                       # 0
    "LHipJoint", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase",   # 1-5
    "RHipJoint", "RightUpLeg", "RightLeg", "RightFoot", "RightToeBase",  # 6-10
    "LowerBack", "Spine", "Spine1", "Neck", "Neck1", "Head",      # 11-16
    "LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand",         # 17-20
    "LeftFingerBase", "LeftHandIndex1", "LThumb",                 # 21-23
    "RightShoulder", "RightArm", "RightForeArm", "RightHand",     # 24-27
    "RightFingerBase", "RightHandIndex1", "RThumb",               # 28-30
)
SOURCE_PARENTS: tuple[int, ...] = (
    -1, 0, 1, 2, 3, 4, 0, 6, 7, 8, 9, 0, 11, 12, 13, 14, 15,
    13, 17, 18, 19, 20, 21, 20, 13, 24, 25, 26, 27, 28, 27,
)

MODEL_SOURCE_INDICES: tuple[int, ...] = (
    0, 2, 3, 4, 5, 7, 8, 9, 10, 12, 13, 15, 16, 18, 19, 20, 22, 25, 26, 27, 29)
MODEL_PARENTS: tuple[int, ...] = (
    -1, 0, 1, 2, 3, 0, 5, 6, 7, 0, 9, 10, 11, 10, 13, 14, 15, 10, 17, 18, 19)
MODEL_NAMES: tuple[str, ...] = tuple(SOURCE_NAMES[i] for i in MODEL_SOURCE_INDICES)
NUM_JOINTS = len(MODEL_NAMES)


def model_index(name: str) -> int:
    """Index of a joint of the 21-joint model skeleton by its CMU name."""
    return MODEL_NAMES.index(name)


# Joints of the model skeleton that the preprocessing and the renders use.
ROOT = model_index("Hips")
LEFT_HIP, RIGHT_HIP = model_index("LeftUpLeg"), model_index("RightUpLeg")
LEFT_SHOULDER, RIGHT_SHOULDER = model_index("LeftArm"), model_index("RightArm")
FOOT_JOINTS = tuple(model_index(n) for n in
                    ("LeftFoot", "LeftToeBase", "RightFoot", "RightToeBase"))
HEAD = model_index("Head")
HAND_JOINTS = tuple(model_index(n) for n in ("LeftHand", "RightHand"))

def model_edges() -> tuple[tuple[int, int], ...]:
    """(child, parent) bones of the 21-joint model skeleton."""
    return tuple((j, p) for j, p in enumerate(MODEL_PARENTS) if p >= 0)


# The first 22 SMPL joints, in SMPL order: the joints of HumanML3D's position arrays [F, 22, 3] (``positions``).
SMPL_NAMES: tuple[str, ...] = (
    "pelvis", "left_hip", "right_hip", "spine1", "left_knee", "right_knee", "spine2",  # 0-6
    "left_ankle", "right_ankle", "spine3", "left_foot", "right_foot", "neck",           # 7-12
    "left_collar", "right_collar", "head", "left_shoulder", "right_shoulder",          # 13-17
    "left_elbow", "right_elbow", "left_wrist", "right_wrist",                           # 18-21
)
SMPL_PARENTS: tuple[int, ...] = (
    -1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19)

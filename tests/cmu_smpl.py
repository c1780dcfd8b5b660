"""CMU clips as HumanML3D positions, the test data of the positions tests and bench/bench_positions.py.

There are no HumanML3D files here: a CMU clip (120 fps, 31 joints, units of 1/0.45 inch) becomes [F, 22, 3] in SMPL
joint order, every sixth frame (20 fps), in metres.
"""

import numpy as np

from jaxstyle import bvh, skeleton

# CMU's units: the ASF files behind its BVHs declare "length 0.45", units of 1/0.45 inch.
CMU_UNIT = 0.0254 / 0.45
# Each SMPL joint as a CMU joint, or the midpoint of two (a point fixed on the bone between them).
SMPL_FROM_CMU = {
    "pelvis": ("Hips",), "left_hip": ("LeftUpLeg",), "right_hip": ("RightUpLeg",), "spine1": ("Spine",),
    "left_knee": ("LeftLeg",), "right_knee": ("RightLeg",), "spine2": ("Spine", "Spine1"),
    "left_ankle": ("LeftFoot",), "right_ankle": ("RightFoot",), "spine3": ("Spine1",),
    "left_foot": ("LeftToeBase",), "right_foot": ("RightToeBase",), "neck": ("Neck1",),
    "left_collar": ("Spine1", "LeftArm"), "right_collar": ("Spine1", "RightArm"), "head": ("Head",),
    "left_shoulder": ("LeftArm",), "right_shoulder": ("RightArm",), "left_elbow": ("LeftForeArm",),
    "right_elbow": ("RightForeArm",), "left_wrist": ("LeftHand",), "right_wrist": ("RightHand",),
}


def humanml3d_from_cmu(path, step: int = 6) -> np.ndarray:
    """A CMU clip as HumanML3D positions [F, 22, 3]: SMPL order, every `step`-th frame (20 fps), metres."""
    motion = bvh.read(path)
    world = bvh.world_positions(motion)[::step] * CMU_UNIT
    return np.stack([np.mean([world[:, motion.names.index(n)] for n in SMPL_FROM_CMU[s]], axis=0)
                     for s in skeleton.SMPL_NAMES], axis=1)

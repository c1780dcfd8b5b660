"""Mapping a BVH skeleton onto the 21-joint model skeleton by joint names.

Built-in maps: CMU (Xia, the CMU database), 100STYLE, Mixamo (names bare or with the ``mixamorig:`` / ``mixamorig1:``
prefixes) and the SMPL skeleton fitted to HumanML3D positions (``positions``); else a user map {model joint: file joint}. A value
``"LeftWrist>end@0.27"`` means 27 % of the way from LeftWrist to its End Site, for skeletons whose hands or feet end
in End Sites rather than joints.
"""

from __future__ import annotations

import json
import os
import re

import numpy as np

from jaxstyle import bvh, quat, skeleton

# Model joint -> file joint for the 100STYLE skeleton (23 joints, centimetres).
STYLE100_MAP: dict[str, str] = {
    "Hips": "Hips",
    "LeftUpLeg": "LeftHip", "LeftLeg": "LeftKnee", "LeftFoot": "LeftAnkle", "LeftToeBase": "LeftToe",
    "RightUpLeg": "RightHip", "RightLeg": "RightKnee", "RightFoot": "RightAnkle",
    "RightToeBase": "RightToe",
    "Spine": "Chest", "Spine1": "Chest4", "Neck1": "Neck", "Head": "Head",
    "LeftArm": "LeftShoulder", "LeftForeArm": "LeftElbow", "LeftHand": "LeftWrist",
    "LeftHandIndex1": "LeftWrist>end@0.27",
    "RightArm": "RightShoulder", "RightForeArm": "RightElbow", "RightHand": "RightWrist",
    "RightHandIndex1": "RightWrist>end@0.27",
}
CMU_MAP: dict[str, str] = {name: name for name in skeleton.MODEL_NAMES}
# Mixamo's rig: Hips, Spine, Spine1, Spine2 (the chest the arms hang from), Neck, Head; LeftShoulder is the collar bone.
MIXAMO_MAP: dict[str, str] = {**CMU_MAP, "Spine": "Spine1", "Spine1": "Spine2", "Neck1": "Neck"}
MIXAMO_PREFIXES: tuple[str, ...] = ("", "mixamorig:", "mixamorig1:")
# The SMPL joints of HumanML3D (``skeleton.SMPL_NAMES``): its wrists end the arms; the hand point is the End Site
# that ``positions`` puts beyond each wrist.
SMPL_MAP: dict[str, str] = {
    "Hips": "pelvis",
    "LeftUpLeg": "left_hip", "LeftLeg": "left_knee", "LeftFoot": "left_ankle", "LeftToeBase": "left_foot",
    "RightUpLeg": "right_hip", "RightLeg": "right_knee", "RightFoot": "right_ankle", "RightToeBase": "right_foot",
    "Spine": "spine1", "Spine1": "spine3", "Neck1": "neck", "Head": "head",
    "LeftArm": "left_shoulder", "LeftForeArm": "left_elbow", "LeftHand": "left_wrist",
    "LeftHandIndex1": "left_wrist>end@1",
    "RightArm": "right_shoulder", "RightForeArm": "right_elbow", "RightHand": "right_wrist",
    "RightHandIndex1": "right_wrist>end@1",
}
BUILTIN_MAPS: dict[str, dict[str, str]] = {
    "cmu": CMU_MAP, "100style": STYLE100_MAP,
    **{f"mixamo{' ' + prefix if prefix else ''}": {k: prefix + v for k, v in MIXAMO_MAP.items()}
       for prefix in MIXAMO_PREFIXES},
    "smpl": SMPL_MAP,
}

_END_RE = re.compile(r"^(.+)>end@([0-9.]+)$")


class MappingError(ValueError):
    """A skeleton that cannot be mapped onto the model skeleton."""


def load_map(path: str | os.PathLike) -> dict[str, str]:
    """A user joint map from a JSON file {model joint: file joint}."""
    try:
        with open(path) as f:
            mapping = json.load(f)
    except FileNotFoundError:
        raise MappingError(f"{path}: no such joint-map file") from None
    except json.JSONDecodeError as e:
        raise MappingError(f"{path}:{e.lineno}: not valid JSON ({e.msg})") from None
    if not isinstance(mapping, dict) or not all(isinstance(k, str) and isinstance(v, str)
                                                for k, v in mapping.items()):
        raise MappingError(f"{path}: a joint map must be a JSON object of names, "
                           '{"LeftUpLeg": "L_Thigh", ...}')
    unknown = sorted(set(mapping) - set(skeleton.MODEL_NAMES))
    if unknown:
        raise MappingError(f"{path}: {', '.join(unknown)} are not model joints; the model joints are "
                           + ", ".join(skeleton.MODEL_NAMES))
    return mapping


def _missing(mapping: dict[str, str], names: list[str]) -> list[str]:
    out = []
    for model_name in skeleton.MODEL_NAMES:
        target = mapping.get(model_name)
        if target is None:
            out.append(f"{model_name} (no entry)")
            continue
        m = _END_RE.match(target)
        if (m.group(1) if m else target) not in names:
            out.append(f"{model_name} -> {target}")
    return out


def choose_map(names: list[str], user_map: dict[str, str] | None = None,
               source: str = "the file") -> dict[str, str]:
    """The map for a skeleton: the user's if given, else the built-in one that fits all joints."""
    if user_map is not None:
        merged = {**_best_builtin(names), **user_map}
        missing = _missing(merged, names)
        if missing:
            raise MappingError(f"{source}: the joint map leaves model joints unmapped: "
                               + "; ".join(missing) + f". The file's joints are: {', '.join(names)}")
        return merged
    for mapping in BUILTIN_MAPS.values():
        if not _missing(mapping, names):
            return mapping
    best = _best_builtin(names)
    missing = _missing(best, names)
    raise MappingError(
        f"{source}: the skeleton cannot be mapped onto the 21-joint model skeleton; it lacks "
        + "; ".join(missing)
        + f". The file's joints are: {', '.join(names)}. Pass a JSON joint map from model joint names to "
        "these names (--content-map / --style-map for stylize and generate, data.joint_map for training).")


def _best_builtin(names: list[str]) -> dict[str, str]:
    return min(BUILTIN_MAPS.values(), key=lambda m: len(_missing(m, names)))


def model_points(motion: bvh.Motion, user_map: dict[str, str] | None = None,
                 source: str = "the file") -> tuple[list[int], np.ndarray]:
    """(file joint indices [21], points [21, 3] in their frames) of the model joints on a file skeleton;
    a point is zero, or the fraction of the End Site offset of an ``>end@`` mapping."""
    mapping = choose_map(list(motion.names), user_map, source)
    end_offsets: dict[int, np.ndarray] = {}
    for parent, offset in motion.end_sites:
        end_offsets.setdefault(int(parent), np.asarray(offset, np.float64))
    joints, points = [], np.zeros((skeleton.NUM_JOINTS, 3))
    for k, model_name in enumerate(skeleton.MODEL_NAMES):
        target = mapping[model_name]
        m = _END_RE.match(target)
        if m is None:
            joints.append(motion.names.index(target))
            continue
        j = motion.names.index(m.group(1))
        if j not in end_offsets:
            raise MappingError(f"{source}: {target!r} needs an End Site under {m.group(1)!r}, "
                               "which has none")
        joints.append(j)
        points[k] = float(m.group(2)) * end_offsets[j]
    return joints, points


def model_positions(motion: bvh.Motion, user_map: dict[str, str] | None = None,
                    source: str = "the file") -> np.ndarray:
    """World positions [F, 21, 3] of the model joints of a motion, in file units."""
    joints, points = model_points(motion, user_map, source)
    return place_points(*bvh.world_transforms(motion), joints, points)


def place_points(global_rotations: np.ndarray, global_positions: np.ndarray, joints: list[int],
                 points: np.ndarray) -> np.ndarray:
    """World positions [F, K, 3] of points [K, 3] fixed in the frames of `joints` (from FK output)."""
    idx = np.asarray(joints)
    grot, gpos = global_rotations[:, idx], global_positions[:, idx]
    return gpos + quat.mul_vec(grot, np.broadcast_to(points, gpos.shape))


def skeleton_height(positions: np.ndarray) -> float:
    """Standing height estimate of [F, 21, 3] model positions: head over the lowest foot point."""
    feet = positions[:, list(skeleton.FOOT_JOINTS), 1].min(axis=1)
    return float(np.median(positions[:, skeleton.HEAD, 1] - feet))


# Chains of model joints whose summed lengths give a pose-independent body size.
_SIZE_CHAINS = (("LeftUpLeg", "LeftLeg", "LeftFoot"), ("RightUpLeg", "RightLeg", "RightFoot"),
                ("Hips", "Spine", "Spine1", "Neck1", "Head"))


def bone_height(positions: np.ndarray) -> float:
    """Body size of [F, 21, 3] model positions from bone lengths: mean leg length plus hips-to-head.

    Unlike ``skeleton_height`` it does not depend on posture (a stooped "old" walk has the same bone height as a
    proud one), so it is the measure for scaling one skeleton onto another.
    """
    positions = np.asarray(positions, np.float64)

    def chain(names):
        idx = [skeleton.MODEL_NAMES.index(n) for n in names]
        return np.linalg.norm(np.diff(positions[:, idx], axis=1), axis=-1).sum(axis=1)

    legs = 0.5 * (chain(_SIZE_CHAINS[0]) + chain(_SIZE_CHAINS[1]))
    return float(np.median(legs + chain(_SIZE_CHAINS[2])))


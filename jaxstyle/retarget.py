"""Mapping a BVH skeleton onto the 21-joint model skeleton by joint names.

Built-in maps cover the CMU naming (the Xia files, the CMU database) and the
100STYLE naming. Anything else needs a user map: a JSON object from model
joint names to joint names of the file, e.g. ``{"LeftUpLeg": "L_Thigh", ...}``.
A value may also point part of the way along a joint's End Site bone,
written ``"LeftWrist>end@0.27"`` (27 % of the way from LeftWrist to its End Site),
for skeletons whose hands or feet end in End Sites rather than joints.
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
BUILTIN_MAPS: dict[str, dict[str, str]] = {"cmu": CMU_MAP, "100style": STYLE100_MAP}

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
        + f". The file's joints are: {', '.join(names)}. Pass a JSON joint map "
        "(--joint-map FILE) from model joint names to these names.")


def _best_builtin(names: list[str]) -> dict[str, str]:
    return min(BUILTIN_MAPS.values(), key=lambda m: len(_missing(m, names)))


def model_positions(motion: bvh.Motion, user_map: dict[str, str] | None = None,
                    source: str = "the file") -> np.ndarray:
    """World positions [F, 21, 3] of the model joints of a motion, in file units."""
    mapping = choose_map(list(motion.names), user_map, source)
    grot, gpos = bvh.world_transforms(motion)
    out = np.zeros((motion.num_frames, skeleton.NUM_JOINTS, 3))
    end_offsets = {}
    for parent, offset in motion.end_sites:
        end_offsets.setdefault(int(parent), offset)
    for k, model_name in enumerate(skeleton.MODEL_NAMES):
        target = mapping[model_name]
        m = _END_RE.match(target)
        if m is None:
            out[:, k] = gpos[:, motion.names.index(target)]
            continue
        j = motion.names.index(m.group(1))
        fraction = float(m.group(2))
        if j not in end_offsets:
            raise MappingError(f"{source}: {target!r} needs an End Site under {m.group(1)!r}, "
                               "which has none")
        tip = gpos[:, j] + quat.mul_vec(grot[:, j], np.broadcast_to(end_offsets[j], gpos[:, j].shape))
        out[:, k] = gpos[:, j] + fraction * (tip - gpos[:, j])
    return out


def map_indices(motion: bvh.Motion, user_map: dict[str, str] | None = None,
                source: str = "the file") -> list[int | None]:
    """For each model joint, the index of the file joint it sits on (None for End Site points)."""
    mapping = choose_map(list(motion.names), user_map, source)
    return [None if _END_RE.match(mapping[n]) else motion.names.index(mapping[n])
            for n in skeleton.MODEL_NAMES]


def skeleton_height(positions: np.ndarray) -> float:
    """Standing height estimate of [F, 21, 3] model positions: head over the lowest foot point."""
    feet = positions[:, list(skeleton.FOOT_JOINTS), 1].min(axis=1)
    return float(np.median(positions[:, skeleton.HEAD, 1] - feet))

"""Mapping a BVH skeleton onto the 21-joint model skeleton by joint names.

Built-in maps: CMU (Xia, the CMU database), 100STYLE, Mixamo (names bare or with the ``mixamorig:`` / ``mixamorig1:``
prefixes) and the SMPL skeleton fitted to HumanML3D positions (``positions``); else a user map {model joint: file joint}. A value
``"LeftWrist>end@0.27"`` means 27 % of the way from LeftWrist to its End Site, for skeletons whose hands or feet end
in End Sites rather than joints.
"""

from __future__ import annotations

import dataclasses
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


def read_map_file(path: str | os.PathLike, error: type[ValueError] = MappingError):
    """The JSON value of a joint-map file; `error` naming the file when it is absent or not JSON."""
    try:
        with open(path) as f:
            return json.load(f)
    except FileNotFoundError:
        raise error(f"{path}: no such joint-map file") from None
    except json.JSONDecodeError as e:
        raise error(f"{path}:{e.lineno}: not valid JSON ({e.msg})") from None


def load_map(path: str | os.PathLike) -> dict[str, str]:
    """A user joint map from a JSON file {model joint: file joint}."""
    mapping = read_map_file(path)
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



# -- proportions and rest pose: a pose carried onto another body -----------------------------
# The network has only seen the body it was trained on. A clip on another skeleton is carried onto
# that body, and the result back onto the clip's own, by its joint positions (``repose``):
# - proportions: every model joint keeps its direction from its model parent and its bone is scaled
#   by the ratio of the two bodies' lengths; the root's path by the ratio of leg lengths (hip to
#   floor), and the body stands with its hips at the source's hip height times that ratio;
# - rest pose: where the joints sit on the pelvis (the hips and the spine's base) and on the chest
#   (the shoulders and the neck) is a choice of each skeleton (100STYLE's hips sit level with its
#   root, Xia's below and in front of it). Those bones are turned, in a frame of their segment, from
#   the clip's rest direction to the body's (``Body.rest``: the skeleton with all rotations zero).
#   The limbs' directions are the pose itself and are carried as they are, so an A-pose or a T-pose
#   rest, or other joint axes, change nothing.
# On the body's own skeleton both are the identity, to rounding.

_LEGS = (("LeftUpLeg", "LeftLeg", "LeftFoot"), ("RightUpLeg", "RightLeg", "RightFoot"))
# Segments whose bones leave one joint together: (origin, left, right, up); the frame's x axis runs from the right
# joint to the left one, y towards `up`. Their bones are the origin's children.
_SEGMENTS = tuple(tuple(skeleton.model_index(n) for n in names) for names in
                  (("Hips", "LeftUpLeg", "RightUpLeg", "Spine"), ("Spine1", "LeftArm", "RightArm", "Neck1")))


@dataclasses.dataclass(frozen=True)
class Body:
    """The proportions and rest pose of a body on the 21 model joints."""

    bones: np.ndarray  # [21] or [F, 21]: each model joint's distance from its model parent (the root's: 0)
    leg: float         # hip to ankle (both legs' mean) plus the ankle's height over the toe at rest: hip to floor
    rest: np.ndarray   # [21, 3] the model joints with every rotation of the skeleton zero

    def fixed(self) -> "Body":
        """The same body with each bone at its median length over frames."""
        bones = self.bones if self.bones.ndim == 1 else np.median(self.bones, axis=0)
        return dataclasses.replace(self, bones=bones)


def rest_pose(motion: bvh.Motion, joints: list[int], points: np.ndarray) -> np.ndarray:
    """The model joints [21, 3] of a skeleton with all its rotations zero, root at the origin (``model_points``)."""
    rest = motion.with_animation(quat.identity((1, motion.num_joints), np.float64), np.zeros((1, 3)))
    return place_points(*bvh.world_transforms(rest), joints, points)[0]


def body_of(positions: np.ndarray, rest: np.ndarray) -> Body:
    """The body of model positions [F, 21, 3] on a skeleton whose rest pose is `rest` [21, 3]: its bone lengths
    frame by frame, and its leg: the median hip-to-ankle length plus the ankle's height over the toe at rest."""
    positions = np.asarray(positions, np.float64)
    parents = np.asarray(skeleton.MODEL_PARENTS)
    bones = np.zeros(positions.shape[:2])
    bones[:, 1:] = np.linalg.norm(positions[:, 1:] - positions[:, parents[1:]], axis=-1)
    legs = [bones[:, [skeleton.model_index(n) for n in chain[1:]]].sum(axis=1) for chain in _LEGS]
    rest = np.asarray(rest, np.float64)
    feet = [rest[skeleton.model_index(side + "Foot"), 1] - rest[[skeleton.model_index(side + n) for n in
                                                                  ("Foot", "ToeBase")], 1].min()
            for side in ("Left", "Right")]
    leg = np.median(0.5 * (legs[0] + legs[1])) + 0.5 * (feet[0] + feet[1])
    return Body(bones=bones, leg=float(leg), rest=rest)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12)


def _segment_frame(p: np.ndarray, origin: int, left: int, right: int, up: int) -> np.ndarray:
    """Orthonormal frames [..., 3, 3] (columns x, y, z) of a segment of positions [..., 21, 3]."""
    x = _unit(p[..., left, :] - p[..., right, :])
    y = p[..., up, :] - p[..., origin, :]
    y = _unit(y - (y * x).sum(-1, keepdims=True) * x)
    return np.stack([x, y, np.cross(x, y)], axis=-1)


def _children(joint: int) -> list[int]:
    return [k for k, parent in enumerate(skeleton.MODEL_PARENTS) if parent == joint]


def _placement_turns(source: Body, target: Body) -> dict[int, np.ndarray]:
    """Per segment bone (child joint), the turn [4] in its segment's frame from the source's rest direction to the
    target's."""
    turns = {}
    for origin, *axes in _SEGMENTS:
        frames = [_segment_frame(body.rest, origin, *axes) for body in (source, target)]
        for j in _children(origin):
            here = [f.T @ (body.rest[j] - body.rest[origin]) for f, body in zip(frames, (source, target))]
            turns[j] = quat.between(here[0], here[1])
    return turns


def repose(positions: np.ndarray, source: Body, target: Body) -> np.ndarray:
    """The pose of model positions [F, 21, 3] on body `source` (floor at y = 0), put on body `target`.

    Each joint keeps its direction from its model parent, or for the bones of the pelvis and the chest turns it in
    the segment's frame from the source's rest direction to the target's. Each bone is scaled by the ratio of the
    two bodies' lengths (per frame where a body's bones are [F, 21]), so positions with the source's own bones get
    the target's exactly, and a network's prediction on the source body keeps its own small departures from it.
    The root's path on the ground is scaled by target.leg / source.leg about the origin, and the body stands with its
    hip joints at the source's hip height times that ratio.
    """
    p = np.asarray(positions, np.float64)
    parents = np.asarray(skeleton.MODEL_PARENTS)
    vectors = p[:, 1:] - p[:, parents[1:]]
    directions = np.zeros_like(p)
    directions[:, 1:] = _unit(vectors)
    lengths = np.zeros(p.shape[:2])
    scale = np.broadcast_to(target.bones, p.shape[:2])[:, 1:] / np.broadcast_to(source.bones, p.shape[:2])[:, 1:]
    lengths[:, 1:] = np.linalg.norm(vectors, axis=-1) * scale
    turns = _placement_turns(source, target)
    for origin, *axes in _SEGMENTS:
        frame = _segment_frame(p, origin, *axes)
        for j in _children(origin):
            local = np.einsum("fji,fj->fi", frame, directions[:, j])
            turned = quat.mul_vec(np.broadcast_to(turns[j], local.shape[:-1] + (4,)), local)
            directions[:, j] = np.einsum("fij,fj->fi", frame, turned)
    ratio = target.leg / source.leg
    out = np.empty_like(p)
    out[:, skeleton.ROOT] = p[:, skeleton.ROOT] * ratio
    for j, parent in enumerate(parents):
        if parent >= 0:
            out[:, j] = out[:, parent] + lengths[:, j, None] * directions[:, j]
    # Where the hip joints sit below the root differs between skeletons: the body is lifted or lowered so that
    # the hips, not the root, stand at the source's height times the leg ratio, which keeps the feet on the floor.
    hips = [skeleton.LEFT_HIP, skeleton.RIGHT_HIP]
    out[..., 1] += (p[:, hips, 1].mean(axis=1) * ratio - out[:, hips, 1].mean(axis=1))[:, None]
    return out


def flat_segments(body: Body, size: float, fraction: float = 1e-3) -> list[str]:
    """The segments (pelvis, chest) of `body`'s rest pose with no frame: the left and right joints on one point, or
    the up joint on their line (within `fraction` of `size`)."""
    flat = []
    for name, (origin, left, right, up) in zip(("pelvis", "chest"), _SEGMENTS):
        across = body.rest[left] - body.rest[right]
        rise = body.rest[up] - body.rest[origin]
        width = np.linalg.norm(across)
        if width < fraction * size or np.linalg.norm(np.cross(across / max(width, 1e-12), rise)) < fraction * size:
            flat.append(f"{name} ({', '.join(skeleton.MODEL_NAMES[j] for j in (origin, left, right, up))})")
    return flat


def short_bones(body: Body, size: float, fraction: float = 1e-3) -> list[str]:
    """`Parent-child` names of the model bones of `body` shorter than `fraction` of `size` (no direction to carry)."""
    rest = body.fixed().bones
    return [f"{skeleton.MODEL_NAMES[p]}-{skeleton.MODEL_NAMES[j]}" for j, p in enumerate(skeleton.MODEL_PARENTS)
            if p >= 0 and rest[j] < fraction * size]

"""Joint positions in and out: HumanML3D's ``[F, 22, 3]`` arrays, and any ``[F, J, 3]`` array mapped onto the model.

Positions hold no rotations, so they become a BVH motion in three steps: a skeleton is fitted to them
(``fit_skeleton``: each bone at the median of its length over the clip, the rest pose their mean pose, turned to face
+z), its rotations are found by inverse kinematics (``to_motion``), and forward kinematics gives the positions back
(``from_motion``).

HumanML3D (Guo et al. 2022, ``new_joints/*.npy``) stores the first 22 SMPL joints in SMPL order
(``skeleton.SMPL_NAMES``), y up, in metres, at 20 fps. Its arms end at the wrists; the model's hand point
(``LeftHandIndex1``) is the End Site that continues each forearm by ``END_FRACTION`` of its length. Any other array
takes a map ``{model joint: column}`` over all 21 model joints (``load_index_map``) and is fitted on the model's own
21-joint tree. Its frame rate comes from the caller, else from a sidecar JSON beside the array (``X.json`` with
``{"fps": 30}`` for ``X.npy``), else (HumanML3D only) 20.
"""

from __future__ import annotations

import dataclasses
import json
import os
import pathlib

import numpy as np

from jaxstyle import bvh, kinematics, quat, retarget, skeleton

HUMANML3D_FPS = 20.0
# Each End Site continues its joint's bone by this fraction of the bone's length; beyond a wrist it is the model's
# hand point: on the CMU skeleton the model was trained on, LeftHandIndex1 lies 0.18-0.21 forearm lengths beyond
# the wrist.
END_FRACTION = 0.2
_ROOT_CHANNELS = ("Xposition", "Yposition", "Zposition", "Zrotation", "Yrotation", "Xrotation")
_JOINT_CHANNELS = ("Zrotation", "Yrotation", "Xrotation")
# Model joints whose left-minus-right sum gives a pose's heading (as ``preprocess.facing_yaw``).
_ACROSS = (("LeftUpLeg", "RightUpLeg"), ("LeftArm", "RightArm"))


class PositionsError(ValueError):
    """A positions file or joint map that cannot be read; the message names the file and the value."""


@dataclasses.dataclass(frozen=True)
class Layout:
    """A skeleton over the joints of a positions array, and how it maps onto the model joints.

    names, parents: the skeleton's joints (each parent before its children, -1 for the root); columns: the array
    column of each; width: the array's joints per frame; joint_map: model joint -> skeleton joint (``retarget``'s
    form); fps: frames per second; kind: "humanml3d" or "mapped".
    """

    names: tuple[str, ...]
    parents: tuple[int, ...]
    columns: tuple[int, ...]
    width: int
    joint_map: dict[str, str]
    fps: float
    kind: str


def humanml3d_layout(fps: float = HUMANML3D_FPS) -> Layout:
    """HumanML3D's 22 SMPL joints on the SMPL tree."""
    return Layout(names=skeleton.SMPL_NAMES, parents=skeleton.SMPL_PARENTS,
                  columns=tuple(range(len(skeleton.SMPL_NAMES))), width=len(skeleton.SMPL_NAMES),
                  joint_map=retarget.SMPL_MAP, fps=float(fps), kind="humanml3d")


def mapped_layout(index_map: dict[str, int], width: int, fps: float) -> Layout:
    """An array of `width` joints whose columns `index_map` names for every model joint, on the model's tree."""
    return Layout(names=skeleton.MODEL_NAMES, parents=skeleton.MODEL_PARENTS,
                  columns=tuple(int(index_map[n]) for n in skeleton.MODEL_NAMES), width=int(width),
                  joint_map=retarget.CMU_MAP, fps=float(fps), kind="mapped")


def load_index_map(path: str | os.PathLike) -> dict[str, int]:
    """A map {model joint: column} of a positions array from a JSON file, naming every model joint."""
    mapping = retarget.read_map_file(path, PositionsError)
    if not isinstance(mapping, dict) or not all(
            isinstance(v, int) and not isinstance(v, bool) and v >= 0 for v in mapping.values()):
        raise PositionsError(f'{path}: a positions joint map is a JSON object {{model joint: column}} of '
                             f'columns 0, 1, ... of the array, e.g. {{"Hips": 0, "LeftUpLeg": 1, ...}}')
    unknown = sorted(set(mapping) - set(skeleton.MODEL_NAMES))
    missing = [n for n in skeleton.MODEL_NAMES if n not in mapping]
    if unknown or missing:
        raise PositionsError(f"{path}: " + "; ".join(
            ([f"{', '.join(unknown)} are not model joints"] if unknown else [])
            + ([f"{', '.join(missing)} have no column"] if missing else []))
            + f"; a positions joint map names a column for each of the model joints {', '.join(skeleton.MODEL_NAMES)}")
    return mapping


def frame_rate(path: str | os.PathLike, fps: float | None = None, default: float | None = None) -> float:
    """`fps` when given, else the ``fps`` of the sidecar JSON beside `path`, else `default`."""
    source = "the frame rate"
    if fps is None:
        sidecar = pathlib.Path(path).with_suffix(".json")
        if sidecar.is_file():
            try:
                fps = json.loads(sidecar.read_text()).get("fps")
            except (json.JSONDecodeError, AttributeError):
                raise PositionsError(f'{sidecar}: not a JSON object such as {{"fps": 30}}') from None
            source = f"{sidecar}: fps"
        else:
            fps = default
    if fps is None:
        raise PositionsError(f"{path}: no frame rate: give one (--fps), or a sidecar {pathlib.Path(path).stem}.json "
                             'beside it holding {"fps": N}')
    if isinstance(fps, bool) or not isinstance(fps, (int, float)) or not np.isfinite(fps) or fps <= 0:
        raise PositionsError(f"{source} {fps!r}: give a positive number of frames per second")
    return float(fps)


def read(path: str | os.PathLike, index_map: dict[str, int] | None = None,
         fps: float | None = None) -> tuple[np.ndarray, Layout]:
    """Positions [F, J, 3] (float64) from a ``.npy`` file and their layout: HumanML3D's without `index_map`."""
    try:
        array = np.load(path, allow_pickle=False)
    except FileNotFoundError:
        raise PositionsError(f"{path}: no such file") from None
    except (OSError, ValueError) as e:
        raise PositionsError(f"{path}: not a NumPy .npy array ({e})") from None
    if not isinstance(array, np.ndarray) or array.ndim != 3 or array.shape[-1] != 3:
        shape = getattr(array, "shape", "an archive")
        raise PositionsError(f"{path}: holds {shape}; joint positions are an array [frames, joints, 3]")
    if not np.issubdtype(array.dtype, np.number):
        raise PositionsError(f"{path}: holds {array.dtype} values; joint positions are numbers")
    if array.shape[0] < 2:
        raise PositionsError(f"{path}: has {array.shape[0]} frame(s); a motion needs at least 2")
    bad = np.argwhere(~np.isfinite(array))
    if len(bad):
        raise PositionsError(f"{path}: holds NaN or inf (first at frame {bad[0][0]}, joint {bad[0][1]})")
    width = array.shape[1]
    rate = frame_rate(path, fps, HUMANML3D_FPS if index_map is None else None)
    if index_map is None:
        if width != len(skeleton.SMPL_NAMES):
            raise PositionsError(f"{path}: has {width} joints per frame; HumanML3D positions have 22 (SMPL order). "
                                 "For another layout, give a joint map {model joint: column}")
        return array.astype(np.float64), humanml3d_layout(rate)
    outside = {k: v for k, v in index_map.items() if v >= width}
    if outside:
        raise PositionsError(f"{path}: has {width} joints per frame; the joint map names columns past them: "
                             + ", ".join(f"{k}: {v}" for k, v in outside.items()))
    return array.astype(np.float64), mapped_layout(index_map, width, rate)


def held(layout: Layout) -> np.ndarray:
    """[21] whether each model joint is a joint of the layout (not an End Site point, as HumanML3D's hands)."""
    return np.array([layout.joint_map[name] in layout.names for name in skeleton.MODEL_NAMES])


def model_positions(positions: np.ndarray, layout: Layout) -> np.ndarray:
    """The model joints [F, 21, 3] of positions [F, J, 3]; a model joint on an End Site (``"joint>end@f"``) continues
    its joint's bone by f x ``END_FRACTION``, where ``fit_skeleton`` puts it."""
    out = np.zeros((positions.shape[0], skeleton.NUM_JOINTS, 3))
    for k, name in enumerate(skeleton.MODEL_NAMES):
        joint, _, fraction = layout.joint_map[name].partition(">end@")
        at = layout.names.index(joint)
        out[:, k] = positions[:, layout.columns[at]]
        if fraction:
            bone = out[:, k] - positions[:, layout.columns[layout.parents[at]]]
            out[:, k] += float(fraction) * END_FRACTION * bone
    return out


def height(positions: np.ndarray, layout: Layout) -> float:
    """The skeleton's standing height (``retarget.skeleton_height``) of positions [F, J, 3], in their units."""
    return retarget.skeleton_height(model_positions(positions, layout))


def _depth_first(parents: tuple[int, ...]) -> list[int]:
    """The joints in the order a BVH file lists them: each subtree right after its joint."""
    children = {j: [c for c, p in enumerate(parents) if p == j] for j in range(-1, len(parents))}
    order, stack = [], list(reversed(children[-1]))
    while stack:
        j = stack.pop()
        order.append(j)
        stack.extend(reversed(children[j]))
    return order


def _best_rotations(source: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Rotations [F, 3, 3] taking the vectors source [F, n, 3] closest onto target [F, n, 3] (Kabsch)."""
    u, _, vt = np.linalg.svd(np.einsum("fki,fkj->fij", target, source))
    d = np.sign(np.linalg.det(u @ vt))
    return u @ (np.eye(3) * np.stack([np.ones_like(d), np.ones_like(d), d], -1)[:, None, :]) @ vt


def _rigid_mean(vectors: np.ndarray) -> np.ndarray:
    """The rigid set of vectors [n, 3] closest to `vectors` [F, n, 3] over the frames: each at its median length,
    their shape the mean after turning every frame onto it, turned as the frames are on average."""
    lengths = np.median(np.linalg.norm(vectors, axis=-1), axis=0)
    rigid = vectors / np.maximum(np.linalg.norm(vectors, axis=-1, keepdims=True), 1e-12) * lengths[:, None]
    shape = rigid[0]
    for _ in range(3):
        turns = _best_rotations(rigid, np.broadcast_to(shape, rigid.shape))
        shape = np.einsum("fij,fkj->fki", turns, rigid).mean(axis=0)
    shape = shape @ _best_rotations(shape[None], vectors.mean(axis=0)[None])[0].T
    return shape / np.maximum(np.linalg.norm(shape, axis=-1, keepdims=True), 1e-12) * lengths[:, None]


def _facing(joints: np.ndarray, names: tuple[str, ...], joint_map: dict[str, str]) -> np.ndarray:
    """Unit quaternions [F, 4] about +y that turn each frame of `joints` [F, K, 3] to face +z."""
    across = sum(joints[:, names.index(joint_map[left])] - joints[:, names.index(joint_map[right])]
                 for left, right in _ACROSS)
    forward = np.cross(across, np.array([0.0, 1.0, 0.0]))
    yaw = np.where(np.hypot(forward[:, 0], forward[:, 2]) > 1e-9, np.arctan2(forward[:, 0], forward[:, 2]), 0.0)
    return quat.from_axis_angle(np.array([0.0, 1.0, 0.0]), -yaw)


def fit_skeleton(positions: np.ndarray, layout: Layout) -> bvh.Motion:
    """A one-frame BVH skeleton (rest pose, joints in file order) over the layout's joints of positions [F, J, 3].

    Each joint's children keep the shape they have across the clip (the pelvis with both hips and the spine moves
    as one piece): their offsets are the rigid mean (``_rigid_mean``) of the bones in each frame turned to face +z.
    The root's offset is zero; every joint without children ends in an End Site continuing its bone by
    ``END_FRACTION``.
    """
    order = _depth_first(layout.parents)
    names = tuple(layout.names[i] for i in order)
    parents = tuple(-1 if layout.parents[i] < 0 else order.index(layout.parents[i]) for i in order)
    joints = positions[:, [layout.columns[i] for i in order]]
    joints = quat.mul_vec(_facing(joints, names, layout.joint_map)[:, None], joints)
    offsets = np.zeros((len(names), 3))
    for parent in sorted(set(parents) - {-1}):
        children = [c for c, p in enumerate(parents) if p == parent]
        offsets[children] = _rigid_mean(joints[:, children] - joints[:, parent:parent + 1])
    channels = [_ROOT_CHANNELS if p < 0 else _JOINT_CHANNELS for p in parents]
    leaves = [j for j in range(len(names)) if j not in parents]
    return bvh.Motion(names=list(names), parents=np.asarray(parents), offsets=offsets, channels=channels,
                      end_sites=[(j, END_FRACTION * offsets[j]) for j in leaves], frame_time=1.0 / layout.fps,
                      values=np.zeros((1, sum(len(c) for c in channels))))


def to_motion(positions: np.ndarray, layout: Layout, *, steps: int,
              template: bvh.Motion | None = None) -> bvh.Motion:
    """A motion whose FK puts the layout's joints on positions [F, J, 3], at the layout's frame rate.

    On `template` (a skeleton over the layout's joint names, e.g. an earlier ``fit_skeleton``) when given, else on
    ``fit_skeleton(positions, layout)``. Rotations start at the closed-form fit from the rest pose
    (``kinematics.fit_rotations``), then take `steps` L-BFGS iterations (``kinematics.inverse_kinematics``; 0: the
    closed-form fit alone, nothing compiled).
    """
    template = fit_skeleton(positions, layout) if template is None else template
    missing = [n for n in layout.names if n not in template.names]
    if missing:
        raise PositionsError(f"the skeleton lacks the joints {', '.join(missing)} of the positions' layout")
    columns = [layout.columns[layout.names.index(n)] if n in layout.names else None for n in template.names]
    joints = tuple(j for j, c in enumerate(columns) if c is not None)
    targets = positions[:, [columns[j] for j in joints]]
    frames, parents = positions.shape[0], template.parents_tuple
    local = np.repeat(template.local_positions[:1], frames, axis=0)
    root = parents.index(-1)
    if root in joints:
        local[:, root] = targets[:, joints.index(root)]
    points = np.zeros((len(joints), 3))
    init = kinematics.fit_rotations(targets, quat.identity((frames, len(parents)), np.float64), local, parents,
                                    joints, points)
    if steps == 0:
        return template.with_animation(init, local[:, root], frame_time=1.0 / layout.fps)
    # every joint has a target, so smoothing over time would only pull the motion off them
    result = kinematics.inverse_kinematics(targets, init, local, parents, joints, points,
                                           scale=height(positions, layout), steps=steps, smoothness=0.0)
    return template.with_animation(result.rotations, result.root_positions, frame_time=1.0 / layout.fps)


def from_motion(motion: bvh.Motion, layout: Layout) -> np.ndarray:
    """Positions [F, J, 3] in the layout's columns from a motion over its joints (FK); NaN in columns it leaves out."""
    missing = [n for n in layout.names if n not in motion.names]
    if missing:
        raise PositionsError(f"the motion lacks the joints {', '.join(missing)} of the positions' layout")
    world = bvh.world_positions(motion)
    out = np.full((motion.num_frames, layout.width, 3), np.nan)
    out[:, list(layout.columns)] = world[:, [motion.names.index(n) for n in layout.names]]
    return out

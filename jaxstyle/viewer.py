"""An interactive page of motions: one self-contained HTML file (inline data and script, no network, no server).

The page shows the clips side by side or overlaid (one colour each), with play/pause, a frame slider, speed,
an orbit/zoom camera that frames the bodies (``jaxstyle.framing``, as the GIF render does), a ground grid, the
root's path on the ground, foot contacts (orange; ``jaxstyle.contacts`` on the model joints, for skeletons that
map onto them), the clip names and the frame. Its URL hash opens a given frame and view:
``view.html#frame=40&paused&layout=overlay&azimuth=35&elevation=12&zoom=1&speed=1``.

Positions are stored as int16 multiples of a per-clip quantum (at most 1e-3 body heights for clips within 32
body heights of their start), base64-encoded: about 8 bytes per joint and frame.
"""

from __future__ import annotations

import base64
import dataclasses
import html
import importlib.resources
import json
import os
import pathlib
import re

import numpy as np

from jaxstyle import atomic, bvh, contacts, framing, retarget, skeleton

NPY_FPS = 30.0  # frame rate of a .npy of positions, which stores none (the bundled model's rate)
_QUANTUM = 1e-3  # body heights per int16 step, at the least


class ViewerError(ValueError):
    """A file the viewer cannot show (its name and the reason in the message)."""


@dataclasses.dataclass(frozen=True)
class ViewClip:
    """One motion for the page."""
    name: str
    positions: np.ndarray            # [F, J, 3] world positions, y up, in file units
    parents: tuple[int, ...]         # [J] parent of each joint (-1: the root, joint 0)
    fps: float
    size: float                      # units per body height (retarget.bone_height where the skeleton maps)
    contacts: np.ndarray | None      # [F, J] joint planted on the ground, or None (no foot joints known)
    sides: tuple[int, ...]           # [J] 0 centre, 1 left, 2 right (framing.shades order)
    head: int                        # the joint drawn as the head


def side(name: str) -> int:
    """1 for a left joint, 2 for a right one, 0 otherwise, by its name (LeftArm, l_hip, LThumb, ...)."""
    for value, word, letter in ((1, "left", "L"), (2, "right", "R")):
        if name.lower().startswith(word) or re.match(rf"^{letter}([A-Z_]|$)|^{letter.lower()}_", name):
            return value
    return 0


def _body_size(size: float, source) -> float:
    """`size` (units per body height), or ViewerError naming `source` where the joints do not spread."""
    if not (np.isfinite(size) and size > 0):
        raise ViewerError(f"{source}: the body has no size (its joints do not spread out), nothing to show")
    return float(size)


def model_clip(name: str, positions: np.ndarray, fps: float, size: float | None = None) -> ViewClip:
    """A clip of model-joint positions [F, 21, 3] (the CLI's .npy, a stylize view), with its foot contacts."""
    positions = np.asarray(positions, np.float64)
    size = _body_size(retarget.bone_height(positions) if size is None else size, name)
    flags = np.zeros(positions.shape[:2], bool)
    flags[:, list(skeleton.FOOT_JOINTS)] = contacts.detect(positions, fps, retarget.skeleton_height(positions))
    return ViewClip(name, positions, skeleton.MODEL_PARENTS, float(fps), float(size), flags,
                    tuple(side(n) for n in skeleton.MODEL_NAMES), skeleton.HEAD)


def bvh_clip(path: str | os.PathLike, joint_map: dict[str, str] | None = None,
             name: str | None = None) -> ViewClip:
    """A BVH file on its own skeleton; foot contacts where the skeleton maps onto the model joints."""
    motion = bvh.read(path)
    if motion.num_frames == 0:
        raise ViewerError(f"{path}: has no frames to show")
    positions = bvh.world_positions(motion)
    fps = 1.0 / motion.frame_time
    sides = tuple(side(n) for n in motion.names)
    try:
        joints, points = retarget.model_points(motion, joint_map, source=str(path))
    except retarget.MappingError:
        size = _body_size(float(np.median(np.ptp(positions[..., 1], axis=1))), path)
        return ViewClip(name or pathlib.Path(path).name, positions, tuple(motion.parents), fps, size, None, sides,
                        int(np.argmax(positions[0, :, 1])))
    model = retarget.place_points(*bvh.world_transforms(motion), joints, points)
    flags = np.zeros(positions.shape[:2], bool)
    found = contacts.detect(model, fps, retarget.skeleton_height(model))
    for k, joint in enumerate(skeleton.FOOT_JOINTS):
        flags[:, joints[joint]] |= found[:, k]
    return ViewClip(name or pathlib.Path(path).name, positions, tuple(motion.parents), fps,
                    _body_size(retarget.bone_height(model), path), flags, sides, joints[skeleton.HEAD])


def load(path: str | os.PathLike, npy_fps: float = NPY_FPS) -> ViewClip:
    """A .bvh file, or a .npy of model-joint positions [F, 21, 3] (shown at `npy_fps`); ViewerError when neither."""
    path = pathlib.Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".bvh", ".npy"):
        raise ViewerError(f"{path}: give a .bvh file or a .npy of positions [frames, 21, 3]")
    if not path.is_file():
        raise ViewerError(f"{path}: no such file")
    if suffix == ".bvh":
        return bvh_clip(path)
    try:
        positions = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError):
        raise ViewerError(f"{path}: not a readable .npy file of numbers") from None
    if positions.ndim != 3 or positions.shape[1:] != (skeleton.NUM_JOINTS, 3) or len(positions) < 1:
        raise ViewerError(f"{path}: holds an array of shape {positions.shape}; the viewer reads model-joint "
                          f"positions [frames, {skeleton.NUM_JOINTS}, 3]")
    if positions.dtype.kind not in "fiu" or not np.isfinite(positions).all():
        raise ViewerError(f"{path}: the positions are not all finite real numbers ({positions.dtype})")
    return model_clip(path.name, positions, npy_fps, _body_size(retarget.bone_height(positions), path))


def _int16(values: np.ndarray, quantum: float) -> str:
    return base64.b64encode(np.round(values / quantum).astype("<i2").tobytes()).decode("ascii")


def _runs(flags: np.ndarray) -> list[list[int]]:
    """[joint, start, stop] of each run of True in [F, J] contact flags."""
    out = []
    for j in np.flatnonzero(flags.any(0)):
        edges = np.diff(np.concatenate([[0], flags[:, j].astype(np.int8), [0]]))
        out += [[int(j), int(a), int(b)] for a, b in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1))]
    return out


def encode(clip: ViewClip) -> dict:
    """A clip as the page reads it: positions in body heights (framing.normalized), the camera's track, sizes."""
    p = framing.normalized(clip.positions, clip.size)
    targets = framing.follow(p, clip.fps)
    room = framing.extent(p, targets)
    quantum = max(_QUANTUM, float(np.abs(p).max()) / 32000)
    return {"name": clip.name, "fps": clip.fps, "frames": int(p.shape[0]), "joints": int(p.shape[1]),
            "parents": [int(x) for x in clip.parents], "sides": list(clip.sides), "head": int(clip.head),
            "quantum": quantum, "positions": _int16(p, quantum), "track": _int16(targets[:, [0, 2]], quantum),
            "top": room.top, "halfWidth": room.half_width,
            "contacts": None if clip.contacts is None else _runs(clip.contacts)}


def decode(data: dict) -> np.ndarray:
    """The positions [F, J, 3] in body heights that an ``encode`` dict carries (what the page draws)."""
    raw = np.frombuffer(base64.b64decode(data["positions"]), "<i2").astype(np.float64)
    return raw.reshape(data["frames"], data["joints"], 3) * data["quantum"]


def _framing() -> dict:
    names = ("AZIMUTH", "ELEVATION", "FOV", "FILL", "WIDTH_FILL", "GRID", "GRID_RADIUS", "BACKGROUND", "GRID_COLOUR",
             "PATH_COLOUR", "CONTACT_COLOUR", "TEXT_COLOUR")
    return {n.lower(): getattr(framing, n) for n in names}


def page(clips: list[ViewClip]) -> str:
    """The HTML text of the page showing `clips`."""
    if not clips:
        raise ViewerError("no clips to show")
    data = {"framing": _framing(), "shades": [framing.shades(c) for c in framing.COLOURS],
            "clips": [encode(c) for c in clips]}
    package = importlib.resources.files("jaxstyle")
    parts = {"title": html.escape("jaxstyle: " + ", ".join(c.name for c in clips)),
             "data": json.dumps(data, separators=(",", ":")).replace("<", "\\u003c"),  # no tag in the data
             "script": package.joinpath("viewer.js").read_text()}
    return re.sub(r"\{\{(\w+)\}\}", lambda m: parts[m.group(1)], package.joinpath("viewer.html").read_text())


def write_html(clips: list[ViewClip], out_path: str | os.PathLike) -> None:
    """Writes the page showing `clips` to `out_path` (beside it first, then moved into place)."""
    text = page(clips)
    with atomic.replacing(out_path) as tmp:
        pathlib.Path(tmp).write_text(text, encoding="utf-8")

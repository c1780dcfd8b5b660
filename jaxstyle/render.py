"""Pictures of motions: frame strips (PNG, matplotlib) and side-by-side animations (GIF/MP4, Pillow).

Motions are [T, 21, 3] world positions of the model skeleton, y up.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import shutil
import struct
import subprocess
from typing import Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from PIL import GifImagePlugin, Image, ImageDraw, ImageFont  # noqa: E402

from jaxstyle import atomic, contacts, framing, retarget, skeleton  # noqa: E402

_LEFT = {i for i, n in enumerate(skeleton.MODEL_NAMES) if n.startswith("Left")}
_RIGHT = {i for i, n in enumerate(skeleton.MODEL_NAMES) if n.startswith("Right")}


def _bone_color(child: int) -> str:
    return "tab:red" if child in _LEFT else "tab:blue" if child in _RIGHT else "0.2"


def _limits(motions: Sequence[np.ndarray]) -> tuple[np.ndarray, float]:
    allp = np.concatenate([m.reshape(-1, 3) for m in motions])
    center = (allp.max(0) + allp.min(0)) / 2
    half = float((allp.max(0) - allp.min(0)).max() / 2) * 1.05 + 1e-6
    return center, half


def _draw_pose(ax, pose: np.ndarray, alpha: float = 1.0) -> None:
    for child, parent in skeleton.model_edges():
        a, b = pose[parent], pose[child]
        # Draw with y up: matplotlib's 3-D axes have z up, so plot (x, z, y).
        ax.plot([a[0], b[0]], [a[2], b[2]], [a[1], b[1]], color=_bone_color(child), lw=2, alpha=alpha)


def _setup_axis(ax, center: np.ndarray, half: float, title: str = "") -> None:
    ax.set_xlim(center[0] - half, center[0] + half)
    ax.set_ylim(center[2] - half, center[2] + half)
    ax.set_zlim(max(center[1] - half, -0.05 * half), max(center[1] - half, -0.05 * half) + 2 * half)
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=12, azim=-60)
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_zticks([])
    if title:
        ax.set_title(title, fontsize=8)


def frame_strip(motions: Sequence[np.ndarray], path: str | os.PathLike,
                titles: Sequence[str] | None = None, frames: int = 6, suptitle: str = "") -> None:
    """A PNG with one row per motion and `frames` evenly spaced poses per row, each posed in place."""
    rows = len(motions)
    fig = plt.figure(figsize=(1.6 * frames, 1.8 * rows))
    for r, motion in enumerate(motions):
        motion = np.asarray(motion)
        idx = np.linspace(0, motion.shape[0] - 1, frames).round().astype(int)
        center, half = _limits([motion[idx] - motion[idx, :1, :] * np.array([1, 0, 1])])
        for k, t in enumerate(idx):
            ax = fig.add_subplot(rows, frames, r * frames + k + 1, projection="3d")
            pose = motion[t] - motion[t, 0] * np.array([1.0, 0.0, 1.0])
            _draw_pose(ax, pose)
            label = (titles[r] if titles else "") if k == 0 else ""
            _setup_axis(ax, center, half, f"{label}\nframe {t}" if label else f"frame {t}")
    if suptitle:
        fig.suptitle(suptitle, fontsize=10)
    save_figure(fig, path)


def save_figure(fig, path: str | os.PathLike, dpi: int = 80) -> None:
    """Lays out and writes a figure (its format from the extension) in one piece, then closes it."""
    try:
        fig.tight_layout()
        with atomic.replacing(path, keep_suffix=True) as tmp:
            fig.savefig(tmp, dpi=dpi)
    finally:
        plt.close(fig)


# -- animations: drawn with Pillow on a fixed palette, framed as the HTML viewer frames them (jaxstyle.framing) --

PANEL = (320, 340)       # width, height of one motion's panel, pixels
MAX_GIF_FPS = 50.0       # GIF delays count hundredths of a second; faster motions drop frames to this rate
_BACKGROUND, _GRID, _PATH, _TEXT, _CONTACT, _FIRST_COLOUR = range(6)
_TRANSPARENT = 31        # palette index of the GIF's unchanged pixels (no colour uses it)
_PALETTE = np.zeros((32, 3), np.uint8)
_PALETTE[:_FIRST_COLOUR] = [framing.BACKGROUND, framing.GRID_COLOUR, framing.PATH_COLOUR, framing.TEXT_COLOUR,
                            framing.CONTACT_COLOUR]
_PALETTE[_FIRST_COLOUR:_FIRST_COLOUR + 3 * len(framing.COLOURS)] = [
    s for c in framing.COLOURS for s in framing.shades(c)]
_EDGES = np.asarray(skeleton.model_edges())  # (child, parent)
_SIDE = [1 if i in _LEFT else 2 if i in _RIGHT else 0 for i in range(skeleton.NUM_JOINTS)]


@dataclasses.dataclass(frozen=True)
class _Panel:
    """One motion's drawing, in panel pixels, frame by frame."""
    title: str
    colour: int            # palette index of the motion's centre shade (left: +1, right: +2)
    joints: np.ndarray     # [F, 21, 2]
    order: np.ndarray      # [F, bones] bones from far to near
    grid: np.ndarray       # [F, L, 2, 2] grid segments
    trail: np.ndarray      # [F, K, 2] the root's path over the last TRAIL_SECONDS on the ground
    contact: np.ndarray    # [F, 4] foot contacts (contacts.detect)


def _panel(motion: np.ndarray, fps: float, title: str, index: int) -> _Panel:
    width, height = PANEL
    p = framing.normalized(motion, retarget.bone_height(motion))
    targets = framing.follow(p, fps)
    room = framing.extent(p, targets)
    dist = framing.distance(room, width / height)

    def seen(points):
        return framing.project(points, targets, dist, height, width)

    joints, depth = seen(p)
    frames = np.arange(len(p))
    back = np.clip(frames[:, None] - np.arange(int(framing.TRAIL_SECONDS * fps), -1, -1), 0, None)
    ground = p[back, 0] * np.array([1.0, 0.0, 1.0])
    grid = framing.grid_lines(targets, framing.grid_radius(room, dist))
    return _Panel(title, _FIRST_COLOUR + 3 * (index % len(framing.COLOURS)), joints,
                  np.argsort(-(depth[:, _EDGES[:, 0]] + depth[:, _EDGES[:, 1]]), axis=1),
                  seen(grid.reshape(len(p), -1, 3))[0].reshape(grid.shape[:3] + (2,)), seen(ground)[0],
                  contacts.detect(motion, fps, retarget.skeleton_height(motion)))


def _draw(panel: _Panel, f: int, font) -> np.ndarray:
    """Frame `f` of a panel as palette indices [height, width]."""
    image = Image.new("L", PANEL, _BACKGROUND)
    draw = ImageDraw.Draw(image)
    for a, b in panel.grid[f].tolist():
        draw.line([tuple(a), tuple(b)], fill=_GRID, width=1)
    draw.line([tuple(x) for x in panel.trail[f].tolist()], fill=_PATH, width=2)
    joints = panel.joints[f].tolist()
    for bone in panel.order[f]:
        child, parent = _EDGES[bone]
        draw.line([tuple(joints[parent]), tuple(joints[child])], fill=panel.colour + int(_SIDE[child]), width=3)
    for joint in (skeleton.HEAD, *np.asarray(skeleton.FOOT_JOINTS)[panel.contact[f]]):
        x, y = joints[joint]
        radius = 5 if joint == skeleton.HEAD else 4
        draw.ellipse([x - radius, y - radius, x + radius, y + radius],
                     fill=panel.colour if joint == skeleton.HEAD else _CONTACT)
    draw.text((5, 4), f"{panel.title}  {f}", fill=_TEXT, font=font)
    return np.asarray(image)


class _Gif:
    """A looping GIF on the fixed palette written frame by frame: each frame only the box that changed, its
    unchanged pixels transparent (so memory stays one frame, whatever the length)."""

    def __init__(self, path: str, size: tuple[int, int], fps: float):
        self.file, self.previous, self.fps, self.count = open(path, "wb"), None, fps, 0
        packed = 0x80 | (4 << 4) | 4  # a global table of 2 ** 5 colours
        self.file.write(b"GIF89a" + struct.pack("<HHBBB", *size, packed, _BACKGROUND, 0) + _PALETTE.tobytes()
                        + b"!\xff\x0bNETSCAPE2.0\x03\x01\x00\x00\x00")

    def add(self, frame: np.ndarray) -> None:
        changed = np.ones(frame.shape, bool) if self.previous is None else frame != self.previous
        rows, cols = np.flatnonzero(changed.any(1)), np.flatnonzero(changed.any(0))
        top, bottom = (rows[0], rows[-1] + 1) if len(rows) else (0, 1)
        left, right = (cols[0], cols[-1] + 1) if len(cols) else (0, 1)
        box = np.where(changed[top:bottom, left:right], frame[top:bottom, left:right], _TRANSPARENT)
        # delays in hundredths of a second, rounded so that their sum keeps to the motion's clock
        delay = round((self.count + 1) * 100 / self.fps) - round(self.count * 100 / self.fps)
        for chunk in GifImagePlugin.getdata(Image.fromarray(box.astype(np.uint8)), offset=(int(left), int(top)),
                                            duration=10 * delay, transparency=_TRANSPARENT, disposal=1):
            self.file.write(chunk)
        self.previous, self.count = frame, self.count + 1

    def close(self) -> None:
        self.file.write(b";")
        self.file.close()


class _Mp4:
    """An H.264 MP4 from ffmpeg, fed raw RGB frames through a pipe."""

    def __init__(self, path: str, size: tuple[int, int], fps: float):
        self.process = subprocess.Popen(
            [shutil.which("ffmpeg"), "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgb24",
             "-s", f"{size[0]}x{size[1]}", "-r", f"{fps:g}", "-i", "-", "-pix_fmt", "yuv420p", "-preset", "veryfast",
             "-f", "mp4", path],
            stdin=subprocess.PIPE)

    def add(self, frame: np.ndarray) -> None:
        self.process.stdin.write(_PALETTE[frame].tobytes())

    def close(self) -> None:
        self.process.stdin.close()
        if self.process.wait() != 0:
            raise RuntimeError(f"ffmpeg exited with status {self.process.returncode}")


def animate(motions: Sequence[np.ndarray], path: str | os.PathLike,
            titles: Sequence[str] | None = None, fps: float = 30.0) -> list[str]:
    """Side-by-side animation of motions: a GIF, and an MP4 beside it when ffmpeg exists; the paths written.

    Each motion has its panel, camera (``jaxstyle.framing``: the body fills most of the panel's height and is
    followed over a ground grid), root path and foot contacts (orange), in one colour per motion.
    """
    motions = [np.asarray(m, np.float64) for m in motions]
    titles = list(titles) if titles else [""] * len(motions)
    panels = [_panel(m, fps, t, i) for i, (m, t) in enumerate(zip(motions, titles))]
    step = max(1, int(np.ceil(fps / MAX_GIF_FPS - 1e-9)))
    size = (PANEL[0] * len(panels), PANEL[1])
    kinds = [(".gif", _Gif)] + [(".mp4", _Mp4)] * bool(shutil.which("ffmpeg"))
    stem = os.path.splitext(os.fspath(path))[0]
    font = ImageFont.load_default(12)
    with contextlib.ExitStack() as stack:
        scratch = [stack.enter_context(atomic.replacing(stem + ext, keep_suffix=True)) for ext, _ in kinds]
        sinks = [kind(tmp, size, fps / step) for tmp, (_, kind) in zip(scratch, kinds)]
        try:
            for t in range(0, max(len(m) for m in motions), step):
                frame = np.concatenate([_draw(p, min(t, len(p.joints) - 1), font) for p in panels], axis=1)
                for sink in sinks:
                    sink.add(frame)
        finally:
            for sink in sinks:
                sink.close()
    return [stem + ext for ext, _ in kinds]

"""Pictures of motions with matplotlib: frame strips (PNG) and side-by-side animations (GIF/MP4).

Motions are [T, 21, 3] world positions of the model skeleton, y up.
"""

from __future__ import annotations

import os
import shutil
from typing import Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib import animation  # noqa: E402

from jaxstyle import atomic, skeleton  # noqa: E402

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


def animate(motions: Sequence[np.ndarray], path: str | os.PathLike,
            titles: Sequence[str] | None = None, fps: float = 30.0) -> list[str]:
    """Side-by-side animation of motions: a GIF, and an MP4 beside it when ffmpeg exists; the paths written."""
    motions = [np.asarray(m) for m in motions]
    frames = max(m.shape[0] for m in motions)
    fig = plt.figure(figsize=(3.2 * len(motions), 3.4))
    axes = [fig.add_subplot(1, len(motions), i + 1, projection="3d") for i in range(len(motions))]
    # The camera follows each root over the ground with a body-sized view, so figures stay large.
    halves = [0.75 * float(np.ptp(m[..., 1], axis=-1).max()) + 1e-6 for m in motions]

    def update(t):
        for i, (ax, m) in enumerate(zip(axes, motions)):
            ax.cla()
            f = min(t, m.shape[0] - 1)
            center = np.array([m[f, 0, 0], halves[i] + m[:, :, 1].min(), m[f, 0, 2]])
            trail = m[max(0, f - 60):f + 1, 0]
            ax.plot(trail[:, 0], trail[:, 2], np.full(len(trail), m[:, :, 1].min()), color="0.7", lw=1)
            _draw_pose(ax, m[f])
            _setup_axis(ax, center, halves[i], (titles[i] if titles else "") + f"  {f}")
        return []

    fig.subplots_adjust(left=0, right=1, bottom=0, top=0.92, wspace=0)
    anim = animation.FuncAnimation(fig, update, frames=frames, interval=1000 / fps, blit=False)
    writers = [(".gif", animation.PillowWriter)] + [(".mp4", animation.FFMpegWriter)] * bool(shutil.which("ffmpeg"))
    stem, written = os.path.splitext(os.fspath(path))[0], []
    try:
        for extension, writer in writers:
            with atomic.replacing(stem + extension, keep_suffix=True) as tmp:
                anim.save(tmp, writer=writer(fps=fps))
            written.append(stem + extension)
    finally:
        plt.close(fig)
    return written

"""The side-by-side animation (render.animate): its frames, timing and framing, read back with Pillow."""

import shutil

import numpy as np
import pytest
from PIL import Image, ImageSequence

from jaxstyle import framing, render, retarget
from jaxstyle.data import synthetic


@pytest.fixture(scope="module")
def walks() -> list[np.ndarray]:
    """Model-joint positions [F, 21, 3] of two synthetic walks, in file units."""
    return [retarget.model_positions(synthetic.render(synthetic.sample_content("walk", seed), style, fps=30.0))
            for seed, style in ((0, "old"), (1, "proud"))]


def _frames(path) -> list[np.ndarray]:
    with Image.open(path) as gif:
        return [np.asarray(f.convert("RGB"), np.int32) for f in ImageSequence.Iterator(gif)]


def _body_rows(frame: np.ndarray, panel: int) -> np.ndarray:
    """The rows of a panel holding pixels of its motion's colour (any of its three shades)."""
    width = render.PANEL[0]
    part = frame[:, panel * width:(panel + 1) * width]
    near = [np.abs(part - s).sum(-1) == 0 for s in framing.shades(framing.COLOURS[panel])]
    return np.flatnonzero(np.logical_or.reduce(near).any(axis=1))


def test_gif_has_a_frame_per_motion_frame_on_the_motions_clock(walks, tmp_path):
    written = render.animate(walks, tmp_path / "walk.gif", titles=["old", "proud"], fps=30.0)
    assert written[0] == str(tmp_path / "walk.gif")
    assert written[1:] == ([str(tmp_path / "walk.mp4")] if shutil.which("ffmpeg") else [])
    frames = max(len(w) for w in walks)
    with Image.open(written[0]) as gif:
        assert gif.size == (2 * render.PANEL[0], render.PANEL[1]) and gif.n_frames == frames
        durations = []
        for f in ImageSequence.Iterator(gif):
            durations.append(f.info["duration"])
    assert sum(durations) == pytest.approx(1000 * frames / 30.0, abs=10)  # 3-4 hundredths each, no drift
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(p.rsplit("/", 1)[1] for p in written)


def test_each_body_fills_most_of_its_panel_and_moves(walks, tmp_path):
    frames = _frames(render.animate(walks, tmp_path / "walk.gif", fps=30.0)[0])
    for panel in range(2):
        spans = []
        for t in (0, len(frames) // 2):
            rows = _body_rows(frames[t], panel)
            spans.append((rows[-1] - rows[0] + 1) / render.PANEL[1])
        assert min(spans) >= 0.5, spans
    first, middle = frames[0], frames[len(frames) // 2]
    assert (np.abs(first - middle).sum(-1) > 0).mean() > 0.01


def test_fast_motions_drop_frames_to_the_gif_rate(walks, tmp_path):
    fast = np.repeat(walks[0], 3, axis=0)  # the same walk as if at 90 fps, three times the frames
    with Image.open(render.animate([fast], tmp_path / "fast.gif", fps=90.0)[0]) as gif:
        count = gif.n_frames
        total = sum(f.info["duration"] for f in ImageSequence.Iterator(gif))
    assert count == int(np.ceil(len(fast) / 2)) and total == pytest.approx(1000 * len(fast) / 90.0, abs=10)

"""How long ``render.animate`` takes on the views `stylize --render` hands it, the render alone.

    python bench/bench_render.py [--content ../shared/data/100style/angry_reference.bvh]
                                 [--style ../shared/data/xia/old_01_000.bvh] [--frames N] [--views V.npz]

Restyles the content with the bundled model (not timed), then times ``render.animate`` on the three
views (content, reference, result) into a temporary GIF and prints the seconds, the frames per
second rendered and the GIF's size. `--frames` renders only the first N frames of each view;
`--views` keeps the views in an .npz (computed once, read back on later calls). Prints its
figures; asserts nothing. The load average is printed beside them: the cores may be shared.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import tempfile
import time

import numpy as np

from common import DATA

TARGET_S = 60.0


def views(content: str, style: str, cache: str | None) -> tuple[list[np.ndarray], float]:
    """The (content, reference, result) views of `stylize` and the run's frame rate (read from `cache` if given)."""
    if cache and pathlib.Path(cache).is_file():
        saved = np.load(cache)
        return [saved["content"], saved["reference"], saved["result"]], float(saved["fps"])
    from jaxstyle import compilation, inference, transfer
    compilation.use_persistent_cache()
    run = inference.load_pretrained(branches=("stylizer",))
    _, shown = transfer.stylize(run, transfer.load_clip(content), transfer.load_clip(style))
    if cache:
        np.savez(cache, fps=run.fps, **shown)
    return [shown["content"], shown["reference"], shown["result"]], run.fps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--content", default=str(DATA / "100style" / "angry_reference.bvh"))
    parser.add_argument("--style", default=str(DATA / "xia" / "old_01_000.bvh"))
    parser.add_argument("--frames", type=int, default=None)
    parser.add_argument("--views", default=None)
    args = parser.parse_args()
    motions, fps = views(args.content, args.style, args.views)
    motions = [m[:args.frames] for m in motions]
    from jaxstyle import render
    with tempfile.TemporaryDirectory(prefix="jaxstyle-bench-") as tmp:
        start = time.perf_counter()
        written = render.animate(motions, pathlib.Path(tmp) / "out.gif",
                                 titles=["content", "reference", "result"], fps=fps)
        seconds = time.perf_counter() - start
        size = os.path.getsize(written[0])
    frames = max(len(m) for m in motions)
    print(f"render.animate: {frames} frames x {len(motions)} panels at {fps:g} fps ({frames / fps:.1f} s of "
          f"motion) in {seconds:.1f} s ({frames / seconds:.1f} frames/s), GIF {size / 1e6:.1f} MB; "
          f"target <= {TARGET_S:.0f} s; load average {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()

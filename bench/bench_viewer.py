"""The viewer's page for a 10-second clip: its size, and how long headless Chromium takes to open it.

    python bench/bench_viewer.py [--source ../shared/data/cmu/01_01.bvh] [--seconds 10] [--repeats 5]
                                 [--chromium chromium]

Cuts `--seconds` of the source (from 2 s in) into a temporary folder, writes its page with
``viewer.write_html`` (timed) and opens it `--repeats` times with ``chromium --headless --dump-dom``.
For each opening it reads the page's own clock, ``performance.now()`` when its first frame is drawn
(the ``data-drawn-ms`` of its status element: milliseconds from the start of navigation, data decoded
and the first frame on the canvas), and times the whole Chromium process from outside (browser start
and exit included). Prints the figures; asserts nothing. The load average is printed beside them.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import re
import shutil
import statistics
import subprocess
import tempfile
import time

from common import DATA

TARGET_BYTES, TARGET_S = 1_000_000, 2.0


def open_once(chromium: str, page: pathlib.Path, profile: pathlib.Path) -> tuple[float, float]:
    """(the page's first-frame time in ms, the Chromium process's wall seconds) of one headless opening."""
    start = time.perf_counter()
    done = subprocess.run([chromium, "--headless", "--no-sandbox", "--disable-gpu", f"--user-data-dir={profile}",
                           "--window-size=1200,800", "--dump-dom", page.as_uri() + "#paused"],
                          capture_output=True, text=True, timeout=120)
    wall = time.perf_counter() - start
    found = re.search(r'data-drawn-ms="([0-9.]+)"', done.stdout)
    if done.returncode != 0 or not found:
        raise SystemExit(f"the page did not draw its first frame:\n{done.stderr[-2000:]}")
    return float(found.group(1)), wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--source", default=str(DATA / "cmu" / "01_01.bvh"))
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--chromium", default=shutil.which("chromium") or "chromium")
    args = parser.parse_args()
    from jaxstyle import bvh, viewer
    with tempfile.TemporaryDirectory(prefix="jaxstyle-bench-") as tmp:
        tmp = pathlib.Path(tmp)
        motion = bvh.read(args.source)
        frames = int(round(args.seconds / motion.frame_time))
        start = min(int(round(2 / motion.frame_time)), motion.num_frames - frames)
        bvh.write(tmp / "clip.bvh", bvh.select_frames(motion, slice(start, start + frames)))
        began = time.perf_counter()
        viewer.write_html([viewer.load(tmp / "clip.bvh")], tmp / "view.html")
        written = time.perf_counter() - began
        size = (tmp / "view.html").stat().st_size
        runs = [open_once(args.chromium, tmp / "view.html", tmp / "profile") for _ in range(args.repeats)]
    drawn, wall = zip(*runs)
    print(f"{frames} frames x {motion.num_joints} joints at {1 / motion.frame_time:.0f} Hz of {args.source}: "
          f"page {size / 1e6:.3f} MB (target <= {TARGET_BYTES / 1e6:.0f} MB), written in {written:.2f} s; "
          f"first frame drawn {statistics.median(drawn):.0f} ms after navigation (median of {len(drawn)}, "
          f"{min(drawn):.0f}-{max(drawn):.0f}; target < {TARGET_S:.0f} s); headless Chromium start to exit "
          f"{statistics.median(wall):.2f} s ({min(wall):.2f}-{max(wall):.2f}); load average {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()

"""Benchmark: a 100STYLE-sized folder (about 4 million frames at 60 Hz) through train.py.

    python bench/bench_scale.py [--frames 4000000] [--clip-frames 4000] [--steps 3] [--dir DIR] [--keep]

Writes a folder of 100STYLE-named BVH files (``<Style>/<Style>_<kind>.bvh``,
100 styles x the 10 file kinds) into a temporary directory outside the
repository, each cut from the 100STYLE reference clip (../shared/data/100style)
at its own start frame, tiled past its end, and moved on the ground, so that
no two files are equal. Then builds the preprocessing cache with
``python -m jaxstyle.data DIR`` (the settings of configs/xia.py: 30 fps,
32-frame windows, stride 4) and prints its seconds and peak memory, and runs
``train.py --config configs/xia.py
--config.dataset=folder --config.data_dir=DIR`` for a few steps twice: once
with an empty training cache (the data cache is built again inside train.py)
and once more on the cache it built. For each it prints the seconds from start to the first logged
training step and the peak resident memory of the train.py process
(``os.wait4``'s max RSS; memory-mapped clip frames that were read count in it).

Prints figures only; it asserts nothing about time or memory.
"""

import argparse
import os
import pathlib
import re
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np
from common import DATA, REPO

from jaxstyle import bvh

KINDS = ("FW", "BW", "FR", "BR", "ID", "SR", "SW", "TR1", "TR2", "TR3")
SOURCE = DATA / "100style" / "angry_reference.bvh"
STEP_LINE = re.compile(r"step \d+/\d+ ")
DATA_LINE = re.compile(r"\] data: ")


def write_folder(root: pathlib.Path, frames: int, clip_frames: int, styles: int = 100) -> tuple[int, int]:
    """The BVH files of the folder; returns (files, frames) written."""
    source = bvh.read(SOURCE)
    tiled = bvh.select_frames(source, np.arange(clip_frames + source.num_frames) % source.num_frames)
    files = -(-frames // clip_frames)
    names = [(f"Style{s:03d}", kind) for s in range(styles) for kind in KINDS]
    if files > len(names):
        raise SystemExit(f"--frames {frames}: more than {len(names)} files of {clip_frames} frames; "
                         "raise --clip-frames")
    written = 0
    for k, (style, kind) in enumerate(names[:files]):
        start = (97 * k) % source.num_frames
        clip = bvh.select_frames(tiled, slice(start, start + clip_frames))
        root_positions = clip.local_positions[:, 0] + np.array([3.0 * (k % 17), 0.0, -2.0 * (k % 11)])
        clip = clip.with_animation(clip.rotations, root_positions, frame_time=clip.frame_time)
        (root / style).mkdir(parents=True, exist_ok=True)
        bvh.write(root / style / f"{style}_{kind}.bvh", clip)
        written += clip.num_frames
    return files, written


def _run(command: list[str]) -> tuple[float, int, int, list[str]]:
    """(seconds, peak RSS in KiB, exit code, output lines) of a child process."""
    start = time.perf_counter()
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines = proc.stdout.read().splitlines()
    _, status, usage = os.wait4(proc.pid, 0)
    return time.perf_counter() - start, usage.ru_maxrss, os.waitstatus_to_exitcode(status), lines


def build_cache(data_dir: pathlib.Path, cache_dir: pathlib.Path) -> int:
    """Prints the seconds and peak RSS of ``python -m jaxstyle.data`` building the folder's cache entry."""
    seconds, rss, code, lines = _run([sys.executable, "-m", "jaxstyle.data", str(data_dir), "--cache-dir",
                                     str(cache_dir), "--fps", "30", "--window", "32", "--stride", "4"])
    first = next((line for line in lines if line.startswith("dataset folder")), "(no summary line)")
    print(f"python -m jaxstyle.data (builds the cache): {seconds:.1f} s, peak RSS {rss / 1024:.0f} MiB "
          f"(exit {code}); {first}", flush=True)
    if code != 0:
        print("\n".join(lines[-20:]), file=sys.stderr)
    return code


def train_once(data_dir: pathlib.Path, cache_dir: pathlib.Path, workdir: pathlib.Path, steps: int):
    """(seconds to the data loaded, to the first logged step, in all; peak RSS in MiB; exit code) of a train.py run."""
    command = [sys.executable, str(REPO / "train.py"), "--config", str(REPO / "configs" / "xia.py"),
               "--config.dataset=folder", f"--config.data_dir={data_dir}", f"--config.cache_dir={cache_dir}",
               f"--config.train.num_steps={steps}", "--config.train.log_every=1",
               f"--config.train.eval_every={steps}", f"--config.train.checkpoint_every={steps}",
               f"--workdir={workdir}", "--alsologtostderr"]
    start = time.perf_counter()
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    loaded, first, tail = None, None, []
    for line in proc.stdout:
        tail = (tail + [line])[-20:]
        if loaded is None and DATA_LINE.search(line):
            loaded = time.perf_counter() - start
        if first is None and STEP_LINE.search(line):
            first = time.perf_counter() - start
    _, status, usage = os.wait4(proc.pid, 0)
    total = time.perf_counter() - start
    code = os.waitstatus_to_exitcode(status)
    if code != 0:
        print("".join(tail), file=sys.stderr)
    return loaded, first, total, usage.ru_maxrss / 1024, code


def _seconds(value: float | None) -> str:
    return "n/a (no such log line)" if value is None else f"{value:.1f} s"


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--frames", type=int, default=4_000_000, help="frames at 60 Hz in all (default 4 million)")
    p.add_argument("--clip-frames", type=int, default=4000, help="frames per file (default 4000)")
    p.add_argument("--steps", type=int, default=3, help="training steps per run (default 3)")
    p.add_argument("--dir", default=None, help="where to write (default: a new temporary directory)")
    p.add_argument("--keep", action="store_true", help="keep the folder, cache and runs afterwards")
    args = p.parse_args()
    if not SOURCE.is_file():
        raise SystemExit(f"{SOURCE}: not found; the benchmark cuts its files from this clip")
    base = pathlib.Path(args.dir) if args.dir else pathlib.Path(tempfile.mkdtemp(prefix="jaxstyle-scale-"))
    if REPO in base.resolve().parents:
        raise SystemExit(f"--dir {base}: is inside the repository; give a folder outside it")
    data = base / "100style"
    try:
        start = time.perf_counter()
        files, frames = write_folder(data, args.frames, args.clip_frames)
        size = sum(f.stat().st_size for f in data.rglob("*.bvh")) / 2 ** 30
        print(f"folder {data}: {files} files, {frames} frames at 60 Hz ({frames / 60 / 3600:.1f} h), "
              f"{size:.2f} GiB of BVH, written in {time.perf_counter() - start:.0f} s", flush=True)
        if build_cache(data, base / "data-cache") != 0:
            return 1
        for name in ("empty cache (builds it)", "cache built above"):
            loaded, first, total, rss, code = train_once(data, base / "cache", base / f"run-{name[:5]}",
                                                         args.steps)
            print(f"train.py, {args.steps} steps, {name}: data loaded after {_seconds(loaded)}, first training "
                  f"step logged after {_seconds(first)}, finished after {total:.1f} s (exit {code}); "
                  f"peak RSS {rss:.0f} MiB", flush=True)
            if code != 0:
                return 1
        entry = next((base / "cache").glob("folder-*"))
        frames_file = entry / "clip_frames.npy"
        print(f"cache entry {entry.name}: clip_frames.npy {frames_file.stat().st_size / 2 ** 20:.0f} MiB, "
              f"arrays.npz {(entry / 'arrays.npz').stat().st_size / 2 ** 20:.0f} MiB")
    finally:
        if not args.keep:
            shutil.rmtree(base, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""How long `jaxstyle stylize` takes on a 10-second, 120 Hz clip, end to end and by stage.

    python bench/bench_stylize.py [--source ../shared/data/cmu/01_01.bvh] [--seconds 10]
                                  [--style ../shared/data/xia/old_01_000.bvh] [--ik-steps N]

Cuts `--seconds` of the source take (120 Hz; frames from 2 s in, past a CMU
take's T-pose) into a temporary folder, then, each with a cold compilation
cache (a fresh, empty cache folder) and with the same cache warm:
  * the command line, `python -m jaxstyle stylize` without --ckpt and --render,
    timed from outside (wall and CPU seconds of the child process);
  * the same steps in a fresh process timed by stage: start-up (Python, JAX,
    the package), load (the two BVH files and the bundled model), network
    (``transfer.stylize``), IK (``transfer.restyled_bvh``), write (the BVH,
    read back as the command does, and the .npy).
It also prints how far the written BVH is from the model's predictions (mean and
max, % of the height) with the feet planted and with --no-plant.
Prints its figures; asserts nothing. The load average is printed beside them:
the cores may be shared.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import resource
import subprocess
import sys
import tempfile
import time

from common import DATA, REPO

TARGET_S = 15.0


def cut_clip(source: pathlib.Path, seconds: float, out: pathlib.Path) -> tuple[int, float]:
    """`seconds` of `source` from 2 s in, written to `out`; (frames, fps)."""
    from jaxstyle import bvh
    motion = bvh.read(source)
    fps = 1.0 / motion.frame_time
    frames = int(round(seconds * fps))
    start = min(int(round(2 * fps)), motion.num_frames - frames)
    if start < 0:
        raise SystemExit(f"{source}: {motion.num_frames / fps:.1f} s long, shorter than --seconds {seconds}")
    bvh.write(out, bvh.select_frames(motion, slice(start, start + frames)))
    return frames, fps


def cpu_seconds() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def child(args: list[str], cache: pathlib.Path) -> tuple[float, float, str]:
    """Runs a Python child with the given cache root; (wall s, CPU s, stdout)."""
    env = dict(os.environ, JAXSTYLE_CACHE=str(cache))
    env.pop("JAXSTYLE_XLA_CACHE", None)
    cpu, start = cpu_seconds(), time.perf_counter()
    done = subprocess.run([sys.executable, *args], env=env, cwd=REPO, capture_output=True, text=True)
    wall = time.perf_counter() - start
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(args)} failed ({done.returncode}):\n{done.stderr[-2000:]}")
    return wall, cpu_seconds() - cpu, done.stdout


def stages(content: str, style: str, out: str, ik_steps: int | None) -> dict[str, float]:
    """The stylize steps of the command line, timed one by one (run in a fresh process)."""
    t0 = time.perf_counter()
    import numpy as np

    from jaxstyle import bvh, compilation, retarget, transfer
    from jaxstyle.inference import load_pretrained
    compilation.use_persistent_cache()
    times = {"start-up": time.perf_counter() - t0}

    def lap(name, start):
        times[name] = time.perf_counter() - start
        return time.perf_counter()

    t = time.perf_counter()
    content_clip, style_clip = transfer.load_clip(content), transfer.load_clip(style)
    run = load_pretrained(branches=("stylizer",))  # what the command line loads for stylize
    t = lap("load", t)
    positions, _ = transfer.stylize(run, content_clip, style_clip)
    t = lap("network", t)
    steps = transfer.IK_STEPS if ik_steps is None else ik_steps
    restyled = transfer.restyled_bvh(content_clip, positions, steps=steps)
    t = lap("IK", t)
    bvh.write(out, restyled.motion)
    reached = retarget.place_points(*bvh.world_transforms(bvh.read(out)), content_clip.joints, content_clip.points)
    np.save(pathlib.Path(out).with_suffix(".npy"), positions.astype(np.float32))
    lap("write", t)
    error = np.linalg.norm(reached - positions, axis=-1) / restyled.height
    times["error mean %"], times["error max %"] = 100 * float(error.mean()), 100 * float(error.max())
    times["bone drift %"] = 100 * bone_drift(positions, content_clip.positions) / restyled.height
    times["total"] = time.perf_counter() - t0
    return times


def bone_drift(predicted, content) -> float:
    """Mean |length of a predicted model bone - its length on the content| [units]: what no IK can fit."""
    import numpy as np

    from jaxstyle import skeleton
    child, parent = (np.asarray(x) for x in zip(*skeleton.model_edges()))
    lengths = [np.linalg.norm(p[:, child] - p[:, parent], axis=-1) for p in (predicted, content)]
    return float(np.abs(lengths[0] - lengths[1]).mean())


def run_cli(content, style, out, cache, ik_steps, extra=()):
    args = ["-m", "jaxstyle", "stylize", "--content", content, "--style", style, "--out", out, *extra]
    if ik_steps is not None:
        args += ["--ik-steps", str(ik_steps)]
    wall, cpu, stdout = child(args, cache)
    fit = next((line for line in stdout.splitlines() if line.startswith("IK on")), "")
    return wall, cpu, fit


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--source", default=str(DATA / "cmu" / "01_01.bvh"))
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--style", default=str(DATA / "xia" / "old_01_000.bvh"))
    parser.add_argument("--ik-steps", type=int, default=None)
    parser.add_argument("--stages", nargs=3, metavar=("CONTENT", "STYLE", "OUT"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.stages:  # the child process of the stage timing
        print(json.dumps(stages(*args.stages, args.ik_steps)))
        return
    if not pathlib.Path(args.source).is_file():
        raise SystemExit(f"{args.source}: not found (the real captures live in ../shared/data)")
    with tempfile.TemporaryDirectory(prefix="jaxstyle-bench-") as tmp:
        tmp = pathlib.Path(tmp)
        content = tmp / "content.bvh"
        frames, fps = cut_clip(pathlib.Path(args.source), args.seconds, content)
        print(f"content: {frames} frames at {fps:.0f} Hz ({frames / fps:.1f} s) of {args.source}; "
              f"style {args.style}; IK steps {args.ik_steps or 'default'}; target <= {TARGET_S:.0f} s wall")
        print(f"load average at start: {os.getloadavg()[0]:.2f} (1 min) on {os.cpu_count()} cores")
        for label, cache in (("cold", tmp / "cache-cli"), ("warm", tmp / "cache-cli")):
            wall, cpu, fit = run_cli(str(content), args.style, str(tmp / "cli.bvh"), cache, args.ik_steps)
            print(f"command line, {label} cache: {wall:.1f} s wall, {cpu:.1f} s CPU; {fit}")
        wall, cpu, fit = run_cli(str(content), args.style, str(tmp / "cli.bvh"), tmp / "cache-cli",
                                 args.ik_steps, ["--no-plant"])
        print(f"command line, warm cache, --no-plant: {wall:.1f} s wall, {cpu:.1f} s CPU; {fit}")
        for label, cache in (("cold", tmp / "cache-stages"), ("warm", tmp / "cache-stages")):
            stage_args = [__file__, "--stages", str(content), args.style, str(tmp / "stages.bvh")]
            stage_args += [] if args.ik_steps is None else ["--ik-steps", str(args.ik_steps)]
            wall, cpu, stdout = child(stage_args, cache)
            times = json.loads(stdout.strip().splitlines()[-1])
            parts = ", ".join(f"{k} {v:.2f} s" for k, v in times.items() if not k.endswith("%"))
            print(f"by stage, {label} cache ({cpu:.1f} s CPU): {parts}; written BVH off the predictions by "
                  f"{times['error mean %']:.2f} % mean, {times['error max %']:.2f} % max (planted feet included); "
                  f"predicted bones off the content's lengths by {times['bone drift %']:.2f} % on average "
                  "(all % of the height)")


if __name__ == "__main__":
    main()

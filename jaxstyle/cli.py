"""The command line for a trained run: ``python -m jaxstyle stylize|generate`` (also ``jaxstyle ...``).

    python -m jaxstyle stylize --ckpt runs/xia --content IN.bvh --style REF.bvh --out OUT.bvh [--render]
    python -m jaxstyle generate --ckpt runs/xia --action walk --style REF.bvh --n 4 --out DIR [--render]

Each writes BVH on a file skeleton (the content's for ``stylize``, the
reference's for ``generate``), the predicted 21-joint positions as ``.npy``
([frames, 21, 3], in the BVH's units and frames), and with ``--render`` a
side-by-side animation (GIF; MP4 too where ffmpeg is installed). Outputs are
staged and moved into place only when everything succeeded, so a failure
leaves no partial file behind. Bad input ends in one ``error:`` line.
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import os
import pathlib
import shutil
import sys
import tempfile
from typing import Iterator

import numpy as np

from jaxstyle import bvh, render, retarget
from jaxstyle.training.run_files import RunError

DESCRIPTION = "Apply a trained jaxstyle run to BVH files."


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m jaxstyle", description=DESCRIPTION)
    sub = p.add_subparsers(dest="command", required=True, metavar="{stylize,generate}")

    def common(q):
        q.add_argument("--ckpt", required=True, help="run directory written by train.py")
        q.add_argument("--step", type=int, default=None, help="checkpoint step (default: the latest)")
        q.add_argument("--style-map", default=None,
                       help="JSON joint map {model joint: file joint} for the style reference's skeleton")
        q.add_argument("--render", action="store_true", help="also write a side-by-side animation")
        q.add_argument("--ik-steps", type=int, default=200, help="inverse-kinematics iterations (default 200)")

    s = sub.add_parser("stylize", help="the content clip in the style of a reference clip")
    common(s)
    s.add_argument("--content", required=True, help="content BVH (any length, frame rate and mapped skeleton)")
    s.add_argument("--style", required=True, help="style reference BVH")
    s.add_argument("--out", required=True, help="output BVH path (the .npy and renders go beside it)")
    s.add_argument("--content-map", default=None, help="JSON joint map for the content's skeleton")

    g = sub.add_parser("generate", help="N motions of an action label in the style of a reference clip")
    common(g)
    g.add_argument("--action", required=True, help="action label (see the run's dataset.json)")
    g.add_argument("--style", default=None,
                   help="style reference BVH (without one: the generator's own output, on the training skeleton)")
    g.add_argument("--n", type=int, default=4, help="number of motions (default 4)")
    g.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    g.add_argument("--out", required=True, help="output directory")
    return p


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    logging.getLogger("absl").setLevel(logging.ERROR)  # orbax's read-only notices
    from jaxstyle import transfer  # heavy imports after argument checks
    try:
        if args.command == "stylize":
            _stylize(args)
        else:
            _generate(args)
    except (bvh.BVHError, retarget.MappingError, RunError, transfer.TransferError, _UsageError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


class _UsageError(ValueError):
    pass


def _joint_map(path: str | None) -> dict[str, str] | None:
    return None if path is None else retarget.load_map(path)


def _load_run(args):
    from jaxstyle.inference import load_run
    return load_run(args.ckpt, args.step)


@contextlib.contextmanager
def _staging(directory: pathlib.Path) -> Iterator[pathlib.Path]:
    """A scratch folder inside `directory` whose files are moved to `directory` only on success."""
    directory.mkdir(parents=True, exist_ok=True)
    tmp = pathlib.Path(tempfile.mkdtemp(prefix=".jaxstyle-", dir=directory))
    try:
        yield tmp
        for f in sorted(tmp.iterdir()):
            os.replace(f, directory / f.name)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _check_written(path: pathlib.Path, targets: np.ndarray, joints, points, height: float) -> tuple[float, float]:
    """Reads a written BVH back and measures its model-joint positions against the targets (relative to height)."""
    written = bvh.read(path)
    reached = retarget.place_points(*bvh.world_transforms(written), joints, points)
    error = np.linalg.norm(reached - targets, axis=-1) / height
    return float(error.mean()), float(error.max())


def _stylize(args) -> None:
    from jaxstyle import transfer
    out = pathlib.Path(args.out)
    if out.suffix.lower() != ".bvh":
        raise _UsageError(f"--out {out}: give a file name ending in .bvh (the .npy and renders go beside it)")
    if out.is_dir():
        raise _UsageError(f"--out {out}: is a directory; give a file name ending in .bvh")
    content = transfer.load_clip(args.content, _joint_map(args.content_map))
    style = transfer.load_clip(args.style, _joint_map(args.style_map))
    run = _load_run(args)
    print(f"run {run.workdir} (step {run.step}): {content.path} ({content.motion.num_frames} frames, "
          f"{content.fps:.0f} fps) in the style of {style.path}")
    positions, views = transfer.stylize(run, content, style)
    height = retarget.skeleton_height(content.positions)
    written_motion = transfer.to_bvh(content.motion, content.joints, content.points, positions, content.fps,
                                     init_rotations=content.motion.rotations, steps=args.ik_steps,
                                     height=height)
    with _staging(out.parent) as tmp:
        bvh.write(tmp / out.name, written_motion)
        mean, worst = _check_written(tmp / out.name, positions, content.joints, content.points, height)
        np.save(tmp / (out.stem + ".npy"), positions.astype(np.float32))
        written = [out, out.with_suffix(".npy")]
        if args.render:
            names = render.animate([views["content"], views["reference"], views["result"]],
                                   tmp / (out.stem + ".gif"), titles=["content", "reference", "result"],
                                   fps=run.fps)
            written += [out.parent / pathlib.Path(n).name for n in names]
    print(f"IK on the content's skeleton: position error mean {100 * mean:.2f} %, max {100 * worst:.2f} % "
          f"of the skeleton's height")
    for path in written:
        print(f"wrote {path}")


def _generate(args) -> None:
    from jaxstyle import transfer
    if args.n < 1:
        raise _UsageError(f"--n {args.n}: give at least 1 motion")
    out = pathlib.Path(args.out)
    if out.exists() and not out.is_dir():
        raise _UsageError(f"--out {out}: exists and is not a directory")
    style = transfer.load_clip(args.style, _joint_map(args.style_map)) if args.style else None
    run = _load_run(args)
    if args.action not in run.actions:
        raise _UsageError(f"unknown action {args.action!r}; this run knows: {', '.join(run.actions)}")
    size = transfer.training_size(run)
    motions = transfer.generate(run, args.action, style, args.n, args.seed, size=size)
    if style is not None:
        template, joints, points = style.motion, style.joints, style.points
        reference_view = transfer.model_frame(run, style, size).to_model(style.positions) * (style.size / size)
    else:
        template = transfer.load_clip_template(run)
        joints, points = retarget.model_points(template, run.joint_map, source=str(run.workdir / "skeleton.bvh"))
        reference_view = None
    template = bvh.select_frames(template, slice(0, 1))
    label = f"in the style of {style.path}" if style else "(no style reference)"
    print(f"run {run.workdir} (step {run.step}): {args.n} x {args.action!r} {label}")
    results = []
    for motion in motions:
        height = retarget.skeleton_height(motion)
        results.append((transfer.to_bvh(template, joints, points, motion, run.fps, steps=2 * args.ik_steps,
                                        height=height), height))
    written = []
    with _staging(out) as tmp:
        errors = []
        for i, (motion, (result, height)) in enumerate(zip(motions, results)):
            name = f"{args.action}_{i:02d}"
            bvh.write(tmp / f"{name}.bvh", result)
            errors.append(_check_written(tmp / f"{name}.bvh", motion, joints, points, height))
            np.save(tmp / f"{name}.npy", motion.astype(np.float32))
            written += [out / f"{name}.bvh", out / f"{name}.npy"]
        if args.render:
            views = ([reference_view[:motions.shape[1]]] if reference_view is not None else []) + list(motions)
            titles = (["reference"] if reference_view is not None else []) + [
                f"{args.action} {i}" for i in range(len(motions))]
            names = render.animate(views, tmp / f"{args.action}.gif", titles=titles, fps=run.fps)
            written += [out / pathlib.Path(n).name for n in names]
    mean = float(np.mean([e[0] for e in errors]))
    worst = float(np.max([e[1] for e in errors]))
    print(f"IK on the {'reference' if style else 'training'} skeleton: position error mean {100 * mean:.2f} %, "
          f"max {100 * worst:.2f} % of the skeleton's height")
    for path in written:
        print(f"wrote {path}")


if __name__ == "__main__":
    sys.exit(main())

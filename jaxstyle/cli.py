"""The command line: ``jaxstyle stylize|generate|adapt|ik|view`` (also ``python -m jaxstyle ...``).

    jaxstyle stylize --content IN.bvh --style REF.bvh --out OUT.bvh [--ckpt runs/xia] [--render] [--view]
    jaxstyle stylize --content IN.bvh --style-label old --out OUT.bvh
    jaxstyle generate --action walk --style REF.bvh --n 4 --out DIR [--seconds S] [--ckpt runs/xia] [--render]
    jaxstyle adapt --style CLIPS_OR_DIR --name zombie --out zombie.npz [--ckpt runs/xia]
    jaxstyle stylize --content IN.bvh --style-file zombie.npz --out OUT.bvh
    jaxstyle view A.bvh [B.bvh X.npy ...] --out view.html [--fps 30]
    jaxstyle ik --positions X.npy --out X.bvh [--skeleton REF.bvh] [--fps N] [--map MAP.json]

Without ``--ckpt`` the bundled model is used. Outputs (BVH on a file skeleton, the predicted positions as ``.npy``,
renders, the viewer's page) are staged and moved into place only when everything succeeded; bad input ends in one
``error:`` line. ``view`` writes one self-contained HTML page of the motions (``jaxstyle.viewer``).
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
import warnings
from typing import Iterator

import numpy as np

from jaxstyle import bvh, retarget
from jaxstyle.training.run_files import RunError

LONG_CLIP_SECONDS = 30.0  # --render of a longer motion writes the viewer's page too (as --view), and says so
# stylize's strength with a reference clip unless --strength says otherwise: more of the style than the paper's 1
# (eval.py's protocol) at about the same share of actions kept, over three training seeds and splits (RESULTS.md,
# "Transfer by content action"). A named style, a style file and a label-conditioned run keep 1 (not measured
# past it; a label-conditioned run has no other strength).
STRENGTH = 1.25
DESCRIPTION = "Apply a trained jaxstyle run (or the bundled model) to BVH files, and look at motions."


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m jaxstyle", description=DESCRIPTION)
    sub = p.add_subparsers(dest="command", required=True, metavar="{stylize,generate,adapt,ik,view}")

    def common(q):
        q.add_argument("--ckpt", default=None,
                       help="run directory written by train.py, or a folder written by python -m jaxstyle.export "
                            "(default: the model bundled with the package)")
        q.add_argument("--step", type=int, default=None, help="checkpoint step of --ckpt (default: the latest)")
        q.add_argument("--style-map", default=None,
                       help="JSON joint map {model joint: file joint} for the style reference's skeleton")
        q.add_argument("--render", action="store_true", help="also write a side-by-side animation (GIF)")
        q.add_argument("--view", action="store_true",
                       help="also write an interactive page of the motions (HTML, opens in a browser)")
        q.add_argument("--ik-steps", type=int, default=None,
                       help="inverse-kinematics iterations after the closed-form fit "
                            "(default: jaxstyle.transfer.IK_STEPS)")

    s = sub.add_parser("stylize", help="the content clip in the style of a reference clip or a named style")
    common(s)
    s.add_argument("--content", required=True, help="content BVH (any length, frame rate and mapped skeleton)")
    _style_source(s, required=True)
    s.add_argument("--out", required=True, help="output BVH path (the .npy and renders go beside it)")
    s.add_argument("--content-map", default=None, help="JSON joint map for the content's skeleton "
                   "(for a .npy of joint positions: {model joint: column})")
    s.add_argument("--content-fps", type=float, default=None,
                   help="frame rate of a .npy content (default: its sidecar JSON, else HumanML3D's 20)")
    s.add_argument("--strength", type=float, default=None,
                   help="how far to move from the content's own style (0) to the reference's (1, the paper's); "
                        f"above 1 exaggerates the difference (default {STRENGTH:g} with --style, 1 with "
                        "--style-label or --style-file; 1 keeps the action of a punch more often)")
    s.add_argument("--no-plant", action="store_true",
                   help="do not hold the feet still where the content's feet are planted")

    g = sub.add_parser("generate",
                       help="N motions of an action label, in the style of a reference clip or a named style")
    common(g)
    g.add_argument("--action", required=True, help="action label (see the run's dataset.json)")
    _style_source(g, required=False)
    g.add_argument("--n", type=int, default=4, help="number of motions (default 4)")
    g.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    g.add_argument("--seconds", type=float, default=None,
                   help="length of each motion in seconds, chained from overlapping model windows "
                        "(default: one model window)")
    g.add_argument("--out", required=True, help="output directory")

    _adapt_parser(sub)
    _view_parser(sub)
    _ik_parser(sub)
    return p


def _adapt_parser(sub) -> None:
    a = sub.add_parser("adapt", help="fit the code of a new style to a few clips of it, for --style-file")
    a.add_argument("--style", required=True, nargs="+", metavar="FILE_OR_DIR",
                   help="BVH clips of the new style (any actions), or folders of them")
    a.add_argument("--name", required=True, help="the new style's name")
    a.add_argument("--out", required=True, help="the style file to write (.npz, a few kilobytes)")
    a.add_argument("--ckpt", default=None, help="run directory or exported model (default: the bundled model)")
    a.add_argument("--step", type=int, default=None, help="checkpoint step of --ckpt (default: the latest)")
    a.add_argument("--style-map", default=None, help="JSON joint map for the clips' skeleton")


def _view_parser(sub) -> None:
    v = sub.add_parser("view", help="an interactive page of motions (one HTML file; no network, no server)")
    v.add_argument("clips", nargs="+", metavar="CLIP",
                   help="a BVH file (on its own skeleton) or a .npy of model-joint positions [frames, 21, 3]")
    v.add_argument("--out", required=True, help="the page to write (.html)")
    v.add_argument("--fps", type=float, default=None,
                   help="frame rate of the .npy clips, which store none (default: jaxstyle.viewer.NPY_FPS)")


def _ik_parser(sub) -> None:
    k = sub.add_parser("ik", help="joint positions (.npy) to a BVH, on a fitted skeleton or on a reference's")
    k.add_argument("--positions", required=True,
                   help="a .npy of joint positions [frames, joints, 3]: HumanML3D's 22 SMPL joints, or any "
                        "joints with --map")
    k.add_argument("--out", required=True, help="output BVH path")
    k.add_argument("--skeleton", default=None,
                   help="a BVH whose skeleton to write on (default: a skeleton fitted to the positions' bones)")
    k.add_argument("--skeleton-map", default=None, help="JSON joint map {model joint: file joint} for --skeleton")
    k.add_argument("--map", default=None, help="JSON map {model joint: column} of the positions (default: HumanML3D)")
    k.add_argument("--fps", type=float, default=None,
                   help="frame rate of the positions (default: their sidecar JSON, else HumanML3D's 20)")
    k.add_argument("--ik-steps", type=int, default=None,
                   help="inverse-kinematics iterations after the closed-form fit "
                        "(default: jaxstyle.transfer.IK_STEPS)")


def _style_source(q, required: bool) -> None:
    """--style REF.bvh or --style-label NAME (one of them for stylize, at most one for generate)."""
    group = q.add_mutually_exclusive_group(required=required)
    group.add_argument("--style", default=None,
                       help="style reference BVH" + ("" if required else " (without a style: the generator's "
                                                     "own output, on the training skeleton)"))
    group.add_argument("--style-label", default=None, metavar="NAME",
                       help="a style of the run by name (old, proud, ...; see its dataset.json) instead of a "
                            "reference; needs a run with a learned code per style, such as the bundled model")
    group.add_argument("--style-file", default=None, metavar="STYLE_FILE",
                       help="a style fitted to this model by jaxstyle adapt")


def _style(args):
    """The style that --style, --style-label or --style-file asked for: a Clip, a label, a StyleCode, or None."""
    from jaxstyle import inference, transfer
    if args.style is not None:
        return transfer.load_clip(args.style, _joint_map(args.style_map))
    if args.style_file is not None:
        return inference.StyleCode.load(args.style_file)
    return args.style_label


def _in_style(run, style) -> str:
    """'in the style of REF.bvh', or for a named or fitted style (checked against the run) 'in the style NAME'."""
    from jaxstyle import inference, transfer
    if isinstance(style, transfer.Clip):
        return f"in the style of {style.path}"
    if isinstance(style, inference.StyleCode):
        style.check(run)
        return f"in the style {style.name!r} (fitted to {len(style.clips)} clip(s) by jaxstyle adapt)"
    transfer.style_code(run, style, None)  # an unknown name, or a run without a code per style: one clear error
    return f"in the style {style!r} (the run's learned code)"


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    if args.command == "view":
        from jaxstyle import viewer  # no JAX: the page needs only the files
        try:
            _view(args)
        except (bvh.BVHError, retarget.MappingError, viewer.ViewerError, _UsageError) as e:
            print(f"error: {e}", file=sys.stderr)
            return 2
        return 0
    logging.getLogger("absl").setLevel(logging.ERROR)  # orbax's read-only notices
    from jaxstyle import compilation, positions, transfer  # heavy imports after argument checks
    compilation.use_persistent_cache()
    try:
        {"stylize": _stylize, "generate": _generate, "adapt": _adapt, "ik": _ik}[args.command](args)
    except (bvh.BVHError, retarget.MappingError, RunError, transfer.TransferError, _UsageError,
            positions.PositionsError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


class _UsageError(ValueError):
    pass


def _joint_map(path: str | None) -> dict[str, str] | None:
    return None if path is None else retarget.load_map(path)


def _load_run(args, branches: tuple[str, ...]):
    """The run of --ckpt (the bundled model without it); of an exported model, only `branches` are loaded."""
    from jaxstyle import inference
    if args.ckpt is None:
        if args.step is not None:
            raise _UsageError("--step picks a checkpoint of --ckpt; the bundled model has one step")
        return inference.load_pretrained(branches=branches)
    exported = pathlib.Path(args.ckpt) / inference.CARD_FILE
    if exported.is_file() and not (pathlib.Path(args.ckpt) / "checkpoints").is_dir():
        if args.step is not None:
            raise _UsageError(f"--step: {args.ckpt} is an exported model, it has one step")
        return inference.load_pretrained(args.ckpt, branches=branches)
    return inference.load_run(args.ckpt, args.step)


def _describe(run) -> str:
    """Which model runs: the run directory and step, or the bundled model's card note."""
    if run.card is not None:
        return f"model {run.workdir} (step {run.step}; {run.card.get('note') or 'exported model'})"
    return f"run {run.workdir} (step {run.step})"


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


@contextlib.contextmanager
def _warnings_to_stderr(category: type[Warning]) -> Iterator[None]:
    """Warnings of `category` raised inside as one ``warning:`` line each on stderr."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", category)
        yield
    for w in caught:
        if issubclass(w.category, category):
            print(f"warning: {w.message}", file=sys.stderr)
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)


def _read_back(path: pathlib.Path, joints, points) -> np.ndarray:
    """The model-joint positions [F, 21, 3] of a written BVH, read back from the file."""
    return retarget.place_points(*bvh.world_transforms(bvh.read(path)), joints, points)


def _fit(reached: np.ndarray, targets: np.ndarray, height: float) -> tuple[float, float]:
    """Mean and max distance of reached positions from targets, relative to height."""
    error = np.linalg.norm(reached - targets, axis=-1) / height
    return float(error.mean()), float(error.max())


def _ik_steps(args) -> int:
    from jaxstyle import transfer
    if args.ik_steps is not None and args.ik_steps < 0:
        raise _UsageError(f"--ik-steps {args.ik_steps}: give 0 or more iterations")
    return transfer.IK_STEPS if args.ik_steps is None else args.ik_steps


def _view(args) -> None:
    from jaxstyle import viewer
    out = pathlib.Path(args.out)
    if out.suffix.lower() not in (".html", ".htm"):
        raise _UsageError(f"--out {out}: give a file name ending in .html")
    if out.is_dir():
        raise _UsageError(f"--out {out}: is a directory; give a file name ending in .html")
    fps = viewer.NPY_FPS if args.fps is None else args.fps
    if not np.isfinite(fps) or fps <= 0:
        raise _UsageError(f"--fps {args.fps:g}: give a positive frame rate")
    clips = [viewer.load(path, fps) for path in args.clips]
    with _staging(out.parent) as tmp:
        viewer.write_html(clips, tmp / out.name)
    print(f"wrote {out} ({len(clips)} clip{'s' * (len(clips) > 1)}; open it in a browser)")


def default_strength(run, style) -> float:
    """stylize's strength without --strength: ``STRENGTH`` for a reference clip, 1 otherwise."""
    from jaxstyle import transfer
    return STRENGTH if isinstance(style, transfer.Clip) and not run.label_conditioned else 1.0


def _stylize(args) -> None:
    from jaxstyle import inference, transfer
    out = pathlib.Path(args.out)
    if out.suffix.lower() != ".bvh":
        raise _UsageError(f"--out {out}: give a file name ending in .bvh (the .npy and renders go beside it)")
    if out.is_dir():
        raise _UsageError(f"--out {out}: is a directory; give a file name ending in .bvh")
    steps = _ik_steps(args)
    try:
        strength = None if args.strength is None else inference.check_strength(args.strength)
    except ValueError as e:
        raise _UsageError(f"--{e}") from None
    content = _content(args)
    style = _style(args)
    run = _load_run(args, ("stylizer",))
    if strength is None:
        strength = default_strength(run, style)
    print(f"{_describe(run)}: {content.path} ({content.motion.num_frames} frames, "
          f"{content.fps:.0f} fps) {_in_style(run, style)}"
          + ("" if strength == 1.0 else f" at strength {strength:g}"))
    with _warnings_to_stderr(transfer.DomainWarning):
        positions, views = transfer.stylize(run, content, style, strength)
    restyled = transfer.restyled_bvh(content, positions, steps=steps, plant=not args.no_plant)
    with _staging(out.parent) as tmp:
        bvh.write(tmp / out.name, restyled.motion)
        reached = _read_back(tmp / out.name, content.joints, content.points)
        np.save(tmp / (out.stem + ".npy"), positions.astype(np.float32))
        written = [out, out.with_suffix(".npy")]
        if content.layout is not None:  # positions in, positions out: the content's joints, units and frame rate
            written.append(_write_positions(tmp, out, content.layout))
        if args.render:
            from jaxstyle import render
            shown = [k for k in ("content", "reference", "result") if k in views]
            titles = [k if k != "result" or isinstance(style, transfer.Clip) else
                      f"result ({getattr(style, 'name', style)})" for k in shown]
            names = render.animate([views[k] for k in shown], tmp / (out.stem + ".gif"), titles=titles,
                                   fps=run.fps)
            written += [out.parent / pathlib.Path(n).name for n in names]
        if args.view or _long_render(args, content.motion.num_frames * content.motion.frame_time):
            written.append(_stylize_view(args, tmp / out.name, out))
    _print_fit(content, positions, restyled, reached, planted=not args.no_plant)
    for path in written:
        print(f"wrote {path}")


def _long_render(args, seconds: float) -> bool:
    """Whether --render of a motion `seconds` long also writes the viewer's page (saying so) though --view is off."""
    if not args.render or args.view or seconds <= LONG_CLIP_SECONDS:
        return False
    print(f"note: the motion is {seconds:.0f} s long, so its GIF is large and slow to scrub: the interactive "
          "page (--view) is written too")
    return True


def _stylize_view(args, result: pathlib.Path, out: pathlib.Path) -> pathlib.Path:
    """The page of content, reference (a reference clip) and result, each on its file's skeleton, beside `result`."""
    from jaxstyle import viewer
    content_map, style_map = _joint_map(args.content_map), _joint_map(args.style_map)
    clips = [viewer.bvh_clip(args.content, content_map, f"content ({pathlib.Path(args.content).name})")]
    if args.style is not None:
        clips.append(viewer.bvh_clip(args.style, style_map, f"reference ({pathlib.Path(args.style).name})"))
    label = "" if args.style is not None else f", style {args.style_label or pathlib.Path(args.style_file).name}"
    clips.append(viewer.bvh_clip(result, content_map, f"result ({out.name}{label})"))
    viewer.write_html(clips, result.with_suffix(".html"))
    return out.with_suffix(".html")


def _adapt(args) -> None:
    from jaxstyle import transfer
    out = pathlib.Path(args.out)
    if out.suffix.lower() != ".npz" or out.is_dir() or not out.parent.is_dir():
        raise _UsageError(f"--out {out}: give a file name ending in .npz in an existing folder")
    paths = []
    for given in map(pathlib.Path, args.style):
        found = sorted(p for p in given.iterdir() if p.suffix.lower() == ".bvh") if given.is_dir() else [given]
        if not found:
            raise _UsageError(f"--style {given}: a folder with no .bvh files")
        paths += found
    clips = [transfer.load_clip(path, _joint_map(args.style_map)) for path in paths]
    run = _load_run(args, ("stylizer",))
    print(f"{_describe(run)}: fitting the style {args.name!r} to {len(clips)} clip(s)")
    code = transfer.adapt(run, clips, args.name)
    code.save(args.out)
    source = "their own and their restyled content" if run.codes_per_style else "their own content"
    print(f"error rebuilding the clips' windows from {source}: {code.fit[0]:.4f} with the code read from them, "
          f"{code.fit[1]:.4f} fitted")
    print(f"wrote {args.out} ({os.path.getsize(args.out) / 1024:.1f} KB; use it as --style-file with this model)")


def _print_fit(content, positions: np.ndarray, restyled, reached: np.ndarray, planted: bool) -> None:
    """How far the written BVH is from what the IK was given, and how the feet of content, prediction and BVH
    slide."""
    from jaxstyle import contacts
    mean, worst = _fit(reached, restyled.targets, restyled.height)
    print(f"IK on the content's skeleton: the written BVH is off its targets by {100 * mean:.2f} % of the "
          f"skeleton's height on average, {100 * worst:.2f} % at most")
    if planted:
        mean, worst = _fit(reached, positions, restyled.height)
        print(f"with the content's planted feet held still it is off the raw prediction by {100 * mean:.2f} % on "
              f"average, {100 * worst:.2f} % at most")
    shown = (content.positions, positions, reached)
    skate = [100 * contacts.skate(p, restyled.contact, content.fps) / restyled.height for p in shown]
    print(f"foot skate (mean horizontal speed of a foot joint while the content's foot is planted, % of the "
          f"height per second): content {_figure(skate[0])}, prediction {_figure(skate[1])}, "
          f"written BVH {_figure(skate[2])}")
    floor = float(content.positions[:, contacts.FOOT, 1].min())  # the content's ground, as the datasets place it
    ratio = [contacts.skating_ratio(p, content.fps, restyled.height, floor=floor) for p in shown]
    print(f"foot-skate ratio (GMD's, as SMooDi and StyleMotif report it: the share of steps on which a toe below "
          f"{100 * contacts.RATIO_HEIGHT:.2f} % of the height moves faster than {100 * contacts.RATIO_SPEED:.1f} % of "
          f"the height per second): content {ratio[0]:.3f}, prediction {ratio[1]:.3f}, written BVH {ratio[2]:.3f}")


def _content(args):
    """The content clip of --content: a BVH, or joint positions (.npy) with --content-map / --content-fps."""
    from jaxstyle import positions, transfer
    if not args.content.lower().endswith(".npy"):
        if args.content_fps is not None:
            raise _UsageError(f"--content-fps: {args.content} is a BVH, which has its own frame rate")
        return transfer.load_clip(args.content, _joint_map(args.content_map))
    index_map = None if args.content_map is None else positions.load_index_map(args.content_map)
    return transfer.load_positions_clip(args.content, index_map, args.content_fps, steps=_ik_steps(args))


def _write_positions(tmp: pathlib.Path, out: pathlib.Path, layout) -> pathlib.Path:
    """OUT.positions.npy beside OUT.bvh: the written BVH's joints as the content's positions (NaN in columns the
    content's map left out)."""
    from jaxstyle import positions
    name = out.stem + ".positions.npy"
    np.save(tmp / name, positions.from_motion(bvh.read(tmp / out.name), layout).astype(np.float32))
    return out.parent / name


def _figure(value: float) -> str:
    return "n/a (no foot contact in the content)" if not np.isfinite(value) else f"{value:.2f}"


def _frames(seconds: float | None, fps: float) -> int | None:
    """The frames of a --seconds at the run's frame rate (None: one model window)."""
    if seconds is None:
        return None
    if not np.isfinite(seconds) or seconds <= 0:
        raise _UsageError(f"--seconds {seconds:g}: give a positive length in seconds")
    return max(1, int(round(seconds * fps)))


def _generate(args) -> None:
    from jaxstyle import transfer
    if args.n < 1:
        raise _UsageError(f"--n {args.n}: give at least 1 motion")
    out = pathlib.Path(args.out)
    if out.exists() and not out.is_dir():
        raise _UsageError(f"--out {out}: exists and is not a directory")
    steps = _ik_steps(args)
    style = _style(args)
    run = _load_run(args, ("generator", "stylizer") if style is not None else ("generator",))
    if args.action not in run.actions:
        raise _UsageError(f"unknown action {args.action!r}; this run knows: {', '.join(run.actions)}")
    body = transfer.training_body(run)
    frames = _frames(args.seconds, run.fps)
    motions = transfer.generate(run, args.action, style, args.n, args.seed, body=body, frames=frames)
    if isinstance(style, transfer.Clip):
        template, joints, points = style.motion, style.joints, style.points
        frame = transfer.model_frame(run, style, body)
        reference_view = frame.to_model(style.positions) / frame.scale
    else:
        template = transfer.load_clip_template(run)
        joints, points = retarget.model_points(template, run.joint_map, source=str(run.workdir / "skeleton.bvh"))
        reference_view = None
    template = bvh.select_frames(template, slice(0, 1))
    label = _in_style(run, style) if style is not None else "(no style reference)"
    print(f"{_describe(run)}: {args.n} x {args.action!r} {label}, {motions.shape[1]} frames at {run.fps:g} fps "
          f"({motions.shape[1] / run.fps:.2f} s) each")
    results = []
    for motion in motions:
        height = retarget.skeleton_height(motion)
        results.append((transfer.to_bvh(template, joints, points, motion, run.fps, steps=steps,
                                        height=height), height))
    written = []
    with _staging(out) as tmp:
        errors = []
        for i, (motion, (result, height)) in enumerate(zip(motions, results)):
            name = f"{args.action}_{i:02d}"
            bvh.write(tmp / f"{name}.bvh", result)
            errors.append(_fit(_read_back(tmp / f"{name}.bvh", joints, points), motion, height))
            np.save(tmp / f"{name}.npy", motion.astype(np.float32))
            written += [out / f"{name}.bvh", out / f"{name}.npy"]
        if args.render:
            views = ([reference_view[:motions.shape[1]]] if reference_view is not None else []) + list(motions)
            titles = (["reference"] if reference_view is not None else []) + [
                f"{args.action} {i}" for i in range(len(motions))]
            from jaxstyle import render
            names = render.animate(views, tmp / f"{args.action}.gif", titles=titles, fps=run.fps)
            written += [out / pathlib.Path(n).name for n in names]
        if args.view or _long_render(args, motions.shape[1] / run.fps):
            written.append(_generate_view(args, run, tmp, out, len(motions), reference_view is not None))
    mean = float(np.mean([e[0] for e in errors]))
    worst = float(np.max([e[1] for e in errors]))
    on = "reference" if reference_view is not None else "training"
    print(f"IK on the {on} skeleton: position error mean {100 * mean:.2f} %, "
          f"max {100 * worst:.2f} % of the skeleton's height")
    for path in written:
        print(f"wrote {path}")


def _generate_view(args, run, tmp: pathlib.Path, out: pathlib.Path, count: int, referenced: bool) -> pathlib.Path:
    """The page of the reference clip (where one was given) and the `count` written BVH files, in `tmp`."""
    from jaxstyle import viewer
    mapping = _joint_map(args.style_map) if referenced else run.joint_map
    clips = [viewer.bvh_clip(args.style, mapping, f"reference ({pathlib.Path(args.style).name})")] * referenced
    clips += [viewer.bvh_clip(tmp / f"{args.action}_{i:02d}.bvh", mapping, f"{args.action}_{i:02d}.bvh")
              for i in range(count)]
    viewer.write_html(clips, tmp / f"{args.action}.html")
    return out / f"{args.action}.html"


def _ik(args) -> None:
    from jaxstyle import positions
    out = pathlib.Path(args.out)
    if out.suffix.lower() != ".bvh" or out.is_dir():
        raise _UsageError(f"--out {out}: give a file name ending in .bvh")
    steps = _ik_steps(args)
    index_map = None if args.map is None else positions.load_index_map(args.map)
    array, layout = positions.read(args.positions, index_map, args.fps)
    what = "HumanML3D's 22 SMPL joints" if layout.kind == "humanml3d" else f"{len(layout.names)} mapped joints"
    print(f"{args.positions}: {array.shape[0]} frames at {layout.fps:g} fps, {what}")
    if args.skeleton is None:
        motion = positions.to_motion(array, layout, steps=steps)
        with _staging(out.parent) as tmp:
            bvh.write(tmp / out.name, motion)
            reached = positions.from_motion(bvh.read(tmp / out.name), layout)[:, list(layout.columns)]
        targets, height, on = array[:, list(layout.columns)], positions.height(array, layout), "a fitted skeleton"
    else:
        reached, targets, height = _ik_on_skeleton(args, array, layout, steps, out)
        on = f"the skeleton of {args.skeleton}"
    mean, worst = _fit(reached, targets, height)
    print(f"IK on {on}: the written BVH is off the positions by {100 * mean:.2f} % of the skeleton's height on "
          f"average, {100 * worst:.2f} % at most")
    print(f"wrote {out}")


def _ik_on_skeleton(args, array, layout, steps, out):
    """The positions' model joints IK-fitted on --skeleton's, scaled to its bone height; (reached, targets, height)
    in the positions' units, over the model joints that the positions hold."""
    from jaxstyle import positions, transfer
    if not args.skeleton.lower().endswith(".bvh"):
        raise _UsageError(f"--skeleton {args.skeleton}: give a BVH file, whose skeleton the motion is written on")
    reference = transfer.load_clip(args.skeleton, _joint_map(args.skeleton_map))
    targets = positions.model_positions(array, layout)
    scale = retarget.bone_height(reference.positions) / retarget.bone_height(targets)
    motion = transfer.to_bvh(bvh.select_frames(reference.motion, slice(0, 1)), reference.joints, reference.points,
                             targets * scale, layout.fps, steps=steps)
    with _staging(out.parent) as tmp:
        bvh.write(tmp / out.name, motion)
        reached = _read_back(tmp / out.name, reference.joints, reference.points) / scale
    held = positions.held(layout)
    return reached[:, held], targets[:, held], positions.height(array, layout)


if __name__ == "__main__":
    sys.exit(main())

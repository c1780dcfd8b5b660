"""A trained run applied to whole clips: style transfer and stylized generation, positions to BVH.

The networks see fixed windows of canonically placed, standardised 21-joint positions at the run's frame rate and
body size. This module does the rest for a clip of any length, frame rate, size and skeleton:

1. map the file's skeleton onto the model joints (``retarget``), ground it, carry the pose onto the body the
   model was trained on (``retarget.repose``: the training skeleton's bone lengths, the root's path scaled by the
   ratio of leg lengths, the bones of the pelvis and chest turned from the clip's rest pose to the model's), and
   resample it to the run's frame rate;
2. cut overlapping windows (hop of half a window), place each one as in training, run the model, put each
   result back where its window was;
3. blend the windows with a raised-cosine weight, so there is no seam where one window hands over to the next;
4. undo the resampling, carry the result back onto the clip's own bones and floor: positions on the clip's own
   frames and body, in its own units;
5. recover joint rotations on the clip's own skeleton by inverse kinematics
   (``kinematics.inverse_kinematics``), warm-started from its own rotations fitted bone by bone to the result,
   with the feet held still where the content's feet were planted (``contacts``).
"""

from __future__ import annotations

import dataclasses
import os
import warnings

import jax
import jax.numpy as jnp
import numpy as np
import optax

from jaxstyle import batching, bvh, contacts, kinematics, quat, retarget, skeleton
from jaxstyle.data import preprocess
from jaxstyle.inference import Run, StyleCode, check_strength, strengthened

# Clips shorter than this many frames at the run's frame rate are refused.
MIN_FRAMES = 8
# L-BFGS iterations of the inverse kinematics after the closed-form warm start.
IK_STEPS = 30
# Windows per network call: one fixed batch shape, so any clip length compiles the network once.
WINDOWS_PER_CALL = 16


# A clip whose mean standardised position of a joint lies further than this many training standard
# deviations from the training windows' mean is reported as outside what the model was trained on
# (``domain_distances``). For the bundled model Xia's own 48 clips reach at most 6.0 (a stooped old
# jump's spine); the 100STYLE clip in ../shared reached 20.5 before retargeting and 2.5 after.
DOMAIN_SDS = 8.0


class TransferError(ValueError):
    """An input that the model cannot be applied to; the message names it and says what to do."""


class DomainWarning(UserWarning):
    """A clip the model can be applied to, but whose poses lie outside those it was trained on."""


@dataclasses.dataclass(frozen=True)
class Clip:
    """A BVH clip and where the model joints sit on its skeleton."""

    path: str
    motion: bvh.Motion
    joints: list[int]          # file joint of each model joint
    points: np.ndarray         # [21, 3] point of each model joint in its file joint's frame
    positions: np.ndarray      # [F, 21, 3] world positions of the model joints, file units
    body: retarget.Body        # its bone lengths per frame, file units
    layout: "positions.Layout | None" = None  # for a clip read from joint positions: their layout

    @property
    def fps(self) -> float:
        return self.motion.fps


def load_clip(path: str | os.PathLike, joint_map: dict[str, str] | None = None) -> Clip:
    """Reads a BVH file and maps it onto the model skeleton (BVHError / MappingError otherwise); a ``.npy`` file
    is read as joint positions (``load_positions_clip``; then `joint_map` is {model joint: column})."""
    if os.fspath(path).lower().endswith(".npy"):
        return load_positions_clip(path, joint_map)
    return load_clip_from_motion(bvh.read(path), os.fspath(path), joint_map)


def load_positions_clip(path: str | os.PathLike, joint_map: dict[str, int] | None = None,
                        fps: float | None = None, *, steps: int = IK_STEPS) -> Clip:
    """Joint positions [F, J, 3] from a ``.npy`` file as a clip on a skeleton fitted to them (``positions``).

    HumanML3D's 22 SMPL joints without `joint_map`, else the columns it names for the model joints; `fps`, else a
    sidecar JSON, else (HumanML3D) 20. Rotations by ``steps`` IK iterations; PositionsError for bad input.
    """
    from jaxstyle import positions as positions_io
    array, layout = positions_io.read(path, joint_map, fps)
    motion = positions_io.to_motion(array, layout, steps=steps)
    clip = load_clip_from_motion(motion, os.fspath(path), layout.joint_map)
    return dataclasses.replace(clip, layout=layout)


def load_clip_from_motion(motion: bvh.Motion, path: str, joint_map: dict[str, str] | None = None) -> Clip:
    """A clip of a motion already in memory; `path` names it in messages."""
    if motion.num_frames < 2:
        raise TransferError(f"{path}: has {motion.num_frames} frame(s); a motion clip needs at least "
                            f"{MIN_FRAMES} frames at the model's frame rate")
    joints, points = retarget.model_points(motion, joint_map, source=path)
    positions = retarget.place_points(*bvh.world_transforms(motion), joints, points)
    size = retarget.bone_height(positions)
    if not np.isfinite(size) or size <= 0:
        raise TransferError(f"{path}: the skeleton has zero-length legs and spine; cannot scale it")
    body = retarget.body_of(positions, retarget.rest_pose(motion, joints, points))
    short = retarget.short_bones(body, size)
    if short:
        raise TransferError(f"{path}: the joint map puts both ends of {', '.join(short)} on one point, so the "
                            "bone has no direction; map those model joints onto different joints")
    flat = retarget.flat_segments(body, size)
    if flat:
        raise TransferError(f"{path}: in the rest pose the {' and '.join(flat)} joints lie on one line, so the "
                            "segment has no frame to carry its pose by; check the joint map")
    return Clip(path=path, motion=motion, joints=joints, points=points, positions=positions, body=body)


def training_body(run: Run) -> retarget.Body:
    """The body the run was trained on: the bone lengths of its skeleton.bvh on the model joints."""
    template = load_clip_template(run)
    joints, points = retarget.model_points(template, run.joint_map, source=str(run.workdir / "skeleton.bvh"))
    positions = retarget.place_points(*bvh.world_transforms(template), joints, points)
    return retarget.body_of(positions, retarget.rest_pose(template, joints, points)).fixed()


def load_clip_template(run: Run) -> bvh.Motion:
    path = run.workdir / "skeleton.bvh"
    if not path.is_file():
        raise TransferError(f"{run.workdir}: no skeleton.bvh beside the checkpoints; the run directory is "
                            "incomplete (retrain, or copy the whole directory)")
    return bvh.read(path)


@dataclasses.dataclass(frozen=True)
class ModelFrame:
    """How a clip is moved into the model's frame and back.

    In: the floor to y = 0, the pose onto the model's body (``retarget.repose``), lifted by `lift` so that its lowest
    foot point is on the floor again (feet of other shapes stand a little higher or lower), resampled to the model's
    frame rate. Back: resampled to the clip's frames, the lift undone, the pose onto the clip's own bones frame by
    frame, the floor back.
    """

    floor: float
    lift: float
    clip: retarget.Body    # the clip's bones per source frame
    model: retarget.Body   # the training skeleton's
    sample_at: np.ndarray  # [F'] fractional source frames of the model frames
    frames: int            # source frames

    @property
    def scale(self) -> float:
        """Model units per clip unit, by leg length: the factor the root's path is scaled by."""
        return self.model.leg / self.clip.leg

    def to_model(self, positions: np.ndarray) -> np.ndarray:
        shifted = positions - np.array([0.0, self.floor, 0.0])
        on_model = retarget.repose(shifted, self.clip, self.model) + np.array([0.0, self.lift, 0.0])
        return preprocess.interpolate_frames(on_model, self.sample_at)

    def from_model(self, positions: np.ndarray) -> np.ndarray:
        back = preprocess.unresample(positions, self.sample_at, self.frames) - np.array([0.0, self.lift, 0.0])
        return retarget.repose(back, self.model, self.clip) + np.array([0.0, self.floor, 0.0])


def sample_positions(frames: int, src_fps: float, dst_fps: float) -> np.ndarray:
    """The source frames the model sees: ``preprocess.resample``'s, plus the last frame if it falls between,
    so that the clip's tail is stylized rather than held."""
    where = preprocess.resample_positions(frames, src_fps, dst_fps)
    if where[-1] < frames - 1 - 1e-6:
        where = np.append(where, frames - 1.0)
    return where


def model_frame(run: Run, clip: Clip, body: retarget.Body) -> ModelFrame:
    """The model frame of a clip for a run trained on `body` (``training_body``)."""
    feet = list(skeleton.FOOT_JOINTS)
    floor = float(clip.positions[:, feet, 1].min())
    on_model = retarget.repose(clip.positions - np.array([0.0, floor, 0.0]), clip.body, body)
    sample_at = sample_positions(clip.motion.num_frames, clip.fps, run.fps)
    frame = ModelFrame(floor=floor, lift=-float(on_model[:, feet, 1].min()), clip=clip.body, model=body,
                       sample_at=sample_at, frames=clip.motion.num_frames)
    if len(sample_at) < MIN_FRAMES:
        seconds = clip.motion.num_frames / clip.fps
        raise TransferError(f"{clip.path}: {clip.motion.num_frames} frames ({seconds:.2f} s) make "
                            f"{len(sample_at)} frames at the model's {run.fps:g} fps; at least {MIN_FRAMES} "
                            f"({MIN_FRAMES / run.fps:.2f} s) are needed")
    return frame


def placed_windows(positions: np.ndarray, window: int, hop: int):
    """Overlapping windows of a model-frame clip [F, 21, 3], each placed as in training.

    Returns windows [N, window, 21, 3], valid lengths [N], start frames [N] and each window's Placement (to put the
    model's output back).
    """
    out, lengths, starts, placements = [], [], [], []
    for start in preprocess.window_starts(positions.shape[0], window, hop):
        piece, length = preprocess.cut_window(positions, start, window)
        placement = preprocess.canonical_placement(piece[:length], floor=False)
        out.append(placement.apply(piece))
        lengths.append(length)
        starts.append(start)
        placements.append(placement)
    return np.stack(out), np.asarray(lengths), np.asarray(starts), placements


def run_windows(run: Run, positions: np.ndarray):
    """``placed_windows`` of a model-frame clip at the run's window, a hop of half a window apart, with their masks:
    windows [N, window, 21, 3], lengths [N], masks [N, window], start frames [N], placements."""
    windows, lengths, starts, placements = placed_windows(positions, run.window, max(1, run.window // 2))
    return windows, lengths, preprocess.length_mask(lengths, run.window), starts, placements


def blend_weights(window: int) -> np.ndarray:
    """Raised-cosine weights [window], positive everywhere: overlapping halves sum to a constant."""
    t = np.arange(window)
    return np.sin(np.pi * (t + 0.5) / window) ** 2


def blend(pieces: np.ndarray, lengths: np.ndarray, starts: np.ndarray, frames: int) -> np.ndarray:
    """Overlapping window results [N, T, ...] merged into one clip [frames, ...] by weighted average."""
    window = pieces.shape[1]
    w = blend_weights(window)
    total = np.zeros((frames,) + pieces.shape[2:])
    weight = np.zeros(frames)
    for piece, length, start in zip(pieces, lengths, starts):
        sl = slice(start, start + length)
        ww = w[:length]
        total[sl] += piece[:length] * ww.reshape((-1,) + (1,) * (piece.ndim - 1))
        weight[sl] += ww
    return total / weight.reshape((-1,) + (1,) * (pieces.ndim - 2))


def reference_code(run: Run, clip: Clip, body: retarget.Body) -> np.ndarray:
    """The style code [21, D] of a reference clip: the mean of the codes of its windows."""
    return positions_code(run, model_frame(run, clip, body).to_model(clip.positions))


def positions_code(run: Run, positions: np.ndarray) -> np.ndarray:
    """The style code [21, D] of a model-frame clip [F, 21, 3]: the mean of the codes of its windows."""
    windows, _, mask, _, _ = run_windows(run, positions)
    codes = batching.over_batches(run.style_code, run.normalize(windows), mask, size=WINDOWS_PER_CALL)
    return codes.mean(axis=0)


def style_code(run: Run, style: Clip | str | StyleCode, body: retarget.Body | None) -> np.ndarray:
    """The style code [21, D] of a reference clip (`body`: the training skeleton's, ``training_body``), of a style
    fitted by ``adapt``, or the learned code of a style named by its label (runs with ``Run.codes_per_style``)."""
    if isinstance(style, StyleCode):
        return style.check(run)
    if not isinstance(style, str):
        return reference_code(run, style, training_body(run) if body is None else body)
    if style not in run.styles:
        hint = (" (a reference clip is passed as transfer.load_clip(path))"
                if style.lower().endswith(".bvh") or os.path.exists(style) else "")
        raise TransferError(f"unknown style {style!r}; this run knows: {', '.join(run.styles)}{hint}")
    if style not in run.trained_styles:
        raise TransferError(f"style {style!r} was left out of this run's training (train.exclude_styles), so its "
                            "learned code is untrained; pass a reference clip, or a style file from jaxstyle adapt")
    return run.style_code(None, labels=np.asarray([run.styles.index(style)]))[0]


def domain_distances(run: Run, positions: np.ndarray) -> np.ndarray:
    """Per model joint [21], how far a model-frame clip [F, 21, 3] lies from the training windows: the largest
    coordinate of its mean standardised position over the clip's placed windows, in training standard deviations.
    """
    windows, _, mask, _, _ = run_windows(run, positions)
    mask = mask[..., None, None]
    z = run.normalize(windows).astype(np.float64)
    mean = (z * mask).sum(axis=(0, 1)) / mask.sum()
    return np.abs(mean).max(axis=-1)


def check_domain(run: Run, positions: np.ndarray, path: str) -> None:
    """A DomainWarning naming the joints of a model-frame clip that lie beyond DOMAIN_SDS (``domain_distances``)."""
    distances = domain_distances(run, positions)
    far = [f"{skeleton.MODEL_NAMES[j]} {distances[j]:.1f}" for j in np.argsort(-distances)
           if distances[j] > DOMAIN_SDS]
    if far:
        warnings.warn(DomainWarning(
            f"{path}: after retargeting onto the model's body, these joints lie beyond {DOMAIN_SDS:g} training "
            f"standard deviations on average (joint, SDs): {', '.join(far)}; the model was not trained on such "
            "poses, so expect a weaker or odd result (check the joint map, or train on this kind of data)"),
            stacklevel=3)


# Adam steps and learning rate of the fit of a new style's code (``adapt``), and the most windows it fits on
# (evenly spaced over the clips' windows: a style is the same throughout, a long clip need not be seen whole).
ADAPT_STEPS = 150
ADAPT_LEARNING_RATE = 0.02
ADAPT_WINDOWS = 64


def adapt(run: Run, clips: list[Clip], name: str, restyled: bool = True) -> StyleCode:
    """The style code of a style the run never saw, fitted to a few clips of it (any actions, any mapped skeleton).

    The fit is the training's reconstruction with the network held fixed: the code with which the stylizer rebuilds
    the clips' own windows from their content features, started from the code the run reads from them (the mean of
    their windows' codes: for a prototype code, a blend of the styles it knows). With `restyled` (for runs with a
    learned code per style) it also rebuilds each window from the content features of the window restyled into one
    of the styles the run was trained on (in turn): content that no longer carries the new style, the same frames.
    ``stylize`` and ``generate`` take the result in place of a reference; it belongs to this run's stylizer alone
    (``StyleCode.check``).
    """
    run.require("stylizer")
    if run.label_conditioned:
        raise TransferError("a label-conditioned stylizer (model.style_source='label') has a code per trained "
                            "label only; adapt needs a stylizer that reads its code from motion")
    if not clips:
        raise TransferError("adapt needs at least one clip of the new style")
    body = training_body(run)
    parts = [run_windows(run, model_frame(run, clip, body).to_model(clip.positions)) for clip in clips]
    x = run.normalize(np.concatenate([p[0] for p in parts]))
    m = np.concatenate([p[2] for p in parts])
    if len(x) > ADAPT_WINDOWS:
        keep = np.linspace(0, len(x) - 1, ADAPT_WINDOWS).round().astype(int)
        x, m = x[keep], m[keep]
    start = batching.over_batches(run.style_code, x, m, size=WINDOWS_PER_CALL).mean(axis=0)
    cf = batching.over_batches(run.content_features, x, m, size=WINDOWS_PER_CALL)
    if restyled and run.codes_per_style:
        cf, x, m = _with_restyled(run, cf, x, m)
    rows = batching.bucket_size(len(x))  # one compiled fit per bucket of window counts
    pad = rows - len(x)
    cf, x = (np.concatenate([a, np.zeros((pad,) + a.shape[1:], a.dtype)]) for a in (cf, x))
    m = np.concatenate([m, np.zeros((pad, m.shape[1]), bool)])
    fit = batching.bound(run.graphdefs["stylizer"], _fit_code, run.params["stylizer"])
    code, losses = fit(cf, x, m, np.asarray(start, np.float32))
    return StyleCode(name=name, code=np.asarray(code), model=run.stylizer_fingerprint,
                     clips=tuple(clip.path for clip in clips), fit=(float(losses[0]), float(losses[-1])))


def _with_restyled(run: Run, cf: np.ndarray, x: np.ndarray, m: np.ndarray):
    """The fit's rows doubled: each window's content features, and those of the window restyled into one trained
    style (in turn), both with the window itself as the target."""
    known = np.asarray([run.styles.index(s) for s in run.trained_styles])
    codes = run.style_code(None, labels=known[np.arange(len(x)) % len(known)])
    other = batching.over_batches(run.inject_features, cf, codes, m, size=WINDOWS_PER_CALL)
    cf_other = batching.over_batches(run.content_features, other, m, size=WINDOWS_PER_CALL)
    return np.concatenate([cf, cf_other]), np.concatenate([x, x]), np.concatenate([m, m])


def _fit_code(model, cf, target, mask, start):
    """ADAPT_STEPS of Adam on the code [J, D] that rebuilds `target` [B, T, J, 3] from `cf`; (code, losses)."""
    optimizer = optax.adam(ADAPT_LEARNING_RATE)
    weight = mask.astype(jnp.float32)

    def loss(code):
        out = model.inject(cf, jnp.broadcast_to(code, (cf.shape[0],) + code.shape), mask)
        error = jnp.sum((out - target) ** 2, axis=(-1, -2))
        return jnp.sum(error * weight) / jnp.maximum(jnp.sum(weight), 1.0)

    def step(carry, _):
        code, state = carry
        value, grad = jax.value_and_grad(loss)(code)
        updates, state = optimizer.update(grad, state)
        return (optax.apply_updates(code, updates), state), value

    (code, _), losses = jax.lax.scan(step, (start, optimizer.init(start)), None, length=ADAPT_STEPS)
    return code, losses


def stylize_positions(run: Run, positions: np.ndarray, code: np.ndarray) -> np.ndarray:
    """A model-frame clip [F, 21, 3] of any length in the style of `code` [21, D]."""
    frames = positions.shape[0]
    windows, lengths, mask, starts, placements = run_windows(run, positions)
    codes = np.broadcast_to(code, (len(windows),) + code.shape)
    out = run.denormalize(batching.over_batches(run.inject, run.normalize(windows), np.ascontiguousarray(codes),
                                                mask, size=WINDOWS_PER_CALL))
    out = np.stack([p.undo(o) for p, o in zip(placements, out.astype(np.float64))])
    return blend(out, lengths, starts, frames)


def stylize(run: Run, content: Clip, style: Clip | str | StyleCode,
            strength: float = 1.0) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The content clip in the reference's style: model-joint positions [F, 21, 3] on the content's frames.

    `style` is a reference clip, a style fitted by ``adapt``, or a style label of the run (``run.styles``) for a
    run with a learned code per style (``Run.codes_per_style``, such as the bundled model). `strength` moves the style code from the content's
    own (0) to the reference's (1, the paper's transfer) and past it (above 1: the difference between the two styles
    exaggerated). Also returns the model-frame views (content, result and, for a reference clip, the reference; at
    the run's frame rate, in the content's units) for rendering.

    Content and reference are carried onto the body the run was trained on (``ModelFrame``), and the result back
    onto the content's own bones. A DomainWarning names the joints of either that still lie outside the training
    windows (``check_domain``).
    """
    run.require("stylizer")
    strength = check_strength(strength)
    body = training_body(run)
    frame = model_frame(run, content, body)
    model_content = frame.to_model(content.positions)
    check_domain(run, model_content, content.path)
    views = {"content": model_content / frame.scale}
    if isinstance(style, Clip):
        model_reference = model_frame(run, style, body).to_model(style.positions)
        check_domain(run, model_reference, style.path)
        views["reference"] = model_reference / frame.scale
        code = positions_code(run, model_reference)
    else:
        code = style_code(run, style, body)
    if strength != 1.0:
        if run.label_conditioned:
            raise TransferError(f"strength {strength:g} moves from the content's own style code, which this "
                                "label-conditioned stylizer cannot read; use strength 1")
        code = strengthened(positions_code(run, model_content), code, strength)
    model_result = stylize_positions(run, model_content, code)
    views["result"] = model_result / frame.scale
    return frame.from_model(model_result), views


def generate(run: Run, action: str, style: Clip | str | StyleCode | None, n: int, seed: int,
             body: retarget.Body | None = None, frames: int | None = None) -> np.ndarray:
    """N motions [n, T, 21, 3] of an action, in the style of a reference clip or a named style when given.

    T is one model window, or `frames` when given: longer motions are chained from overlapping windows
    (``chain_windows``). A window holds the frames the generator was trained on for that action
    (``Run.action_frames``: all of them, or fewer for an action whose training clips are shorter, as Xia's punches
    are). Positions are in the model frame at the run's frame rate, on the reference clip's body (its bone lengths,
    in its units; ``retarget.repose``) or, without a reference clip, on the training body (`body`, default
    ``training_body(run)``).
    """
    run.require("generator")
    if action not in run.actions:
        raise TransferError(f"unknown action {action!r}; this run knows: {', '.join(run.actions)}")
    if action not in run.trained_actions:
        raise TransferError(f"action {action!r} had no training windows in this run's split, so the generator "
                            f"never learned it; it can generate: {', '.join(run.trained_actions)}")
    if frames is not None and frames < MIN_FRAMES:
        raise TransferError(f"{frames} frames ({frames / run.fps:.2f} s) asked for; at least {MIN_FRAMES} "
                            f"({MIN_FRAMES / run.fps:.2f} s) are needed")
    body = training_body(run) if body is None else body
    code = None
    if style is not None:
        run.require("stylizer")
        code = style_code(run, style, body)
    if frames is None:
        motion = _window_motions(run, action, n, seed, code)
    else:
        motion, _ = long_motions(run, action, n, seed, frames, code)
    if not isinstance(style, Clip):
        return motion
    return np.stack([_on_body(m, body, style.body.fixed()) for m in motion])


def _on_body(motion: np.ndarray, source: retarget.Body, target: retarget.Body) -> np.ndarray:
    """A motion [T, 21, 3] carried from one body onto another, its lowest foot point kept at the height it had."""
    feet = list(skeleton.FOOT_JOINTS)
    out = retarget.repose(motion, source, target)
    return out + np.array([0.0, motion[:, feet, 1].min() - out[:, feet, 1].min(), 0.0])


def _sample_windows(run: Run, action: str, count: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """`count` standardised generator windows [count, T, 21, 3] of an action, and their mask [count, T].

    The mask holds the first ``run.action_frames(action)`` frames: the generator attends to those only, as it did in
    training for that action's windows; the frames past them are not motion.
    """
    actions = np.full((count,), run.actions.index(action), np.int32)
    mask = np.zeros((count, run.window), bool)
    mask[:, :run.action_frames(action)] = True
    key = jax.random.fold_in(jax.random.key(seed), 0)
    motion = batching.over_batches(lambda a, m, k: run.generate(a, k, m), actions, mask, key=key,
                                   size=WINDOWS_PER_CALL)
    return motion, mask


def _window_motions(run: Run, action: str, n: int, seed: int, code: np.ndarray | None) -> np.ndarray:
    """One generator window per motion [n, T, 21, 3] (model frame; T = ``run.action_frames``), restyled by `code`."""
    motion, mask = _sample_windows(run, action, n, seed)
    if code is not None:
        codes = np.ascontiguousarray(np.broadcast_to(code, (n,) + code.shape))
        motion = batching.over_batches(run.inject, motion, codes, mask, size=WINDOWS_PER_CALL)
    return run.denormalize(motion[:, :run.action_frames(action)]).astype(np.float64)


def long_motions(run: Run, action: str, n: int, seed: int, frames: int,
                 code: np.ndarray | None = None) -> tuple[np.ndarray, list[list[int]]]:
    """Motions [n, frames, 21, 3] (model frame) chained from generator windows, restyled by `code` when given.

    Also returns, per motion, the first frame of each cross-fade (``chain_windows``).
    """
    window = run.action_frames(action)
    rounds = continuation_rounds(frames, window)
    per_motion = 1 + rounds * CANDIDATES
    windows, _ = _sample_windows(run, action, n * per_motion, seed)
    windows = run.denormalize(windows[:, :window]).astype(np.float64)
    windows = windows.reshape((n, per_motion) + windows.shape[1:])
    chained = [chain_windows(w[0], w[1:].reshape((rounds, CANDIDATES) + w.shape[1:]), frames) for w in windows]
    motions = [m for m, _ in chained]
    if code is not None:
        motions = [stylize_positions(run, m, code) for m in motions]
    return np.stack(motions), [seams for _, seams in chained]


# -- longer motions from generator windows ---------------------------------------------------
# Each further window is one of CANDIDATES draws of the generator, entered at one of its first
# frames (up to max_entry(window) frames in, so that it can join the motion at the phase the motion
# is in). Each draw and entry is turned and
# moved on the ground so that its first SEAM_OVERLAP frames lie as close as they can on the
# motion's last SEAM_OVERLAP frames (so the root path goes on from where it was, never back to the
# origin), then cross-faded in over those frames; the one kept is the one whose seam is smoothest
# (least joint acceleration across it) and closest (least distance between the two over the overlap).

SEAM_OVERLAP = 8
CANDIDATES = 16
# Frames on either side of the cross-fade over which the acceleration of a seam is measured.
SEAM_CONTEXT = 3


def seam_overlap(window: int) -> int:
    """The frames over which a further window is cross-faded in."""
    return min(SEAM_OVERLAP, window // 2)


def max_entry(window: int) -> int:
    """The latest frame of a draw at which it may be entered: each window still adds >= 2/3 of a hop."""
    return (window - seam_overlap(window)) // 3


def continuation_rounds(frames: int, window: int) -> int:
    """How many further windows a motion of `frames` frames needs at most (each entered as late as allowed)."""
    least_new = window - seam_overlap(window) - max_entry(window)
    return max(0, -(-(frames - window) // least_new))


def ground_fit(source: np.ndarray, target: np.ndarray) -> tuple[float, float, np.ndarray]:
    """The turn about +y and shift on the ground that best put points `source` [..., 3] on `target`.

    Returns (cos, sin) for ``preprocess.turn_y`` and the shift [3] (y = 0): least squares over x and z.
    """
    p = source.reshape(-1, 3)[:, [0, 2]]
    q = target.reshape(-1, 3)[:, [0, 2]]
    pc, qc = p - p.mean(0), q - q.mean(0)
    a = float((pc * qc).sum())
    b = float((qc[:, 0] * pc[:, 1] - qc[:, 1] * pc[:, 0]).sum())
    norm = np.hypot(a, b)
    cos, sin = (1.0, 0.0) if norm < 1e-12 else (a / norm, b / norm)
    turned = preprocess.turn_y(np.array([p.mean(0)[0], 0.0, p.mean(0)[1]]), cos, sin)
    shift = np.array([q.mean(0)[0] - turned[0], 0.0, q.mean(0)[1] - turned[2]])
    return cos, sin, shift


def crossfade_weights(overlap: int) -> np.ndarray:
    """Weights [overlap] of the incoming window, rising smoothly from near 0 to near 1."""
    return 0.5 - 0.5 * np.cos(np.pi * (np.arange(overlap) + 1.0) / (overlap + 1.0))


def continue_motion(motion: np.ndarray, candidates: np.ndarray, overlap: int, entries: int = 0) -> np.ndarray:
    """`motion` [F, J, 3] continued by the best of `candidates` [K, T, J, 3], each entered at frame 0..`entries`.

    Returns [F - overlap + T - entry, J, 3]; the cross-fade starts at frame F - overlap.
    """
    tail = motion[-overlap:]
    w = crossfade_weights(overlap)[:, None, None]
    before = motion[-overlap - SEAM_CONTEXT:-overlap]
    best, best_cost = None, np.inf
    for candidate in candidates:
        for entry in range(entries + 1):
            cos, sin, shift = ground_fit(candidate[entry:entry + overlap], tail)
            placed = preprocess.turn_y(candidate[entry:], cos, sin) + shift
            seam = (1.0 - w) * tail + w * placed[:overlap]
            across = np.concatenate([before, seam, placed[overlap:overlap + SEAM_CONTEXT]])
            cost = (np.linalg.norm(np.diff(across, 2, axis=0), axis=-1).mean()
                    + np.linalg.norm(placed[:overlap] - tail, axis=-1).mean())
            if cost < best_cost:
                best, best_cost = np.concatenate([motion[:-overlap], seam, placed[overlap:]]), cost
    return best


def chain_windows(first: np.ndarray, candidates: np.ndarray, frames: int) -> tuple[np.ndarray, list[int]]:
    """One motion [frames, J, 3] from a first window [T, J, 3] and candidates [R, K, T, J, 3] per further window.

    Windows are added until the motion is `frames` long (R >= ``continuation_rounds`` suffices); also returns the
    first frame of each cross-fade.
    """
    window = first.shape[0]
    overlap, entries = seam_overlap(window), max_entry(window)
    motion, seams = first, []
    for group in candidates:
        if motion.shape[0] >= frames:
            break
        seams.append(motion.shape[0] - overlap)
        motion = continue_motion(motion, group, overlap, entries)
    if motion.shape[0] < frames:
        raise ValueError(f"{len(candidates)} further windows make {motion.shape[0]} of the {frames} frames asked for")
    return motion[:frames], seams



def near_seams(seams: list[list[int]], frames: int, window: int, margin: int = 2) -> np.ndarray:
    """[n, frames - 1] whether the step from frame i to i + 1 lies within `margin` frames of a cross-fade.

    `seams` per motion as ``chain_windows`` returns them, for windows of `window` frames.
    """
    overlap = seam_overlap(window)
    near = np.zeros((len(seams), frames - 1), bool)
    for row, starts in zip(near, seams):
        for start in starts:
            row[max(0, start - margin):start + overlap + margin] = True
    return near


def to_bvh(template: bvh.Motion, joints: list[int], points: np.ndarray, targets: np.ndarray,
           fps: float, init_rotations: np.ndarray | None = None, *, steps: int = IK_STEPS,
           height: float | None = None, weights: np.ndarray | None = None) -> bvh.Motion:
    """A motion on `template`'s skeleton whose FK puts the model joints on `targets` [F, 21, 3].

    How close it lands is measured by the caller on the file as written (see ``jaxstyle.cli``).

    The warm start is `init_rotations` [F, J, 4] when given (the content's own rotations), else the template's first
    frame turned to face each target frame's heading; either is first fitted bone by bone in closed form
    (``kinematics.fit_rotations``), then refined by ``steps`` L-BFGS iterations. `weights` [F, 21] weigh the targets
    (e.g. planted feet, ``contacts.plant``).
    """
    frames = targets.shape[0]
    parents = template.parents_tuple
    local = np.repeat(template.local_positions[:1], frames, axis=0)
    root = [j for j, p in enumerate(parents) if p < 0][0]
    if init_rotations is None:
        init = np.repeat(template.rotations[:1], frames, axis=0)
        start_pose = _model_pose(template, joints, points, init[:1], local[:1])[0]
        turn = np.array([preprocess.facing_yaw(t) for t in targets]) - preprocess.facing_yaw(start_pose)
        init[:, root] = quat.mul(quat.from_axis_angle(np.array([0.0, 1.0, 0.0]), turn), init[:, root])
    else:
        init = np.asarray(init_rotations, np.float64)
    if root in joints:  # start the root on its target
        k = joints.index(root)
        local[:, root] = targets[:, k] - quat.mul_vec(quat.normalize(init[:, root]), points[k])
    init = kinematics.fit_rotations(targets, init, local, parents, joints, points, weights)
    height = retarget.skeleton_height(targets) if height is None else height
    result = kinematics.inverse_kinematics(targets, init, local, parents, joints, points, scale=height,
                                           steps=steps, weights=weights)
    return template.with_animation(result.rotations, result.root_positions, frame_time=1.0 / fps)


@dataclasses.dataclass(frozen=True)
class Restyled:
    """A stylized clip written on the content's skeleton, with the foot contacts it was planted on."""

    motion: bvh.Motion       # the BVH to write
    contact: np.ndarray      # [F, 4] the content's foot contacts (``contacts.detect``)
    height: float            # the content's skeleton height (``retarget.skeleton_height``)
    targets: np.ndarray      # [F, 21, 3] what the IK fitted: the prediction, with planted feet held still


def restyled_bvh(content: Clip, positions: np.ndarray, *, steps: int = IK_STEPS,
                 plant: bool = True) -> Restyled:
    """The stylized positions [F, 21, 3] on the content's skeleton, the feet planted where the content's were."""
    height = retarget.skeleton_height(content.positions)
    contact = contacts.detect(content.positions, content.fps, height)
    targets, weights = contacts.plant(positions, contact, content.fps) if plant else (positions, None)
    motion = to_bvh(content.motion, content.joints, content.points, targets, content.fps,
                    init_rotations=content.motion.rotations, steps=steps, height=height, weights=weights)
    return Restyled(motion=motion, contact=contact, height=height, targets=targets)


def _model_pose(motion: bvh.Motion, joints, points, rotations, local_positions) -> np.ndarray:
    grot, gpos = kinematics.fk(np.asarray(rotations), np.asarray(local_positions), motion.parents_tuple)
    return retarget.place_points(grot, gpos, joints, points)

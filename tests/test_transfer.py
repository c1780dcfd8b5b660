"""Inverse kinematics, whole-clip style transfer (windows, blending, resampling, scaling) and the CLI."""

import dataclasses
import json
import pathlib
import re
import shutil
import subprocess
import sys
import types

import numpy as np
import pytest

from conftest import REPO, data_dir, scaled_segments
from jaxstyle import bvh, kinematics, retarget, skeleton, transfer
from jaxstyle import cli as cli_lib
from jaxstyle.data import preprocess, synthetic
from jaxstyle.training.run_files import RunError


def _synthetic_motion(action="walk", style="old", seed=0, fps=60.0) -> bvh.Motion:
    return synthetic.render(synthetic.sample_content(action, seed), style, fps=fps)


# -- inverse kinematics ------------------------------------------------------------------


def _ik_case(motion, frames=60):
    motion = bvh.select_frames(motion, slice(0, frames))
    joints, points = retarget.model_points(motion)
    targets = retarget.place_points(*bvh.world_transforms(motion), joints, points)
    return motion, joints, points, targets


def test_ik_recovers_positions_from_a_cold_start_on_the_synthetic_skeleton():
    motion, joints, points, targets = _ik_case(_synthetic_motion())
    height = retarget.skeleton_height(targets)
    cold = np.repeat(motion.rotations[:1], motion.num_frames, axis=0)  # first pose held still
    result = kinematics.inverse_kinematics(targets, cold, motion.local_positions, motion.parents_tuple,
                                           joints, points, scale=height)
    assert result.rotations.shape == (motion.num_frames, motion.num_joints, 4)
    np.testing.assert_allclose(np.linalg.norm(result.rotations, axis=-1), 1.0, atol=1e-6)
    assert result.errors.mean() / height < 0.005
    assert result.errors.max() / height < 0.05


def test_ik_on_a_real_clip_with_end_site_targets():
    path = data_dir("100style") / "angry_reference.bvh"
    motion, joints, points, targets = _ik_case(bvh.read(path), frames=40)
    assert np.abs(points).sum() > 0  # the hand points sit on End Site bones
    height = retarget.skeleton_height(targets)
    other = bvh.select_frames(bvh.read(path), slice(400, 440))  # warm start from other frames
    result = kinematics.inverse_kinematics(targets, other.rotations, motion.local_positions,
                                           motion.parents_tuple, joints, points, scale=height)
    assert result.errors.mean() / height < 0.01


# Once the fit is exact to float32 rounding, L-BFGS's curvature pairs are rounding noise: before the solver
# kept its best iterate, the 100 steps from this warm start ended in NaN with XLA's fusion emitters and at 14 % of
# the height with the suite's older ones (conftest). Now it stays within float32 rounding of the warm start
# (5.6e-7 and 6.8e-7 of the height under the two); 1e-5 of a 1.7 m body is 17 micrometres.
def test_ik_warm_started_at_the_answer_stays_there(tolerance=1e-5):
    motion, joints, points, targets = _ik_case(_synthetic_motion("punch"), frames=30)
    height = retarget.skeleton_height(targets)
    args = (targets, motion.rotations, motion.local_positions, motion.parents_tuple, joints, points)
    exact = kinematics.inverse_kinematics(*args, scale=height, steps=100, smoothness=0.0, prior=0.0)
    assert np.isfinite(exact.errors).all() and np.isfinite(exact.rotations).all()
    assert exact.errors.max() / height < tolerance
    np.testing.assert_allclose(exact.root_positions, motion.local_positions[:, 0], atol=tolerance * height)
    smoothed = kinematics.inverse_kinematics(*args, scale=height, steps=100)
    assert smoothed.errors.max() / height < 5e-3  # the default smoothing costs little fit


def test_ik_rejects_mismatched_frame_counts():
    motion, joints, points, targets = _ik_case(_synthetic_motion(), frames=20)
    with pytest.raises(ValueError, match="20 frames"):
        kinematics.inverse_kinematics(targets, motion.rotations[:10], motion.local_positions,
                                      motion.parents_tuple, joints, points, scale=1.0)


# -- resampling, windows and blending ----------------------------------------------------


@pytest.mark.parametrize("src,dst", [(120.0, 30.0), (50.0, 30.0), (30.0, 30.0), (24.0, 30.0)])
def test_unresample_inverts_resample_on_smooth_motion(src, dst):
    t = np.arange(200) / src
    values = np.stack([np.sin(2 * t), np.cos(3 * t), t], -1)[:, None, :]
    where = transfer.sample_positions(len(t), src, dst)
    assert where[-1] == len(t) - 1
    back = preprocess.unresample(preprocess.interpolate_frames(values, where), where, len(t))
    assert back.shape == values.shape
    np.testing.assert_allclose(back, values, atol=0.02)


def test_blend_of_consistent_windows_gives_back_the_signal():
    signal = np.cumsum(np.random.default_rng(0).normal(size=(50, 2)), axis=0)
    starts = np.asarray(preprocess.window_starts(50, 16, 8))
    pieces = np.stack([preprocess.cut_window(signal, s, 16)[0] for s in starts])
    lengths = np.asarray([min(16, 50 - s) for s in starts])
    np.testing.assert_allclose(transfer.blend(pieces, lengths, starts, 50), signal, atol=1e-12)
    w = transfer.blend_weights(16)
    assert (w > 0).all()
    np.testing.assert_allclose(w[8:] + w[:8], 1.0)  # halves overlapping by a hop sum to one


def test_blend_leaves_no_seam_where_windows_disagree():
    starts = np.asarray(preprocess.window_starts(64, 16, 8))
    offsets = np.random.default_rng(1).normal(size=len(starts)) * 10.0
    pieces = np.zeros((len(starts), 16, 1)) + offsets[:, None, None]  # each window says another value
    out = transfer.blend(pieces, np.full(len(starts), 16), starts, 64)[:, 0]
    biggest_disagreement = np.abs(np.diff(offsets)).max()
    # a cut would jump by the whole disagreement; the raised cosine spreads it over the overlap
    assert np.abs(np.diff(out)).max() < 0.25 * biggest_disagreement


class _IdentityRun:
    """A stand-in for a trained run whose stylizer returns its content unchanged."""

    window, fps = 16, 30.0
    joint_map = None  # the CMU naming, as a run trained on Xia
    actions = ["walk", "run"]

    def __init__(self, workdir):
        self.workdir = workdir
        if not (workdir / "skeleton.bvh").exists():  # trained on the synthetic skeleton
            bvh.write(workdir / "skeleton.bvh", bvh.select_frames(_synthetic_motion(), slice(0, 1)))

    def require(self, branch):
        pass

    def normalize(self, positions):
        return preprocess.to_representation(positions).astype(np.float32) / 10.0

    def denormalize(self, values):
        return preprocess.from_representation(values * 10.0)

    def style_code(self, style, mask):
        return np.zeros((style.shape[0], skeleton.NUM_JOINTS, 4), np.float32)

    def inject(self, content, code, mask):
        return content


def test_identity_stylizer_reproduces_the_content_through_windows_placement_and_resampling(tmp_path):
    motion = _synthetic_motion("walk", "neutral", fps=60.0)  # 60 fps clip, model at 30 fps, window 16
    bvh.write(tmp_path / "skeleton.bvh", bvh.select_frames(motion, slice(0, 1)))
    run = _IdentityRun(tmp_path)
    clip = transfer.load_clip_from_motion(motion, "walk.bvh")
    positions, views = transfer.stylize(run, clip, clip)
    assert positions.shape == clip.positions.shape
    height = retarget.skeleton_height(clip.positions)
    # every second source frame is exact; between them linear interpolation of a smooth walk
    np.testing.assert_allclose(positions[::2], clip.positions[::2], atol=1e-4 * height)
    assert np.abs(positions - clip.positions).max() < 0.01 * height
    assert views["content"].shape == views["result"].shape


def test_scaled_skeleton_enters_the_model_frame_at_the_training_size(tmp_path):
    motion = _synthetic_motion()
    run = _IdentityRun(tmp_path)
    small_clip = transfer.load_clip_from_motion(motion, "a.bvh")
    big_clip = transfer.load_clip_from_motion(scaled_segments(motion, 2.5, 2.5), "b.bvh")
    assert big_clip.body.leg == pytest.approx(2.5 * small_clip.body.leg)
    body = transfer.training_body(run)
    a = transfer.model_frame(run, small_clip, body).to_model(small_clip.positions)
    b = transfer.model_frame(run, big_clip, body).to_model(big_clip.positions)
    np.testing.assert_allclose(a, b, atol=1e-9)


def test_the_training_skeletons_own_clip_enters_the_model_frame_unchanged(tmp_path):
    """On the model's own body the retargeting is the identity: only the floor and the frame rate change."""
    motion = _synthetic_motion(fps=30.0)
    run = _IdentityRun(tmp_path)
    clip = transfer.load_clip_from_motion(motion, "a.bvh")
    frame = transfer.model_frame(run, clip, transfer.training_body(run))
    floor = clip.positions[:, list(skeleton.FOOT_JOINTS), 1].min()
    expected = clip.positions - np.array([0.0, floor, 0.0])
    height = retarget.skeleton_height(clip.positions)
    np.testing.assert_allclose(frame.to_model(clip.positions), expected, atol=1e-9 * height)
    np.testing.assert_allclose(frame.from_model(expected), clip.positions, atol=1e-9 * height)


def test_long_legs_and_short_arms_restyle_to_the_unscaled_clips_result(tmp_path):
    """Proportions never reach the network: a body scaled per segment gives the same model-frame input, and its
    result is the unscaled clip's carried onto the scaled bones (for the bundled model, test_pretrained)."""
    motion = _synthetic_motion(fps=30.0)
    run = _IdentityRun(tmp_path)
    plain = transfer.load_clip_from_motion(motion, "plain.bvh")
    scaled = transfer.load_clip_from_motion(scaled_segments(motion, legs=1.3, arms=0.75), "scaled.bvh")
    body = transfer.training_body(run)
    height = retarget.skeleton_height(plain.positions)
    a = transfer.model_frame(run, plain, body).to_model(plain.positions)
    b = transfer.model_frame(run, scaled, body).to_model(scaled.positions)
    np.testing.assert_allclose(a, b, atol=1e-9 * height)
    result, views = transfer.stylize(run, scaled, plain)
    # the identity stylizer's result is the scaled content itself, bone for bone
    np.testing.assert_allclose(result, scaled.positions, atol=1e-6 * height)
    bones = retarget.body_of(result, scaled.body.rest).bones
    np.testing.assert_allclose(bones, scaled.body.bones, rtol=1e-5)  # float32 inside the run


def test_bone_height_ignores_posture():
    positions = retarget.model_positions(_synthetic_motion("jump"))
    heights = [retarget.skeleton_height(positions[i:i + 1]) for i in range(0, len(positions), 5)]
    assert max(heights) - min(heights) > 0.02 * np.mean(heights)  # posture changes the standing height
    sizes = [retarget.bone_height(positions[i:i + 1]) for i in range(0, len(positions), 5)]
    np.testing.assert_allclose(sizes, sizes[0], rtol=1e-6)  # but not the bone height


# -- the command line on a tiny trained run ----------------------------------------------


@pytest.fixture
def run_dir(tiny_run):
    """The folder of the session's tiny trained run (conftest)."""
    return tiny_run.workdir


@pytest.fixture(scope="module")
def clips(tmp_path_factory):
    folder = tmp_path_factory.mktemp("clips")
    paths = {}
    for action, style, fps in [("walk", "neutral", 60.0), ("run", "angry", 50.0)]:
        paths[style] = folder / f"{style}_{action}.bvh"
        bvh.write(paths[style], _synthetic_motion(action, style, fps=fps))
    return paths


def test_python_dash_m_entry_point_runs(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "jaxstyle", "stylize", "--help"], capture_output=True,
                          text=True, cwd=REPO, timeout=120)
    assert proc.returncode == 0 and "--content" in proc.stdout and "--style" in proc.stdout


def test_stylize_writes_bvh_npy_and_render_on_the_content_skeleton(run_dir, clips, tmp_path, cli):
    out = tmp_path / "out" / "result.bvh"
    proc = cli("stylize", "--ckpt", run_dir, "--content", clips["neutral"], "--style", clips["angry"],
                "--out", out, "--render", "--view", "--ik-steps", 200)
    assert proc.returncode == 0, proc.stderr
    content = bvh.read(clips["neutral"])
    result = bvh.read(out)
    assert result.names == content.names and result.num_frames == content.num_frames
    assert result.frame_time == pytest.approx(content.frame_time)
    np.testing.assert_allclose(result.offsets, content.offsets)
    predicted = np.load(out.with_suffix(".npy"))
    assert predicted.shape == (content.num_frames, skeleton.NUM_JOINTS, 3)
    assert (out.parent / "result.gif").is_file()
    page = _page_clips(out.parent / "result.html")  # content, reference and result, each on its file's skeleton
    assert [c["name"] for c in page] == ["content (neutral_walk.bvh)", "reference (angry_run.bvh)",
                                         "result (result.bvh)"]
    assert [c["frames"] for c in page] == [content.num_frames, bvh.read(clips["angry"]).num_frames,
                                           content.num_frames]
    assert "IK on the content's skeleton" in proc.stdout
    assert sorted(p.name for p in out.parent.iterdir() if p.name.startswith(".")) == []  # no staging left


def _page_clips(path: pathlib.Path) -> list[dict]:
    """The clips a viewer page carries."""
    text = path.read_text()
    start = text.index('<script id="motions" type="application/json">')
    return json.loads(text[text.index(">", start) + 1:text.index("</script>", start)])["clips"]


def test_strength_moves_the_code_from_the_contents_own_to_the_references(run_dir, clips):
    from jaxstyle import inference
    run = inference.load_run(run_dir)
    content, style = transfer.load_clip(clips["neutral"]), transfer.load_clip(clips["angry"])
    body = transfer.training_body(run)
    frame = transfer.model_frame(run, content, body)
    own, ref = transfer.reference_code(run, content, body), transfer.reference_code(run, style, body)
    assert not np.allclose(own, ref)
    default, _ = transfer.stylize(run, content, style)
    np.testing.assert_array_equal(transfer.stylize(run, content, style, 1.0)[0], default)
    results = {}
    for strength in (0.0, 0.5, 1.5):
        results[strength], _ = transfer.stylize(run, content, style, strength)
        code = (own + strength * (ref - own)).astype(np.float32)
        expected = frame.from_model(transfer.stylize_positions(run, frame.to_model(content.positions), code))
        np.testing.assert_allclose(results[strength], expected, rtol=1e-5, atol=1e-6)
    assert not np.allclose(results[0.5], default) and not np.allclose(results[1.5], default)
    for bad in (-0.5, float("nan"), float("inf"), "strong"):
        with pytest.raises(ValueError, match="strength"):
            transfer.stylize(run, content, style, bad)


def test_stylize_strength_on_the_command_line(run_dir, clips, tmp_path, cli):
    # without --strength: the command line's own default with a reference clip, not the paper's 1 (a given
    # --strength reaches stylize: the style-file test)
    from jaxstyle import inference
    out = tmp_path / "s" / "default.bvh"
    proc = cli("stylize", "--ckpt", run_dir, "--content", clips["neutral"], "--style", clips["angry"],
               "--out", out, "--ik-steps", 5)
    assert proc.returncode == 0 and f"at strength {cli_lib.STRENGTH:g}" in proc.stdout, proc.stderr
    pair = transfer.load_clip(clips["neutral"]), transfer.load_clip(clips["angry"])
    expected, _ = transfer.stylize(inference.load_run(run_dir), *pair, cli_lib.STRENGTH)
    np.testing.assert_allclose(np.load(out.with_suffix(".npy")), expected, rtol=1e-5, atol=1e-5)
    label_run = types.SimpleNamespace(label_conditioned=True)
    assert cli_lib.default_strength(label_run, pair[1]) == 1.0  # the only strength a label-conditioned run has
    assert cli_lib.default_strength(inference.load_run(run_dir), "old") == 1.0  # a named style keeps 1
    proc = cli("stylize", "--ckpt", run_dir, "--content", clips["neutral"], "--style", clips["angry"],
               "--out", tmp_path / "bad" / "x.bvh", "--strength", -1)
    assert proc.returncode == 2 and "--strength -1.0: give a finite number >= 0" in proc.stderr, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and not (tmp_path / "bad").exists()


def test_generate_writes_n_different_motions(run_dir, clips, tmp_path, cli):
    proc = cli("generate", "--ckpt", run_dir, "--action", "run", "--style", clips["angry"], "--n", 3,
                "--out", tmp_path / "gen", "--ik-steps", 100, "--view")
    assert proc.returncode == 0, proc.stderr
    assert [c["name"] for c in _page_clips(tmp_path / "gen" / "run.html")] == [
        "reference (angry_run.bvh)", "run_00.bvh", "run_01.bvh", "run_02.bvh"]
    motions = [np.load(tmp_path / "gen" / f"run_{i:02d}.npy") for i in range(3)]
    assert all(m.shape == (8, skeleton.NUM_JOINTS, 3) for m in motions)
    assert not np.allclose(motions[0], motions[1])
    written = bvh.read(tmp_path / "gen" / "run_00.bvh")
    assert written.names == bvh.read(clips["angry"]).names and written.num_frames == 8


def test_generate_seconds_writes_motions_of_that_length(run_dir, clips, tmp_path, cli, monkeypatch):
    from jaxstyle import cli as command_line
    monkeypatch.setattr(command_line, "LONG_CLIP_SECONDS", 2.0)  # --render of longer motions writes the page too
    proc = cli("generate", "--ckpt", run_dir, "--action", "walk", "--style", clips["angry"], "--n", 2,
                "--seconds", 2.5, "--out", tmp_path / "long", "--ik-steps", 5, "--render")
    assert proc.returncode == 0, proc.stderr
    assert "25 frames at 10 fps (2.50 s) each" in proc.stdout
    assert "note: the motion is 2 s long" in proc.stdout and (tmp_path / "long" / "walk.html").is_file()
    assert (tmp_path / "long" / "walk.gif").is_file()
    for i in range(2):
        written = bvh.read(tmp_path / "long" / f"walk_{i:02d}.bvh")
        assert written.num_frames == 25 and written.num_frames * written.frame_time == pytest.approx(2.5)
        assert np.load(tmp_path / "long" / f"walk_{i:02d}.npy").shape == (25, skeleton.NUM_JOINTS, 3)
    for seconds, needle in [(0, "--seconds 0: give a positive length"),
                            (0.5, r"5 frames \(0.50 s\) asked for; at least 8")]:
        proc = cli("generate", "--ckpt", run_dir, "--action", "walk", "--seconds", seconds,
                   "--out", tmp_path / "bad")
        assert proc.returncode == 2 and re.search(needle, proc.stderr), proc.stderr


def test_ik_output_agrees_with_an_independent_reader(run_dir, clips, tmp_path, cli):
    bvhio = pytest.importorskip("bvhio", reason="bvhio (test extra) provides the independent reader")
    out = tmp_path / "r.bvh"
    assert cli("stylize", "--ckpt", run_dir, "--content", clips["neutral"], "--style", clips["angry"],
                "--out", out, "--ik-steps", 50).returncode == 0
    ours = bvh.world_positions(bvh.read(out))
    names = bvh.read(out).names
    hierarchy = bvhio.readAsHierarchy(str(out))
    for frame in (0, ours.shape[0] // 2, ours.shape[0] - 1):
        hierarchy.loadPose(frame)
        theirs = {joint.Name: np.asarray(joint.PositionWorld) for joint, _, _ in hierarchy.layout()}
        np.testing.assert_allclose(np.stack([theirs[n] for n in names]), ours[frame], atol=1e-3)


@pytest.mark.parametrize("case,needle", [
    ("missing content", "no such file"),
    ("not a run", "no config.json"),
    ("no checkpoint", "holds no checkpoint"),
    ("short clip", "at least 8"),
    ("unmappable", "lacks"),
    ("bad out", "ending in .bvh"),
])
def test_stylize_bad_input_is_one_message_and_no_output(case, needle, run_dir, clips, tmp_path, cli):
    content, ckpt, out = clips["neutral"], run_dir, tmp_path / "o" / "x.bvh"
    if case == "missing content":
        content = tmp_path / "nope.bvh"
    elif case == "not a run":  # checkpoints without their config.json
        ckpt = tmp_path / "bare"
        shutil.copytree(run_dir / "checkpoints", ckpt / "checkpoints")
    elif case == "no checkpoint":
        ckpt = tmp_path / "empty"
        ckpt.mkdir()
        for name in ("config.json", "dataset.json"):
            (ckpt / name).write_bytes((run_dir / name).read_bytes())
    elif case == "short clip":
        content = tmp_path / "short.bvh"
        bvh.write(content, bvh.select_frames(bvh.read(clips["neutral"]), slice(0, 5)))
    elif case == "unmappable":
        motion = bvh.read(clips["neutral"])
        content = tmp_path / "renamed.bvh"
        bvh.write(content, dataclasses.replace(motion, names=[f"J{i}" for i in range(motion.num_joints)]))
    elif case == "bad out":
        out = tmp_path / "o" / "x.txt"
    proc = cli("stylize", "--ckpt", ckpt, "--content", content, "--style", clips["angry"], "--out", out)
    assert proc.returncode == 2
    assert needle in proc.stderr and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())


def test_step_picks_a_checkpoint_of_the_run(run_dir, clips, tmp_path, cli):
    predicted = {}
    for step in (2, 4, None):
        out = tmp_path / f"step{step}.bvh"
        args = ["--step", step] if step is not None else []
        proc = cli("stylize", "--ckpt", run_dir, *args, "--content", clips["neutral"], "--style", clips["angry"],
                   "--out", out, "--ik-steps", 0)
        assert proc.returncode == 0, proc.stderr
        assert f"(step {step or 4})" in proc.stdout
        predicted[step] = np.load(out.with_suffix(".npy"))
    np.testing.assert_array_equal(predicted[None], predicted[4])  # the latest by default
    assert np.abs(predicted[2] - predicted[4]).max() > 1e-4
    proc = cli("generate", "--ckpt", run_dir, "--step", 3, "--action", "walk", "--out", tmp_path / "g")
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert proc.stderr.strip() == f"error: {run_dir}: has no checkpoint of step 3; its steps are 2, 4"
    assert not (tmp_path / "g").exists()


def _renamed(path, folder):
    """The clip with joints J0, J1, ... and the joint-map file that maps them back."""
    motion = bvh.read(path)
    renamed = folder / f"renamed_{path.name}"
    bvh.write(renamed, dataclasses.replace(motion, names=[f"J{i}" for i in range(motion.num_joints)]))
    mapping = folder / f"{path.stem}_map.json"
    mapping.write_text(json.dumps({name: f"J{motion.names.index(name)}" for name in skeleton.MODEL_NAMES}))
    return renamed, mapping


def test_joint_map_files_for_content_and_style(run_dir, clips, tmp_path, cli):
    content, content_map = _renamed(clips["neutral"], tmp_path)
    style, style_map = _renamed(clips["angry"], tmp_path)
    plain, mapped = tmp_path / "plain.bvh", tmp_path / "mapped.bvh"
    common = ("--ckpt", run_dir, "--ik-steps", 0)
    assert cli("stylize", *common, "--content", clips["neutral"], "--style", clips["angry"],
               "--out", plain).returncode == 0
    proc = cli("stylize", *common, "--content", content, "--content-map", content_map, "--style", style,
               "--style-map", style_map, "--out", mapped)
    assert proc.returncode == 0, proc.stderr
    np.testing.assert_allclose(np.load(mapped.with_suffix(".npy")), np.load(plain.with_suffix(".npy")),
                               rtol=1e-5, atol=1e-5)
    assert bvh.read(mapped).names == bvh.read(content).names  # written on the content's own skeleton
    # the style map is the one read for the reference: without it the reference cannot be mapped
    proc = cli("stylize", *common, "--content", content, "--content-map", content_map, "--style", style,
               "--out", tmp_path / "x.bvh")
    assert proc.returncode == 2 and "lacks" in proc.stderr and style.name in proc.stderr
    gen = cli("generate", *common, "--action", "walk", "--style", style, "--style-map", style_map, "--n", 1,
              "--out", tmp_path / "gen")
    assert gen.returncode == 0, gen.stderr
    assert bvh.read(tmp_path / "gen" / "walk_00.bvh").names == bvh.read(style).names
    bad = tmp_path / "bad_map.json"
    bad.write_text(json.dumps({"Tail": "J0"}))
    proc = cli("stylize", *common, "--content", content, "--content-map", bad, "--style", clips["angry"],
               "--out", tmp_path / "y.bvh")
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1
    assert f"{bad}: Tail are not model joints" in proc.stderr


def test_generate_unknown_action_lists_the_valid_ones(run_dir, clips, tmp_path, cli):
    proc = cli("generate", "--ckpt", run_dir, "--action", "fly", "--out", tmp_path / "g")
    assert proc.returncode == 2
    assert "unknown action 'fly'" in proc.stderr and "walk" in proc.stderr and "kick" in proc.stderr
    assert not (tmp_path / "g").exists()


def test_stylize_real_clip_with_a_100style_reference(run_dir, tmp_path, cli):
    content = data_dir("xia") / "neutral_01_000.bvh"
    reference = data_dir("100style") / "angry_reference.bvh"
    out = tmp_path / "x.bvh"
    proc = cli("stylize", "--ckpt", run_dir, "--content", content, "--style", reference, "--out", out,
                "--ik-steps", 100)
    assert proc.returncode == 0, proc.stderr
    assert bvh.read(out).num_frames == bvh.read(content).num_frames


def test_adapt_fits_a_style_file_that_stylize_takes_and_another_model_refuses(run_dir, two_step_run, clips,
                                                                              tmp_path, cli):
    from jaxstyle import inference
    style_file = tmp_path / "angry.npz"
    proc = cli("adapt", "--ckpt", run_dir, "--style", clips["angry"], "--name", "angry-fit", "--out", style_file)
    assert proc.returncode == 0, proc.stderr
    code = inference.StyleCode.load(style_file)
    assert code.name == "angry-fit" and code.clips == (str(clips["angry"]),)
    assert code.fit[1] < code.fit[0]  # the fit rebuilds the clip's windows better than the code read from it
    assert style_file.stat().st_size < 64 * 1024
    run = inference.load_run(run_dir)
    np.testing.assert_array_equal(code.check(run), code.code)
    content = transfer.load_clip(clips["neutral"])
    fitted, _ = transfer.stylize(run, content, code)
    body = transfer.training_body(run)
    frame = transfer.model_frame(run, content, body)
    expected = frame.from_model(transfer.stylize_positions(run, frame.to_model(content.positions), code.code))
    np.testing.assert_allclose(fitted, expected, rtol=1e-6, atol=1e-6)
    out = tmp_path / "fitted.bvh"
    proc = cli("stylize", "--ckpt", run_dir, "--content", clips["neutral"], "--style-file", style_file,
               "--out", out, "--ik-steps", 0, "--strength", 0.5)
    assert proc.returncode == 0, proc.stderr
    assert "in the style 'angry-fit'" in proc.stdout and "at strength 0.5" in proc.stdout
    np.testing.assert_allclose(np.load(out.with_suffix(".npy")), transfer.stylize(run, content, code, 0.5)[0],
                               rtol=1e-5, atol=1e-5)
    assert cli_lib.default_strength(run, code) == 1.0  # without --strength a style file keeps 1
    # another model (the run at another step) refuses the file, naming it; so does a file that is not one
    proc = cli("stylize", "--ckpt", two_step_run, "--content", clips["neutral"], "--style-file", style_file,
               "--out", tmp_path / "other.bvh")
    assert proc.returncode == 2 and f"{style_file}: the style 'angry-fit' was fitted to another model" in proc.stderr
    junk = tmp_path / "junk.npz"
    junk.write_text("not a style")
    proc = cli("stylize", "--ckpt", run_dir, "--content", clips["neutral"], "--style-file", junk,
               "--out", tmp_path / "junk.bvh")
    assert proc.returncode == 2 and f"{junk}: not a jaxstyle style file" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_a_style_file_round_trips_and_anything_else_is_refused_by_name(tmp_path):
    from jaxstyle import inference
    code = inference.StyleCode(name="zombie", code=np.arange(12, dtype=np.float32).reshape(3, 4), model="abc",
                               clips=("a.bvh", "b.bvh"), fit=(2.0, 0.5))
    code.save(tmp_path / "z.npz")
    back = inference.StyleCode.load(tmp_path / "z.npz")
    assert (back.name, back.model, back.clips, back.fit) == ("zombie", "abc", ("a.bvh", "b.bvh"), (2.0, 0.5))
    np.testing.assert_array_equal(back.code, code.code)
    np.save(tmp_path / "array.npy", np.zeros(3))
    np.savez(tmp_path / "fields.npz", version=1, name="x")
    np.savez(tmp_path / "newer.npz", version=99)
    for bad, message in (("array.npy", "holds a single array"), ("fields.npz", "not a jaxstyle style file"),
                         ("newer.npz", "style file version 99"), ("absent.npz", "no such style file")):
        with pytest.raises(RunError, match=f"{tmp_path / bad}: .*{message}"):
            inference.StyleCode.load(tmp_path / bad)


def test_a_style_left_out_of_training_is_never_drawn_refused_by_name_and_fitted_by_adapt(tiny_cache, tmp_path):
    from jaxstyle import data, inference
    from jaxstyle.training import train
    from jaxstyle.training.run_files import training_windows
    from tiny import tiny_config
    config = tiny_config(tiny_cache, **{"train.num_steps": 2, "train.exclude_styles": "old, proud",
                                        "model.style_pool": "prototype", "loss.style_class": 1.0,
                                        "train.generator": False})
    ds = data.load(data.DataSpec.from_config(config), tiny_cache)
    drawn = training_windows(config, ds)
    left_out = [ds.styles.index("old"), ds.styles.index("proud")]
    assert len(drawn) and not np.isin(ds.style[drawn], left_out).any()
    np.testing.assert_array_equal(drawn, ds.train_indices[~np.isin(ds.style[ds.train_indices], left_out)])
    train(config, tmp_path / "run")
    run = inference.load_run(tmp_path / "run")
    assert run.trained_styles == [s for s in run.styles if s not in ("old", "proud")]
    with pytest.raises(transfer.TransferError, match="'old' was left out of this run's training"):
        transfer.style_code(run, "old", None)
    from jaxstyle.evaluation import protocol
    assert not protocol.has_named_row(run)  # eval.py's style-named row would score the untrained codes
    clip = transfer.load_clip_from_motion(_synthetic_motion("walk", "old", fps=30.0), "old_walk.bvh")
    own = transfer.adapt(run, [clip], "old-fit", restyled=False)
    both = transfer.adapt(run, [clip], "old-fit")
    assert np.isfinite(both.code).all() and not np.allclose(own.code, both.code)
    assert both.fit[1] < both.fit[0]
    with pytest.raises(RunError, match="train.exclude_styles: unknown style\\(s\\) 'olde'"):
        train(tiny_config(tiny_cache, **{"train.exclude_styles": "olde"}), tmp_path / "bad")
    all_but_one = ",".join(ds.styles[1:])
    with pytest.raises(RunError, match="leaves fewer than 2 of the data's 8 styles"):
        train(tiny_config(tiny_cache, **{"train.exclude_styles": all_but_one}), tmp_path / "bad")

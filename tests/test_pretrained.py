"""The bundled model: its card matches its parameters, and `stylize` without --ckpt restyles a real clip."""

import hashlib
import json
import re

import numpy as np
import pytest

from conftest import data_dir, scaled_segments
from jaxstyle import bvh, contacts, inference, retarget, skeleton, transfer
from jaxstyle.cli import main


def test_bundled_card_names_its_parameter_file_exactly():
    folder = inference.pretrained_dir()
    card = json.loads((folder / inference.CARD_FILE).read_text())
    data = (folder / card["parameters"]["file"]).read_bytes()
    assert len(data) == card["parameters"]["bytes"] < 10 * 2 ** 20  # a few MB, as the package promises
    assert hashlib.sha256(data).hexdigest() == card["parameters"]["sha256"]
    assert card["config"]["model"]["injection"] == "residual"  # configs/disentangle.py, as the README says
    assert card["config"]["model"]["sample_sigma"] == 1.5  # its samples low-passed, as configs/disentangle.py's


def test_the_bundled_generator_low_passes_its_samples(pretrained):
    import dataclasses

    import jax

    from jaxstyle.nn.layers import low_pass
    from jaxstyle.training import state

    model = state.merge(pretrained.graphdefs["generator"], pretrained.params["generator"])
    assert model.cfg.sample_sigma == 1.5
    actions, key = np.asarray([0, 1, 4, 4], np.int32), jax.random.key(0)
    mask = np.ones((4, pretrained.window), bool)
    got = pretrained.generate(actions, key, mask)
    model.cfg = dataclasses.replace(model.cfg, sample_sigma=0.0)
    raw = np.asarray(model.sample(actions, key, mask.shape[1], mask))
    np.testing.assert_allclose(got, low_pass(raw, mask, 1.5), atol=1e-5)
    jitter = [np.abs(np.diff(m, 2, axis=1)).mean() for m in (got, raw)]
    assert jitter[0] < jitter[1] / 3  # the decoder's frame-to-frame noise is what the low-pass takes out


def test_stylize_without_ckpt_writes_a_bvh_that_an_independent_reader_opens(tmp_path, capsys):
    bvhio = pytest.importorskip("bvhio", reason="bvhio (test extra) provides the independent reader")
    xia = data_dir("xia")
    content, out = xia / "neutral_18_000.bvh", tmp_path / "punch_old.bvh"
    assert main(["stylize", "--content", str(content), "--style", str(xia / "old_01_000.bvh"),
                 "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "jaxstyle/pretrained" in printed and "foot skate" in printed
    ratios = re.search(r"foot-skate ratio .*: content ([\d.]+), prediction ([\d.]+), written BVH ([\d.]+)", printed)
    assert ratios, printed
    clip = transfer.load_clip(content)
    height = retarget.skeleton_height(clip.positions)
    floor = clip.positions[:, list(skeleton.FOOT_JOINTS), 1].min()
    assert float(ratios[1]) == pytest.approx(contacts.skating_ratio(clip.positions, clip.fps, height, floor=floor),
                                             abs=5e-4)
    source, written = bvh.read(content), bvh.read(out)
    assert written.names == source.names and written.num_frames == source.num_frames
    predicted = np.load(out.with_suffix(".npy"))
    assert predicted.shape == (source.num_frames, skeleton.NUM_JOINTS, 3) and np.isfinite(predicted).all()
    # the restyled punch stays where the content was (the model keeps the content's path)
    root_path = np.linalg.norm(predicted[:, 0] - clip.positions[:, 0], axis=-1)
    assert root_path.mean() < 0.2 * height
    hierarchy = bvhio.readAsHierarchy(str(out))
    hierarchy.loadPose(written.num_frames - 1)
    theirs = {joint.Name: np.asarray(joint.PositionWorld) for joint, _, _ in hierarchy.layout()}
    ours = bvh.world_positions(written)[-1]
    np.testing.assert_allclose(np.stack([theirs[n] for n in written.names]), ours, atol=1e-3)



def test_a_body_of_other_proportions_restyles_as_the_models_own_body(pretrained):
    """Long legs and short arms never reach the network: the result is the plain clip's, on the scaled bones."""
    xia = data_dir("xia")
    motion, style = bvh.read(xia / "neutral_18_000.bvh"), transfer.load_clip(xia / "old_01_000.bvh")
    plain = transfer.load_clip_from_motion(motion, "plain.bvh")
    scaled = transfer.load_clip_from_motion(scaled_segments(motion, legs=1.3, arms=0.75), "scaled.bvh")
    expected, _ = transfer.stylize(pretrained, plain, style)
    result, _ = transfer.stylize(pretrained, scaled, style)
    height = retarget.skeleton_height(plain.positions)
    back = retarget.repose(result, scaled.body, plain.body)
    np.testing.assert_allclose(back, expected, atol=1e-4 * height)
    assert not np.allclose(result, expected, atol=0.01 * height)  # it is written on the scaled bones


def test_a_clip_outside_the_training_poses_is_named_joint_by_joint(pretrained):
    """The 100STYLE clip only scaled as a whole (its hips level with its root) lies far out at the hip joints;
    retargeted onto the model's body, and Xia's own clips, it does not."""
    clip = transfer.load_clip(data_dir("100style") / "angry_reference.bvh")
    frame = transfer.model_frame(pretrained, clip, transfer.training_body(pretrained))
    floor = clip.positions[:, list(skeleton.FOOT_JOINTS), 1].min()
    scaled = (clip.positions - [0.0, floor, 0.0]) * frame.scale
    with pytest.warns(transfer.DomainWarning, match=r"angry_reference.bvh: .*RightUpLeg \d+\.\d"):
        transfer.check_domain(pretrained, scaled, clip.path)
    assert transfer.domain_distances(pretrained, frame.to_model(clip.positions)).max() < transfer.DOMAIN_SDS
    xia = transfer.load_clip(data_dir("xia") / "old_16_000.bvh")  # the farthest of Xia's clips
    xia_frame = transfer.model_frame(pretrained, xia, transfer.training_body(pretrained))
    assert transfer.domain_distances(pretrained, xia_frame.to_model(xia.positions)).max() < transfer.DOMAIN_SDS

"""The bundled model: its card matches its parameters, and `stylize` without --ckpt restyles a real clip."""

import hashlib
import json
import re

import numpy as np
import pytest

from conftest import data_dir
from jaxstyle import bvh, contacts, inference, retarget, skeleton, transfer
from jaxstyle.cli import main


def test_bundled_card_names_its_parameter_file_exactly():
    folder = inference.pretrained_dir()
    card = json.loads((folder / inference.CARD_FILE).read_text())
    data = (folder / card["parameters"]["file"]).read_bytes()
    assert len(data) == card["parameters"]["bytes"] < 10 * 2 ** 20  # a few MB, as the package promises
    assert hashlib.sha256(data).hexdigest() == card["parameters"]["sha256"]
    assert card["config"]["model"]["injection"] == "residual"  # configs/disentangle.py, as the README says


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


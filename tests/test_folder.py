"""Labelled folders of your own BVH files: labels.csv, 100STYLE names, bad labels, training and evaluation."""

import functools
import json
import shutil

import numpy as np
import pytest

from conftest import data_dir
from jaxstyle import bvh
from jaxstyle.data import DataError, DataSpec, folder, load
from jaxstyle.data.__main__ import main as summary_main

# Xia files relabelled by a labels.csv: two styles x two actions, so two clips per label; one in a subfolder.
CSV_ROWS = [("angry_01_000.bvh", "tense", "walk"), ("sub/angry_13_000.bvh", "tense", "run"),
            ("neutral_01_000.bvh", "calm", "walk"), ("neutral_13_000.bvh", "calm", "run")]


def _write_csv(path, rows, header="file,style,action"):
    path.write_text(header + "\n" + "".join(",".join(r) + "\n" for r in rows))


@pytest.fixture
def csv_folder(tmp_path):
    xia = data_dir("xia")
    root = tmp_path / "mine"
    (root / "sub").mkdir(parents=True)
    for name, _, _ in CSV_ROWS:
        shutil.copy(xia / name.split("/")[-1], root / name)
    _write_csv(root / "labels.csv", CSV_ROWS)
    return root


@functools.lru_cache(maxsize=1)
def _reference():
    return bvh.read(data_dir("100style") / "angry_reference.bvh")


def style100_folder(root, styles=("Angry", "Happy", "Old", "Proud"), kinds=("FW", "BW", "ID"), frames=300):
    """100STYLE-named clips (in one subfolder per style, as 100STYLE ships them) cut from the 100STYLE
    reference at different places, so that no two are equal."""
    source = _reference()
    for k, (style, kind) in enumerate((s, k) for s in styles for k in kinds):
        (root / style).mkdir(parents=True, exist_ok=True)
        bvh.write(root / style / f"{style}_{kind}.bvh", bvh.select_frames(source, slice(100 * k, 100 * k + frames)))
    return root


def test_labels_csv_folder_labels_windows_and_cache(csv_folder, tmp_path):
    spec = DataSpec(dataset="folder", data_dir=str(csv_folder))
    ds = load(spec, tmp_path / "cache")
    assert ds.styles == ("calm", "tense") and ds.actions == ("run", "walk")
    labels = {name: (style, action) for name, style, action in CSV_ROWS}
    assert sorted(ds.clip_names) == sorted(labels)
    for c, name in enumerate(ds.clip_names):
        assert (ds.styles[ds.clip_style[c]], ds.actions[ds.clip_action[c]]) == labels[name]
    assert (ds.style == ds.clip_style[ds.window_clip]).all()
    assert ds.clip_is_val.any() and (~ds.clip_is_val).any()
    # The same files under the Xia dataset give the same frames: the folder only relabels them.
    again = load(spec, tmp_path / "cache")
    assert again.cache_hit and again.key == ds.key and again.styles == ds.styles
    np.testing.assert_array_equal(again.windows[ds.train_indices[:5]], ds.windows[ds.train_indices[:5]])
    # Relabelling a file changes the key.
    _write_csv(csv_folder / "labels.csv", [(n, "calm" if s == "tense" else "tense", a) for n, s, a in CSV_ROWS])
    relabelled = load(spec, tmp_path / "cache")
    assert relabelled.key != ds.key and not relabelled.cache_hit


def test_100style_names_give_style_and_the_eight_kinds(tmp_path):
    root = style100_folder(tmp_path / "100style")
    index = folder.index_folder(root)
    assert index.styles == ("Angry", "Happy", "Old", "Proud") and index.actions == folder.STYLE100_ACTIONS
    assert len(index.actions) == 8 and len(index.files) == 12
    by_name = {f.name: (f.style, f.action) for f in index.files}
    assert by_name["Proud/Proud_ID.bvh"] == ("Proud", "idle")
    assert by_name["Angry/Angry_BW.bvh"] == ("Angry", "backward_walk")
    assert folder.style100_labels("Angry_TR2.bvh") == ("Angry", "transition")
    assert folder.style100_labels("Aeroplane_SR.bvh") == ("Aeroplane", "sidestep_run")
    assert folder.style100_labels("angry_01_000.bvh") is None
    assert folder.style100_labels("Angry_TR4.bvh") is None


def _bad_csv(root, rows, header="file,style,action"):
    _write_csv(root / "labels.csv", rows, header)
    return root


@pytest.mark.parametrize("change,pattern", [
    (lambda root: _bad_csv(root, CSV_ROWS + [("missing.bvh", "calm", "walk")]),
     r"labels.csv:6: unknown file 'missing.bvh'"),
    (lambda root: _bad_csv(root, [(n, s) for n, s, _ in CSV_ROWS], "file,style"),
     r"labels.csv:1: no column 'action'"),
    (lambda root: _bad_csv(root, CSV_ROWS[:-1] + [(CSV_ROWS[-1][0], "calm", "jump")]),
     r"neutral_13_000.bvh: is the only clip of action 'jump' \(so do run\)"),
    (lambda root: _bad_csv(root, CSV_ROWS[:-1]), r"neutral_13_000.bvh: has no row in .*labels.csv"),
    (lambda root: _bad_csv(root, CSV_ROWS + [CSV_ROWS[0]]), r"labels.csv:6: angry_01_000.bvh is labelled twice"),
    (lambda root: _bad_csv(root, [CSV_ROWS[0][:2] + ("",)] + CSV_ROWS[1:]), r"labels.csv:2: the action field is empty"),
])
def test_bad_labels_name_the_file_or_field(csv_folder, tmp_path, change, pattern):
    change(csv_folder)
    with pytest.raises(DataError, match=pattern):
        load(DataSpec(dataset="folder", data_dir=str(csv_folder)), tmp_path / "cache")


def test_other_names_without_labels_csv_are_refused(csv_folder, tmp_path):
    (csv_folder / "labels.csv").unlink()
    with pytest.raises(DataError, match=r"angry_01_000.bvh: the name does not follow the 100STYLE pattern.*"
                                        r"labels.csv"):
        folder.index_folder(csv_folder)


def test_a_file_that_does_not_map_and_a_joint_map(csv_folder, tmp_path):
    plain = load(DataSpec(dataset="folder", data_dir=str(csv_folder)), tmp_path / "cache")
    for name, _, _ in CSV_ROWS:
        motion = bvh.read(csv_folder / name)
        motion.names[motion.names.index("LeftUpLeg")] = "L_Thigh"
        bvh.write(csv_folder / name, motion)
    spec = DataSpec(dataset="folder", data_dir=str(csv_folder))
    with pytest.raises(DataError, match=r"angry_01_000.bvh: the skeleton cannot be mapped.*LeftUpLeg.*"
                                        r"--config.data.joint_map"):
        load(spec, tmp_path / "cache")
    joint_map = tmp_path / "map.json"
    joint_map.write_text(json.dumps({"LeftUpLeg": "L_Thigh"}))
    mapped = load(DataSpec(dataset="folder", data_dir=str(csv_folder), joint_map=str(joint_map)), tmp_path / "cache")
    np.testing.assert_allclose(mapped.clip_frames, plain.clip_frames, atol=1e-4)
    joint_map.write_text(json.dumps({"LeftUpLeg": "Nowhere"}))
    with pytest.raises(DataError, match=r"angry_01_000.bvh: the joint map leaves model joints unmapped"):
        load(DataSpec(dataset="folder", data_dir=str(csv_folder), joint_map=str(joint_map)), tmp_path / "cache")
    with pytest.raises(DataError, match=r"data.joint_map: .*none.json: no such joint-map file"):
        load(DataSpec(dataset="folder", data_dir=str(csv_folder), joint_map=str(tmp_path / "none.json")),
             tmp_path / "cache")


def test_clips_in_different_units_are_refused(csv_folder, tmp_path):
    bvh.write(csv_folder / "ref.bvh", bvh.select_frames(_reference(), slice(0, 100)))
    _write_csv(csv_folder / "labels.csv", CSV_ROWS + [("ref.bvh", "calm", "walk")])
    with pytest.raises(DataError, match=r"ref.bvh \(bone height 15\d\) and .* differ in body size"):
        load(DataSpec(dataset="folder", data_dir=str(csv_folder)), tmp_path / "cache")


def test_summary_command_on_a_folder(tmp_path, capsys):
    root = style100_folder(tmp_path / "100style")
    assert summary_main([str(root), "--cache-dir", str(tmp_path / "cache"), "--fps", "10", "--window", "8"]) == 0
    out = capsys.readouterr().out
    assert "dataset folder" in out and "12 clips" in out and "labels from 100STYLE file names" in out
    assert "forward_walk" in out and "Proud" in out
    assert "actions with no clips: forward_run, backward_run, sidestep_run, sidestep_walk, transition" in out
    (root / "labels.csv").write_text("file,style\n")
    assert summary_main([str(root), "--cache-dir", str(tmp_path / "cache")]) == 2
    assert "no column 'action'" in capsys.readouterr().err


def test_train_evaluate_and_generate_on_a_100style_folder(tmp_path):
    from jaxstyle import inference, transfer
    from jaxstyle.evaluation import report, runner
    from jaxstyle.training import train
    from jaxstyle.evaluation.config import eval_config
    from tiny import tiny_config

    root = style100_folder(tmp_path / "data", frames=240)
    config = tiny_config(tmp_path / "cache", **{"train.num_steps": 2, "train.checkpoint_every": 2,
                                                "train.eval_every": 2})
    config.dataset, config.data_dir = "folder", str(root)
    workdir = tmp_path / "run"
    train(config, workdir)
    info = json.loads((workdir / "dataset.json").read_text())
    assert info["actions"] == list(folder.STYLE100_ACTIONS) and info["styles"] == ["Angry", "Happy", "Old", "Proud"]
    frames = info["action_frames"]
    assert set(frames) <= set(info["actions"]) and all(1 <= f <= 8 for f in frames.values())
    run = inference.load_run(workdir)
    # The generator's action embedding has a row for each of the data's eight actions.
    assert run.params["generator"]["action_token"]["embedding"][...].shape == (8, 16)
    motion = transfer.generate(run, "idle", None, 2, 0)
    assert motion.shape == (2, 8, 21, 3) and np.isfinite(motion).all()
    with pytest.raises(transfer.TransferError, match="this run knows: forward_walk, backward_walk"):
        transfer.generate(run, "walk", None, 1, 0)
    cfg = eval_config()
    cfg.replications, cfg.transfer_contents, cfg.examples = 2, 8, 1
    cfg.gru.hidden, cfg.gru.steps, cfg.stgcn.steps, cfg.stgcn.width = 16, 5, 5, 0.125
    results = runner.evaluate(workdir, cfg, cache_dir=str(tmp_path / "cache"),
                              evaluators_dir=str(tmp_path / "evaluators"), progress=False)
    assert results["dataset"] == "folder" and results["actions"] == list(folder.STYLE100_ACTIONS)
    assert np.asarray(results["confusion"]["cra"]).shape == (8, 8)
    assert np.asarray(results["confusion"]["sra"]).shape == (4, 4)
    assert 0.0 <= results["transfer"]["model"]["sra"]["mean"] <= 1.0
    assert (workdir / "report.md").is_file()
    # What eval.py then does: the metrics.json just written is reused, and its tables print.
    again = runner.load_or_evaluate(workdir, cfg, cache_dir=str(tmp_path / "cache"),
                                    evaluators_dir=str(tmp_path / "nowhere"))
    assert again["transfer"]["model"]["sra"]["mean"] == results["transfer"]["model"]["sra"]["mean"]
    assert not (tmp_path / "nowhere").exists()  # reused: no evaluator was trained
    text = report.tables(again)
    assert "Table 1 - action-conditioned stylized generation" in text and "Table 2 - style transfer" in text

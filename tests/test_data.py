"""Xia file index, preprocessing, split, cache; the synthetic dataset; the summary command."""

import collections
import shutil

import numpy as np
import pytest

from jaxstyle import bvh, retarget, skeleton
from jaxstyle.data import DataError, DataSpec, features, load, preprocess, split, synthetic, xia
from jaxstyle.data.__main__ import main as summary_main
from jaxstyle.data.labels import ACTIONS, STYLES


# ----------------------------------------------------------------------------
# Names and the file index


@pytest.mark.parametrize("name,expected", [
    ("old_13_000.bvh", ("old", "run", 0)),
    ("angry_01_001.bvh", ("angry", "walk", 1)),
    ("neutral_12_000.bvh", ("neutral", "walk", 0)),
    ("sexy_16_002.bvh", ("sexy", "jump", 2)),
    ("proud_21_000.bvh", ("proud", "punch", 0)),
    ("childlike_22_000.bvh", ("childlike", "kick", 0)),
    ("depressed_28_004.bvh", ("depressed", "trans", 4)),
    ("/some/dir/strutting_24_000.bvh", ("strutting", "trans", 0)),
])
def test_parse_name(name, expected):
    assert xia.parse_name(name) == expected


@pytest.mark.parametrize("name,pattern", [
    ("01_01.bvh", "does not follow the Xia pattern"),
    ("happy_01_000.bvh", "unknown style 'happy'"),
    ("old_29_000.bvh", "content index 29 is outside 01-28"),
    ("old_1_000.bvh", "does not follow"),
])
def test_parse_name_errors_name_the_file_and_pattern(name, pattern):
    with pytest.raises(DataError, match=pattern) as info:
        xia.parse_name(name)
    assert name in str(info.value)


def test_index_files_errors(tmp_path):
    with pytest.raises(DataError, match="does not exist"):
        xia.index_files(tmp_path / "nothing")
    with pytest.raises(DataError, match="holds no .bvh files"):
        xia.index_files(tmp_path)
    with pytest.raises(DataError, match="no data folder given"):
        xia.index_files("")
    (tmp_path / "walk1.bvh").write_text("x")
    with pytest.raises(DataError, match="walk1.bvh.*<style>_<content:02d>_<take:03d>.bvh"):
        xia.index_files(tmp_path)


def test_labels_of_the_real_files(xia_dir):
    files = xia.index_files(xia_dir)
    assert len(files) == 48
    counts = collections.Counter((f.style, f.action) for f in files)
    for style in STYLES:
        assert counts[(style, "walk")] == 2
        for action in ("run", "jump", "punch", "kick"):
            assert counts[(style, action)] == 1


# ----------------------------------------------------------------------------
# Preprocessing functions


def test_resample_integer_ratio_takes_every_nth_frame():
    x = np.random.default_rng(0).normal(size=(120, 21, 3))
    np.testing.assert_array_equal(preprocess.resample(x, 120.0048, 30), x[::4])


def test_resample_non_integer_ratio_interpolates_linearly():
    t = np.arange(50) / 50.0
    x = np.broadcast_to((3 * t + 1)[:, None, None], (50, 2, 3))
    y = preprocess.resample(x, 50, 30)
    assert y.shape[0] == int(49 / 50 * 30) + 1
    np.testing.assert_allclose(y[:, 0, 0], 3 * np.arange(y.shape[0]) / 30 + 1, atol=1e-12)


def test_canonical_placement_grounds_centres_and_turns_to_face_plus_z(xia_dir):
    pos = retarget.model_positions(bvh.read(xia_dir / "proud_01_000.bvh"))
    placed = preprocess.canonical_placement(pos).apply(pos)
    np.testing.assert_allclose(placed[0, skeleton.ROOT, [0, 2]], 0, atol=1e-9)
    assert abs(placed[:, list(skeleton.FOOT_JOINTS), 1].min()) < 1e-9
    assert abs(preprocess.facing_yaw(placed[0])) < 1e-9
    # A walk goes forward: +z after placement.
    assert placed[-1, skeleton.ROOT, 2] > 20
    # Rigid: bone lengths unchanged; undo restores the input.
    placement = preprocess.canonical_placement(pos)
    np.testing.assert_allclose(placement.undo(placement.apply(pos)), pos, atol=1e-9)
    for child, parent in skeleton.model_edges():
        np.testing.assert_allclose(np.linalg.norm(placed[:, child] - placed[:, parent], axis=-1),
                                   np.linalg.norm(pos[:, child] - pos[:, parent], axis=-1), atol=1e-9)


def test_windows_pad_short_clips_with_edge_frames_and_cover_the_tail():
    clip = np.random.default_rng(1).normal(size=(10, 21, 3))
    _, s, n = preprocess.window_table(np.array([10]), 32, 4)
    w = preprocess.cut_windows(clip, s, n, 32)
    assert w.shape == (1, 32, 21, 3) and n.tolist() == [10] and s.tolist() == [0]
    np.testing.assert_array_equal(w[0, :10], clip)
    np.testing.assert_array_equal(w[0, 10:], np.repeat(clip[-1:], 22, axis=0))
    long = np.random.default_rng(2).normal(size=(45, 21, 3))
    _, s, n = preprocess.window_table(np.array([45]), 32, 4)
    w = preprocess.cut_windows(long, s, n, 32)
    assert s.tolist() == [0, 4, 8, 12, 13] and (n == 32).all()
    np.testing.assert_array_equal(w[-1], long[13:])
    assert preprocess.length_mask(np.array([3, 32]), 32).sum(1).tolist() == [3, 32]


def test_per_window_placement_puts_each_window_at_the_origin():
    clip = np.random.default_rng(3).normal(size=(60, 21, 3)) + np.array([5.0, 10.0, 7.0])
    _, s, n = preprocess.window_table(np.array([60]), 32, 8)
    w = preprocess.place_windows(preprocess.cut_windows(clip, s, n, 32), *preprocess.window_placements(clip[s]))
    np.testing.assert_allclose(w[:, 0, skeleton.ROOT, [0, 2]], 0, atol=1e-9)
    for k in range(len(w)):
        assert abs(preprocess.facing_yaw(w[k, 0])) < 1e-9


# ----------------------------------------------------------------------------
# The split


def test_split_is_stratified_and_deterministic(xia_dir):
    files = xia.index_files(xia_dir)
    styles, actions = [f.style_id for f in files], [f.action_id for f in files]
    a = split.stratified_split(styles, actions, 0.15, seed=0)
    assert np.array_equal(a, split.stratified_split(styles, actions, 0.15, seed=0))
    assert not np.array_equal(a, split.stratified_split(styles, actions, 0.15, seed=1))
    assert 7 <= a.sum() <= 9
    for labels in (styles, actions):
        for label in set(labels):
            sel = np.asarray(labels) == label
            assert a[sel].any() and (~a[sel]).any(), f"label {label} is on one side only"
    val_styles = collections.Counter(np.asarray(styles)[a])
    assert set(val_styles.values()) == {1}  # about one clip per style


def test_split_keeps_groups_together():
    rng = np.random.default_rng(0)
    groups = np.repeat(np.arange(30), 8)
    styles = np.tile(np.arange(8), 30)
    actions = np.repeat(np.arange(30) % 6, 8)
    v = split.stratified_split(list(styles), list(actions), 0.15, 3, list(groups))
    for g in range(30):
        assert len(set(v[groups == g])) == 1
    assert all(v[actions == a].any() and (~v[actions == a]).any() for a in range(6))
    del rng


# ----------------------------------------------------------------------------
# The Xia dataset end to end


def test_xia_dataset_shapes_labels_split_and_cache(xia_dir, tmp_path):
    spec = DataSpec(dataset="xia", data_dir=str(xia_dir))
    ds = load(spec, tmp_path)
    assert not ds.cache_hit
    n = ds.num_windows
    assert ds.windows.shape == (n, 32, 21, 3) and ds.mask.shape == (n, 32)
    np.testing.assert_array_equal(ds.mask.sum(1), ds.lengths)
    assert len(ds.clip_names) == 48
    for w in range(0, n, 7):
        style, action, _ = xia.parse_name(ds.clip_names[ds.window_clip[w]])
        assert STYLES[ds.style[w]] == style and ACTIONS[ds.action[w]] == action
    # No clip has windows on both sides; every style and every present action is on both sides.
    assert set(ds.window_clip[ds.train_indices]).isdisjoint(ds.window_clip[ds.val_indices])
    for labels in (ds.clip_style, ds.clip_action):
        for label in set(labels):
            assert ds.clip_is_val[labels == label].any() and (~ds.clip_is_val[labels == label]).any()
    assert (ds.clip_action == ACTIONS.index("trans")).sum() == 0
    # Standardised training frames have zero mean and unit spread per joint and axis.
    z = ds.normalize(ds.windows[ds.train_indices])[ds.mask[ds.train_indices]]
    np.testing.assert_allclose(z.mean(0), 0, atol=1e-3)
    np.testing.assert_allclose(z.std(0), 1, atol=1e-3)
    # The split is written next to the cache.
    assert (ds.entry / "train.txt").read_text().split() == ds.train_files
    assert (ds.entry / "val.txt").read_text().split() == ds.val_files
    # Second call: a hit with identical arrays; a changed setting: a miss.
    again = load(spec, tmp_path)
    assert again.cache_hit and again.key == ds.key
    np.testing.assert_array_equal(again.windows, ds.windows)
    changed = load(DataSpec(dataset="xia", data_dir=str(xia_dir), stride=8), tmp_path)
    assert not changed.cache_hit and changed.key != ds.key and changed.num_windows < n


def test_cache_misses_when_a_file_changes(xia_dir, tmp_path):
    data = tmp_path / "xia"
    data.mkdir()
    for f in sorted(xia_dir.glob("*.bvh"))[:12]:
        shutil.copy(f, data / f.name)
    spec = DataSpec(dataset="xia", data_dir=str(data))
    first = load(spec, tmp_path / "cache")
    m = bvh.read(data / "angry_01_000.bvh")
    m.values[:, 0] += 1.0
    bvh.write(data / "angry_01_000.bvh", m)
    second = load(spec, tmp_path / "cache")
    assert not second.cache_hit and second.key != first.key


def test_bad_settings_are_rejected():
    with pytest.raises(DataError, match="unknown dataset 'xai'"):
        DataSpec(dataset="xai")
    with pytest.raises(DataError, match="data.window must be >= 2"):
        DataSpec(window=1)
    with pytest.raises(DataError, match=r"dataset.json: data.representation='velocity' .*no longer has"):
        DataSpec.from_saved({"dataset": "xia", "representation": "velocity"}, "dataset.json")
    assert DataSpec.from_saved({"dataset": "xia", "placement": "window", "floor": True}) == DataSpec()


# ----------------------------------------------------------------------------
# The synthetic dataset


@pytest.fixture(scope="module")
def small_synthetic(tmp_path_factory):
    return load(DataSpec(dataset="synthetic", synthetic_contents=2), tmp_path_factory.mktemp("cache"))


def test_synthetic_dataset_covers_every_action_and_style(small_synthetic):
    ds = small_synthetic
    assert len(ds.clip_names) == 2 * len(ACTIONS) * len(STYLES)
    assert set(ds.style) == set(range(8)) and set(ds.action) == set(range(6))
    assert all(name.startswith("synthetic_") for name in ds.clip_names)
    assert ds.windows.shape[1:] == (32, 21, 3)
    # Groups (contents) are never split across train and validation.
    for g in set(ds.clip_group):
        assert len(set(ds.clip_is_val[ds.clip_group == g])) == 1


def test_synthetic_ground_truth_pairs_are_frame_aligned_and_differ_by_style(small_synthetic):
    ds = small_synthetic
    group = ds.clip_group[0]
    members = np.flatnonzero(ds.clip_group == group)
    assert len(members) == 8 and len(set(ds.clip_style[members])) == 8
    lengths = {ds.clip(c).shape[0] for c in members}
    assert len(lengths) == 1
    a, b = ds.clip(members[0]), ds.clip(members[1])
    assert np.abs(a - b).mean() > 0.1


def test_synthetic_generation_is_deterministic_and_well_formed(tmp_path):
    c = synthetic.sample_content("walk", 5)
    m1, m2 = synthetic.render(c, "old", 0.8), synthetic.render(c, "old", 0.8)
    np.testing.assert_array_equal(m1.values, m2.values)
    assert tuple(m1.names) == skeleton.SOURCE_NAMES
    bvh.write(tmp_path / "s.bvh", m1)
    back = bvh.read(tmp_path / "s.bvh")
    np.testing.assert_allclose(bvh.world_positions(back), bvh.world_positions(m1), atol=1e-3)
    pos = retarget.model_positions(m1)
    # Feet on the ground, head above the hips, a walk moves.
    assert abs(pos[:, list(skeleton.FOOT_JOINTS), 1].min()) < 0.05
    assert (pos[:, skeleton.HEAD, 1] > pos[:, skeleton.ROOT, 1]).all()
    assert np.linalg.norm(pos[-1, 0, [0, 2]] - pos[0, 0, [0, 2]]) > 10
    # Bone lengths are constant (FK of a rigid skeleton).
    for child, parent in skeleton.model_edges():
        length = np.linalg.norm(pos[:, child] - pos[:, parent], axis=-1)
        assert length.std() < 1e-6 * max(length.mean(), 1)


@pytest.mark.parametrize("action", ["walk", "run", "trans"])
def test_synthetic_gaits_travel_where_they_face_on_planted_feet(action):
    """The stance foot (the lower one) stays still on the ground, and the path follows the facing
    whatever the heading (a generator that turned the steps twice sent walks off at their heading's angle)."""
    for seed in (3, 7):
        c = synthetic.sample_content(action, seed)
        pos = bvh.world_positions(synthetic.render(c, "old", 0.9))
        j = synthetic.J
        low = {s: np.minimum(pos[:, j[f"{s}Foot"], 1], pos[:, j[f"{s}ToeBase"], 1]) for s in ("Left", "Right")}
        left = low["Left"] <= low["Right"]
        ankle = np.where(left[:, None], pos[:, j["LeftFoot"], ::2], pos[:, j["RightFoot"], ::2])
        grounded = np.minimum(low["Left"], low["Right"]) < 0.2
        held = (left[1:] == left[:-1]) & grounded[1:] & grounded[:-1]
        assert held.sum() > 10
        slide = np.linalg.norm(np.diff(ankle, axis=0), axis=-1)[held]
        root_step = np.linalg.norm(np.diff(pos[:, 0, ::2], axis=0), axis=-1).mean()
        assert slide.max() < 1e-3 * root_step
        across = pos[:, j["LeftArm"]] - pos[:, j["RightArm"]] + pos[:, j["LeftUpLeg"]] - pos[:, j["RightUpLeg"]]
        facing = np.angle(np.exp(1j * np.arctan2(-across[:, 2], across[:, 0])).mean())
        travel = pos[-1, 0, ::2] - pos[0, 0, ::2]
        off = np.degrees(np.angle(np.exp(1j * (np.arctan2(travel[0], travel[1]) - facing))))
        assert abs(off) < (15 if action == "run" else 5), (action, seed, off)


@pytest.mark.parametrize("action", ["run", "walk", "jump"])
def test_synthetic_motion_turns_with_the_heading_flight_included(action):
    """A content rendered at another heading is the same motion turned about y (about its start), so where a run
    flies does not depend on the heading (version 2 set the flight's pace along the world's z axis)."""
    import dataclasses
    assert synthetic.VERSION == 3
    base = synthetic.sample_content(action, 4)
    shapes = []
    for heading in (0.0, 1.1, -2.5, 3.0):
        c = dataclasses.replace(base, heading=heading)
        pos = bvh.world_positions(synthetic.render(c, "neutral", 1.0))
        pos[..., 0] -= c.start[0]
        pos[..., 2] -= c.start[1]
        cos, sin = np.cos(-heading), np.sin(-heading)  # turn back by the heading
        x, z = pos[..., 0].copy(), pos[..., 2].copy()
        pos[..., 0], pos[..., 2] = cos * x + sin * z, -sin * x + cos * z
        shapes.append(pos)
    for other in shapes[1:]:
        np.testing.assert_allclose(other, shapes[0], atol=1e-9)
    if action == "run":  # and the flight goes along the facing (+z before the heading)
        j = synthetic.J
        feet = shapes[0][:, [j["LeftFoot"], j["LeftToeBase"], j["RightFoot"], j["RightToeBase"]], 1].min(axis=1)
        airborne = (feet[1:] > feet.min() + 0.3) & (feet[:-1] > feet.min() + 0.3)
        assert airborne.sum() > 3
        flight = np.diff(shapes[0][:, 0, ::2], axis=0)[airborne].sum(axis=0)
        assert abs(np.degrees(np.arctan2(flight[0], flight[1]))) < 3 and flight[1] > 0


def test_synthetic_classes_are_not_separable_by_one_number(small_synthetic):
    ds = small_synthetic
    tr, va = ds.train_indices, ds.val_indices
    for labels, chance in ((ds.style, 1 / 8), (ds.action, 1 / 6)):
        acc = features.separability(ds.windows, ds.mask, labels, tr, va)
        single = max(v for k, v in acc.items() if k != "all")
        assert single < 0.75, acc  # far from separable: 1.0 would be a one-number classifier
        assert acc["all"] > 2 * chance, acc


# ----------------------------------------------------------------------------
# The summary command


def test_summary_command(xia_dir, tmp_path, capsys):
    assert summary_main([str(xia_dir), "--cache-dir", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "48 clips" in out and "angry" in out and "actions with no clips: trans" in out
    assert "train 40 clips" in out and "validation 8 clips" in out
    assert summary_main([str(tmp_path / "none"), "--cache-dir", str(tmp_path)]) == 2
    assert "does not exist" in capsys.readouterr().err


# ----------------------------------------------------------------------------
# Windows cut on the fly, the memory-mapped cache, streamed statistics


def test_windows_are_cut_on_the_fly_as_each_window_was_placed(small_synthetic):
    ds = small_synthetic
    for w in (0, 1, ds.num_windows // 2, ds.num_windows - 1):
        clip = ds.clip(ds.window_clip[w])
        piece, length = preprocess.cut_window(clip, int(ds.window_start[w]), ds.spec.window)
        expected = preprocess.canonical_placement(piece[:length], floor=False).apply(piece).astype(np.float32)
        np.testing.assert_array_equal(ds.windows[w], expected)
        assert length == ds.lengths[w]
    idx = np.array([5, 0, 5, ds.num_windows - 1])
    batch = ds.windows[idx]
    assert batch.shape == (4, 32, 21, 3) and batch.dtype == np.float32
    np.testing.assert_array_equal(batch[0], batch[2])
    np.testing.assert_array_equal(ds.windows[-1], batch[3])
    np.testing.assert_array_equal(ds.windows[3:9:2], ds.windows[[3, 5, 7]])
    np.testing.assert_array_equal(ds.windows[idx, :4, 0], batch[:, :4, 0])
    np.testing.assert_array_equal(ds.windows[ds.style == 2], ds.windows[np.flatnonzero(ds.style == 2)])
    np.testing.assert_array_equal(ds.motion(idx), ds.normalize(batch))
    assert np.asarray(ds.windows).shape == ds.windows.shape


def test_cache_keeps_the_clip_frames_memory_mapped_and_replaces_old_entries(tmp_path):
    spec = DataSpec(dataset="synthetic", synthetic_contents=1, fps=10.0, window=8)
    first = load(spec, tmp_path)
    assert not first.clip_frames.flags.writeable and (first.entry / "clip_frames.npy").is_file()
    # An entry written by an earlier version (every window in data.npz) is rebuilt in place.
    (first.entry / "arrays.npz").unlink()
    (first.entry / "data.npz").write_bytes(b"old")
    again = load(spec, tmp_path)
    assert not again.cache_hit and again.key == first.key and not (again.entry / "data.npz").exists()
    np.testing.assert_array_equal(again.clip_frames, first.clip_frames)
    np.testing.assert_array_equal(np.asarray(again.windows), np.asarray(first.windows))


def test_streamed_standardization_equals_numpy_on_the_concatenation():
    rng = np.random.default_rng(4)
    frames = (rng.normal(size=(3001, 21, 3)) * 7 + 2).astype(np.float32)
    cuts = [0, 1, 700, 701, 2999, 3001]
    mean, std = preprocess.streamed_standardization(
        lambda: (frames[a:b] for a, b in zip(cuts[:-1], cuts[1:])))
    np.testing.assert_array_equal(mean, frames.mean(axis=0))
    np.testing.assert_array_equal(std, np.maximum(frames.std(axis=0), 1e-3))


def test_representation_round_trips_on_numpy_and_jax():
    import jax.numpy as jnp

    rng = np.random.default_rng(3)
    positions = rng.normal(size=(2, 7, 5, 3))
    values = preprocess.to_representation(positions)
    np.testing.assert_allclose(values[..., 0, :], positions[..., 0, :])  # the root where it is
    np.testing.assert_allclose(values[..., 1:, :], positions[..., 1:, :] - positions[..., :1, :])
    np.testing.assert_allclose(preprocess.from_representation(values), positions, atol=1e-12)
    jax_values = preprocess.to_representation(jnp.asarray(positions, jnp.float32))
    np.testing.assert_allclose(np.asarray(jax_values), values, atol=1e-5)

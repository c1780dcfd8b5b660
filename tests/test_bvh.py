"""BVH reading and writing: real files, every layout a well-formed file may use, every malformed case."""

import numpy as np
import pytest

from jaxstyle import bvh
from conftest import DATA, all_real_bvh
from reference_fk import world_positions as reference_positions

REAL = all_real_bvh()


def _needs_real():
    if not REAL:
        pytest.skip(f"real BVH files are absent ({DATA} does not exist)")


# ----------------------------------------------------------------------------
# Real files


@pytest.mark.parametrize("path", REAL, ids=[p.parent.name + "/" + p.name for p in REAL])
def test_real_file_parses_and_fk_matches_independent_numpy_fk(path):
    m = bvh.read(path)
    assert m.num_joints == len(m.names) == len(m.parents) == m.offsets.shape[0]
    assert m.values.shape == (m.num_frames, sum(len(c) for c in m.channels))
    got = bvh.world_positions(m)
    want = reference_positions(m.names, m.parents, m.offsets, m.channels, m.values)
    scale = np.abs(want).max()
    np.testing.assert_allclose(got, want, rtol=1e-4, atol=1e-4 * scale)


@pytest.mark.parametrize("path", REAL, ids=[p.parent.name + "/" + p.name for p in REAL])
def test_real_file_round_trips(path, tmp_path):
    m = bvh.read(path)
    out = tmp_path / "out.bvh"
    bvh.write(out, m)
    back = bvh.read(out)
    assert back.names == m.names
    np.testing.assert_array_equal(back.parents, m.parents)
    assert back.channels == m.channels
    np.testing.assert_allclose(back.offsets, m.offsets, atol=1e-6)
    np.testing.assert_allclose(back.values, m.values, atol=1e-6)
    assert abs(back.frame_time - m.frame_time) < 1e-9
    assert len(back.end_sites) == len(m.end_sites)
    for (pa, oa), (pb, ob) in zip(back.end_sites, m.end_sites):
        assert pa == pb
        np.testing.assert_allclose(oa, ob, atol=1e-6)


def test_xia_skeleton_is_the_cmu_31_joint_source():
    _needs_real()
    from jaxstyle import skeleton
    m = bvh.read(DATA / "xia" / "angry_13_000.bvh")
    assert tuple(m.names) == skeleton.SOURCE_NAMES
    assert m.parents_tuple == skeleton.SOURCE_PARENTS
    assert abs(m.fps - 120) < 0.01


def test_other_skeleton_100style():
    _needs_real()
    m = bvh.read(DATA / "100style" / "angry_reference.bvh")
    assert m.num_joints == 23
    assert abs(m.fps - 60) < 0.01
    assert m.names[0] == "Hips"


# ----------------------------------------------------------------------------
# Well-formed layouts


def make_bvh(rot_order="ZYX", pos_order="XYZ", six_channel_child=False, frames=4, newline="\n",
             indent="\t", seed=0, frame_time="0.033333"):
    """A small 4-joint BVH text and the values it holds."""
    rng = np.random.default_rng(seed)
    rot = [f"{a}rotation" for a in rot_order]
    pos = [f"{a}position" for a in pos_order]
    root_channels = pos + rot
    child_channels = (pos + rot) if six_channel_child else rot
    counts = [6, len(child_channels), 3, 3]
    values = rng.uniform(-90, 90, (frames, sum(counts))).round(6)
    i = indent
    lines = [
        "HIERARCHY", "ROOT Hips", "{", f"{i}OFFSET 0.0 1.0 0.0",
        f"{i}CHANNELS 6 " + " ".join(root_channels),
        f"{i}JOINT Spine", f"{i}{{", f"{i}{i}OFFSET 0.5 2.0 -0.25",
        f"{i}{i}CHANNELS {len(child_channels)} " + " ".join(child_channels),
        f"{i}{i}JOINT Head", f"{i}{i}{{", f"{i}{i}{i}OFFSET 0 1.5 0",
        f"{i}{i}{i}CHANNELS 3 " + " ".join(rot),
        f"{i}{i}{i}End Site", f"{i}{i}{i}{{", f"{i}{i}{i}{i}OFFSET 0 0.7 0", f"{i}{i}{i}}}",
        f"{i}{i}}}", f"{i}}}",
        f"{i}JOINT Leg", f"{i}{{", f"{i}{i}OFFSET 1 -3 0", f"{i}{i}CHANNELS 3 " + " ".join(rot),
        f"{i}{i}End Site", f"{i}{i}{{", f"{i}{i}{i}OFFSET 0 -3 0.5", f"{i}{i}}}", f"{i}}}",
        "}", "MOTION", f"Frames: {frames}", f"Frame Time: {frame_time}",
    ]
    lines += [" ".join(f"{v:.6f}" for v in row) for row in values]
    return newline.join(lines) + newline, values


ORDERS = ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"]


@pytest.mark.parametrize("rot_order", ORDERS)
@pytest.mark.parametrize("pos_order", ["XYZ", "ZXY"])
def test_every_channel_order_matches_reference_fk(tmp_path, rot_order, pos_order):
    text, values = make_bvh(rot_order, pos_order, six_channel_child=True)
    path = tmp_path / "a.bvh"
    path.write_text(text)
    m = bvh.read(path)
    np.testing.assert_allclose(m.values, values)
    want = reference_positions(m.names, m.parents, m.offsets, m.channels, m.values)
    np.testing.assert_allclose(bvh.world_positions(m), want, atol=1e-9)
    bvh.write(tmp_path / "b.bvh", m)
    np.testing.assert_allclose(bvh.read(tmp_path / "b.bvh").values, values, atol=1e-6)


def test_six_channel_joint_uses_its_position_channels(tmp_path):
    text, values = make_bvh("ZYX", "XYZ", six_channel_child=True)
    path = tmp_path / "a.bvh"
    path.write_text(text)
    m = bvh.read(path)
    np.testing.assert_allclose(m.local_positions[:, 1], values[:, 6:9])
    np.testing.assert_allclose(m.local_positions[:, 2], np.broadcast_to([0, 1.5, 0], (4, 3)))


@pytest.mark.parametrize("newline,indent", [("\r\n", "\t"), ("\n", "  "), ("\r\n", " \t ")])
def test_crlf_tabs_and_spaces(tmp_path, newline, indent):
    text, values = make_bvh(newline=newline, indent=indent)
    path = tmp_path / "a.bvh"
    path.write_bytes(text.encode())
    m = bvh.read(path)
    assert m.names == ["Hips", "Spine", "Head", "Leg"]
    assert m.parents.tolist() == [-1, 0, 1, 0]
    assert len(m.end_sites) == 2
    np.testing.assert_allclose(m.values, values)


def test_braces_on_the_joint_line_and_blank_lines(tmp_path):
    text, values = make_bvh()
    text = text.replace("JOINT Spine\n\t{", "JOINT Spine {").replace("MOTION\n", "MOTION\n\n")
    lines = text.split("\n")
    lines.insert(len(lines) - 3, "")  # a blank line between frames
    path = tmp_path / "a.bvh"
    path.write_text("\n".join(lines))
    m = bvh.read(path)
    assert m.names == ["Hips", "Spine", "Head", "Leg"]
    np.testing.assert_allclose(m.values, values)


@pytest.mark.parametrize("frame_time,fps", [("0.008333", 120.0048), ("0.016667", 59.9988), ("0.1", 10.0)])
def test_any_frame_rate(tmp_path, frame_time, fps):
    text, _ = make_bvh(frame_time=frame_time)
    path = tmp_path / "a.bvh"
    path.write_text(text)
    assert abs(bvh.read(path).fps - fps) < 1e-3


def test_with_animation_round_trips_rotations(tmp_path):
    text, _ = make_bvh("YXZ", six_channel_child=False, frames=6)
    path = tmp_path / "a.bvh"
    path.write_text(text)
    m = bvh.read(path)
    again = m.with_animation(m.rotations, m.local_positions[:, 0])
    np.testing.assert_allclose(bvh.world_positions(again), bvh.world_positions(m), atol=1e-9)
    bvh.write(tmp_path / "b.bvh", again)
    np.testing.assert_allclose(bvh.world_positions(bvh.read(tmp_path / "b.bvh")),
                               bvh.world_positions(m), atol=1e-4)


# ----------------------------------------------------------------------------
# Malformed input: one case each, each naming the file and the line.


def _write(tmp_path, text):
    path = tmp_path / "bad.bvh"
    path.write_text(text)
    return path


def _expect(tmp_path, text, line, pattern):
    path = _write(tmp_path, text)
    with pytest.raises(bvh.BVHError, match=pattern) as info:
        bvh.read(path)
    message = str(info.value)
    assert message.startswith(f"{path}:{line}:"), message
    assert isinstance(info.value, ValueError)


def _lines(text):
    return text.split("\n")


def _line_of(text, needle, nth=0):
    hits = [i + 1 for i, line in enumerate(_lines(text)) if needle in line]
    return hits[nth]


def test_truncated_in_the_hierarchy(tmp_path):
    text, _ = make_bvh()
    cut = "\n".join(_lines(text)[:14])
    _expect(tmp_path, cut, 14, "truncated")


def test_truncated_in_the_motion_data(tmp_path):
    text, _ = make_bvh()
    lines = _lines(text)
    cut = "\n".join(lines[:-3]) + "\n"  # drop the last two frames
    _expect(tmp_path, cut, len(lines) - 3, "holds 2 frame lines.*truncated")


def test_truncated_mid_line(tmp_path):
    text, _ = make_bvh()
    cut = text[: text.rstrip().rfind(" ")]
    _expect(tmp_path, cut, len(_lines(text)) - 1, "frame 4 has 14 values, too few")


def test_missing_motion(tmp_path):
    text, _ = make_bvh()
    _expect(tmp_path, text.replace("MOTION\n", ""), _line_of(text, "Frames:") - 1, "MOTION line is missing")
    hierarchy_only = text.split("MOTION")[0]
    _expect(tmp_path, hierarchy_only, len(_lines(hierarchy_only)), "no MOTION section")


def test_too_few_values_on_a_motion_line(tmp_path):
    text, _ = make_bvh()
    lines = _lines(text)
    n = _line_of(text, "Frame Time") + 2
    lines[n - 1] = " ".join(lines[n - 1].split()[:-1])
    _expect(tmp_path, "\n".join(lines), n, "frame 2 has 14 values, too few.*15 channels")


def test_too_many_values_on_a_motion_line(tmp_path):
    text, _ = make_bvh()
    lines = _lines(text)
    n = _line_of(text, "Frame Time") + 1
    lines[n - 1] += " 1.0"
    _expect(tmp_path, "\n".join(lines), n, "frame 1 has 16 values, too many")


def test_non_numeric_value(tmp_path):
    text, _ = make_bvh()
    lines = _lines(text)
    n = _line_of(text, "Frame Time") + 3
    parts = lines[n - 1].split()
    parts[4] = "1.2.3"
    lines[n - 1] = " ".join(parts)
    _expect(tmp_path, "\n".join(lines), n, "frame 3 value 5 is '1.2.3', which is not a number")


@pytest.mark.parametrize("bad", ["nan", "inf", "-Infinity"])
def test_nan_or_inf_value(tmp_path, bad):
    text, _ = make_bvh()
    lines = _lines(text)
    n = _line_of(text, "Frame Time") + 2
    parts = lines[n - 1].split()
    parts[7] = bad
    lines[n - 1] = " ".join(parts)
    _expect(tmp_path, "\n".join(lines), n, "frame 2 holds .*inf|frame 2 holds nan")


def test_unbalanced_braces_missing_close(tmp_path):
    text, _ = make_bvh()
    lines = _lines(text)
    n = _line_of(text, "MOTION")
    del lines[n - 2]  # the root's closing brace
    _expect(tmp_path, "\n".join(lines), n - 1, "unbalanced braces")


def test_unbalanced_braces_extra_close(tmp_path):
    text, _ = make_bvh()
    lines = _lines(text)
    n = _line_of(text, "MOTION")
    lines.insert(n - 1, "}")
    _expect(tmp_path, "\n".join(lines), n, "unbalanced braces: '}' without a matching '{'")


def test_frames_count_larger_than_data(tmp_path):
    text, _ = make_bvh()
    _expect(tmp_path, text.replace("Frames: 4", "Frames: 7"), len(_lines(text)) - 1,
            "'Frames: 7' but the file holds 4 frame lines")


def test_frames_count_smaller_than_data(tmp_path):
    text, _ = make_bvh()
    n = _line_of(text, "Frame Time") + 3
    _expect(tmp_path, text.replace("Frames: 4", "Frames: 2"), n,
            "more motion lines than 'Frames: 2' declares")


def test_unknown_channel_name(tmp_path):
    text, _ = make_bvh()
    n = _line_of(text, "CHANNELS", nth=1)
    _expect(tmp_path, text.replace("CHANNELS 3 Zrotation Yrotation Xrotation",
                                   "CHANNELS 3 Zrotation Yrot Xrotation", 1), n,
            "unknown channel 'Yrot' of joint 'Spine'")


def test_channel_count_larger_than_names(tmp_path):
    text, _ = make_bvh()
    n = _line_of(text, "JOINT Head")
    _expect(tmp_path, text.replace("CHANNELS 3 Zrotation Yrotation Xrotation",
                                   "CHANNELS 4 Zrotation Yrotation Xrotation", 1), n,
            "unknown channel 'JOINT'.*CHANNELS count is wrong")


def test_a_second_channels_line_in_a_joint(tmp_path):
    # It used to replace the first one and still count both, so the frames were read with too many columns.
    text, _ = make_bvh()
    n = _line_of(text, "CHANNELS", nth=1)
    lines = _lines(text)
    lines.insert(n, lines[n - 1])
    _expect(tmp_path, "\n".join(lines), n + 1, "joint 'Spine' has a second CHANNELS line")


def test_bad_frame_time_and_offsets(tmp_path):
    text, _ = make_bvh()
    _expect(tmp_path, text.replace("Frame Time: 0.033333", "Frame Time: 0"),
            _line_of(text, "Frame Time"), "positive number")
    _expect(tmp_path, text.replace("OFFSET 0.5 2.0 -0.25", "OFFSET 0.5 two -0.25"),
            _line_of(text, "OFFSET 0.5"), "OFFSET of joint 'Spine' must be a number, got 'two'")


def test_empty_and_missing_files(tmp_path):
    _expect(tmp_path, "", 1, "empty")
    with pytest.raises(bvh.BVHError, match="no such file"):
        bvh.read(tmp_path / "nothing.bvh")
    with pytest.raises(bvh.BVHError, match="is a directory"):
        bvh.read(tmp_path)


def test_failed_write_keeps_the_existing_file(tmp_path):
    text, _ = make_bvh()
    m = bvh.parse(text)
    out = tmp_path / "out.bvh"
    bvh.write(out, m)
    before = out.read_bytes()
    bad = bvh.parse(text)
    bad.values = bad.values[:, :3]
    with pytest.raises(ValueError, match="declares 15 channels"):
        bvh.write(out, bad)
    bad.values = np.full((4, 15), np.nan)
    with pytest.raises(ValueError, match="NaN"):
        bvh.write(out, bad)
    assert out.read_bytes() == before
    assert list(tmp_path.iterdir()) == [out]  # no scratch file left behind


# ----------------------------------------------------------------------------
# Properties over random skeletons, channel layouts and frame counts (hypothesis)

from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

_AXES = ("X", "Y", "Z")


@st.composite
def _motions(draw):
    """A random Motion: a forest of up to 10 joints, any channel subset and order per joint, 0-5 frames."""
    joints = draw(st.integers(1, 10))
    parents, path = [-1], [0]  # in file (depth-first) order: a joint's parent is on the path to the last one
    for j in range(1, joints):
        depth = draw(st.integers(0, len(path)))  # 0: a new root
        parents.append(path[depth - 1] if depth else -1)
        path = path[:depth] + [j]
    channels = []
    for _ in range(joints):
        names = [f"{a}rotation" for a in _AXES] + [f"{a}position" for a in _AXES]
        chosen = draw(st.lists(st.sampled_from(names), unique=True, max_size=6))
        channels.append(tuple(chosen))
    seed = draw(st.integers(0, 2 ** 31 - 1))
    rng = np.random.default_rng(seed)
    frames = draw(st.integers(0, 5))
    leaves = [j for j in range(joints) if j not in parents[1:]]
    end_sites = [(j, rng.normal(size=3).round(3)) for j in leaves if draw(st.booleans())]
    return bvh.Motion(
        names=[f"joint_{j}" for j in range(joints)], parents=np.asarray(parents), offsets=rng.normal(size=(joints, 3)),
        channels=channels, end_sites=end_sites, frame_time=float(draw(st.sampled_from([1 / 120, 1 / 30, 0.1, 0.04]))),
        values=rng.uniform(-180, 180, (frames, sum(len(c) for c in channels))))


@settings(max_examples=40, deadline=None, derandomize=True)
@given(_motions())
def test_property_write_read_round_trip_and_fk(m):
    back = bvh.parse(bvh.to_text(m), "random.bvh")
    assert back.names == m.names and back.channels == m.channels
    np.testing.assert_array_equal(back.parents, m.parents)
    np.testing.assert_array_equal(back.offsets, m.offsets)  # offsets are written exactly
    assert back.frame_time == m.frame_time and back.num_frames == m.num_frames
    np.testing.assert_allclose(back.values, m.values, rtol=0, atol=5e-7)  # 6 decimals
    assert [p for p, _ in back.end_sites] == [p for p, _ in m.end_sites]
    for (_, a), (_, b) in zip(back.end_sites, m.end_sites):
        np.testing.assert_array_equal(a, b)
    want = reference_positions(back.names, back.parents, back.offsets, back.channels, back.values)
    np.testing.assert_allclose(bvh.world_positions(back), want, atol=1e-9 * np.abs(want).max(initial=1.0))


def test_joints_out_of_file_order_are_refused_on_writing():
    text, _ = make_bvh()
    m = bvh.parse(text)
    m.parents = np.asarray([-1, 0, 0, 1])  # Head (3) under Spine (1), listed after Leg (2)
    with pytest.raises(ValueError, match=r"not in depth-first order"):
        bvh.to_text(m)


def test_a_skeleton_without_channels_keeps_its_frame_count():
    text = "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\n}\nMOTION\nFrames: 3\nFrame Time: 0.1\n\n\n\n"
    m = bvh.parse(text)
    assert m.values.shape == (3, 0)
    assert bvh.parse(bvh.to_text(m)).num_frames == 3
    with pytest.raises(bvh.BVHError, match=r"<string>:10: motion values, but the hierarchy declares no channels"):
        bvh.parse(text.replace("0.1\n\n", "0.1\n\n1.0"))


def test_scale_bones_scales_each_named_subtree_and_the_root_path():
    path = DATA / "xia" / "neutral_01_000.bvh"
    if not path.is_file():
        pytest.skip(f"real data {path} is absent")
    motion = bvh.read(path)
    scaled = bvh.scale_bones(motion, {"LeftUpLeg": 2.0, "LeftForeArm": 0.5}, root_path=3.0)
    p, q = bvh.world_positions(motion), bvh.world_positions(scaled)
    i = motion.names.index
    for child, parent, factor in (("LeftFoot", "LeftLeg", 2.0), ("LeftUpLeg", "LHipJoint", 2.0),
                                  ("LeftHand", "LeftForeArm", 0.5), ("RightFoot", "RightLeg", 1.0),
                                  ("Spine1", "Spine", 1.0), ("LeftArm", "LeftShoulder", 1.0)):
        np.testing.assert_allclose(np.linalg.norm(q[:, i(child)] - q[:, i(parent)], axis=-1),
                                   factor * np.linalg.norm(p[:, i(child)] - p[:, i(parent)], axis=-1), rtol=1e-9)
    np.testing.assert_allclose(q[:, 0], 3.0 * p[:, 0], rtol=1e-9)
    np.testing.assert_array_equal(scaled.rotations, motion.rotations)
    with pytest.raises(bvh.BVHError, match="Tail are not joints"):
        bvh.scale_bones(motion, {"Tail": 2.0})

"""The HTML motion viewer: the page's data (fast, no browser) and the page in a real headless Chromium."""

import json
import pathlib
import re
import shutil
import subprocess

import numpy as np
import pytest
from conftest import DATA, data_dir
from PIL import Image

from jaxstyle import bvh, framing, retarget, skeleton, viewer
from jaxstyle.cli import main

_DATA_TAG = re.compile(r'<script id="motions" type="application/json">(.*?)</script>', re.S)


def _page_data(text: str) -> dict:
    """The motions a page carries, read back from its data tag."""
    found = _DATA_TAG.findall(text)
    assert len(found) == 1
    return json.loads(found[0])


def test_page_carries_the_positions_in_body_heights_to_within_the_quantum(xia_dir):
    path = xia_dir / "old_01_000.bvh"
    clip = viewer.load(path)
    motion = bvh.read(path)
    raw = bvh.world_positions(motion)
    size = retarget.bone_height(retarget.model_positions(motion))
    expected = raw / size
    expected -= [expected[0, 0, 0], expected[..., 1].min(), expected[0, 0, 2]]  # first root over 0, floor at 0
    data = _page_data(viewer.page([clip]))["clips"][0]
    assert data["frames"] == motion.num_frames and data["joints"] == motion.num_joints
    assert data["parents"] == list(motion.parents) and data["fps"] == pytest.approx(1 / motion.frame_time)
    np.testing.assert_allclose(viewer.decode(data), expected, atol=data["quantum"] / 2 + 1e-9)
    assert data["quantum"] <= 1e-3
    flags = np.zeros((data["frames"], data["joints"]), bool)
    for joint, start, stop in data["contacts"]:
        flags[start:stop, joint] = True
    np.testing.assert_array_equal(flags, clip.contacts)
    feet = {motion.names.index(n) for n in ("LeftFoot", "LeftToeBase", "RightFoot", "RightToeBase")}
    assert {j for j, _, _ in data["contacts"]} <= feet and flags.any()


def test_a_ten_second_clip_gives_a_page_under_a_megabyte(tmp_path):
    source = DATA / "cmu" / "01_01.bvh"
    if not source.is_file():
        pytest.skip(f"real clip {source} is absent (it lives beside the repository as ../shared/data)")
    motion = bvh.read(source)
    ten = bvh.select_frames(motion, slice(240, 240 + int(round(10 / motion.frame_time))))
    bvh.write(tmp_path / "ten.bvh", ten)
    out = tmp_path / "view.html"
    viewer.write_html([viewer.load(tmp_path / "ten.bvh")], out)
    assert ten.num_frames == 1200 and ten.num_joints == 31
    assert out.stat().st_size <= 1_000_000


def test_model_positions_and_unmapped_skeletons(tmp_path):
    positions = _model_walk()
    clip = viewer.model_clip("model", positions, fps=30.0)
    assert clip.parents == skeleton.MODEL_PARENTS and clip.contacts.shape == positions.shape[:2]
    assert clip.sides[skeleton.model_index("LeftArm")] == 1 and clip.sides[skeleton.model_index("RightLeg")] == 2
    frames = "\n".join(f"0 0 0 0 0 0 {20 * np.sin(t / 6):.3f} 0 0 0 0 0" for t in range(40))
    (tmp_path / "chain.bvh").write_text(
        "HIERARCHY\nROOT Base\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation "
        "Xrotation\n JOINT Middle\n {\n  OFFSET 0 10 0\n  CHANNELS 3 Zrotation Yrotation Xrotation\n"
        "  JOINT Tip\n  {\n   OFFSET 0 10 0\n   CHANNELS 3 Zrotation Yrotation Xrotation\n"
        "   End Site\n   {\n    OFFSET 0 5 0\n   }\n  }\n }\n}\n"
        f"MOTION\nFrames: 40\nFrame Time: 0.0333333\n{frames}\n")
    unmapped = viewer.load(tmp_path / "chain.bvh")
    assert unmapped.contacts is None and unmapped.head == 2  # the highest joint stands in for the head
    data = _page_data(viewer.page([clip, unmapped]))["clips"]
    assert data[1]["contacts"] is None and data[0]["contacts"] is not None
    assert data[1]["parents"] == [-1, 0, 1] and data[1]["frames"] == 40


def _model_walk() -> np.ndarray:
    """Model-joint positions [F, 21, 3] of a synthetic walk."""
    from jaxstyle.data import synthetic
    return retarget.model_positions(synthetic.render(synthetic.sample_content("walk", 0), "old", fps=30.0))


def test_joint_sides_by_name():
    assert [viewer.side(n) for n in ("LeftArm", "l_hip", "LThumb", "RHipJoint", "right_knee", "RightToe")] == [
        1, 1, 1, 2, 2, 2]
    assert [viewer.side(n) for n in ("Hips", "LowerBack", "Lumbar", "Head", "Root")] == [0] * 5


def test_names_cannot_break_out_of_the_page():
    name = "</script><script>alert(1)</script>"
    clip = viewer.model_clip(name, _model_walk(), fps=30.0)
    text = viewer.page([clip])
    assert "<script>alert(1)" not in text
    assert _page_data(text)["clips"][0]["name"] == name


@pytest.mark.parametrize("case, needle", [
    ("missing", "no such file"),
    ("suffix", "give a .bvh file or a .npy"),
    ("shape", "shape (5, 20, 3)"),
    ("nan", "not all finite"),
    ("junk", "not a readable .npy"),
    ("still", "the body has no size"),
    ("out", "ending in .html"),
])
def test_view_bad_input_is_one_message_and_no_page(case, needle, tmp_path, capsys):
    clip, out = tmp_path / "x.npy", tmp_path / "o" / "v.html"
    if case == "missing":
        clip = tmp_path / "nope.bvh"
    elif case == "suffix":
        clip = tmp_path / "x.txt"
        clip.write_text("hello")
    elif case == "shape":
        np.save(clip, np.zeros((5, 20, 3)))
    elif case == "nan":
        np.save(clip, np.full((5, 21, 3), np.nan))
    elif case == "junk":
        clip.write_text("not numpy")
    elif case == "still":
        np.save(clip, np.ones((5, 21, 3)))
    elif case == "out":
        np.save(clip, np.zeros((5, 21, 3)))
        out = tmp_path / "o" / "v.png"
    code = main(["view", str(clip), "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and needle in err and "Traceback" not in err, err
    assert len(err.strip().splitlines()) == 1 and err.startswith("error: ")
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())


def test_view_command_writes_one_page_of_bvh_and_npy(xia_dir, tmp_path, capsys):
    npy = tmp_path / "old.npy"
    np.save(npy, retarget.model_positions(bvh.read(xia_dir / "old_01_000.bvh")).astype(np.float32))
    out = tmp_path / "pages" / "v.html"
    assert main(["view", str(xia_dir / "neutral_01_000.bvh"), str(npy), "--out", str(out), "--fps", "120"]) == 0
    assert f"wrote {out}" in capsys.readouterr().out
    data = _page_data(out.read_text())
    assert [c["name"] for c in data["clips"]] == ["neutral_01_000.bvh", "old.npy"]
    assert [c["joints"] for c in data["clips"]] == [31, 21] and data["clips"][1]["fps"] == 120.0
    assert sorted(p.name for p in out.parent.iterdir()) == ["v.html"]  # nothing staged left behind


# -- the page in headless Chromium ---------------------------------------------------------------

WINDOW = (1200, 800)


@pytest.fixture(scope="module")
def chromium() -> str:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        found = shutil.which(name)
        if found:
            return found
    pytest.skip("no Chromium binary on PATH (Debian: apt-get install chromium); the browser tests need one")


def _open(chromium: str, page: pathlib.Path, fragment: str, png: pathlib.Path, profile: pathlib.Path) -> list[str]:
    """Screenshots `page#fragment` into `png`; the page's console lines (it writes none when all is well)."""
    done = subprocess.run(
        [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars", "--enable-logging=stderr",
         "--v=0", f"--user-data-dir={profile}", f"--window-size={WINDOW[0]},{WINDOW[1]}",
         "--force-device-scale-factor=1", f"--screenshot={png}", f"{page.as_uri()}#{fragment}"],
        capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and png.is_file(), done.stderr[-2000:]
    return [line for line in done.stderr.splitlines() if ":CONSOLE" in line]


def _body(png: pathlib.Path, colour, columns: slice) -> tuple[np.ndarray, int]:
    """The mask of pixels of a body's shades in the picture's `columns`, and the height of the canvas."""
    picture = np.asarray(Image.open(png).convert("RGB"), np.int32)
    rows = np.flatnonzero((np.abs(picture - framing.BACKGROUND).sum(-1) == 0).any(axis=1))  # the canvas's rows
    near = [np.abs(picture - s).sum(-1) <= 30 for s in framing.shades(colour)]
    mask = np.zeros(picture.shape[:2], bool)
    mask[rows[0]:rows[-1] + 1, columns] = np.logical_or.reduce(near)[rows[0]:rows[-1] + 1, columns]
    return mask, int(rows[-1] - rows[0] + 1)


@pytest.fixture(scope="module")
def page(tmp_path_factory) -> pathlib.Path:
    """A page of a real Xia clip on its own skeleton and another as model-joint positions, side by side."""
    xia_dir = data_dir("xia")
    old = retarget.model_positions(bvh.read(xia_dir / "old_01_000.bvh"))
    out = tmp_path_factory.mktemp("page") / "view.html"
    viewer.write_html([viewer.load(xia_dir / "neutral_01_000.bvh"), viewer.model_clip("old", old, 120.0)], out)
    return out


def test_the_body_fills_the_canvas_and_moves_between_frames(chromium, page, tmp_path):
    masks = []
    for frame in (20, 80):
        png = tmp_path / f"frame_{frame}.png"
        assert _open(chromium, page, f"frame={frame}&paused", png, tmp_path / "profile") == []
        for k, columns in enumerate((slice(0, WINDOW[0] // 2), slice(WINDOW[0] // 2, WINDOW[0]))):
            mask, canvas_height = _body(png, framing.COLOURS[k], columns)
            rows = np.flatnonzero(mask.any(axis=1))
            assert rows.size and (rows[-1] - rows[0] + 1) >= 0.5 * canvas_height, (frame, k, rows, canvas_height)
            if k == 0:
                masks.append(mask)
    changed = np.logical_xor(*masks).sum() / np.logical_or(*masks).sum()
    assert changed > 0.2, changed


@pytest.mark.parametrize("breakage", ["a script that throws", "data the page cannot parse"])
def test_the_console_check_sees_a_thrown_error(breakage, chromium, page, tmp_path):
    text = page.read_text()
    if breakage == "a script that throws":
        text = text.replace("</body>", "<script>null.deliberate();</script>\n</body>")
    else:
        text = text.replace('"framing":', '"framing"', 1)
    broken = tmp_path / "broken.html"
    broken.write_text(text)
    lines = _open(chromium, broken, "frame=20&paused", tmp_path / "broken.png", tmp_path / "profile")
    assert any("Uncaught" in line for line in lines), lines


def test_the_page_plays_overlaid_without_a_console_line(chromium, page, tmp_path):
    done = subprocess.run(
        [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--enable-logging=stderr", "--v=0",
         f"--user-data-dir={tmp_path / 'profile'}", f"--window-size={WINDOW[0]},{WINDOW[1]}",
         "--virtual-time-budget=1500", "--dump-dom", f"{page.as_uri()}#layout=overlay&azimuth=120&zoom=1.5"],
        capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    assert [line for line in done.stderr.splitlines() if ":CONSOLE" in line] == []
    frame = re.search(r'<output id="status"[^>]*data-frame="([0-9]+)"', done.stdout)
    assert frame and int(frame.group(1)) > 0, done.stdout[-500:]  # it played on from frame 0

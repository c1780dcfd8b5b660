"""Mutated real BVH files: every case parses, or raises BVHError; nothing else escapes.

The seeds are the real files of ../shared/data cut to a few frames (their own
layout, line endings and Frames count kept honest). Each case applies one to
three mutations: byte flips, dropped, duplicated or swapped lines, odd
numbers, lying counts, truncation, binary junk and deep nesting.
"""

import re

import numpy as np
import pytest

from conftest import DATA, all_real_bvh
from jaxstyle import bvh

CASES = 300
ODD_NUMBERS = ["nan", "inf", "-inf", "1e999", "-0", "0x1F", "1,5", "1.2.3", "", "--1", "1e-400", "+.5",
               "1_000", "9" * 400, "-", "e5", "1e", "0.0.", "\x00",
               "\u0669\u0663".encode().decode("latin-1")]  # Arabic-Indic digits, as UTF-8 bytes


def _seed_text(path, frames=3) -> str:
    """The file's own text up to its MOTION header and its first `frames` frames, Frames set to match."""
    text = path.read_bytes().decode("latin-1")
    newline = "\r\n" if "\r\n" in text else "\n"
    lines = text.split(newline)
    motion = next(i for i, line in enumerate(lines) if line.strip().upper() == "MOTION")
    data = [line for line in lines[motion + 3:] if line.strip()][:frames]
    head = lines[:motion + 1] + [f"Frames: {len(data)}", lines[motion + 2]]
    return newline.join(head + data) + newline


def _lines(text: str) -> tuple[list[str], str]:
    newline = "\r\n" if "\r\n" in text else "\n"
    return text.split(newline), newline


def _line_edit(text: str, rng: np.random.Generator) -> str:
    lines, newline = _lines(text)
    kind = rng.integers(3)
    i, j = rng.integers(len(lines), size=2)
    if kind == 0:
        del lines[i]
    elif kind == 1:
        lines.insert(i, lines[i])
    else:
        lines[i], lines[j] = lines[j], lines[i]
    return newline.join(lines)


def _odd_number(text: str, rng: np.random.Generator) -> str:
    spans = [m.span() for m in re.finditer(r"-?\d+(\.\d+)?(e-?\d+)?", text)]
    if not spans:
        return text
    start, end = spans[rng.integers(len(spans))]
    return text[:start] + ODD_NUMBERS[rng.integers(len(ODD_NUMBERS))] + text[end:]


def _lying_count(text: str, rng: np.random.Generator) -> str:
    lies = ["0", "-1", "1", "2", "4", "7", str(10 ** 12), "abc", "3.5", "-0"]
    lie = lies[rng.integers(len(lies))]
    if rng.integers(2):
        return re.sub(r"Frames:\s*\d+", f"Frames: {lie}", text, count=1)
    found = list(re.finditer(r"CHANNELS\s+(\d+)", text))
    if not found:
        return text
    m = found[rng.integers(len(found))]
    return text[:m.start(1)] + lie + text[m.end(1):]


def _deep_nesting(text: str, rng: np.random.Generator) -> str:
    """Thousands of nested joints after the root's OFFSET, their braces balanced or not."""
    depth = int(rng.integers(1200, 4000))
    lines, newline = _lines(text)
    at = next((i + 1 for i, line in enumerate(lines) if line.strip().upper().startswith("OFFSET")), 1)
    opening = [f"JOINT deep{k} {{ OFFSET 0 1 0" for k in range(depth)]
    closing = ["}"] * (depth - int(rng.integers(2)))  # sometimes one brace short
    return newline.join(lines[:at] + opening + closing + lines[at:])


def _byte_flips(text: str, rng: np.random.Generator) -> str:
    chars = list(text)
    for _ in range(int(rng.integers(1, 6))):
        chars[rng.integers(len(chars))] = chr(int(rng.integers(256)))
    return "".join(chars)


def _truncation(text: str, rng: np.random.Generator) -> str:
    return text[:int(rng.integers(len(text)))]


def _binary_junk(text: str, rng: np.random.Generator) -> str:
    at = int(rng.integers(len(text) + 1))
    junk = "".join(chr(int(b)) for b in rng.integers(0, 256, size=int(rng.integers(1, 64))))
    return text[:at] + junk + text[at:]


# Text is bytes decoded as latin-1 (one character per byte), so every mutation is a byte edit.
MUTATIONS = {"line edit": _line_edit, "odd number": _odd_number, "lying count": _lying_count,
             "byte flips": _byte_flips, "truncation": _truncation, "binary junk": _binary_junk,
             "deep nesting": _deep_nesting}
WEIGHTS = np.array([3, 2, 2, 1, 1, 1, 0.3]) / 10.3


def _mutate(text: str, rng: np.random.Generator) -> tuple[bytes, list[str]]:
    names = [str(n) for n in rng.choice(list(MUTATIONS), size=int(rng.integers(1, 4)), p=WEIGHTS)]
    for name in names:
        if len(text) > 1:
            text = MUTATIONS[name](text, rng)
    return text.encode("latin-1"), names


def _check_parsed(m: bvh.Motion, where: str) -> None:
    assert m.values.shape == (m.num_frames, sum(len(c) for c in m.channels)), where
    assert np.isfinite(m.values).all() and m.frame_time > 0, where
    back = bvh.parse(bvh.to_text(m))
    assert back.names == m.names and back.channels == m.channels, where
    np.testing.assert_allclose(back.values, m.values, atol=1e-6, err_msg=where)


def test_mutated_real_files_parse_or_raise_bvh_error():
    files = all_real_bvh()
    if not files:
        pytest.skip(f"real BVH files are absent ({DATA} does not exist)")
    seeds = [_seed_text(p) for p in files]
    rng = np.random.default_rng(20240613)
    outcomes = {"parsed": 0, "BVHError": 0}
    for case in range(CASES):
        k = int(rng.integers(len(seeds)))
        data, mutations = _mutate(seeds[k], rng)
        where = f"case {case}: {files[k].name} with {', '.join(mutations)}"
        try:
            motion = bvh.parse(data, f"case{case}.bvh")
        except bvh.BVHError as e:
            assert str(e).startswith(f"case{case}.bvh:"), (where, str(e))
            outcomes["BVHError"] += 1
            continue
        except Exception as e:  # noqa: BLE001 - the point of the test
            pytest.fail(f"{where}: {type(e).__name__}: {str(e)[:300]}")
        _check_parsed(motion, where)
        outcomes["parsed"] += 1
    # Both outcomes occur, so the mutations neither all break nor all miss the files.
    assert outcomes["parsed"] >= 5 and outcomes["BVHError"] > CASES // 2, outcomes


@pytest.mark.parametrize("balanced", [True, False])
def test_a_hierarchy_thousands_of_joints_deep(balanced):
    depth = 6000
    text = "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n"
    text += "".join(f"JOINT j{k}\n{{\nOFFSET 0 1 0\nCHANNELS 1 Xrotation\n" for k in range(depth))
    text += "}\n" * (depth + (1 if balanced else 0))
    text += "MOTION\nFrames: 2\nFrame Time: 0.1\n" + (" ".join(["5.0"] * (depth + 3)) + "\n") * 2
    if not balanced:
        with pytest.raises(bvh.BVHError, match=r"deep.bvh:\d+: MOTION begins .*unbalanced braces"):
            bvh.parse(text, "deep.bvh")
        return
    m = bvh.parse(text, "deep.bvh")
    assert m.num_joints == depth + 1 and m.parents[-1] == depth - 1
    back = bvh.parse(bvh.to_text(m))
    np.testing.assert_array_equal(back.parents, m.parents)
    np.testing.assert_allclose(back.values, m.values)

"""BVH files: read, write, world positions.

``read`` parses any well-formed BVH file: ROOT/JOINT/End Site in any layout of lines and whitespace (tabs, spaces,
CRLF or LF), any number of position and rotation channels per joint in any order, any frame rate; malformed input
raises ``BVHError``. ``write`` keeps the skeleton and channel layout, so that read -> write -> read gives the same
values to 1e-6.

Conventions: Euler angles are in degrees in the file; a joint's rotation channels, read left to right,
compose as R = R1 @ R2 @ R3 (intrinsic). A joint's position channels replace its OFFSET; FK is ``global_rot =
parent_rot * local_rot`` and ``global_pos = parent_pos + parent_rot * local_pos``.
"""

from __future__ import annotations

import dataclasses
import io
import math
import os
import re
import warnings
from typing import Sequence

import numpy as np

from jaxstyle import atomic, kinematics, quat

ROTATION_CHANNELS = ("Xrotation", "Yrotation", "Zrotation")
POSITION_CHANNELS = ("Xposition", "Yposition", "Zposition")
_CANONICAL = {c.lower(): c for c in ROTATION_CHANNELS + POSITION_CHANNELS}


class BVHError(ValueError):
    """A BVH file that cannot be read; the message names the file and the line."""


@dataclasses.dataclass
class Motion:
    """A skeleton and its animation as stored in a BVH file.

    Attributes:
      names: joint names in file order (End Sites excluded).
      parents: [J] int array, the parent of each joint, -1 for a root.
      offsets: [J, 3] bone offsets in file units.
      channels: per joint, its channel names in file order (e.g.
        ``("Xposition", ..., "Zrotation", "Yrotation", "Xrotation")``).
      end_sites: (joint index, [3] offset) for each End Site, in file order.
      frame_time: seconds per frame.
      values: [F, C] channel values in file order (degrees for rotations).
      channel_tokens: the channel names as spelled in the file (for writing).
    """

    names: list[str]
    parents: np.ndarray
    offsets: np.ndarray
    channels: list[tuple[str, ...]]
    end_sites: list[tuple[int, np.ndarray]]
    frame_time: float
    values: np.ndarray
    channel_tokens: list[tuple[str, ...]] | None = None

    @property
    def num_frames(self) -> int:
        return int(self.values.shape[0])

    @property
    def num_joints(self) -> int:
        return len(self.names)

    @property
    def fps(self) -> float:
        return 1.0 / self.frame_time

    @property
    def parents_tuple(self) -> tuple[int, ...]:
        return tuple(int(p) for p in self.parents)

    def channel_columns(self) -> list[np.ndarray]:
        """Per joint, the column indices of its channels in ``values``."""
        cols, start = [], 0
        for ch in self.channels:
            cols.append(np.arange(start, start + len(ch)))
            start += len(ch)
        return cols

    def _joint_channels(self) -> list[tuple[str, list[int], list[tuple[int, int]]]]:
        """Per joint: its rotation axes in file order (e.g. "zyx"), their columns, and (axis, column) of each
        position channel."""
        out = []
        for ch, cols in zip(self.channels, self.channel_columns()):
            rotations = [(name[0].lower(), int(c)) for name, c in zip(ch, cols) if name in ROTATION_CHANNELS]
            out.append(("".join(a for a, _ in rotations), [c for _, c in rotations],
                        [(POSITION_CHANNELS.index(name), int(c)) for name, c in zip(ch, cols)
                         if name in POSITION_CHANNELS]))
        return out

    @property
    def rotations(self) -> np.ndarray:
        """Local joint rotations as unit quaternions [F, J, 4] (wxyz, float64)."""
        return _channel_rotations(self)

    @property
    def local_positions(self) -> np.ndarray:
        """Local joint translations [F, J, 3]: offsets, or position channels where present."""
        pos = np.broadcast_to(self.offsets, (self.num_frames,) + self.offsets.shape).copy()
        for j, (_, _, position) in enumerate(self._joint_channels()):
            for axis, col in position:
                pos[:, j, axis] = self.values[:, col]
        return pos

    def with_animation(self, rotations: np.ndarray, root_positions: np.ndarray,
                       frame_time: float | None = None) -> "Motion":
        """A copy on the same skeleton animated by local rotations [F, J, 4] and root positions [F, 3].

        Joints with position channels other than the root keep their offsets as translations. Euler angles are
        unwrapped over time so that curves have no 360° jumps.
        """
        rotations = np.asarray(rotations, dtype=np.float64)
        root_positions = np.asarray(root_positions, dtype=np.float64)
        frames = rotations.shape[0]
        if rotations.shape != (frames, self.num_joints, 4):
            raise ValueError(
                f"rotations have shape {rotations.shape}, expected ({frames}, {self.num_joints}, 4)")
        if root_positions.shape != (frames, 3):
            raise ValueError(f"root_positions have shape {root_positions.shape}, expected ({frames}, 3)")
        values = np.zeros((frames, self.values.shape[1]))
        rotations = quat.unroll(quat.normalize(rotations), axis=0)
        for j, (order, rcols, position) in enumerate(self._joint_channels()):
            if len(order) == 3:
                values[:, rcols] = np.degrees(np.unwrap(quat.to_euler(rotations[:, j], order), axis=0))
            elif order:
                raise ValueError(
                    f"joint {self.names[j]!r} has {len(order)} rotation channels; "
                    "setting rotations needs 0 or 3")
            for axis, col in position:
                values[:, col] = root_positions[:, axis] if self.parents[j] < 0 else self.offsets[j, axis]
        return dataclasses.replace(
            self, values=values,
            frame_time=self.frame_time if frame_time is None else float(frame_time))


def _channel_rotations(motion: Motion) -> np.ndarray:
    frames, joints = motion.num_frames, motion.num_joints
    rot = np.zeros((frames, joints, 4))
    rot[..., 0] = 1.0
    groups: dict[str, list[tuple[int, list[int]]]] = {}
    for j, (order, rcols, _) in enumerate(motion._joint_channels()):
        if len(order) == 3:
            groups.setdefault(order, []).append((j, rcols))
            continue
        q = rot[:, j]
        for axis_name, c in zip(order, rcols):
            axis = np.zeros(3)
            axis["xyz".index(axis_name)] = 1.0
            q = quat.mul(q, quat.from_axis_angle(axis, np.radians(motion.values[:, c])))
        rot[:, j] = q
    for order, members in groups.items():
        idx = [j for j, _ in members]
        cols = np.array([c for _, c in members])  # [G, 3]
        euler = np.radians(motion.values[:, cols])  # [F, G, 3]
        rot[:, idx] = quat.from_euler(euler, order)
    return rot


def world_positions(motion: Motion) -> np.ndarray:
    """World positions [F, J, 3] of every joint of the file, in file units."""
    return kinematics.fk_positions(motion.rotations, motion.local_positions, motion.parents_tuple)


def world_transforms(motion: Motion) -> tuple[np.ndarray, np.ndarray]:
    """World rotations [F, J, 4] and positions [F, J, 3] of every joint."""
    return kinematics.fk(motion.rotations, motion.local_positions, motion.parents_tuple)


# ----------------------------------------------------------------------------
# Reading


class _Tokens:
    """Whitespace-separated tokens of the hierarchy part, with line numbers."""

    def __init__(self, path: str, lines: Sequence[str], motion_line: int | None):
        self.path = path
        self.motion_line = motion_line
        self.items: list[tuple[str, int]] = []
        for number, line in enumerate(lines, start=1):
            for token in line.split():
                self.items.append((token, number))
        self.pos = 0
        self.last_line = len(lines)

    def error(self, line: int, message: str) -> BVHError:
        return BVHError(f"{self.path}:{line}: {message}")

    def peek(self) -> tuple[str, int] | None:
        return self.items[self.pos] if self.pos < len(self.items) else None

    def next(self, expecting: str) -> tuple[str, int]:
        if self.pos >= len(self.items):
            if self.motion_line is not None:
                raise self.error(self.motion_line, f"MOTION begins where {expecting} was expected: "
                                 "the hierarchy's braces are unbalanced")
            raise self.error(self.last_line, f"the file ends where {expecting} was expected; "
                             "it looks truncated")
        item = self.items[self.pos]
        self.pos += 1
        return item

    def rest_of_line(self, line: int) -> list[str]:
        out = []
        while self.pos < len(self.items) and self.items[self.pos][1] == line \
                and self.items[self.pos][0] != "{":
            out.append(self.items[self.pos][0])
            self.pos += 1
        return out

    def number(self, what: str) -> float:
        token, line = self.next(what)
        try:
            value = float(token)
        except ValueError:
            raise self.error(line, f"{what} must be a number, got {token!r}") from None
        if not math.isfinite(value):
            raise self.error(line, f"{what} is {token!r}; it must be finite")
        return value


def read(path: str | os.PathLike) -> Motion:
    """Reads a BVH file into a ``Motion``; raises ``BVHError`` naming file and line if malformed."""
    path = os.fspath(path)
    try:
        with open(path, "rb") as f:
            raw = f.read()
    except FileNotFoundError:
        raise BVHError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise BVHError(f"{path}: is a directory, not a BVH file") from None
    except OSError as e:
        raise BVHError(f"{path}: cannot be read ({e.strerror})") from None
    return parse(raw, path)


# Parsed hierarchies by their exact header bytes: a dataset's files usually share one header.
_HEADERS: dict[bytes, dict] = {}
_MOTION_RE = re.compile(rb"^[ \t]*MOTION[ \t]*\r?$", re.MULTILINE | re.IGNORECASE)


def _decode(raw: bytes) -> str:
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        return raw.decode("latin-1")


def _split_lines(text: str) -> list[str]:
    return text.replace("\r\n", "\n").replace("\r", "\n").split("\n")


def parse(data: bytes | str, path: str = "<string>") -> Motion:
    """Parses BVH text or bytes; ``path`` is only used in error messages."""
    if isinstance(data, str):
        data = data.encode("utf-8")
    found = _MOTION_RE.search(data)
    head = data if found is None else data[:found.start()]
    motion_line = None if found is None else head.count(b"\n") + 1
    hierarchy_lines = _split_lines(_decode(head))
    if found is not None:
        hierarchy_lines = hierarchy_lines[:motion_line - 1]
    skeleton = _HEADERS.get(head) if found is not None else None
    if skeleton is None:
        tokens = _Tokens(path, hierarchy_lines, motion_line)
        skeleton = _parse_hierarchy(tokens)
        if found is None:
            raise tokens.error(max(len(hierarchy_lines), 1), "no MOTION section after the hierarchy; "
                               "the file is truncated or not a BVH file")
        skeleton["parents"] = np.asarray(skeleton["parents"], dtype=np.int64)
        skeleton["offsets"] = np.asarray(skeleton["offsets"], dtype=np.float64).reshape(-1, 3)
        if len(_HEADERS) >= 64:
            _HEADERS.clear()
        _HEADERS[head] = skeleton
    num_channels = skeleton["num_channels"]
    parsed = _parse_motion_fast(data[found.end():], num_channels)
    if parsed is None:  # unusual layout or malformed: the line-by-line parser explains why
        lines = _split_lines(_decode(data))
        parsed = _parse_motion(path, lines, motion_line, num_channels)
    frames, frame_time, values = parsed
    return Motion(  # copies, so that editing one Motion never changes another
        names=list(skeleton["names"]), parents=skeleton["parents"].copy(),
        offsets=skeleton["offsets"].copy(), channels=list(skeleton["channels"]),
        end_sites=[(p, o.copy()) for p, o in skeleton["end_sites"]],
        frame_time=frame_time, values=values, channel_tokens=list(skeleton["channel_tokens"]))


def _parse_motion_fast(rest: bytes, num_channels: int) -> tuple[int, float, np.ndarray] | None:
    """The motion section in the common layout, parsed by NumPy's C reader; None if anything is off."""
    parts = rest.split(b"\n", 3)
    if len(parts) < 4 or parts[0].strip() or num_channels == 0:
        return None
    frames_line, time_line, block = parts[1].strip(), parts[2].strip(), parts[3]
    if not (frames_line.startswith(b"Frames:") and time_line.startswith(b"Frame Time:")):
        return None
    try:
        frames = int(frames_line[7:])
        frame_time = float(time_line[11:])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            values = np.loadtxt(io.BytesIO(block), dtype=np.float64, comments=None, ndmin=2)
    except ValueError:
        return None
    if (frames <= 0 or values.shape != (frames, num_channels) or not frame_time > 0
            or not math.isfinite(frame_time) or not np.isfinite(values).all()):
        return None
    return frames, frame_time, values


def _parse_hierarchy(tokens: _Tokens) -> dict:
    first = tokens.peek()
    if first is None:
        raise BVHError(f"{tokens.path}:1: the file is empty; expected a BVH file starting with HIERARCHY")
    token, line = tokens.next("HIERARCHY")
    if token.upper() != "HIERARCHY":
        raise tokens.error(line, f"expected HIERARCHY at the start of a BVH file, got {token!r}")
    out = {"names": [], "parents": [], "offsets": [], "channels": [], "channel_tokens": [],
           "end_sites": [], "num_channels": 0}
    roots = 0
    while True:
        item = tokens.peek()
        if item is None:
            break
        token, line = item
        if token.upper() == "ROOT":
            tokens.next("ROOT")
            _parse_joint(tokens, out, parent=-1, line=line)
            roots += 1
        elif token == "}":
            raise tokens.error(line, "unbalanced braces: '}' without a matching '{'")
        elif token.lower().startswith("frames") or token[:1].lstrip("-+").isdigit():
            raise tokens.error(line, f"expected MOTION before the motion data, got {token!r}; "
                               "the MOTION line is missing")
        else:
            raise tokens.error(line, f"expected ROOT or MOTION, got {token!r}")
    if roots == 0:
        raise tokens.error(tokens.last_line, "no ROOT joint in the hierarchy")
    return out


@dataclasses.dataclass
class _OpenJoint:
    """A joint whose '{' has been read and whose '}' has not."""

    index: int
    name: str
    line: int
    seen_offset: bool = False
    seen_channels: bool = False


def _open_joint(tokens: _Tokens, out: dict, parent: int, line: int) -> _OpenJoint:
    """Reads a joint's name and '{' and appends the joint to `out`."""
    name_tokens = tokens.rest_of_line(line)
    if not name_tokens:
        raise tokens.error(line, "a joint needs a name after ROOT/JOINT")
    name = " ".join(name_tokens)
    index = len(out["names"])
    out["names"].append(name)
    out["parents"].append(parent)
    out["offsets"].append((0.0, 0.0, 0.0))
    out["channels"].append(())
    out["channel_tokens"].append(())
    brace, bline = tokens.next(f"'{{' to open joint {name!r}")
    if brace != "{":
        raise tokens.error(bline, f"expected '{{' after joint {name!r}, got {brace!r}")
    return _OpenJoint(index, name, line)


def _parse_joint(tokens: _Tokens, out: dict, parent: int, line: int) -> None:
    """A ROOT and everything below it, with an explicit stack: any depth of nesting, no recursion."""
    stack = [_open_joint(tokens, out, parent, line)]
    while stack:
        joint = stack[-1]
        name = joint.name
        token, tline = tokens.next(f"'}}' to close joint {name!r} (unbalanced braces)")
        upper = token.upper()
        if token == "}":
            if not joint.seen_offset:
                raise tokens.error(joint.line, f"joint {name!r} has no OFFSET")
            stack.pop()
        elif upper == "OFFSET":
            out["offsets"][joint.index] = tuple(tokens.number(f"OFFSET of joint {name!r}") for _ in range(3))
            joint.seen_offset = True
        elif upper == "CHANNELS":
            if joint.seen_channels:
                raise tokens.error(tline, f"joint {name!r} has a second CHANNELS line; a joint declares its "
                                   "channels once")
            _parse_channels(tokens, out, joint.index, name)
            joint.seen_channels = True
        elif upper == "JOINT":
            stack.append(_open_joint(tokens, out, joint.index, tline))
        elif upper == "END":
            tokens.rest_of_line(tline)
            _parse_end_site(tokens, out, joint.index)
        elif token == "{":
            raise tokens.error(tline, f"unbalanced braces: unexpected '{{' inside joint {name!r}")
        elif upper in ("MOTION", "ROOT"):
            raise tokens.error(tline, f"{token} inside joint {name!r}: a '}}' is missing (unbalanced braces)")
        else:
            raise tokens.error(tline, f"unexpected {token!r} in joint {name!r}")


def _parse_channels(tokens: _Tokens, out: dict, index: int, name: str) -> None:
    """The count and names after CHANNELS."""
    count_token, cline = tokens.next("a channel count")
    try:
        count = int(count_token)
    except ValueError:
        raise tokens.error(cline, f"CHANNELS needs a count, got {count_token!r}") from None
    if not 0 <= count <= 6:
        raise tokens.error(cline, f"joint {name!r} declares {count} channels; at most 6 exist")
    names, spelled = [], []
    for _ in range(count):
        ch, chline = tokens.next(f"a channel name of joint {name!r}")
        canonical = _CANONICAL.get(ch.lower())
        if canonical is None:
            raise tokens.error(chline, f"unknown channel {ch!r} of joint {name!r}; expected one of "
                               + ", ".join(POSITION_CHANNELS + ROTATION_CHANNELS)
                               + " (or the CHANNELS count is wrong)")
        if canonical in names:
            raise tokens.error(chline, f"channel {ch!r} appears twice in joint {name!r}")
        names.append(canonical)
        spelled.append(ch)
    out["channels"][index] = tuple(names)
    out["channel_tokens"][index] = tuple(spelled)
    out["num_channels"] += count


def _parse_end_site(tokens: _Tokens, out: dict, parent: int) -> None:
    brace, bline = tokens.next("'{' to open an End Site")
    if brace != "{":
        raise tokens.error(bline, f"expected '{{' after End Site, got {brace!r}")
    offset = np.zeros(3)
    while True:
        token, tline = tokens.next("'}' to close an End Site (unbalanced braces)")
        if token == "}":
            break
        if token.upper() == "OFFSET":
            offset = np.array([tokens.number("OFFSET of an End Site") for _ in range(3)])
        elif token in ("{",) or token.upper() in ("JOINT", "MOTION", "ROOT"):
            raise tokens.error(tline, f"unexpected {token!r} in an End Site: a '}}' is missing "
                               "(unbalanced braces)")
        else:
            raise tokens.error(tline, f"unexpected {token!r} in an End Site")
    out["end_sites"].append((parent, offset))


def _header_value(path: str, lines: Sequence[str], number: int, key: str) -> str:
    if number > len(lines):
        raise BVHError(f"{path}:{len(lines)}: the file ends before '{key}'; it looks truncated")
    line = lines[number - 1].strip()
    if not line.lower().replace(" ", "").startswith(key.lower().replace(" ", "")):
        raise BVHError(f"{path}:{number}: expected '{key} <value>', got {line!r}")
    return line.split(":", 1)[1].strip() if ":" in line else line[len(key):].strip()


def _parse_motion(path: str, lines: Sequence[str], motion_line: int,
                  num_channels: int) -> tuple[int, float, np.ndarray]:
    number = motion_line + 1
    while number <= len(lines) and not lines[number - 1].strip():
        number += 1
    frames_text = _header_value(path, lines, number, "Frames:")
    try:
        frames = int(frames_text)
    except ValueError:
        raise BVHError(f"{path}:{number}: Frames must be a whole number, got {frames_text!r}") from None
    if frames < 0:
        raise BVHError(f"{path}:{number}: Frames is {frames}; it cannot be negative")
    time_text = _header_value(path, lines, number + 1, "Frame Time:")
    try:
        frame_time = float(time_text)
    except ValueError:
        raise BVHError(f"{path}:{number + 1}: Frame Time must be a number, got {time_text!r}") from None
    if not (math.isfinite(frame_time) and frame_time > 0):
        raise BVHError(f"{path}:{number + 1}: Frame Time is {time_text}; it must be a positive number")
    first = number + 2
    rows = [(first + k, parts) for k, line in enumerate(lines[first - 1:]) if (parts := line.split())]
    if num_channels == 0:  # a skeleton without channels: every frame is an empty line
        if rows:
            raise BVHError(f"{path}:{rows[0][0]}: motion values, but the hierarchy declares no channels")
        return frames, frame_time, np.zeros((frames, 0))
    for count, (line_number, parts) in enumerate(rows):
        if count >= frames:
            raise BVHError(
                f"{path}:{line_number}: more motion lines than 'Frames: {frames}' declares "
                f"(data continues after frame {frames}); fix the Frames count")
        if len(parts) != num_channels:
            few = "too few" if len(parts) < num_channels else "too many"
            raise BVHError(
                f"{path}:{line_number}: frame {count + 1} has {len(parts)} values, {few}: "
                f"the hierarchy declares {num_channels} channels")
    if len(rows) < frames:
        where = rows[-1][0] if rows else number
        raise BVHError(f"{path}:{where}: 'Frames: {frames}' but the file holds {len(rows)} frame lines; "
                       "it looks truncated")
    try:
        values = np.array([t for _, parts in rows for t in parts], dtype=np.float64).reshape(frames, num_channels)
    except ValueError:
        for row, (line_number, parts) in enumerate(rows):
            for k, token in enumerate(parts):
                try:
                    float(token)
                except ValueError:
                    raise BVHError(f"{path}:{line_number}: frame {row + 1} value {k + 1} is "
                                   f"{token!r}, which is not a number") from None
        raise
    if not np.isfinite(values).all():
        row, col = np.argwhere(~np.isfinite(values))[0]
        raise BVHError(f"{path}:{rows[row][0]}: frame {row + 1} holds {values[row, col]} "
                       f"in channel {col + 1}; motion values must be finite")
    return frames, frame_time, values


# ----------------------------------------------------------------------------
# Writing


def _fmt(x: float) -> str:
    text = f"{x:.6f}"
    return text if float(text) == x else repr(float(x))


def write(path: str | os.PathLike, motion: Motion, decimals: int = 6) -> None:
    """Writes a ``Motion`` as BVH (motion values with `decimals` decimals).

    The file is written next to its destination first and moved into place, so a failure never leaves a half-written
    file behind.
    """
    text = to_text(motion, decimals)  # fails before anything is written
    with atomic.replacing(path) as tmp, open(tmp, "w", newline="\n") as f:
        f.write(text)


def to_text(motion: Motion, decimals: int = 6) -> str:
    """The BVH text of a ``Motion``."""
    expected = sum(len(c) for c in motion.channels)
    if motion.values.ndim != 2 or motion.values.shape[1] != expected:
        raise ValueError(f"motion values have shape {motion.values.shape}, but the skeleton "
                         f"declares {expected} channels per frame")
    if not np.isfinite(motion.values).all():
        raise ValueError("motion values hold NaN or inf; refusing to write them to a BVH file")
    children: dict[int, list[int]] = {}
    for j, p in enumerate(motion.parents):
        children.setdefault(int(p), []).append(j)
    _check_file_order(motion.parents, children)
    ends: dict[int, list[np.ndarray]] = {}
    for parent, offset in motion.end_sites:
        ends.setdefault(int(parent), []).append(offset)
    spelled = motion.channel_tokens or motion.channels
    out = ["HIERARCHY"]
    # Depth-first with an explicit stack (any depth, no recursion): a joint's header, its
    # children, then (on "close") its End Sites and its closing brace.
    stack: list[tuple[str, int, int]] = [("open", root, 0) for root in reversed(children.get(-1, []))]
    while stack:
        kind, j, depth = stack.pop()
        pad = "\t" * min(depth, 32)  # beyond 32 levels deep, indentation would only grow the file
        if kind == "close":
            for offset in ends.get(j, []):
                out += [f"{pad}\tEnd Site", f"{pad}\t{{",
                        f"{pad}\t\tOFFSET " + " ".join(_fmt(v) for v in offset), f"{pad}\t}}"]
            out.append(f"{pad}}}")
            continue
        out.append(f"{pad}{'ROOT' if motion.parents[j] < 0 else 'JOINT'} {motion.names[j]}")
        out.append(f"{pad}{{")
        out.append(f"{pad}\tOFFSET " + " ".join(_fmt(v) for v in motion.offsets[j]))
        if motion.channels[j]:
            out.append(f"{pad}\tCHANNELS {len(motion.channels[j])} " + " ".join(spelled[j]))
        stack.append(("close", j, depth))
        stack.extend(("open", child, depth + 1) for child in reversed(children.get(j, [])))
    out.append("MOTION")
    out.append(f"Frames: {motion.num_frames}")
    out.append(f"Frame Time: {_fmt(motion.frame_time)}")
    if motion.num_frames:
        fmt = " ".join([f"%.{decimals}f"] * motion.values.shape[1])
        out.extend(fmt % tuple(row) for row in motion.values)
    return "\n".join(out) + "\n"


def _check_file_order(parents: np.ndarray, children: dict[int, list[int]]) -> None:
    """ValueError unless the joints are in depth-first order, the only order a BVH file can hold."""
    order, stack = [], list(reversed(children.get(-1, [])))
    while stack:
        j = stack.pop()
        order.append(j)
        stack.extend(reversed(children.get(j, [])))
    if order != list(range(len(parents))):
        raise ValueError(f"the joints (parents {[int(p) for p in parents]}) are not in depth-first order; "
                         "a BVH file lists every joint's subtree right after it, so they cannot be written "
                         "as they are")


def select_frames(motion: Motion, frames: slice | np.ndarray) -> Motion:
    """A copy holding only the given frames."""
    return dataclasses.replace(motion, values=motion.values[frames])


def scale_bones(motion: Motion, factors: dict[str, float], root_path: float = 1.0) -> Motion:
    """The motion on a skeleton of other proportions, same rotations: the offset of each joint named in `factors`,
    and of every joint and End Site below it, times its factor (the nearest named ancestor's wins); the root's
    position channels times `root_path`.

    E.g. ``{"LeftUpLeg": 1.3, "RightUpLeg": 1.3}, root_path=1.3`` gives longer legs and the longer strides a
    capture of that body would have.
    """
    unknown = sorted(set(factors) - set(motion.names))
    if unknown:
        raise BVHError(f"scale_bones: {', '.join(unknown)} are not joints of this skeleton")
    factor = np.ones(motion.num_joints)
    for j in range(motion.num_joints):  # parents come first in file order
        name, parent = motion.names[j], int(motion.parents[j])
        factor[j] = factors.get(name, factor[parent] if parent >= 0 else 1.0)
    values = motion.values.copy()
    for j in np.flatnonzero(motion.parents < 0):
        for name, column in zip(motion.channels[j], motion.channel_columns()[j]):
            if name.endswith("position"):
                values[:, column] *= root_path
    return dataclasses.replace(motion, offsets=motion.offsets * factor[:, None], values=values,
                               end_sites=[(j, np.asarray(o) * factor[j]) for j, o in motion.end_sites])

"""The embedded synthetic dataset: procedural stylized motion on the 31-joint CMU skeleton.

SYNTHETIC DATA, not motion capture: it lets training, evaluation and the tests run with no download. Actions are
joint-angle curves; styles are parametric changes of posture, amplitude, bounce, sway and arms at a per-sample
intensity (so classes overlap); clips vary in speed, phase, heading, proportions and noise, with the root solved to
keep the stance foot planted on the ground. A *content* is one draw of the action
parameters: rendered in every style it gives frame-aligned ground-truth transfer pairs.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from jaxstyle import bvh, kinematics, quat, skeleton
from jaxstyle.data.labels import ACTIONS, STYLES

# Bump when the generator changes what it produces (cached datasets then miss).
# 2: the stance foot's steps are taken in the heading-free frame (version 1 turned them by the heading
# twice, so a walk travelled at its heading's angle off its facing and its stance foot slid); a run is in
# the air while its legs are split, not at mid-stance, and keeps its pace there.
# 3: the root is solved in the content's own frame (the body facing +z) and its path turned by the heading once,
# so a run's flight keeps its pace along its facing (version 2 set the flight's pace along the world's z axis
# before turning the steps back, which sent it off by an angle that depended on the heading).
VERSION = 3

NAMES = skeleton.SOURCE_NAMES
PARENTS = skeleton.SOURCE_PARENTS
J = {name: i for i, name in enumerate(NAMES)}

# Rest-pose offsets (T-pose, y up, facing +z, left = +x), in units of about 6.8 cm as in Xia.
_HALF = {
    "LeftUpLeg": (1.35, -1.7, 0.3), "LeftLeg": (0.0, -7.0, 0.0), "LeftFoot": (0.0, -7.2, 0.0),
    "LeftToeBase": (0.0, -0.55, 2.2),
    "LeftArm": (3.3, 1.2, -0.3), "LeftForeArm": (5.0, 0.0, 0.0), "LeftHand": (3.5, 0.0, 0.0),
    "LeftHandIndex1": (0.7, 0.0, 0.0),
}
_CENTER = {"Spine": (0.0, 2.0, -0.1), "Spine1": (0.0, 2.05, 0.0), "Neck1": (0.0, 1.75, 0.15),
           "Head": (0.0, 1.75, -0.05)}
_LIMBS = {"leg": ("LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase"),
          "arm": ("LeftForeArm", "LeftHand", "LeftHandIndex1"),
          "spine": ("Spine", "Spine1", "Neck1", "Head")}


def rest_offsets(scale: float = 1.0, leg: float = 1.0, arm: float = 1.0, spine: float = 1.0) -> np.ndarray:
    """[31, 3] offsets of the synthetic skeleton, scaled per body part."""
    out = np.zeros((len(NAMES), 3))
    factor = {n: leg for n in _LIMBS["leg"]} | {n: arm for n in _LIMBS["arm"]} | {n: spine for n in _LIMBS["spine"]}
    for name, off in _HALF.items():
        f = factor.get(name, 1.0)
        out[J[name]] = np.asarray(off) * f
        right = name.replace("Left", "Right")
        out[J[right]] = np.asarray(off) * f * np.array([-1.0, 1.0, 1.0])
    for name, off in _CENTER.items():
        out[J[name]] = np.asarray(off) * factor.get(name, 1.0)
    return out * scale


# ----------------------------------------------------------------------------
# Styles: offsets and gains on the neutral curves (applied at a per-sample intensity).

@dataclasses.dataclass(frozen=True)
class Style:
    lean: float = 0.0         # forward trunk lean, degrees (negative: leaning back)
    head: float = 0.0         # head pitch, degrees (positive: looking down)
    knee: float = 0.0         # extra knee bend, degrees
    stride: float = 1.0       # leg-swing amplitude gain
    arm_swing: float = 1.0    # arm-swing amplitude gain
    elbow: float = 0.0        # extra elbow bend, degrees
    arm_out: float = 0.0      # arm abduction, degrees
    shrug: float = 0.0        # shoulder elevation, degrees
    slump: float = 0.0        # shoulders forward (protraction), degrees
    bounce: float = 1.0       # vertical bounce gain
    sway: float = 1.0         # pelvis sway (roll, yaw) gain
    twist: float = 1.0        # trunk counter-rotation gain
    cross: float = 0.0        # leg adduction (cross-stepping), degrees
    head_roll: float = 0.0    # head tilt oscillation, degrees
    tremor: float = 0.0       # small fast shaking, degrees
    vigor: float = 1.0        # amplitude gain of kicks, punches and jumps


STYLE_PARAMS: dict[str, Style] = {
    "angry": Style(lean=8, head=6, knee=4, stride=1.15, arm_swing=1.5, elbow=35, shrug=8,
                   bounce=1.6, twist=1.3, vigor=1.25),
    "childlike": Style(lean=-2, head=-4, knee=6, stride=1.1, arm_swing=1.35, arm_out=16, bounce=2.1,
                       sway=1.6, head_roll=7, vigor=1.1),
    "depressed": Style(lean=16, head=24, knee=3, stride=0.6, arm_swing=0.3, elbow=-4, slump=12,
                       bounce=0.5, sway=0.6, twist=0.4, vigor=0.6),
    "neutral": Style(),
    "old": Style(lean=24, head=-14, knee=16, stride=0.5, arm_swing=0.45, elbow=22, arm_out=6,
                 bounce=0.4, sway=0.8, twist=0.5, tremor=1.5, vigor=0.55),
    "proud": Style(lean=-9, head=-12, stride=1.1, arm_swing=1.25, shrug=-4, slump=-10, bounce=1.0,
                   twist=1.2, vigor=1.05),
    "sexy": Style(lean=-2, head=-3, stride=0.9, arm_swing=0.85, elbow=14, arm_out=4, bounce=0.8,
                  sway=3.0, twist=1.8, cross=7, head_roll=3, vigor=0.9),
    "strutting": Style(lean=-4, head=-5, knee=3, stride=1.2, arm_swing=1.9, elbow=30, slump=-4,
                       bounce=1.7, sway=1.3, twist=2.4, vigor=1.15),
}


def _blend(style: Style, intensity: float) -> Style:
    """The style at `intensity` (0: neutral, 1: as defined)."""
    base = Style()
    return Style(**{f.name: getattr(base, f.name) + intensity * (getattr(style, f.name) - getattr(base, f.name))
                    for f in dataclasses.fields(Style)})


# ----------------------------------------------------------------------------
# Contents: one draw of the action parameters, shared by every style.

@dataclasses.dataclass(frozen=True)
class Content:
    action: str
    seed: int
    duration: float
    cadence: float       # gait cycles per second
    phase: float         # radians
    heading: float       # radians about +y
    start: tuple[float, float]
    scale: float
    proportions: tuple[float, float, float]  # leg, arm, spine
    side: int            # +1 left, -1 right: the kicking leg, the leading punch, the first step
    variant: int         # e.g. which transition, how many punches
    amplitude: float     # per-sample amplitude gain


def sample_content(action: str, seed: int) -> Content:
    """A random content of `action`, deterministic from `seed`."""
    rng = np.random.default_rng(seed)
    duration = {"walk": (2.2, 3.2), "run": (1.6, 2.4), "jump": (1.8, 2.4), "kick": (1.8, 2.4),
                "punch": (1.8, 2.6), "trans": (2.8, 3.6)}[action]
    cadence = {"walk": (0.8, 1.0), "run": (1.25, 1.5), "trans": (0.8, 1.0)}.get(action, (0.9, 1.1))
    return Content(
        action=action, seed=seed,
        duration=float(rng.uniform(*duration)), cadence=float(rng.uniform(*cadence)),
        phase=float(rng.uniform(0, 2 * np.pi)), heading=float(rng.uniform(-np.pi, np.pi)),
        start=(float(rng.uniform(-30, 30)), float(rng.uniform(-30, 30))),
        scale=float(rng.uniform(0.9, 1.1)),
        proportions=tuple(float(x) for x in rng.uniform(0.95, 1.05, 3)),
        side=int(rng.choice([-1, 1])), variant=int(rng.integers(0, 3)),
        amplitude=float(rng.uniform(0.85, 1.15)))


# ----------------------------------------------------------------------------
# Curves


def _smooth_noise(rng: np.random.Generator, t: np.ndarray, amplitude: float, low: float = 0.3,
                  high: float = 2.0, terms: int = 3) -> np.ndarray:
    out = np.zeros_like(t)
    for _ in range(terms):
        out += np.sin(2 * np.pi * rng.uniform(low, high) * t + rng.uniform(0, 2 * np.pi))
    return amplitude * out / np.sqrt(terms)


def _keys(t: np.ndarray, duration: float, times: list[float], values: list[float]) -> np.ndarray:
    """A smooth monotone curve through keyframes at fractions `times` of the duration."""
    from scipy.interpolate import PchipInterpolator  # here: the command line need not import it at start-up

    return PchipInterpolator(np.asarray(times) * duration, np.asarray(values, float),
                             extrapolate=True)(np.clip(t, 0, duration))


class _Pose:
    """Per-frame joint angles (degrees) and root motion, as named curves."""

    def __init__(self, frames: int):
        self.f = frames
        self.d: dict[str, np.ndarray] = {}

    def __getitem__(self, key):
        return self.d.get(key, np.zeros(self.f))

    def __setitem__(self, key, value):
        self.d[key] = np.broadcast_to(np.asarray(value, float), (self.f,)).copy()

    def add(self, key, value):
        self[key] = self[key] + value


def _bump(phase: np.ndarray, centre: float, width: float) -> np.ndarray:
    """A periodic Gaussian bump of the phase (radians), 1 at `centre`."""
    d = np.angle(np.exp(1j * (phase - centre)))
    return np.exp(-0.5 * (d / width) ** 2)


def _gait(pose: _Pose, t, c: Content, st: Style, envelope, run: bool):
    """A walking or running gait cycle; `envelope` [F] in [0, 1] scales it (0: standing)."""
    phi = 2 * np.pi * c.cadence * t + c.phase
    amp = c.amplitude * st.stride * envelope
    hip_amp = (36.0 if run else 20.0) * amp
    knee_amp = (95.0 if run else 55.0) * np.clip(amp, 0, 1.3)
    for side, offset in ((1, 0.0), (-1, np.pi)):
        p = phi + offset if c.side > 0 else phi + np.pi - offset
        s = "L" if side > 0 else "R"
        pose.add(f"{s}hip_flex", hip_amp * np.sin(p) + (14 if run else 7) * amp)
        # Knee: a large bump in swing (thigh passing under the body), a small one after heel strike.
        swing = _bump(p, -0.3 if run else -0.2, 0.9 if run else 0.8)
        loading = _bump(p, np.pi / 2 + 0.45, 0.45)
        pose.add(f"{s}knee", knee_amp * swing + 12 * amp * loading + (15 if run else 4) * envelope)
        # Ankle: push-off before the swing, toes up during the swing.
        pose.add(f"{s}ankle", (20 if run else 14) * amp * _bump(p, -np.pi / 2 - 0.3, 0.55)
                 - 8 * amp * swing)
        arm = -(30.0 if run else 16.0) * c.amplitude * st.arm_swing * envelope * np.sin(p)
        pose.add(f"{s}sh_flex", arm + (10 if run else 0) * envelope)
        pose.add(f"{s}elbow", (75 if run else 12) * envelope
                 + 10 * st.arm_swing * envelope * np.maximum(0, np.sin(p)))
    pose.add("pelvis_yaw", 6 * st.sway * amp * np.sin(phi))
    pose.add("pelvis_roll", 3.5 * st.sway * amp * np.sin(2 * phi))
    pose.add("spine_yaw", -7 * st.twist * amp * np.sin(phi))
    pose.add("lean", (9 if run else 1.5) * envelope)
    # A walk is highest at mid-stance (the stance foot under the body); a run lowest there, and in the air
    # while the legs are split between toe-off and the next foot strike.
    pose.add("bob", (-0.45 if run else 0.25) * st.bounce * amp * np.cos(2 * phi))
    if run:
        pose.add("flight", 0.6 * st.bounce * np.clip(amp, 0, 1.3) * np.maximum(0, -np.cos(2 * phi)) ** 2)


def _gait_action(pose: _Pose, t, c: Content, st: Style, a: float):
    """Walk and run: a steady gait."""
    _gait(pose, t, c, st, np.ones(len(t)), run=c.action == "run")


def _transition(pose: _Pose, t, c: Content, st: Style, a: float):
    """A walk whose gait fades in or out by the variant's envelope."""
    d = c.duration
    if c.variant == 0:    # walk, slow down, stand
        env = _keys(t, d, [0, 0.45, 0.8, 1.0], [1, 1, 0, 0])
    elif c.variant == 1:  # stand, start walking
        env = _keys(t, d, [0, 0.25, 0.6, 1.0], [0, 0, 1, 1])
    else:                 # walk, stop, walk on
        env = _keys(t, d, [0, 0.25, 0.45, 0.6, 0.85, 1.0], [1, 1, 0.05, 0.05, 1, 1])
    _gait(pose, t, c, st, env, run=False)


def _jump(pose: _Pose, t, c: Content, st: Style, a: float):
    """Crouch, take off with the arms thrown up, fly forward, land in a crouch."""
    d = c.duration
    k = [0, 0.15, 0.32, 0.42, 0.5, 0.6, 0.72, 0.88, 1.0]
    crouch = _keys(t, d, k, [0, 0, 1, 0.1, 0.3, 0.2, 0.9, 0.1, 0])
    for s in "LR":
        pose.add(f"{s}hip_flex", 55 * a * crouch)
        pose.add(f"{s}knee", 95 * a * crouch)
        pose.add(f"{s}ankle", -28 * a * crouch + _keys(t, d, k, [0, 0, 0, 35, 20, 20, 0, 0, 0]))
        pose.add(f"{s}sh_flex", _keys(t, d, k, [0, 0, -45, 150, 120, 60, 20, 0, 0]) * a)
        pose.add(f"{s}elbow", 15 * crouch + 10)
    pose.add("lean", 32 * a * crouch)
    pose.add("flight", _keys(t, d, k, [0, 0, 0, 0.3, 1.0, 0.3, 0, 0, 0]) * 4.5 * a * st.bounce ** 0.3)
    pose.add("travel", _keys(t, d, k, [0, 0, 0, 2, 7, 12, 14, 14, 14]) * a * (0.5 + 0.5 * c.variant / 2))


def _kick(pose: _Pose, t, c: Content, st: Style, a: float):
    """One kick of the content's side leg, balanced by the arms and the pelvis."""
    d, side = c.duration, c.side
    s_kick, s_other = ("L", "R") if side > 0 else ("R", "L")
    k = [0, 0.2, 0.35, 0.48, 0.6, 0.8, 1.0]
    pose.add(f"{s_kick}hip_flex", _keys(t, d, k, [0, 0, 35, 85, 30, 0, 0]) * a)
    pose.add(f"{s_kick}knee", _keys(t, d, k, [0, 0, 85, 10, 60, 5, 0]) * a)
    pose.add(f"{s_kick}ankle", _keys(t, d, k, [0, 0, 10, 30, 10, 0, 0]))
    pose.add(f"{s_other}knee", _keys(t, d, k, [0, 5, 12, 15, 12, 5, 0]))
    pose.add("lean", _keys(t, d, k, [0, 0, -5, -14, -5, 0, 0]) * a)
    for s in "LR":
        pose.add(f"{s}arm_out", _keys(t, d, k, [0, 5, 25, 40, 25, 5, 0]) * a)
        pose.add(f"{s}elbow", _keys(t, d, k, [5, 10, 30, 40, 30, 10, 5]))
    pose.add("pelvis_yaw", _keys(t, d, k, [0, 0, 8, 15, 8, 0, 0]) * side)


def _punch(pose: _Pose, t, c: Content, st: Style, a: float):
    """A guard held through two or three punches thrown by alternating arms."""
    d = c.duration
    s_kick, s_other = ("L", "R") if c.side > 0 else ("R", "L")
    punches = 2 + c.variant % 2
    guard = _keys(t, d, [0, 0.12, 0.9, 1.0], [0, 1, 1, 0.4])
    for s in "LR":
        pose.add(f"{s}sh_flex", 45 * guard)
        pose.add(f"{s}elbow", 115 * guard)
        pose.add(f"{s}knee", 14 * guard)
        pose.add(f"{s}arm_out", 8 * guard)
    pose.add(f"{s_kick}hip_flex", 14 * guard)
    pose.add(f"{s_other}hip_flex", -8 * guard)
    for i in range(punches):
        centre = (0.2 + 0.65 * (i + 0.5) / punches) * d
        width = 0.16 * d / punches
        ext = np.exp(-0.5 * ((t - centre) / width) ** 2) * a
        s = s_kick if i % 2 == 0 else s_other
        pose.add(f"{s}sh_flex", 45 * ext)
        pose.add(f"{s}elbow", -110 * np.minimum(ext, 1.0))
        pose.add("spine_yaw", (-18 if s == "L" else 18) * ext)
    pose.add("lean", 6 * guard)


_ACTION_CURVES = {"walk": _gait_action, "run": _gait_action, "trans": _transition, "jump": _jump,
                  "kick": _kick, "punch": _punch}


def _add_style(pose: _Pose, t, c: Content, st: Style):
    """The style's posture offsets and oscillations, shared by every action."""
    pose.add("lean", st.lean)
    pose.add("head", st.head)
    for s in "LR":
        pose.add(f"{s}knee", st.knee)
        pose.add(f"{s}hip_flex", 0.5 * st.knee)
        pose.add(f"{s}elbow", st.elbow)
        pose.add(f"{s}arm_out", st.arm_out)
        pose.add(f"{s}shrug", st.shrug)
        pose.add(f"{s}slump", st.slump)
        pose.add(f"{s}cross", st.cross)
    phi = 2 * np.pi * c.cadence * t + c.phase
    pose.add("head_roll", st.head_roll * np.sin(phi))
    if c.action not in ("walk", "run", "trans"):
        pose.add("bob", 0.12 * (st.bounce - 1.0) * np.sin(2 * phi))
        pose.add("pelvis_roll", 2.0 * (st.sway - 1.0) * np.sin(phi))


def _add_noise(pose: _Pose, t, c: Content, st: Style):
    """The content's own smooth noise (seeded by the content), and the style's tremor."""
    rng = np.random.default_rng([c.seed, 1])
    for key in ("lean", "head", "spine_yaw", "Lsh_flex", "Rsh_flex", "Lelbow", "Relbow",
                "Lhip_flex", "Rhip_flex", "Lknee", "Rknee", "pelvis_yaw"):
        pose.add(key, _smooth_noise(rng, t, 1.8))
    if st.tremor:
        for key in ("head", "Lelbow", "Relbow", "Lsh_flex", "Rsh_flex"):
            pose.add(key, _smooth_noise(rng, t, st.tremor, 5.0, 9.0))


def _animate(c: Content, st: Style, fps: float) -> tuple[_Pose, np.ndarray]:
    """Joint-angle curves of a content in a (blended) style; the noise belongs to the content."""
    frames = int(round(c.duration * fps))
    t = np.arange(frames) / fps
    pose = _Pose(frames)
    _ACTION_CURVES[c.action](pose, t, c, st, c.amplitude * st.vigor)
    _add_style(pose, t, c, st)
    _add_noise(pose, t, c, st)
    return pose, t


def _joint_rotations(pose: _Pose) -> np.ndarray:
    """Local rotations [F, 31, 4] from the named joint angles."""
    f = pose.f
    rot = np.zeros((f, len(NAMES), 4))
    rot[..., 0] = 1.0

    def r(axis, degrees):
        e = np.zeros((f, 3))
        e[:, "xyz".index(axis)] = np.radians(degrees)
        return quat.from_euler(e, "xyz")

    rot[:, J["Hips"]] = quat.mul(quat.mul(r("y", pose["pelvis_yaw"]), r("x", 0.3 * pose["lean"])),
                                 r("z", pose["pelvis_roll"]))
    for name, share in (("LowerBack", 0.25), ("Spine", 0.25), ("Spine1", 0.2)):
        rot[:, J[name]] = quat.mul(r("x", share * pose["lean"]), r("y", share * 1.3 * pose["spine_yaw"]))
    rot[:, J["Neck"]] = quat.mul(r("x", 0.5 * pose["head"] - 0.2 * pose["lean"]),
                                 r("z", 0.5 * pose["head_roll"]))
    rot[:, J["Neck1"]] = quat.mul(r("x", 0.5 * pose["head"] - 0.1 * pose["lean"]),
                                  r("z", 0.5 * pose["head_roll"]))
    for s, side in (("L", 1.0), ("R", -1.0)):
        pre = "Left" if side > 0 else "Right"
        rot[:, J[f"{pre}UpLeg"]] = quat.mul(r("z", -side * pose[f"{s}cross"]), r("x", -pose[f"{s}hip_flex"]))
        rot[:, J[f"{pre}Leg"]] = r("x", np.maximum(pose[f"{s}knee"], 0.0))
        rot[:, J[f"{pre}Foot"]] = r("x", pose[f"{s}ankle"])
        rot[:, J[f"{pre}Shoulder"]] = quat.mul(r("z", side * pose[f"{s}shrug"]),
                                              r("y", -side * pose[f"{s}slump"]))
        arm_down = 90.0 - 8.0 - pose[f"{s}arm_out"]
        rot[:, J[f"{pre}Arm"]] = quat.mul(r("x", -pose[f"{s}sh_flex"]), r("z", -side * arm_down))
        rot[:, J[f"{pre}ForeArm"]] = r("y", -side * np.clip(pose[f"{s}elbow"] + 8.0, 0.0, 150.0))
        rot[:, J[f"{pre}Hand"]] = r("y", -side * 10.0)
    return rot


_FEET = (J["LeftFoot"], J["LeftToeBase"], J["RightFoot"], J["RightToeBase"])


def _solve_root(rot: np.ndarray, offsets: np.ndarray, pose: _Pose, c: Content, fps: float) -> np.ndarray:
    """Root positions [F, 3]: the stance foot stays planted, the lowest foot touches the ground.

    `rot`: the local rotations without the heading, so the path is solved in the content's own frame (facing +z)
    and turned by the heading once, at the end.
    """
    f = rot.shape[0]
    lpos = np.broadcast_to(offsets, (f,) + offsets.shape).copy()
    lpos[:, 0] = 0.0
    _, rel = kinematics.fk(rot, lpos, PARENTS)  # positions with the root at the origin
    feet = rel[:, list(_FEET)]  # [F, 4, 3]
    left_low = feet[:, :2, 1].min(axis=1)
    right_low = feet[:, 2:, 1].min(axis=1)
    stance_left = left_low <= right_low
    anchor = np.where(stance_left[:, None], feet[:, 0], feet[:, 2])  # stance ankle
    anchor_prev = np.where(stance_left[:, None], np.roll(feet[:, 0], 1, axis=0), np.roll(feet[:, 2], 1, axis=0))
    step = -(anchor - anchor_prev)
    step[0] = 0.0
    airborne = pose["flight"] > 0.05
    if c.action == "jump":
        step[airborne] = 0.0  # no push-off from a foot in the air; the jump's travel curve moves it
    elif airborne.any() and not airborne.all():
        step[airborne] = [0.0, 0.0, step[~airborne, 2].mean()]  # a run's flight keeps its stances' pace ahead
    root = np.cumsum(step, axis=0)
    root[:, 2] += pose["travel"]
    root[:, 1] = -np.minimum(left_low, right_low) + pose["bob"] + pose["flight"]
    root[:, 1] -= min(0.0, float(np.min(root[:, 1] + np.minimum(left_low, right_low))))
    # Heading and start position.
    world = np.stack([np.cos(c.heading) * root[:, 0] + np.sin(c.heading) * root[:, 2], root[:, 1],
                      -np.sin(c.heading) * root[:, 0] + np.cos(c.heading) * root[:, 2]], axis=-1)
    world[:, 0] += c.start[0]
    world[:, 2] += c.start[1]
    return world


def render(content: Content, style: str, intensity: float = 1.0, fps: float = 60.0) -> bvh.Motion:
    """A BVH motion of `content` in `style` at `intensity` (SYNTHETIC), on the 31-joint skeleton."""
    if style not in STYLE_PARAMS:
        raise ValueError(f"unknown style {style!r}; expected one of {', '.join(STYLES)}")
    st = _blend(STYLE_PARAMS[style], intensity)
    pose, _ = _animate(content, st, fps)
    rot = _joint_rotations(pose)
    offsets = rest_offsets(content.scale, *content.proportions)
    root = _solve_root(rot, offsets, pose, content, fps)
    heading = quat.from_axis_angle(np.array([0.0, 1.0, 0.0]), np.full(pose.f, content.heading))
    rot[:, 0] = quat.mul(heading, rot[:, 0])
    return motion_from_rotations(rot, root, offsets, 1.0 / fps)


def motion_from_rotations(rotations: np.ndarray, root: np.ndarray, offsets: np.ndarray,
                          frame_time: float) -> bvh.Motion:
    """A Motion on the 31-joint CMU skeleton with the Xia channel layout (root XYZ position, ZYX rotations)."""
    channels = [("Xposition", "Yposition", "Zposition", "Zrotation", "Yrotation", "Xrotation")]
    channels += [("Zrotation", "Yrotation", "Xrotation")] * (len(NAMES) - 1)
    end_sites = [(j, np.zeros(3)) for j in range(len(NAMES)) if j not in PARENTS]
    end_sites = [(J["Head"], np.array([0.0, 1.8, 0.1]) * offsets[J["Neck1"], 1] / 1.75)
                 if j == J["Head"] else (j, off) for j, off in end_sites]
    template = bvh.Motion(names=list(NAMES), parents=np.asarray(PARENTS), offsets=np.asarray(offsets, float),
                          channels=channels, end_sites=end_sites, frame_time=frame_time,
                          values=np.zeros((0, sum(len(c) for c in channels))))
    return template.with_animation(rotations, root)


@dataclasses.dataclass(frozen=True)
class Clip:
    """One synthetic clip: its name, labels, content id and motion."""

    name: str
    style: str
    action: str
    content_id: int
    intensity: float
    motion: bvh.Motion


def generate(contents_per_action: int = 6, seed: int = 0, fps: float = 60.0,
             intensity: tuple[float, float] = (0.55, 1.15), actions=ACTIONS, styles=STYLES) -> list[Clip]:
    """Every content of every action rendered in every style (SYNTHETIC)."""
    clips = []
    for a, action in enumerate(actions):
        for k in range(contents_per_action):
            content_id = a * contents_per_action + k
            content = sample_content(action, seed * 100003 + content_id)
            rng = np.random.default_rng([seed, content_id])
            for style in styles:
                level = float(rng.uniform(*intensity)) if style != "neutral" else 1.0
                motion = render(content, style, level, fps)
                name = f"synthetic_{style}_{action}_{k:03d}.bvh"
                clips.append(Clip(name, style, action, content_id, level, motion))
    return clips

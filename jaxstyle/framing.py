"""How a body is framed on screen, one home for the GIF render (``render``) and the HTML viewer (``viewer``).

A motion is shown in body heights: its floor (lowest joint over the clip) at y = 0 and its first root position
above the origin. A camera looks at a target that follows the root over the ground (a moving average, so the
body's sway does not shake the picture), from ``AZIMUTH`` around and ``ELEVATION`` above, at the distance where
the tallest pose of the clip fills ``FILL`` of the panel's height (and the body on 9 frames in 10 at most
``WIDTH_FILL`` of its width, so that a stride or a reach does not shrink a narrow panel's figure).
Positions are [F, J, 3], y up.
"""

from __future__ import annotations

import dataclasses

import numpy as np

AZIMUTH = 35.0          # degrees around the vertical axis, from +z towards +x
ELEVATION = 12.0        # degrees above the ground
FOV = 30.0              # vertical field of view, degrees
FILL = 0.8              # of the panel's height the tallest pose takes
WIDTH_FILL = 0.95       # of the panel's width the body takes on 9 frames in 10 (a reaching hand may pass it)
SMOOTH_SECONDS = 0.5    # the moving average the camera target follows the root by
GRID = 0.25             # ground grid cell, body heights
GRID_RADIUS = 1.5       # half the side of the ground grid around the target, body heights
TRAIL_SECONDS = 4.0     # root path drawn behind the body in the GIF (the viewer draws it whole)

# Colours (RGB): one per motion, cycled; the body's left side lighter, its right darker (``shades``).
COLOURS = ((31, 119, 180), (214, 39, 40), (44, 160, 44), (148, 103, 189),
           (140, 86, 75), (227, 119, 194), (23, 190, 207), (188, 189, 34))
BACKGROUND = (246, 244, 238)
GRID_COLOUR = (214, 210, 200)
PATH_COLOUR = (150, 150, 150)
CONTACT_COLOUR = (255, 140, 0)
TEXT_COLOUR = (40, 40, 40)


def shades(colour: tuple[int, int, int]) -> tuple[tuple[int, int, int], ...]:
    """(centre, left, right) shades of a motion's colour: the left mixed with white, the right with black."""
    c = np.asarray(colour, np.float64)
    return tuple(tuple(int(round(v)) for v in x) for x in (c, c + 0.45 * (255 - c), 0.65 * c))


def normalized(positions: np.ndarray, size: float) -> np.ndarray:
    """Positions [F, J, 3] in body heights (`size`: units per body height), floor at 0, first root at the origin."""
    p = np.asarray(positions, np.float64) / size
    return p - np.array([p[0, 0, 0], p[..., 1].min(), p[0, 0, 2]])


def follow(positions: np.ndarray, fps: float) -> np.ndarray:
    """Camera targets [F, 3]: the root's ground track averaged over ``SMOOTH_SECONDS``, at half the body's top."""
    root = positions[:, 0, [0, 2]]
    half = max(0, int(round(SMOOTH_SECONDS * fps / 2)))
    padded = np.concatenate([np.repeat(root[:1], half, 0), root, np.repeat(root[-1:], half, 0)])
    sums = np.concatenate([np.zeros((1, 2)), np.cumsum(padded, axis=0)])
    track = (sums[2 * half + 1:] - sums[:-2 * half - 1]) / (2 * half + 1)
    top = float(positions[..., 1].max())
    return np.stack([track[:, 0], np.full(len(track), top / 2), track[:, 1]], axis=1)


@dataclasses.dataclass(frozen=True)
class Extent:
    """The room a clip's body takes around its camera target, in body heights."""
    top: float          # highest joint over the clip above the floor
    half_width: float   # farthest joint from the target over the ground, on 9 frames in 10 (90th percentile)


def extent(positions: np.ndarray, targets: np.ndarray) -> Extent:
    away = np.linalg.norm(positions[..., [0, 2]] - targets[:, None, [0, 2]], axis=-1).max(axis=1)
    return Extent(float(positions[..., 1].max()) + 1e-6, float(np.percentile(away, 90)) + 1e-6)


def distance(room: Extent, aspect: float) -> float:
    """The camera distance at which `room` fills ``FILL`` of a panel's height (``WIDTH_FILL`` of its width) for
    a panel of width / height `aspect`."""
    tan = np.tan(np.radians(FOV) / 2)
    return max(room.top / (2 * FILL * tan), room.half_width / (WIDTH_FILL * tan * aspect))


def camera_basis(azimuth: float = AZIMUTH, elevation: float = ELEVATION) -> tuple[np.ndarray, np.ndarray]:
    """(unit vector from the target to the eye [3], rows right, up, forward [3, 3]) of a camera."""
    a, e = np.radians(azimuth), np.radians(elevation)
    back = np.array([np.sin(a) * np.cos(e), np.sin(e), np.cos(a) * np.cos(e)])
    forward = -back
    right = np.cross(forward, [0.0, 1.0, 0.0])
    right /= np.linalg.norm(right)
    return back, np.stack([right, np.cross(right, forward), forward])


def grid_radius(room: Extent, dist: float) -> float:
    """Half the side of the ground grid's square: ``GRID_RADIUS``, or the body's room where wider, but never
    reaching the camera (0.6 of its distance)."""
    return min(max(GRID_RADIUS, room.half_width), 0.6 * dist)


def grid_lines(targets: np.ndarray, radius: float) -> np.ndarray:
    """Ground grid segments [F, L, 2, 3] around each frame's target: lines every ``GRID`` fixed to the ground (so
    the body is seen to move over it), over a square of half side `radius` (``grid_radius``)."""
    count = int(np.floor(2 * radius / GRID)) + 1
    lines = []
    for along, across in ((0, 2), (2, 0)):
        at = (np.ceil((targets[:, along] - radius) / GRID)[:, None] + np.arange(count)) * GRID
        ends = np.zeros(at.shape + (2, 3))
        ends[..., along] = at[..., None]
        ends[..., across] = targets[:, None, None, across] + np.array([-radius, radius])
        lines.append(ends)
    return np.concatenate(lines, axis=1)


def project(points: np.ndarray, targets: np.ndarray, dist: float, height: int, width: int,
            azimuth: float = AZIMUTH, elevation: float = ELEVATION) -> tuple[np.ndarray, np.ndarray]:
    """Pixels [F, N, 2] (x right, y down) and depths [F, N] of points [F, N, 3] seen from each frame's target."""
    back, basis = camera_basis(azimuth, elevation)
    eye = targets + dist * back
    view = np.einsum("fnk,ck->fnc", points - eye[:, None], basis)
    depth = np.maximum(view[..., 2], 1e-6)
    focal = (height / 2) / np.tan(np.radians(FOV) / 2)
    pixels = np.stack([width / 2 + focal * view[..., 0] / depth, height / 2 - focal * view[..., 1] / depth], -1)
    return pixels, depth

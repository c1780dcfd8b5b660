"""Where the synthetic gaits travel: the angle of each clip's path off its facing, per action.

    python research/synthetic_travel.py [--contents 30] [--style neutral]

For each action, `--contents` contents (seeds 0..N-1) rendered in one style; per clip, the facing is the mean
direction of the normal to the shoulders' and hips' left-right line, the travel the root's displacement from the
first to the last frame (and, for runs, summed over the flight frames alone). Prints the mean and standard deviation
of the angles in degrees over the contents, whose headings are drawn uniformly (a path that depends on the heading
spreads).
"""

import argparse

import numpy as np

from jaxstyle import bvh
from jaxstyle.data import synthetic


def _angle(vector: np.ndarray) -> float:
    return float(np.arctan2(vector[0], vector[1]))


def off_facing(content: synthetic.Content, style: str) -> tuple[float, float | None]:
    """(degrees of the whole path off the facing, degrees of the flight frames' travel off it, or None)."""
    pos = bvh.world_positions(synthetic.render(content, style, 1.0))
    j = synthetic.J
    across = pos[:, j["LeftArm"]] - pos[:, j["RightArm"]] + pos[:, j["LeftUpLeg"]] - pos[:, j["RightUpLeg"]]
    facing = np.angle(np.exp(1j * np.arctan2(-across[:, 2], across[:, 0])).mean())
    root = pos[:, 0, ::2]

    def off(vector):
        return float(np.degrees(np.angle(np.exp(1j * (_angle(vector) - facing)))))

    feet = pos[:, [j["LeftFoot"], j["LeftToeBase"], j["RightFoot"], j["RightToeBase"]], 1].min(axis=1)
    airborne = feet[1:] > feet.min() + 0.3  # both feet well off the ground on both frames of a step
    airborne &= feet[:-1] > feet.min() + 0.3
    flight = np.diff(root, axis=0)[airborne].sum(axis=0) if airborne.any() else None
    return off(root[-1] - root[0]), None if flight is None else off(flight)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--contents", type=int, default=30)
    parser.add_argument("--style", default="neutral")
    args = parser.parse_args()
    print(f"synthetic generator version {synthetic.VERSION}, style {args.style}, {args.contents} contents per action")
    for action in ("walk", "run", "trans", "jump"):  # (kicks and punches stay in place)
        contents = [synthetic.sample_content(action, seed) for seed in range(args.contents)]
        angles = [off_facing(c, args.style) for c in contents]
        path = np.asarray([a for a, _ in angles])
        line = f"{action:6s} path {path.mean():+6.1f} ± {path.std():4.1f} degrees off the facing"
        flights = np.asarray([f for _, f in angles if f is not None])
        if action == "run" and len(flights):
            line += f"; flight {flights.mean():+6.1f} ± {flights.std():4.1f} degrees ({len(flights)} clips)"
        print(line)


if __name__ == "__main__":
    main()

"""How smooth the seams of long generated motions are, per action.

    python bench/bench_seams.py [--ckpt runs/NAME] [--seconds 10] [--n 4] [--seeds 3]

Generates `--n` motions of `--seconds` per action and seed (``transfer.long_motions``,
what ``jaxstyle generate --seconds`` writes; the bundled model without --ckpt)
and prints, per action, the 99th percentile of the joint speed (file units per
frame) within 2 frames of a cross-fade against elsewhere in the same motions,
and against single generated windows (no seam at all), with the seams per
motion and the frames of one window of that action (``Run.action_frames``).
A ratio at or below 1 means the seams are no faster than the motion itself.
Prints figures only; it asserts nothing.
"""

import argparse

import numpy as np

from jaxstyle import inference, transfer


def speed(motion: np.ndarray) -> np.ndarray:
    return np.linalg.norm(np.diff(motion, axis=1), axis=-1)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ckpt", default=None, help="a run directory (default: the bundled model)")
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--n", type=int, default=4, help="motions per action and seed")
    parser.add_argument("--seeds", type=int, default=3)
    args = parser.parse_args()
    run = inference.load_pretrained(branches=("generator",)) if args.ckpt is None else inference.load_run(args.ckpt)
    frames = int(round(args.seconds * run.fps))
    print(f"{run.workdir} (step {run.step}): {args.n} motions x {args.seeds} seeds of {frames} frames per action")
    print(f"{'action':10s} {'window':>6s} {'seams':>5s} {'seam p99':>8s} {'rest p99':>8s} {'ratio':>5s} "
          f"{'single-window p99':>17s} {'ratio':>5s}")
    for action in run.trained_actions:
        window = run.action_frames(action)
        seam_speeds, rest_speeds, counts = [], [], []
        for seed in range(args.seeds):
            motion, seams = transfer.long_motions(run, action, args.n, seed, frames)
            near = transfer.near_seams(seams, frames, window)
            seam_speeds.append(speed(motion)[near])
            rest_speeds.append(speed(motion)[~near])
            counts += [len(s) for s in seams]
        alone = np.percentile(speed(transfer.generate(run, action, None, args.n * args.seeds, 10_000)), 99)
        seam = np.percentile(np.concatenate(seam_speeds), 99)
        rest = np.concatenate(rest_speeds)
        rest_p99 = np.percentile(rest, 99) if rest.size else float("nan")
        print(f"{action:10s} {window:6d} {np.mean(counts):5.1f} {seam:8.3f} {rest_p99:8.3f} {seam / rest_p99:5.2f} "
              f"{alone:17.3f} {seam / alone:5.2f}", flush=True)


if __name__ == "__main__":
    main()

"""Benchmark: positions -> BVH -> positions on the CMU clips made into HumanML3D form, error and time.

    python bench/bench_positions.py [--steps 0,30] [--save DIR]

Each CMU clip of ../shared/data/cmu becomes HumanML3D positions (tests/cmu_smpl.py: SMPL joint order, 20 fps,
metres), is turned into a BVH on a skeleton fitted to it (``positions.to_motion`` with each number of IK iterations),
written, read back and put through FK. Prints the mean and largest distance of the read-back joints from the
positions (% of the skeleton's height), and the seconds to fit (the first fit of a shape compiles the solver).
``--save DIR`` keeps the HumanML3D files there (for ``jaxstyle ik`` / ``jaxstyle stylize``). Prints figures only.
"""

import argparse
import pathlib
import tempfile
import time

import numpy as np
from common import DATA, REPO, load_file

from jaxstyle import bvh, positions

humanml3d_from_cmu = load_file(REPO / "tests" / "cmu_smpl.py").humanml3d_from_cmu


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", default="0,30", help="IK iterations after the closed-form fit, comma-separated")
    parser.add_argument("--save", type=pathlib.Path, default=None, help="keep the HumanML3D files here")
    args = parser.parse_args()
    clips = sorted((DATA / "cmu").glob("*.bvh"))
    if not clips:
        raise SystemExit(f"error: no CMU clips in {DATA / 'cmu'}")
    print(f"{'clip':10s} {'frames':>6s} {'height m':>8s} {'steps':>5s} {'mean %':>7s} {'max %':>7s} {'fit s':>6s}")
    for path in clips:
        array = humanml3d_from_cmu(path)
        if args.save:
            args.save.mkdir(parents=True, exist_ok=True)
            np.save(args.save / f"{path.stem}.npy", array.astype(np.float32))
        layout = positions.humanml3d_layout()
        height = positions.height(array, layout)
        for steps in (int(s) for s in args.steps.split(",")):
            start = time.perf_counter()
            motion = positions.to_motion(array, layout, steps=steps)
            seconds = time.perf_counter() - start
            with tempfile.TemporaryDirectory() as tmp:
                bvh.write(pathlib.Path(tmp) / "x.bvh", motion)
                back = positions.from_motion(bvh.read(pathlib.Path(tmp) / "x.bvh"), layout)
            error = np.linalg.norm(back - array, axis=-1) / height
            print(f"{path.stem:10s} {len(array):6d} {height:8.3f} {steps:5d} {100 * error.mean():7.3f} "
                  f"{100 * error.max():7.3f} {seconds:6.2f}")


if __name__ == "__main__":
    main()

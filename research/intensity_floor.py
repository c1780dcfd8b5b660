"""Synthetic data: how close to the true rendering a transfer can get without knowing the rendering's intensity.

    python research/intensity_floor.py --ckpt runs/disentangle-bound [--level 0.85 --level 0.7 --level 1.0]

Every (content, style) clip of the synthetic data is rendered at its own
intensity, drawn from U(0.55, 1.15) (``jaxstyle.data.synthetic.generate``),
which neither the content nor the style label nor a reference of another
content shows. This rebuilds the run's synthetic windows with every clip
rendered at one fixed intensity (in a temporary cache folder; the run's own
cache is not touched), and compares them with the true renderings on the
validation pairs of ``research/gt_error_parts.py`` (300, seed 0), with the same
split of the error into the root's ground path, its height and the pose. The
figure at the mean intensity (0.85) is about the least error a model that
renders the content in the target style, but cannot know the draw, would
make. Prints its figures; asserts nothing.
"""

import argparse
import functools
import sys
import tempfile
from unittest import mock

import numpy as np
from common import error_parts, ground_truth_pairs

from jaxstyle import inference
from jaxstyle.data import dataset, synthetic


def rendered_at(spec, level: float):
    """The dataset of `spec` with every clip rendered at intensity `level` (built in a temporary folder)."""
    fixed = functools.partial(synthetic.generate, intensity=(level, level))
    with tempfile.TemporaryDirectory() as folder, mock.patch.object(synthetic, "generate", fixed):
        return dataset.load(spec, folder)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ckpt", required=True, help="a synthetic run directory (its data settings and split)")
    parser.add_argument("--level", action="append", type=float, help="intensity (repeatable; default 0.85)")
    args = parser.parse_args()
    run = inference.load_run(args.ckpt)
    ds = inference.load_dataset(run)
    if ds.spec.dataset != "synthetic":
        sys.exit(f"{args.ckpt}: the intensity is drawn only for synthetic data")
    content, _, gt = ground_truth_pairs(ds, ds.val_indices, np.random.default_rng(0))
    mask = ds.mask[content] & ds.mask[gt]
    truth = ds.windows[gt]
    print(f"content unchanged: {error_parts(ds.windows[content], truth, mask)}")
    for level in args.level or [0.85]:
        fixed = rendered_at(ds.spec, level)
        if fixed.windows.shape != ds.windows.shape or not np.array_equal(fixed.style, ds.style):
            sys.exit(f"intensity {level}: the rebuilt windows do not line up with the run's")
        print(f"the same content and style rendered at intensity {level}: "
              f"{error_parts(fixed.windows[gt], truth, mask)}", flush=True)


if __name__ == "__main__":
    main()

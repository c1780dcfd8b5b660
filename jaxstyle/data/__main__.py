"""Dataset summary: clips and frames per style x action, and the split.

    python -m jaxstyle.data ../shared/data/xia
    python -m jaxstyle.data synthetic
"""

import argparse
import sys

from jaxstyle.data.dataset import DataSpec, load
from jaxstyle.data.xia import DataError


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m jaxstyle.data", description=__doc__.splitlines()[0])
    parser.add_argument("source", help="a folder of Xia BVH files, or 'synthetic' for the embedded data")
    parser.add_argument("--cache-dir", default=None, help="where preprocessed arrays are cached "
                        "(default $JAXSTYLE_CACHE or ~/.cache/jaxstyle)")
    parser.add_argument("--fps", type=float, default=30.0)
    parser.add_argument("--window", type=int, default=32)
    parser.add_argument("--stride", type=int, default=4)
    parser.add_argument("--val-fraction", type=float, default=0.15)
    parser.add_argument("--split-seed", type=int, default=0)
    args = parser.parse_args(argv)
    try:
        common = dict(fps=args.fps, window=args.window, stride=args.stride,
                      val_fraction=args.val_fraction, split_seed=args.split_seed)
        if args.source == "synthetic":
            spec = DataSpec(dataset="synthetic", **common)
        else:
            spec = DataSpec(dataset="xia", data_dir=args.source, **common)
        ds = load(spec, args.cache_dir)
    except (DataError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(ds.summary())
    return 0


if __name__ == "__main__":
    sys.exit(main())

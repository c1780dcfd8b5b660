"""Dataset summary: clips and frames per style x action, and the split."""

import argparse
import pathlib
import sys

from jaxstyle.data import folder
from jaxstyle.data.dataset import DataSpec, load, summary_table
from jaxstyle.data.files import DataError


def detect(source: str) -> str:
    """The dataset of a folder: "folder" if it has a labels.csv or only 100STYLE names, else "xia"."""
    path = pathlib.Path(source)
    if (path / folder.LABELS_FILE).is_file():
        return "folder"
    names = [p.name for p in path.rglob("*.bvh")] if path.is_dir() else []
    if names and all(folder.style100_labels(n) for n in names):
        return "folder"
    return "xia"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m jaxstyle.data", description=__doc__.splitlines()[0])
    parser.add_argument("source", help="a folder of BVH files, or 'synthetic' for the embedded data")
    parser.add_argument("--dataset", choices=("auto", "xia", "folder"), default="auto",
                        help="how the folder is labelled (default: folder if it has a labels.csv or only "
                        "100STYLE names, else xia)")
    parser.add_argument("--joint-map", default="", help="JSON joint map for a folder's skeleton")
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
            dataset = detect(args.source) if args.dataset == "auto" else args.dataset
            spec = DataSpec(dataset=dataset, data_dir=args.source, joint_map=args.joint_map, **common)
        ds = load(spec, args.cache_dir)
    except (DataError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if spec.dataset == "folder":
        labels = pathlib.Path(spec.data_dir) / folder.LABELS_FILE
        print(f"labels from {labels if labels.is_file() else '100STYLE file names'}")
    print(summary_table(ds))
    return 0


if __name__ == "__main__":
    sys.exit(main())

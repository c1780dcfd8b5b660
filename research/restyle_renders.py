"""Frame strips of a neutral punch and a neutral kick restyled with an old and a proud walk, at two strengths.

    python research/restyle_renders.py [--ckpt bundled] [--strength 1 --strength 1.25] [--out docs/figures]

One PNG per content (`<action>_old_proud_walks.png`): the content, then for each walk reference the result at each
strength (``transfer.stylize`` on the whole clip, as `jaxstyle stylize` does), poses posed in place. Prints, per
result, the mean per-joint distance from the content in the content's standing heights
(``retarget.skeleton_height``: how far the style moved it).
"""

from __future__ import annotations

import argparse
import pathlib

import numpy as np
from common import load_ckpt

from jaxstyle import render, retarget, transfer

CONTENTS = (("punch", "neutral_18_000.bvh"), ("kick", "neutral_22_000.bvh"))
REFERENCES = ("old_01_000.bvh", "proud_01_000.bvh")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--ckpt", default="bundled")
    ap.add_argument("--data", default="../shared/data/xia")
    ap.add_argument("--strength", type=float, action="append", default=None)
    ap.add_argument("--out", default="docs/figures")
    args = ap.parse_args()
    strengths = args.strength or [1.0, 1.25]
    run = load_ckpt(args.ckpt, branches=("stylizer",))
    data, out = pathlib.Path(args.data), pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for action, name in CONTENTS:
        content = transfer.load_clip(data / name)
        rows, titles = [], []
        for ref_name in REFERENCES:
            reference = transfer.load_clip(data / ref_name)
            for s in strengths:
                _, views = transfer.stylize(run, content, reference, s)
                if not rows:
                    rows.append(views["content"])
                    titles.append(f"content: {name}")
                    height = retarget.skeleton_height(views["content"])
                moved = np.linalg.norm(views["result"] - views["content"], axis=-1).mean() / height
                print(f"{name} + {ref_name} at strength {s:g}: {moved:.3f} body heights from the content")
                rows.append(views["result"])
                titles.append(f"{ref_name.split('_')[0]} walk, strength {s:g}")
        path = out / f"{action}_old_proud_walks.png"
        render.frame_strip(rows, path, titles=titles, frames=6)
        print(f"wrote {path}")


if __name__ == "__main__":
    main()

"""The 100STYLE check of ``adapt``: neutral Xia clips restyled with a 100STYLE clip's style, read and fitted.

The bundled model (or --ckpt) restyles each content with the 100STYLE reference as the model reads it (a blend of the
styles it knows), and with the code ``transfer.adapt`` fits to that clip: on its own windows alone, and with its
restyled windows (the default). Each result's distance from the reference on hand-made features
(``evaluation.independent.hand_features`` of the model-frame windows, standardised over the reference's windows: the
root mean square of the standardised difference of the means; lower is nearer the new style), beside the content's
own distance. With --gif, the first content's render: content, reference, read, fitted.

    python research/adapt_100style.py [--ckpt bundled] [--gif docs/figures/adapt_100style_angry.gif]
"""

from __future__ import annotations

import argparse
import pathlib
import time

import common
import numpy as np

from jaxstyle import render, transfer
from jaxstyle.evaluation import independent

DATA = pathlib.Path(__file__).resolve().parents[2] / "shared" / "data"
CONTENTS = ("neutral_01_000", "neutral_01_001", "neutral_13_000")


def window_features(run, positions: np.ndarray) -> np.ndarray:
    """Hand features [N, D] of a model-frame clip's placed windows."""
    windows, _, mask, _, _ = transfer.run_windows(run, positions)
    return independent.hand_features(windows, mask)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--ckpt", default=common.BUNDLED)
    p.add_argument("--reference", default=str(DATA / "100style" / "angry_reference.bvh"))
    p.add_argument("--xia", default=str(DATA / "xia"))
    p.add_argument("--gif", default="")
    args = p.parse_args()
    run = common.load_ckpt(args.ckpt, branches=("stylizer",))
    reference = transfer.load_clip(args.reference)
    codes = {}
    for restyled, how in ((False, "fitted, own windows"), (True, "fitted, own and restyled windows")):
        start = time.perf_counter()
        fitted = transfer.adapt(run, [reference], "100style", restyled)
        print(f"{how}: reconstruction {fitted.fit[0]:.2f} -> {fitted.fit[1]:.2f} in {time.perf_counter() - start:.1f} s")
        codes[how] = fitted
    print("\n| content | content itself | reference read | " + " | ".join(codes) + " |")
    print("|---|---|---|" + "---|" * len(codes))
    for n, name in enumerate(CONTENTS):
        content = transfer.load_clip(pathlib.Path(args.xia) / f"{name}.bvh")
        _, views = transfer.stylize(run, content, reference)
        ref = window_features(run, views["reference"])
        mean, std = ref.mean(0), ref.std(0) + 1e-9

        def distance(positions):
            return float(np.sqrt((((window_features(run, positions).mean(0) - mean) / std) ** 2).mean()))

        results = {how: transfer.stylize(run, content, code)[1]["result"] for how, code in codes.items()}
        print(f"| `{name}` | {distance(views['content']):.2f} | {distance(views['result']):.2f} | "
              + " | ".join(f"{distance(r):.2f}" for r in results.values()) + " |")
        if args.gif and n == 0:
            frames = len(views["content"])  # the reference is longer: shown over the content's frames
            render.animate([views["content"], views["reference"][:frames], views["result"],
                            results["fitted, own and restyled windows"]], args.gif,
                           titles=["content", "100STYLE reference", "reference read", "fitted (adapt)"], fps=run.fps)


if __name__ == "__main__":
    main()

"""The embedded synthetic dataset: generation time, frame strips to look at, and class overlap.

    python research/bench_synthetic.py [--out research/out] [--contents 6]

Writes one frame strip per action (every style in a row, the same content) to
--out, and prints, for styles and for actions, the nearest-class-mean accuracy
of each single hand-made feature and of all of them together on the
validation split: no single number separates the classes, all together do
better than chance but far from perfectly.
"""

import argparse
import pathlib
import time

from jaxstyle import render, retarget
from jaxstyle.data import DataSpec, features, load, synthetic
from jaxstyle.data.labels import ACTIONS, STYLES


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(pathlib.Path(__file__).parent / "out"))
    parser.add_argument("--contents", type=int, default=6)
    parser.add_argument("--cache-dir", default=None)
    args = parser.parse_args()
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    start = time.perf_counter()
    clips = synthetic.generate(args.contents, seed=0)
    print(f"generated {len(clips)} synthetic clips in {time.perf_counter() - start:.2f} s")
    for action in ACTIONS:
        content = synthetic.sample_content(action, 12345)
        rows = [retarget.model_positions(synthetic.render(content, style, 1.0, 30.0)) for style in STYLES]
        path = out / f"synthetic_{action}.png"
        render.frame_strip(rows, path, titles=list(STYLES), frames=7, suptitle=f"SYNTHETIC {action}")
        print(f"wrote {path}")

    ds = load(DataSpec(dataset="synthetic", synthetic_contents=args.contents), args.cache_dir)
    for target, labels, chance in (("style", ds.style, 1 / len(STYLES)), ("action", ds.action, 1 / len(ACTIONS))):
        acc = features.separability(ds.windows, ds.mask, labels, ds.train_indices, ds.val_indices)
        single = {k: v for k, v in acc.items() if k != "all"}
        best = max(single, key=single.get)
        print(f"{target}: chance {chance:.2f}; best single feature '{best}' {single[best]:.2f}; "
              f"all {len(single)} features {acc['all']:.2f}")
        print("   " + ", ".join(f"{k} {v:.2f}" for k, v in single.items()))
    print("(nearest-class-mean accuracy on the validation split of", len(ds.val_indices), "windows)")


if __name__ == "__main__":
    main()

"""Restyle neutral Xia clips with walk references of every other style; judge style and action by hand features.

    python bench/restyle_judge.py --ckpt runs/disentangle [--ckpt runs/xia ...] [--ckpt bundled]
    python bench/restyle_judge.py --ckpt bundled --strength 1 --strength 1.25 --strength 1.5
    python bench/restyle_judge.py --ckpt bundled --by-name     # also each style named alone

A stand-in for an outside judge that shares nothing with the project's
networks: nearest-class-mean classifiers on hand-made posture, lean, bounce,
arm and speed features (``jaxstyle.data.features``), fit on every real window
of the Xia folder, one for style and one for action. Each neutral clip of
each action is restyled as a user would (``jaxstyle.transfer.stylize`` on the
whole clip) with the first walk take of each of the seven other styles; the
result's windows are classified and each clip gets the majority vote. Prints,
per run, how many results are called the reference's style and how many the
content's action, next to the same judge on the unchanged contents. The
judge itself is weak (its accuracy on the real windows is printed first), and
the contents are clips the runs may have trained on (marked "train"): read
the figures as a comparison between runs, not as absolute rates. With
``--by-name`` each run with a learned code per style is judged a second time
with the style named alone (``stylize(run, content, "old")``) instead of its
walk reference.
"""

import argparse
import pathlib
import sys

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from jaxstyle import inference, transfer  # noqa: E402
from jaxstyle.data import features, preprocess, xia  # noqa: E402


class Judge:
    """Nearest-class-mean style and action classifiers on standardised hand features of real windows."""

    def __init__(self, ds):
        self.window = ds.windows.shape[1]
        x = self._features(ds.windows, ds.mask)
        self.mean, self.std = x.mean(0), x.std(0) + 1e-9
        x = (x - self.mean) / self.std
        self.centres = {name: {int(c): x[labels == c].mean(0) for c in np.unique(labels)}
                        for name, labels in (("style", ds.style), ("action", ds.action))}
        self.train_accuracy = {name: float(np.mean(self._classify(x, name) == labels))
                               for name, labels in (("style", ds.style), ("action", ds.action))}

    @staticmethod
    def _features(windows, mask):
        return np.stack(list(features.window_features(windows, mask).values()), 1)

    def _classify(self, x, name):
        classes = sorted(self.centres[name])
        means = np.stack([self.centres[name][c] for c in classes])
        return np.asarray(classes)[((x[:, None] - means[None]) ** 2).sum(-1).argmin(1)]

    def clip_votes(self, positions: np.ndarray) -> dict[str, int]:
        """Majority style and action of a model-frame clip [F, 21, 3] (canonical windows, half overlap)."""
        windows, lengths, _, _ = transfer.placed_windows(positions, self.window, max(1, self.window // 2))
        mask = preprocess.length_mask(lengths, self.window)
        x = (self._features(windows, mask) - self.mean) / self.std
        return {name: int(np.bincount(self._classify(x, name)).argmax()) for name in self.centres}


BUNDLED = "bundled"  # --ckpt bundled: the model that ships in jaxstyle/pretrained


def judge_run(ckpt: str, data: pathlib.Path, judge: Judge | None, strength: float = 1.0, by_name: bool = False):
    run = inference.load_pretrained(branches=("stylizer",)) if ckpt == BUNDLED else inference.load_run(ckpt)
    ds = inference.load_dataset(run)
    judge = judge or Judge(ds)
    if by_name and not run.codes_per_style:
        return judge, [], None  # the paper's per-joint code has no code per style to name
    files = {f.name: f for f in xia.index_files(data)}
    contents = sorted(n for n, f in files.items() if f.style == "neutral" and not n.startswith("neutral_01_001"))
    refs = {f.style: n for n, f in sorted(files.items()) if f.action == "walk" and n.endswith("_000.bvh")}
    rows, kept, styled, base_kept, base_styled, total = [], 0, 0, 0, 0, 0
    for name in contents:
        content = transfer.load_clip(data / name)
        action = run.actions.index(files[name].action)
        tag = "val" if name in ds.val_files else "train"
        for style, ref_name in refs.items():
            if style == "neutral":
                continue
            style_source = style if by_name else transfer.load_clip(data / ref_name)
            _, views = transfer.stylize(run, content, style_source, strength)
            got, base = judge.clip_votes(views["result"]), judge.clip_votes(views["content"])
            target = run.styles.index(style)
            kept += got["action"] == action
            styled += got["style"] == target
            base_kept += base["action"] == action
            base_styled += base["style"] == target
            total += 1
            source = style if by_name else ref_name
            rows.append(f"  {name:22s} ({tag:5s}) + {source:22s} -> style {run.styles[got['style']]:10s} "
                        f"action {run.actions[got['action']]}")
    return judge, rows, (styled, kept, base_styled, base_kept, total)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ckpt", action="append", required=True, help="run directory, or 'bundled' for the shipped model (repeatable)")
    parser.add_argument("--data", default="../shared/data/xia")
    parser.add_argument("--strength", type=float, action="append", default=None,
                        help="transfer strength (repeatable: every run at every strength; default 1)")
    parser.add_argument("--by-name", action="store_true",
                        help="judge each run again with each style named alone instead of its walk reference")
    parser.add_argument("--verbose", action="store_true", help="print every restyled clip's verdict")
    args = parser.parse_args()
    judge = None
    summary = []
    for ckpt in args.ckpt:
        for strength in args.strength or [1.0]:
            for by_name in (False, True) if args.by_name else (False,):
                name = (ckpt if args.strength is None else f"{ckpt} at strength {strength:g}") + (
                    ", named" if by_name else "")
                judge, rows, counts = judge_run(ckpt, pathlib.Path(args.data), judge, strength, by_name)
                if counts is None:
                    print(f"{name}: skipped (this run has no learned code per style to name)")
                    continue
                if args.verbose:
                    print(name)
                    print("\n".join(rows))
                summary.append((name, counts))
    print(f"judge accuracy on the real windows it was fit on: style {judge.train_accuracy['style']:.2f}, "
          f"action {judge.train_accuracy['action']:.2f}")
    print(f"{'run':36s} {'reference style':>16s} {'content action':>15s}")
    for ckpt, (styled, kept, base_styled, base_kept, total) in summary:
        print(f"{ckpt:36s} {styled:>9d} of {total:<3d} {kept:>8d} of {total:<3d}")
    print(f"{'(content unchanged)':36s} {base_styled:>9d} of {total:<3d} {base_kept:>8d} of {total:<3d}")


if __name__ == "__main__":
    main()

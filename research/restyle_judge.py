"""Restyle neutral Xia clips with walk references of every other style; judge style and action by hand features.

    python research/restyle_judge.py --ckpt runs/disentangle [--ckpt runs/xia ...] [--ckpt bundled]
    python research/restyle_judge.py --ckpt bundled --strength 1 --strength 1.25 --strength 1.5
    python research/restyle_judge.py --ckpt bundled --by-name     # also each style named alone

A stand-in for an outside judge that shares nothing with the project's
networks: nearest-class-mean classifiers on hand-made posture, lean, bounce,
arm and speed features (``jaxstyle.data.features``), fit on every real window
of the Xia folder, one for action and two for style: over all windows, and
per action (the style whose windows of the judged action are nearest; a
style looks different in a punch and in a walk). Each neutral clip of
each action is restyled as a user would (``jaxstyle.transfer.stylize`` on the
whole clip) with the first walk take of each of the seven other styles; the
result's windows are classified and each clip gets the majority vote. Prints,
per run, how many results are called the reference's style and how many the
content's action ("both": the content's action and, per action, the
reference's style), next to the same judges on the unchanged contents and on
the real takes of each target (the same content index performed in the
reference's style, where the folder has it): how often the judge names the
style of a real clip of that style and action is the most a restyled clip can
expect of it (the judges are fit on those takes too, so the per-action judge
knows them nearly all). The last line counts the results given the same style
as that take. The judges are weak (their accuracy on the real windows is
printed first), and the contents are clips the runs may have trained on
(marked "train"): read the figures as a comparison between runs, not as
absolute rates. With
``--by-name`` each run with a learned code per style is judged a second time
with the style named alone (``stylize(run, content, "old")``) instead of its
walk reference.
"""

import argparse
import collections
import pathlib

import numpy as np
from common import class_means, load_ckpt, nearest_class

from jaxstyle import inference, transfer
from jaxstyle.data import features, preprocess, xia


class Judge:
    """Nearest-class-mean action and style classifiers on standardised hand features of real windows.

    Style is judged twice: among the style means of all windows ("style"), and among the style means
    of the windows of the window's judged action ("style per action").
    """

    def __init__(self, ds):
        self.window = ds.windows.shape[1]
        x = self._features(ds.windows, ds.mask)
        self.mean, self.std = x.mean(0), x.std(0) + 1e-9
        x = (x - self.mean) / self.std
        self.centres = {name: class_means(x, labels) for name, labels in (("style", ds.style), ("action", ds.action))}
        self.per_action = {a: class_means(x[ds.action == a], ds.style[ds.action == a]) for a in self.centres["action"]}
        labels = {"style": ds.style, "action": ds.action, "style per action": ds.style}
        self.train_accuracy = {name: float(np.mean(got == labels[name])) for name, got in self._judge(x).items()}

    @staticmethod
    def _features(windows, mask):
        return np.stack(list(features.window_features(windows, mask).values()), 1)

    def _judge(self, x):
        """{"style", "action", "style per action"}: the class of each standardised feature row."""
        action = nearest_class(x, self.centres["action"])
        per_action = np.array([nearest_class(row[None], self.per_action[a])[0] for row, a in zip(x, action)])
        return {"style": nearest_class(x, self.centres["style"]), "action": action, "style per action": per_action}

    def clip_votes(self, positions: np.ndarray) -> dict[str, int]:
        """Majority style, action and style per action of a model-frame clip [F, 21, 3] (canonical windows,
        half overlap)."""
        windows, lengths, _, _ = transfer.placed_windows(positions, self.window, max(1, self.window // 2))
        mask = preprocess.length_mask(lengths, self.window)
        x = (self._features(windows, mask) - self.mean) / self.std
        return {name: int(np.bincount(got).argmax()) for name, got in self._judge(x).items()}


STYLE_JUDGES = ("style", "style per action")


def model_view(run, clip) -> np.ndarray:
    """A clip's positions in the model frame, as ``stylize``'s views give them."""
    frame = transfer.model_frame(run, clip, transfer.training_body(run))
    return frame.to_model(clip.positions) / frame.scale


def judge_run(ckpt: str, data: pathlib.Path, judge: Judge | None, strength: float = 1.0, by_name: bool = False):
    """(judge, verdict rows, counts) of one run; counts is None for a run with nothing to judge."""
    run = load_ckpt(ckpt, branches=("stylizer",))
    ds = inference.load_dataset(run)
    judge = judge or Judge(ds)
    if by_name and not run.codes_per_style:
        return judge, [], None  # the paper's per-joint code has no code per style to name
    files = {f.name: f for f in xia.index_files(data)}
    contents = sorted(n for n, f in files.items() if f.style == "neutral" and not n.startswith("neutral_01_001"))
    refs = {f.style: n for n, f in sorted(files.items()) if f.action == "walk" and n.endswith("_000.bvh")}
    rows, counts = [], collections.Counter()
    for name in contents:
        content = transfer.load_clip(data / name)
        action = run.actions.index(files[name].action)
        tag = "val" if name in ds.val_files else "train"
        unchanged = judge.clip_votes(model_view(run, content))  # the same for every style
        for style, ref_name in refs.items():
            if style == "neutral":
                continue
            style_source = style if by_name else transfer.load_clip(data / ref_name)
            _, views = transfer.stylize(run, content, style_source, strength)
            verdicts = {"result": judge.clip_votes(views["result"]), "content": unchanged}
            real = data / name.replace("neutral", style, 1)
            if real.is_file():
                verdicts["real"] = judge.clip_votes(model_view(run, transfer.load_clip(real)))
            target = run.styles.index(style)
            counts["total"] += 1
            counts["real total"] += "real" in verdicts
            counts["by action", files[name].action, "total"] += 1
            for who, got in verdicts.items():
                counts[who, "action"] += got["action"] == action
                counts[who, "both"] += got["action"] == action and got["style per action"] == target
                counts["by action", files[name].action, who, "action"] += got["action"] == action
                counts["by action", files[name].action, who, "style per action"] += got["style per action"] == target
                for kind in STYLE_JUDGES:
                    counts[who, kind] += got[kind] == target
                    if "real" in verdicts and who == "result":
                        counts["agrees", kind] += got[kind] == verdicts["real"][kind]
            got = verdicts["result"]
            source = style if by_name else ref_name
            rows.append(f"  {name:22s} ({tag:5s}) + {source:22s} -> style {run.styles[got['style']]:10s} "
                        f"per action {run.styles[got['style per action']]:10s} action {run.actions[got['action']]}")
    return judge, rows, counts


def _print_summary(judge: Judge, summary: list) -> None:
    accuracy = judge.train_accuracy
    print(f"judge accuracy on the real windows it was fit on: style {accuracy['style']:.2f}, style per action "
          f"{accuracy['style per action']:.2f}, action {accuracy['action']:.2f}")
    print(f"{'run':36s} {'reference style':>16s} {'per action':>12s} {'content action':>15s} {'both':>10s}")
    rows = [(name, counts, "result", counts["total"]) for name, counts in summary]
    last = summary[-1][1]
    rows += [("(content unchanged)", last, "content", last["total"]),
             ("(real take in the target style)", last, "real", last["real total"])]
    for name, counts, who, total in rows:
        print(f"{name:36s} {counts[who, 'style']:>9d} of {total:<3d} {counts[who, 'style per action']:>5d} "
              f"of {total:<3d} {counts[who, 'action']:>8d} of {total:<3d} {counts[who, 'both']:>3d} of {total:<3d}")
    print("results given the style of the real take (style / per action): " + ", ".join(
        f"{name} {counts['agrees', 'style']} / {counts['agrees', 'style per action']} of {counts['real total']}"
        for name, counts in summary))
    _print_by_action(summary)


def _print_by_action(summary: list) -> None:
    """Per content action: the results called the reference's style (per-action judge) and the content's action."""
    actions = sorted({key[1] for _, counts in summary for key in counts if key[0] == "by action"})
    print("by content action (style per action / action kept, of the results):")
    print(f"{'run':36s} " + " ".join(f"{a:>14s}" for a in actions))
    for name, counts in summary:
        cells = []
        for a in actions:
            n = counts["by action", a, "total"]
            cells.append(f"{counts['by action', a, 'result', 'style per action']}/"
                         f"{counts['by action', a, 'result', 'action']} of {n}")
        print(f"{name:36s} " + " ".join(f"{c:>14s}" for c in cells))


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
    if summary:
        _print_summary(judge, summary)


if __name__ == "__main__":
    main()

"""Acceptance run: restyle one Xia clip with a reference of every other style, and ask the style evaluator.

    python research/restyle_xia.py --ckpt runs/xia [--content neutral_01_000.bvh] [--out research/out/restyle]

For each style other than the content's, it runs
``python -m jaxstyle stylize --content C --style <style>_<same action>.bvh --render``
(the reference is a clip of another take where one exists), then classifies
the written positions with the run's ST-GCN style evaluator (trained by
``eval.py --ckpt``; run that first): per style the evaluator's softmax
averaged over the clip's windows, the predicted style, and the IK error the
command reported. Prints a table; asserts nothing.
"""

import argparse
import contextlib
import io
import pathlib
import re
import sys
import time

import jax
import numpy as np

from jaxstyle import cli, inference, transfer
from jaxstyle.data import xia
from jaxstyle.evaluation import evaluators, runner
from jaxstyle.evaluation.config import eval_config


def style_probabilities(run, evaluator, clip, positions, body) -> np.ndarray:
    """Mean softmax of the style evaluator over the windows of clip-frame positions [F, 21, 3]."""
    model = transfer.model_frame(run, clip, body).to_model(positions)
    windows, lengths, _, _, _ = transfer.run_windows(run, model)
    _, logits = evaluator.predict(run.normalize(windows), lengths, jax.random.key(0))
    p = np.exp(logits - logits.max(-1, keepdims=True))
    return (p / p.sum(-1, keepdims=True)).mean(0)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ckpt", default="runs/xia")
    parser.add_argument("--data", default="../shared/data/xia")
    parser.add_argument("--content", default="neutral_01_000.bvh")
    parser.add_argument("--out", default=str(pathlib.Path(__file__).parent / "out" / "restyle"))
    parser.add_argument("--evaluators", default=None, help="evaluator folder (default: eval.py's)")
    args = parser.parse_args()
    data = pathlib.Path(args.data)
    run = inference.load_run(args.ckpt)
    ds = inference.load_dataset(run)
    cfg = eval_config()
    folder = runner.evaluators_directory(run, ds, cfg, evaluators_dir=args.evaluators)
    evaluator = evaluators.load("stgcn_style", folder, cfg)
    if evaluator is None:
        sys.exit(f"no style evaluator in {folder}; run `python eval.py --ckpt {args.ckpt}` first")
    content_style, action, _ = xia.parse_name(args.content)
    content = transfer.load_clip(data / args.content)
    body = transfer.training_body(run)
    files = {f.name: f for f in xia.index_files(data)}
    print(f"content {args.content}: evaluator says "
          f"{run.styles[int(style_probabilities(run, evaluator, content, content.positions, body).argmax())]}")
    print(f"{'reference':24s} {'predicted':>10s} {'p(reference style)':>19s} {'IK mean %':>9s} {'IK max %':>8s} {'s':>5s}")
    hits = 0
    styles = [s for s in run.styles if s != content_style]
    for style in styles:
        candidates = sorted(n for n, f in files.items() if f.style == style and f.action == action
                            and n != args.content)
        reference = next((n for n in candidates if not n.endswith("_000.bvh")), candidates[0])
        out = pathlib.Path(args.out) / f"{pathlib.Path(args.content).stem}_as_{style}.bvh"
        t = time.perf_counter()
        text = io.StringIO()
        with contextlib.redirect_stdout(text):
            code = cli.main(["stylize", "--ckpt", args.ckpt, "--content", str(data / args.content),
                             "--style", str(data / reference), "--out", str(out), "--render"])
        seconds = time.perf_counter() - t
        if code != 0:
            print(f"{reference}: stylize failed")
            continue
        # "IK on the content's skeleton: the written BVH is off its targets by M % of ... on average, W % at most"
        ik = re.search(r"by ([\d.]+) % of the skeleton's height on average, ([\d.]+) % at most", text.getvalue())
        mean, worst = float(ik.group(1)), float(ik.group(2))
        probs = style_probabilities(run, evaluator, content, np.load(out.with_suffix(".npy")), body)
        predicted = run.styles[int(probs.argmax())]
        hits += predicted == style
        print(f"{reference:24s} {predicted:>10s} {probs[run.styles.index(style)]:19.2f} {mean:9.2f} "
              f"{worst:8.2f} {seconds:5.0f}")
    print(f"style evaluator names the reference's style for {hits} of {len(styles)} restyled clips")


if __name__ == "__main__":
    main()

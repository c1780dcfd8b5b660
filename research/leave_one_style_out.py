"""The leave-one-style-out table: a style the model never saw, fitted by ``transfer.adapt`` from its training clips.

For each left-out style S, on the Xia protocol's transfer pairs whose reference is of style S (every validation
content against a validation reference of S, the pairs of ``protocol.transfer_pairs`` over the replications),
scored by the evaluators trained on all 8 styles: SRA (the style ST-GCN names S) and CRA (the action ST-GCN names
the content's action), for

- the config trained with S seen, the code read from the reference (the model as it is used);
- the same, with S's code fitted by ``adapt`` to S's training clips (what the fit costs where nothing is missing);
- the config trained without S (``--config.train.exclude_styles=S``), the code read from the reference (a blend of
  the styles it knows) and fitted by ``adapt`` to S's training clips;
  each fit twice: on the clips' own windows alone and with their restyled windows (``adapt``'s `restyled`);
- the paper's model trained without S, which reads S from the reference with no adaptation;
- the content unchanged.

    python train.py --config configs/disentangle.py --config.data_dir=../shared/data/xia --config.train.generator=False --workdir runs/sty
    python train.py --config configs/disentangle.py --config.data_dir=../shared/data/xia --config.train.generator=False --config.train.exclude_styles=S --workdir runs/loso/disentangle-S
    python train.py --config configs/xia.py --config.data_dir=../shared/data/xia --config.train.generator=False --config.train.exclude_styles=S --workdir runs/loso/xia-S
    python research/leave_one_style_out.py --styles old,proud,angry,depressed --seen runs/sty \
        --left-out 'runs/loso/disentangle-{style}' --paper 'runs/loso/xia-{style}' --evaluators DIR

(one training per style and row; the evaluators trained on all styles, e.g. ``eval.py --evaluators DIR`` of the
seen run). Prints a markdown table per style and the mean over the styles.
"""

from __future__ import annotations

import argparse
import pathlib
import time

import common
import jax
import numpy as np

from jaxstyle import batching, inference, transfer
from jaxstyle.evaluation import independent, metrics, protocol
from jaxstyle.evaluation.config import eval_config


def style_pairs(ds, style: int, replications: int, contents: int) -> tuple[np.ndarray, np.ndarray]:
    """(content, reference) windows of the protocol's transfer pairs with a reference of `style`, over the
    replications (the same draws as ``protocol.transfer_replication``; repeats kept, as the replications count)."""
    content, ref = [], []
    for r in range(replications):
        c, x, target = protocol.transfer_pairs(ds, np.random.default_rng(1000 + r), contents)
        content.append(c[target == style])
        ref.append(x[target == style])
    return np.concatenate(content), np.concatenate(ref)


def style_judges(ds) -> dict[int, independent.HandJudge]:
    """Per action, a nearest-class-mean judge of style on hand-made features, fitted on the real training windows of
    every style (shares nothing with the model or the evaluators)."""
    train, judges = ds.train_indices, {}
    for a in np.unique(ds.action[train]):
        rows = train[ds.action[train] == a]
        judges[int(a)] = independent.HandJudge(ds.windows[rows], ds.mask[rows], ds.style[rows])
    return judges


def scores(ctx: protocol.Context, content: np.ndarray, out: np.ndarray, style: int,
           judges: dict[int, independent.HandJudge]) -> dict[str, float]:
    """CRA and SRA (%) of the results `out` of the contents `content`, meant to be in `style`, and the share the
    hand-feature judge of each content's action names `style`."""
    ds, key = ctx.ds, jax.random.key(0)
    lengths = ds.lengths[content]
    _, lg_act = ctx.predict("stgcn_action", out, lengths, key, batching.BATCH)
    _, lg_sty = ctx.predict("stgcn_style", out, lengths, key, batching.BATCH)
    positions, named = ds.denormalize(out), np.zeros(len(content), bool)
    for a, judge in judges.items():
        rows = ds.action[content] == a
        if rows.any():
            named[rows] = judge.predict(positions[rows], ds.mask[content[rows]]) == style
    return {"cra": 100 * metrics.accuracy(lg_act, ds.action[content]),
            "sra": 100 * metrics.accuracy(lg_sty, np.full(len(content), style)), "judge": 100 * named.mean(),
            "n": len(content)}


def read_row(ctx: protocol.Context, content: np.ndarray, ref: np.ndarray, style: int, judges) -> dict[str, float]:
    """The code read from each pair's reference, as eval.py transfers."""
    return scores(ctx, content, protocol.stylize_pairs(ctx, content, ref, size=batching.BATCH), style, judges)


def code_row(ctx: protocol.Context, content: np.ndarray, code: np.ndarray, style: int, judges) -> dict[str, float]:
    """One code [J, D] for every pair."""
    cf = ctx.content_features(content)
    codes = np.broadcast_to(code, (len(content),) + code.shape).astype(np.float32)  # a contiguous copy
    out = batching.over_batches(ctx.run.inject_features, cf, codes, ctx.ds.mask[content], size=batching.BATCH)
    return scores(ctx, content, out, style, judges)


def adapted(run: inference.Run, ds, style: int, data_dir: pathlib.Path, restyled: bool) -> tuple[np.ndarray, str]:
    """``transfer.adapt``'s code for `style` from its training clips, and a note of the fit."""
    names = [n for n, s, v in zip(ds.clip_names, ds.clip_style, ds.clip_is_val) if s == style and not v]
    start = time.perf_counter()
    fitted = transfer.adapt(run, [transfer.load_clip(data_dir / n) for n in names], ds.styles[style], restyled)
    return fitted.code, (f"{len(names)} clips, error {fitted.fit[0]:.2f} -> {fitted.fit[1]:.2f}, "
                         f"{time.perf_counter() - start:.0f} s")


def style_table(name: str, seen: protocol.Context, judges, args, cfg) -> dict[str, dict[str, float]]:
    """The rows of one left-out style; `seen`: the context of the run trained with every style."""
    ds = seen.ds
    s = ds.styles.index(name)
    content, ref = style_pairs(ds, s, int(cfg.replications), int(cfg.transfer_contents))
    data_dir = pathlib.Path(args.data_dir or ds.spec.data_dir)
    rows, notes = {}, {}
    contexts = {"seen": seen, "left_out": _context(args.left_out.format(style=name), ds, args, cfg)}
    if args.paper:
        contexts["paper"] = _context(args.paper.format(style=name), ds, args, cfg)
    fits = ((False, "own windows"), (True, "own and restyled windows"))
    for label, ctx in contexts.items():
        rows[f"{label}, reference read"] = read_row(ctx, content, ref, s, judges)
        for restyled, how in () if label == "paper" else fits:
            code, notes[f"{label}, {how}"] = adapted(ctx.run, ds, s, data_dir, restyled)
            rows[f"{label}, adapted ({how})"] = code_row(ctx, content, code, s, judges)
        if label == "seen":
            rows["content unchanged"] = scores(ctx, content, ctx.motion(content), s, judges)
            real = ds.val_indices[ds.style[ds.val_indices] == s]
            rows["real validation windows of the style"] = scores(ctx, real, ctx.motion(real), s, judges)
    print(f"\n### {name} ({len(content)} pairs over {cfg.replications} replications; adapt: "
          + "; ".join(f"{k} {v}" for k, v in notes.items()) + ")\n")
    print("| row | SRA on the style % | CRA % | hand judge names the style % |\n|---|---|---|---|")
    for row, v in rows.items():
        print(f"| {row} | {v['sra']:.2f} | {v['cra']:.2f} | {v['judge']:.2f} |")
    return rows


def _context(workdir: str, ds, args, cfg) -> protocol.Context:
    """The evaluation context of a run on `ds` (the seen run's data and split; SystemExit if it was trained on others)."""
    run = inference.load_run(workdir)
    if inference.load_dataset(run, data_dir=args.data_dir).key != ds.key:
        raise SystemExit(f"{run.workdir}: trained on other data or another split than {args.seen}")
    return common.evaluation_context(run, ds, cfg, args.evaluators)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--styles", default="old,proud,angry,depressed")
    p.add_argument("--seen", required=True, help="the config's run trained with every style")
    p.add_argument("--left-out", required=True, help="its runs trained without a style; {style} names it")
    p.add_argument("--paper", default="", help="the paper's model's runs trained without a style; {style} names it")
    p.add_argument("--evaluators", required=True, help="evaluators trained on every style (the seen run's split)")
    p.add_argument("--data_dir", default=None, help="the Xia files, if they moved since training")
    p.add_argument("--replications", type=int, default=5)
    args = p.parse_args()
    cfg = eval_config()
    cfg.replications = args.replications
    seen = inference.load_run(args.seen)
    ds = inference.load_dataset(seen, data_dir=args.data_dir)
    context, judges = common.evaluation_context(seen, ds, cfg, args.evaluators), style_judges(ds)
    tables = {name: style_table(name, context, judges, args, cfg) for name in args.styles.split(",")}
    print(f"\n### mean over {len(tables)} left-out styles (one training per style and row)\n")
    print("| row | SRA on the style % | CRA % | hand judge names the style % |\n|---|---|---|---|")
    for row in next(iter(tables.values())):
        cells = []
        for metric in ("sra", "cra", "judge"):
            v = [t[row][metric] for t in tables.values()]
            cells.append(f"{np.mean(v):.2f} [{' / '.join(f'{x:.1f}' for x in v)}]")
        print(f"| {row} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()

"""Where stylized generation loses FID and accuracy: the generator's motions, or the stylizer applied to them.

    python research/generation_parts.py --ckpt runs/xia --ckpt runs/disentangle [--replications 5]
    python research/generation_parts.py --ckpt runs/disentangle --prior normal   # z from N(0, I) instead

Table 1 of eval.py scores generated motions after the stylizer has restyled them
with a training window of the target style. This prints, per run, averaged over
the first replications of that protocol (the same draws, the run's cached
evaluators), the figures of the generated motions before and after the
stylizer, and of real training windows of another style restyled the same way:

* FID and accuracy of the GRU action evaluator (eval.py's Table 1 figures),
  and the ST-GCN style evaluator's accuracy against the reference's style;
* the mean temporal spread of the model's standardised coordinates (the
  standard deviation over each window's frames, averaged over joints and
  coordinates), next to the real windows': how much the motions move.

``--prior normal`` draws the generator's z from N(0, I) even for a run trained
with ``model.latent_prior="fitted"`` (its fitted prior set aside). Prints
figures only; it asserts nothing.
"""

import argparse
import sys

import jax
import numpy as np
from common import evaluation_context

from jaxstyle import batching, inference
from jaxstyle.evaluation import config as eval_config
from jaxstyle.evaluation import metrics, protocol


def spread(motion: np.ndarray, mask: np.ndarray) -> float:
    """Mean over windows, joints and coordinates of the standard deviation over each window's valid frames."""
    w = mask[..., None, None].astype(np.float64)
    mean = (motion * w).sum(1, keepdims=True) / w.sum(1, keepdims=True)
    return float(np.sqrt((((motion - mean) ** 2) * w).sum(1) / w.sum(1)).mean())


def _normal_prior(run: inference.Run) -> None:
    """Sets a fitted latent prior aside: N(0, I) for every action."""
    params = run.params["generator"]
    if "prior_mean" in params:
        params["prior_mean"][...] = np.zeros_like(params["prior_mean"][...])
        params["prior_scale"][...] = np.broadcast_to(np.eye(params["prior_scale"].shape[-1]),
                                                     params["prior_scale"].shape)


def _scores(ctx, motion, gt1, f1, key) -> tuple[float, float, float, float]:
    ds = ctx.ds
    lengths, mask = ds.lengths[gt1], ds.mask[gt1]
    f, logits = ctx.predict("gru_action", motion, lengths, jax.random.fold_in(key, 1))
    _, style_logits = ctx.predict("stgcn_style", motion, lengths, key)
    fid = metrics.frechet_or_unavailable(f1, f)
    return (float(fid) if isinstance(fid, float) else float("nan"), metrics.accuracy(logits, ds.action[gt1]),
            metrics.accuracy(style_logits, ds.style[gt1]), spread(motion, mask))


def measure(ckpt: str, replications: int, prior: str) -> dict[str, np.ndarray]:
    cfg = eval_config.eval_config()
    run = inference.load_run(ckpt)
    run.require("generator")
    run.require("stylizer")
    if prior == "normal":
        _normal_prior(run)
    ds = inference.load_dataset(run)
    ctx = evaluation_context(run, ds, cfg)
    rows: dict[str, list] = {"real windows": [], "generated": [], "generated, stylized": [],
                             "real of another style, stylized": []}
    by_action, by_style = (protocol._by_label(labels, ds.train_indices) for labels in (ds.action, ds.style))
    for r in range(replications):
        rng, key = np.random.default_rng(r), jax.random.key(r)
        n = protocol.generation_sample_count(ds, cfg)
        gt1 = rng.permutation(ds.train_indices)[:n]  # (GT2 is the next n of the same permutation)
        generated, stylized = protocol.generated_motions(ctx, gt1, rng, key)
        f1, _ = ctx.predict("gru_action", ctx.motion(gt1), ds.lengths[gt1], jax.random.fold_in(key, 1))
        # Real windows of the same action in another style, restyled into gt1's style with its own reference.
        other = np.asarray([rng.choice(pool[ds.style[pool] != s]) if np.any(ds.style[pool] != s) else rng.choice(pool)
                            for pool, s in ((by_action[int(a)], ds.style[i]) for a, i in zip(ds.action[gt1], gt1))])
        refs = np.asarray([rng.choice(by_style[int(ds.style[i])]) for i in gt1])
        restyled = batching.over_batches(run.inject, ctx.motion(other), ctx.style_codes(refs), ds.mask[gt1])
        for name, motion in (("real windows", ctx.motion(gt1)), ("generated", generated),
                             ("generated, stylized", stylized), ("real of another style, stylized", restyled)):
            rows[name].append(_scores(ctx, motion, gt1, f1, key))
    return {name: np.nanmean(np.asarray(v), 0) for name, v in rows.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--ckpt", action="append", required=True, help="a run with both branches (repeatable)")
    parser.add_argument("--replications", type=int, default=5)
    parser.add_argument("--prior", choices=("run", "normal"), default="run",
                        help="the run's latent prior, or N(0, I) for every run")
    args = parser.parse_args()
    for ckpt in args.ckpt:
        try:
            rows = measure(ckpt, args.replications, args.prior)
        except inference.RunError as e:
            sys.exit(f"error: {e}")
        print(f"\n{ckpt} (latent prior: {args.prior}; mean of {args.replications} replications of Table 1's draws)")
        print(f"  {'motions':34s} {'FID':>6s} {'acc %':>6s} {'style %':>7s} {'spread':>6s}")
        for name, (fid, acc, style, sd) in rows.items():
            print(f"  {name:34s} {fid:6.3f} {100 * acc:6.2f} {100 * style:7.2f} {sd:6.3f}")


if __name__ == "__main__":
    main()

"""Where generated motions float and jitter: the generator's own output, its reconstructions, or the stylizer.

    python research/generation_ground.py --ckpt bundled [--ckpt runs/disentangle-s1 ...] [--samples 32]

Per action, on the windows of eval.py's independent check (``protocol.independent_check``: one motion per random
training window of that action, of its length; stylized with a training window of the same style; the latent draws
are the probe's own), the hand-feature judge's recognition (and what it calls the motions it does not recognise) and
the physical statistics (``evaluation.independent``) of:

* the real training windows;
* the generator's reconstructions of those windows (z the posterior mean): what the decoder can draw;
* generated motions as the decoder draws them (a run's ``model.sample_sigma`` set aside), and low-passed over
  time (``--sigma`` frames: what ``model.sample_sigma`` samples);
* both stylized (what eval.py's check scores), with one reference code per motion, and the low-passed ones
  stylized then grounded (``grounded``: the lowest foot put on the floor during contacts);

and the jitter: the joints' mean frame-to-frame acceleration, body heights per frame squared. Prints figures only.
"""

from __future__ import annotations

import argparse
import dataclasses

import jax
import numpy as np
from common import load_ckpt

from jaxstyle import batching, contacts, inference, skeleton
from jaxstyle.evaluation import independent, protocol
from jaxstyle.nn.layers import low_pass
from jaxstyle.training import state


def jitter(windows: np.ndarray, mask: np.ndarray, height: float) -> float:
    """Mean norm of the second difference over frames whose three frames are valid, in body heights."""
    acc = np.linalg.norm(windows[:, 2:] - 2 * windows[:, 1:-1] + windows[:, :-2], axis=-1).mean(-1)
    valid = mask[:, 2:] & mask[:, 1:-1] & mask[:, :-2]
    return float(acc[valid].mean() / height)


def grounded(windows: np.ndarray, mask: np.ndarray, fps: float, height: float) -> np.ndarray:
    """Each window's body lowered, frame by frame, so that its lowest foot joint is on the window's floor during
    its foot contacts (``contacts.detect``), the shift interpolated linearly between contacts (a flight keeps its
    arc between take-off and landing). A window without a contact is left as it is."""
    out = windows.copy()
    feet = list(skeleton.FOOT_JOINTS)
    for i, m in enumerate(mask):
        n = int(m.sum())
        w = out[i, :n]
        contact = contacts.detect(w, fps, height).any(-1)
        if not contact.any():
            continue
        low = w[:, feet, 1].min(-1)
        frames = np.flatnonzero(contact)
        w[..., 1] -= np.interp(np.arange(n), frames, low[frames] - low[frames].min())[:, None]
    return out


def generator_calls(run: inference.Run):
    """(reconstruct, sample), jitted once per run: the generator's reconstructions [B, T, J, 3] of standardised
    windows (z the posterior mean), and its samples as the decoder draws them (the run's model.sample_sigma set
    aside)."""
    model = state.merge(run.graphdefs["generator"], run.params["generator"])
    model.cfg = dataclasses.replace(model.cfg, sample_sigma=0.0)

    @jax.jit
    def reconstruct(x, m, a):
        mean, _ = model.encode(x, m, a)
        return model.decode(mean, a, x.shape[1], m)

    sample = jax.jit(lambda a, k, m: model.sample(a, k, m.shape[1], m))
    return (lambda x, m, a: batching.over_batches(lambda *b: np.asarray(reconstruct(*b)), x, m, a.astype(np.int32)),
            lambda a, k, m: np.asarray(sample(a.astype(np.int32), k, m)))


def variants(calls, styler, ds, picks: np.ndarray, rng: np.random.Generator, key,
             sigma: float) -> dict[str, np.ndarray]:
    """{name: world-position windows} of the real windows `picks` and of what the generator (`calls`, from
    ``generator_calls``) makes for them, stylized by `styler`'s stylizer (none when None)."""
    reconstruct, sample = calls
    mask, actions, styles = ds.mask[picks], ds.action[picks], ds.style[picks]
    generated = sample(actions, key, mask)
    smooth = np.asarray(low_pass(generated, mask, sigma))  # what model.sample_sigma = sigma samples
    by_style = protocol._by_label(ds.style, ds.train_indices)
    refs = np.asarray([rng.choice(by_style[int(s)]) for s in styles])
    out = {"real": ds.windows[picks],
           "reconstructed": ds.denormalize(reconstruct(ds.motion(picks), mask, actions)),
           "generated": ds.denormalize(generated),
           "generated, low-passed": ds.denormalize(smooth)}
    if styler is not None:
        codes = styler.style_code(ds.motion(refs), ds.mask[refs])
        out["generated, stylized"] = ds.denormalize(styler.inject(generated, codes, mask))
        out["low-passed, stylized"] = ds.denormalize(styler.inject(smooth, codes, mask))
        out["low-passed, stylized, grounded"] = grounded(out["low-passed, stylized"], mask, ds.spec.fps, ds.height)
    return out


def report(ckpt: str, stylizer: str | None, samples: int, sigma: float, data_dir: str | None) -> list:
    """Prints the table of one run; returns its rows (action, motions, judged, lift, skate, bounce, speed, jitter)."""
    run = load_ckpt(ckpt)
    run.require("generator")
    styler = load_ckpt(stylizer) if stylizer else (run if run.has("stylizer") else None)
    ds = inference.load_dataset(run, data_dir=data_dir)
    if styler is not None and styler is not run and inference.load_dataset(styler, data_dir=data_dir).key != ds.key:
        raise SystemExit(f"error: {stylizer} was trained on other data than {ckpt}")
    train = ds.train_indices
    judge = independent.HandJudge(ds.windows[train], ds.mask[train], ds.action[train])
    rng = np.random.default_rng(0)
    calls = generator_calls(run)
    rows = []
    print(f"\n{ckpt}: {samples} motions per action, low-pass sigma {sigma} frames, stylized by "
          f"{stylizer or (ckpt if styler else 'none')}; lengths in body heights")
    print(f"  {'action':6s} {'motions':30s} {'judged':>7s} {'lift':>6s} {'skate':>6s} {'bounce':>6s} "
          f"{'speed':>6s} {'jitter':>7s}  (what the judge calls the others)")
    for a, name in enumerate(ds.actions):
        pool = train[ds.action[train] == a]
        if not len(pool):
            continue
        picks = rng.choice(pool, samples)
        mask = ds.mask[picks]
        key = jax.random.fold_in(jax.random.key(0), a)
        for label, w in variants(calls, styler, ds, picks, rng, key, sigma).items():
            called = judge.predict(w, mask)
            got = (called == a).sum()
            others = ", ".join(f"{ds.actions[c]} {n}" for c, n in zip(*np.unique(called[called != a], return_counts=True)))
            stats = independent.physical(w, mask, ds.spec.fps, ds.height)
            means = [float(np.nanmean(stats[k])) for k in independent.PHYSICAL] + [jitter(w, mask, ds.height)]
            rows.append((name, label, int(got), *means))
            print(f"  {name:6s} {label:30s} {got:3d}/{samples:<3d} " + " ".join(f"{v:6.3f}" for v in means[:4])
                  + f" {means[4]:7.4f}" + (f"  (else: {others})" if others else ""))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--ckpt", action="append", required=True, help="a run with both branches, or 'bundled'")
    parser.add_argument("--stylizer", default=None, help="the run whose stylizer stylizes (default: each run's own)")
    parser.add_argument("--samples", type=int, default=32)
    parser.add_argument("--sigma", type=float, default=1.5,
                        help="the low-pass's standard deviation in frames (the Xia restyling config's model.sample_sigma)")
    parser.add_argument("--data_dir", default=None, help="where the run's data is, if not where it was trained")
    args = parser.parse_args()
    rows = [report(ckpt, args.stylizer, args.samples, args.sigma, args.data_dir) for ckpt in args.ckpt]
    if len(rows) > 1:
        print(f"\nmean over the {len(rows)} runs")
        for i, (name, label, *_) in enumerate(rows[0]):
            values = np.asarray([r[i][2:] for r in rows], np.float64).mean(0)
            print(f"  {name:6s} {label:30s} {values[0]:6.1f}/{args.samples:<3d} "
                  + " ".join(f"{v:6.3f}" for v in values[1:5]) + f" {values[5]:7.4f}")


if __name__ == "__main__":
    main()

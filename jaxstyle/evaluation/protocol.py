"""The evaluation protocol: 20 replications of generation (Table 1) and style transfer (Table 2).

Generation (Table 1 layout), per replication r (seed r), in two readings:

- on training windows, the field's convention (Action2Motion's): GT1 and GT2 are two disjoint random halves of up to
  ``generation_samples`` training windows each. For every GT1 window the generator makes one motion of the same
  action and length, stylized with a training window of the same style as reference. The evaluators were trained on
  these windows, so the real row here is a ceiling on data they have seen.
- held out, on validation windows: the same with GT1, GT2 and the style references drawn from the validation
  split (GT1 and GT2 each up to half of it).

The GRU classifier's 30-d features give FID and KID (against GT1), Diversity and Multimodality; its predictions give
Accuracy against the conditioning action; the style ST-GCN gives SRA. The real rows score GT1 itself, with FID and KID
of GT1 against GT2.

Style transfer (Table 2 layout), per replication r: up to ``transfer_contents`` validation windows as content, each
with a validation reference of every style present (from another clip where one exists). CRA = ST-GCN action
accuracy against the content's action; SRA = ST-GCN style accuracy against the reference's style; FMD and KID = FID and
KID of the action ST-GCN's features of the results against the real validation contents (FMD unavailable, with the
reason, when there are no more distinct contents than feature dimensions); the foot-skate ratio is GMD's
(``contacts.skating_ratio``), of the results, the contents and the references. The real row scores the content
windows themselves, its FMD and KID one random half of them against the other; the "no transfer" row returns the
content unchanged (its SRA is what a stylizer that ignores the reference gets; its FMD is the contents' against
themselves, 0 wherever it can be estimated, and its KID n/a).

On the synthetic data, ground truth: the same content rendered in the target style is known, so the mean per-joint
position error of a transfer to it is reported next to the error of doing nothing.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable

import jax
import numpy as np

from jaxstyle import batching, contacts
from jaxstyle.data import MotionDataset
from jaxstyle.evaluation import independent, metrics
from jaxstyle.evaluation.evaluators import Evaluator
from jaxstyle.inference import Run, check_strength, strengthened

# The protocol's version, in metrics.json: a metrics.json of another version is computed again, not reused.
# 2: Table 1 read on training and held-out validation windows, GT1 and GT2 disjoint; KID; Table 2's real distance
# between two halves of the contents; the foot-skate ratio. 3: the independent check of generation. 4: Table 2 by
# content action (``action_tally``).
VERSION = 4

# The no-transfer row's KID: its results are the contents themselves, and the unbiased estimate of one sample
# against itself is no distance (the cross term holds every k(x, x)); the real row gives the floor.
SELF_KID = metrics.Unavailable("the contents against themselves; see the real row")

# Bytes of per-window results an evaluation keeps (``Context.per_window``); past it, new results
# are computed and used but not kept.
KEEP_BYTES = 1 << 30


@dataclasses.dataclass
class Context:
    run: Run
    ds: MotionDataset
    evaluators: dict[str, Evaluator]
    cfg: Any
    kept: dict[str, dict[int, tuple[np.ndarray, ...]]] = dataclasses.field(default_factory=dict, repr=False)
    kept_bytes: int = 0

    def motion(self, indices: np.ndarray) -> np.ndarray:
        return self.ds.normalize(self.ds.windows[indices])

    def predict(self, name: str, motion: np.ndarray, lengths: np.ndarray, key: jax.Array,
                batch: int | None = None):
        return self.evaluators[name].predict(motion, lengths, key, batch)

    def per_window(self, name: str, indices: np.ndarray,
                   compute: Callable[[np.ndarray], tuple[np.ndarray, ...]]) -> tuple[np.ndarray, ...]:
        """compute(windows) for the dataset's windows `indices` (repeats allowed), rows in their order.

        For a call whose result for a window is the same in every replication and does not depend on the other rows
        of its batch (the ST-GCNs, the stylizer's content features and style codes: checked bit for bit; also a
        transfer pair's scores, ``_pair_predictions``, whose `indices` are pair numbers): each window is computed
        once per evaluation and kept, and `compute` gets only the distinct windows not yet kept. It returns a tuple
        of arrays with one row per window it was given.
        """
        kept = self.kept.setdefault(name, {})
        missing = np.asarray(sorted(set(np.unique(indices).tolist()) - kept.keys()), np.int64)
        fresh: dict[int, tuple[np.ndarray, ...]] = {}
        if len(missing):
            out = compute(missing)
            fresh = {w: tuple(o[i] for o in out) for i, w in enumerate(missing.tolist())}
            size = sum(o.nbytes for o in out)
            if self.kept_bytes + size <= KEEP_BYTES:
                kept.update(fresh)
                self.kept_bytes += size
        rows = [kept[w] if w in kept else fresh[w] for w in np.asarray(indices).tolist()]
        return tuple(np.stack(column) for column in zip(*rows))

    def predict_windows(self, name: str, indices: np.ndarray, key: jax.Array) -> tuple[np.ndarray, np.ndarray]:
        """`predict` on the dataset's own windows `indices`: kept per window (``per_window``) for the
        deterministic ST-GCNs; the GRU draws per call and is always called."""
        if not self.evaluators[name].deterministic:
            return self.predict(name, self.motion(indices), self.ds.lengths[indices], key)
        # in BATCH-row batches, the shape the replications' other calls compile anyway
        return self.per_window(name, indices, lambda w: self.predict(name, self.motion(w), self.ds.lengths[w], key,
                                                                     batching.BATCH))

    def style_codes(self, indices: np.ndarray) -> np.ndarray:
        """The stylizer's style codes of the dataset's windows `indices`, kept per window."""
        return self._stylizer_rows("style_code", self.run.style_code, indices, self.ds.mask, self.ds.style)

    def content_features(self, indices: np.ndarray) -> np.ndarray:
        """The stylizer's content features of the dataset's windows `indices`, kept per window."""
        return self._stylizer_rows("content_features", self.run.content_features, indices, self.ds.mask)

    def _stylizer_rows(self, name: str, call: Callable[..., np.ndarray], indices: np.ndarray,
                       *per_window: np.ndarray) -> np.ndarray:
        """call(motion, *per-window arrays) on the windows `indices`, kept per window. The windows not
        kept yet run in the batch all of `indices` would, so that no new shape compiles."""
        size = batching.bucket_size(len(np.unique(indices)))
        return self.per_window(name, indices, lambda w: (batching.over_batches(
            call, self.motion(w), *(a[w] for a in per_window), size=size),))[0]


def _by_label(labels: np.ndarray, indices: np.ndarray) -> dict[int, np.ndarray]:
    return {int(c): indices[labels[indices] == c] for c in np.unique(labels[indices])}


def stylize_pairs(ctx: Context, content_idx: np.ndarray, ref_idx: np.ndarray, named: bool = False,
                  size: int | None = None, at: float | None = None) -> np.ndarray:
    """Stylized windows of (content window, reference window) pairs.

    Each distinct content window goes through the content extractor and each distinct reference through the style
    extractor once per evaluation (kept by ``Context.per_window``; every content meets every style, and the
    replications draw the same windows again); only the injector runs per pair. `named`: the run's learned code of
    each reference's style label instead of the reference's own code (``Run.codes_per_style``). `size`: the
    injector's batch (``batching.over_batches``). `at`: the transfer strength (the evaluation's, ``strength``,
    when None).
    """
    run, ds = ctx.run, ctx.ds
    contents, c_of = np.unique(content_idx, return_inverse=True)
    refs, r_of = np.unique(ref_idx, return_inverse=True)
    over = batching.over_batches
    code = run.style_code(None, labels=ds.style[refs]) if named else ctx.style_codes(refs)
    cf = ctx.content_features(contents)
    a = strength(ctx.cfg) if at is None else at
    if a == 1.0:
        return over(lambda c, r, m: run.inject_features(cf[c], code[r], m), c_of, r_of, ds.mask[content_idx],
                    size=size)
    own = ctx.style_codes(contents)
    return over(lambda c, r, m: run.inject_features(cf[c], strengthened(own[c], code[r], a), m),
                c_of, r_of, ds.mask[content_idx], size=size)


def strength(cfg) -> float:
    """The evaluation's transfer strength (eval config `strength`; 1, the paper's, when unset)."""
    try:
        return check_strength(cfg.get("strength", 1.0))
    except ValueError as e:
        raise ValueError(f"eval config {e}") from None


def extra_strengths(cfg) -> tuple[float, ...]:
    """The transfer strengths of Table 2's extra rows (eval config `extra_strengths`, comma-separated; none when
    unset): ours, beside the protocol's row at `strength`."""
    text = str(cfg.get("extra_strengths", "") or "")
    try:
        values = tuple(check_strength(v.strip()) for v in text.split(",") if v.strip())
    except ValueError as e:
        raise ValueError(f"eval config extra_strengths={text!r}: {e}") from None
    keys = [strength_row(a) for a in values + (strength(cfg),)]
    if len(set(keys)) < len(keys):
        raise ValueError(f"eval config extra_strengths={text!r}: names a strength twice (the protocol's own is "
                         f"{strength(cfg):g})")
    return values


STRENGTH_ROW = "model_x"


def strength_row(at: float) -> str:
    """The Table 2 row key of an extra strength."""
    return f"{STRENGTH_ROW}{at:g}"


def row_strength(row: str) -> str | None:
    """The strength (as written in the key) of an extra strength's row key (``strength_row``), else None."""
    return row[len(STRENGTH_ROW):] if row.startswith(STRENGTH_ROW) else None


def generation_sample_count(ds: MotionDataset, cfg, pool: np.ndarray | None = None) -> int:
    """Windows in each of GT1 and GT2, two disjoint halves of `pool` (the training windows when None):
    ``generation_samples``, at most half the pool."""
    pool = ds.train_indices if pool is None else pool
    return min(int(cfg.generation_samples), len(pool) // 2)


def generated_motions(ctx: Context, gt1: np.ndarray, rng: np.random.Generator, key: jax.Array,
                      references: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray | None]:
    """(generated, stylized) motions of Table 1 for the real windows `gt1`.

    One generated motion per window, of its action and length; stylized (None for a run without a stylizer) with a
    window of the same style from `references` (the training windows when None), drawn from `rng`, as reference.
    """
    run, ds = ctx.run, ctx.ds
    actions, styles, mask = ds.action[gt1], ds.style[gt1], ds.mask[gt1]
    generated = batching.over_batches(lambda a, m, k: run.generate(a, k, m), actions, mask,
                                      key=jax.random.fold_in(key, 0), size=batching.BATCH)  # draws per batch
    if not run.has("stylizer"):
        return generated, None
    by_style = _by_label(ds.style, ds.train_indices if references is None else references)
    refs = np.asarray([rng.choice(by_style[int(s)]) for s in styles])
    return generated, batching.over_batches(run.inject, generated, ctx.style_codes(refs), mask)


def generation_replication(ctx: Context, r: int) -> dict[str, dict[str, float]]:
    """One replication of Table 1, in two readings: on training windows ('real', 'model': the field's convention, as
    Action2Motion), and held out on validation windows ('real_heldout', 'model_heldout')."""
    rng = np.random.default_rng(r)
    key = jax.random.key(r)
    model, real = _generation_reading(ctx, ctx.ds.train_indices, rng, key)
    model_val, real_val = _generation_reading(ctx, ctx.ds.val_indices, rng, jax.random.fold_in(key, 2))
    return {"real": real, "model": model, "real_heldout": real_val, "model_heldout": model_val}


def _generation_reading(ctx: Context, pool: np.ndarray, rng: np.random.Generator,
                        key: jax.Array) -> tuple[dict[str, Any], dict[str, Any]]:
    """(model row, real row) of Table 1 on the windows `pool`: GT1 and GT2 its two disjoint random halves (of
    ``generation_sample_count`` windows each); the motions generated for GT1's actions and lengths, stylized with
    references of GT1's styles from `pool`."""
    run, ds, cfg = ctx.run, ctx.ds, ctx.cfg
    n = generation_sample_count(ds, cfg, pool)
    names = ["fid", "kid", "accuracy", "diversity", "multimodality"] + ["sra"] * run.has("stylizer")
    if n < 2:
        why = metrics.Unavailable(f"{len(pool)} windows; two disjoint halves need 4")
        return dict.fromkeys(names, why), dict.fromkeys(names, why)
    order = rng.permutation(pool)
    gt1, gt2 = order[:n], order[n:2 * n]
    actions, styles, lengths = ds.action[gt1], ds.style[gt1], ds.lengths[gt1]
    generated, stylized = generated_motions(ctx, gt1, rng, key, pool)
    motion = generated if stylized is None else stylized
    gru_key = jax.random.fold_in(key, 1)
    f_gen, lg_gen = ctx.predict("gru_action", motion, lengths, gru_key)
    f1, lg1 = ctx.predict("gru_action", ctx.motion(gt1), lengths, gru_key)
    f2, _ = ctx.predict("gru_action", ctx.motion(gt2), ds.lengths[gt2], gru_key)
    model = {"fid": metrics.frechet_or_unavailable(f1, f_gen), "kid": metrics.kid(f1, f_gen),
             "accuracy": metrics.accuracy(lg_gen, actions),
             "diversity": metrics.diversity(f_gen, rng, cfg.diversity_pairs),
             "multimodality": metrics.multimodality(f_gen, actions, rng, cfg.multimodality_pairs)}
    real = {"fid": metrics.frechet_or_unavailable(f1, f2), "kid": metrics.kid(f1, f2),
            "accuracy": metrics.accuracy(lg1, actions),
            "diversity": metrics.diversity(f1, rng, cfg.diversity_pairs),
            "multimodality": metrics.multimodality(f1, actions, rng, cfg.multimodality_pairs)}
    if run.has("stylizer"):
        _, lg_style = ctx.predict("stgcn_style", motion, lengths, key)
        _, lg_real = ctx.predict_windows("stgcn_style", gt1, key)
        model["sra"] = metrics.accuracy(lg_style, styles)
        real["sra"] = metrics.accuracy(lg_real, styles)
    return model, real


def independent_check(ctx: Context) -> dict[str, Any]:
    """Generation judged by what shares nothing with training or the evaluators (``evaluation.independent``).

    A hand-feature judge fitted on the real training windows' actions names the action of the real validation
    windows and of ``independent_samples`` generated motions per action (each of the action and length of a random
    training window and, for a run with a stylizer, stylized with another training window of its style, as Table 1
    does); beside it each action's physical statistics of the real
    training windows and of those motions. Per action: {"real", "generated"}: {"recognised", "n"} and
    {"physical": {"real", "generated"}: {statistic: mean}}.
    """
    ds = ctx.ds
    rng = np.random.default_rng(0)
    train, val = ds.train_indices, ds.val_indices
    judge = independent.HandJudge(ds.windows[train], ds.mask[train], ds.action[train])
    out = {}
    for a, name in enumerate(ds.actions):
        pool = train[ds.action[train] == a]
        if not len(pool):
            continue
        real_val = val[ds.action[val] == a]
        picks = rng.choice(pool, int(ctx.cfg.independent_samples))
        generated, stylized = generated_motions(ctx, picks, rng, jax.random.fold_in(jax.random.key(0), a))
        motion = ds.denormalize(generated if stylized is None else stylized)
        mask = ds.mask[picks]
        out[name] = {
            "real": _recognised(judge, ds.windows[real_val], ds.mask[real_val], a),
            "generated": _recognised(judge, motion, mask, a),
            "physical": {"real": _physical_means(ds.windows[pool], ds.mask[pool], ds.spec.fps, ds.height),
                         "generated": _physical_means(motion, mask, ds.spec.fps, ds.height)}}
    return out


def _recognised(judge: independent.HandJudge, windows: np.ndarray, mask: np.ndarray, action: int) -> dict[str, int]:
    got = judge.predict(windows, mask) if len(windows) else np.zeros(0, int)
    return {"recognised": int((got == action).sum()), "n": int(len(windows))}


def _physical_means(windows: np.ndarray, mask: np.ndarray, fps: float, height: float) -> dict[str, float | None]:
    stats = independent.physical(windows, mask, fps, height)
    return {k: (float(np.nanmean(v)) if np.isfinite(v).any() else None) for k, v in stats.items()}


def transfer_pairs(ds: MotionDataset, rng: np.random.Generator, max_contents: int):
    """(content windows, reference windows, target styles) of one replication, over the validation split."""
    val = ds.val_indices
    contents = rng.choice(val, size=min(max_contents, len(val)), replace=False)
    by_style = _by_label(ds.style, val)
    content_idx, ref_idx, target = [], [], []
    for c in contents:
        for s, pool in by_style.items():
            other = pool[ds.window_clip[pool] != ds.window_clip[c]]
            content_idx.append(c)
            ref_idx.append(rng.choice(other if len(other) else pool))
            target.append(s)
    return np.asarray(content_idx), np.asarray(ref_idx), np.asarray(target)


def has_named_row(run) -> bool:
    """Whether Table 2 gets the "style named" row for this run: a learned code per style that its
    reference path does not already use (a label-conditioned run's own row is the named one), and that was trained
    on every style (a style left out of training, train.exclude_styles, has an untrained code)."""
    return run.codes_per_style and not run.label_conditioned and len(run.trained_styles) == len(run.styles)


def transfer_replication(ctx: Context, r: int) -> tuple[dict[str, dict[str, float]], dict[str, Any]]:
    """One replication of Table 2, and its pairs and predictions (the confusion matrices, ``action_tally``):
    {"content", "target", "cra_true", "cra_pred", "sra_true", "sra_pred" (row "model"), "rows": {row: (action
    predictions, style predictions)}}."""
    ds = ctx.ds
    rng = np.random.default_rng(1000 + r)
    key = jax.random.key(1000 + r)
    content, ref, target = transfer_pairs(ds, rng, int(ctx.cfg.transfer_contents))
    unique = np.unique(content)
    f_real, lg_real_act = ctx.predict_windows("stgcn_action", unique, key)
    _, lg_real_sty = ctx.predict_windows("stgcn_style", unique, key)
    same = np.searchsorted(unique, content)  # doing nothing: each content as it is
    rows, predicted = {}, {"no_transfer": (lg_real_act[same].argmax(-1), lg_real_sty[same].argmax(-1))}
    variants = [("model", False, None)] + [(strength_row(a), False, a) for a in extra_strengths(ctx.cfg)]
    if has_named_row(ctx.run):  # ours: the style named, not read from the reference
        variants.append(("named", True, None))
    for row, named, at in variants:
        rows[row], lg_act, lg_sty = _transfer_scores(ctx, content, ref, target, key, f_real, named, at)
        predicted[row] = (lg_act.argmax(-1), lg_sty.argmax(-1))
    half = rng.permutation(len(unique))  # the real row's distance: one half of the contents against the other
    first, second = f_real[half[:len(half) // 2]], f_real[half[len(half) // 2:2 * (len(half) // 2)]]
    skate = window_skating_ratios(ctx, unique)
    real = {"cra": metrics.accuracy(lg_real_act, ds.action[unique]),
            "sra": metrics.accuracy(lg_real_sty, ds.style[unique]),
            "fmd": metrics.frechet_or_unavailable(first, second), "kid": metrics.kid(first, second),
            "skate_ratio": float(skate.mean())}
    identity = {"cra": metrics.accuracy(lg_real_act[same], ds.action[content]),
                "sra": metrics.accuracy(lg_real_sty[same], target),
                "fmd": metrics.frechet_or_unavailable(f_real, f_real[same]), "kid": SELF_KID,
                "skate_ratio": float(skate[same].mean())}
    references = {"skate_ratio": float(window_skating_ratios(ctx, ref).mean())}
    preds = {"content": content, "target": target, "rows": predicted,
             "cra_true": ds.action[content], "cra_pred": predicted["model"][0],
             "sra_true": target, "sra_pred": predicted["model"][1]}
    return {**rows, "real": real, "no_transfer": identity, "references": references}, preds


def action_tally(ds: MotionDataset, preds: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """Table 2 by content action, as counts that add up over replications and runs (``merge_tallies``): per
    action, the pairs, the content windows ('clip@start'), and each row's CRA and SRA hits."""
    content, target = preds["content"], preds["target"]
    actions = ds.action[content]
    out = {}
    for a in np.unique(actions).tolist():
        sel = actions == a
        windows = {f"{ds.clip_names[ds.window_clip[w]]}@{int(ds.window_start[w])}" for w in content[sel].tolist()}
        entry: dict[str, Any] = {"pairs": int(sel.sum()), "windows": sorted(windows)}
        for row, (act, sty) in preds["rows"].items():
            entry[row] = {"cra": int((act[sel] == a).sum()), "sra": int((sty[sel] == target[sel]).sum())}
        out[ds.actions[a]] = entry
    return out


def merge_tallies(tallies: list[dict[str, dict[str, Any]]], actions: list[str]) -> dict[str, dict[str, Any]]:
    """The sum of ``action_tally`` counts (pairs and hits added, windows joined), in the order of `actions`: over the
    replications of a run, or over the runs of a group (of other validation splits: pooled)."""
    out: dict[str, dict[str, Any]] = {}
    for tally in tallies:
        for action, entry in tally.items():
            total = out.setdefault(action, {"pairs": 0, "windows": []})
            total["pairs"] += entry["pairs"]
            total["windows"] = sorted(set(total["windows"]) | set(entry["windows"]))
            for row, hits in entry.items():
                if isinstance(hits, dict):
                    got = total.setdefault(row, {"cra": 0, "sra": 0, "pairs": 0})
                    got["cra"] += hits["cra"]
                    got["sra"] += hits["sra"]
                    got["pairs"] += hits.get("pairs", entry["pairs"])
    return {a: out[a] for a in list(actions) + [a for a in out if a not in actions] if a in out}


def window_skating_ratios(ctx: Context, indices: np.ndarray) -> np.ndarray:
    """The GMD foot-skate ratio (``contacts.skating_ratio``) of the dataset's windows `indices`, kept per window."""
    ds = ctx.ds
    return ctx.per_window("skating_ratio", indices, lambda w: (contacts.skating_ratio(
        ds.windows[w], ds.spec.fps, ds.height, ds.lengths[w]),))[0]


def _transfer_scores(ctx: Context, content: np.ndarray, ref: np.ndarray, target: np.ndarray, key: jax.Array,
                     f_real: np.ndarray, named: bool = False,
                     at: float | None = None) -> tuple[dict[str, float], np.ndarray, np.ndarray]:
    """CRA, SRA and FMD of the (content, reference) pairs' results at strength `at` (the evaluation's when None),
    meant to be in styles `target`, and the action and style evaluators' logits."""
    f_out, lg_act, lg_sty, skate = _pair_predictions(ctx, content, ref, key, named, at)
    scores = {"cra": metrics.accuracy(lg_act, ctx.ds.action[content]), "sra": metrics.accuracy(lg_sty, target),
              "fmd": metrics.frechet_or_unavailable(f_real, f_out), "kid": metrics.kid(f_real, f_out),
              "skate_ratio": float(skate.mean())}
    return scores, lg_act, lg_sty


def _pair_predictions(ctx: Context, content: np.ndarray, ref: np.ndarray, key: jax.Array, named: bool,
                      at: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The action ST-GCN's features and logits, the style ST-GCN's logits and the GMD foot-skate ratio
    (``contacts.skating_ratio``) of each pair's result.

    A pair's result is the same in every replication and the ST-GCNs are deterministic, so each distinct (content,
    reference) pair is stylized and scored once per evaluation and kept (``Context.per_window``, keyed by content *
    windows + reference): where the validation split is small (Xia: 50 windows), the replications draw the same
    pairs again and again. Both networks run in ``batching.BATCH``-row batches whatever the number of new pairs, so
    that a pair's figures do not depend on which replication first drew it.
    """
    n = len(ctx.ds.windows)

    def compute(pairs: np.ndarray) -> tuple[np.ndarray, ...]:
        c, r = np.divmod(pairs, n)
        out = stylize_pairs(ctx, c, r, named, size=batching.BATCH, at=at)
        lengths = ctx.ds.lengths[c]
        f_act, lg_act = ctx.predict("stgcn_action", out, lengths, key, batching.BATCH)
        _, lg_sty = ctx.predict("stgcn_style", out, lengths, key, batching.BATCH)
        skate = contacts.skating_ratio(ctx.run.denormalize(out), ctx.ds.spec.fps, ctx.ds.height, lengths)
        return f_act, lg_act, lg_sty, skate

    name = ("pairs_named" if named else "pairs") + ("" if at is None else f"@{at:g}")
    return ctx.per_window(name, content.astype(np.int64) * n + ref, compute)


def ground_truth_replication(ctx: Context, r: int) -> dict[str, float] | None:
    """Synthetic only: per-joint position error of transfers against the true rendering, and of doing nothing."""
    ds = ctx.ds
    if ds.spec.dataset != "synthetic":
        return None
    rng = np.random.default_rng(2000 + r)
    val = ds.val_indices
    contents = rng.choice(val, size=min(int(ctx.cfg.transfer_contents), len(val)), replace=False)
    # The window of (group, style, start) for every validation window.
    lookup = {(int(ds.clip_group[ds.window_clip[w]]), int(ds.style[w]), int(ds.window_start[w])): w for w in val}
    by_style = _by_label(ds.style, val)
    content_idx, ref_idx, gt_idx = [], [], []
    for c in contents:
        group = int(ds.clip_group[ds.window_clip[c]])
        target = int(rng.choice([s for s in by_style if s != int(ds.style[c])]))
        gt = lookup.get((group, target, int(ds.window_start[c])))
        if gt is None:
            continue
        pool = by_style[target]
        other = pool[ds.clip_group[ds.window_clip[pool]] != group]  # a reference of another content
        content_idx.append(c)
        ref_idx.append(rng.choice(other if len(other) else pool))
        gt_idx.append(gt)
    if not content_idx:
        return None
    content_idx, ref_idx, gt_idx = map(np.asarray, (content_idx, ref_idx, gt_idx))
    out = ctx.run.denormalize(stylize_pairs(ctx, content_idx, ref_idx))
    gt = ds.windows[gt_idx]
    mask = ds.mask[content_idx] & ds.mask[gt_idx]

    def mpjpe(a):
        err = np.linalg.norm(a - gt, axis=-1).mean(-1)  # [N, T]
        return float((err * mask).sum() / mask.sum())

    transfer, identity = mpjpe(out), mpjpe(ds.windows[content_idx])
    return {"transfer_mpjpe": transfer, "no_transfer_mpjpe": identity,
            "transfer_mpjpe_rel_height": transfer / ds.height, "no_transfer_mpjpe_rel_height": identity / ds.height}

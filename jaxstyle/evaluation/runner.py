"""eval.py's library: evaluate one checkpoint, write metrics.json and report.md, compare checkpoints."""

from __future__ import annotations

import json
import pathlib
import time
from typing import Any

import numpy as np
from absl import logging

from jaxstyle import inference, render
from jaxstyle.data import cache
from jaxstyle.evaluation import evaluators as evaluators_lib
from jaxstyle.evaluation import metrics, protocol, report
from jaxstyle.evaluation.statistics import summarize
from jaxstyle.progress import Progress
from jaxstyle.training.metrics import quiet_libraries
from jaxstyle.training.run_files import RunError


def _number(value) -> float | None:
    """A replication's value for metrics.json: the number, or None (null) where it has none."""
    if isinstance(value, metrics.Unavailable) or value is None or not np.isfinite(float(value)):
        return None
    return float(value)


def _summaries(records: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    keys = records[0].keys()
    return {k: {**summarize([r[k] for r in records]), "values": [_number(r[k]) for r in records]} for k in keys}


def _collect(per_rep: list[dict[str, dict[str, float]]]) -> dict[str, dict[str, dict[str, Any]]]:
    return {row: _summaries([rep[row] for rep in per_rep]) for row in per_rep[0]}


def eval_settings_key(cfg) -> str:
    settings = json.loads(cfg.to_json_best_effort())
    # the extra strengths as their rows: "1.5,1.25" and "1.25, 1.5" are one setting
    settings["extra_strengths"] = ",".join(sorted(f"{a:g}" for a in protocol.extra_strengths(cfg)))
    for name, default in (("strength", 1.0), ("weights", "average"), ("extra_strengths", "")):
        if settings.get(name) == default:  # the default keeps the key it had before the setting existed
            del settings[name]
    return cache.key_of(settings)


def evaluators_directory(run: inference.Run, ds, cfg, cache_dir: str | None = None,
                         evaluators_dir: str | None = None) -> pathlib.Path:
    """The folder of a run's evaluators: `evaluators_dir` or cfg.evaluators_dir when set, else the
    default folder of its split under the cache root (`cache_dir`, the run's config.cache_dir, or the default
    cache)."""
    if evaluators_dir or cfg.evaluators_dir:
        return pathlib.Path(evaluators_dir or cfg.evaluators_dir)
    cache_root = pathlib.Path(cache_dir or run.config.get("cache_dir") or cache.default_cache_dir())
    return evaluators_lib.default_directory(cache_root, ds, cfg)


def evaluate(ckpt: str | pathlib.Path, cfg, cache_dir: str | None = None, data_dir: str | None = None,
             evaluators_dir: str | None = None, progress: bool = True, write: bool = True,
             run: inference.Run | None = None) -> dict[str, Any]:
    """Runs the protocol on a checkpoint directory (`run`: the run already loaded from it with cfg.weights);
    returns (and writes) the results."""
    quiet_libraries()
    protocol.extra_strengths(cfg)  # a bad setting ends here, before any evaluator is trained
    ckpt = pathlib.Path(ckpt)
    start = time.perf_counter()
    if run is None:
        run = inference.load_run(ckpt, weights=cfg.weights)
    ds = inference.load_dataset(run, cache_dir, data_dir)
    if len(ds.val_indices) == 0:
        raise RunError(f"{ckpt}: the run's split has no validation windows; nothing to evaluate on")
    directory = evaluators_directory(run, ds, cfg, cache_dir, evaluators_dir)
    t0 = time.perf_counter()
    evs = evaluators_lib.get_evaluators(ds, cfg, directory, progress)
    evaluator_seconds = time.perf_counter() - t0
    ctx = protocol.Context(run, ds, evs, cfg)
    n = int(cfg.replications)
    t1 = time.perf_counter()
    gen_reps, tr_reps, gt_reps, confusion, by_action = _replications(ctx, n, progress)
    results: dict[str, Any] = {
        "checkpoint": str(ckpt), "step": run.step, "weights": run.weights, "dataset": ds.spec.dataset, "dataset_key": ds.key,
        "synthetic": ds.spec.dataset == "synthetic", "replications": n, "height": ds.height,
        "train_windows": int(len(ds.train_indices)), "val_windows": int(len(ds.val_indices)),
        "transfer_contents": int(cfg.transfer_contents), "strength": protocol.strength(cfg),
        "protocol": protocol.VERSION, "generation_samples": protocol.generation_sample_count(ds, cfg),
        "generation_samples_heldout": protocol.generation_sample_count(ds, cfg, ds.val_indices),
        "eval_settings": eval_settings_key(cfg),
        "styles": list(ds.styles), "actions": list(ds.actions),
        "evaluators": {name: {"val_accuracy": e.meta["val_accuracy"], "train_accuracy": e.meta["train_accuracy"],
                              "dir": str(directory / name), "network": e.meta["network"],
                              "stgcn_width": e.meta.get("stgcn_width"),
                              "definition": evaluators_lib.recorded_definition(e.meta)} for name, e in evs.items()},
        "stgcn_width": evaluators_lib.stgcn_width(cfg),
        "generation": _collect(gen_reps) if gen_reps else None,
        "transfer": _collect(tr_reps) if tr_reps else None,
        "transfer_by_action": by_action,
        "ground_truth": _summaries(gt_reps) if gt_reps else None,
        "independent": protocol.independent_check(ctx) if run.has("generator") else None,
        "confusion": {k: v.tolist() for k, v in confusion.items()} if tr_reps else None,
        "seconds": {"evaluators": round(evaluator_seconds, 1), "protocol": round(time.perf_counter() - t1, 1),
                    "total": round(time.perf_counter() - start, 1)},
    }
    if write:
        write_outputs(results, ctx)
    return results


def _replications(ctx: protocol.Context, n: int, progress: bool):
    """The per-replication values of generation, transfer and ground truth, the summed confusion and the transfer
    tallies by content action (``protocol.action_tally``, summed; None without a stylizer)."""
    ds, run = ctx.ds, ctx.run
    gen_reps, tr_reps, gt_reps, tallies = [], [], [], []
    confusion = {"cra": np.zeros((len(ds.actions),) * 2, np.int64), "sra": np.zeros((len(ds.styles),) * 2, np.int64)}
    bar = Progress(n, progress, desc="replications", unit="replication")
    for r in range(n):
        if run.has("generator"):
            gen_reps.append(protocol.generation_replication(ctx, r))
        if run.has("stylizer"):
            values, preds = protocol.transfer_replication(ctx, r)
            tr_reps.append(values)
            confusion["cra"] += metrics.confusion(preds["cra_pred"], preds["cra_true"], len(ds.actions))
            confusion["sra"] += metrics.confusion(preds["sra_pred"], preds["sra_true"], len(ds.styles))
            tallies.append(protocol.action_tally(ds, preds))
            gt = protocol.ground_truth_replication(ctx, r)
            if gt is not None:
                gt_reps.append(gt)
        bar.update(1)
        if not bar.shown:
            logging.info("replication %d/%d done", r + 1, n)
    bar.close()
    return gen_reps, tr_reps, gt_reps, confusion, protocol.merge_tallies(tallies, list(ds.actions)) if tallies else None


def write_outputs(results: dict[str, Any], ctx: protocol.Context) -> None:
    """metrics.json, report.md and its pictures in the checkpoint directory."""
    out = pathlib.Path(results["checkpoint"])
    images = {}
    report.plot_replications(results, out / "report_replications.png")
    images["replications"] = "report_replications.png"
    if results.get("confusion"):
        report.plot_confusion(np.asarray(results["confusion"]["cra"]), results["actions"],
                              "CRA: content action (rows) vs ST-GCN prediction", out / "report_confusion_cra.png")
        report.plot_confusion(np.asarray(results["confusion"]["sra"]), results["styles"],
                              "SRA: reference style (rows) vs ST-GCN prediction", out / "report_confusion_sra.png")
        images["confusion_cra"] = "report_confusion_cra.png"
        images["confusion_sra"] = "report_confusion_sra.png"
        _examples(ctx, out / "report_examples.png", int(ctx.cfg.examples))
        images["examples"] = "report_examples.png"
    tmp = out / "metrics.json.partial"
    tmp.write_text(json.dumps(results, indent=1) + "\n")
    tmp.replace(out / "metrics.json")
    (out / "report.md").write_text(report.markdown_report(results, images) + "\n")


def _examples(ctx: protocol.Context, path: pathlib.Path, count: int) -> None:
    """A frame strip: for a few validation contents, the content, the reference and the stylized result."""
    ds, run = ctx.ds, ctx.run
    rng = np.random.default_rng(0)
    content, ref, target = protocol.transfer_pairs(ds, rng, max(count, 1))
    pick = rng.choice(len(content), size=min(count, len(content)), replace=False)
    content, ref, target = content[pick], ref[pick], target[pick]
    code = run.style_code(ctx.motion(ref), ds.mask[ref], ds.style[ref])
    out = run.denormalize(run.inject(ctx.motion(content), code, ds.mask[content]))
    rows, titles = [], []
    for k in range(len(content)):
        n = int(ds.lengths[content[k]])
        rows += [ds.windows[content[k], :n], ds.windows[ref[k], :int(ds.lengths[ref[k]])], out[k, :n]]
        titles += [f"content: {ds.styles[ds.style[content[k]]]} {ds.actions[ds.action[content[k]]]}",
                   f"reference: {ds.styles[ds.style[ref[k]]]}", f"result: -> {ds.styles[target[k]]}"]
    render.frame_strip(rows, path, titles=titles, frames=6,
                       suptitle="SYNTHETIC DATA" if ds.spec.dataset == "synthetic" else "")


def is_current(previous: dict[str, Any], run: inference.Run, cfg) -> bool:
    """Whether a metrics.json's results are those an evaluation of `run` with `cfg` would compute now: the same
    step, settings and protocol version, and every row the run gets (a run with the "named" transfer row: older
    metrics.json files lack it)."""
    rows_missing = bool(protocol.has_named_row(run) and previous.get("transfer")
                        and "named" not in previous["transfer"])
    return (previous.get("eval_settings") == eval_settings_key(cfg) and previous.get("step") == run.step
            and previous.get("protocol") == protocol.VERSION and not rows_missing)


def load_or_evaluate(ckpt: str | pathlib.Path, cfg, reuse: bool = True, **kwargs) -> dict[str, Any]:
    """The checkpoint's metrics.json when it is current (`is_current`), else a fresh evaluation."""
    path = pathlib.Path(ckpt) / "metrics.json"
    run = None
    if reuse and path.is_file():
        try:
            previous = json.loads(path.read_text())
            run = inference.load_run(ckpt, weights=cfg.weights)
            if is_current(previous, run, cfg):
                logging.info("%s: using its metrics.json (step %d, same settings)", ckpt, run.step)
                return previous
        except (json.JSONDecodeError, RunError, KeyError):
            pass
    return evaluate(ckpt, cfg, run=run, **kwargs)

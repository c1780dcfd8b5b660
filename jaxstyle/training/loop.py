"""The training loop: ``train(config, workdir)``.

Both branches (generator and stylizer) see the same balanced batch at every
step, each through its own jitted step. Batch ``s`` and the keys of step ``s``
are pure functions of (seed, s), so a run resumed from a checkpoint continues
exactly as if it had never stopped (bit-identical on CPU).
"""

from __future__ import annotations

import json
import math
import pathlib
import time
from typing import Any

import jax
import ml_collections
import numpy as np
from absl import logging

from jaxstyle import data
from jaxstyle.data import augment, pairs
from jaxstyle.data.sampler import BalancedSampler
from jaxstyle.models import ModelConfig
from jaxstyle.training import run_files, sharding, state
from jaxstyle.training.checkpoint import Checkpoints
from jaxstyle.training.feature_eval import feature_separation
from jaxstyle.training.logs import quiet_libraries
from jaxstyle.training.losses_config import LossConfig
from jaxstyle.training.metrics import MetricsWriter, Progress, format_terms, plot_loss_curves
from jaxstyle.training.steps import cross_partner, train_step_for


class TrainingError(RuntimeError):
    """Training cannot go on; the message names the step and the cause, and what was kept."""


def enabled_branches(config: ml_collections.ConfigDict) -> list[str]:
    branches = [b for b in state.BRANCHES if bool(config.train[b])]
    if not branches:
        raise ValueError("both branches are switched off: set config.train.generator or config.train.stylizer")
    return branches


def load_data(config: ml_collections.ConfigDict) -> data.MotionDataset:
    """The dataset of a config (from the cache when possible)."""
    return data.load(data.DataSpec.from_config(config), config.cache_dir or None)


def prepare_workdir(workdir: pathlib.Path, config, ds) -> None:
    """Writes the run files, or checks that an existing run directory belongs to this config."""
    if (workdir / "config.json").is_file():
        saved = run_files.read_config(workdir)
        info = run_files.read_dataset_info(workdir)
        structural = run_files.config_differences(saved, config, ("model", "dataset"))
        data_changed = info.get("key") != ds.key
        if structural or data_changed:
            reasons = structural + (["the preprocessed data (cache key "
                                     f"{info.get('key')} -> {ds.key}: other files or data settings)"]
                                    if data_changed else [])
            raise TrainingError(
                f"{workdir} holds a run of an incompatible config: " + "; ".join(reasons)
                + ". Resume with the original config, or pass a new --workdir.")
        others = run_files.config_differences(saved, config)
        if others:
            logging.warning("resuming %s with changed settings: %s", workdir, "; ".join(others))
        (workdir / "config.json").write_text(config.to_json_best_effort(indent=1, sort_keys=True) + "\n")
        return
    if jax.process_index() == 0:
        run_files.write(workdir, config, ds)


def train(config: ml_collections.ConfigDict, workdir: str | pathlib.Path) -> dict[str, Any]:
    """Trains the enabled branches to config.train.num_steps; returns the final metrics."""
    workdir = pathlib.Path(workdir)
    quiet_libraries()
    logging.info("JAX process %d of %d, local devices: %s", jax.process_index(), jax.process_count(),
                 jax.local_devices())
    logging.info("config:\n%s", config)
    tc = config.train
    branches = enabled_branches(config)
    mirror_p = float(tc.mirror)
    augment.mirror_flags(int(config.seed), 0, 1, mirror_p)  # rejects a bad probability before any work
    ModelConfig.from_config(config)  # rejects bad sizes before any data work
    ds = load_data(config)
    loss_cfg = LossConfig.from_config(config, ds.std)
    model_cfg = run_files.model_config(config, ds.actions, ds.styles)
    logging.info("data: %s%s, %d training and %d validation windows (cache %s)", ds.spec.dataset,
                 " (SYNTHETIC)" if ds.spec.dataset == "synthetic" else "", len(ds.train_indices),
                 len(ds.val_indices), "hit" if ds.cache_hit else f"built in {ds.entry}")
    sampler = BalancedSampler(ds.train_indices, ds.style, ds.action, int(tc.batch_size), int(config.seed))
    mesh = sharding.make_mesh()
    sharding.check_batch_size(int(tc.batch_size), mesh)
    prepare_workdir(workdir, config, ds)

    graphdefs, train_state, steps = {}, {}, {}
    for branch in branches:
        graphdef, params = state.create(branch, model_cfg, int(config.seed))
        tx, steps[branch] = train_step_for(branch, graphdef, float(tc.learning_rate), float(tc.grad_clip),
                                           loss_cfg)
        graphdefs[branch] = graphdef
        train_state[branch] = {"params": params, "opt_state": tx.init(params)}
    train_state = sharding.replicate(train_state, mesh)

    ckpt = Checkpoints(workdir, keep=int(tc.keep_checkpoints))
    start = 0
    latest = ckpt.latest_step()
    if latest is not None:
        target = {"step": np.asarray(0, np.int64), **train_state}
        try:
            restored = ckpt.restore(latest, target)
        except Exception as e:  # orbax raises many types for a mismatched tree
            raise TrainingError(f"{ckpt.directory}/{latest}: the checkpoint does not fit this config's "
                                f"networks or optimizer ({type(e).__name__}: {str(e)[:300]}). Resume with the original "
                                "config, or pass a new --workdir.") from None
        start = int(restored.pop("step"))
        train_state = sharding.replicate(restored, mesh)
        logging.info("resumed from %s at step %d", ckpt.directory / str(latest), start)

    pair_table = pairs.pair_table(ds) if "stylizer" in branches and loss_cfg.pair else None
    writer = MetricsWriter(workdir, enabled=jax.process_index() == 0)
    progress = Progress(int(tc.num_steps), start, bool(tc.progress_bar) and jax.process_index() == 0)
    last_good = latest
    window: list[dict[str, float]] = []
    tick, tick_step = time.perf_counter(), start
    summary: dict[str, Any] = {}
    try:
        with jax.set_mesh(mesh):
            for step in range(start, int(tc.num_steps)):
                idx = sampler.batch(step)
                x, flip = ds.motion(idx), None
                if mirror_p > 0:
                    flip = augment.mirror_flags(int(config.seed), step, len(idx), mirror_p)
                    x = np.where(flip[:, None, None, None], ds.normalize(augment.mirror(ds.windows[idx])), x)
                host = {"motion": x, "mask": ds.mask[idx], "style": ds.style[idx], "action": ds.action[idx]}
                if pair_table is not None:
                    host.update(pairs.batch_targets(pair_table, ds, idx, idx[np.asarray(cross_partner(len(idx)))],
                                                    flip))
                batch = sharding.shard_batch(host, mesh)
                values: dict[str, float] = {}
                for branch in branches:
                    key = jax.random.fold_in(state.branch_key(int(config.seed), branch), step)
                    p, o, terms = steps[branch](train_state[branch]["params"],
                                                train_state[branch]["opt_state"], batch, key)
                    train_state[branch] = {"params": p, "opt_state": o}
                    values.update({f"{branch}/{k}": float(v) for k, v in jax.device_get(terms).items()})
                _check_finite(values, step + 1, last_good, ckpt.directory)
                window.append(values)
                done = step + 1
                progress.update(format_terms({k: v for k, v in values.items() if k.endswith("/loss")}))
                if done % int(tc.log_every) == 0 or done == int(tc.num_steps):
                    now = time.perf_counter()
                    rate = (done - tick_step) / max(now - tick, 1e-9)
                    mean = {k: float(np.mean([w[k] for w in window])) for k in window[0]}
                    logging.info("step %d/%d  %s  (%.2f steps/s)", done, int(tc.num_steps),
                                 format_terms(mean), rate)
                    writer.write(done, {**mean, "steps_per_sec": rate})
                    summary.update(mean)
                    window, tick, tick_step = [], now, done
                if "stylizer" in branches and (done % int(tc.eval_every) == 0 or done == int(tc.num_steps)):
                    sep = feature_separation(graphdefs["stylizer"], train_state["stylizer"]["params"], ds)
                    logging.info("step %d  validation nearest-class-mean accuracy: style features by style "
                                 "%.3f, content features by action %.3f", done, sep["style_ncm"], sep["action_ncm"])
                    writer.write(done, {f"eval/{k}": v for k, v in sep.items()})
                    summary.update({f"eval/{k}": v for k, v in sep.items()})
                if done % int(tc.checkpoint_every) == 0 or done == int(tc.num_steps):
                    ckpt.save(done, {"step": np.asarray(done, np.int64), **train_state})
                    last_good = done
    finally:
        progress.close()
        ckpt.close()
    summary["step"] = max(int(tc.num_steps), start)
    if jax.process_index() == 0:
        records = writer.read()
        last: dict[str, Any] = {}
        for record in records:  # a resumed run that had nothing left to do still reports its last values
            last.update({k: v for k, v in record.items() if k != "step"})
        summary = {**last, **summary}
        plot_loss_curves(records, workdir / "loss_curves.png")
        (workdir / "train_summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    return summary


def _check_finite(values: dict[str, float], step: int, last_good: int | None, directory) -> None:
    for name, value in values.items():
        if not math.isfinite(value):
            kept = (f"the last good checkpoint (step {last_good}) is intact in {directory}"
                    if last_good is not None else "no checkpoint had been written yet")
            what = "gradient norm" if name.endswith("grad_norm") else "loss term"
            raise TrainingError(f"step {step}: the {what} '{name}' is {value}; training stopped and "
                                f"{kept}. Lower --config.train.learning_rate or check the data.")

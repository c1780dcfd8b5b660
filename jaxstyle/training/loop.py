"""The training loop: ``train(config, workdir)``.

Both branches (generator and stylizer) see the same balanced batch at every step. Consecutive steps of both run in
one jitted call (a chunk, see steps.make_train_chunk) while the host prepares the next chunk's batches; the loss
terms stay on the device until a log, evaluation or checkpoint step needs them. Batch ``s`` and the keys of step
``s`` are pure functions of (seed, s), so a run resumed from a checkpoint continues exactly as if it had never
stopped (bit-identical on CPU).
"""

from __future__ import annotations

import dataclasses
import json
import math
import pathlib
import time
from typing import Any, Callable

import jax
import ml_collections
import numpy as np
from absl import logging

from jaxstyle import compilation, data
from jaxstyle.progress import Progress
from jaxstyle.data import pairs
from jaxstyle.data.sampler import BalancedSampler
from jaxstyle.models import ModelConfig
from jaxstyle.training import latent_prior, run_files, sharding, state
from jaxstyle.training.checkpoint import Checkpoints
from jaxstyle.training.feature_eval import feature_separation
from jaxstyle.training.metrics import quiet_libraries
from jaxstyle.training.losses_config import LossConfig
from jaxstyle.training.metrics import MetricsWriter, format_terms, plot_loss_curves
from jaxstyle.training.steps import check_ema, start_average, train_chunk_for
from jaxstyle.training.terms import check_weights, cross_partner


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


# Most train steps per jitted call. Chunks end at every log, evaluation and checkpoint step,
# so their length divides all those intervals (and the first step of a resumed run).
STEPS_PER_CALL = 10


@dataclasses.dataclass
class _Session:
    """Everything one call of ``train`` works with."""

    config: ml_collections.ConfigDict
    branches: list[str]
    ds: data.MotionDataset
    sampler: BalancedSampler
    mesh: jax.sharding.Mesh
    graphdefs: dict[str, Any]
    chunk: Callable
    train_state: dict[str, Any]
    ckpt: Checkpoints
    start: int
    last_good: int | None
    pair_table: pairs.PairTable | None
    writer: MetricsWriter
    progress: Progress
    summary: dict[str, Any] = dataclasses.field(default_factory=dict)

    @property
    def num_steps(self) -> int:
        return int(self.config.train.num_steps)


def train(config: ml_collections.ConfigDict, workdir: str | pathlib.Path) -> dict[str, Any]:
    """Trains the enabled branches to config.train.num_steps; returns the final metrics."""
    workdir = pathlib.Path(workdir)
    quiet_libraries()
    session = _setup(config, workdir)
    try:
        with jax.set_mesh(session.mesh):
            _run(session)
    finally:
        session.progress.close()
        session.ckpt.close()
    return _finish(session, workdir)


def _setup(config: ml_collections.ConfigDict, workdir: pathlib.Path) -> _Session:
    """Data, sampler, mesh, networks, optimizer state (restored when the workdir has a checkpoint)."""
    logging.info("JAX process %d of %d, local devices: %s", jax.process_index(), jax.process_count(),
                 jax.local_devices())
    logging.info("config:\n%s", config)
    tc = config.train
    branches = enabled_branches(config)
    ModelConfig.from_config(config)  # rejects bad sizes before any data work
    ema = check_ema(float(tc.ema))  # and a bad average
    if "stylizer" in branches:
        check_weights(LossConfig.from_config(config))  # and a stylizer with nothing to learn
    ds = load_data(config)
    loss_cfg = LossConfig.from_config(config, ds.std)
    model_cfg = run_files.model_config(config, ds.actions, ds.styles)
    logging.info("data: %s%s, %d training and %d validation windows (cache %s)", ds.spec.dataset,
                 " (SYNTHETIC)" if ds.spec.dataset == "synthetic" else "", len(ds.train_indices),
                 len(ds.val_indices), "hit" if ds.cache_hit else f"built in {ds.entry}")
    train = run_files.training_windows(config, ds)
    if len(train) < len(ds.train_indices):
        logging.info("train.exclude_styles=%r: %d of the %d training windows are drawn", str(tc.exclude_styles),
                     len(train), len(ds.train_indices))
    sampler = BalancedSampler(train, ds.style, ds.action, int(tc.batch_size), int(config.seed))
    mesh = sharding.make_mesh()
    sharding.check_batch_size(int(tc.batch_size), mesh)
    prepare_workdir(workdir, config, ds)
    compilation.use_persistent_cache(config.cache_dir or None)

    graphdefs, train_state = {}, {}
    for branch in branches:
        graphdefs[branch], params = state.create(branch, model_cfg, int(config.seed))
        train_state[branch] = {"params": params}
    tx, chunk = train_chunk_for(tuple(graphdefs.items()), float(tc.learning_rate), float(tc.grad_clip),
                                loss_cfg, int(config.seed), ema)
    for branch in branches:
        train_state[branch]["opt_state"] = tx.init(train_state[branch]["params"])
        if ema:
            train_state[branch]["ema"] = start_average(train_state[branch]["params"])
    ckpt = Checkpoints(workdir, keep=int(tc.keep_checkpoints))
    start, train_state = _restore(ckpt, sharding.replicate(train_state, mesh), mesh)
    return _Session(
        config=config, branches=branches, ds=ds, sampler=sampler, mesh=mesh, graphdefs=graphdefs, chunk=chunk,
        train_state=train_state, ckpt=ckpt, start=start, last_good=start or None,
        pair_table=pairs.pair_table(ds) if "stylizer" in branches and loss_cfg.pair else None,
        writer=MetricsWriter(workdir, enabled=jax.process_index() == 0),
        progress=Progress(int(tc.num_steps), jax.process_index() == 0, initial=start))


def _restore(ckpt: Checkpoints, train_state: dict[str, Any], mesh) -> tuple[int, dict[str, Any]]:
    """(first step, state): the latest checkpoint's, or (0, the fresh state) when there is none."""
    latest = ckpt.latest_step()
    if latest is None:
        return 0, train_state
    target = ckpt.restore_target(latest, train_state)
    started = [b for b, entry in train_state.items() if "ema" in entry and "ema" not in target[b]]
    for branch in started:
        logging.warning("%s/%d holds no running average of the %s's weights; train.ema starts it from the "
                        "weights of that step", ckpt.directory, latest, branch)
    try:
        restored = ckpt.restore(latest, target)
    except Exception as e:  # orbax raises many types for a mismatched tree
        raise TrainingError(f"{ckpt.directory}/{latest}: the checkpoint does not fit this config's "
                            f"networks or optimizer ({type(e).__name__}: {str(e)[:300]}). Resume with the original "
                            "config, or pass a new --workdir.") from None
    start = int(restored.pop("step"))
    logging.info("resumed from %s at step %d", ckpt.directory / str(latest), start)
    for branch in train_state:
        if branch in started:  # train.ema switched on while resuming: the average starts from these weights
            restored[branch]["ema"] = start_average(restored[branch]["params"])
        elif "ema" not in train_state[branch]:  # switched off: the saved average is left behind
            restored[branch].pop("ema", None)
    return start, sharding.replicate(restored, mesh)


def chunk_length(tc: ml_collections.ConfigDict, start: int, evaluate: bool, most: int = STEPS_PER_CALL) -> int:
    """Steps per jitted call: the largest divisor (at most `most`) of every interval and of `start`."""
    intervals = [int(tc.log_every), int(tc.checkpoint_every), int(tc.num_steps), start]
    if evaluate:
        intervals.append(int(tc.eval_every))
    g = math.gcd(*intervals)
    return max(d for d in range(1, most + 1) if g % d == 0)


def _run(s: _Session) -> None:
    """The steps from s.start to num_steps, in chunks; metrics are fetched only where something is done."""
    tc = s.config.train
    k = chunk_length(tc, s.start, "stylizer" in s.branches)
    pending: list[Any] = []
    window: dict[str, list[np.ndarray]] = {}
    timer = [time.perf_counter(), s.start]  # the last log's time and step
    for first in range(s.start, s.num_steps, k):
        steps = np.arange(first, first + k, dtype=np.int32)
        s.train_state, metrics = s.chunk(s.train_state, _chunk_batches(s, steps), steps)
        pending.append(metrics)
        done = first + k
        log, ckpt = _due(done, tc.log_every, s.num_steps), _due(done, tc.checkpoint_every, s.num_steps)
        evaluate = "stylizer" in s.branches and _due(done, tc.eval_every, s.num_steps)
        if not (log or ckpt or evaluate):
            s.progress.update(k)
            continue
        values = _fetch(pending, done - k * len(pending), s)
        pending = []
        for name, v in values.items():
            window.setdefault(name, []).append(v)
        s.progress.update(k, format_terms({n: float(v[-1]) for n, v in values.items() if n.endswith("/loss")}))
        if log:
            _log(s, done, window, timer)
            window = {}
        if evaluate:
            _evaluate(s, done)
        if ckpt:
            _fit_latent_prior(s)
            s.ckpt.save(done, {"step": np.asarray(done, np.int64), **s.train_state})
            s.last_good = done


def _fit_latent_prior(s: _Session) -> None:
    """Before a checkpoint, the generator's prior fitted to the training windows (model.latent_prior="fitted")."""
    if "generator" not in s.branches or s.config.model.latent_prior != "fitted":
        return
    g = dict(s.train_state["generator"])
    train = run_files.training_windows(s.config, s.ds)
    for weights in ("params", "ema"):  # the average's prior is fitted to what the average encodes
        if weights in g:
            g[weights] = sharding.replicate(latent_prior.refit(s.graphdefs["generator"], g[weights], s.ds, train),
                                            s.mesh)
    s.train_state["generator"] = g


def _used_weights(branch_state: dict[str, Any]):
    """The weights a run is used with: the running average (train.ema) where there is one, else the last."""
    return branch_state.get("ema", branch_state["params"])


def _due(done: int, every, num_steps: int) -> bool:
    return done % int(every) == 0 or done == num_steps


def _chunk_batches(s: _Session, steps: np.ndarray) -> dict[str, jax.Array]:
    """The batches of `steps` stacked [K, B, ...] and placed on the mesh (split along B)."""
    ds, batches = s.ds, []
    for t in steps:
        idx = s.sampler.batch(int(t))
        batch = {"motion": ds.normalize(ds.windows[idx]), "mask": ds.mask[idx], "style": ds.style[idx],
                 "action": ds.action[idx]}
        if s.pair_table is not None:
            batch.update(pairs.batch_targets(s.pair_table, ds, idx, idx[np.asarray(cross_partner(len(idx)))]))
        batches.append(batch)
    stacked = {k: np.stack([b[k] for b in batches]) for k in batches[0]}
    return sharding.shard_batch(stacked, s.mesh, axis=1)


def _fetch(pending: list[Any], first: int, s: _Session) -> dict[str, np.ndarray]:
    """The metrics of the pending chunks on the host, {'branch/term': [steps]}; stops at a non-finite one."""
    values: dict[str, list[np.ndarray]] = {}
    for metrics in jax.device_get(pending):
        for branch, terms in metrics.items():
            for term, v in terms.items():
                values.setdefault(f"{branch}/{term}", []).append(np.asarray(v, np.float64))
    joined = {name: np.concatenate(v) for name, v in values.items()}
    for i in range(len(next(iter(joined.values())))):
        _check_finite({name: float(v[i]) for name, v in joined.items()}, first + i + 1, s.last_good,
                      s.ckpt.directory)
    return joined


def _log(s: _Session, done: int, window: dict[str, list[np.ndarray]], timer: list) -> None:
    """Writes the mean of every term since the last log, and the steps per second."""
    now = time.perf_counter()
    rate = (done - timer[1]) / max(now - timer[0], 1e-9)
    mean = {name: float(np.mean(np.concatenate(v))) for name, v in window.items()}
    logging.info("step %d/%d  %s  (%.2f steps/s)", done, s.num_steps, format_terms(mean), rate)
    s.writer.write(done, {**mean, "steps_per_sec": rate})
    s.summary.update(mean)
    timer[:] = [now, done]


def _evaluate(s: _Session, done: int) -> None:
    """Feature separation of the stylizer on the validation split, logged and written."""
    sep = feature_separation(s.graphdefs["stylizer"], _used_weights(s.train_state["stylizer"]), s.ds)
    logging.info("step %d  validation nearest-class-mean accuracy: style features by style "
                 "%.3f, content features by action %.3f", done, sep["style_ncm"], sep["action_ncm"])
    s.writer.write(done, {f"eval/{k}": v for k, v in sep.items()})
    s.summary.update({f"eval/{k}": v for k, v in sep.items()})


def _finish(s: _Session, workdir: pathlib.Path) -> dict[str, Any]:
    """The run's summary (also train_summary.json), and the loss-curve plot."""
    summary = {**s.summary, "step": max(s.num_steps, s.start)}
    if jax.process_index() == 0:
        records = s.writer.read()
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

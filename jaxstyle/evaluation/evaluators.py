"""The evaluator networks: training them on a run's training split, caching them, and calling them.

``gru_action`` (the GRU action classifier: the features of FID, Diversity and Multimodality; Accuracy),
``stgcn_action`` (CRA) and ``stgcn_style`` (SRA) train on the training windows of the model's dataset and split,
balanced by label (those not cached together: ``train_evaluators``), and are stored as ``<dir>/<name>/{checkpoint/,
meta.json}``. A cached evaluator is used only when the dataset key, the split and the ``definition`` (network
settings, the ST-GCN width included, and seed) recorded in its meta.json match the run's and the evaluation
config's.
"""

from __future__ import annotations

import dataclasses
import json
import pathlib
import shutil
import time
from typing import Any

import jax
import numpy as np
import optax
import orbax.checkpoint as ocp
from absl import logging
from flax import nnx

from jaxstyle import batching, skeleton
from jaxstyle.data import MotionDataset
from jaxstyle.evaluation.gru import GRUClassifier
from jaxstyle.progress import Progress
from jaxstyle.evaluation.stgcn import STGCN
from jaxstyle.training.run_files import RunError

KINDS = {"gru_action": ("gru", "action"), "stgcn_action": ("stgcn", "action"), "stgcn_style": ("stgcn", "style")}


def _make(kind: str, classes: int, cfg) -> nnx.Module:
    net, _ = KINDS[kind]
    rngs = nnx.Rngs(int(cfg.seed) + list(KINDS).index(kind))
    if net == "gru":
        return GRUClassifier(skeleton.NUM_JOINTS, classes, hidden=int(cfg.gru.hidden), rngs=rngs)
    return STGCN(classes, width=stgcn_width(cfg), dropout=float(cfg.stgcn.dropout), rngs=rngs)


def stgcn_width(cfg) -> float:
    """The configured ST-GCN channel multiplier: one fixed value, whatever the backend."""
    width = float(cfg.stgcn.width)
    if not width > 0:
        raise ValueError(f"evaluation config stgcn.width = {cfg.stgcn.width}: the ST-GCN width must be a "
                         "positive channel multiplier (0.25 is the default; it no longer depends on the backend)")
    return width


def definition(name: str, cfg) -> dict[str, Any]:
    """What makes evaluator `name`: its network settings (with the ST-GCN width resolved) and the seed."""
    net, _ = KINDS[name]
    section = cfg.gru.to_dict() if net == "gru" else {**cfg.stgcn.to_dict(), "width": stgcn_width(cfg)}
    return _definition(net, section, int(cfg.seed))


def recorded_definition(meta: dict[str, Any]) -> dict[str, Any] | None:
    """The definition a cached evaluator was trained with (older entries: rebuilt from their config)."""
    if "definition" in meta:
        return meta["definition"]
    net, config = meta.get("network"), meta.get("config")
    if not config or net not in ("gru", "stgcn"):
        return None
    section = {**config[net], **({"width": meta.get("stgcn_width")} if net == "stgcn" else {})}
    return _definition(net, section, config.get("seed"))


def _definition(network: str, section: dict[str, Any], seed) -> dict[str, Any]:
    return {"network": network, **{k: section[k] for k in sorted(section)}, "seed": seed}


@dataclasses.dataclass
class Evaluator:
    """A trained evaluator: call ``predict`` on standardised windows."""

    name: str
    graphdef: nnx.GraphDef       # evaluation mode (running batch statistics)
    params: Any
    rest: Any                    # batch statistics and other non-trainable state
    meta: dict[str, Any]

    @property
    def target(self) -> str:
        return KINDS[self.name][1]

    @property
    def deterministic(self) -> bool:
        """Whether a window's result is the same in every call (the ST-GCNs; the GRU draws its initial state)."""
        return KINDS[self.name][0] != "gru"

    def predict(self, motion: np.ndarray, lengths: np.ndarray, key: jax.Array,
                batch: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Features [N, F] and logits [N, C] of windows [N, T, J, 3] with valid lengths [N].

        `batch` None: the GRU runs in batches of ``batching.BATCH`` (its initial state is drawn per batch, so the
        batch decides the draws), the ST-GCN (deterministic) in ``bucket_size`` batches.
        """
        gru = KINDS[self.name][0] == "gru"
        call = batching.bound(self.graphdef, _gru_predict if gru else _stgcn_predict, self.params, self.rest)
        if batch is None and gru:
            batch = batching.BATCH
        return batching.over_batches(call, motion, np.asarray(lengths, np.int32), size=batch, key=key)


# The evaluators' calls (module level: each is a key of batching.model_call's cache).

def _gru_predict(model, x, lengths, key):
    return model(x, lengths, key)


def _stgcn_predict(model, x, lengths, key):
    return model(x)


def _labels(ds: MotionDataset, target: str) -> tuple[np.ndarray, int]:
    return (ds.action, len(ds.actions)) if target == "action" else (ds.style, len(ds.styles))


def _balanced_batches(labels: np.ndarray, indices: np.ndarray, batch: int, seed: int):
    present = np.unique(labels[indices])
    by_label = {c: indices[labels[indices] == c] for c in present}
    step = 0
    while True:
        rng = np.random.default_rng([seed, step])
        chosen = rng.choice(present, size=batch)
        yield np.asarray([rng.choice(by_label[c]) for c in chosen])
        step += 1


@dataclasses.dataclass
class _Training:
    """One evaluator in training: its network and optimiser, its batches, and its state so far."""

    name: str
    labels: np.ndarray
    graphdef: nnx.GraphDef
    eval_graphdef: nnx.GraphDef
    tx: optax.GradientTransformation
    steps: int
    batches: Any
    state: tuple   # (params, rest, opt_state)
    loss: Any = float("nan")


def _setup(name: str, ds: MotionDataset, cfg) -> _Training:
    net, target = KINDS[name]
    labels, classes = _labels(ds, target)
    model = _make(name, classes, cfg)
    graphdef, params, rest = nnx.split(model, nnx.Param, ...)
    eval_graphdef = nnx.split(nnx.view(model, use_running_average=True) if net == "stgcn" else model,
                              nnx.Param, ...)[0]
    section = cfg.gru if net == "gru" else cfg.stgcn
    lr = float(section.learning_rate)
    if net == "gru":
        tx = optax.adam(lr)
    else:  # Park et al.: Adam with L2 weight decay 1e-4, betas (0.99, 0.999)
        tx = optax.chain(optax.add_decayed_weights(float(section.weight_decay)), optax.adam(lr, b1=0.99))
    batches = _balanced_batches(labels, ds.train_indices, int(section.batch_size), int(cfg.seed))
    return _Training(name, labels, graphdef, eval_graphdef, tx, int(section.steps), batches,
                     (params, rest, tx.init(params)))


def _one_step(training: _Training):
    """The train step of one evaluator: (params, rest, opt_state, x, n, y, key) -> (params, rest, opt_state, loss)."""
    gru, graphdef, tx = KINDS[training.name][0] == "gru", training.graphdef, training.tx

    def step(params, rest, opt_state, x, n, y, key):
        def loss_fn(p):
            model = nnx.merge(graphdef, p, rest, copy=True)
            k1, k2 = jax.random.split(key)
            _, logits = model(x, n, k1) if gru else model(x, k2)
            loss = optax.softmax_cross_entropy_with_integer_labels(logits, y).mean()
            return loss, nnx.state(model, nnx.Not(nnx.Param))
        (loss, new_rest), grads = jax.value_and_grad(loss_fn, has_aux=True)(params)
        updates, opt_state = tx.update(grads, opt_state, params)
        return optax.apply_updates(params, updates), new_rest, opt_state, loss
    return step


def _joint_step(trainings: tuple[_Training, ...]):
    """One jitted program stepping each of `trainings` once. The networks are independent, so XLA runs
    one's operations while another's wait (the ST-GCNs' small ones leave a core idle on their own); each evaluator's
    result is the same as from a program of its own."""
    steps = [_one_step(t) for t in trainings]
    return jax.jit(lambda inputs: tuple(step(*args) for step, args in zip(steps, inputs)))


def train_evaluators(names, ds: MotionDataset, cfg, progress: bool = True, done=None) -> dict[str, Evaluator]:
    """Trains evaluators `names` on the training windows of `ds`, all at once; reports their accuracies.

    Step i runs, in one jitted program, every evaluator that trains for more than i steps (the GRU trains longer
    than the ST-GCNs), each on its own balanced batch. `done(evaluator)`, if given, is called as each one finishes
    (get_evaluators saves it then).
    """
    trainings = [_setup(name, ds, cfg) for name in names]
    total = max(t.steps for t in trainings)
    lengths = ds.lengths.astype(np.int32)
    programs, out = {}, {}
    bar = Progress(total, progress, desc=f"training evaluators {', '.join(names)}")
    start = time.perf_counter()
    key = jax.random.key(int(cfg.seed))
    for i in range(total):
        active = tuple(t for t in trainings if i < t.steps)
        names_now = tuple(t.name for t in active)
        if names_now not in programs:
            programs[names_now] = _joint_step(active)
        program = programs[names_now]
        inputs = []
        for t in active:
            idx = next(t.batches)
            inputs.append((*t.state, ds.motion(idx), lengths[idx], t.labels[idx], jax.random.fold_in(key, i)))
        for t, (params, rest, opt_state, t.loss) in zip(active, program(tuple(inputs))):
            t.state = (params, rest, opt_state)
        bar.update(1, " ".join(f"{t.name} {float(t.loss):.3f}" for t in active) if bar.shown and i % 20 == 0 else "")
        for t in active:
            if i + 1 == t.steps:
                out[t.name] = _finish(t, ds, cfg, list(names), round(time.perf_counter() - start, 1))
                if done is not None:
                    done(out[t.name])
    bar.close()
    return {name: out[name] for name in names}


def _finish(t: _Training, ds: MotionDataset, cfg, together: list[str], seconds: float) -> Evaluator:
    net, target = KINDS[t.name]
    params, rest, _ = t.state
    evaluator = Evaluator(t.name, t.eval_graphdef, params, rest, {})
    val_acc = accuracy_on(evaluator, ds, ds.val_indices)
    train_acc = accuracy_on(evaluator, ds, ds.train_indices)
    evaluator.meta = {
        "name": t.name, "network": net, "target": target, "classes": _labels(ds, target)[1],
        "labels": list(ds.actions if target == "action" else ds.styles),
        "dataset_key": ds.key, "train_files": ds.train_files, "val_files": ds.val_files,
        "train_accuracy": train_acc, "val_accuracy": val_acc, "final_loss": float(t.loss),
        "steps": t.steps, "seconds": seconds, "trained_together": together,
        "stgcn_width": stgcn_width(cfg) if net == "stgcn" else None,
        "definition": definition(t.name, cfg),
        "config": json.loads(cfg.to_json_best_effort()),
    }
    logging.info("evaluator %s: validation accuracy %.3f (train %.3f), %d steps in %.0f s (trained together: %s)",
                 t.name, val_acc, train_acc, t.steps, seconds, ", ".join(together))
    return evaluator


def accuracy_on(evaluator: Evaluator, ds: MotionDataset, indices: np.ndarray, seed: int = 0) -> float:
    """Top-1 accuracy of an evaluator on windows `indices` of `ds` against their labels."""
    if len(indices) == 0:
        return float("nan")
    labels, _ = _labels(ds, evaluator.target)
    motion = ds.normalize(ds.windows[indices])
    _, logits = evaluator.predict(motion, ds.lengths[indices], jax.random.key(seed))
    return float((logits.argmax(-1) == labels[indices]).mean())


# ----------------------------------------------------------------------------
# Storage


def save(evaluator: Evaluator, directory: pathlib.Path) -> None:
    """Writes <directory>/<name>/checkpoint and meta.json (the meta last: it marks a complete entry)."""
    target = directory / evaluator.name
    if target.exists():
        shutil.rmtree(target)
    target.mkdir(parents=True)
    with ocp.StandardCheckpointer() as ckptr:
        ckptr.save((target / "checkpoint").absolute(), {"params": evaluator.params, "rest": evaluator.rest})
        ckptr.wait_until_finished()
    (target / "meta.json").write_text(json.dumps(evaluator.meta, indent=1) + "\n")


def load(name: str, directory: pathlib.Path, cfg) -> Evaluator | None:
    """The evaluator stored in <directory>/<name>, or None when there is none."""
    target = directory / name
    meta_path = target / "meta.json"
    if not meta_path.is_file():
        return None
    meta = json.loads(meta_path.read_text())
    model = _make(name, int(meta["classes"]), cfg)
    if KINDS[name][0] == "stgcn":
        model = nnx.view(model, use_running_average=True)
    graphdef, params, rest = nnx.split(model, nnx.Param, ...)
    abstract = jax.tree.map(lambda x: jax.ShapeDtypeStruct(x.shape, x.dtype), {"params": params, "rest": rest})
    try:
        with ocp.StandardCheckpointer() as ckptr:
            restored = ckptr.restore((target / "checkpoint").absolute(), abstract)
    except Exception as e:  # a damaged or foreign checkpoint
        raise RunError(f"{target}: the evaluator checkpoint cannot be read ({type(e).__name__}); "
                       "delete the folder to retrain it") from None
    return Evaluator(name, graphdef, restored["params"], restored["rest"], meta)


def check_split(evaluator: Evaluator, ds: MotionDataset, where: pathlib.Path) -> None:
    """RunError unless the evaluator was trained on the run's dataset and split."""
    meta = evaluator.meta
    if meta.get("dataset_key") != ds.key or meta.get("train_files") != ds.train_files \
            or meta.get("val_files") != ds.val_files:
        raise RunError(
            f"{where / evaluator.name}: these evaluators were trained on another dataset or split "
            f"(dataset key {meta.get('dataset_key')}, {len(meta.get('train_files', []))} training files) "
            f"than the checkpoint (key {ds.key}, {len(ds.train_files)} training files). Pass another "
            "--evaluators folder, or delete this one to retrain on the checkpoint's split.")


def check_definition(evaluator: Evaluator, cfg, where: pathlib.Path) -> None:
    """RunError unless the cached evaluator was trained with the evaluation config's definition of it."""
    want, got = definition(evaluator.name, cfg), recorded_definition(evaluator.meta)
    if got == want:
        return
    if got is None:
        diffs = "it records no definition"
    else:
        prefix = {"network": "", "seed": ""}
        diffs = ", ".join(f"{prefix.get(k, want['network'] + '.')}{k}: cached {got.get(k)!r}, config {want.get(k)!r}"
                          for k in sorted(set(want) | set(got)) if got.get(k) != want.get(k))
    raise RunError(
        f"{where / evaluator.name}: this evaluator was trained with another definition than the evaluation "
        f"config ({diffs}). Set the config to match (e.g. --config.stgcn.width=...), pass another "
        "--evaluators folder, or delete this one to retrain.")


def get_evaluators(ds: MotionDataset, cfg, directory: pathlib.Path, progress: bool = True,
                   names=tuple(KINDS)) -> dict[str, Evaluator]:
    """Every evaluator for the run's split: loaded from `directory` or trained and saved there."""
    out = {}
    for name in names:
        ev = load(name, directory, cfg)
        if ev is not None:
            check_split(ev, ds, directory)
            check_definition(ev, cfg, directory)
            logging.info("evaluator %s: cached in %s (validation accuracy %.3f)", name, directory / name,
                         ev.meta["val_accuracy"])
            out[name] = ev
    missing = [name for name in names if name not in out]
    if missing:
        out.update(train_evaluators(missing, ds, cfg, progress, done=lambda ev: save(ev, directory)))
    return {name: out[name] for name in names}


def default_directory(cache_root: pathlib.Path, ds: MotionDataset, cfg) -> pathlib.Path:
    """<cache>/evaluators/<dataset>-<dataset key>-<hash of the evaluator settings>."""
    from jaxstyle.data import cache
    # The same hash as when the width could be -1 (then resolved to 0.25 on a CPU): the cached
    # evaluators behind the published figures keep their folder.
    settings = {"gru": cfg.gru.to_dict(), "stgcn": {**cfg.stgcn.to_dict(), "width": stgcn_width(cfg)},
                "seed": int(cfg.seed)}
    return cache_root / "evaluators" / f"{ds.spec.dataset}-{ds.key}-{cache.key_of(settings)[:8]}"

"""What the benchmark scripts share: the repository's paths, a file loader and a train step on random inputs.

Not a benchmark itself. ``python bench/X.py`` puts bench/ on sys.path, so each
script imports it as ``common``; the scripts import jaxstyle as installed
(``pip install -e .``). Only the standard library is imported at the top, so
that bench_stylize.py's timing of its child's start-up does not move.
"""

from __future__ import annotations

import importlib.util
import pathlib
import types

REPO = pathlib.Path(__file__).resolve().parents[1]
DATA = REPO.parent / "shared" / "data"  # the real captures (Xia, CMU, 100STYLE), beside the checkout


def load_file(path: pathlib.Path) -> types.ModuleType:
    """The Python file at `path` as a module (tests/reference_fk.py, say), sys.path left as it is."""
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def thread_cpu_seconds() -> dict[int, float]:
    """{thread id: CPU seconds (user + system) so far} of this process's threads, from /proc/self/task/*/stat."""
    import os
    ticks, out = os.sysconf("SC_CLK_TCK"), {}
    for task in pathlib.Path("/proc/self/task").iterdir():
        try:
            fields = (task / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:  # the thread ended between the listing and the read
            continue
        out[int(task.name)] = (int(fields[11]) + int(fields[12])) / ticks  # utime, stime: fields 14 and 15
    return out


def random_batch(batch: int, frames: int, rng) -> dict:
    """A training batch of random standardised motion, every frame valid, labels in 2x2 style x action squares."""
    import numpy as np

    return {"motion": rng.normal(size=(batch, frames, 21, 3)).astype(np.float32),
            "mask": np.ones((batch, frames), bool),
            "style": (np.arange(batch) // 2 % 8).astype(np.int32),
            "action": (np.arange(batch) % 2 + np.arange(batch) // 4 * 2 % 6).astype(np.int32)}


def train_step_and_inputs(branch: str, batch: int, frames: int):
    """(jitted step, params, opt_state, batch, key) of one branch at the paper's sizes but `batch`, `frames`."""
    import jax
    import numpy as np

    from jaxstyle.config import base_config
    from jaxstyle.models import ModelConfig
    from jaxstyle.training import state
    from jaxstyle.training.losses_config import LossConfig
    from jaxstyle.training.steps import make_optimizer, make_train_step

    config = base_config()
    config.data.window = frames
    graphdef, params = state.create(branch, ModelConfig.from_config(config), 0)
    tx = make_optimizer(1e-3, 1.0)
    step = make_train_step(branch, graphdef, tx, LossConfig.from_config(config))
    return step, params, tx.init(params), random_batch(batch, frames, np.random.default_rng(0)), jax.random.key(0)

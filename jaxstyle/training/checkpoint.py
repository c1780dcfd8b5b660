"""Checkpoints through orbax's CheckpointManager in <workdir>/checkpoints.

The saved state is a pytree ``{"step", <branch>: {"params", "opt_state"[, "ema"]}}`` ("ema": the running average of
the weights, in runs with train.ema).
"""

from __future__ import annotations

import pathlib

import jax
import numpy as np
import orbax.checkpoint as ocp
from flax import nnx

from jaxstyle.models.stylizer import LEGACY_PATHS


class Checkpoints:
    """The checkpoints of one run."""

    def __init__(self, workdir: str | pathlib.Path, keep: int = 3, read_only: bool = False):
        self.directory = pathlib.Path(workdir).absolute() / "checkpoints"
        options = ocp.CheckpointManagerOptions(max_to_keep=keep, create=not read_only, read_only=read_only)
        # The handler named up front lets a fresh manager read a checkpoint's tree metadata (``entries``).
        self.manager = ocp.CheckpointManager(self.directory, options=options,
                                             item_handlers=ocp.StandardCheckpointHandler())
        self._trees: dict[int, dict] = {}  # the tree metadata of each step read so far (orbax reads it slowly)

    def latest_step(self) -> int | None:
        return self.manager.latest_step()

    def all_steps(self) -> list[int]:
        return list(self.manager.all_steps())

    def _tree(self, step: int) -> dict:
        """The tree metadata of the checkpoint of `step`."""
        if step not in self._trees or step not in self.manager.all_steps():  # (max_to_keep deletes old steps)
            self._trees[step] = self.manager.item_metadata(step).tree
        return self._trees[step]

    def entries(self, step: int) -> dict[str, set[str]]:
        """{branch: the names of its saved entries} of the checkpoint of `step`, read from its metadata."""
        tree = self._tree(step)
        return {branch: set(entry) for branch, entry in tree.items() if isinstance(entry, dict)}

    def restore_target(self, step: int, trees: dict) -> dict:
        """The tree to restore the checkpoint of `step` into: {"step", branch: {"params", "opt_state"[, "ema"]}}
        from `trees` ({branch: {"params", "opt_state"}}, arrays or their shapes), with the running average of the
        weights ("ema", shaped as "params") where the checkpoint holds one."""
        try:
            saved = self.entries(step)
        except Exception:  # no readable metadata: the restore itself names the checkpoint and the cause
            saved = {}
        target = {"step": np.asarray(0, np.int64)}
        for branch, tree in trees.items():
            core = {"params": tree["params"], "opt_state": tree["opt_state"]}
            target[branch] = {**core, "ema": tree["params"]} if "ema" in saved.get(branch, ()) else core
        return target

    def save(self, step: int, state) -> None:
        self._trees.pop(step, None)
        self.manager.save(step, args=ocp.args.StandardSave(state), force=True)

    def restore(self, step: int, target):
        """The state saved at `step`, with the structure, shapes and shardings of `target`. A checkpoint written
        before the stylizer was built from parts holds some of its parameters under other names
        (``LEGACY_PATHS``): it is read under those and handed back under today's."""
        params = self._tree(step).get("stylizer", {}).get("params", {})
        if not any(_get(params, old) is not None for _, old in LEGACY_PATHS):
            return self.manager.restore(step, args=ocp.args.StandardRestore(target))
        restored = self.manager.restore(step, args=ocp.args.StandardRestore(_moved(target, list(LEGACY_PATHS))))
        return _moved(restored, [(old, new) for new, old in LEGACY_PATHS])

    def close(self) -> None:
        self.manager.wait_until_finished()
        self.manager.close()


def on_one_device(tree):
    """`tree`'s device arrays or shapes as shapes placed on this process's first device (numpy values left as
    they are): a restore target that reads a checkpoint saved on any number of devices (one saved sharded over 2
    GPUs, read on a laptop)."""
    device = jax.sharding.SingleDeviceSharding(jax.local_devices()[0])
    return jax.tree.map(lambda x: x if isinstance(x, np.ndarray)  # host values (the step) stay as they are
                        else jax.ShapeDtypeStruct(x.shape, x.dtype, sharding=device), tree)


def _get(tree, path: tuple[str, ...]):
    for key in path:
        if not hasattr(tree, "get"):
            return None
        tree = tree.get(key)
    return tree


def _moved(tree, moves: list[tuple[tuple[str, ...], tuple[str, ...]]]):
    """`tree` with the stylizer's parameter subtrees at each (source, destination) path moved, in the parameters,
    the running average and the optimizer state alike (every ``nnx.State`` with the stylizer's layout)."""
    def move(state):
        if not isinstance(state, nnx.State):
            return state
        d = _plain(state)
        for source, dest in moves:
            parent = _get(d, source[:-1])
            if isinstance(parent, dict) and source[-1] in parent:
                node = parent.pop(source[-1])
                if not parent and len(source) > 1:
                    _get(d, source[:-2]).pop(source[-2])
                where = d
                for key in dest[:-1]:
                    where = where.setdefault(key, {})
                where[dest[-1]] = node
        return nnx.State(d)
    return {k: jax.tree.map(move, v, is_leaf=lambda x: isinstance(x, nnx.State)) if k == "stylizer" else v
            for k, v in tree.items()}


def _plain(state):
    return {k: _plain(v) if isinstance(v, nnx.State) else v for k, v in state.items()}

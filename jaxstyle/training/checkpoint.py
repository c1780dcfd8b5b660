"""Checkpoints through orbax's CheckpointManager in <workdir>/checkpoints.

The saved state is a pytree ``{"step", <branch>: {"params", "opt_state"[, "ema"]}}`` ("ema": the running
average of the weights, in runs with train.ema).
Saves are asynchronous; ``wait`` blocks until the last one is on disk.
"""

from __future__ import annotations

import pathlib

import orbax.checkpoint as ocp


class Checkpoints:
    """The checkpoints of one run."""

    def __init__(self, workdir: str | pathlib.Path, keep: int = 3, read_only: bool = False):
        self.directory = pathlib.Path(workdir).absolute() / "checkpoints"
        options = ocp.CheckpointManagerOptions(max_to_keep=keep, create=not read_only, read_only=read_only)
        # The handler named up front lets a fresh manager read a checkpoint's tree metadata (``entries``).
        self.manager = ocp.CheckpointManager(self.directory, options=options,
                                             item_handlers=ocp.StandardCheckpointHandler())

    def latest_step(self) -> int | None:
        return self.manager.latest_step()

    def all_steps(self) -> list[int]:
        return list(self.manager.all_steps())

    def entries(self, step: int) -> dict[str, set[str]]:
        """{branch: the names of its saved entries} of the checkpoint of `step`, read from its metadata."""
        tree = self.manager.item_metadata(step).tree
        return {branch: set(entry) for branch, entry in tree.items() if isinstance(entry, dict)}

    def save(self, step: int, state) -> None:
        self.manager.save(step, args=ocp.args.StandardSave(state), force=True)

    def restore(self, step: int, target):
        """The state saved at `step`, with the structure, shapes and shardings of `target`."""
        return self.manager.restore(step, args=ocp.args.StandardRestore(target))

    def wait(self) -> None:
        self.manager.wait_until_finished()

    def close(self) -> None:
        self.manager.wait_until_finished()
        self.manager.close()

"""Data parallelism: a mesh over the batch axis, replicated parameters, batches split across devices.

On several hosts every process draws the same global batch (same seed) and feeds its own slice.
"""

from __future__ import annotations

import jax
import numpy as np
from jax.sharding import AxisType, NamedSharding, PartitionSpec as P


def make_mesh(devices: list | None = None) -> jax.sharding.Mesh:
    """A 1-D mesh named 'data' over all devices (or the given ones)."""
    devices = jax.devices() if devices is None else devices
    return jax.make_mesh((len(devices),), ("data",), axis_types=(AxisType.Auto,), devices=devices)


def replicate(tree, mesh):
    """The pytree placed in full on every device of the mesh."""
    return jax.device_put(tree, NamedSharding(mesh, P()))


def check_batch_size(batch_size: int, mesh) -> None:
    n = mesh.devices.size
    if batch_size % n:
        raise ValueError(f"the batch size {batch_size} is not divisible by the {n} devices; "
                         f"set --config.train.batch_size to a multiple of {n} (and of 4)")


def shard_batch(batch: dict[str, np.ndarray], mesh, axis: int = 0) -> dict[str, jax.Array]:
    """A global host batch split along its batch axis `axis` over the mesh (each process keeps its slice).

    axis=1 places a chunk of batches [K, B, ...] (see steps.make_train_chunk).
    """
    sharding = NamedSharding(mesh, P(*([None] * axis), "data"))
    if jax.process_count() == 1:
        return jax.device_put(batch, sharding)
    out = {}
    for name, value in batch.items():
        per_process = value.shape[axis] // jax.process_count()
        start = jax.process_index() * per_process
        local = np.take(value, np.arange(start, start + per_process), axis=axis)
        out[name] = jax.make_array_from_process_local_data(sharding, local, value.shape)
    return out

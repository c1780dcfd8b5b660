"""Multi-host start-up: jax.distributed.initialize from config.distributed (opt-in)."""

from __future__ import annotations

import jax


def parse(setting: str) -> dict | None:
    """The keyword arguments of jax.distributed.initialize for config.distributed: None for "" (one
    process), {} for "auto" (JAX's own detection: Slurm, Open MPI, TPU), else from "HOST:PORT,N,I"."""
    setting = str(setting).strip()
    if not setting:
        return None
    if setting == "auto":
        return {}
    parts = setting.split(",")
    try:
        address, count, pid = parts[0].strip(), int(parts[1]), int(parts[2])
    except (IndexError, ValueError):
        raise ValueError(f"config.distributed={setting!r}: give '' (off), 'auto', or 'HOST:PORT,N,I' (the "
                         "coordinator, the number of processes and this process's id)") from None
    if len(parts) != 3 or ":" not in address or count < 1 or not 0 <= pid < count:
        raise ValueError(f"config.distributed={setting!r}: give 'HOST:PORT,N,I' with N >= 1 and 0 <= I < N")
    return {"coordinator_address": address, "num_processes": count, "process_id": pid}


def initialize(setting: str) -> None:
    """Connects this process to the others (config.distributed); call before any other JAX call."""
    kwargs = parse(setting)
    if kwargs is None:
        return
    # CPU processes need a collectives implementation to exchange gradients (other backends ignore it; asking
    # which backend runs would start it, and it must start after this call).
    jax.config.update("jax_cpu_collectives_implementation", "gloo")
    jax.distributed.initialize(**kwargs)

"""Multi-host start-up: jax.distributed.initialize from config.distributed (opt-in)."""

from __future__ import annotations

import jax


def initialize(cfg) -> None:
    """Connects this process to the others; call before any other JAX call."""
    kwargs = {}
    if cfg.coordinator_address:
        kwargs["coordinator_address"] = cfg.coordinator_address
    if cfg.num_processes > 0:
        kwargs["num_processes"] = int(cfg.num_processes)
    if cfg.process_id >= 0:
        kwargs["process_id"] = int(cfg.process_id)
    if jax.default_backend() == "cpu" or not kwargs.get("coordinator_address", "").startswith("grpc"):
        # CPU processes need a collectives implementation to exchange gradients.
        jax.config.update("jax_cpu_collectives_implementation", "gloo")
    jax.distributed.initialize(**kwargs)

"""Training: jitted train steps, the loop, checkpoints, metrics, data parallelism.

``train`` and ``TrainingError`` are loaded on first use, so that importing a submodule (``run_files``, ``state``)
for inference does not load the loop and orbax.
"""


def __getattr__(name: str):
    if name in ("TrainingError", "train"):
        from jaxstyle.training import loop
        return getattr(loop, name)
    raise AttributeError(f"module 'jaxstyle.training' has no attribute {name!r}")

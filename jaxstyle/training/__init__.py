"""Training: jitted train steps, the loop, checkpoints, metrics, data parallelism."""

from jaxstyle.training.loop import TrainingError, train  # noqa: F401

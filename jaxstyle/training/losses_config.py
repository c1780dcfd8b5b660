"""Loss weights and settings of a run (from ``config.loss``)."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np


@dataclasses.dataclass(frozen=True)
class LossConfig:
    temperature: float = 0.8
    recon: float = 1.0
    style_con: float = 1.0
    content_con: float = 1.0
    content_pre: float = 0.0
    style_swap: float = 0.0
    pair: float = 0.0
    style_cycle: float = 0.0
    velocity: float = 1.0
    # With file_units > 0, the stylizer's position losses weigh each coordinate of the model's
    # representation by its standard deviation (scale, set from the data): errors count as in
    # file units, so a root that drifts costs what it costs in the world, not 1/std of it.
    file_units: float = 0.0
    scale: tuple[float, ...] = ()
    gen_recon: float = 1.0
    kl: float = 1e-3

    @classmethod
    def from_config(cls, config: Any, std=None) -> "LossConfig":
        """From config.loss; `std` [J, 3] (the data's standardisation) is needed when loss.file_units is on."""
        fields = {f.name for f in dataclasses.fields(cls)} - {"scale"}
        cfg = cls(**{k: float(config.loss[k]) for k in config.loss.keys() if k in fields})
        if cfg.file_units and std is not None:
            flat = [float(v) for v in np.asarray(std, np.float64).reshape(-1)]
            mean_sq = sum(v * v for v in flat) / len(flat)
            cfg = dataclasses.replace(cfg, scale=tuple(v / mean_sq ** 0.5 for v in flat))
        return cfg

    def position_scale(self, joints: int):
        """[J, 3] weights of the stylizer's position errors (None: plain standardised units)."""
        if not self.file_units:
            return None
        if len(self.scale) != joints * 3:
            raise ValueError("loss.file_units needs the data's standard deviations (LossConfig.from_config(config, std))")
        return np.asarray(self.scale, np.float32).reshape(joints, 3)

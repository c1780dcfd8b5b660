"""Loss weights and settings of a run (from ``config.loss``)."""

from __future__ import annotations

import dataclasses
from typing import Any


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
    gen_recon: float = 1.0
    kl: float = 1e-3

    @classmethod
    def from_config(cls, config: Any) -> "LossConfig":
        fields = {f.name for f in dataclasses.fields(cls)}
        return cls(**{k: float(config.loss[k]) for k in config.loss.keys() if k in fields})

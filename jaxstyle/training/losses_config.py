"""Loss weights and settings of a run: config.loss's options (defaults in jaxstyle/config.py), hashable."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from jaxstyle.config import record_type


def _from_config(cls, config: Any, std=None):
    """From config.loss; `std` [J, 3] (the data's standardisation) sets the weights of loss.file_units."""
    fields = set(cls.__dataclass_fields__) - {"scale"}
    cfg = cls(**{k: float(config.loss[k]) for k in config.loss.keys() if k in fields})
    if cfg.file_units and std is not None:
        flat = [float(v) for v in np.asarray(std, np.float64).reshape(-1)]
        mean_sq = sum(v * v for v in flat) / len(flat)
        cfg = dataclasses.replace(cfg, scale=tuple(v / mean_sq ** 0.5 for v in flat))
    return cfg


def _position_scale(self, joints: int):
    """[J, 3] weights of the stylizer's position errors (None: plain standardised units). With
    loss.file_units each coordinate weighs as its standard deviation: errors count as in file units, so a root that
    drifts costs what it costs in the world, not 1/std of it."""
    if not self.file_units:
        return None
    if len(self.scale) != joints * 3:
        raise ValueError("loss.file_units needs the data's standard deviations (LossConfig.from_config(config, std))")
    return np.asarray(self.scale, np.float32).reshape(joints, 3)


LossConfig = record_type("LossConfig", "loss", extra=(("scale", tuple, ()),), namespace={
    "__doc__": "The loss weights of config.loss, and the data's per-coordinate scale of loss.file_units.",
    "from_config": classmethod(_from_config), "position_scale": _position_scale})

"""Loss weights and settings of a run (from ``config.loss``)."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from jaxstyle.config import base_config
from jaxstyle.data.dataset import denormalize

_DEFAULTS = base_config().loss  # the defaults' one home (the data's statistics are set by from_config)


@dataclasses.dataclass(frozen=True)
class LossConfig:
    temperature: float = _DEFAULTS.temperature
    recon: float = _DEFAULTS.recon
    style_con: float = _DEFAULTS.style_con
    content_con: float = _DEFAULTS.content_con
    content_pre: float = _DEFAULTS.content_pre
    style_swap: float = _DEFAULTS.style_swap
    pair: float = _DEFAULTS.pair
    style_cycle: float = _DEFAULTS.style_cycle
    # action_adversary > 0: a classifier reads the action from the style code (with the prototype code,
    # from the pooled style features its classifier reads) through a gradient reversal; the style
    # extractor is pushed, with this weight, to make it fail.
    action_adversary: float = _DEFAULTS.action_adversary
    # action_confusion > 0 (instead of action_adversary): the same classifier learns on the features
    # held fixed, and the style extractor is pushed, with this weight, towards the classifier finding
    # every action equally likely (no reversal, so it cannot win by being confidently wrong).
    action_confusion: float = _DEFAULTS.action_confusion
    # style_adversary > 0: a classifier reads the style from the pooled content features through a
    # gradient reversal; the content extractor is pushed, with this weight, to make it fail (the
    # content features then tell actions apart by what is not style).
    style_adversary: float = _DEFAULTS.style_adversary
    # style_consistency > 0: the content restyled with two references of one style and different
    # actions must come out the same (a style-disentanglement term).
    style_consistency: float = _DEFAULTS.style_consistency
    # style_class > 0: cross-entropy of the prototype code's style classifier (model.style_pool
    # "prototype") against each window's style label.
    style_class: float = _DEFAULTS.style_class
    # teacher_code t > 0 (model.style_pool "prototype"): the stylizer's terms use
    # t * (the table's code of the reference's style label) + (1 - t) * (the classifier's mixture);
    # at 1 the injector and the table learn as the label-conditioned bound does, and the classifier
    # learns from loss.style_class alone. Inference always uses the mixture.
    teacher_code: float = _DEFAULTS.teacher_code
    # restyled_class > 0 (model.style_pool "prototype"): the style classifier and the style extractor
    # also learn from the content restyled with a reference of another style and action (the restyled
    # window held fixed, as data), labelled with the reference's style: the style is then seen in
    # actions the captures show it in only once, or never.
    restyled_class: float = _DEFAULTS.restyled_class
    velocity: float = _DEFAULTS.velocity
    # With file_units > 0, the stylizer's position losses weigh each coordinate of the model's
    # representation by its standard deviation (scale, set from the data): errors count as in
    # file units, so a root that drifts costs what it costs in the world, not 1/std of it.
    file_units: float = _DEFAULTS.file_units
    # With data.representation = "velocity" the root's x/z are steps; root_path weighs the error of
    # the path they sum to (the drift a step error causes), in the same units as the position terms.
    root_path: float = _DEFAULTS.root_path
    # foot_contact > 0: where the content's foot is planted (``jaxstyle.contacts``), the restyled
    # window's foot must not slide either, so its root has to travel as its legs step. Needs the
    # data's statistics (mean, std) and representation to turn model values into positions.
    foot_contact: float = _DEFAULTS.foot_contact
    representation: str = "local"
    mean: tuple[float, ...] = ()
    std: tuple[float, ...] = ()
    scale: tuple[float, ...] = ()
    gen_recon: float = _DEFAULTS.gen_recon
    kl: float = _DEFAULTS.kl

    @classmethod
    def from_config(cls, config: Any, std=None, mean=None) -> "LossConfig":
        """From config.loss; `std` and `mean` [J, 3] (the data's standardisation) are needed when
        loss.file_units (std) or loss.foot_contact (both) is on."""
        fields = {f.name for f in dataclasses.fields(cls)} - {"scale", "mean", "std", "representation"}
        cfg = cls(**{k: float(config.loss[k]) for k in config.loss.keys() if k in fields})
        if cfg.action_adversary and cfg.action_confusion:
            raise ValueError("config.loss.action_adversary and config.loss.action_confusion are two forms of one "
                             "adversary; set one of them")
        if cfg.root_path and config.data.representation != "velocity":
            raise ValueError("config.loss.root_path needs config.data.representation='velocity' "
                             f"(the root's x/z as steps), got {config.data.representation!r}")
        if cfg.file_units and std is not None:
            flat = [float(v) for v in np.asarray(std, np.float64).reshape(-1)]
            mean_sq = sum(v * v for v in flat) / len(flat)
            cfg = dataclasses.replace(cfg, scale=tuple(v / mean_sq ** 0.5 for v in flat))
        if cfg.foot_contact and std is not None and mean is not None:
            cfg = dataclasses.replace(cfg, representation=str(config.data.representation), std=_flat(std),
                                      mean=_flat(mean))
        return cfg

    def positions(self, values):
        """Positions [B, T, J, 3] in units of the data's mean spread, from model values (for foot_contact)."""
        if not self.std:
            raise ValueError("loss.foot_contact needs the data's statistics (LossConfig.from_config(config, std, mean))")
        std = np.asarray(self.std, np.float32).reshape(values.shape[-2:])
        mean = np.asarray(self.mean, np.float32).reshape(values.shape[-2:])
        return denormalize(values, mean, std, self.representation) / float(np.sqrt(np.mean(std ** 2)))

    def position_scale(self, joints: int):
        """[J, 3] weights of the stylizer's position errors (None: plain standardised units)."""
        if not self.file_units:
            return None
        if len(self.scale) != joints * 3:
            raise ValueError("loss.file_units needs the data's standard deviations (LossConfig.from_config(config, std))")
        return np.asarray(self.scale, np.float32).reshape(joints, 3)


def _flat(array) -> tuple[float, ...]:
    return tuple(float(v) for v in np.asarray(array, np.float64).reshape(-1))

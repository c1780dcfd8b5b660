"""The networks' settings: config.model's options (defaults in jaxstyle/config.py) and the data's sizes."""

from __future__ import annotations

from typing import Any

from jaxstyle.config import base_config, record_type

CHOICES = {"blocks": ("both", "spatial", "temporal"), "style_source": ("reference", "label"),
           "injection": ("adain", "residual"), "style_pool": ("joint", "prototype"),
           "latent_prior": ("normal", "fitted")}


def _check(self) -> None:
    for name, allowed in CHOICES.items():
        if getattr(self, name) not in allowed:
            raise ValueError(f"model.{name} must be one of {', '.join(allowed)}, got {getattr(self, name)!r}")
    if self.style_source == "label" and self.style_pool != "joint":
        raise ValueError("model.style_source='label' takes its code from the style label, so a model.style_pool "
                         "other than 'joint' (which acts on a reference's code) does not apply; switch it off")
    if self.path_transform and not self.output_residual:
        raise ValueError("model.path_transform maps the content's root path that model.output_residual "
                         "carries to the output; set model.output_residual=True or switch it off")
    if self.dim % self.heads:
        raise ValueError(f"model.dim ({self.dim}) must be a multiple of model.heads ({self.heads})")
    if not self.sample_sigma >= 0:
        raise ValueError(f"model.sample_sigma must be a number of frames >= 0 (0: off), got {self.sample_sigma!r}")
    if self.depth < 1:
        raise ValueError(f"model.depth must be at least 1, got {self.depth}")


def _from_config(cls, config: Any):
    """From a training config: its `model` section and the data window length (loss.style_class and
    loss.teacher_code act on the code of model.style_pool="prototype")."""
    fields = set(cls.__dataclass_fields__)
    values = {k: config.model[k] for k in config.model.keys() if k in fields}
    for term in ("style_class", "teacher_code"):
        if float(config.loss.get(term, 0.0)) > 0 and values.get("style_pool") != "prototype":
            raise ValueError(f"loss.{term} acts on the style code of model.style_pool='prototype' "
                             "(loss.style_class trains its classifier, loss.teacher_code feeds it the label's "
                             "code); set that pool or switch the term off")
    if float(config.loss.get("style_cycle", 0.0)) > 0 and values.get("style_source") == "label":
        raise ValueError("loss.style_cycle compares the style code read from the restyled window with the "
                         "reference's, which model.style_source='label' does not read; switch one of them off")
    teacher = float(config.loss.get("teacher_code", 0.0))
    if not 0.0 <= teacher <= 1.0:
        raise ValueError(f"loss.teacher_code is a share of the label's code, from 0 to 1; got {teacher}")
    return cls(frames=int(config.data.window), **values)


ModelConfig = record_type(
    "ModelConfig", "model",
    extra=(("joints", int, 21), ("frames", int, base_config().data.window), ("num_actions", int, 6),
           ("num_styles", int, 8)),
    namespace={
        "__doc__": "Sizes and parts of every network (config.model plus the data's joints, frames, labels).",
        "__post_init__": _check,
        "spatial": property(lambda self: self.blocks in ("both", "spatial")),
        "temporal": property(lambda self: self.blocks in ("both", "temporal")),
        "from_config": classmethod(_from_config),
    })

"""Model hyper-parameters (paper section 4.2: D = 64, L = 2)."""

from __future__ import annotations

import dataclasses
from typing import Any

from jaxstyle.config import base_config

_CONFIG = base_config()  # the defaults' one home; joints, actions and styles come from the data
_DEFAULTS = _CONFIG.model

BLOCK_SETS = ("both", "spatial", "temporal")
STYLE_SOURCES = ("reference", "label")
INJECTIONS = ("adain", "residual")
STYLE_POOLS = ("joint", "global", "prototype")
LATENT_PRIORS = ("normal", "fitted")


@dataclasses.dataclass(frozen=True)
class ModelConfig:
    """Sizes of every network; `blocks` selects SA+TA (paper), SA only or TA only (Table 5 a/b)."""

    joints: int = 21
    frames: int = _CONFIG.data.window
    dim: int = _DEFAULTS.dim
    depth: int = _DEFAULTS.depth
    heads: int = _DEFAULTS.heads
    mlp_ratio: int = _DEFAULTS.mlp_ratio
    latent_dim: int = _DEFAULTS.latent_dim
    decoder_bases: int = _DEFAULTS.decoder_bases
    latent_prior: str = _DEFAULTS.latent_prior
    num_actions: int = 6
    num_styles: int = 8
    blocks: str = _DEFAULTS.blocks
    layer_norm: bool = _DEFAULTS.layer_norm
    projection_head: bool = _DEFAULTS.projection_head
    content_residual: bool = _DEFAULTS.content_residual
    style_source: str = _DEFAULTS.style_source
    injection: str = _DEFAULTS.injection
    output_residual: bool = _DEFAULTS.output_residual
    path_transform: bool = _DEFAULTS.path_transform
    style_pool: str = _DEFAULTS.style_pool
    action_adversary: bool = False
    style_adversary: bool = False

    def __post_init__(self):
        if self.style_source not in STYLE_SOURCES:
            raise ValueError(f"model.style_source must be one of {', '.join(STYLE_SOURCES)}, "
                             f"got {self.style_source!r}")
        if self.injection not in INJECTIONS:
            raise ValueError(f"model.injection must be one of {', '.join(INJECTIONS)}, got {self.injection!r}")
        if self.style_pool not in STYLE_POOLS:
            raise ValueError(f"model.style_pool must be one of {', '.join(STYLE_POOLS)}, got {self.style_pool!r}")
        if self.latent_prior not in LATENT_PRIORS:
            raise ValueError(f"model.latent_prior must be one of {', '.join(LATENT_PRIORS)}, got {self.latent_prior!r}")
        if self.style_source == "label" and (self.action_adversary or self.style_pool != "joint"):
            raise ValueError("model.style_source='label' takes its code from the style label, so neither "
                             "loss.action_adversary nor a model.style_pool other than 'joint' (both act on a reference's "
                             "code) applies; switch them off")
        if self.path_transform and not self.output_residual:
            raise ValueError("model.path_transform maps the content's root path that model.output_residual "
                             "carries to the output; set model.output_residual=True or switch it off")
        if self.blocks not in BLOCK_SETS:
            raise ValueError(f"model.blocks must be one of {', '.join(BLOCK_SETS)}, got {self.blocks!r}")
        if self.dim % self.heads:
            raise ValueError(f"model.dim ({self.dim}) must be a multiple of model.heads ({self.heads})")
        if self.depth < 1:
            raise ValueError(f"model.depth must be at least 1, got {self.depth}")

    @property
    def spatial(self) -> bool:
        return self.blocks in ("both", "spatial")

    @property
    def temporal(self) -> bool:
        return self.blocks in ("both", "temporal")

    @classmethod
    def from_config(cls, config: Any) -> "ModelConfig":
        """From a training config: its `model` section, the data window length, and whether
        loss.action_adversary or loss.action_confusion asks for the adversarial action classifier, and
        whether loss.style_adversary asks for the adversarial style classifier on the content features
        (loss.style_class, the prototype code's classifier loss, and loss.teacher_code need
        model.style_pool="prototype")."""
        fields = {f.name for f in dataclasses.fields(cls)} - {"action_adversary", "style_adversary"}
        values = {k: config.model[k] for k in config.model.keys() if k in fields}
        adversary = any(float(config.loss.get(t, 0.0)) > 0 for t in ("action_adversary", "action_confusion"))
        for term in ("style_class", "teacher_code", "restyled_class"):
            if float(config.loss.get(term, 0.0)) > 0 and values.get("style_pool") != "prototype":
                raise ValueError(f"loss.{term} acts on the style code of model.style_pool='prototype' "
                                 "(loss.style_class and loss.restyled_class train its classifier, "
                                 "loss.teacher_code feeds it the label's code); set that pool or switch the term off")
        if values.get("path_transform") and config.data.representation != "local":
            raise ValueError("model.path_transform maps the root's path about its first frame, which "
                             f"data.representation='local' holds; got {config.data.representation!r}")
        teacher = float(config.loss.get("teacher_code", 0.0))
        if not 0.0 <= teacher <= 1.0:
            raise ValueError(f"loss.teacher_code is a share of the label's code, from 0 to 1; got {teacher}")
        return cls(frames=int(config.data.window), action_adversary=adversary,
                   style_adversary=float(config.loss.get("style_adversary", 0.0)) > 0, **values)

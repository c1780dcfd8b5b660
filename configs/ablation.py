"""The ablations of paper Table 5, as variants of the quickstart (synthetic) or the Xia config.

    python train.py --config configs/ablation.py:ta_only          # (a) TA blocks only
    python train.py --config configs/ablation.py:sa_only          # (b) SA blocks only
    python train.py --config configs/ablation.py:c                # (c) Recon + Content_pre
    python train.py --config configs/ablation.py:d                # (d) Recon + Content_con
    python train.py --config configs/ablation.py:e                # (e) Recon + Style_con
    python train.py --config configs/ablation.py:f                # (f) Recon + Content_pre + Content_con
    python train.py --config configs/ablation.py:g                # (g) Recon + Content_pre + Style_con
    python train.py --config configs/ablation.py:full             # the paper's model (Recon + both contrastive)
    python train.py --config configs/ablation.py:swap             # ours: full + same-style swap reconstruction
    python train.py --config configs/ablation.py:c,xia --config.data_dir=../shared/data/xia

The first argument picks the variant; an optional second one ("synthetic",
the default, or "xia") picks the base config. Every variant trains only the
stylizer: Table 5 reports CRA and SRA, which do not involve the generator.
The default workdir is runs/ablation-<variant>[-xia].
"""

import pathlib

from jaxstyle.config import from_file

VARIANTS = {
    "full": dict(),
    "ta_only": dict(blocks="temporal"),
    "sa_only": dict(blocks="spatial"),
    "c": dict(style_con=0.0, content_con=0.0, content_pre=1.0),
    "d": dict(style_con=0.0, content_con=1.0, content_pre=0.0),
    "e": dict(style_con=1.0, content_con=0.0, content_pre=0.0),
    "f": dict(style_con=0.0, content_con=1.0, content_pre=1.0),
    "g": dict(style_con=1.0, content_con=0.0, content_pre=1.0),
    # not in the paper: the full model plus the same-style swap reconstruction (loss.style_swap)
    "swap": dict(style_swap=1.0),
}


def _base(name: str):
    return from_file(pathlib.Path(__file__).with_name({"synthetic": "quickstart.py", "xia": "xia.py"}[name]))


def get_config(arg: str = "full"):
    variant, _, base = arg.partition(",")
    base = base or "synthetic"
    if variant not in VARIANTS:
        raise ValueError(f"unknown ablation {variant!r}; expected one of {', '.join(VARIANTS)}")
    if base not in ("synthetic", "xia"):
        raise ValueError(f"unknown base config {base!r}; expected 'synthetic' or 'xia'")
    config = _base(base)
    config.train.generator = False
    for key, value in VARIANTS[variant].items():
        section = "model" if key == "blocks" else "loss"
        config[section][key] = value
    return config

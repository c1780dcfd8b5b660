"""The restyling model (not the paper's, the bundled one): transfers the reference's style, keeps the content's action.

    python train.py --config configs/disentangle.py --config.data_dir=../shared/data/xia   # Xia, both branches
    python train.py --config configs/disentangle.py:synthetic                             # synthetic, stylizer only, 6000 steps
    python train.py --config configs/disentangle.py:unpaired                              # synthetic, per-joint code, no pair loss
    python train.py --config configs/disentangle.py:bound                                 # synthetic supervised bound, 3000 steps

Default workdirs: runs/disentangle[-<arg>]. Then: python eval.py --ckpt runs/disentangle

Against the paper's model (configs/xia.py): the content extractor keeps the un-normalised stream
(model.content_residual), the injector edits the content's statistics (model.injection="residual") and
outputs the content plus a learned change (model.output_residual); position errors count in file units
(loss.file_units); the content restyled with another style's reference must match that content performed
in that style (loss.pair, jaxstyle/data/pairs.py). The Xia model takes its style code from learned
per-style prototypes (model.style_pool="prototype", loss.style_class) and samples the generator from
each action's fitted Gaussian (model.latent_prior="fitted", loss.kl=1e-3) and low-passes its samples over time
(model.sample_sigma). The synthetic model adds the
label's row to the training code (loss.teacher_code), the root-path map (model.path_transform) and the
running average of the weights (train.ema). :unpaired keeps the per-joint code with the style-cycle and
swap terms and no pair loss; :bound replaces the reference by a learned code per style label (the
supervised bound). Why each setting, and what it measured: README "Differences from the paper" and
RESULTS.md.
"""

import pathlib

from jaxstyle.config import from_file

RESTYLE = dict(
    model=dict(content_residual=True, injection="residual", output_residual=True),
    loss=dict(pair=1.0, style_cycle=1.0, style_swap=1.0, file_units=1.0),
)
# The style code of the Xia restyling model (the bundled one). With one code per style, the swap term
# would rebuild the content from its own code again, and the cycle term would pull towards a code the
# classifier already picks: both off (on Xia: transfer SRA 46 against 42 with them; RESULTS.md).
PROTOTYPE = dict(model={**RESTYLE["model"], "style_pool": "prototype"},
                 loss={**RESTYLE["loss"], "style_class": 1.0, "style_cycle": 0.0, "style_swap": 0.0})
# The generator of the Xia restyling model: z drawn from each action's fitted posterior Gaussian, and its samples
# low-passed over 1.5 frames (the decoder jitters: RESULTS.md, "Generation checked independently").
GENERATION = dict(model=dict(latent_prior="fitted", sample_sigma=1.5), loss=dict(kl=1e-3))
XIA = {section: {**PROTOTYPE[section], **GENERATION[section]} for section in ("model", "loss")}
# The synthetic restyling model: the prototype code with its injector and table trained on the
# reference's label row (loss.teacher_code=1, as the bound trains), and the path map. On the synthetic
# data this beat the per-joint code of RESTYLE at 3000 steps on the error and on SRA, and trained to 6000
# steps it comes within half of doing nothing at SRA 66 % in two of three seeds (RESULTS.md). It is used
# with the running average of its weights (train.ema): the last step's own weights still move from
# checkpoint to checkpoint, the average settles (seeds 0, 1 and 2: error 1.27, 1.24 and 1.23 against
# 1.29, 1.28 and 1.48 with the last weights).
SYNTHETIC = dict(model={**PROTOTYPE["model"], "path_transform": True},
                 loss={**PROTOTYPE["loss"], "teacher_code": 1.0},
                 train=dict(num_steps=6000, ema=0.999))
VARIANTS = {
    "xia": ("xia.py", XIA, True),
    "synthetic": ("quickstart.py", SYNTHETIC, False),
    "unpaired": ("quickstart.py", dict(model=RESTYLE["model"], loss={**RESTYLE["loss"], "pair": 0.0}), False),
    "bound": ("quickstart.py", dict(model={**RESTYLE["model"], "style_source": "label", "path_transform": True},
                                    loss=dict(pair=1.0, style_con=0.0, file_units=1.0),
                                    train=dict(num_steps=3000)), False),
}


def get_config(arg: str = "xia"):
    if arg not in VARIANTS:
        raise ValueError(f"unknown variant {arg!r}; expected one of {', '.join(VARIANTS)}")
    file_name, changes, generator = VARIANTS[arg]
    config = from_file(pathlib.Path(__file__).with_name(file_name))
    config.train.generator = generator
    for section, values in changes.items():
        for key, value in values.items():
            config[section][key] = value
    return config

"""The restyling model (not the paper's): transfers the reference's style and keeps the content's action.

    python train.py --config configs/disentangle.py --config.data_dir=../shared/data/xia   # Xia, both branches
    python train.py --config configs/disentangle.py:synthetic                             # synthetic, stylizer only, 6000 steps
    python train.py --config configs/disentangle.py:unpaired                              # synthetic, per-joint code, no pair loss
    python train.py --config configs/disentangle.py:bound                                 # synthetic supervised bound, 3000 steps

Default workdirs: runs/disentangle[-<arg>]. Then: python eval.py --ckpt runs/disentangle

What it changes against the paper's model (configs/xia.py, configs/ablation.py:full):
  model.content_residual  the content extractor keeps the un-normalised stream, so each joint's mean
                          posture (a punch's guard) and the clip's amplitudes reach the content features;
  model.injection         "residual": TADA/SADA scale and shift the content's own statistics instead
                          of replacing them with the reference's (the paper's AdaIN puts the
                          reference's mean posture in place of the content's);
  model.output_residual   the stylizer outputs the content plus a learned change, so it starts from
                          "do nothing" and every change it makes is one the losses asked for;
  loss.pair               the content restyled with a reference of another style and action must
                          match the same content performed in that style (synthetic: the exact
                          rendering; Xia: the same content index and take in the other style,
                          aligned by dynamic time warping; see jaxstyle/data/pairs.py);
  loss.style_cycle        the style code of the result must match the reference's code;
  loss.style_swap         a same-style window of another action must rebuild the content as well as
                          its own code does (the code may not carry the action);
  loss.file_units         position errors weighed as in file units (the root's drift counts fully);
  model.style_pool        "prototype" with loss.style_class (Xia and synthetic; :unpaired keeps the
                          per-joint code): the style code is a learned code per style, mixed by a
                          linear style classifier's probabilities on the reference's pooled style
                          features, so it holds what tells the styles apart and none of the
                          reference's action or posture (on Xia it raised transfer CRA and SRA; on
                          synthetic data, with the two settings below, it beat the per-joint code on
                          SRA and on the error; RESULTS.md). With it, loss.style_cycle and
                          loss.style_swap are off: one code per style leaves them nothing to teach.
  loss.teacher_code       (synthetic) 1: the injector and the code table train on the reference's own
                          label row, as the bound does; the classifier learns from loss.style_class
                          alone, and transfers use its mixture (on Xia it cost SRA; RESULTS.md).
  model.path_transform    (synthetic and the bound) the content's path on the ground is turned and
                          stretched about its first frame by a learned 2x2 map per window before the
                          change is added, as a style's pace and the turn of its hips at the placing
                          frame act on the whole path (the bound's error 1.41 -> 1.23 at step 3000 by
                          eval.py; the per-joint reference-driven model lost with it).
  train.ema               (synthetic) a running average of the weights (decay 0.999 per step), which the
                          run is used with: at a fixed rate the last step's weights are one draw from a
                          trajectory that still moves (one seed's error went 1.31 -> 1.45 in its last 500
                          steps), while the average settles (RESULTS.md).
  model.latent_prior      "fitted" with loss.kl=1e-3 (Xia, the generator): sampling draws z from each
                          action's Gaussian fitted to the training windows' posteriors, and the weaker
                          KL term lets z carry the motion. With the paper's N(0, I) prior the generator
                          decodes blurred motions of about half the real amplitude, which the residual
                          stylizer keeps (the paper's AdaIN stylizer puts the reference's amplitude in);
                          stylized generation then lost FID and accuracy (RESULTS.md).
The bound (synthetic only) replaces the reference by a learned code per style label and trains on
the exact pairs alone: how well content + target style label -> true rendering can be learned here.
The synthetic restyling model trains 6000 steps and the bound 3000 (at the quickstart's 750 both are
far from where they settle; the bound gains nothing past 3000, the restyling model does: at 6000 it
meets the synthetic targets of RESULTS.md in two of three seeds with its last weights, and with the
running average in seeds 0 and 1, seed 2 missing SRA); :unpaired keeps the 750.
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
# The generator of the Xia restyling model: z drawn from each action's fitted posterior Gaussian.
GENERATION = dict(model=dict(latent_prior="fitted"), loss=dict(kl=1e-3))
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

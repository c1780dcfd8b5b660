"""Settings of the evaluation protocol and of the evaluator networks (eval.py's --config)."""

from __future__ import annotations

import ml_collections


def eval_config() -> ml_collections.ConfigDict:
    c = ml_collections.ConfigDict()
    c.seed = 0                    # evaluator initialisation and training order
    c.replications = 20           # seeds 0..19; mean +- 1.96 sigma / sqrt(n)
    c.generation_samples = 1000   # generated motions per replication (at most half the training windows)
    c.diversity_pairs = 200       # Action2Motion's S_d
    c.multimodality_pairs = 20    # Action2Motion's S_l, per action
    c.transfer_contents = 256     # validation content windows per replication (each x every style)
    c.strength = 1.0              # transfer strength (transfer.stylize's): 1 is the paper's protocol
    c.extra_strengths = ""        # Table 2's extra rows at other strengths, comma-separated (e.g. "1.25,1.5"): ours
    c.weights = "average"         # a run's running average of its weights (train.ema) where it kept one; "last": the step's own
    c.examples = 4                # stylized motions drawn in the report
    c.independent_samples = 32    # generated motions per action for the independent check (protocol.independent_check)
    c.evaluators_dir = ""         # "" = <cache>/evaluators/<dataset>-<key>-<settings hash>

    c.gru = ml_collections.ConfigDict()
    c.gru.hidden = 128
    c.gru.steps = 1500
    c.gru.batch_size = 64
    c.gru.learning_rate = 1e-3

    c.stgcn = ml_collections.ConfigDict()
    c.stgcn.width = 0.25          # channel multiplier, the same on every backend (Park et al.: 1.0);
                                  # the published figures were all measured with 0.25
    c.stgcn.steps = 600           # Park et al. train 3000 iterations at width 1.0 on a GPU
    c.stgcn.batch_size = 32
    c.stgcn.learning_rate = 1e-2
    c.stgcn.weight_decay = 1e-4
    c.stgcn.dropout = 0.5
    return c

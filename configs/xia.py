"""The paper's setting on the Xia dataset (D 64, L 2, tau 0.8, lr 1e-3, batch 20).

    python train.py --config configs/xia.py --config.data_dir=../shared/data/xia

Point data_dir at the 48-clip subset in ../shared/data/xia, or at the full Xia
set (same file names). Output: runs/xia (checkpoints, config.json,
metrics.jsonl, loss_curves.png). Then: python eval.py --ckpt runs/xia
"""

from jaxstyle.config import base_config


def get_config():
    config = base_config()
    config.dataset = "xia"
    config.train.num_steps = 800
    config.train.log_every = 100
    config.train.eval_every = 400
    config.train.checkpoint_every = 400
    return config

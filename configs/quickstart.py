"""The embedded SYNTHETIC data, sized to train in under 10 minutes on two CPU cores.

    python train.py --config configs/quickstart.py

Needs no download: the synthetic dataset (6 actions x 8 styles on the 31-joint
CMU skeleton, see jaxstyle/data/synthetic.py) is built and cached on first
use. Smaller than the paper's setting (D 32, 2 heads, 16-frame windows at
15 fps, 750 steps) so that it runs on a laptop CPU; configs/xia.py has the
paper's sizes. Output: runs/quickstart. Then: python eval.py --ckpt runs/quickstart
"""

from jaxstyle.config import base_config


def get_config():
    config = base_config()
    config.dataset = "synthetic"
    config.data.fps = 15.0
    config.data.window = 16
    config.data.stride = 2
    config.model.dim = 32
    config.model.heads = 2
    config.train.num_steps = 750
    config.train.log_every = 50
    config.train.eval_every = 250
    config.train.checkpoint_every = 250
    return config

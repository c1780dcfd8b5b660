"""A tiny training config on a small synthetic set, shared by the tests that train."""

from jaxstyle.config import base_config


def tiny_config(cache_dir, **overrides):
    c = base_config()
    c.dataset = "synthetic"
    c.cache_dir = str(cache_dir)
    c.data.synthetic_contents = 2
    c.data.synthetic_fps = 30.0
    c.data.fps = 10.0
    c.data.window = 8
    c.data.stride = 4
    c.model.dim = 16
    c.model.depth = 1
    c.model.heads = 2
    c.model.latent_dim = 8
    c.train.batch_size = 8
    c.train.num_steps = 4
    c.train.log_every = 2
    c.train.eval_every = 4
    c.train.checkpoint_every = 2
    for key, value in overrides.items():
        section, field = key.split(".")
        c[section][field] = value
    return c


def get_config(cache_dir: str):
    """The tiny config as a config file for train.py: ``--config tests/tiny.py:<cache dir>``."""
    return tiny_config(cache_dir)

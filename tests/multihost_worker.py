"""One data-parallel stylizer step in a process of a two-process jax.distributed group (for test_training)."""

import sys

import numpy as np


def one_step(mesh):
    """Flattened parameters after one stylizer step on a fixed batch, on `mesh`."""
    import jax

    from jaxstyle.models import ModelConfig
    from jaxstyle.training import sharding, state
    from jaxstyle.training.losses_config import LossConfig
    from jaxstyle.training.steps import make_optimizer, make_train_step

    cfg = ModelConfig(frames=8, dim=16, depth=1, heads=2, latent_dim=8)
    tx = make_optimizer(1e-3, 1.0)
    graphdef, params = state.create("stylizer", cfg, 0)
    step = make_train_step("stylizer", graphdef, tx, LossConfig())
    rng = np.random.default_rng(0)
    batch = {"motion": rng.normal(size=(8, 8, 21, 3)).astype(np.float32),
             "mask": np.ones((8, 8), bool),
             "style": np.array([0, 0, 1, 1, 2, 2, 3, 3], np.int32),
             "action": np.array([0, 1, 0, 1, 0, 1, 0, 1], np.int32)}
    with jax.set_mesh(mesh):
        p = sharding.replicate(params, mesh)
        o = sharding.replicate(tx.init(params), mesh)
        p, o, _ = step(p, o, sharding.shard_batch(batch, mesh), jax.random.key(0))
    leaves = [np.asarray(jax.device_get(x.addressable_shards[0].data)).ravel() for x in jax.tree.leaves(p)]
    return np.concatenate(leaves)


def main():
    address, count, pid, out = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
    import jax

    from jaxstyle.training import distributed, sharding
    distributed.initialize(f"{address},{count},{pid}")  # config.distributed's form
    assert jax.process_count() == count and len(jax.devices()) == count
    np.save(f"{out}/params_{pid}.npy", one_step(sharding.make_mesh()))


if __name__ == "__main__":
    main()

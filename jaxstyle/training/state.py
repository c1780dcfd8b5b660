"""Creating the networks of each branch as (graphdef, params), and the abstract state for restoring."""

from __future__ import annotations

import jax
from flax import nnx

from jaxstyle.models import ModelConfig, MotionGenerator, Stylizer

BRANCHES = ("generator", "stylizer")
_MODELS = {"generator": MotionGenerator, "stylizer": Stylizer}


def branch_key(seed: int, branch: str) -> jax.Array:
    """The root PRNG key of a branch."""
    return jax.random.fold_in(jax.random.key(seed), BRANCHES.index(branch))


def create(branch: str, cfg: ModelConfig, seed: int) -> tuple[nnx.GraphDef, nnx.State]:
    """A freshly initialised network of `branch`: its graph definition and parameters."""
    rngs = nnx.Rngs(params=jax.random.fold_in(branch_key(seed, branch), 0))
    return nnx.split(_MODELS[branch](cfg, rngs=rngs), nnx.Param)


def abstract(branch: str, cfg: ModelConfig) -> tuple[nnx.GraphDef, nnx.State]:
    """Graph definition and parameter shapes of `branch`, without computing anything."""
    model = nnx.eval_shape(lambda: _MODELS[branch](cfg, rngs=nnx.Rngs(0)))
    return nnx.split(model, nnx.Param)


def merge(graphdef: nnx.GraphDef, params: nnx.State):
    """The network object of (graphdef, params), for calling its methods outside a train step."""
    return nnx.merge(graphdef, params, copy=True)

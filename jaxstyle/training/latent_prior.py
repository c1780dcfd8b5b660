"""Fitting the generator's latent prior (model.latent_prior="fitted") at every checkpoint, so that the
checkpoint samples from each action's Gaussian fitted to the training windows' posteriors."""

from __future__ import annotations

import numpy as np
from flax import nnx

from jaxstyle import batching
from jaxstyle.data import MotionDataset
from jaxstyle.models.motion_generator import fit_prior
from jaxstyle.training import state
from jaxstyle.training.feature_eval import evaluation_windows


def _posterior(model, x, m, a):
    return model.encode(x, m, a)


def refit(graphdef: nnx.GraphDef, params: nnx.State, ds: MotionDataset, train: np.ndarray | None = None) -> nnx.State:
    """The generator's parameters with its prior fitted to the posteriors of the training windows `train` (default
    `ds`'s; on a large dataset, the evenly spaced subset that feature separation uses)."""
    train = ds.train_indices if train is None else np.asarray(train)
    rows = train[evaluation_windows(len(train))]
    call = batching.bound(graphdef, _posterior, params)
    mean, log_var = batching.over_batches(call, ds.normalize(ds.windows[rows]), ds.mask[rows],
                                          ds.action[rows].astype(np.int32))
    model = state.merge(graphdef, params)
    prior_mean, prior_scale = fit_prior(mean, log_var, ds.action[rows], model.cfg.num_actions)
    model.prior_mean[...], model.prior_scale[...] = prior_mean, prior_scale
    return nnx.state(model, nnx.Param)

"""The balanced batch sampler: positives for both losses, determinism, coverage, clear errors."""

import collections

import numpy as np
import pytest

from jaxstyle.data import DataError
from jaxstyle.data.sampler import BalancedSampler


def _labels():
    # 8 styles x 5 actions, 3 windows per cell, one action (5) without data.
    style = np.repeat(np.arange(8), 15)
    action = np.tile(np.repeat(np.arange(5), 3), 8)
    return np.arange(len(style)), style, action


def test_every_window_has_a_style_and_an_action_positive_from_another_cell():
    idx, style, action = _labels()
    sampler = BalancedSampler(idx, style, action, 20, seed=0)
    for step in range(50):
        b = sampler.batch(step)
        assert len(b) == 20
        for i in b:
            others = [j for j in b if j != i]
            assert any(style[j] == style[i] and action[j] != action[i] for j in others)
            assert any(action[j] == action[i] and style[j] != style[i] for j in others)


def test_batches_are_a_function_of_seed_and_step():
    idx, style, action = _labels()
    a = BalancedSampler(idx, style, action, 20, seed=3)
    b = BalancedSampler(idx, style, action, 20, seed=3)
    assert np.array_equal(a.batch(7), b.batch(7))
    assert not np.array_equal(a.batch(7), a.batch(8))
    assert not np.array_equal(a.batch(7), BalancedSampler(idx, style, action, 20, seed=4).batch(7))


def test_styles_are_balanced_and_missing_actions_never_drawn():
    idx, style, action = _labels()
    sampler = BalancedSampler(idx, style, action, 20, seed=0)
    counts = collections.Counter(style[np.concatenate([sampler.batch(s) for s in range(400)])])
    assert set(counts) == set(range(8))
    assert max(counts.values()) / min(counts.values()) < 1.3
    drawn = set(action[np.concatenate([sampler.batch(s) for s in range(50)])])
    assert drawn == set(range(5))


def test_sampler_errors():
    idx, style, action = _labels()
    with pytest.raises(DataError, match="multiple of 4"):
        BalancedSampler(idx, style, action, 18)
    with pytest.raises(DataError, match="cannot fill a batch of 200 from 120"):
        BalancedSampler(idx, style, action, 200)
    with pytest.raises(DataError, match="two styles that share two actions"):
        BalancedSampler(idx, style, np.zeros_like(action), 8)


def test_square_partners_of_the_train_step_match_the_sampler_layout():
    from jaxstyle.training.steps import partner_in_square, same_style_partner
    idx, style, action = _labels()
    sampler = BalancedSampler(idx, style, action, 20, seed=0)
    swap, other = np.asarray(same_style_partner(20)), np.asarray(partner_in_square(20))
    for step in range(20):
        b = sampler.batch(step)
        assert (style[b[swap]] == style[b]).all() and (action[b[swap]] != action[b]).all()
        assert (style[b[other]] != style[b]).all() and (action[b[other]] == action[b]).all()

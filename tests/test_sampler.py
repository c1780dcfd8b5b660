"""The balanced batch sampler: positives for both losses, determinism, coverage, clear errors."""

import collections

import numpy as np
import pytest

from jaxstyle.data import DataError
from jaxstyle.data.sampler import BalancedSampler


def _labels():
    # 8 styles x 5 actions, 3 windows per cell.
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


def test_styles_are_balanced_and_every_action_with_data_is_drawn():
    idx, style, action = _labels()
    sampler = BalancedSampler(idx, style, action, 20, seed=0)
    counts = collections.Counter(style[np.concatenate([sampler.batch(s) for s in range(400)])])
    assert set(counts) == set(range(8))
    assert max(counts.values()) / min(counts.values()) < 1.3
    drawn = set(action[np.concatenate([sampler.batch(s) for s in range(50)])])
    assert drawn == set(range(5))


def test_windows_outside_the_indices_and_actions_in_one_style_are_never_drawn():
    idx, style, action = _labels()
    # Action 5 has windows, but outside the training indices (as validation windows would be);
    # action 6 has training windows in one style only, so no 2 x 2 square can hold it.
    style = np.concatenate([style, np.repeat(np.arange(8), 3), [2, 2, 2]])
    action = np.concatenate([action, np.full(24, 5), [6, 6, 6]])
    train = np.concatenate([idx, np.arange(len(style) - 3, len(style))])
    drawn = np.concatenate([BalancedSampler(train, style, action, 20, seed=0).batch(s) for s in range(200)])
    assert set(action[drawn]) == set(range(5))
    assert set(drawn) <= set(train.tolist())
    everything = BalancedSampler(np.arange(len(style)), style, action, 20, seed=0)
    assert 5 in set(action[np.concatenate([everything.batch(s) for s in range(200)])])  # drawn when given


def test_sampler_errors():
    idx, style, action = _labels()
    with pytest.raises(DataError, match="multiple of 4"):
        BalancedSampler(idx, style, action, 18)
    with pytest.raises(DataError, match="cannot fill a batch of 200 from 120"):
        BalancedSampler(idx, style, action, 200)
    with pytest.raises(DataError, match="two styles that share two actions"):
        BalancedSampler(idx, style, np.zeros_like(action), 8)


def test_square_partners_of_the_train_step_match_the_sampler_layout():
    from jaxstyle.training.terms import partner_in_square, same_style_partner
    idx, style, action = _labels()
    sampler = BalancedSampler(idx, style, action, 20, seed=0)
    swap, other = np.asarray(same_style_partner(20)), np.asarray(partner_in_square(20))
    for step in range(20):
        b = sampler.batch(step)
        assert (style[b[swap]] == style[b]).all() and (action[b[swap]] != action[b]).all()
        assert (style[b[other]] != style[b]).all() and (action[b[other]] == action[b]).all()

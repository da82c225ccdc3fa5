"""The action path at short decision intervals: how a decision's change is spread, the sets
around the previous action, the follower that aims ahead, and the episode draws over the map.
"""

from __future__ import annotations

import itertools
from dataclasses import replace

import numpy as np
import pytest
import torch

from controller.action_sets import ActionSets
from controller.discrete import spread_change
from controller.dqn_observation import observation
from controller.dqn_presets import PRESETS
from controller.dqn_train import episode_options
from gp.table import ActionTable, ReductionRule, reduce_actions
from harness.robot.actions import (
    ACTION_LEVELS,
    ACTIONS,
    N_ACTIONS,
    NO_CHANGE,
    SMALL_ACTIONS,
    nearest_action,
    neighbours_of_actions,
)
from harness.trials.scenario import Scenario
from harness.trials.trial import Trial


@pytest.mark.parametrize("ramp", [0, 1])
def test_a_decisions_change_is_spread_to_exactly_its_total(ramp: int):
    rng = np.random.default_rng(3)
    rate = np.zeros(2)
    for _ in range(50):
        change = ACTIONS[rng.integers(N_ACTIONS)]
        before = rate.copy()
        steps, rate = spread_change(change, 10, rate, ramp)
        assert steps.shape == (10, 2)
        np.testing.assert_allclose(steps.sum(axis=0), change, atol=1e-15)
        if ramp == 0:
            np.testing.assert_array_equal(steps, np.tile(change / 10, (10, 1)))
        else:
            # the rate starts where the last decision's ended, reaches its new value by half
            # the interval and holds it
            w = np.minimum(1.0, np.arange(1, 11) / 5)
            np.testing.assert_allclose(steps, before + (rate - before) * w[:, None], atol=1e-15)
            np.testing.assert_allclose(steps[4:], np.tile(rate, (6, 1)), atol=1e-15)


def test_neighbourhood_of_an_action_is_one_level_on_each_axis():
    around = neighbours_of_actions()
    assert around[NO_CHANGE].sum() == 9
    assert around[0].sum() == 4  # a corner of the 11 x 11 grid
    for k in (0, 7, NO_CHANGE, 119):
        members = np.flatnonzero(around[k])
        d = np.abs(ACTIONS[members] - ACTIONS[k]).max(axis=1)
        assert d.max() == pytest.approx(ACTION_LEVELS[1] - ACTION_LEVELS[0])
    for k in range(N_ACTIONS):
        assert nearest_action(*ACTIONS[k]) == k


def _table(levels: int = 2, k: int = 3) -> ActionTable:
    costs = np.random.default_rng(0).random((levels**4, N_ACTIONS))
    table, best, sizes = reduce_actions(costs, ReductionRule(k_max=k, k_min=k, margin=0.0))
    grid = np.stack([np.linspace(-1.0, 1.0, levels)] * 4)
    return ActionTable(grid, ACTIONS.copy(), table, best, sizes, {})


def test_sets_around_the_previous_action_join_the_tables_set():
    t = _table()
    alone, joined = ActionSets(None, "previous"), ActionSets(t, "previous")
    around = neighbours_of_actions()
    around[:, list(SMALL_ACTIONS)] = True
    rng = np.random.default_rng(1)
    for _ in range(40):
        s = np.concatenate([[0.0, 0.0], rng.uniform(-1, 1, 4)])
        previous = int(rng.integers(N_ACTIONS))
        x = observation(s, (0.0, 0.0), ACTIONS[previous])
        i = alone.index(x)
        assert set(alone.members[i]) == set(np.flatnonzero(around[previous]))
        j = joined.index(x)
        grid = t.nearest_state(x[2:6])
        assert j == grid * N_ACTIONS + previous
        want = set(np.flatnonzero(around[previous])) | set(t.reduced_set(grid).tolist())
        assert set(joined.members[j]) == want
        # the masks of a batch of indices, as a refresh of the λ-returns reads them
        mask = joined.mask(torch.tensor([j]))[0]
        assert set(np.flatnonzero(mask.numpy())) == want
    # without the option a table's sets keep their own order (exploration draws by position)
    plain = ActionSets(t)
    assert plain.members[3].tolist() == t.reduced_set(3).tolist()


def test_the_followers_action_stays_in_the_previous_actions_neighbourhood():
    """Why sets around the previous action suit 0.1 s decisions: ankle-pd's law through the
    121 actions (0.0333 Hz, 20°) changes its action by at most one level per axis from one
    decision to the next at nearly every decision (measured 99.3-100 % over 3 seeds, 30 s)."""
    trial = Trial("ankle-pd-discrete[decision_interval=0.1]")
    try:
        frame = trial.run(Scenario(fx=0.0333, fy=0.0333, mx=20, my=20, duration=15), seed=0)
    finally:
        trial.close()
    assert frame.summary["success"]
    ts = frame.timeseries
    decided = ts[ts["controller_decision"].astype(bool)]
    actions = decided[["controller_action_pitch_rad", "controller_action_roll_rad"]].to_numpy()
    sets = ActionSets(None, "previous")
    inside = [
        nearest_action(*a) in sets.members[sets.index(observation(np.zeros(6), (0, 0), prev))]
        for prev, a in itertools.pairwise(actions)
    ]
    assert np.mean(inside) >= 0.95


def test_episodes_draw_frequencies_over_the_map_when_the_preset_asks():
    preset = replace(PRESETS["quick"], frequency_max_hz=0.27)
    draws = [episode_options(preset, seed) for seed in range(200)]
    f = np.array([[d["fx"], d["fy"]] for d in draws])
    assert f.min() >= 0.0 and f.max() <= 0.27
    assert f.std(axis=0).min() > 0.05  # spread over the range, both axes on their own
    assert draws == [episode_options(preset, seed) for seed in range(200)]  # seeded
    m = np.array([[d["mx"], d["my"]] for d in draws])
    assert m.min() >= 20.0 and m.max() <= 30.0  # the magnitude draw is unchanged
    assert episode_options(PRESETS["quick"], 5) == {
        k: v for k, v in episode_options(preset, 5).items() if k in ("mx", "my")
    }

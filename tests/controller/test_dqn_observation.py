"""What DQN(λ) decides on, X = [S, ē, a_prev]: the same X in training (the Gymnasium
environment) and in the greedy controllers (ObservationTracker), the columns the network
reads, the action set of a cop-state table read from X, and the reward's CoP unit."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from controller.discrete import DiscreteActionController
from controller.dqn_lambda import N_ACTIONS, ActionSets, DQNConfig, QNetwork, reward
from controller.dqn_observation import OBSERVATION, ObservationTracker, as_observation, observation
from controller.ik import ACTIONS
from gp.state import COP_STATE
from gp.table import ActionTable, ReductionRule, reduce_actions
from harness.common.errors import HarnessError
from harness.trials.envs import PlatformBalanceEnv
from harness.trials.scenario import Scenario
from harness.trials.trial import Trial

SCENARIO = {"fx": 0.1, "fy": 0.1, "mx": 5.0, "my": 5.0}
ACTIONS_PLAYED = [60, 72, 48, 61, 59, 70, 50, 60, 66, 54]
INTERVAL = 0.5


class TrackedReplay(DiscreteActionController):
    """Plays ACTIONS_PLAYED and notes X at each decision, as hgp-dqn builds it."""

    description = "replay with the greedy controllers' observation"

    def on_start(self) -> None:
        super().on_start()
        self.tracker = ObservationTracker()
        self.seen: list[np.ndarray] = []

    def control(self, t, state):
        self.tracker.advance(state, self.cop_valid, self.cop_desired, self.step)
        return super().control(t, state)

    def choose(self, t, state):
        self.seen.append(self.tracker.observe(state))
        action = ACTIONS_PLAYED[len(self.seen) - 1]
        self.tracker.taken(action)
        return action


def test_the_environment_and_the_controllers_see_the_same_observation():
    env = PlatformBalanceEnv(**SCENARIO, duration=4.0, decision_interval=INTERVAL)
    try:
        _, info = env.reset(seed=3)
        from_env = [observation(info["state"], info["cop_error_lp"], info["previous_action"])]
        for a in ACTIONS_PLAYED[:7]:
            _, _, fallen, truncated, info = env.step(a)
            assert not fallen
            if truncated:
                break
            from_env.append(
                observation(info["state"], info["cop_error_lp"], info["previous_action"])
            )
    finally:
        env.close()
    trial = Trial("random", controller_parameters={"decision_interval": INTERVAL})
    trial.controller = TrackedReplay(name="controller")
    try:
        result = trial.run(Scenario(**SCENARIO, duration=4.0), seed=3, timeseries=False)
    finally:
        trial.close()
    assert result.summary["success"]
    seen = np.array(trial.controller.seen)
    assert len(from_env) == len(seen) == 8
    np.testing.assert_array_equal(np.array(from_env), seen)
    assert np.abs(seen[1:, 6:8]).max() > 1e-3  # ē moves
    np.testing.assert_array_equal(seen[1:, 8:], ACTIONS[ACTIONS_PLAYED[:7]])  # a_prev


def test_the_network_reads_only_the_inputs_it_names():
    torch.manual_seed(0)
    net = QNetwork((8,), (0.01, 0.0), 1.0, inputs=("state", "previous_action"))
    x = torch.from_numpy(observation(np.full(6, 0.01), (0.003, -0.002), (0.02, 0.04))).float()
    other_e = x.clone()
    other_e[6:8] = torch.tensor([0.05, 0.05])
    other_a = x.clone()
    other_a[8:10] = torch.tensor([-0.1, 0.1])
    with torch.no_grad():
        q, q_e, q_a = net(x[None]), net(other_e[None]), net(other_a[None])
    assert q.shape == (1, N_ACTIONS)
    torch.testing.assert_close(q, q_e, rtol=0, atol=0)  # ē is not an input
    assert not torch.allclose(q, q_a)  # a_prev is
    assert net.body[0].in_features == 8


def test_unknown_or_repeated_inputs_are_refused():
    for bad in ((), ("state", "state"), ("tilt",)):
        with pytest.raises(HarnessError, match="inputs"):
            DQNConfig(inputs=bad)
    with pytest.raises(HarnessError, match=r"6 \(S\) or 10"):
        as_observation(np.zeros(7))
    assert as_observation(np.arange(6.0)).tolist() == [0, 1, 2, 3, 4, 5, 0, 0, 0, 0]
    assert len(OBSERVATION) == 10


def test_a_cop_state_table_is_looked_up_from_the_low_passed_error_in_x():
    rng = np.random.default_rng(1)
    costs = rng.random((3**4, N_ACTIONS))
    table, best, sizes = reduce_actions(costs, ReductionRule(k_max=4, k_min=4, margin=0.0))
    grid = np.stack([np.linspace(-0.02, 0.02, 3), np.linspace(-0.2, 0.2, 3)] * 2)
    cop = ActionTable(grid, ACTIONS.copy(), table, best, sizes, {}, state_names=COP_STATE)
    sets = ActionSets(cop)
    for _ in range(50):
        x = observation(rng.normal(0, 0.02, 6) * [1, 1, 10, 10, 10, 10], rng.normal(0, 0.02, 2))
        want = cop.nearest_state(np.array([x[6], x[2], x[7], x[4]]))
        assert sets.index(x) == want


def test_the_reward_can_measure_the_cop_error_in_centimetres():
    d = (0.008, -0.012)  # outside the stable region
    s = np.array([d[0], d[1], 0.1, 0.2, -0.1, 0.1])
    paper = reward(s, (0.0, 0.0), DQNConfig())
    cm = reward(s, (0.0, 0.0), DQNConfig(cop_unit=0.01))
    d2_m = d[0] ** 2 + d[1] ** 2 + 0.2**2 + 0.1**2
    d2_cm = 0.8**2 + 1.2**2 + 0.2**2 + 0.1**2
    assert paper == pytest.approx(np.exp(-0.5 * d2_m / 0.5), rel=1e-12)
    assert cm == pytest.approx(np.exp(-0.5 * d2_cm / 0.5), rel=1e-12)
    assert paper > 0.95 and cm < 0.2  # in metres the term hardly sees a 14 mm error

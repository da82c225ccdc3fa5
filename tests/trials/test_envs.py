"""The Gymnasium environment over the trial loop (harness.trials.envs): the checkers of Gymnasium
and Stable-Baselines3, seeding, and the same trial as a controller driven by the same
actions through harness.trials.trial."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from controller.discrete import DiscreteActionController
from controller.ik import ACTIONS
from harness.common.errors import HarnessError
from harness.trials.envs import ENV_ID, PlatformBalanceEnv
from harness.trials.reward import REWARD_FALL, STABLE_HALF_WIDTHS_M, reward, rewards
from harness.trials.scenario import Scenario
from harness.trials.trial import STATE_PORTS, Trial, desired_cop

SCENARIO = {"fx": 0.2, "fy": 0.3, "mx": 15.0, "my": 25.0}
# a fixed action sequence that topples the robot within the episode
ACTION_SEQUENCE = [120, 120, 0, 60, 110, 120, 120, 120, 5, 120] * 6


@pytest.mark.parametrize("action_space", ["discrete", "box"])
def test_gymnasium_and_sb3_checkers_pass(action_space: str) -> None:
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = PlatformBalanceEnv(action_space=action_space, observation="scaled", duration=0.5)
    try:
        check_env(env, skip_render_check=True)
        sb3_check_env(env, warn=True)
    finally:
        env.close()


def test_registered_id_makes_the_environment() -> None:
    env = gym.make(ENV_ID, action_space="box", duration=0.3)
    try:
        assert isinstance(env.unwrapped, PlatformBalanceEnv)
        assert env.action_space.shape == (2,)
        obs, _ = env.reset(seed=0)
        assert obs.shape == (6,) and obs.dtype == np.float32
    finally:
        env.close()


def _episode(env: PlatformBalanceEnv, seed: int, actions: list[int]) -> tuple:
    obs, _ = env.reset(seed=seed, options={**SCENARIO, "duration": 6.0})
    observations, rewards_, flags = [obs], [], []
    for a in actions:
        obs, r, terminated, truncated, _ = env.step(a)
        observations.append(obs)
        rewards_.append(r)
        flags.append((terminated, truncated))
        if terminated or truncated:
            break
    return np.array(observations), np.array(rewards_), flags


class Replay(DiscreteActionController):
    """Plays a fixed action sequence, one action per decision."""

    description = "test: replays a fixed action sequence"

    def on_start(self) -> None:
        super().on_start()
        self.decisions = 0

    def choose(self, t: float, state: np.ndarray) -> int:
        self.decisions += 1
        return ACTION_SEQUENCE[self.decisions - 1]


def test_same_seed_same_sequences_and_the_same_trial_as_a_controller() -> None:
    env = PlatformBalanceEnv()
    try:
        first = _episode(env, 7, ACTION_SEQUENCE)
        other_seed = _episode(env, 8, ACTION_SEQUENCE)
        again = _episode(env, 7, ACTION_SEQUENCE)
    finally:
        env.close()
    obs, rew, flags = first
    np.testing.assert_array_equal(obs, again[0])
    np.testing.assert_array_equal(rew, again[1])
    assert flags == again[2]
    assert not np.array_equal(obs[:5], other_seed[0][:5])  # the seed is the sensors' noise
    assert flags[-1] == (True, False), "the sequence is meant to topple the robot"
    assert rew[-1] == REWARD_FALL

    # The trial that `harness evaluate --seed 7` runs, with the same actions chosen inside.
    trial = Trial("hold")
    trial.controller = Replay(name="controller")
    try:
        result = trial.run(Scenario(**SCENARIO, duration=6.0), seed=7)
    finally:
        trial.close()
    frame = result.timeseries
    assert frame is not None and result.summary["fall_cause"]
    # The controller's decision k reads the sensors' outputs after step 10 k (row 10 k + 1).
    decisions = frame.iloc[1::10]
    units = ("m", "m", "rad", "rad_s", "rad", "rad_s")
    columns = [f"sensors_{p}_{u}" for p, u in zip(STATE_PORTS, units, strict=True)]
    states = decisions[columns].to_numpy()
    n = len(obs)
    # the last observation is the state at the fall, after the last whole decision
    np.testing.assert_array_equal(obs[:-1], states[: n - 1].astype(np.float32))
    np.testing.assert_array_equal(obs[-1], frame[columns].to_numpy()[-1].astype(np.float32))
    x_d, y_d = desired_cop()
    s = states[1 : n - 1]
    expected = rewards(s[:, 0] - x_d, s[:, 1] - y_d, s[:, 3], s[:, 5], False)
    np.testing.assert_array_equal(rew[:-1], expected)
    assert len(rew) == trial.controller.decisions
    assert result.summary["fall_time_s"] == pytest.approx(float(frame["time_s"].iloc[-1]))


def test_the_scalar_reward_of_a_step_is_rewards_bit_for_bit() -> None:
    """The environment's reward of one state (floats) is the arrays' function's."""
    rng = np.random.default_rng(0)
    n = 20_000
    scales = np.array([0.02, 0.02, 2.0, 2.0])  # CoP errors (m), ankle rates (rad/s)
    values = rng.normal(size=(n, 4)) * scales * rng.choice([0.1, 1.0, 10.0], size=(n, 1))
    hx, hy = STABLE_HALF_WIDTHS_M
    edges = [(hx, hy, 0.1, -0.2), (-hx, -hy, 0.0, 0.0), (np.nextafter(hx, 1.0), 0.0, 0.3, 0.1),
             (0.0, np.nextafter(-hy, -1.0), -0.3, 0.1), (0.0, 0.0, 50.0, 50.0)]  # fmt: skip
    values = np.vstack([values, edges])
    expected = rewards(values[:, 0], values[:, 1], values[:, 2], values[:, 3], False)
    got = np.array([reward(*row) for row in values.tolist()])
    np.testing.assert_array_equal(got, expected)
    one = values[7]
    assert reward(*one.tolist()) == float(rewards(one[0], one[1], one[2], one[3], False))


def test_truncated_at_the_trials_end() -> None:
    env = PlatformBalanceEnv(duration=0.35)
    try:
        env.reset(seed=0)
        flags = [env.step(60)[2:4] for _ in range(4)]
        assert flags == [(False, False)] * 3 + [(False, True)]
        with pytest.raises(HarnessError, match="reset"):
            env.step(60)
    finally:
        env.close()


# A DQN(λ)-alone training episode (the quick preset's run, episode 425) whose actions drive
# the level pelvis into its end stops: Newton stops converging at 10.63 s before any foot tips.
SOLVER_FAILURE_EPISODE = {
    "seed": 2112863709,
    "mx": 21.078,
    "my": 24.023,
    "actions": [75, 108, 96, 65, 103, 26, 85, 106, 120, 70, 15, 120, 106, 7, 39, 49, 87, 87, 93,
                115, 90, 44],
}  # fmt: skip


def test_a_solver_failure_of_the_plant_ends_the_episode_as_a_fall() -> None:
    e = SOLVER_FAILURE_EPISODE
    env = PlatformBalanceEnv(mx=e["mx"], my=e["my"], duration=30.0, decision_interval=0.5, ik=1)
    try:
        env.reset(seed=e["seed"])
        for action in e["actions"]:
            _, reward, terminated, truncated, info = env.step(action)
            if terminated or truncated:
                break
        assert terminated and not truncated and reward == REWARD_FALL
        assert info["solver_failure"].startswith("plant: solver failure at t = 10.63 s")
        assert info["time_s"] == pytest.approx(10.63)
        stats = info["episode_stats"]
        assert stats["success"] is False and stats["steps"] == len(e["actions"])
        with pytest.raises(HarnessError, match="after the episode's end"):
            env.step(0)
        env.reset(seed=1)  # the next episode starts as usual
        assert env.step(0)[2] is False
    finally:
        env.close()


def test_reset_options_scenario_phase_and_curriculum() -> None:
    env = PlatformBalanceEnv(duration=0.2, random_phase=True, curriculum_episodes=4,
                             curriculum_start=0.5)  # fmt: skip
    try:
        _, info = env.reset(seed=3)
        assert env.scenario.mx == pytest.approx(10.0)  # half of 20 at the first episode
        phase = info["phase_rad"]
        assert all(0.0 <= p < 2 * np.pi for p in phase) and phase != (0.0, 0.0)
        _, info_again = env.reset(seed=3)
        assert info_again["phase_rad"] == phase
        for _ in range(4):
            env.reset(options={"mx": 8.0})
        assert env.scenario.mx == pytest.approx(8.0)  # full size after the curriculum
        assert env.scenario.fx == pytest.approx(0.0333)
        with pytest.raises(HarnessError, match="reset option 'speed' is not known"):
            env.reset(options={"speed": 2})
        with pytest.raises(HarnessError, match="action_space 'grid'"):
            PlatformBalanceEnv(action_space="grid")
    finally:
        env.close()


def test_box_actions_of_the_grid_give_the_discrete_trajectory() -> None:
    from controller.ik import ACTION_LIMIT

    runs = []
    for kind in ("discrete", "box"):
        env = PlatformBalanceEnv(action_space=kind, duration=1.0)
        try:
            obs, _ = env.reset(seed=2)
            seq = [obs]
            for a in (60, 70, 50, 61, 59, 72, 48, 60, 66, 60):
                act = a if kind == "discrete" else ACTIONS[a] / ACTION_LIMIT
                obs, _, terminated, truncated, _ = env.step(act)
                seq.append(obs)
            assert truncated and not terminated
            runs.append(np.array(seq))
        finally:
            env.close()
    # the same changes up to the rounding of a / 0.1 * 0.1
    np.testing.assert_allclose(runs[0], runs[1], rtol=1e-4, atol=1e-7)


def test_async_vector_env_steps_two_plants() -> None:
    from gymnasium.vector import AsyncVectorEnv

    envs = AsyncVectorEnv(
        [lambda: PlatformBalanceEnv(duration=0.5) for _ in range(2)], context="spawn"
    )
    try:
        obs, _ = envs.reset(seed=[5, 6])
        assert obs.shape == (2, 6)
        ends = []
        for _ in range(6):  # past the end of the first episode: autoreset
            obs, _, term, trunc, _ = envs.step(np.array([60, 60]))
            ends.append(bool(trunc.all()) and not term.any())
        assert ends == [False] * 4 + [True, False]
        assert not np.array_equal(obs[0], obs[1])
    finally:
        envs.close()
    single = PlatformBalanceEnv(duration=0.5)
    try:
        first, _ = single.reset(seed=5)
    finally:
        single.close()
    # the first process's first episode is the single environment's
    envs = AsyncVectorEnv([lambda: PlatformBalanceEnv(duration=0.5)] * 2, context="spawn")
    try:
        obs, _ = envs.reset(seed=[5, 6])
        np.testing.assert_array_equal(obs[0], first)
    finally:
        envs.close()


def test_sb3_subproc_vec_env_trains_a_few_steps(tmp_path) -> None:
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import SubprocVecEnv

    from harness.trials.envs import env_fns

    vec = SubprocVecEnv(env_fns(2, observation="scaled", duration=0.5), start_method="spawn")
    try:
        model = PPO("MlpPolicy", vec, n_steps=16, batch_size=16, n_epochs=1, seed=0, device="cpu")
        model.learn(total_timesteps=32)
        assert model.num_timesteps >= 32
    finally:
        vec.close()


def test_env_fns_pin_the_workers_and_leave_the_caller_free() -> None:
    """A vector environment calls one factory in the caller's process (for the spaces): that
    one must not pin the caller, while each worker runs on its own CPU."""
    import os

    from gymnasium.vector import AsyncVectorEnv

    from harness.trials.envs import env_fns

    before = os.sched_getaffinity(0)
    envs = AsyncVectorEnv(env_fns(2, duration=0.5), context="spawn")
    try:
        assert os.sched_getaffinity(0) == before
        pids = [p.pid for p in envs.processes]
        masks = [os.sched_getaffinity(pid) for pid in pids]
        if len(before) >= 2:
            assert all(len(m) == 1 for m in masks) and masks[0] != masks[1], masks
    finally:
        envs.close()

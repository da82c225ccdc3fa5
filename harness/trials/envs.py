"""The trial loop as a Gymnasium environment: ``nao_harness/PlatformBalance-v0``.

One ``step`` is one decision interval of the very loop a trial runs (platform -> plant ->
sensors -> controller -> plant, :class:`harness.trials.trial.Trial` through the master): the master
is paused just before the controller's step of each decision (:meth:`Master.advance`), the
agent sees the filtered state S the controller is about to read, and its answer is applied
by :class:`controller.external.ExternalActionController` through the same ramp, offset and
IK as every discrete-action controller. There is no second simulator path.

* **observation**: S = [X_CoP, Y_CoP, q_Ap, q̇_Ap, q_Ar, q̇_Ar] as the controller sees it
  (``observation="state"``, float32), or centred on the desired CoP and divided by the
  DQN(λ) network's fixed scale (``observation="scaled"``: numbers of order one, what
  gradient-based agents want);
* **action**: ``Discrete(121)`` (the paper's actions, :data:`controller.ik.ACTIONS`) or a
  ``Box(-1, 1, (2,))``: the change [Δq_Ap, Δq_Ar] per decision in units of the largest
  action (0.1 rad), chosen by ``action_space="discrete"|"box"``;
* **reward**: :func:`harness.trials.reward.rewards` of the state arrived in; −10 at a fall;
* ``terminated`` at a fall, ``truncated`` at the trial's (or episode's) end; the last
  step's ``info["episode_stats"]`` holds the episode's row of a learning curve (return,
  decisions, end time, stood, mean true and filtered CoP error over its 10 ms steps);
* ``info`` of every reset and step also holds ``state`` (S, float64), ``cop_error_lp`` (ē,
  the CoP error low-passed as the ``cop`` HGP state does, :mod:`gp.state`) and
  ``previous_action`` (the change applied at the previous decision, rad).

``reset(seed=s)`` runs the trial of ``harness evaluate --seed s`` (the sensors' noise and
the controller's seed are ``s``); a reset without a seed draws the trial's seed from the
environment's generator. ``reset(options=...)`` overrides the scenario of the constructor
for that episode (:data:`SCENARIO_OPTIONS`).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, TypeAlias

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from harness.common.errors import HarnessError
from harness.trials.reward import REWARD_FALL
from harness.trials.reward import reward as state_reward

if TYPE_CHECKING:
    from harness.cosim.master import Master, RunResult
    from harness.trials.scenario import Scenario

ENV_ID = "nao_harness/PlatformBalance-v0"
_RECORDED = ("plant.cop_x", "plant.cop_y", "sensors.cop_x", "sensors.cop_y")
ACTION_SPACES = ("discrete", "box")
OBSERVATIONS = ("state", "scaled")
# What reset(options=...) may change for an episode (the constructor takes the same names).
SCENARIO_OPTIONS = (
    "fx",
    "fy",
    "mx",
    "my",
    "profile",
    "duration",
    "random_phase",
    "curriculum_episodes",
    "curriculum_start",
)


# An agent's action: an index into the 121 actions (Discrete) or a change per decision (Box).
Action: TypeAlias = int | np.integer | np.ndarray
# Settings as a user gives them (constructor keywords, ``reset(options=...)``): checked by
# the constructor and :meth:`PlatformBalanceEnv._checked` before use. ``dict[str, Any]``
# is also Gymnasium's own type of ``options`` and ``info``.
Settings: TypeAlias = dict[str, Any]


def register_envs() -> None:
    """Register ``nao_harness/PlatformBalance-v0`` with Gymnasium (idempotent)."""
    from gymnasium.envs.registration import register, registry

    if ENV_ID not in registry:
        register(id=ENV_ID, entry_point="harness.trials.envs:PlatformBalanceEnv")


class PlatformBalanceEnv(gym.Env[np.ndarray, Action]):
    """The co-simulated NAO legs on the oscillating platform, one decision per step.

    Scenario settings (also per episode through ``reset(options=...)``): ``fx``, ``fy`` (Hz),
    ``mx``, ``my`` (deg), ``profile`` (a CSV in place of the sinusoid), ``duration`` (s of an
    episode; None: the trial's own, one period of the slowest axis, 10 to 60 s),
    ``random_phase`` (each axis's phase drawn uniformly from [0, 2π) per episode),
    ``curriculum_episodes`` and ``curriculum_start`` (the magnitudes grow linearly from
    ``curriculum_start`` times their value at the first episode to their full value after
    that many episodes; 0 episodes: full from the start). Loop settings (constructor only):
    ``decision_interval`` (s), ``ik`` (the controller's IK family), ``cpu`` (pin this process
    to that CPU; :func:`env_fns` gives each environment of a vector environment its own).
    """

    metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012 - Gymnasium's own API

    def __init__(
        self,
        action_space: str = "discrete",
        observation: str = "state",
        fx: float = 0.0333,
        fy: float = 0.0333,
        mx: float = 20.0,
        my: float = 20.0,
        profile: str | None = None,
        duration: float | None = None,
        random_phase: bool = False,
        curriculum_episodes: int = 0,
        curriculum_start: float = 1.0,
        decision_interval: float | None = None,
        ik: int | None = None,
        cpu: int | None = None,
    ) -> None:
        from controller.discrete import DECISION_INTERVAL, decision_steps
        from controller.dqn_observation import STATE_SCALE
        from controller.external import ExternalActionController
        from controller.ik import ACTION_LIMIT, ACTIONS
        from harness.trials.trial import CONTROL_STEP, STATE_PORTS, Trial

        if action_space not in ACTION_SPACES:
            raise HarnessError(
                f"action_space {action_space!r} is not known; allowed: {', '.join(ACTION_SPACES)}"
            )
        if observation not in OBSERVATIONS:
            raise HarnessError(
                f"observation {observation!r} is not known; allowed: {', '.join(OBSERVATIONS)}"
            )
        self.scenario_settings = self._checked(
            {
                "fx": fx,
                "fy": fy,
                "mx": mx,
                "my": my,
                "profile": profile,
                "duration": duration,
                "random_phase": random_phase,
                "curriculum_episodes": curriculum_episodes,
                "curriculum_start": curriculum_start,
            }
        )
        if cpu is not None:
            # One CPU per plant in vector environments: the plant pins its solver to the CPU
            # its run starts on, and two processes that start on the same one would share it.
            from harness.common.cpus import pin_process

            pin_process(int(cpu))
        self.action_kind = action_space
        self.observation_kind = observation
        interval = DECISION_INTERVAL if decision_interval is None else float(decision_interval)
        try:
            self.decision_steps = decision_steps(interval, CONTROL_STEP)
        except ValueError as exc:
            raise HarnessError(str(exc)) from None
        self.decision_interval = interval
        parameters: dict[str, float] = {"decision_interval": interval}
        if ik is not None:
            parameters["ik"] = float(ik)
        # The trial's own loop; its controller is the one that takes the agent's decisions.
        self.trial = Trial("hold")
        self.trial.controller = ExternalActionController(name="controller")
        self.trial.controller_parameters = parameters
        self.controller = self.trial.controller
        # What every step reads, looked up once (a step is a decision, as often as every
        # other 10 ms step): the sensors' state ports and the actions.
        self._read_state = self.trial.sensors.make_getter(list(STATE_PORTS))
        self._read_cop_valid = self.trial.sensors.make_getter(["cop_valid"])
        self._actions = ACTIONS
        self._action_limit = ACTION_LIMIT
        self._center = np.zeros(6)  # the scaled observation's centre: the desired CoP
        self._scale = STATE_SCALE
        if action_space == "discrete":
            self.action_space: spaces.Space = spaces.Discrete(len(ACTIONS))
        else:
            self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(6,), dtype=np.float32)
        self.episodes = 0  # resets so far (the curriculum's clock)
        self.master: Master | None = None
        self.trial_seed = 0
        self.scenario: Scenario | None = None
        self._next_decision = 0
        self._stage = 0
        self._cop_desired = (0.0, 0.0)
        self._previous = np.zeros(2)
        self._done = True
        self.last_result: RunResult | None = None

    # ---- settings ---------------------------------------------------------------------------
    @staticmethod
    def _checked(settings: Settings) -> Settings:
        unknown = sorted(set(settings) - set(SCENARIO_OPTIONS))
        if unknown:
            raise HarnessError(
                f"reset option {unknown[0]!r} is not known; allowed: {', '.join(SCENARIO_OPTIONS)}"
            )
        episodes = settings.get("curriculum_episodes", 0)
        if episodes is not None and (int(episodes) != episodes or episodes < 0):
            raise HarnessError(f"curriculum_episodes = {episodes!r} must be a whole number >= 0")
        start = settings.get("curriculum_start", 1.0)
        if start is not None and not (math.isfinite(start) and 0.0 <= start <= 1.0):
            raise HarnessError(f"curriculum_start = {start!r} must be within [0, 1]")
        return dict(settings)

    def _scenario(self, settings: Settings) -> Scenario:
        from harness.trials.scenario import Scenario

        episodes = int(settings["curriculum_episodes"] or 0)
        scale = 1.0
        if episodes > 0:
            start = float(settings["curriculum_start"])
            scale = start + (1.0 - start) * min(1.0, self.episodes / episodes)
        duration = settings["duration"]
        return Scenario(
            fx=float(settings["fx"]),
            fy=float(settings["fy"]),
            mx=float(settings["mx"]) * scale,
            my=float(settings["my"]) * scale,
            profile=settings["profile"],
            duration=None if duration is None else float(duration),
        )

    # ---- Gymnasium API ------------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        self._release()
        settings = {**self.scenario_settings, **self._checked(dict(options or {}))}
        self.scenario = self._scenario(settings)
        # With a seed, the trial of `harness evaluate --seed`; else one drawn from the
        # environment's generator, so a seeded sequence of resets is reproducible.
        self.trial_seed = int(seed) if seed is not None else int(self.np_random.integers(2**31))
        # Any seed >= 0: training draws its episodes' seeds from the full 32-bit range
        # (controller.dqn_train.episode_seed), which the native components take as they are.
        if self.trial_seed < 0:
            raise HarnessError(f"seed = {seed!r} must be >= 0")
        master, _ = self.trial.build(self.scenario, self.trial_seed)
        phases: tuple[float, ...] = (0.0, 0.0)
        if settings["random_phase"]:
            if self.scenario.profile is not None:
                raise HarnessError("random_phase applies to the sinusoid, not to a profile")
            phases = tuple(float(p) for p in self.np_random.uniform(0.0, 2.0 * math.pi, 2))
            master.set("platform.phase_x", phases[0])
            master.set("platform.phase_y", phases[1])
        # The CoP error of every 10 ms step, for the episode's row of a learning curve.
        self._observer = master.observe(list(_RECORDED))
        self._return = 0.0
        self._decisions = 0
        self.master = master
        self._stage = master.order.index("controller")
        from harness.trials.trial import desired_cop

        self._cop_desired = desired_cop(self.trial.step)
        self._center = np.array([*self._cop_desired, 0.0, 0.0, 0.0, 0.0])
        self.episodes += 1
        self._done = False
        self._next_decision = 0
        ended = master.start_run()
        if ended is None:
            ended = master.advance(0, self._stage)
        if ended is not None:
            self._finish(ended)
            raise HarnessError(f"the trial ended before its first decision: {ended.reason}")
        state = self._state()
        self._previous = np.zeros(2)
        info = {"time_s": 0.0, "trial_seed": self.trial_seed, "phase_rad": phases, "state": state,
                **self._extra(state)}  # fmt: skip
        return self._observation(state), info

    def step(self, action: Action) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self._done or self.master is None:
            raise HarnessError("step() after the episode's end: call reset() first")
        change = self._change(action)
        self.controller.set_next(change)
        self._previous = np.asarray(change, dtype=float).copy()
        self._next_decision += self.decision_steps
        ended = self.master.advance(self._next_decision, self._stage)
        state = self._state()
        fallen = solver_fall = False
        if ended is not None:
            # The plant calls a solver failure a fall ("fall_cause" 4): Newton diverges only
            # in postures at the joints' end stops, where the robot is lost (docs/decisions.md,
            # "A solver failure of the plant ends an episode as a fall"). It ends the episode
            # as a fall; any other failure of a component is an error.
            solver_fall = self._solver_failure(ended)
            if not ended.ok and not solver_fall:
                self._finish(ended)
                raise HarnessError(f"trial failed: {ended.reason}: {ended.message}")
            fallen = bool(self.trial.plant.get_value("fallen"))
        if fallen:
            reward = REWARD_FALL
        else:
            # rewards() of this one state, in floats (harness.trials.reward.reward)
            x_d, y_d = self._cop_desired
            cop_x, cop_y, _, qd_ap, _, qd_ar = state.tolist()
            reward = state_reward(cop_x - x_d, cop_y - y_d, qd_ap, qd_ar)
        self._return += reward
        self._decisions += 1
        time_s = self.master.start + self.master.position[0] * self.master.step
        info: dict[str, Any] = {"time_s": time_s, "state": state, **self._extra(state)}
        if ended is not None:
            if solver_fall:
                info["solver_failure"] = ended.message
            time_s = info["time_s"] = float(ended.time)
            info["episode_stats"] = self._episode_stats(time_s, fallen)
            self._finish(ended)
        return self._observation(state), reward, fallen, ended is not None and not fallen, info

    def close(self) -> None:
        self._release()
        self.trial.close()

    # ---- inside ---------------------------------------------------------------------------------
    def _change(self, action: Action) -> np.ndarray:
        actions = self._actions
        if self.action_kind == "discrete":
            index = int(action)
            if not 0 <= index < len(actions):
                raise HarnessError(f"action {action!r} is not within 0 to {len(actions) - 1}")
            return actions[index]
        a = np.asarray(action, dtype=np.float64).reshape(2)
        return np.clip(a, -1.0, 1.0) * self._action_limit

    def _state(self) -> np.ndarray:
        """S as the controller reads it at this decision (the sensors' outputs)."""
        return np.array(self._read_state(), dtype=float)

    def _extra(self, state: np.ndarray) -> dict[str, np.ndarray]:
        """What a learner may add to S: ē as the controller computes it at this decision
        (the ``cop`` HGP state's low-pass) and the change applied at the previous one."""
        valid = bool(self._read_cop_valid()[0])
        return {
            "cop_error_lp": self.controller.cop_error_lp(state, valid),
            "previous_action": self._previous.copy(),
        }

    def _observation(self, state: np.ndarray) -> np.ndarray:
        if self.observation_kind == "scaled":
            # scale_state(state, self._cop_desired), its centre made once per episode
            return ((state - self._center) / self._scale).astype(np.float32)
        return state.astype(np.float32)

    def _solver_failure(self, ended: RunResult) -> bool:
        from harness.robot.plant import SOLVER_FAILURE

        return (
            not ended.ok
            and ended.failed_component == self.trial.plant.name
            and int(self.trial.plant.get_value("fall_cause")) == SOLVER_FAILURE
        )

    def _episode_stats(self, end_time: float, fallen: bool) -> dict[str, float | int | bool]:
        """The row of ``harness train``'s learning curve (curve.csv) for this episode."""
        frame = self._observer.to_dataframe()
        x_d, y_d = self._cop_desired
        true = np.hypot(frame["plant.cop_x"] - x_d, frame["plant.cop_y"] - y_d)
        filtered = np.hypot(frame["sensors.cop_x"] - x_d, frame["sensors.cop_y"] - y_d)
        return {
            "return": round(self._return, 6),
            "steps": self._decisions,
            "end_time_s": round(end_time, 4),
            "success": not fallen,
            "cop_err_true_mean_m": float(true.mean()),
            "cop_err_filtered_mean_m": float(filtered.mean()),
        }

    def _finish(self, result: RunResult) -> None:
        # Reset at once, as a trial does after its run: the plant's solver run ends there.
        self.last_result = result
        self._done = True
        self._release()

    def _release(self) -> None:
        if self.master is not None:
            for component in self.master.components.values():
                component.reset()
            self.master = None


def env_fns(n: int, **settings: Any) -> list[Callable[[], PlatformBalanceEnv]]:
    """``n`` environment factories for a vector environment (``AsyncVectorEnv``,
    ``SubprocVecEnv``), each pinned to its own CPU of this process's set, in turn.

    Only a factory called in another process (a vector environment's worker) pins it: the
    vector environment also calls one here, for the spaces, and pinning this process would
    leave the caller (and a learner in it) on one CPU for good.
    """
    from functools import partial

    from harness.common.cpus import local_cpus

    cpus: list[int | None] = [*local_cpus()] or [None]
    here = os.getpid()
    return [partial(_worker_env, here, cpus[i % len(cpus)], settings) for i in range(n)]


def _worker_env(creator: int, cpu: int | None, settings: Settings) -> PlatformBalanceEnv:
    return PlatformBalanceEnv(**settings, cpu=cpu if os.getpid() != creator else None)


def scale_state(state: np.ndarray, cop_desired: tuple[float, float]) -> np.ndarray:
    """S centred on the desired CoP and divided by DQN(λ)'s fixed input scale (float32)."""
    from controller.dqn_observation import STATE_SCALE

    center = np.array([cop_desired[0], cop_desired[1], 0.0, 0.0, 0.0, 0.0])
    return ((np.asarray(state, dtype=float) - center) / STATE_SCALE).astype(np.float32)


register_envs()

__all__ = [
    "ACTION_SPACES",
    "ENV_ID",
    "OBSERVATIONS",
    "SCENARIO_OPTIONS",
    "PlatformBalanceEnv",
    "env_fns",
    "register_envs",
    "scale_state",
]

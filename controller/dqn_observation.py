"""What DQN(λ) decides on: the observation X = [S, ē, a_prev] and how a controller builds it.

* S, the 6-D state the controller reads (the paper's input);
* ē, the CoP error low-passed as ``ankle-pd`` and the HGP's ``cop`` state low-pass it
  (:func:`controller.ankle_pd.lowpass_error`, T = :data:`gp.state.COP_TIME_CONSTANT`), kept
  at every communication step; a ``cop``-state table's sets are looked up with it;
* a_prev, the previous decision's action (rad).

The Q-network reads the parts :attr:`controller.dqn_lambda.DQNConfig.inputs` names. Training
gets ē and a_prev from the environment's ``info`` (:mod:`harness.trials.envs`); the greedy
controllers (:mod:`controller.dqn`) build the same X with :class:`ObservationTracker`, and a
test checks that the two agree at every decision.
"""

from __future__ import annotations

import numpy as np

from controller.ik import ACTIONS
from gp.state import COP_STATE, StateReader
from harness.common.errors import HarnessError

# X = [S, ē, a_prev]: the 6-D state S the controller
# reads, the CoP error low-passed as ankle-pd and the HGP's cop state low-pass it
# (controller.ankle_pd.lowpass_error, T = COP_TIME_CONSTANT) and the previous decision's
# action (rad). The network reads the parts DQNConfig.inputs names; the action sets read the
# table's state from X (a cop-state table needs ē).
OBSERVATION = (
    "cop_x", "cop_y", "q_ap", "qd_ap", "q_ar", "qd_ar",  # S
    "cop_err_lp_x", "cop_err_lp_y",  # ē
    "previous_action_pitch", "previous_action_roll",  # a_prev
)  # fmt: skip
INPUTS: dict[str, slice] = {
    "state": slice(0, 6),
    "cop_lowpass": slice(6, 8),
    "previous_action": slice(8, 10),
}
# Fixed input scaling of the Q-network: the CoP error (m) and the ankle angles (rad) and
# rates (rad/s) of a standing robot, the low-passed error (m) and the largest action (rad),
# so that the network sees numbers of order one.
OBSERVATION_SCALE = np.array([0.02, 0.02, 0.3, 2.0, 0.3, 2.0, 0.02, 0.02, 0.1, 0.1])
STATE_SCALE = OBSERVATION_SCALE[:6]


def as_observation(x: np.ndarray) -> np.ndarray:
    """X from X, or from S alone (ē and a_prev zero, what the paper's agent knows)."""
    x = np.asarray(x)
    if x.shape == (len(OBSERVATION),):
        return x
    if x.shape == (6,):
        return observation(x)
    raise HarnessError(f"an observation has 6 (S) or {len(OBSERVATION)} (X) values, not {x.shape}")


def input_columns(inputs: tuple[str, ...]) -> np.ndarray:
    """The columns of X (OBSERVATION) that the inputs ``inputs`` name, in that order."""
    return np.concatenate([np.arange(len(OBSERVATION))[INPUTS[name]] for name in inputs])


def observation(
    state: np.ndarray,
    cop_error_lp: np.ndarray | tuple[float, float] = (0.0, 0.0),
    previous_action: np.ndarray | tuple[float, float] = (0.0, 0.0),
) -> np.ndarray:
    """X = [S, ē, a_prev] (float64): what the agent and the greedy controllers decide on."""
    return np.concatenate(
        [np.asarray(state, dtype=float)[:6], np.asarray(cop_error_lp, float),
         np.asarray(previous_action, float)]
    )  # fmt: skip


class ObservationTracker:
    """X as a controller builds it: ē advanced at every communication step (the ``cop``
    state's low-pass, :class:`gp.state.StateReader`), a_prev noted at each decision."""

    def __init__(self) -> None:
        self.reader = StateReader(COP_STATE)
        self.previous = np.zeros(2)

    def reset(self) -> None:
        self.reader.reset()
        self.previous = np.zeros(2)

    def advance(
        self, state: np.ndarray, cop_valid: bool, desired: tuple[float, float], step: float
    ) -> None:
        self.reader.advance(state, cop_valid, desired, step)

    def observe(self, state: np.ndarray) -> np.ndarray:
        return observation(state, self.reader.e_bar, self.previous)

    def taken(self, action: int) -> None:
        self.previous = ACTIONS[action].copy()


__all__ = [
    "INPUTS",
    "OBSERVATION",
    "OBSERVATION_SCALE",
    "STATE_SCALE",
    "ObservationTracker",
    "as_observation",
    "input_columns",
    "observation",
]

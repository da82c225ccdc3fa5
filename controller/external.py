"""A controller whose every decision is made outside the loop (a Gymnasium agent).

The environment (:mod:`harness.trials.envs`) pauses the master just before this controller's step
of a decision, reads the filtered state the controller is about to see, asks the agent and
hands the answer over with :meth:`ExternalActionController.set_next`; the controller then
applies it through the same ramp, offset and IK as every discrete-action controller
(:mod:`controller.discrete`), so an agent and a built-in controller act through one path.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from controller.discrete import DiscreteActionController
from controller.ik import ACTIONS, NO_CHANGE
from gp.state import COP_STATE, StateReader


class ExternalActionController(DiscreteActionController):
    """Applies the change handed over by :meth:`set_next` at each decision."""

    description = "decisions made outside the loop (the Gymnasium environment's agent)"

    def __init__(self, name: str = "controller") -> None:
        super().__init__(name)
        self._next = ACTIONS[NO_CHANGE]
        # ē of the cop HGP state, kept every step for agents that need it (DQN(λ) on a
        # cop-state table): the agent sees the loop only at decisions.
        self.reader = StateReader(COP_STATE)

    def on_start(self) -> None:
        super().on_start()
        self.reader.reset()
        self._desired = self.cop_desired

    def cop_error_lp(self, state: np.ndarray, cop_valid: bool) -> np.ndarray:
        """ē (m, fore-aft and lateral) as this step will make it from S: what a controller
        that advances its low-pass and then decides (``hgp``) sees at this decision."""
        return self.reader.advanced(state, cop_valid, self.cop_desired, self.step).copy()

    def control(self, t: float, state: np.ndarray) -> Mapping[str, float]:
        self.reader.advance(state, self.cop_valid, self._desired, self.step)
        return super().control(t, state)

    def set_next(self, change: np.ndarray) -> None:
        """The change [Δq_Ap, Δq_Ar] (rad) of the next decision."""
        self._next = change

    def change(self, t: float, state: np.ndarray) -> np.ndarray:
        return self._next


__all__ = ["ExternalActionController"]

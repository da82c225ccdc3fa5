"""``random``: a uniformly random discrete action every decision (seeded)."""

from __future__ import annotations

import numpy as np

from controller.discrete import DiscreteActionController
from controller.ik import ACTIONS


class RandomController(DiscreteActionController):
    description = "uniform over the 121 discrete actions every decision (seeded)"

    def on_start(self) -> None:
        super().on_start()
        self.rng = np.random.default_rng(self.seed)

    def choose(self, t: float, state: np.ndarray) -> int:
        return int(self.rng.integers(len(ACTIONS)))

"""``plugin-lean``: leans the legs slightly backward, through the harness's IK."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from controller.base import Controller
from controller.ik import ik_targets

LEAN = 0.02  # rad of ankle pitch offset, reached over the first second


class LeanController(Controller):
    description = "test plug-in: leans the legs 0.02 rad backward over the first second"

    def control(self, t: float, state: np.ndarray) -> Mapping[str, float]:
        return ik_targets(LEAN * min(t, 1.0), 0.0)

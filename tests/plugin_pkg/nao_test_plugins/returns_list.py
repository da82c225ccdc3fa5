"""``plugin-list``: a controller that returns its targets as a list, against the API."""

from __future__ import annotations

import numpy as np

from controller.base import Controller


class ListController(Controller):
    description = "test plug-in: returns a list of targets instead of a mapping"

    def control(self, t: float, state: np.ndarray) -> list[float]:  # type: ignore[override]
        return list(self.standing.values())

"""``ankle-pd-discrete``: ``ankle-pd`` restricted to the paper's 121 discrete actions.

Each step it computes ankle-pd's continuous offset command and applies the discrete action
(11 levels per axis, :data:`controller.ik.ACTION_LEVELS`) that brings the accumulated offset
nearest to it. It answers one question about the action space that the learned controllers
(``hgp``, ``hgp-dqn``, ``dqn``) share: can a policy that may only change the ankle offset by
0, ±0.02, ..., ±0.1 rad per 10 ms step balance the robot at all? On the plant it does
(tests/test_ankle_pd_discrete.py): the limits of the learned controllers are their policies',
not their actions'.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from controller.ankle_pd import AnklePDController
from controller.ik import ACTION_LEVELS, AnkleOffset, ik_targets


class DiscreteAnklePDController(AnklePDController):
    description = "ankle-pd through the 121 discrete actions (nearest level per axis)"

    def on_start(self) -> None:
        super().on_start()
        self.discrete = AnkleOffset()

    def control(self, t: float, state: np.ndarray) -> Mapping[str, float]:
        super().control(t, state)  # advances ankle-pd's continuous command self.offset
        wanted = self.offset - self.discrete.value
        i = np.abs(ACTION_LEVELS[None, :] - wanted[:, None]).argmin(axis=1)
        pitch, roll = float(ACTION_LEVELS[i[0]]), float(ACTION_LEVELS[i[1]])
        self.set_action(pitch, roll)
        o_p, o_r = self.discrete.apply(pitch, roll)
        return ik_targets(o_p, o_r, self.standing)

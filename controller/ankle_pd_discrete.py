"""``ankle-pd-discrete``: ``ankle-pd`` restricted to the paper's 121 discrete actions.

Every servo step it advances ankle-pd's continuous law (:class:`controller.ankle_pd.AnklePDLaw`);
at each decision (every ``decision_interval``, :mod:`controller.discrete`) it takes the
discrete action (11 levels per axis, :data:`controller.ik.ACTION_LEVELS`) that brings the
accumulated offset nearest to the law's command. It answers one question about the action
space that the learned controllers (``hgp``, ``hgp-dqn``, ``dqn``) share: can a policy that
may only change the ankle offset by 0, ±0.02, ..., ±0.1 rad per decision balance the robot?
On the plant it does (tests/controller/test_ankle_pd_discrete.py): the limits of the learned
controllers are their policies', not their actions'.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict

import numpy as np

from controller.ankle_pd import DEFAULT_GAINS, AnklePDGains, AnklePDLaw, gain_ports
from controller.discrete import DECISION_PORTS, DiscreteActionController
from controller.ik import ACTION_LEVELS, IK_PORT
from harness.cosim.spec import ports_from_spec


class DiscreteAnklePDController(DiscreteActionController):
    description = "ankle-pd through the 121 discrete actions (nearest level per axis)"
    ports = (*ports_from_spec("controller"), *DECISION_PORTS, IK_PORT, *gain_ports())

    def on_start(self) -> None:
        super().on_start()
        values = {name: float(self.get_value(name)) for name in asdict(DEFAULT_GAINS)}
        self.law = AnklePDLaw(AnklePDGains(**values), self.family)

    def control(self, t: float, state: np.ndarray) -> Mapping[str, float]:
        self._command = self.law.update(state, self.cop_valid, self.cop_desired, self.step)
        return super().control(t, state)

    def choose(self, t: float, state: np.ndarray) -> int:
        wanted = self._command - self.offset.value
        i = np.abs(ACTION_LEVELS[None, :] - wanted[:, None]).argmin(axis=1)
        return int(i[0]) * len(ACTION_LEVELS) + int(i[1])

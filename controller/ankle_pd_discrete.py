"""``ankle-pd-discrete``: ``ankle-pd`` restricted to the paper's 121 discrete actions.

Every servo step it advances ankle-pd's continuous law (:class:`controller.ankle_pd.AnklePDLaw`);
at each decision (every ``decision_interval``, :mod:`controller.discrete`) it takes the
discrete action (11 levels per axis, :data:`controller.ik.ACTION_LEVELS`) that brings the
accumulated offset nearest to the law's command.

Two parameters shape how it follows (both measured on the Fig. 8 map and Table 1's error,
``docs/decisions.md``, "The action path at 0.1 s"):

* ``lookahead`` (s): aim at the command extrapolated this far ahead along its change over
  the last decision, so that the offset, which reaches its aim at the interval's end, does
  not lag the command by an interval (0.1 s at 0.1 s decisions: 26 cells of 100 % instead
  of 21; 0.2 s overshoots);
* ``level_exponent``: the spacing of the 11 levels (:func:`harness.robot.actions.action_levels`;
  1 the learned controllers' even levels; 2 levels crowded toward zero, less CoP error).

With a ``level_exponent`` other than 1 the action outputs are those levels' changes, not
members of :data:`controller.ik.ACTIONS`. It answers one question about the action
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
from harness.cosim.component import Port
from harness.cosim.spec import ports_from_spec
from harness.robot.actions import action_levels

LOOKAHEAD_PORT = Port(
    "lookahead",
    "parameter",
    start=0.0,
    unit="s",
    min=0.0,
    max=1.0,
    description="aim at the law's command extrapolated this far ahead (its change over the "
    "last decision interval); 0: at the command itself",
)
LEVELS_PORT = Port(
    "level_exponent",
    "parameter",
    start=1.0,
    min=1.0,
    max=4.0,
    description="spacing of the 11 levels per axis: |x|^exponent of even x in [-1, 1] times "
    "0.1 rad; 1 the learned controllers' even levels",
)


class DiscreteAnklePDController(DiscreteActionController):
    description = "ankle-pd through the 121 discrete actions (nearest level per axis)"
    ports = (
        *ports_from_spec("controller"),
        *DECISION_PORTS,
        IK_PORT,
        *gain_ports(),
        LOOKAHEAD_PORT,
        LEVELS_PORT,
    )

    def on_start(self) -> None:
        super().on_start()
        values = {name: float(self.get_value(name)) for name in asdict(DEFAULT_GAINS)}
        self.law = AnklePDLaw(AnklePDGains(**values), self.family)
        self._lookahead = float(self.get_value("lookahead"))
        self._last_command: np.ndarray | None = None
        self._levels = action_levels(float(self.get_value("level_exponent")))

    def control(self, t: float, state: np.ndarray) -> Mapping[str, float]:
        self._command = self.law.update(state, self.cop_valid, self.cop_desired, self.step)
        return super().control(t, state)

    def choose(self, t: float, state: np.ndarray) -> int:
        command = self._command
        if self._lookahead > 0.0:
            last = command if self._last_command is None else self._last_command
            command = command + (command - last) * (self._lookahead / self.decision_interval)
            self._last_command = self._command.copy()
        wanted = command - self.offset.value
        i = np.abs(self._levels[None, :] - wanted[:, None]).argmin(axis=1)
        return int(i[0]) * len(ACTION_LEVELS) + int(i[1])

    def change(self, t: float, state: np.ndarray) -> np.ndarray:
        """The chosen levels' change (with even levels: ACTIONS[choose(...)] exactly)."""
        index = self.choose(t, state)
        i, j = divmod(index, len(ACTION_LEVELS))
        return np.array([self._levels[i], self._levels[j]])

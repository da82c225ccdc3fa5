"""Controllers that act through the paper's 121 discrete actions, one decision per interval.

A subclass only chooses an action index (into :data:`controller.ik.ACTIONS`)::

    class Still(DiscreteActionController):
        description = "never changes the offset"

        def choose(self, t, state):
            return NO_CHANGE

Everything after the choice is here, the same for every such controller:

* **Decision interval.** The controller decides at t = 0 and then every
  ``decision_interval`` seconds (parameter port, default 0.1 s; a whole number of
  communication steps). The paper does not state its control period; one action applied in
  one 10 ms servo step throws the CoP to the foot's edge (``docs/decisions.md``).
* **Ramp.** The chosen change [Δq_Ap, Δq_Ar] is spread evenly over the interval's servo
  steps, so the largest action (0.1 rad per 0.1 s) is 1 rad/s, within the servos' speed.
* **Offset and IK.** The changes accumulate into the ankle offset
  (:class:`controller.ik.AnkleOffset`, braking smoothly at its limits) and
  :func:`controller.ik.ik_targets` maps it to the 10 joint targets, in the IK family of the
  parameter ``ik`` (0 parallelogram, the default; 1 level pelvis).
* **Outputs.** ``action_pitch`` / ``action_roll`` hold the decision's action for the whole
  interval; the output ``decision`` is 1 on the step a decision was taken, else 0.

Subclasses that need set-up per trial override :meth:`on_start` and call ``super()``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import ClassVar

import numpy as np

from controller.base import Controller
from controller.ik import ACTIONS, IK_PORT, AnkleOffset, IKFamily, ik_targets
from harness.cosim.component import Port, PortInfo, Value
from harness.cosim.spec import ports_from_spec
from harness.robot.actions import DECISION_INTERVAL

DECISION_PORTS: tuple[PortInfo, ...] = (
    Port(
        "decision_interval",
        "parameter",
        start=DECISION_INTERVAL,
        unit="s",
        description="time between two decisions; the action is spread over it",
        min=0.0,
        min_exclusive=True,
    ),
    Port(
        "ramp",
        "parameter",
        type="Integer",
        start=0,
        description="how a decision's change is spread: 0 a constant rate over the interval, "
        "1 a rate that ramps from the last decision's over the first half of the interval",
        allowed=(0, 1),
    ),
    Port(
        "decision",
        "output",
        type="Boolean",
        start=False,
        description="true on the step at which a decision was taken",
    ),
)


def decision_steps(interval: float, step: float) -> int:
    """Servo steps per decision; the interval must be a whole number of steps."""
    if not (math.isfinite(interval) and interval > 0.0):
        raise ValueError(f"decision_interval = {interval!r} s must be a positive number")
    n = round(interval / step)
    if n < 1 or abs(n * step - interval) > 1e-9 * max(1.0, interval):
        raise ValueError(
            f"decision_interval = {interval!r} s must be a whole number of communication "
            f"steps ({step:g} s)"
        )
    return n


def ik_family(value: int) -> IKFamily:
    """The IK family of the parameter ``ik``; a clear error for another value."""
    try:
        return IKFamily(value)
    except ValueError:
        allowed = ", ".join(f"{int(f)} ({f.name.lower()})" for f in IKFamily)
        raise ValueError(f"ik = {value!r} is not an IK family; allowed: {allowed}") from None


def spread_change(
    change: np.ndarray, n: int, rate_before: np.ndarray, ramp: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """How one decision's change [Δq_Ap, Δq_Ar] (rad) is spread over its n servo steps:
    the change per step ([n, 2], summing to ``change``) and the rate (change per step) at
    the interval's end, which the next decision's ramp starts from.

    ``ramp`` 0 (the default): the same change every step, a step of the rate at each
    decision. ``ramp`` 1: the rate moves linearly from ``rate_before`` to its new value over
    the first half of the interval and holds it, the total still the decision's change:
    r_j = r_0 + (r_1 − r_0)·w_j, w_j = min(1, (j + 1)/m), m = n/2, so
    r_1 = r_0 + (change − n·r_0)/Σw. Measured against the step (docs/decisions.md, "The
    action path at 0.1 s"): it does not cut the CoP's swing and is not the default.
    """
    if ramp == 0:
        rate = change / n
        return np.tile(rate, (n, 1)), rate
    m = max(1, n // 2)
    w = np.minimum(1.0, (np.arange(n) + 1.0) / m)
    rate = rate_before + (change - n * rate_before) / w.sum()
    return rate_before + (rate - rate_before) * w[:, None], rate


class DiscreteActionController(Controller):
    """Base class: decide every interval among ACTIONS, ramp the change, IK to the targets."""

    ports: ClassVar = (*ports_from_spec("controller"), *DECISION_PORTS, IK_PORT)

    def __init__(self, name: str = "controller") -> None:
        super().__init__(name)
        self.family = IKFamily.PARALLEL
        self.offset = AnkleOffset(self.family)
        self._decision_vr = self.vr["decision"]
        self._left = 0  # servo steps left in the current decision's spread
        self._per_step = np.zeros(2)
        self._rate = np.zeros(2)
        self._steps = np.zeros((0, 2))

    @property
    def decision_interval(self) -> float:
        return float(self.get_value("decision_interval"))

    def check_parameters(self, values: Mapping[str, Value], step: float | None) -> None:
        """The ports' own checks, and a decision interval of whole communication steps (when
        the step is known): refused before a run instead of at its first decision."""
        super().check_parameters(values, step)
        if step is not None:
            decision_steps(float(self.parameter("decision_interval", values)), step)

    def on_start(self) -> None:
        # A bad value ends the trial with its message: here if it is not a positive number,
        # at the first decision if it is not a whole number of communication steps.
        interval = self.decision_interval
        if not (math.isfinite(interval) and interval > 0.0):
            raise ValueError(f"decision_interval = {interval!r} s must be a positive number")
        self.family = ik_family(int(self.get_value("ik")))
        self.offset = AnkleOffset(self.family)
        self._left = 0
        self._per_step[:] = 0.0
        self._ramp = int(self.get_value("ramp"))
        self._rate = np.zeros(2)  # change per step at the end of the last decision's spread
        self._steps = np.zeros((0, 2))  # the current decision's change per servo step

    def control(self, t: float, state: np.ndarray) -> Mapping[str, float]:
        h = self.step
        decided = self._left <= 0
        if decided:
            n = decision_steps(self.decision_interval, h)
            pitch, roll = self.change(t, state)
            self.set_action(float(pitch), float(roll))
            self._steps, self._rate = spread_change(
                np.array([pitch, roll], dtype=float), n, self._rate, self._ramp
            )
            self._left = n
        self.values[self._decision_vr] = decided
        self._per_step = self._steps[len(self._steps) - self._left]
        self._left -= 1
        o_p, o_r = self.offset.advance(self._per_step, h)
        return ik_targets(o_p, o_r, self.family)

    # ---- what a subclass overrides -------------------------------------------------------
    def change(self, t: float, state: np.ndarray) -> np.ndarray:
        """The change [Δq_Ap, Δq_Ar] (rad) of the decision at ``t``: the chosen action's.
        A controller with continuous changes (an agent's Box action) overrides this."""
        return ACTIONS[self.choose(t, state)]

    def choose(self, t: float, state: np.ndarray) -> int:
        """The action index (into ACTIONS) for the decision at ``t`` from the state S."""
        raise NotImplementedError

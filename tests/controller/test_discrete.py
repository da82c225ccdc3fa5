"""Discrete-action controllers (controller.discrete): one decision per interval, the change
spread over it at the servo cycle, accumulated into the offset and mapped by the IK."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controller.base import STATE_INPUTS
from controller.discrete import DiscreteActionController, decision_steps
from controller.export import export_controller_fmu
from controller.ik import ACTION_LIMIT, ACTIONS, NO_CHANGE, ik_targets
from harness.common.errors import HarnessError
from harness.cosim.component import Status
from harness.cosim.lifecycle import start_component
from harness.robot.nao import JOINTS
from harness.trials.scenario import Scenario
from harness.trials.trial import Trial

H = 0.01


class Scripted(DiscreteActionController):
    """Takes the actions of a list, one per decision, and remembers what it was shown."""

    description = "test: scripted actions"
    script: tuple[int, ...] = (120, 0, NO_CHANGE, 60, 7)

    def on_start(self) -> None:
        super().on_start()
        self.seen: list[tuple[float, float]] = []

    def choose(self, t: float, state: np.ndarray) -> int:
        self.seen.append((t, float(state[0])))
        return self.script[len(self.seen) - 1]


def start(c: DiscreteActionController, **parameters: float) -> None:
    start_component(c, values=parameters)


def step(c: DiscreteActionController, n: int) -> dict[str, float]:
    for name in STATE_INPUTS:
        c.set_value(name, 0.0)
    c.set_value("cop_x", float(n))  # tells the controller which step it was shown
    c.set_value("cop_valid", True)
    assert c.do_step(n * H, H) is Status.OK, c.message
    return {j: c.get_value(f"target_{j}") for j in JOINTS}


@pytest.mark.parametrize("interval", [0.1, 0.2, 0.05])
def test_one_decision_per_interval_spread_evenly_over_it(interval: float) -> None:
    c = Scripted()
    start(c, decision_interval=interval)
    n = round(interval / H)
    offset = np.zeros(2)
    for k in range(len(Scripted.script) * n):
        targets = step(c, k)
        decision, into = divmod(k, n)
        action = ACTIONS[Scripted.script[decision]]
        # the decision's action on the outputs for the whole interval, the flag on its step
        assert (c.get_value("action_pitch"), c.get_value("action_roll")) == tuple(action)
        assert c.get_value("decision") == (into == 0)
        offset = offset + action / n
        np.testing.assert_allclose(c.offset.value, offset, atol=1e-14)
        assert targets == ik_targets(*c.offset.value)
    # chosen once per decision, from the state of the decision's step
    assert c.seen == [(pytest.approx(d * n * H), float(d * n)) for d in range(len(c.script))]


def test_the_largest_action_is_one_radian_per_second() -> None:
    c = Scripted()
    start(c)
    step(c, 0)
    rate = np.abs(c._per_step) / H
    np.testing.assert_allclose(rate, [ACTION_LIMIT / 0.1] * 2)
    assert rate.max() == pytest.approx(1.0)


@pytest.mark.parametrize(
    ("interval", "words"),
    [
        (0.0, "must be a positive number"),
        (-0.1, "must be a positive number"),
        (math.nan, "must be a positive number"),
        (0.015, "whole number of communication steps"),
    ],
)
def test_a_bad_decision_interval_ends_the_trial_with_a_message(interval, words) -> None:
    trial = Trial("random", controller_parameters={"decision_interval": interval})
    try:
        summary = trial.run(Scenario(duration=0.5), 0, timeseries=False).summary
    finally:
        trial.close()
    assert summary["status"] == "error"
    assert words in summary["message"] and "decision_interval" in summary["message"]


def test_decision_steps() -> None:
    assert decision_steps(0.1, 0.01) == 10
    assert decision_steps(0.3, 0.01) == 30
    with pytest.raises(ValueError, match="whole number"):
        decision_steps(0.005, 0.01)


def test_a_controller_without_the_port_refuses_a_decision_interval() -> None:
    with pytest.raises(HarnessError, match=r"ankle-pd.*decision_interval"):
        Trial("ankle-pd", controller_parameters={"decision_interval": 0.2})


def test_the_decision_interval_travels_into_an_exported_fmu(tmp_path) -> None:
    from fmpy import read_model_description

    fmu = export_controller_fmu("random", tmp_path / "random.fmu")
    names = {v.name: v for v in read_model_description(str(fmu)).modelVariables}
    assert names["decision_interval"].causality == "parameter"
    assert float(names["decision_interval"].start) == 0.1
    # and it is honoured there: at 0.2 s, 20 steps per decision
    trial = Trial(str(fmu), controller_parameters={"decision_interval": 0.2})
    try:
        frame = trial.run(Scenario(duration=1.0), 3).timeseries
    finally:
        trial.close()
    assert frame is not None
    assert int(frame["controller_decision"].sum()) == 5

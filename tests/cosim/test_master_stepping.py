"""The master driven piecewise (start_run, then advance to chosen points) gives the rows of
one run() call bit for bit, wherever it pauses, in both schemes."""

from __future__ import annotations

import pandas as pd
import pytest

from harness.common.errors import HarnessError
from harness.cosim.master import Master
from harness.trials.scenario import Scenario
from harness.trials.trial import Trial, _observed_variables


def _rows(pauses: list[tuple[int, int]] | None, algorithm: str = "gauss-seidel") -> tuple:
    trial = Trial("random")
    try:
        master, _ = trial.build(Scenario(fx=0.2, fy=0.3, mx=10, my=10, duration=1.0), seed=4)
        master.algorithm = algorithm
        master._built = False
        observer = master.observe(_observed_variables(master))
        if pauses is None:
            result = master.run()
        else:
            assert master.start_run() is None
            for step, stage in pauses:
                assert master.advance(step, stage) is None
                assert master.position == (step, stage)
            result = master.advance()
        frame = observer.to_dataframe()
        for component in master.components.values():
            component.reset()
        return frame, (result.status, result.time, result.reason, result.steps)
    finally:
        trial.close()


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_piecewise_run_gives_the_same_rows_as_one_run(algorithm: str) -> None:
    whole, result = _rows(None, algorithm)
    # before every component of a few steps, several pauses in one step, whole steps
    pauses = [(0, 0), (0, 1), (0, 3), (1, 2), (7, 0), (7, 3), (10, 3), (20, 3), (50, 1)]
    pieces, result_pieces = _rows(pauses, algorithm)
    assert len(whole) == 101
    pd.testing.assert_frame_equal(whole, pieces, check_exact=True)
    assert result == result_pieces


def test_a_run_ended_by_a_fall_ends_the_same_piecewise() -> None:
    trial = Trial("random")
    try:
        scenario = Scenario(fx=0.0, fy=0.5, mx=0.0, my=40.0, duration=6.0)
        ends = []
        for piecewise in (False, True):
            master, _ = trial.build(scenario, seed=1)
            if piecewise:
                assert master.start_run() is None
                result = None
                for k in range(0, 601, 10):
                    result = master.advance(k, 3)
                    if result is not None:
                        break
                assert result is not None
                assert master.advance(600) is result  # an ended run stays ended
            else:
                result = master.run()
            for component in master.components.values():
                component.reset()
            ends.append((result.reason, result.time, result.steps))
        assert ends[0][0] == "stop condition plant.fallen"
        assert ends[0] == ends[1]
    finally:
        trial.close()


def test_advance_needs_a_started_run() -> None:
    trial = Trial("hold")
    try:
        master, _ = trial.build(Scenario(duration=0.1), seed=0)
        with pytest.raises(HarnessError, match="start_run"):
            master.advance(1)
    finally:
        trial.close()


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_piecewise_with_a_shortened_last_step_and_an_event(algorithm: str) -> None:
    from native_components import Gain, Lag

    def build() -> tuple:
        m = Master(step=0.25, stop=1.6, shorten_last_step=True, algorithm=algorithm)
        m.add(Lag("L"))
        m.add(Gain("G"))
        m.connect("L.y", "G.u")
        m.connect("G.y", "L.u")
        m.set("L.y0", 1.0)
        m.set("G.k", 0.9)
        m.at(0.5, "L.k", 2.0)  # an event at a step where the piecewise run pauses
        return m, m.observe(["L.y", "G.y"])

    m, obs = build()
    whole = m.run()
    frame = obs.to_dataframe()
    m, obs = build()
    assert m.start_run() is None
    for step, stage in [(0, 1), (2, 0), (2, 1), (6, 1)]:
        assert m.advance(step, stage) is None
    pieces = m.advance()
    pd.testing.assert_frame_equal(frame, obs.to_dataframe(), check_exact=True)
    assert (whole.time, whole.steps, pieces.time, pieces.steps) == (1.6, 7, 1.6, 7)
    assert frame["time"].iloc[-1] == pytest.approx(1.6)

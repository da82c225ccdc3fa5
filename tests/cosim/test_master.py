"""The master against analytic discrete sequences."""

from __future__ import annotations

import numpy as np
import pytest
from native_components import Clock, Faulty, Gain, Lag

from harness.common.errors import HarnessError
from harness.cosim.component import Status
from harness.cosim.master import Master

ALPHA, BETA, KA, KB, A0 = 0.3, 0.6, 0.8, -1.5, 1.0


def lag_loop(algorithm: str, steps: int = 20) -> tuple[Master, object]:
    m = Master(step=0.1, stop=0.1 * steps, algorithm=algorithm)
    m.add(Lag("A"))
    m.add(Lag("B"))
    m.connect("A.y", "B.u")
    m.connect("B.y", "A.u")
    for name, value in {"A.a": ALPHA, "B.a": BETA, "A.k": KA, "B.k": KB, "A.y0": A0}.items():
        m.set(name, value)
    return m, m.observe(["A.y", "B.y"])


def test_feedback_loop_jacobi_is_the_matrix_power_sequence():
    m, obs = lag_loop("jacobi")
    assert m.run().status is Status.OK
    got = obs.to_dataframe()[["A.y", "B.y"]].to_numpy()
    # Both read the other's value of t: x[n+1] = M x[n].
    M = np.array([[1 - ALPHA, ALPHA * KA], [BETA * KB, 1 - BETA]])
    want = np.array([np.linalg.matrix_power(M, n) @ [A0, 0.0] for n in range(21)])
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-14)
    assert m.delays() == {"A.y -> B.u": 1, "B.y -> A.u": 1}


def test_feedback_loop_gauss_seidel_is_the_matrix_power_sequence():
    m, obs = lag_loop("gauss-seidel")
    assert m.run().status is Status.OK
    got = obs.to_dataframe()[["A.y", "B.y"]].to_numpy()
    # A steps first with B's value of t; B then reads A's new value: B sees no delay.
    M = np.array(
        [
            [1 - ALPHA, ALPHA * KA],
            [BETA * KB * (1 - ALPHA), 1 - BETA + BETA * KB * ALPHA * KA],
        ]
    )
    want = np.array([np.linalg.matrix_power(M, n) @ [A0, 0.0] for n in range(21)])
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-14)
    assert m.order == ["A", "B"]
    assert m.delays() == {"A.y -> B.u": 0, "B.y -> A.u": 1}


def test_gauss_seidel_orders_by_data_flow_not_by_insertion():
    m = Master(step=0.25, stop=1.0)
    m.add(Gain("g"))
    m.add(Clock("clock"))
    m.connect("clock.y", "g.u")
    obs = m.observe(["clock.y", "g.y"])
    m.run()
    df = obs.to_dataframe()
    assert m.order == ["clock", "g"]
    # No delay: g reads the clock after it stepped, so g.y(t) = t.
    np.testing.assert_allclose(df["g.y"], df["time"])


def test_jacobi_delays_a_forward_connection_by_one_step():
    m = Master(step=0.25, stop=1.0, algorithm="jacobi")
    m.add(Clock("clock"))
    m.add(Gain("g"))
    m.connect("clock.y", "g.u")
    obs = m.observe(["g.y"])
    m.run()
    df = obs.to_dataframe()
    np.testing.assert_allclose(df["g.y"].iloc[1:], df["time"].iloc[1:] - 0.25)


def test_event_changes_a_parameter_at_its_time():
    m = Master(step=0.1, stop=1.0)
    m.add(Lag("L"))
    m.set("L.a", 1.0)  # y[n+1] = k u[n]: the gain in force during step n shows at n+1
    m.set("L.u", 1.0)
    m.at(0.5, "L.k", 3.0)
    obs = m.observe(["L.y"])
    m.run()
    df = obs.to_dataframe().set_index("time")["L.y"]
    np.testing.assert_allclose(df.loc[df.index <= 0.5 + 1e-9].iloc[1:], 1.0)
    np.testing.assert_allclose(df.loc[df.index > 0.5 + 1e-9], 3.0)


def test_stop_condition_ends_the_run_early():
    m = Master(step=0.1, stop=5.0)
    m.add(Clock("c"))
    m.set("c.t_stop", 1.3)
    m.stop_when("c.done")
    obs = m.observe(["c.y"])
    result = m.run()
    assert result.reason == "stop condition c.done"
    assert result.time == pytest.approx(1.3)
    assert result.steps == 13
    assert len(obs.to_dataframe()) == 14


def test_reset_between_episodes_repeats_the_episode():
    m, obs = lag_loop("gauss-seidel")
    m.run()
    first = obs.to_dataframe()
    m.reset()
    assert obs.to_dataframe().empty
    m.run()
    np.testing.assert_array_equal(first.to_numpy(), obs.to_dataframe().to_numpy())


def test_a_raising_component_ends_the_run_with_error_and_message():
    m = Master(step=0.1, stop=1.0)
    m.add(Faulty("f"))
    result = m.run()
    assert result.status is Status.ERROR
    assert "sensor cable unplugged" in result.message
    assert result.time == pytest.approx(0.5)
    assert result.failed_component == "f"


def test_observer_writes_csv(tmp_path):
    m, obs = lag_loop("jacobi", steps=5)
    m.run()
    path = obs.to_csv(tmp_path / "out.csv")
    import pandas as pd

    df = pd.read_csv(path)
    assert list(df.columns) == ["time", "A.y", "B.y"]
    assert len(df) == 6


@pytest.mark.parametrize(
    ("source", "target", "match"),
    [
        ("X.y", "B.u", "no component 'X'"),
        ("A.nope", "B.u", "has no port 'nope'"),
        ("A.u", "B.u", "a connection starts at an output"),
        ("A.y", "B.y", "a connection ends at an input"),
        ("Ay", "B.u", "component.port"),
    ],
)
def test_bad_connections_are_refused(source, target, match):
    m = Master(step=0.1, stop=1.0)
    m.add(Lag("A"))
    m.add(Lag("B"))
    with pytest.raises(HarnessError, match=match):
        m.connect(source, target)


def test_input_connected_twice_is_refused():
    m = Master(step=0.1, stop=1.0)
    for name in "ABC":
        m.add(Lag(name))
    m.connect("A.y", "C.u")
    with pytest.raises(HarnessError, match="connected twice"):
        m.connect("B.y", "C.u")


def test_algebraic_loop_is_refused_by_gauss_seidel_and_run_by_jacobi():
    def loop(algorithm):
        m = Master(step=0.1, stop=1.0, algorithm=algorithm)
        m.add(Gain("g1"))
        m.add(Gain("g2"))
        m.connect("g1.y", "g2.u")
        m.connect("g2.y", "g1.u")
        return m

    with pytest.raises(HarnessError, match="algebraic loop g1 -> g2 -> g1"):
        loop("gauss-seidel").build()
    assert loop("jacobi").run().status is Status.OK


@pytest.mark.parametrize(("step", "stop"), [(0.3, 1.0), (0.07, 1.0), (0.0, 1.0), (0.1, -1.0)])
def test_step_that_does_not_divide_the_interval_is_refused(step, stop):
    with pytest.raises(HarnessError):
        Master(step=step, stop=stop)


def test_unknown_algorithm_is_refused():
    with pytest.raises(HarnessError, match="gauss-seidel, jacobi"):
        Master(step=0.1, stop=1.0, algorithm="newton")


class FailsToInitialize(Lag):
    def exit_initialization(self) -> None:
        raise ValueError("calibration table missing")


def test_a_component_failing_in_initialization_ends_the_run_with_error():
    m = Master(step=0.1, stop=1.0)
    m.add(FailsToInitialize("bad"))
    result = m.run()
    assert result.status is Status.ERROR
    assert result.reason == "initialization failed"
    assert "calibration table missing" in result.message

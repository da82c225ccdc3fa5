"""FMI 2.0 semantics of the master where it must match FMPy and libcosim (one test or more per
rule), on the small C FMUs of ``fmu_sources/`` (after the Modelica Reference FMUs) and native
components; bad input through ``harness cosim`` as a user meets it."""

from __future__ import annotations

import logging
import textwrap
from typing import ClassVar

import numpy as np
import pandas as pd
import pytest
from cli_helpers import assert_one_line_error, run_harness
from conftest import rewrite_fmu
from native_components import Gain, Lag

from harness.common.errors import HarnessError
from harness.cosim.component import Component, Port, Status
from harness.cosim.fmu import FMUComponent
from harness.cosim.master import Master
from harness.cosim.system import load_system


def system(tmp_path, text: str, name: str = "system.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def fmu_entry(name: str, fmu, parameters: str = "") -> str:
    extra = f"parameters = {{ {parameters} }}\n" if parameters else ""
    return f'[[component]]\nname = "{name}"\nfmu = "{fmu}"\n{extra}'


def assert_run_failed_cleanly(result, *fragments: str) -> None:
    """Exit status 1 (the run failed), one ``harness: error:`` line naming the failure."""
    assert_one_line_error(result, *fragments, status=1)


# ---- 1. an FMU that terminates the simulation ends the run normally ----------------------


def test_a_terminated_fmu_is_a_normal_end_at_the_last_completed_step(tmp_path, c_fmus):
    from fmpy import simulate_fmu

    path = system(
        tmp_path,
        "[experiment]\nstop = 10.0\nstep = 0.2\n" + fmu_entry("stair", c_fmus["stair"]),
    )
    out = tmp_path / "stair.csv"
    result = run_harness("cosim", str(path), "--out", str(out))
    assert result.returncode == 0, result.stderr
    assert result.stderr == ""
    line = result.stdout.strip()
    assert "stair terminated the simulation at t = 8.8 s after 44 steps" in line, line
    assert line.count("at t =") == 1
    df = pd.read_csv(out)
    peer = simulate_fmu(str(c_fmus["stair"]), stop_time=10.0, output_interval=0.2)
    # FMPy ends at the same point (it repeats its last row): the same rows, bit for bit.
    assert df["time"].iloc[-1] == pytest.approx(8.8) == peer["time"][-1]
    np.testing.assert_array_equal(df["stair.counter"], peer["counter"][: len(df)])
    np.testing.assert_allclose(df["time"], peer["time"][: len(df)], rtol=0, atol=1e-12)


def test_a_discard_without_terminated_is_still_a_failure(status_fmu):
    m = Master(step=0.1, stop=1.0)
    m.add(FMUComponent(status_fmu, name="st"))
    m.set("st.status", 2)
    m.set("st.fail_at", 0.3)
    result = m.run()
    m.terminate()
    assert (result.status, result.failed_component, result.reason) == (
        Status.DISCARD,
        "st",
        "st failed",
    )


# ---- 2. a setter that fails during the run ends it, the recording is written -----------------


def test_an_event_that_an_fmu_refuses_ends_the_run_and_keeps_the_csv(tmp_path, c_fmus):
    path = system(
        tmp_path,
        "[experiment]\nstop = 1.0\nstep = 0.1\n"
        + fmu_entry("ft", c_fmus["feedthrough"])
        + "[[event]]\ntime = 0.5\nvariable = 'ft.enum_in'\nvalue = 5\n"
        + "[output]\nvariables = ['ft.enum_out']\n",
    )
    out = tmp_path / "out.csv"
    result = run_harness("cosim", str(path), "--out", str(out))
    assert_run_failed_cleanly(result, "ft", "fmi2SetInteger", "enum_in = 5")
    assert "ft failed at t = 0.5 s after 5 steps" in result.stdout
    df = pd.read_csv(out)
    np.testing.assert_allclose(df["time"], np.arange(6) * 0.1, atol=1e-12)
    assert (df["ft.enum_out"] == 1).all()


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_a_transfer_that_an_fmu_refuses_ends_the_run_and_keeps_the_csv(tmp_path, c_fmus, algorithm):
    path = system(
        tmp_path,
        f"[experiment]\nstop = 1.0\nstep = 0.1\nalgorithm = '{algorithm}'\n"
        + fmu_entry("a", c_fmus["feedthrough"])
        + fmu_entry("b", c_fmus["feedthrough"])
        + "[[connection]]\nfrom = 'a.int_out'\nto = 'b.enum_in'\n"
        + "[[event]]\ntime = 0.0\nvariable = 'a.int_in'\nvalue = 2\n"
        + "[[event]]\ntime = 0.3\nvariable = 'a.int_in'\nvalue = 7\n",
    )
    out = tmp_path / "out.csv"
    result = run_harness("cosim", str(path), "--out", str(out))
    assert_run_failed_cleanly(result, "b: ", "enum_in = 7")
    # Feedthrough: a.int_out is 7 as soon as the event has set a.int_in, in both schemes.
    assert "b failed at t = 0.3 s after 3 steps" in result.stdout
    df = pd.read_csv(out)
    assert len(df) == 4 and (df["b.enum_out"] == 2).all()


# ---- 3. initial values do not depend on the order of the components ------------------------


CHAIN = {
    "src": "[[component]]\nname = 'src'\nfmu = '{ft}'\nparameters = {{ real_in = 2.0 }}\n",
    "ft1": "[[component]]\nname = 'ft1'\nfmu = '{ft}'\n",
    "ft2": "[[component]]\nname = 'ft2'\nfmu = '{ft}'\n",
}


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
@pytest.mark.parametrize(
    "order", [("ft2", "ft1", "src"), ("src", "ft1", "ft2"), ("ft1", "ft2", "src")]
)
def test_initial_values_do_not_depend_on_the_file_order(tmp_path, c_fmus, algorithm, order):
    text = f"[experiment]\nstop = 0.3\nstep = 0.1\nalgorithm = '{algorithm}'\n"
    text += "".join(CHAIN[name].format(ft=c_fmus["feedthrough"]) for name in order)
    text += "[[connection]]\nfrom = 'src.real_out'\nto = 'ft1.real_in'\n"
    text += "[[connection]]\nfrom = 'ft1.real_out'\nto = 'ft2.real_in'\n"
    text += "[output]\nvariables = ['src.real_out', 'ft1.real_out', 'ft2.real_out']\n"
    master, variables = load_system(system(tmp_path, text))
    obs = master.observe(variables)
    assert master.run().ok
    master.terminate()
    first = obs.to_dataframe().iloc[0]
    assert (first["src.real_out"], first["ft1.real_out"], first["ft2.real_out"]) == (2.0, 2.0, 2.0)


def test_native_initial_values_follow_the_data_flow_under_jacobi():
    # Lag computes y = y0 when it leaves initialisation; the gain after it must see it,
    # whatever the order the components were added in.
    for names in (("g", "L"), ("L", "g")):
        m = Master(step=0.1, stop=0.2, algorithm="jacobi")
        for name in names:
            m.add(Lag(name) if name == "L" else Gain(name))
        m.set("L.y0", 3.0)
        m.connect("L.y", "g.u")
        m.initialize()
        assert m.components["g"].get_value("u") == 3.0, names


# ---- 4. per-output dependencies: a loop only between components is not algebraic -----------


def test_gauss_seidel_accepts_a_loop_that_does_not_close_at_port_level(tmp_path, c_fmus):
    m = Master(step=0.1, stop=0.5)
    a = m.add(FMUComponent(c_fmus["feedthrough"], name="a"))
    m.add(FMUComponent(c_fmus["feedthrough"], name="b"))
    assert a.output_dependencies()["real_out"] == ("real_in",)
    m.connect("a.real_out", "b.real_in")
    m.connect("b.int_out", "a.int_in")
    m.set("a.real_in", 1.5)
    m.at(0.2, "b.int_in", 4)
    obs = m.observe(["b.real_out", "a.int_out"])
    assert m.order == ["a", "b"]
    assert m.delays() == {"a.real_out -> b.real_in": 0, "b.int_out -> a.int_in": 1}
    assert m.run().ok
    m.terminate()
    df = obs.to_dataframe()
    assert (df["b.real_out"] == 1.5).all()
    # b.int_in = 4 from t = 0.2, and b.int_out follows at once; a, which steps first, reads
    # it at the start of the step from 0.2 and shows it from 0.3 on.
    assert df["a.int_out"].tolist() == [0, 0, 0, 4, 4, 4]


def test_a_loop_that_closes_at_port_level_is_still_algebraic(c_fmus):
    m = Master(step=0.1, stop=0.5)
    m.add(FMUComponent(c_fmus["feedthrough"], name="a"))
    m.add(FMUComponent(c_fmus["feedthrough"], name="b"))
    m.connect("a.real_out", "b.real_in")
    m.connect("b.real_out", "a.real_in")
    with pytest.raises(HarnessError, match=r"algebraic loop a -> b -> a \(through "):
        m.build()


class TwoWay(Component):
    """y1 = u1 (direct feedthrough), y2 = the u2 of the step before (a state)."""

    dependencies: ClassVar[dict[str, list[str]]] = {"y1": ["u1"], "y2": []}
    ports = (Port("u1", "input"), Port("u2", "input"), Port("y1", "output"), Port("y2", "output"))

    def do_step(self, t: float, h: float) -> Status:
        v = self.values
        v[2], v[3] = v[0], v[1]
        return Status.OK


def test_native_components_declare_per_output_dependencies():
    m = Master(step=0.1, stop=0.3)
    m.add(TwoWay("p"))
    m.add(TwoWay("q"))
    m.connect("p.y1", "q.u1")
    m.connect("q.y1", "p.u2")  # into p's state: no loop at port level
    assert m.order == ["p", "q"]
    assert m.run().ok
    m2 = Master(step=0.1, stop=0.3)
    m2.add(TwoWay("p"))
    m2.add(TwoWay("q"))
    m2.connect("p.y1", "q.u1")
    m2.connect("q.y1", "p.u1")
    with pytest.raises(HarnessError, match="algebraic loop p -> q -> p"):
        m2.build()


# ---- 5. units: declared units must agree, a missing one is a warning ------------------------


class Speed(Component):
    ports = (Port("v", "output", unit="m/s"), Port("x", "output", unit="m"), Port("n", "output"))


class Position(Component):
    ports = (Port("x", "input", unit="m"), Port("x_none", "input"))


def test_a_connection_between_different_units_is_refused():
    m = Master(step=0.1, stop=1.0)
    m.add(Speed("s"))
    m.add(Position("p"))
    with pytest.raises(HarnessError, match=r"unit 'm/s' of s\.v differs from unit 'm' of p\.x"):
        m.connect("s.v", "p.x")
    m.connect("s.x", "p.x")  # same unit: fine


def test_a_missing_unit_is_accepted_with_a_warning_naming_the_port(caplog):
    m = Master(step=0.1, stop=1.0)
    m.add(Speed("s"))
    m.add(Position("p"))
    with caplog.at_level(logging.WARNING, logger="harness.cosim.master"):
        m.connect("s.x", "p.x_none")
        m.connect("s.n", "p.x")
    assert "p.x_none declares no unit; taken as 'm'" in caplog.text
    assert "s.n declares no unit; taken as 'm'" in caplog.text


def test_an_fmu_port_without_a_unit_meets_the_spec_with_a_warning(hold_fmu, tmp_path, caplog):
    # pythonfmu writes no unit: such a port is accepted (a wrong unit is still refused).
    path = rewrite_fmu(
        hold_fmu,
        tmp_path / "no-unit.fmu",
        lambda x: x.replace('<Real start="0.0" unit="rad/s" />', '<Real start="0.0" />', 1),
    )
    with caplog.at_level(logging.WARNING, logger="harness.cosim.spec"):
        comp = FMUComponent(path, name="ctl", kind="controller")
    assert "'ctl' port 'qd_ap' declares no unit; taken as 'rad/s'" in caplog.text
    assert comp.port("qd_ap").unit == ""


# ---- 6. stop_when takes Boolean outputs only --------------------------------------------------


def test_stop_when_on_a_real_output_is_a_one_line_error(tmp_path):
    path = system(
        tmp_path,
        """
        [experiment]
        stop = 1.0
        step = 0.1
        stop_when = ["c.y"]
        [[component]]
        name = "c"
        class = "native_components:Clock"
        """,
    )
    out = tmp_path / "out.csv"
    assert_one_line_error(
        run_harness("cosim", str(path), "--out", str(out)),
        "stop condition c.y is a Real output",
        "Boolean output",
    )
    assert not out.exists()


# ---- 7. events: on the grid, before stop, tunable parameters after the start ---------------


@pytest.mark.parametrize(
    ("time", "variable", "fragment"),
    [
        (0.55, "ft.tunable_parameter", "is not a communication point"),
        (1.0, "ft.tunable_parameter", "before the stop time"),
        (0.5, "ft.fixed_parameter", "a fixed parameter; FMI 2.0 allows only tunable"),
    ],
    ids=["off-grid", "at-stop", "fixed-mid-run"],
)
def test_events_that_could_not_act_as_written_are_refused(
    tmp_path, c_fmus, time, variable, fragment
):
    path = system(
        tmp_path,
        "[experiment]\nstop = 1.0\nstep = 0.1\n"
        + fmu_entry("ft", c_fmus["feedthrough"])
        + f"[[event]]\ntime = {time}\nvariable = '{variable}'\nvalue = 1.0\n",
    )
    out = tmp_path / "out.csv"
    assert_one_line_error(run_harness("cosim", str(path), "--out", str(out)), fragment)
    assert not out.exists()


def test_events_that_are_allowed_act_at_their_communication_point(c_fmus):
    m = Master(step=0.1, stop=1.0)
    m.add(FMUComponent(c_fmus["feedthrough"], name="ft"))
    m.at(0.0, "ft.fixed_parameter", 2.0)  # before the run: fine
    m.at(0.3, "ft.tunable_parameter", 5.0)
    m.at(0.3, "ft.real_in", 1.0)
    obs = m.observe(["ft.real_out"])
    assert m.run().ok
    assert m.components["ft"].get_value("tunable_parameter") == 5.0
    assert m.components["ft"].get_value("fixed_parameter") == 2.0
    m.terminate()
    assert obs.to_dataframe()["ft.real_out"].tolist() == [0.0] * 4 + [1.0] * 7


# ---- 8. start values of outputs with initial="exact" -------------------------------------------


def test_start_value_of_an_exact_output_from_the_system_file_like_fmpy(tmp_path, c_fmus):
    from fmpy import simulate_fmu

    path = system(
        tmp_path,
        "[experiment]\nstop = 0.5\nstep = 0.1\n"
        + fmu_entry("lag", c_fmus["clag"], "y = 2.0, u = 1.0, a = 0.3, k = 0.5"),
    )
    out = tmp_path / "lag.csv"
    result = run_harness("cosim", str(path), "--out", str(out))
    assert result.returncode == 0, result.stderr
    df = pd.read_csv(out)
    y, want = 2.0, []
    for _ in range(6):
        want.append(y)
        y = y + 0.3 * (0.5 * 1.0 - y)
    np.testing.assert_array_equal(df["lag.y"], want)
    peer = simulate_fmu(
        str(c_fmus["clag"]), stop_time=0.5, output_interval=0.1,
        start_values={"y": 2.0, "u": 1.0, "a": 0.3, "k": 0.5},
    )  # fmt: skip
    np.testing.assert_array_equal(df["lag.y"], peer["y"])


def test_a_calculated_output_cannot_be_given_a_start_value(c_fmus):
    m = Master(step=0.1, stop=1.0)
    m.add(FMUComponent(c_fmus["feedthrough"], name="ft"))
    with pytest.raises(HarnessError, match=r"ft.real_out is a output \(initial = 'calculated'\)"):
        m.set("ft.real_out", 1.0)


def test_native_outputs_declared_exact_take_a_start_value():
    class State(Component):
        ports = (Port("x", "output", initial="exact", start=0.0),)

    m = Master(step=0.1, stop=0.2)
    m.add(State("s"))
    m.set("s.x", 4.0)
    obs = m.observe(["s.x"])
    assert m.run().ok
    assert obs.to_dataframe()["s.x"].tolist() == [4.0, 4.0, 4.0]


# ---- 9. values of the wrong type: one line, before anything is instantiated ------------------


@pytest.mark.parametrize(
    ("parameters", "fragment"),
    [
        ("int_in = 2.7", "ft.int_in = 2.7: int_in is a Integer input, it takes a whole number"),
        ('tunable_parameter = "abc"', "'abc': tunable_parameter is a Real parameter"),
        ("bool_in = 1", "bool_in is a Boolean input, it takes true or false"),
    ],
)
def test_a_value_of_the_wrong_type_is_a_one_line_error(tmp_path, c_fmus, parameters, fragment):
    path = system(
        tmp_path,
        "[experiment]\nstop = 1.0\nstep = 0.1\n"
        + fmu_entry("ft", c_fmus["feedthrough"], parameters),
    )
    out = tmp_path / "out.csv"
    result = run_harness("cosim", str(path), "--out", str(out))
    assert_one_line_error(result, fragment)
    assert "Illegal call sequence" not in result.stderr + result.stdout
    assert not out.exists()


def test_wrong_values_are_refused_before_instantiation(tmp_path, c_fmus):
    path = system(
        tmp_path,
        "[experiment]\nstop = 1.0\nstep = 0.1\n"
        + fmu_entry("ft", c_fmus["feedthrough"])
        + "[[event]]\ntime = 0.2\nvariable = 'ft.int_in'\nvalue = 2.5\n",
    )
    with pytest.raises(HarnessError, match=r"event value of ft\.int_in = 2\.5"):
        load_system(path)
    m = Master(step=0.1, stop=1.0)
    m.add(FMUComponent(c_fmus["feedthrough"], name="ft"))
    m.set("ft.int_in", 3.0)  # a whole number written as a float is the same integer
    assert m.parameters[("ft", "int_in")] == 3


# ---- 10. a step that does not divide the interval --------------------------------------------


def test_a_step_that_does_not_divide_is_refused_unless_the_last_step_is_shortened(tmp_path, c_fmus):
    from fmpy import simulate_fmu

    def text(extra: str) -> str:
        head = f"[experiment]\nstop = 1.0\nstep = 0.3\n{extra}"
        return head + fmu_entry("lag", c_fmus["clag"], "u = 1.0, a = 0.4")

    refused = system(tmp_path, text(""), "refused.toml")
    assert_one_line_error(
        run_harness("cosim", str(refused), "--out", str(tmp_path / "x.csv")),
        "does not divide",
        "shorten_last_step",
    )
    shortened = system(tmp_path, text("shorten_last_step = true\n"))
    out = tmp_path / "short.csv"
    result = run_harness("cosim", str(shortened), "--out", str(out))
    assert result.returncode == 0, result.stderr
    assert "stop time at t = 1 s after 4 steps" in result.stdout
    df = pd.read_csv(out)
    peer = simulate_fmu(
        str(c_fmus["clag"]), stop_time=1.0, step_size=0.3, output_interval=0.3,
        start_values={"u": 1.0, "a": 0.4},
    )  # fmt: skip
    np.testing.assert_allclose(df["time"], [0.0, 0.3, 0.6, 0.9, 1.0], atol=1e-12)
    np.testing.assert_allclose(df["time"], peer["time"], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(df["lag.y"], peer["y"])


def test_a_shortened_last_step_reaches_stop_with_native_components():
    m = Master(step=0.25, stop=0.6, shorten_last_step=True)
    m.add(Lag("L"))
    m.set("L.a", 1.0)
    m.set("L.u", 1.0)
    obs = m.observe(["L.y"])
    result = m.run()
    assert (result.ok, result.steps, result.time) == (True, 3, 0.6)
    np.testing.assert_allclose(obs.to_dataframe()["time"], [0.0, 0.25, 0.5, 0.6], atol=1e-15)

"""System files (TOML) and ``harness cosim``."""

from __future__ import annotations

import textwrap

import numpy as np
import pandas as pd
import pytest
from cli_helpers import assert_one_line_error, run_harness

from harness.common.errors import HarnessError
from harness.cosim.system import load_system

LOOP = """
[experiment]
start = 0.0
stop = 2.0
step = 0.1
algorithm = "{algorithm}"

[[component]]
name = "A"
class = "native_components:Lag"
parameters = {{ a = 0.3, k = 0.8, y0 = 1.0 }}

[[component]]
name = "B"
class = "native_components:Lag"
parameters = {{ a = 0.6, k = -1.5 }}

[[connection]]
from = "A.y"
to = "B.u"

[[connection]]
from = "B.y"
to = "A.u"

[output]
variables = ["A.y", "B.y"]
"""


def write(tmp_path, text, name="system.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_cosim_cli_writes_time_and_one_column_per_variable(tmp_path, algorithm):
    system = write(tmp_path, LOOP.format(algorithm=algorithm))
    result = run_harness("cosim", str(system), "--out", str(tmp_path / "out.csv"))
    assert result.returncode == 0, result.stderr
    df = pd.read_csv(tmp_path / "out.csv")
    assert list(df.columns) == ["time", "A.y", "B.y"]
    np.testing.assert_allclose(df["time"], np.arange(21) * 0.1, atol=1e-12)
    # Independent check of the scheme: the first step by hand.
    a1 = 1.0 + 0.3 * (0.8 * 0.0 - 1.0)
    b1 = 0.6 * (-1.5 * (1.0 if algorithm == "jacobi" else a1))
    assert df["A.y"][1] == pytest.approx(a1, abs=1e-15)
    assert df["B.y"][1] == pytest.approx(b1, abs=1e-15)


def test_events_and_stop_conditions_from_the_file(tmp_path):
    system = write(
        tmp_path,
        """
        [experiment]
        stop = 3.0
        step = 0.5
        stop_when = ["c.done"]
        [[component]]
        name = "c"
        class = "native_components:Clock"
        parameters = { t_stop = 2.0 }
        [[component]]
        name = "g"
        class = "native_components:Gain"
        [[connection]]
        from = "c.y"
        to = "g.u"
        [[event]]
        time = 1.0
        variable = "g.k"
        value = 10.0
        """,
    )
    master, variables = load_system(system)
    assert variables == ["c.y", "c.done", "g.y"]
    obs = master.observe(variables)
    result = master.run()
    assert result.reason == "stop condition c.done"
    df = obs.to_dataframe()
    assert df["g.y"].tolist() == [0.0, 0.5, 1.0, 15.0, 20.0]


BAD = {
    "unknown component": ("[[connection]]\nfrom = 'X.y'\nto = 'A.u'\n", "no component 'X'"),
    "unknown port": ("[[connection]]\nfrom = 'A.z'\nto = 'A.u'\n", "has no port 'z'"),
    "twice": (
        "[[connection]]\nfrom = 'A.y'\nto = 'A.u'\n[[connection]]\nfrom = 'A.y'\nto = 'A.u'\n",
        "connected twice",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_connections_in_a_file_are_one_line_errors(tmp_path, case):
    extra, fragment = BAD[case]
    system = write(
        tmp_path,
        "[experiment]\nstop = 1.0\nstep = 0.1\n"
        "[[component]]\nname = 'A'\nclass = 'native_components:Lag'\n" + extra,
    )
    out = tmp_path / "out.csv"
    result = run_harness("cosim", str(system), "--out", str(out))
    assert_one_line_error(result, fragment)
    assert not out.exists()


def test_algebraic_loop_and_bad_step_are_one_line_errors(tmp_path):
    loop = write(
        tmp_path,
        """
        [experiment]
        stop = 1.0
        step = 0.1
        [[component]]
        name = "g1"
        class = "native_components:Gain"
        [[component]]
        name = "g2"
        class = "native_components:Gain"
        [[connection]]
        from = "g1.y"
        to = "g2.u"
        [[connection]]
        from = "g2.y"
        to = "g1.u"
        """,
        "loop.toml",
    )
    assert_one_line_error(run_harness("cosim", str(loop), "--out", "x.csv"), "algebraic loop")
    step = write(tmp_path, LOOP.format(algorithm="jacobi").replace("0.1", "0.3"), "step.toml")
    assert_one_line_error(run_harness("cosim", str(step), "--out", "x.csv"), "does not divide")


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("[experiment]\nstop = 1.0\n", "missing 'step'"),
        ("[experiment]\nstop = 1.0\nstep = 0.1\nalgo = 1\n", "unknown key 'algo'"),
        ("[experiment]\nstop = 1.0\nstep = 0.1\n", "no [[component]]"),
        ("[experiment\n", "not valid TOML"),
        (
            "[experiment]\nstop = 1.0\nstep = 0.1\n[[component]]\nname = 'a'\n",
            "exactly one of 'fmu' or 'class'",
        ),
        (
            "[experiment]\nstop = 1.0\nstep = 0.1\n[[component]]\nname = 'a'\nclass = 'nope:X'\n",
            "cannot import module 'nope'",
        ),
    ],
)
def test_malformed_system_files_are_refused(tmp_path, text, fragment):
    with pytest.raises(HarnessError, match=None) as info:
        load_system(write(tmp_path, text))
    assert fragment in str(info.value)


FMU_SYSTEM = """
[experiment]
stop = 1.0
step = 0.01
algorithm = "{algorithm}"

[[component]]
name = "src"
fmu = "models/source.fmu"
parameters = {{ amplitude = 2.0, frequency = 0.5 }}

[[component]]
name = "lag"
fmu = "models/lag.fmu"
parameters = {{ a = 0.2, k = 1.5 }}

[[component]]
name = "gain"
fmu = "models/gain.fmu"
parameters = {{ k = -3.0 }}

[[connection]]
from = "src.y"
to = "lag.u"

[[connection]]
from = "lag.y"
to = "gain.u"

[output]
variables = ["src.y", "lag.y", "gain.y"]
"""


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_a_system_of_third_party_fmus_only(tmp_path, fmu_files, algorithm):
    models = tmp_path / "models"
    models.mkdir()
    for name in ("source", "lag", "gain"):
        (models / f"{name}.fmu").write_bytes(fmu_files[name].read_bytes())
    system = write(tmp_path, FMU_SYSTEM.format(algorithm=algorithm))
    out = tmp_path / "fmus.csv"
    # Run from another folder: the FMU paths are relative to the system file.
    result = run_harness("cosim", str(system), "--out", str(out), cwd=models)
    assert result.returncode == 0, result.stderr
    df = pd.read_csv(out)
    t = df["time"].to_numpy()
    src = 2.0 * np.sin(2 * np.pi * 0.5 * t)
    np.testing.assert_allclose(df["src.y"], src, atol=1e-12)
    # The analytic discrete answer of each scheme, step by step.
    lag = np.zeros_like(t)
    gain = np.zeros_like(t)
    for n in range(len(t) - 1):
        u = src[n + 1] if algorithm == "gauss-seidel" else src[n]
        lag[n + 1] = lag[n] + 0.2 * (1.5 * u - lag[n])
        gain[n + 1] = -3.0 * (lag[n + 1] if algorithm == "gauss-seidel" else lag[n])
    np.testing.assert_allclose(df["lag.y"], lag, atol=1e-12)
    np.testing.assert_allclose(df["gain.y"], gain, atol=1e-12)


def test_bad_fmus_in_a_system_file_are_one_line_errors(tmp_path, fmu_files):
    (tmp_path / "corrupt.fmu").write_bytes(b"this is not a zip archive")
    cases = {
        "missing.fmu": "missing.fmu",
        "corrupt.fmu": "corrupt.fmu",
    }
    for fmu, fragment in cases.items():
        system = write(
            tmp_path,
            f"[experiment]\nstop = 1.0\nstep = 0.1\n[[component]]\nname = 'x'\nfmu = '{fmu}'\n",
        )
        out = tmp_path / "out.csv"
        assert_one_line_error(run_harness("cosim", str(system), "--out", str(out)), fragment)
        assert not out.exists()
    # An FMU whose ports break the spec its kind names.
    (tmp_path / "lag.fmu").write_bytes(fmu_files["lag"].read_bytes())
    system = write(
        tmp_path,
        "[experiment]\nstop = 1.0\nstep = 0.1\n[[component]]\nname = 'c'\n"
        "fmu = 'lag.fmu'\nkind = 'controller'\n",
    )
    assert_one_line_error(
        run_harness("cosim", str(system), "--out", str(tmp_path / "o.csv")),
        "fmu_specs/controller.xml",
    )

"""Controller parameters are checked at the door: a value the controller would refuse when it
starts ends the command with exit status 2 and one line, before any output is made or
replaced (``--force`` included), not with an errored trial, sweep or CSV.

One group per kind of declaration (a port's type, range or allowed values; the decision
interval's relation to the step; an artifact's IK family and decision interval; a system
file's values; an FMU's modelDescription; ``export-fmu``), each with several cases, run
through ``evaluate``, ``bandwidth``, ``cosim`` and the Python API. The refusals come before
any plant is built, so the cases run in the test process (:func:`harness_here`, the CLI's
own ``main``); one case per command also runs as a user's process (:func:`run_harness`).
"""

from __future__ import annotations

import hashlib
import math
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

import pytest
from cli_helpers import assert_one_line_error, run_harness

import harness
from harness.common.errors import HarnessError
from harness.trials.trial import check_controller, split_controller, with_parameters

PRETRAINED = Path(__file__).resolve().parents[2] / "controller" / "pretrained"
QUICK = ["--duration", "0.05"]  # a wrongly accepted case runs a short trial, not a long one
EVALUATE_FILES = ("summary.csv", "timeseries.csv", "trial.png")


@dataclass(frozen=True)
class Case:
    """A controller string the door must refuse, the environment it runs in, and a fragment
    of the one line that says why; ``system``: the fragment where a system file sets the
    same values ("": the same; None: a system file cannot name this controller)."""

    controller: str
    fragment: str
    env: dict[str, str] = field(default_factory=dict)
    system: str | None = ""

    @property
    def in_system(self) -> str | None:
        return self.fragment if self.system == "" else self.system

    def __str__(self) -> str:
        return self.controller + "".join(f" {k}={Path(v).name}" for k, v in self.env.items())


# ---- the groups -----------------------------------------------------------------------------
# What a port declares: its type, a finite Real, its range, its allowed values, its name.
PORT_CASES = [
    Case("ankle-pd[ik=2]", "ik = 2; allowed: 0, 1"),
    Case("ankle-pd[ki_pitch=nan]", "ki_pitch = nan"),
    Case("ankle-pd[kii_roll=inf]", "kii_roll = inf"),
    Case("ankle-pd[rate_limit=0]", "rate_limit = 0.0 rad/s; allowed: > 0"),
    Case("ankle-pd[error_time_constant=-0.1]", "error_time_constant = -0.1 s; allowed: >= 0"),
    # a system file's types and names are checked where its table is read, in its own words
    Case("ankle-pd-discrete[ik=0.5]", "ik = 0.5; allowed: a whole number", system="whole number"),
    Case("random[ik=-1]", "ik = -1; allowed: 0, 1"),
    Case("random[seed=-1]", "seed = -1; allowed: >= 0"),  # the spec's own bound
    Case("hold[gain=1]", "has no parameter 'gain'", system="has no port 'gain'"),
]
# The decision interval: positive and a whole number of 10 ms communication steps.
INTERVAL_CASES = [
    Case("random[decision_interval=0.005]", "whole number of communication steps (0.01 s)"),
    Case("random[decision_interval=0.015]", "whole number of communication steps"),
    Case("random[decision_interval=0]", "decision_interval = 0.0 s; allowed: > 0"),
    Case("ankle-pd-discrete[decision_interval=0.025]", "whole number of communication steps"),
    Case(
        "ankle-pd[decision_interval=0.2]",
        "has no parameter 'decision_interval'",
        system="has no port 'decision_interval'",
    ),
]
# An artifact: there, readable, and made with the IK family and interval the run would use.
LEVEL_TABLE = str(PRETRAINED / "hgp_table_level.npz")
PARALLEL_TABLE = str(PRETRAINED / "hgp_table.npz")
NOT_WEIGHTS = str(PRETRAINED / "README.md")
ARTIFACT_CASES = [
    Case("hgp[ik=1]", "was made with IK family 0; set ik = 0"),
    Case("hgp[decision_interval=0.1]", "made with decisions every 0.5 s"),
    Case("hgp-level[ik=0]", "was made with IK family 1; set ik = 1"),
    Case("hgp", "set ik = 1", {"NAO_HARNESS_HGP_TABLE": LEVEL_TABLE}),
    Case("hgp", "no HGP action table", {"NAO_HARNESS_HGP_TABLE": "/nonexistent/table.npz"}),
    Case("hgp-dqn[ik=0]", "was made with IK family 1; set ik = 1"),
    Case("dqn[decision_interval=0.1]", "made with decisions every 0.5 s"),
    Case("dqn", "no DQN(λ) weights", {"NAO_HARNESS_DQN_WEIGHTS": "/nonexistent/dqn.pt"}),
    Case("dqn", "not a readable torch file", {"NAO_HARNESS_DQN_WEIGHTS": NOT_WEIGHTS}),
    Case("hgp-dqn", "is not the one the weights", {"NAO_HARNESS_HGP_TABLE": PARALLEL_TABLE}),
    Case("sb3-sac[decision_interval=0.5]", "made with decisions every 0.1 s"),
    Case("sb3:/nonexistent/model.zip", "no SB3 model", system=None),
]
GROUPS = {"port": PORT_CASES, "interval": INTERVAL_CASES, "artifact": ARTIFACT_CASES}
ALL_CASES = [case for cases in GROUPS.values() for case in cases]


# ---- helpers --------------------------------------------------------------------------------
def harness_here(capsys: pytest.CaptureFixture[str], *args: str) -> subprocess.CompletedProcess:
    """The ``harness`` command run by its own ``main`` in this process (an exception other
    than its exit would fail the test: a traceback)."""
    from harness.cli.main import main

    capsys.readouterr()  # what came before is not this command's
    with pytest.raises(SystemExit) as ended:
        main(list(args))
    out = capsys.readouterr()
    return subprocess.CompletedProcess(list(args), ended.value.code, out.out, out.err)


def checksums(folder: Path) -> dict[str, str] | None:
    """SHA-256 of every file below ``folder`` (None: no folder)."""
    if not folder.exists():
        return None
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


def good_result(folder: Path) -> dict[str, str]:
    """A folder holding the files of an earlier good run; their checksums."""
    folder.mkdir(parents=True)
    for name in EVALUATE_FILES:
        (folder / name).write_bytes(f"the good {name} of an earlier run\n".encode())
    sums = checksums(folder)
    assert sums is not None
    return sums


def toml_value(value: float) -> str:
    if math.isnan(value):
        return "nan"
    if math.isinf(value):
        return "inf" if value > 0 else "-inf"
    return str(int(value)) if value.is_integer() else repr(value)


def system_file(folder: Path, controller: str) -> Path:
    """A system file of the controller alone (``NAME[k=v]`` or an FMU path with brackets),
    its bracket parameters in its ``parameters`` table."""
    name, parameters = split_controller(controller)
    where = f'fmu = "{name}"' if name.endswith(".fmu") else f'class = "{name}"'
    table = ", ".join(f"{k} = {toml_value(v)}" for k, v in parameters.items())
    path = folder / "system.toml"
    path.write_text(
        "[experiment]\nstart = 0.0\nstop = 0.05\nstep = 0.01\n\n"
        f'[[component]]\nname = "controller"\n{where}\nkind = "controller"\n'
        f"parameters = {{ {table} }}\n"
    )
    return path


def one_line(exc: BaseException, fragment: str) -> None:
    text = str(exc)
    assert "\n" not in text and fragment in text, text


@pytest.fixture
def env_of(monkeypatch: pytest.MonkeyPatch):
    def apply(case: Case) -> None:
        for key, value in case.env.items():
            monkeypatch.setenv(key, value)

    return apply


# ---- every group through every command -----------------------------------------------------
@pytest.mark.parametrize("case", ALL_CASES, ids=str)
def test_evaluate_refuses_before_replacing_a_good_result(tmp_path, capsys, env_of, case):
    env_of(case)
    out = tmp_path / "run"
    before = good_result(out)
    result = harness_here(
        capsys, "evaluate", "--controller", case.controller, *QUICK, "--out", str(out), "--force"
    )
    assert_one_line_error(result, case.fragment)
    assert checksums(out) == before


@pytest.mark.parametrize("case", ALL_CASES, ids=str)
def test_bandwidth_refuses_before_making_its_folder(tmp_path, capsys, env_of, case):
    env_of(case)
    out = tmp_path / "sweep"
    result = harness_here(
        capsys, "bandwidth", "--controller", case.controller, "--fx", "0.1", "--fy", "0.1",
        "--seeds", "1", "--executor", "serial", *QUICK, "--out", str(out),
    )  # fmt: skip
    assert_one_line_error(result, case.fragment)
    assert checksums(out) is None


SYSTEM_FILE_CASES = [case for case in ALL_CASES if case.in_system is not None]


@pytest.mark.parametrize("case", SYSTEM_FILE_CASES, ids=str)
def test_cosim_refuses_before_replacing_a_good_csv(tmp_path, capsys, env_of, case):
    env_of(case)
    system = system_file(tmp_path, case.controller)
    out = tmp_path / "result"
    before = good_result(out)
    csv = out / "summary.csv"  # any good file: --force would replace it
    result = harness_here(capsys, "cosim", str(system), "--out", str(csv), "--force")
    assert_one_line_error(result, case.in_system, "controller")
    assert checksums(out) == before


@pytest.mark.parametrize("case", ALL_CASES, ids=str)
def test_the_api_refuses_before_any_output(tmp_path, env_of, case):
    env_of(case)
    with pytest.raises(HarnessError) as trial:
        harness.run_trial(case.controller, duration=0.05)
    one_line(trial.value, case.fragment)

    out = tmp_path / "sweep"
    options = harness.SweepOptions(controller=case.controller, out=out, executor="serial")
    with pytest.raises(HarnessError) as sweep:
        harness.bandwidth_sweep(options, [0.1], [0.1])
    one_line(sweep.value, case.fragment)
    assert checksums(out) is None

    if case.in_system is None:
        return
    csv = tmp_path / "good.csv"
    csv.write_text("time\n0.0\n")
    with pytest.raises(HarnessError) as system:
        harness.run_system(system_file(tmp_path, case.controller), csv, force=True)
    one_line(system.value, case.in_system)
    assert csv.read_text() == "time\n0.0\n"


@pytest.mark.parametrize(
    ("interval", "fragment"),
    [("0.005", "whole number of communication steps"), ("0.015", "whole number")],
)
def test_the_decision_interval_option_is_checked_like_the_bracket(tmp_path, capsys, interval,
                                                                  fragment):  # fmt: skip
    out = tmp_path / "run"
    before = good_result(out)
    for command in (["evaluate"], ["bandwidth", "--fx", "0.1", "--fy", "0.1", "--seeds", "1"]):
        target = out if command == ["evaluate"] else tmp_path / "sweep"
        result = harness_here(
            capsys, *command, "--controller", "random", "--decision-interval", interval, *QUICK,
            "--out", str(target), *(["--force"] if command == ["evaluate"] else []),
        )  # fmt: skip
        assert_one_line_error(result, fragment, "random[decision_interval=")
    assert checksums(out) == before
    assert checksums(tmp_path / "sweep") is None
    with pytest.raises(HarnessError, match="whole number"):
        harness.run_trial("random", duration=0.05, decision_interval=float(interval))


# ---- system files: the values a component starts with -------------------------------------
SYSTEM_CASES = [
    # a parameter set at the start time by an event, not in the table
    (
        'class = "ankle-pd"',
        "",
        '[[event]]\ntime = 0.0\nvariable = "c.ik"\nvalue = 2\n',
        "ik = 2; allowed: 0, 1",
    ),
    # the hgp's table is of the other family than the ik the file sets
    ('class = "hgp"', "ik = 1", "", "set ik = 0"),
    ('class = "random"', "decision_interval = 0.03", "", None),  # accepted: 3 steps
    ('class = "random"', "decision_interval = 0.03", "", "0.02 s"),  # at a step of 0.02 s
]


@pytest.mark.parametrize("entry, parameters, events, fragment", SYSTEM_CASES)
def test_a_system_files_values_are_checked_at_its_step(tmp_path, capsys, entry, parameters,
                                                       events, fragment):  # fmt: skip
    step = "0.02" if fragment == "0.02 s" else "0.01"
    system = tmp_path / "system.toml"
    system.write_text(
        f"[experiment]\nstop = 0.04\nstep = {step}\n\n"
        f'[[component]]\nname = "c"\n{entry}\nparameters = {{ {parameters} }}\n\n{events}'
    )
    out = tmp_path / "out.csv"
    out.write_text("good\n")
    result = harness_here(capsys, "cosim", str(system), "--out", str(out), "--force")
    if fragment is None:
        assert result.returncode == 0, result.stderr
        return
    assert_one_line_error(result, fragment)
    assert out.read_text() == "good\n"


# ---- FMU controllers: their modelDescription, nothing instantiated --------------------------
@pytest.fixture(scope="module")
def ankle_pd_fmu(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """ankle-pd exported: its modelDescription declares ik's and the gains' bounds."""
    from controller.export import export_controller_fmu

    return export_controller_fmu("ankle-pd", tmp_path_factory.mktemp("fmu") / "ankle_pd.fmu")


FMU_CASES = [
    ("[ik=2]", "ik = 2; allowed: 0 to 1"),
    ("[ki_pitch=nan]", "ki_pitch = nan"),
    ("[rate_limit=-1]", "rate_limit = -1.0 rad/s; allowed: >= 0"),
    ("[ik=0.5]", "a whole number"),
    ("[kp=1]", "no p"),  # no parameter (a bracket), no port (a system file) 'kp'
]


@pytest.mark.parametrize(("brackets", "fragment"), FMU_CASES)
def test_an_fmu_controllers_values_are_checked_against_its_model_description(
    tmp_path, capsys, ankle_pd_fmu, brackets, fragment
):
    controller = f"{ankle_pd_fmu}{brackets}"
    out = tmp_path / "run"
    before = good_result(out)
    result = harness_here(
        capsys, "evaluate", "--controller", controller, *QUICK, "--out", str(out), "--force"
    )
    assert_one_line_error(result, fragment)
    assert checksums(out) == before
    result = harness_here(
        capsys, "bandwidth", "--controller", controller, "--fx", "0.1", "--fy", "0.1",
        "--seeds", "1", "--executor", "serial", *QUICK, "--out", str(tmp_path / "sweep"),
    )  # fmt: skip
    assert_one_line_error(result, fragment)
    assert checksums(tmp_path / "sweep") is None
    result = harness_here(
        capsys, "cosim", str(system_file(tmp_path, controller)), "--out",
        str(out / "summary.csv"), "--force",
    )  # fmt: skip
    assert_one_line_error(result, fragment)
    assert checksums(out) == before
    with pytest.raises(HarnessError) as refused:
        harness.run_trial(controller, duration=0.05)
    one_line(refused.value, fragment)


# ---- export-fmu: the bracket form, checked, as the FMU's start values -----------------------
EXPORT_CASES = [
    ("ankle-pd[ik=2]", "ik = 2; allowed: 0, 1"),
    ("ankle-pd[ki_pitch=nan]", "ki_pitch = nan"),
    ("random[decision_interval=-0.1]", "decision_interval = -0.1 s; allowed: > 0"),
    ("hgp[ik=1]", "set ik = 0"),
    ("hold[gain=1]", "no parameter 'gain'"),
    ("hold[gain]", "is not NAME=NUMBER"),
]


@pytest.mark.parametrize(("controller", "fragment"), EXPORT_CASES)
def test_export_fmu_refuses_before_replacing_a_good_fmu(tmp_path, capsys, controller, fragment):
    out = tmp_path / "controller.fmu"
    out.write_bytes(b"a good FMU of an earlier export\n")
    result = harness_here(
        capsys, "export-fmu", "--controller", controller, "--out", str(out), "--force"
    )
    assert_one_line_error(result, fragment)
    assert out.read_bytes() == b"a good FMU of an earlier export\n"
    with pytest.raises(HarnessError) as refused:
        from controller.export import export_controller_fmu

        export_controller_fmu(controller, out)
    one_line(refused.value, fragment)
    assert out.read_bytes() == b"a good FMU of an earlier export\n"


def test_export_fmu_writes_bracket_values_as_the_fmus_start_values(tmp_path, capsys):
    from fmpy import read_model_description

    from harness.cosim.fmu import FMUComponent

    out = tmp_path / "ankle_pd.fmu"
    result = harness_here(
        capsys, "export-fmu", "--controller", "ankle-pd[ki_pitch=5;ik=1]", "--out", str(out)
    )
    assert result.returncode == 0, result.stderr
    variables = {v.name: v for v in read_model_description(str(out)).modelVariables}
    assert float(variables["ki_pitch"].start) == 5.0
    assert int(variables["ik"].start) == 1
    assert (variables["ik"].min, variables["ik"].max) == ("0", "1")
    # the controller inside starts with them too, and again after a reset
    fmu = FMUComponent(out, name="controller", kind="controller")
    try:
        fmu.instantiate()
        assert (fmu.get_value("ki_pitch"), fmu.get_value("ik"), fmu.get_value("ki_roll")) == (
            5.0, 1, 12.0,
        )  # fmt: skip
        fmu.reset()
        assert fmu.get_value("ki_pitch") == 5.0
    finally:
        fmu.terminate()


# ---- as a user's process, and what the door lets through ------------------------------------
def test_the_refusals_as_a_users_process(tmp_path):
    out = tmp_path / "run"
    before = good_result(out)
    result = run_harness(
        "evaluate", "--controller", "ankle-pd[ik=2]", *QUICK, "--out", str(out), "--force"
    )
    assert_one_line_error(result, "ik = 2; allowed: 0, 1")
    assert checksums(out) == before
    result = run_harness(
        "bandwidth", "--controller", "random", "--decision-interval", "0.015", "--fx", "0.1",
        "--fy", "0.1", "--seeds", "1", "--out", str(tmp_path / "sweep"),
    )  # fmt: skip
    assert_one_line_error(result, "whole number of communication steps")
    assert checksums(tmp_path / "sweep") is None
    system = system_file(tmp_path, "hgp[ik=1]")
    result = run_harness("cosim", str(system), "--out", str(out / "summary.csv"), "--force")
    assert_one_line_error(result, "set ik = 0")
    result = run_harness(
        "export-fmu", "--controller", "ankle-pd[ki_pitch=nan]", "--out", str(out / "c.fmu")
    )
    assert_one_line_error(result, "ki_pitch = nan")
    assert checksums(out) == before


@pytest.mark.parametrize(
    "controller",
    ["hold", "random[decision_interval=0.3]", "ankle-pd[ik=1;ki_pitch=7]", "ankle-pd-discrete",
     "hgp", "hgp-level", "hgp-dqn", "dqn", "sb3-sac", "sb3-ppo"],
)  # fmt: skip
def test_the_defaults_and_good_values_pass_the_door(controller):
    check_controller(controller)


def test_a_bracket_value_keeps_all_its_digits():
    assert with_parameters("ankle-pd[ki_pitch=12.3456789]") == "ankle-pd[ki_pitch=12.3456789]"
    assert with_parameters("hgp", decision_interval=0.5) == "hgp[decision_interval=0.5]"

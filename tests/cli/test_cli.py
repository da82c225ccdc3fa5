"""The command line as a user meets it: exports, listings, one-line errors."""

from __future__ import annotations

from cli_helpers import assert_one_line_error, run_harness
from fmpy.validation import validate_fmu

from harness.cosim.fmu import FMUComponent


def test_export_fmu_writes_a_valid_controller_fmu(tmp_path):
    out = tmp_path / "hold.fmu"
    result = run_harness("export-fmu", "--controller", "hold", "--out", str(out))
    assert result.returncode == 0, result.stderr
    assert validate_fmu(str(out)) == []
    component = FMUComponent(out, kind="controller")  # checked against the spec on load
    assert "target_LKneePitch" in component.vr


def test_export_fmu_of_an_unknown_controller_lists_the_known_ones(tmp_path):
    out = tmp_path / "x.fmu"
    result = run_harness("export-fmu", "--controller", "nope", "--out", str(out))
    assert_one_line_error(result, "'nope'", "hold")
    assert not out.exists()


def test_controllers_lists_the_built_ins():
    result = run_harness("controllers")
    assert result.returncode == 0, result.stderr
    names = [line.split()[0] for line in result.stdout.splitlines()]
    assert {"hold", "random"} <= set(names)


def test_usage_errors_are_one_line_with_status_2():
    assert_one_line_error(run_harness("no-such-command"), "no-such-command")
    assert_one_line_error(run_harness("cosim"), "SYSTEM")

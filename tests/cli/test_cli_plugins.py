"""Plug-ins that break the API, and sweeps whose every trial errors: one line that names the
plug-in and what the API expects; a sweep of errors is not a success.

Uses the plug-in package of ``tests/plugin_pkg`` (installed for this module, as in
``test_controllers.py``): ``plugin-raising`` raises at t = 0.5 s for odd seeds,
``plugin-list`` returns a list instead of a mapping, ``plugin-broken`` does not import.
"""

from __future__ import annotations

import pandas as pd
from cli_helpers import assert_one_line_error, run_harness

QUICK = ["--duration", "1", "--no-plot"]


def _one_stderr_line(result) -> str:
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert "Traceback" not in result.stderr
    return lines[0]


# ---- item 15 -------------------------------------------------------------------------------
def test_a_plugin_that_raises_is_not_reported_as_a_fall(plugin_installed, tmp_path):
    out = tmp_path / "run"
    result = run_harness("evaluate", "--controller", "plugin-raising", "--seed", "1", *QUICK,
                         "--out", str(out))  # fmt: skip
    assert result.returncode == 1, result.stderr
    assert "fell at nan" not in result.stdout
    assert "stopped by error at 0.50 s" in result.stdout
    line = _one_stderr_line(result)
    assert line.startswith("harness: error: "), line
    assert (
        "controller 'plugin-raising': RaisingController.control raised RuntimeError: test "
        "plug-in failure" in line
    ), line


def test_a_plugin_that_does_not_import_is_one_line(plugin_installed, tmp_path):
    out = tmp_path / "run"
    result = run_harness("evaluate", "--controller", "plugin-broken", *QUICK, "--out", str(out))
    assert_one_line_error(
        result,
        "'plugin-broken'",
        "nao_test_plugins.broken:BrokenController",
        "nao-harness-test-plugins",
        "cannot be imported",
        "ModuleNotFoundError",
    )
    assert not out.exists()


def test_a_plugin_that_returns_a_list_says_what_the_api_expects(plugin_installed, tmp_path):
    out = tmp_path / "run"
    result = run_harness("evaluate", "--controller", "plugin-list", *QUICK, "--out", str(out))
    assert result.returncode == 1, result.stderr
    line = _one_stderr_line(result)
    assert "controller 'plugin-list': ListController.control returned a list" in line, line
    assert "mapping of the 10 joint names" in line, line
    assert "list indices" not in line
    assert pd.read_csv(out / "summary.csv")["status"].tolist() == ["error"]


# ---- item 14 -------------------------------------------------------------------------------
SWEEP = ["--fx", "0", "--fy", "0", "--mx", "2", "--my", "2", "--duration", "1",
         "--executor", "serial", "--quiet"]  # fmt: skip


def test_a_sweep_whose_every_trial_errored_fails(plugin_installed, tmp_path):
    out = tmp_path / "sweep"
    result = run_harness("bandwidth", "--controller", "plugin-raising", "--seeds", "1",
                         "--first-seed", "1", *SWEEP, "--out", str(out))  # fmt: skip
    assert result.returncode == 1, (result.stdout, result.stderr)
    assert "1 of them ended with an error" in result.stdout
    line = _one_stderr_line(result)
    assert line.startswith("harness: error: all 1 trials ended with an error"), line
    assert "test plug-in failure" in line
    # the folder is complete and valid all the same: the tables are there
    assert pd.read_csv(out / "cells.csv")["n_error"].tolist() == [1]


def test_a_sweep_with_some_errors_says_how_many_and_succeeds(plugin_installed, tmp_path):
    out = tmp_path / "sweep"
    result = run_harness("bandwidth", "--controller", "plugin-raising", "--seeds", "2",
                         *SWEEP, "--out", str(out))  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert "2 trials (2 run now, 0 from the folder; 1 of them ended with an error)" in (
        result.stdout
    )

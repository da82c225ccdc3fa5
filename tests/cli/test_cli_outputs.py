"""Where the commands write: an output that cannot be written is refused before anything runs,
an existing file is replaced only with --force, and an option that would not run is refused.
Each through the CLI, as a user meets it: exit status, one line on stderr, no file touched."""

from __future__ import annotations

import os

import pandas as pd
import pytest
from cli_helpers import assert_one_line_error, run_harness

ROOT_USER = hasattr(os, "geteuid") and os.geteuid() == 0
QUICK_TRIAL = ["--duration", "0.05", "--no-plot"]


def _blocked(tmp_path):
    """An --out below a regular file: no one, not even the superuser, can create it."""
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder\n")
    return blocker / "out"


# ---- item 11: the output is checked before the run ------------------------------------------
UNWRITABLE = [
    ["evaluate", "--duration", "0.05"],
    ["bandwidth", "--fx", "0", "--fy", "0", "--seeds", "1", "--executor", "serial"],
    ["train", "dqn", "--episodes", "1"],
    ["train", "hgp"],
    ["reproduce", "fig6", "--controller", "hold"],
    ["reproduce", "fig4b", "--seeds", "1", "--episodes", "1"],
]


@pytest.mark.parametrize("args", UNWRITABLE, ids=lambda a: " ".join(a[:2]))
def test_an_output_below_a_file_is_refused_before_the_run(tmp_path, args):
    out = _blocked(tmp_path)
    assert_one_line_error(run_harness(*args, "--out", str(out)), "--out", "is not a folder")
    assert (tmp_path / "a-file").read_text() == "not a folder\n"


def test_cosim_output_below_a_file_is_refused(tmp_path):
    system = tmp_path / "system.toml"
    system.write_text("[experiment]\nstop = 1.0\nstep = 0.1\n")
    out = _blocked(tmp_path) / "x.csv"
    assert_one_line_error(run_harness("cosim", str(system), "--out", str(out)), "--out")


@pytest.mark.skipif(ROOT_USER, reason="the superuser writes into read-only folders")
def test_an_output_in_a_read_only_folder_is_refused_before_the_run(tmp_path):
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o555)
    try:
        result = run_harness("evaluate", *QUICK_TRIAL, "--out", str(folder / "run"))
        assert_one_line_error(result, "cannot be written")
    finally:
        folder.chmod(0o755)


# ---- item 12: nothing is replaced unless --force ---------------------------------------------
def test_evaluate_refuses_a_folder_of_an_earlier_run_unless_force(tmp_path):
    out = tmp_path / "run"
    first = run_harness("evaluate", *QUICK_TRIAL, "--out", str(out))
    assert first.returncode == 0, first.stderr
    before = (out / "summary.csv").read_bytes()
    again = run_harness("evaluate", *QUICK_TRIAL, "--seed", "3", "--out", str(out))
    assert_one_line_error(again, "summary.csv", "--force")
    assert (out / "summary.csv").read_bytes() == before
    forced = run_harness("evaluate", *QUICK_TRIAL, "--seed", "3", "--force", "--out", str(out))
    assert forced.returncode == 0, forced.stderr
    assert pd.read_csv(out / "summary.csv")["seed"].tolist() == [3]


def test_evaluate_with_an_empty_out_is_refused(tmp_path):
    result = run_harness("evaluate", *QUICK_TRIAL, "--out=", cwd=tmp_path)
    assert_one_line_error(result, "--out", "empty")
    assert list(tmp_path.iterdir()) == []


def test_evaluate_refuses_an_existing_log_unless_force(tmp_path):
    log = tmp_path / "trial.mcap"
    log.write_bytes(b"earlier log")
    result = run_harness(
        "evaluate", *QUICK_TRIAL, "--out", str(tmp_path / "run"), "--log", str(log)
    )
    assert_one_line_error(result, "--log", "exists", "--force")
    assert log.read_bytes() == b"earlier log"
    assert not (tmp_path / "run").exists()


def test_cosim_refuses_an_existing_csv_unless_force(tmp_path):
    system = tmp_path / "system.toml"
    system.write_text("[experiment]\nstop = 1.0\nstep = 0.1\n")
    out = tmp_path / "out.csv"
    out.write_text("earlier results\n")
    assert_one_line_error(run_harness("cosim", str(system), "--out", str(out)), "exists", "--force")
    assert out.read_text() == "earlier results\n"


def test_export_fmu_refuses_an_existing_file_unless_force(tmp_path):
    out = tmp_path / "hold.fmu"
    out.write_bytes(b"an earlier FMU")
    result = run_harness("export-fmu", "--controller", "hold", "--out", str(out))
    assert_one_line_error(result, "'" + str(out) + "' exists", "--force")
    assert out.read_bytes() == b"an earlier FMU"
    forced = run_harness("export-fmu", "--controller", "hold", "--out", str(out), "--force")
    assert forced.returncode == 0, forced.stderr
    assert out.read_bytes()[:2] == b"PK"  # a zip archive now


# ---- item 13: --profile with the sinusoids' options ----------------------------------------
PROFILE = "time_s,roll_deg,pitch_deg\n0,0,0\n1,1,1\n"


@pytest.mark.parametrize("option", ["--fx", "--fy", "--mx", "--my"])
def test_profile_with_a_sinusoid_option_is_refused(tmp_path, option):
    profile = tmp_path / "p.csv"
    profile.write_text(PROFILE)
    out = tmp_path / "run"
    result = run_harness("evaluate", "--profile", str(profile), option, "2", "--out", str(out))
    assert_one_line_error(result, "--profile", option)
    assert not out.exists()


def test_a_profile_trial_records_no_sinusoid(tmp_path):
    profile = tmp_path / "p.csv"
    profile.write_text(PROFILE)
    out = tmp_path / "run"
    result = run_harness("evaluate", "--profile", str(profile), *QUICK_TRIAL, "--out", str(out))
    assert result.returncode == 0, result.stderr
    row = pd.read_csv(out / "summary.csv").iloc[0]
    assert row["profile"] == str(profile)
    assert row[["fx_hz", "fy_hz", "mx_deg", "my_deg"]].isna().all()


# ---- item 16: the remaining one-line errors ------------------------------------------------
def test_a_profile_that_is_not_utf8_is_one_line(tmp_path):
    profile = tmp_path / "latin1.csv"
    profile.write_bytes(b"time_s,roll_deg,pitch_deg\n0,0,0\n1,\xb0,1\n")
    out = tmp_path / "run"
    result = run_harness("evaluate", "--profile", str(profile), "--out", str(out))
    assert_one_line_error(result, "latin1.csv", "not UTF-8")
    assert not out.exists()


def test_a_huge_duration_is_refused(tmp_path):
    out = tmp_path / "run"
    result = run_harness("evaluate", "--duration", "1e9", "--out", str(out))
    assert_one_line_error(result, "duration", "up to 3600 s")
    assert not out.exists()


def test_tol_deg_zero_is_reported_in_degrees(tmp_path):
    out = tmp_path / "m"
    result = run_harness("magnitude", "--axis", "pitch", "--tol-deg", "0", "--out", str(out))
    assert_one_line_error(result, "--tol-deg = 0.0 deg")
    assert not out.exists()


def test_cosim_of_a_folder_says_it_is_a_folder(tmp_path):
    result = run_harness("cosim", str(tmp_path), "--out", str(tmp_path / "x.csv"))
    assert_one_line_error(result, "is a folder", "TOML")

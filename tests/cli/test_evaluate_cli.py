"""`harness evaluate`: one trial from the command line, its files, and its bad input."""

from __future__ import annotations

import pandas as pd
import pytest
from cli_helpers import assert_one_line_error, run_harness


def test_evaluate_writes_summary_and_timeseries_in_si_units(tmp_path):
    out = tmp_path / "run"
    result = run_harness(
        "evaluate",
        "--controller",
        "hold",
        "--mx",
        "3",
        "--my",
        "3",
        "--duration",
        "2",
        "--out",
        str(out),
    )
    assert result.returncode == 0, result.stderr
    summary = pd.read_csv(out / "summary.csv")
    assert len(summary) == 1
    row = summary.iloc[0]
    assert bool(row["success"]) and row["status"] == "ok"
    assert row["duration_s"] == pytest.approx(2.0)
    series = pd.read_csv(out / "timeseries.csv")
    assert len(series) == 201  # t = 0 and every 10 ms control step
    for column in (
        "time_s",
        "plant_fsr_LFL_N",
        "plant_q_LAnklePitch_rad",
        "plant_qd_LAnklePitch_rad_s",
        "plant_cop_x_m",
        "sensors_cop_x_raw_m",
        "sensors_cop_x_m",
        "plant_fallen",
        "cop_err_true_m",
    ):
        assert column in series.columns, column
    assert row["cop_err_true_mean_m"] == pytest.approx(series["cop_err_true_m"].mean())


def test_evaluate_with_the_same_seed_gives_the_same_rows(tmp_path):
    rows = []
    for name in ("a", "b"):
        out = tmp_path / name
        args = ["evaluate", "--controller", "random", "--duration", "1", "--seed", "7"]
        result = run_harness(*args, "--out", str(out))
        assert result.returncode == 0, result.stderr
        rows.append(pd.read_csv(out / "timeseries.csv"))
    pd.testing.assert_frame_equal(rows[0], rows[1])


def _profile(tmp_path, text):
    path = tmp_path / "profile.csv"
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["--controller", "nope"], "unknown controller 'nope'"),
        (["--controller", "ankle-pd[ik=1,ki_roll=4]"], "separated by ';'"),
        (["--fx", "-0.1"], "fx = -0.1"),
        (["--fy", "nan"], "fy = nan"),
        (["--fx", "abc"], "--fx = 'abc'"),
        (["--mx", "75"], "mx = 75 deg"),
        (["--my", "inf"], "my = inf"),
        (["--duration", "-1"], "duration = -1.0"),
        (["--seed", "-3"], "--seed -3 must be >= 0"),
    ],
)
def test_evaluate_bad_options_are_one_line_errors(tmp_path, args, fragment):
    out = tmp_path / "run"
    assert_one_line_error(run_harness("evaluate", *args, "--out", str(out)), fragment)
    assert not out.exists()


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("time_s,roll_deg\n0,0\n1,1\n", "pitch_deg"),
        ("time_s,roll_deg,pitch_deg\n0,0,0\n2,1,1\n1,2,2\n", "time"),
        ("time_s,roll_deg,pitch_deg\n0,0,0\n1,x,1\n", "x"),
    ],
)
def test_evaluate_bad_profiles_are_one_line_errors(tmp_path, text, fragment):
    out = tmp_path / "run"
    (tmp_path / "keep.txt").write_text("results already on disk")
    result = run_harness("evaluate", "--profile", _profile(tmp_path, text), "--out", str(out))
    assert_one_line_error(result, fragment)
    assert not out.exists()
    assert (tmp_path / "keep.txt").read_text() == "results already on disk"


def test_a_refused_run_leaves_earlier_results_intact(tmp_path):
    out = tmp_path / "run"
    ok = run_harness("evaluate", "--duration", "1", "--out", str(out))
    assert ok.returncode == 0, ok.stderr
    before = (out / "summary.csv").read_bytes()
    assert_one_line_error(run_harness("evaluate", "--mx", "99", "--out", str(out)), "mx = 99 deg")
    assert (out / "summary.csv").read_bytes() == before

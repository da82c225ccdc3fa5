"""``harness reproduce``: the paper's experiments on the sweep machinery, checked against the
sweeps themselves, against numbers computed by hand and against the paper's values.

Trials are short (``--duration``), grids tiny, seeds 1-2, the executor serial: the built-in
``hold`` falls at 20-30 degrees within seconds, ``ankle-pd`` stands longer.
"""

from __future__ import annotations

import math

import click
import pandas as pd
import pytest
from cli_helpers import assert_one_line_error, run_harness
from click.testing import CliRunner

from harness.cli import reproduce as rcli
from harness.reproduce import maps, scan
from harness.reproduce import table1 as t1
from harness.sweeps import ranges

FAST = ["--executor", "serial", "--quiet"]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
UNITS = ("_m", "_s", "_hz", "_deg")
# Columns without a physical unit: labels, flags, counts and fractions.
UNITLESS = {
    "trial_id", "controller", "seed", "status", "success", "fall_cause", "source", "method",
    "reference", "note", "axis", "capped", "monotonic", "full", "evaluated", "success_rate",
    "n_trials", "n_ok", "n_success", "n_error", "n_samples", "n_probes", "platform_dof",
    "steps_recorded", "steps_scenario",
}  # fmt: skip


def assert_png(path):
    data = path.read_bytes()
    assert len(data) > 1000 and data[:8] == PNG_MAGIC, path


def assert_units(df):
    for column in df.columns:
        assert column.endswith(UNITS) or column in UNITLESS, f"no unit in {column!r}"


def ok(result):
    assert result.returncode == 0, result.stderr
    return result


def trials(folder):
    """trials.csv without the wall time (the one column that may differ between runs)."""
    df = pd.read_csv(folder / "trials.csv").drop(columns="wall_time_s")
    return df.sort_values("trial_id").reset_index(drop=True)


def test_fig6_is_the_frequency_scan_at_the_paper_settings(tmp_path):
    out, ref = tmp_path / "fig6", tmp_path / "scan"
    common = ["--controller", "ankle-pd", "--seeds", "1", "--duration", "1", *FAST]
    result = ok(run_harness("reproduce", "fig6", "--fx", "0.05,0.25", *common, "--out", str(out)))
    assert str(out) in result.stdout and "fig6.csv" in result.stdout
    ok(run_harness(
        "frequency-scan", "--fx", "0.05,0.25", "--fy", "0.0333", "--mx", "20", "--my", "20",
        "--samples", "100", *common, "--out", str(ref),
    ))  # fmt: skip
    pd.testing.assert_frame_equal(trials(out), trials(ref))
    samples = pd.read_csv(out / "cop_samples.csv")
    pd.testing.assert_frame_equal(samples, pd.read_csv(ref / "cop_samples.csv"))
    fig6 = pd.read_csv(out / "fig6.csv")
    pd.testing.assert_frame_equal(fig6, pd.read_csv(ref / "cells.csv"))
    # f_y held at the training frequency, both magnitudes at the training 20 degrees.
    assert list(fig6["fx_hz"]) == [0.05, 0.25] and set(fig6["fy_hz"]) == {0.0333}
    assert set(fig6["mx_deg"]) == set(fig6["my_deg"]) == {20.0}
    for row in fig6.itertuples():
        mine = samples[samples["fx_hz"] == row.fx_hz]
        assert row.n_samples == len(mine) == 100  # the paper's 100 points per trial
        for axis in ("x", "y"):
            assert getattr(row, f"sensors_cop_{axis}_min_m") == mine[f"sensors_cop_{axis}_m"].min()
            assert getattr(row, f"sensors_cop_{axis}_max_m") == mine[f"sensors_cop_{axis}_m"].max()
            assert getattr(row, f"plant_cop_{axis}_min_m") == mine[f"plant_cop_{axis}_m"].min()
            assert getattr(row, f"plant_cop_{axis}_max_m") == mine[f"plant_cop_{axis}_m"].max()
    assert_units(fig6)
    assert_png(out / "fig6.png")


def test_fig7_moves_both_axes_and_the_same_seed_gives_the_same_rows(tmp_path):
    args = ["reproduce", "fig7", "--fx", "0.1,0.2", "--controller", "hold", "--seeds", "1",
            "--seed", "3", "--duration", "1", *FAST]  # fmt: skip
    first, second = tmp_path / "a", tmp_path / "b"
    ok(run_harness(*args, "--out", str(first)))
    ok(run_harness(*args, "--out", str(second)))
    rows = trials(first)
    pd.testing.assert_frame_equal(rows, trials(second))
    for name in ("fig7.csv", "cop_samples.csv"):
        pd.testing.assert_frame_equal(pd.read_csv(first / name), pd.read_csv(second / name))
    assert list(rows["fx_hz"]) == list(rows["fy_hz"]) == [0.1, 0.2]
    assert set(rows["seed"]) == {3}
    assert_png(first / "fig7.png")


def test_fig8_is_the_bandwidth_sweep(tmp_path):
    out, ref = tmp_path / "fig8", tmp_path / "bandwidth"
    grid = ["--fx", "0,0.1", "--fy", "0.05,0.1"]
    common = ["--controller", "hold", "--seeds", "2", "--duration", "3", *FAST]
    ok(run_harness("reproduce", "fig8", *grid, *common, "--out", str(out)))
    ok(run_harness("bandwidth", *grid, "--mx", "20", "--my", "20", *common, "--out", str(ref)))
    rows = trials(out)
    pd.testing.assert_frame_equal(rows, trials(ref))
    fig8 = pd.read_csv(out / "fig8.csv")
    pd.testing.assert_frame_equal(fig8, pd.read_csv(ref / "cells.csv"))
    by_hand = rows.groupby(["fx_hz", "fy_hz"])["success"].mean().to_numpy()
    assert list(fig8["success_rate"]) == list(by_hand)
    assert 0 < rows["success"].mean() < 1  # both outcomes: the map is not trivial
    assert_units(fig8)
    assert_png(out / "fig8.png")


def test_fig9_is_both_magnitude_searches_in_one_folder(tmp_path):
    out = tmp_path / "fig9"
    search = ["--fx", "0.1", "--fy", "0.1,0.2", "--other-deg", "4", "--tol-deg", "4",
              "--max-deg", "30"]  # fmt: skip
    common = ["--controller", "hold", "--seeds", "1", "--duration", "3", *FAST]
    ok(run_harness("reproduce", "fig9", *search, *common, "--out", str(out)))
    fig9 = pd.read_csv(out / "fig9.csv")
    refs = []
    for axis in ("pitch", "roll"):
        ref = tmp_path / axis
        ok(run_harness("magnitude", "--axis", axis, *search, *common, "--out", str(ref)))
        mine = fig9[fig9["axis"] == axis].reset_index(drop=True)
        pd.testing.assert_frame_equal(mine, pd.read_csv(ref / "cells.csv"))
        refs.append(trials(ref))
    union = pd.concat(refs).drop_duplicates("trial_id").sort_values("trial_id")
    pd.testing.assert_frame_equal(trials(out), union.reset_index(drop=True))
    assert fig9["max_magnitude_deg"].between(4, 30).all()  # hold tips: a real boundary
    assert_units(fig9)
    for panel in "abcd":
        assert_png(out / f"fig9{panel}.png")


def test_table1_time_matched_error_by_hand_and_the_paper_values(tmp_path):
    from harness.trials.scenario import Scenario
    from harness.trials.trial import run_trial

    out = tmp_path / "table1"
    ok(run_harness(
        "reproduce", "table1", "--controllers", "hold,ankle-pd", "--seeds", "2",
        "--duration", "4", *FAST, "--out", str(out),
    ))  # fmt: skip
    table = pd.read_csv(out / "table1.csv")
    per_trial = pd.read_csv(out / "table1_trials.csv")
    assert_units(table)
    assert_units(per_trial)

    # hold falls at 30 degrees; count its steps after the fall by hand from its time series.
    frame = run_trial("hold", Scenario(0.0333, 0.0333, 30, 30, duration=4.0), seed=0).timeseries
    assert bool(frame["plant_fallen"].iloc[-1])
    row = per_trial[(per_trial["controller"] == "hold") & (per_trial["seed"] == 0)].iloc[0]
    n_scenario = 401  # 4 s at 10 ms, t = 0 included
    assert row["steps_recorded"] == len(frame) < n_scenario
    for label in ("true", "filtered"):
        errors = frame[f"cop_err_{label}_m"]
        penalty = errors.iloc[-1]  # the CoP error at the moment of the fall
        by_hand = (errors.sum() + penalty * (n_scenario - len(frame))) / n_scenario
        assert row[f"cop_err_{label}_mean_m"] == pytest.approx(errors.mean(), rel=1e-12)
        assert row[f"cop_err_{label}_fall_m"] == pytest.approx(penalty, rel=1e-12)
        assert row[f"cop_err_{label}_timematched_mean_m"] == pytest.approx(by_hand, rel=1e-9)
        assert by_hand > errors.mean()  # the fall costs: a fallen robot is no better
    assert row["standing_time_s"] == pytest.approx(frame["time_s"].iloc[-1])

    ours = table[table["source"] == "ours"].set_index("controller")
    assert list(ours.index) == ["hold", "ankle-pd"]  # the order given
    for controller, mine in per_trial.groupby("controller"):
        summary = ours.loc[controller]
        assert summary["success_rate"] == mine["success"].mean()
        assert summary["standing_time_mean_s"] == pytest.approx(mine["standing_time_s"].mean())
        for column in ("cop_err_true_timematched_mean_m", "cop_err_true_mean_m"):
            assert summary[column] == pytest.approx(mine[column].mean(), rel=1e-12)
    stood = ours.loc["ankle-pd"]
    assert stood["success_rate"] == 1.0 and ours.loc["hold"]["success_rate"] == 0.0
    # Without a fall the time-matched error is the standing-phase one.
    assert stood["cop_err_true_timematched_mean_m"] == pytest.approx(stood["cop_err_true_mean_m"])

    # The paper's values, as harness/reproduce/paper.py cites them: CoP error 0.0125 m;
    # 100 %-success bandwidth f_y up to 0.25 Hz, f_x up to 0.21 Hz; 38 deg pitch, 32 deg
    # roll; Table 1's success rate at 0.0333 Hz, ±30 deg: 100 %.
    hrl = table[(table["source"] == "paper") & (table["controller"] == "hgp-dqn")].iloc[0]
    assert hrl["cop_err_true_mean_m"] == 0.0125
    assert (hrl["bandwidth_fy_max_hz"], hrl["bandwidth_fx_max_hz"]) == (0.25, 0.21)
    assert (hrl["max_pitch_deg"], hrl["max_roll_deg"]) == (38.0, 32.0)
    assert hrl["success_rate"] == 1.0 and "Table 1" in hrl["reference"]
    assert set(table["source"]) == {"ours", "paper"}
    described = pd.read_csv(out / "table1_columns.csv")
    assert list(described["column"]) == list(table.columns)
    assert_png(out / "table1.png")


def test_a_controller_that_cannot_load_stops_table1_before_any_trial(tmp_path, monkeypatch):
    monkeypatch.setenv("NAO_HARNESS_HGP_TABLE", str(tmp_path / "missing.npz"))
    out = tmp_path / "t"
    result = run_harness(
        "reproduce", "table1", "--controllers", "ankle-pd,hgp", "--seeds", "1",
        "--duration", "1", *FAST, "--out", str(out),
    )  # fmt: skip
    assert_one_line_error(result, "--controllers 'hgp' cannot be loaded", "no HGP action table")
    assert not out.exists()


BAD = [
    (["fig10"], "unknown experiment 'fig10'; allowed: fig4b, fig5, fig6, fig7, fig8, fig9, table1"),
    ([], "give an experiment, one of: fig4b, fig5, fig6"),
    (["fig6", "--scale", "huge"], "'huge' is not one of 'quick', 'paper'"),
    (["fig8", "--seeds", "-2"], "--seeds -2 must be >= 1"),
    (["fig9", "--seed", "-1"], "--seed -1 must be >= 0"),
    (["fig7", "--controller", "nope"], "unknown controller 'nope'; known controllers:"),
    (["table1", "--controllers", "ankle-pd,nope"], "unknown controller 'nope'"),
    (["table1", "--controllers", "hold,hold"], "names hold twice"),
    (["table1", "--frequency", "0.1,0.2"], "give one frequency, not 2"),
    (["fig6", "--fy", "0.1,0.2"], "--fy '0.1,0.2': give one frequency, not 2"),
    (["fig6", "--magnitude", "70"], "magnitude 70 deg is out of range; allowed: -60 to 60"),
    (["fig8", "--fx", "0:1"], "2 parts"),
    (["fig9", "--tol-deg", "0"], "--tol-deg"),
    (["fig6", "--workers", "0"], "--workers 0 must be >= 1"),
]


@pytest.mark.parametrize(("args", "fragment"), BAD, ids=[" ".join(a) or "-" for a, _ in BAD])
def test_bad_input_is_one_line_and_writes_nothing(tmp_path, args, fragment):
    # No --out: the default folder (results/reproduce/NAME under the working folder) must
    # not appear either.
    result = run_harness("reproduce", *args, cwd=tmp_path)
    assert_one_line_error(result, fragment)
    assert list(tmp_path.iterdir()) == []


def test_an_out_that_is_a_file_is_refused_and_left_alone(tmp_path):
    target = tmp_path / "fig6"
    target.write_text("mine\n")
    result = run_harness("reproduce", "fig6", "--controller", "ankle-pd", "--out", str(target))
    assert_one_line_error(result, f"--out {str(target)!r} exists and is not a folder")
    assert target.read_text() == "mine\n"


def test_scales_are_the_papers_sizes_and_options_override_them():
    paper8 = rcli.resolve_scale("paper", maps.BANDWIDTH_SCALES)
    grid = ranges.frequencies(paper8.fx, "--fx")
    assert len(grid) == 28 and grid[0] == 0.0 and grid[-1] == 0.27  # 0..0.27 Hz by 0.01
    assert ranges.frequencies(paper8.fy, "--fy") == grid
    paper9 = rcli.resolve_scale("paper", maps.MAGNITUDE_SCALES)
    assert ranges.frequencies(paper9.fx, "--fx") == grid and float(paper9.tol_deg) == 0.5
    paper6 = rcli.resolve_scale("paper", scan.SCALES)
    freqs = ranges.frequencies(paper6.fx, "--fx")
    assert len(freqs) == 6 and (freqs[0], freqs[-1]) == (0.0333, 0.25)
    assert paper6.samples == 100
    assert rcli.resolve_scale("quick", t1.SCALES).seeds == 20
    # An option given on the command line wins; None (not given) keeps the scale's value.
    quick = rcli.resolve_scale("quick", maps.BANDWIDTH_SCALES, fx="0.1", seeds=None)
    assert quick.fx == "0.1" and quick.seeds == maps.BANDWIDTH_SCALES["quick"].seeds
    assert quick.fy == maps.BANDWIDTH_SCALES["quick"].fy


def test_timematched_mean_counts_the_missing_steps_at_the_penalty():
    # 101 steps at 0.01 m, then 300 more at the 0.1 m penalty.
    assert t1.timematched_mean(0.01, 101, 401, 0.1) == pytest.approx((0.01 * 101 + 0.1 * 300) / 401)
    assert t1.timematched_mean(0.02, 401, 401, math.nan) == 0.02  # stood: no penalty
    assert t1.recorded_steps(2.74) == 275 and t1.recorded_steps(4.0) == 401


@click.command("figx")
def _figx() -> None:
    click.echo("figx ran")


def test_another_modules_command_registers_lazily(monkeypatch):
    monkeypatch.setitem(rcli.LAZY_COMMANDS, "figx", "test_reproduce:_figx")
    runner = CliRunner()
    listed = runner.invoke(rcli.reproduce, ["--help"])
    assert "figx" in listed.output
    ran = runner.invoke(rcli.reproduce, ["figx"])
    assert ran.exit_code == 0 and ran.output == "figx ran\n"

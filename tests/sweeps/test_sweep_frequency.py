"""The frequency scan (Figs. 6-7): 100 CoP samples per trial and their bounds."""

from __future__ import annotations

import pandas as pd
from cli_helpers import run_harness


def test_frequency_scan_samples_and_bounds(tmp_path):
    out = tmp_path / "scan"
    result = run_harness(
        "frequency-scan", "--fx", "0.05,0.2", "--fy", "same", "--mx", "8", "--my", "8",
        "--seeds", "2", "--duration", "4", "--workers", "2", "--quiet", "--out", str(out),
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    trials = pd.read_csv(out / "trials.csv")
    samples = pd.read_csv(out / "cop_samples.csv")
    cells = pd.read_csv(out / "cells.csv")
    assert list(zip(cells["fx_hz"], cells["fy_hz"], strict=True)) == [(0.05, 0.05), (0.2, 0.2)]
    for trial in trials.itertuples():
        mine = samples[samples["trial_id"] == trial.trial_id]
        recorded = round(trial.end_time_s / 0.01) + 1
        assert len(mine) == min(100, recorded)
        # Evenly spaced over the recorded trial, from its start to its end.
        assert mine["time_s"].iloc[0] == 0.0
        assert abs(mine["time_s"].iloc[-1] - trial.end_time_s) < 1e-9
        steps = mine["time_s"].diff().dropna()
        assert steps.max() - steps.min() <= 0.0100001
    for cell in cells.itertuples():
        mine = samples[(samples["fx_hz"] == cell.fx_hz) & (samples["fy_hz"] == cell.fy_hz)]
        assert cell.n_samples == len(mine)
        assert cell.sensors_cop_x_min_m == mine["sensors_cop_x_m"].min()
        assert cell.sensors_cop_y_max_m == mine["sensors_cop_y_m"].max()
        assert cell.sensors_cop_x_min_m < cell.sensors_cop_x_max_m
        assert cell.sensors_cop_y_min_m < cell.sensors_cop_y_max_m
    # The faster platform moves the CoP further (the paper's Figs. 6-7).
    span = (cells["sensors_cop_y_max_m"] - cells["sensors_cop_y_min_m"]).to_numpy()
    assert span[1] > span[0]
    assert (out / "cop_scatter.png").stat().st_size > 0


def test_a_fixed_fy_list_scans_every_pair(tmp_path):
    out = tmp_path / "pairs"
    result = run_harness(
        "frequency-scan", "--fx", "0.1,0.2", "--fy", "0", "--mx", "5", "--my", "0",
        "--seeds", "1", "--duration", "1", "--samples", "10", "--executor", "serial",
        "--quiet", "--out", str(out),
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    samples = pd.read_csv(out / "cop_samples.csv")
    assert sorted(set(samples["fx_hz"])) == [0.1, 0.2] and set(samples["fy_hz"]) == {0.0}
    assert samples.groupby("trial_id").size().tolist() == [10, 10]


def test_a_scan_written_under_the_former_sample_names_resumes(tmp_path):
    """Version 0.1.0 named the samples' columns cop_true_x_m, cop_x_m, ...; resuming such a
    folder renames them and appends under today's names (the time series')."""
    from harness.sweeps.worker import FORMER_SAMPLE_NAMES, SAMPLE_COLUMNS

    out = tmp_path / "old"
    args = (
        "frequency-scan", "--fx", "0.1,0.2", "--fy", "0", "--mx", "5", "--my", "0",
        "--seeds", "1", "--duration", "1", "--samples", "10", "--executor", "serial",
        "--quiet",
    )  # fmt: skip
    assert run_harness(*args, "--out", str(out)).returncode == 0
    complete = pd.read_csv(out / "cop_samples.csv")
    # Make it a folder of the former version, interrupted after its first trial.
    former = {new: old for old, new in FORMER_SAMPLE_NAMES.items()}
    complete.rename(columns=former).iloc[:10].to_csv(out / "cop_samples.csv", index=False)
    trials = (out / "trials.csv").read_text().splitlines()
    (out / "trials.csv").write_text("\n".join(trials[:2]) + "\n")
    result = run_harness(*args, "--resume", str(out))
    assert result.returncode == 0, result.stderr
    resumed = pd.read_csv(out / "cop_samples.csv")
    assert list(resumed.columns) == list(SAMPLE_COLUMNS)
    pd.testing.assert_frame_equal(resumed, complete)

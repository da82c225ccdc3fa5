"""The magnitude search (bisection) against a brute-force magnitude grid, and its CLI."""

from __future__ import annotations

import math

import pandas as pd
from cli_helpers import run_harness

from harness.sweeps.bandwidth import Grid
from harness.sweeps.magnitude import MagnitudeConfig, MagnitudeSearch, brute_force, run_search
from harness.sweeps.process_pool import ProcessExecutor
from harness.sweeps.progress import Progress
from harness.sweeps.runner import Runner
from harness.sweeps.store import SweepStore
from harness.sweeps.worker import WorkOptions

# Pitch search for hold at 0.1-0.2 Hz with 4° of roll: it tips near 12-13° (3 s trials reach
# 95 % of the magnitude at 0.1 Hz). Tolerance 1°, range 0-30°.
GRID = Grid((0.1, 0.2), (0.1, 0.2), math.nan, math.nan, (0, 1), "hold", 3.0, 60.0)
SEARCH = MagnitudeConfig(axis="pitch", other_deg=4.0, tol_deg=1.0, max_deg=30.0)


def run(folder, drive):
    store = SweepStore.create(folder, "test", {}, list(GRID.seeds), "test")
    with store, ProcessExecutor(2, WorkOptions()) as executor:
        runner = Runner(store, executor, Progress(quiet=True))
        result = drive(runner)
        return result, runner.ran


def test_bisection_finds_the_brute_force_answer_with_fewer_trials(tmp_path):
    found, n_bisect = run(tmp_path / "bisect", lambda r: run_search(r, GRID, SEARCH))
    magnitudes = [float(m) for m in range(0, 31)]  # a 1° grid: the tolerance
    reference, n_brute = run(tmp_path / "brute", lambda r: brute_force(r, GRID, SEARCH, magnitudes))
    print(f"magnitude search: bisection {n_bisect} trials, brute-force grid {n_brute} trials")
    merged = found.merge(reference, on=["fx_hz", "fy_hz"], suffixes=("", "_grid"))
    print(merged[["fx_hz", "fy_hz", "max_magnitude_deg", "max_magnitude_deg_grid"]])
    assert len(merged) == 4
    assert merged["monotonic"].all()
    assert (merged["max_magnitude_deg"].between(5, 25)).all()  # hold tips: a real boundary
    gap = (merged["max_magnitude_deg"] - merged["max_magnitude_deg_grid"]).abs()
    assert (gap <= SEARCH.tol_deg).all(), merged
    assert (merged["first_failure_deg"] - merged["max_magnitude_deg"] <= SEARCH.tol_deg).all()
    assert n_bisect == merged["n_trials"].sum()
    assert n_bisect < n_brute / 3


def test_non_monotonic_success_is_reported():
    search = MagnitudeSearch(0.1, 0.1, max_deg=60.0, tol_deg=1.0)
    search.record(60.0, {0: False, 1: True})
    search.record(30.0, {0: False, 1: False})  # seed 1 stood at 60 but fell at 30
    search.record(15.0, {0: True, 1: True})
    row = search.row("roll", 0.0, 2)
    assert row["monotonic"] is False
    assert row["note"] == "seed 1 fell at 30 deg, stood at 60 deg"
    assert row["max_magnitude_deg"] == 15.0 and row["first_failure_deg"] == 30.0


def test_the_magnitude_command_writes_its_tables_and_maps(tmp_path):
    out = tmp_path / "roll"
    result = run_harness(
        "magnitude", "--axis", "roll", "--fx", "0.1,0.2", "--fy", "0.1", "--other-deg", "2",
        "--tol-deg", "2", "--max-deg", "40", "--seeds", "1", "--duration", "3",
        "--workers", "2", "--quiet", "--out", str(out),
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    cells = pd.read_csv(out / "cells.csv")
    assert list(cells["axis"]) == ["roll", "roll"]
    assert cells["max_magnitude_deg"].between(5, 30).all()
    trials = pd.read_csv(out / "trials.csv")
    assert len(trials) == cells["n_trials"].sum()
    assert set(trials["my_deg"]) == {2.0}  # the other axis stays put
    for name in ("magnitude_roll.png", "magnitude_roll_3d.png", "manifest.json"):
        assert (out / name).stat().st_size > 0

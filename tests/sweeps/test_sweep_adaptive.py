"""Adaptive bandwidth maps: the 100 % boundary of the full sweep, from far fewer trials."""

from __future__ import annotations

import numpy as np
import pandas as pd
from cli_helpers import run_harness

from harness.sweeps.adaptive import boundary_mismatch

# 16 x 16 cells, one seed, 3 s trials at 20°: hold stands only where both frequencies are
# low enough that the platform does not reach its tipping angle within the trial.
GRID = ["--fx", "0:0.15:0.01", "--fy", "0:0.15:0.01", "--mx", "20", "--my", "20",
        "--seeds", "1", "--duration", "3", "--workers", "2", "--quiet"]  # fmt: skip


def full_mask(cells: pd.DataFrame) -> np.ndarray:
    return cells.pivot(index="fx_hz", columns="fy_hz", values="full").to_numpy(bool)


def test_adaptive_map_has_the_full_boundary_with_at_most_40_percent_of_trials(tmp_path):
    full, adaptive = tmp_path / "full", tmp_path / "adaptive"
    for out, extra in ((full, []), (adaptive, ["--adaptive"])):
        result = run_harness("bandwidth", *GRID, *extra, "--out", str(out), timeout=600)
        assert result.returncode == 0, result.stderr
    cells_full = pd.read_csv(full / "cells.csv")
    cells_adaptive = pd.read_csv(adaptive / "cells.csv")
    assert len(cells_full) == len(cells_adaptive) == 16 * 16
    reference = full_mask(cells_full)
    assert 0 < reference.sum() < reference.size  # a boundary to find
    wrong, distance = boundary_mismatch(reference, full_mask(cells_adaptive))
    n_full = len(pd.read_csv(full / "trials.csv"))
    n_adaptive = len(pd.read_csv(adaptive / "trials.csv"))
    print(
        f"adaptive: {n_adaptive} of {n_full} trials ({n_adaptive / n_full:.0%}); "
        f"{wrong} cells classified otherwise, at most {distance} cell from the boundary"
    )
    assert distance <= 1
    assert n_adaptive <= 0.4 * n_full
    evaluated = cells_adaptive[cells_adaptive["evaluated"]]
    assert len(evaluated) == n_adaptive  # one seed: one trial per evaluated cell
    # Evaluated cells agree with the full sweep exactly (same seeds, same trials).
    both = evaluated.merge(cells_full, on=["fx_hz", "fy_hz"], suffixes=("", "_full"))
    assert (both["success_rate"] == both["success_rate_full"]).all()


def test_boundary_mismatch_counts_cells_and_distance():
    a = np.zeros((6, 6), dtype=bool)
    a[:3, :3] = True
    b = a.copy()
    assert boundary_mismatch(a, b) == (0, 0)
    b[3, 0] = True  # on the boundary
    assert boundary_mismatch(a, b) == (1, 0)
    b[5, 5] = True  # three cells from it
    assert boundary_mismatch(a, b) == (2, 3)

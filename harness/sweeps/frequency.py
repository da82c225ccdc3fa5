"""Figs. 6-7: CoP samples and their bounds per platform frequency.

Each trial returns 100 CoP points sampled evenly over its recorded time series (the paper
plots 100 sensor readings per setting). ``cop_samples.csv`` keeps them all; ``cells.csv``
gives per frequency pair the success rate and the bounds (min/max per axis) of the samples
of every seed, for the filtered CoP the controller sees and for the true CoP of the plant.
"""

from __future__ import annotations

from collections.abc import Sequence

import pandas as pd

from harness.sweeps.bandwidth import CELL_KEYS, Grid
from harness.sweeps.cells import aggregate
from harness.sweeps.runner import Runner

SAMPLES_PER_TRIAL = 100


def pairs(fxs: Sequence[float], fys: Sequence[float] | None) -> list[tuple[float, float]]:
    """(f_x, f_y) pairs: f_y = f_x when ``fys`` is None (Fig. 7), else every combination."""
    if fys is None:
        return [(f, f) for f in fxs]
    return [(fx, fy) for fx in fxs for fy in fys]


def run_scan(runner: Runner, grid: Grid, cells: list[tuple[float, float]]) -> pd.DataFrame:
    specs = [s for fx, fy in cells for s in grid.specs(fx, fy)]
    runner.progress.add_total(len(specs))
    runner.run_all(specs)
    trials = runner.store.trials()
    out = aggregate(trials, CELL_KEYS)
    samples = runner.store.samples()
    bounds = bounds_frame(samples)
    return out.merge(bounds, on=CELL_KEYS, how="left")


def bounds_frame(samples: pd.DataFrame) -> pd.DataFrame:
    """Min/max per axis of the sampled CoP (filtered and true) and the desired CoP, per cell."""
    if samples.empty:
        return pd.DataFrame(columns=CELL_KEYS)
    rows = []
    for key, group in samples.groupby(CELL_KEYS, sort=True):
        row = dict(zip(CELL_KEYS, key, strict=True))
        row["n_samples"] = len(group)
        for signal in ("sensors_cop", "plant_cop"):  # filtered and true
            for axis in ("x", "y"):
                values = group[f"{signal}_{axis}_m"]
                row[f"{signal}_{axis}_min_m"] = float(values.min())
                row[f"{signal}_{axis}_max_m"] = float(values.max())
        row["cop_x_desired_m"] = float(group["cop_x_desired_m"].iloc[0])
        row["cop_y_desired_m"] = float(group["cop_y_desired_m"].iloc[0])
        rows.append(row)
    return pd.DataFrame(rows)

"""Figs. 8-9: the success-rate bandwidth map and the largest magnitudes with 100 % success.

Fig. 8 is ``harness bandwidth`` (:func:`harness.sweeps.bandwidth.run_full`) at the paper's
grid, f_x, f_y in 0..0.27 Hz. Fig. 9 is ``harness magnitude`` (the bisection of
:func:`harness.sweeps.magnitude.run_search`) run for pitch (m_y) and then for roll (m_x) in one
folder: a probe both searches ask for (both magnitudes equal) runs once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import pandas as pd

from harness.reproduce import paper
from harness.sweeps.bisection import max_probes
from harness.sweeps.magnitude import AXES, MagnitudeConfig, run_search
from harness.sweeps.orchestrate import SweepOptions, SweepResult, check_size, grid_for, run_sweep

if TYPE_CHECKING:
    from harness.sweeps.runner import Runner
    from harness.sweeps.store import SweepStore

# Magnitudes of both axes (Fig. 8) and of the axis held fixed (Fig. 9): the training one.
MAGNITUDE_DEG = paper.TRAINING_MAGNITUDE_DEG.value
PAPER_GRID = paper.FREQUENCY_GRID


@dataclass(frozen=True)
class BandwidthScale:
    fx: str  # as typed: start:stop:step or a comma list (Hz)
    fy: str
    seeds: int


# Paper: 10 seeds per cell, the fewest that resolve the 60/70/80/90 % levels.
BANDWIDTH_SCALES = {
    "quick": BandwidthScale(fx="0:0.27:0.03", fy="0:0.27:0.03", seeds=2),
    "paper": BandwidthScale(fx=PAPER_GRID, fy=PAPER_GRID, seeds=10),
}


@dataclass(frozen=True)
class MagnitudeScale:
    fx: str
    fy: str
    seeds: int
    tol_deg: str


MAGNITUDE_SCALES = {
    "quick": MagnitudeScale(fx="0:0.27:0.09", fy="0:0.27:0.09", seeds=1, tol_deg="2"),
    "paper": MagnitudeScale(fx=PAPER_GRID, fy=PAPER_GRID, seeds=10, tol_deg="0.5"),
}


@dataclass(frozen=True)
class SearchSettings:
    other_deg: float
    tol_deg: float
    max_deg: float

    def config(self, axis: str) -> MagnitudeConfig:
        return MagnitudeConfig(axis, self.other_deg, self.tol_deg, self.max_deg)


def run_fig8(
    common: SweepOptions, fxs: list[float], fys: list[float], magnitude: float
) -> SweepResult:
    """The bandwidth map into ``common.out``: fig8.csv, trials.csv, fig8.png."""
    from harness.common.io import write_csv_atomic
    from harness.reports.plots import bandwidth_map
    from harness.sweeps.bandwidth import run_full

    check_size(common, [("fx", "f_x", len(fxs)), ("fy", "f_y", len(fys))])
    grid = grid_for(common, fxs, fys, magnitude, magnitude)
    config = {"fx_hz": fxs, "fy_hz": fys, "mx_deg": magnitude, "my_deg": magnitude}

    def finish(store: SweepStore, cells: pd.DataFrame) -> list[Path]:
        root = store.root
        written = [write_csv_atomic(cells, root / "fig8.csv")]
        title = (
            f"Fig. 8, {common.controller}: success rate, $m_x$ = $m_y$ = {magnitude:g}°, "
            f"{common.seeds_label()}"
        )
        written.append(bandwidth_map(cells, root / "fig8.png", title))
        return [root / "trials.csv", *written, root / "manifest.json"]

    return run_sweep("reproduce fig8", common, config, lambda r: run_full(r, grid), finish)


# The paper's panels: a, b pitch (3-D, 2-D); c, d roll.
PANELS = {"pitch": ("fig9b.png", "fig9a.png"), "roll": ("fig9d.png", "fig9c.png")}
PAPER_MAX = {"pitch": paper.MAX_PITCH_DEG, "roll": paper.MAX_ROLL_DEG}


def run_fig9(
    common: SweepOptions, fxs: list[float], fys: list[float], search: SearchSettings
) -> SweepResult:
    """Both magnitude searches into ``common.out``: fig9.csv, trials.csv, fig9a-d.png."""
    from harness.common.io import write_csv_atomic
    from harness.reports.plots import magnitude_maps

    # Both searches, each up to max_probes magnitudes per cell.
    probes = len(AXES) * max_probes(search.max_deg, search.tol_deg)
    check_size(common, [("fx", "f_x", len(fxs)), ("fy", "f_y", len(fys))], probes)
    grid = grid_for(common, fxs, fys, math.nan, math.nan)
    config = {
        "axes": list(AXES),
        "fx_hz": fxs,
        "fy_hz": fys,
        "other_deg": search.other_deg,
        "tol_deg": search.tol_deg,
        "max_deg": search.max_deg,
    }

    def drive(runner: Runner) -> pd.DataFrame:
        tables = [run_search(runner, grid, search.config(axis)) for axis in AXES]
        return pd.concat(tables, ignore_index=True)

    def finish(store: SweepStore, cells: pd.DataFrame) -> list[Path]:
        root = store.root
        written = [write_csv_atomic(cells, root / "fig9.csv")]
        for axis in AXES:
            other = "m_x" if axis == "pitch" else "m_y"
            title = (
                f"Fig. 9, {common.controller}: largest {axis} magnitude with 100 % success\n"
                f"${other}$ = {search.other_deg:g}°, {common.seeds_label()}, to "
                f"{search.tol_deg:g}°; paper: {PAPER_MAX[axis].value:g}° at low frequencies"
            )
            path_2d, path_3d = (root / name for name in PANELS[axis])
            rows = cells[cells["axis"] == axis].reset_index(drop=True)
            written += magnitude_maps(rows, path_2d, path_3d, title)
        return [root / "trials.csv", *written, root / "manifest.json"]

    return run_sweep("reproduce fig9", common, config, drive, finish)

"""Figs. 6-7: CoP samples and their bounds per platform frequency.

The trials, the samples and the bounds are those of ``harness frequency-scan``
(:func:`harness.sweeps.frequency.run_scan`): 100 CoP points evenly spaced over each trial and,
per frequency, the min/max per axis over the samples of every seed. Fig. 6 moves f_x with f_y
held at the training frequency 0.0333 Hz; Fig. 7 moves both together (f_x = f_y).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from harness.reproduce import paper
from harness.sweeps.frequency import SAMPLES_PER_TRIAL, pairs, run_scan
from harness.sweeps.limits import check_samples
from harness.sweeps.orchestrate import SweepOptions, SweepResult, check_size, grid_for, run_sweep

# The paper names 0.0333 Hz (training), 0.0588 Hz (Fig. 6: falls above it) and 0.25 Hz (the
# top) of its 6 frequencies; 0.0833 Hz is its other training frequency (Fig. 4c); 0.125 and
# 0.1667 Hz fill the gaps (periods 30, 17, 12, 8, 6 and 4 s).
PAPER_FREQUENCIES_HZ = (0.0333, 0.0588, 0.0833, 0.125, 0.1667, 0.25)
QUICK_FREQUENCIES_HZ = (0.0333, 0.0833, 0.25)
FIG6_FY_HZ = paper.TRAINING_FREQUENCY_HZ.value
MAGNITUDE_DEG = paper.TRAINING_MAGNITUDE_DEG.value


@dataclass(frozen=True)
class ScanScale:
    """Sizes of a scan: the frequencies (as typed: a list or start:stop:step) and seeds."""

    fx: str
    seeds: int
    samples: int = SAMPLES_PER_TRIAL


def _text(values: tuple[float, ...]) -> str:
    return ",".join(f"{v:g}" for v in values)


# One trial per frequency, as the paper (one experiment of 100 points per frequency).
SCALES = {
    "quick": ScanScale(fx=_text(QUICK_FREQUENCIES_HZ), seeds=1),
    "paper": ScanScale(fx=_text(PAPER_FREQUENCIES_HZ), seeds=1),
}


@dataclass(frozen=True)
class ScanSettings:
    figure: str  # fig6 or fig7
    fxs: list[float]
    fy: float | None  # None: f_y = f_x (Fig. 7)
    magnitude: float  # m_x = m_y (deg)
    samples: int

    def cells(self) -> list[tuple[float, float]]:
        return pairs(self.fxs, None if self.fy is None else [self.fy])

    def config(self) -> dict[str, Any]:
        """What decides the results (checked on --resume)."""
        return {
            "fx_hz": self.fxs,
            "fy_hz": "same" if self.fy is None else self.fy,
            "mx_deg": self.magnitude,
            "my_deg": self.magnitude,
            "samples": self.samples,
        }


def run_figure(common: SweepOptions, settings: ScanSettings) -> SweepResult:
    """Run the scan into ``common.out`` and write ``<figure>.csv`` and the two PNGs."""
    from harness.common.io import write_csv_atomic
    from harness.reproduce.plots import scan_figure, scan_title

    s = settings
    trials = check_size(common, [("fx", "f_x", len(s.fxs))])  # one f_y per f_x
    check_samples(s.samples, trials)
    fys = s.fxs if s.fy is None else [s.fy]
    grid = grid_for(common, s.fxs, fys, s.magnitude, s.magnitude)
    cells = s.cells()

    def finish(store: Any, table: pd.DataFrame) -> list[Path]:
        root = store.root
        written = [write_csv_atomic(table, root / f"{s.figure}.csv")]
        title = scan_title(s.figure, common.controller, s.magnitude, s.fy, common.seeds_label())
        fall_mark = paper.FIG6_FALL_ABOVE_HZ.value if s.figure == "fig6" else None
        png = root / f"{s.figure}.png"
        written.append(scan_figure(store.samples(), table, png, title, s.fy, fall_mark))
        return [root / "trials.csv", root / "cop_samples.csv", *written, root / "manifest.json"]

    return run_sweep(
        f"reproduce {s.figure}",
        common,
        s.config(),
        lambda runner: run_scan(runner, grid, cells),
        finish,
        cop_samples=s.samples,
    )

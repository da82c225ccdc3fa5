"""Fig. 9: per cell, the largest magnitude on one axis with 100 % success, by bisection.

For each (f_x, f_y) cell the magnitude of one axis (pitch: m_y, roll: m_x) is searched
between 0 and ``max_deg`` while the other axis stays at ``other_deg``. A probe runs every
seed at one magnitude; it passes when every seed stands. The search probes ``max_deg``
first (a controller that stands there needs nothing more), then bisects between the largest
passing and the smallest failing magnitude until they are ``tol_deg`` apart; 0 is probed
only when nothing passed. The answer is the largest passing magnitude.

Bisection assumes that success falls with magnitude. Where a seed stood at a magnitude above
one where it fell, the cell's row says so (``monotonic = False`` and a note): there the
answer is one boundary of several, and a grid would be needed to see them all.

Cells search independently and concurrently: when a probe's last seed finishes, the cell's
next probe is submitted at once, so workers do not wait for the slowest cell of a round.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import pandas as pd

from harness.sweeps.bandwidth import Grid
from harness.sweeps.bisection import max_probes, midpoint
from harness.sweeps.runner import Runner
from harness.sweeps.specs import TrialSpec

AXES = ("pitch", "roll")


@dataclass
class MagnitudeSearch:
    """The bisection of one cell; a state machine fed with whole probes."""

    fx: float
    fy: float
    max_deg: float
    tol_deg: float
    passed: float | None = None  # largest magnitude where every seed stood
    failed: float | None = None  # smallest magnitude where a seed fell
    probes: dict[float, dict[int, bool]] = field(default_factory=dict)

    def next_magnitude(self) -> float | None:
        """The magnitude to probe next, or None when the search is over."""
        if self.max_deg not in self.probes:
            return self.max_deg
        if self.failed is None:
            return None  # stands at the top of the range
        low = self.passed if self.passed is not None else 0.0
        if self.failed - low > self.tol_deg:
            return midpoint(low, self.failed)
        if self.passed is None and 0.0 not in self.probes:
            return 0.0
        return None

    def record(self, magnitude: float, success_by_seed: dict[int, bool]) -> None:
        self.probes[magnitude] = dict(success_by_seed)
        if all(success_by_seed.values()):
            self.passed = magnitude if self.passed is None else max(self.passed, magnitude)
        else:
            self.failed = magnitude if self.failed is None else min(self.failed, magnitude)

    def non_monotonic(self) -> list[str]:
        """A note per seed that stood at a magnitude above one where it fell."""
        notes = []
        seeds = sorted({s for probe in self.probes.values() for s in probe})
        for seed in seeds:
            fell = [m for m, p in self.probes.items() if seed in p and not p[seed]]
            stood = [m for m, p in self.probes.items() if p.get(seed)]
            if fell and stood and max(stood) > min(fell):
                notes.append(f"seed {seed} fell at {min(fell):g} deg, stood at {max(stood):g} deg")
        return notes

    def row(self, axis: str, other_deg: float, n_seeds: int) -> dict:
        notes = self.non_monotonic()
        if self.passed is None:
            notes.insert(0, "no magnitude passed (not even 0 deg)")
        if (self.fy if axis == "pitch" else self.fx) == 0:
            notes.insert(0, "the searched axis does not move at frequency 0")
        return {
            "fx_hz": self.fx,
            "fy_hz": self.fy,
            "axis": axis,
            "other_deg": other_deg,
            "max_magnitude_deg": self.passed if self.passed is not None else math.nan,
            "first_failure_deg": self.failed if self.failed is not None else math.nan,
            "capped": self.failed is None,
            "monotonic": not self.non_monotonic(),
            "note": "; ".join(notes),
            "n_probes": len(self.probes),
            "n_trials": len(self.probes) * n_seeds,
            "probes_deg": " ".join(f"{m:g}" for m in sorted(self.probes)),
        }


def axis_magnitudes(axis: str, magnitude: float, other_deg: float) -> tuple[float, float]:
    """(m_x, m_y) of a probe: pitch moves m_y, roll moves m_x."""
    return (other_deg, magnitude) if axis == "pitch" else (magnitude, other_deg)


@dataclass(frozen=True)
class MagnitudeConfig:
    axis: str
    other_deg: float
    tol_deg: float
    max_deg: float


def run_search(runner: Runner, grid: Grid, config: MagnitudeConfig) -> pd.DataFrame:
    """Bisection in every cell of ``grid``; returns cells.csv's table."""
    n_seeds = len(grid.seeds)
    budget = max_probes(config.max_deg, config.tol_deg) * n_seeds
    searches = {
        (fx, fy): MagnitudeSearch(fx, fy, config.max_deg, config.tol_deg)
        for fx in grid.fxs
        for fy in grid.fys
    }
    runner.progress.add_total(budget * len(searches))
    # cell -> (magnitude, results by seed) of the probe in flight
    inflight: dict[tuple[float, float], tuple[float, dict[int, bool]]] = {}

    def launch(cell: tuple[float, float]) -> None:
        search = searches[cell]
        magnitude = search.next_magnitude()
        if magnitude is None:
            inflight.pop(cell, None)
            unused = budget - len(search.probes) * n_seeds
            runner.progress.add_total(-unused)
            return
        inflight[cell] = (magnitude, {})
        mx, my = axis_magnitudes(config.axis, magnitude, config.other_deg)
        for spec in grid.specs(cell[0], cell[1], mx, my):
            runner.submit(spec)

    for cell in sorted(searches):
        launch(cell)
    while runner.pending:
        for spec, row in runner.wait():
            cell = spec.cell
            magnitude, results = inflight[cell]
            results[spec.seed] = bool(row["success"]) and str(row["status"]) == "ok"
            if len(results) == n_seeds:
                searches[cell].record(magnitude, results)
                launch(cell)
    rows = [searches[c].row(config.axis, config.other_deg, n_seeds) for c in sorted(searches)]
    return pd.DataFrame(rows)


def probe_magnitude(spec: TrialSpec, axis: str) -> float:
    return spec.my if axis == "pitch" else spec.mx


def brute_force(
    runner: Runner, grid: Grid, config: MagnitudeConfig, magnitudes: list[float]
) -> pd.DataFrame:
    """The reference: every magnitude of a grid in every cell; the answer is the largest
    magnitude below which every probed magnitude passed (the first boundary from 0)."""
    specs = []
    for fx in grid.fxs:
        for fy in grid.fys:
            for m in magnitudes:
                mx, my = axis_magnitudes(config.axis, m, config.other_deg)
                specs.extend(grid.specs(fx, fy, mx, my))
    runner.progress.add_total(len(specs))
    rows = runner.run_all(specs)
    passed: dict[tuple[float, float, float], bool] = {}
    for spec, row in rows.items():
        key = (spec.fx, spec.fy, probe_magnitude(spec, config.axis))
        ok = bool(row["success"]) and str(row["status"]) == "ok"
        passed[key] = passed.get(key, True) and ok
    out = []
    for fx in grid.fxs:
        for fy in grid.fys:
            best = math.nan
            for m in sorted(magnitudes):
                if not passed[fx, fy, m]:
                    break
                best = m
            out.append({"fx_hz": fx, "fy_hz": fy, "max_magnitude_deg": best})
    return pd.DataFrame(out)

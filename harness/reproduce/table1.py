"""Table 1: success rate, CoP error and standing time per controller at one platform setting,
next to the paper's values.

Every controller runs the same trials (f_x = f_y, m_x = m_y, the same seeds) through the sweep
machinery, so the trials are resumable and run on any executor. Per controller the table has
the success rate, the CoP error over the standing phase (the harness's usual statistics: mean
of the per-trial means, mean of the per-trial 95th percentiles, largest per-trial maximum, for
the true and for the filtered CoP) and the mean standing time.

The standing-phase error alone favours a controller that falls early: the seconds before a
fall are often the calm ones, and a trial that ends at 3 s has nothing bad left to average.
So the table also has a **time-matched** mean: every trial is counted over the scenario's
whole duration, and each control step after a fall counts with the fall penalty, the CoP
error at the moment of the fall (the trial's last recorded step, where the CoP sits at the
edge of the support polygon the robot tipped over). Then two controllers are compared over
the same number of steps::

    timematched = (mean_standing * n_recorded + penalty * (n_scenario - n_recorded)) / n_scenario

with n_recorded the steps recorded (t = 0 to the fall) and n_scenario those of a trial that
stands to the end (t = 0 to the duration).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from harness.reproduce import paper
from harness.sweeps.cells import aggregate
from harness.sweeps.frequency import SAMPLES_PER_TRIAL
from harness.sweeps.limits import check_samples
from harness.sweeps.orchestrate import SweepOptions, SweepResult, check_size, run_sweep
from harness.sweeps.specs import TrialSpec
from harness.trials.trial import CONTROL_STEP

LABELS = ("true", "filtered")
# Columns of the samples that give each CoP (x, y) and the desired CoP.
COP_COLUMNS = {
    "true": ("plant_cop_x_m", "plant_cop_y_m"),
    "filtered": ("sensors_cop_x_m", "sensors_cop_y_m"),
}


@dataclass(frozen=True)
class TableScale:
    seeds: int


# Paper: 40 seeds, as many as the paper's independent trials per curve (Figs. 4b, 5c).
SCALES = {"quick": TableScale(seeds=20), "paper": TableScale(seeds=40)}


def table_specs(
    controllers: Sequence[str],
    seeds: Sequence[int],
    frequency: float,
    magnitude: float,
    duration: float | None,
    max_duration: float,
) -> list[TrialSpec]:
    """Every controller on every seed at f_x = f_y = ``frequency``, m_x = m_y = ``magnitude``."""
    return [
        TrialSpec(frequency, frequency, magnitude, magnitude, seed, c, duration, max_duration)
        for c in controllers
        for seed in seeds
    ]


def recorded_steps(time_s: float, step: float = CONTROL_STEP) -> int:
    """Rows a trial records from t = 0 to ``time_s`` (both included)."""
    return round(time_s / step) + 1


def timematched_mean(
    standing_mean: float, n_recorded: int, n_scenario: int, penalty: float
) -> float:
    """Mean over the scenario's ``n_scenario`` steps: the recorded ones at their mean, the
    rest (after a fall) at ``penalty``."""
    missing = max(0, n_scenario - n_recorded)
    if missing == 0:
        return float(standing_mean)
    return float((standing_mean * n_recorded + penalty * missing) / (n_recorded + missing))


def last_errors(samples: pd.DataFrame) -> pd.DataFrame:
    """Per trial, the CoP errors at its last sample, which is its last recorded step (the
    samples are evenly spaced from the first to the last recorded step)."""
    if samples.empty:
        return pd.DataFrame(columns=["trial_id", "last_time_s", *_fall_columns()])
    last = samples.sort_values(["trial_id", "sample"]).groupby("trial_id").tail(1)
    out = pd.DataFrame({"trial_id": last["trial_id"], "last_time_s": last["time_s"]})
    for label, (x, y) in COP_COLUMNS.items():
        dx = last[x] - last["cop_x_desired_m"]
        dy = last[y] - last["cop_y_desired_m"]
        out[f"cop_err_{label}_fall_m"] = np.hypot(dx, dy)
    return out.reset_index(drop=True)


def _fall_columns() -> list[str]:
    return [f"cop_err_{label}_fall_m" for label in LABELS]


def per_trial(
    trials: pd.DataFrame, samples: pd.DataFrame, step: float = CONTROL_STEP
) -> pd.DataFrame:
    """table1_trials.csv: one row per trial with its fall penalty and time-matched errors."""
    keep = [
        "trial_id", "controller", "seed", "fx_hz", "fy_hz", "mx_deg", "my_deg", "status",
        "success", "fall_time_s", "fall_cause", "end_time_s", "duration_s",
        *(f"cop_err_{label}_{stat}_m" for label in LABELS for stat in ("mean", "p95", "max")),
    ]  # fmt: skip
    df = trials[keep].rename(columns={"end_time_s": "standing_time_s"})
    df = df.merge(last_errors(samples), on="trial_id", how="left")
    ok = df["status"].astype(str) == "ok"
    fell = ok & ~df["success"].astype(bool)
    df["steps_recorded"] = [recorded_steps(t, step) for t in df["standing_time_s"]]
    df["steps_scenario"] = [recorded_steps(t, step) for t in df["duration_s"]]
    for label in LABELS:
        penalty = df[f"cop_err_{label}_fall_m"].where(fell)
        df[f"cop_err_{label}_fall_m"] = penalty
        df[f"cop_err_{label}_timematched_mean_m"] = [
            timematched_mean(mean, n, total, p) if is_ok else math.nan
            for mean, n, total, p, is_ok in zip(
                df[f"cop_err_{label}_mean_m"], df["steps_recorded"], df["steps_scenario"],
                penalty.fillna(0.0), ok, strict=True,
            )
        ]  # fmt: skip
    df.loc[~ok, "standing_time_s"] = math.nan  # an error is not a standing time
    return df.drop(columns="last_time_s")


def ours(trials: pd.DataFrame, table: pd.DataFrame, controllers: Sequence[str]) -> pd.DataFrame:
    """One row per controller (in the order given) from the trials and the per-trial table."""
    cells = aggregate(trials, ["controller"]).set_index("controller")
    rows = []
    for controller in controllers:
        c = cells.loc[controller]
        mine = table[(table["controller"] == controller) & (table["status"].astype(str) == "ok")]
        row: dict[str, Any] = {
            "source": "ours",
            "method": controller,
            "controller": controller,
            "frequency_hz": float(trials["fx_hz"].iloc[0]),
            "magnitude_deg": float(trials["mx_deg"].iloc[0]),
            "n_trials": int(c["n_trials"]),
            "n_ok": int(c["n_ok"]),
            "n_error": int(c["n_error"]),
            "n_success": int(c["n_success"]),
            "success_rate": c["success_rate"],
            "duration_s": float(table.loc[table["controller"] == controller, "duration_s"].max()),
            "standing_time_mean_s": float(mine["standing_time_s"].mean()),
            "fall_time_mean_s": c["fall_time_mean_s"],
        }
        for label in LABELS:
            for stat in ("mean", "p95", "max"):
                row[f"cop_err_{label}_{stat}_m"] = c[f"cop_err_{label}_{stat}_m"]
        for label in LABELS:
            row[f"cop_err_{label}_timematched_mean_m"] = float(
                mine[f"cop_err_{label}_timematched_mean_m"].mean()
            )
            row[f"fall_penalty_{label}_mean_m"] = float(mine[f"cop_err_{label}_fall_m"].mean())
        row.update(platform_dof=2, reference="this run (manifest.json)")
        row["note"] = "bandwidth and largest magnitudes: harness reproduce fig8 and fig9"
        rows.append(row)
    return pd.DataFrame(rows)


def paper_rows(frequency: float, magnitude: float) -> pd.DataFrame:
    """The paper's values: its hybrid controller (Table 1, Sec. 4.2) and Wu's (Table 1)."""
    hrl = {
        "source": "paper",
        "method": "HGP + DQN(λ), the paper's HRL",
        "controller": "hgp-dqn",
        "frequency_hz": paper.TRAINING_FREQUENCY_HZ.value,
        "magnitude_deg": paper.TABLE1_MAGNITUDE_DEG.value,
        "success_rate": paper.SUCCESS_RATE_30DEG.value,
        "cop_err_true_mean_m": paper.COP_ERROR_M.value,
        "bandwidth_fx_max_hz": paper.BANDWIDTH_FX_MAX_HZ.value,
        "bandwidth_fy_max_hz": paper.BANDWIDTH_FY_MAX_HZ.value,
        "max_pitch_deg": paper.MAX_PITCH_DEG.value,
        "max_roll_deg": paper.MAX_ROLL_DEG.value,
        "max_angle_deg": paper.MAX_ANGLE_DEG.value,
        "max_frequency_hz": paper.TABLE1_MAX_FREQUENCY_HZ.value,
        "platform_dof": paper.PLATFORM_DOF.value,
    }
    hrl["reference"] = "; ".join(
        v.where
        for v in (
            paper.COP_ERROR_M, paper.SUCCESS_RATE_30DEG, paper.BANDWIDTH_FY_MAX_HZ,
            paper.BANDWIDTH_FX_MAX_HZ, paper.MAX_PITCH_DEG, paper.MAX_ROLL_DEG,
        )
    )  # fmt: skip
    hrl["note"] = f"CoP error: {paper.COP_ERROR_M.note}"
    wu = {
        "source": "paper",
        "method": "Wu [21], as quoted in the paper's Table 1",
        "controller": "",
        "frequency_hz": paper.TRAINING_FREQUENCY_HZ.value,
        "magnitude_deg": paper.TABLE1_MAGNITUDE_DEG.value,
        "success_rate": paper.WU_SUCCESS_RATE_30DEG.value,
        "cop_err_true_mean_m": paper.WU_COP_ERROR_M.value,
        "max_angle_deg": paper.WU_MAX_ANGLE_DEG.value,
        "max_frequency_hz": paper.WU_MAX_FREQUENCY_HZ.value,
        "platform_dof": paper.WU_PLATFORM_DOF.value,
        "reference": "Table 1 (Wu's method)",
        "note": "a 1-DoF platform",
    }
    rows = [hrl, wu]
    if not (math.isclose(frequency, hrl["frequency_hz"]) and magnitude == hrl["magnitude_deg"]):
        for row in rows:  # still shown, but say that the settings differ from this run's
            row["note"] += (
                f"; the paper's setting (0.0333 Hz, ±30°) differs from this run's "
                f"({frequency:g} Hz, ±{magnitude:g}°)"
            )
    return pd.DataFrame(rows)


COLUMNS: dict[str, tuple[str, str]] = {
    "source": ("", "ours: measured by this run; paper: reported by the paper"),
    "method": ("", "controller name (ours) or the paper's method"),
    "controller": ("", "the harness controller (for the paper's HRL: the name it has here)"),
    "frequency_hz": ("Hz", "f_x = f_y of the trials"),
    "magnitude_deg": ("deg", "m_x = m_y of the trials"),
    "n_trials": ("", "trials (one per seed)"),
    "n_ok": ("", "trials that ran to their end or to a fall (status ok)"),
    "n_error": ("", "trials that failed (component error); not counted as falls"),
    "n_success": ("", "trials without a fall"),
    "success_rate": ("fraction", "n_success / n_ok"),
    "duration_s": ("s", "scenario duration (a trial that stands runs this long)"),
    "standing_time_mean_s": ("s", "mean over ok trials of the time stood (fall or end)"),
    "fall_time_mean_s": ("s", "mean fall time of the trials that fell"),
    **{
        f"cop_err_{label}_{stat}_m": (
            "m",
            f"{label} CoP error over the STANDING PHASE only (steps up to a fall): {how}",
        )
        for label in LABELS
        for stat, how in (
            ("mean", "mean of the per-trial means"),
            ("p95", "mean of the per-trial 95th percentiles"),
            ("max", "largest per-trial maximum"),
        )
    },
    **{
        f"cop_err_{label}_timematched_mean_m": (
            "m",
            f"{label} CoP error TIME-MATCHED: mean over the scenario's whole duration, each "
            "step after a fall counted as the fall penalty; mean of the per-trial values",
        )
        for label in LABELS
    },
    **{
        f"fall_penalty_{label}_mean_m": (
            "m",
            f"fall penalty: {label} CoP error at the moment of the fall, mean over fallen trials",
        )
        for label in LABELS
    },
    "bandwidth_fx_max_hz": ("Hz", "largest f_x with 100 % success (paper, Fig. 8)"),
    "bandwidth_fy_max_hz": ("Hz", "largest f_y with 100 % success (paper, Fig. 8)"),
    "max_pitch_deg": ("deg", "largest m_y with 100 % success at low frequency (paper, Fig. 9)"),
    "max_roll_deg": ("deg", "largest m_x with 100 % success at low frequency (paper, Fig. 9)"),
    "max_angle_deg": ("deg", "Table 1's maximum angle"),
    "max_frequency_hz": ("Hz", "Table 1's maximum frequency"),
    "platform_dof": ("", "rotational degrees of freedom of the platform"),
    "reference": ("", "where each value comes from"),
    "note": ("", "conditions and caveats"),
}


def summary_table(
    trials: pd.DataFrame,
    table: pd.DataFrame,
    controllers: Sequence[str],
    frequency: float,
    magnitude: float,
) -> pd.DataFrame:
    """table1.csv: our rows, then the paper's, in the columns of :data:`COLUMNS`."""
    both = pd.concat([ours(trials, table, controllers), paper_rows(frequency, magnitude)])
    return both.reindex(columns=list(COLUMNS)).reset_index(drop=True)


def columns_table() -> pd.DataFrame:
    """table1_columns.csv: what every column of table1.csv is, with its unit."""
    return pd.DataFrame([{"column": k, "unit": u, "meaning": m} for k, (u, m) in COLUMNS.items()])


def run_table(
    common: SweepOptions, controllers: list[str], frequency: float, magnitude: float
) -> SweepResult:
    """Run every controller's trials into ``common.out`` and write the tables and the PNG."""
    from harness.common.io import write_csv_atomic
    from harness.reproduce.plots import table1_figure

    trials = check_size(common, [("controllers", "controllers", len(controllers))])
    check_samples(SAMPLES_PER_TRIAL, trials)
    specs = table_specs(
        controllers, common.seeds, frequency, magnitude, common.duration, common.max_duration
    )
    config = {
        "controllers": controllers,
        "frequency_hz": frequency,
        "magnitude_deg": magnitude,
        "samples": SAMPLES_PER_TRIAL,
    }

    def drive(runner: Any) -> None:
        runner.progress.add_total(len(specs))
        runner.run_all(specs)

    def finish(store: Any, _: None) -> list[Path]:
        root = store.root
        trials = store.trials()
        table = per_trial(trials, store.samples())
        summary = summary_table(trials, table, controllers, frequency, magnitude)
        written = [
            write_csv_atomic(summary, root / "table1.csv"),
            write_csv_atomic(table, root / "table1_trials.csv"),
            write_csv_atomic(columns_table(), root / "table1_columns.csv"),
        ]
        title = (
            f"Table 1: $f_x$ = $f_y$ = {frequency:g} Hz, $m_x$ = $m_y$ = ±{magnitude:g}°, "
            f"{common.seeds_label()} per controller"
        )
        written.append(table1_figure(summary, root / "table1.png", title))
        return [root / "trials.csv", root / "cop_samples.csv", *written, root / "manifest.json"]

    return run_sweep(
        "reproduce table1", common, config, drive, finish, cop_samples=SAMPLES_PER_TRIAL
    )

"""The columns of a trial's summary row, defined once (no heavy imports: the sweeps' store
reads them before any trial runs)."""

from __future__ import annotations

# The summary row of a trial, in order (summary.csv; a sweep's trials.csv is trial_id and
# these, less profile). Every column but wall_time_s is a function of the scenario, the
# controller and the seed.
SUMMARY_COLUMNS: tuple[str, ...] = (
    "scenario",
    "fx_hz",
    "fy_hz",
    "mx_deg",
    "my_deg",
    "profile",
    "duration_s",
    "controller",
    "seed",
    "status",
    "message",
    "success",
    "fall_time_s",
    "fall_cause",
    "end_time_s",
    "cop_err_true_mean_m",
    "cop_err_true_p95_m",
    "cop_err_true_max_m",
    "cop_err_filtered_mean_m",
    "cop_err_filtered_p95_m",
    "cop_err_filtered_max_m",
    "wall_time_s",
)

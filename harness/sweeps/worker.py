"""The trial function that runs in a worker: one closed loop per controller, reused.

Building the plant costs about as much as a short trial, so a worker process keeps one
:class:`~harness.trials.trial.Trial` per controller and resets it between trials (the trial module
resets every component; a reused loop gives the same rows as a fresh one). The function
never raises for a failing trial: an exception becomes a row with ``status = "error"`` and
the message, so that one bad trial does not stop a sweep.
"""

from __future__ import annotations

import contextlib
import math
import os
import threading
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from harness.sweeps.specs import TrialSpec
from harness.trials.schema import SUMMARY_COLUMNS

LOG_POLICIES = ("none", "failed", "all")

# The columns of trials.csv, in order: the trial's id and its summary row.
TRIAL_COLUMNS: tuple[str, ...] = ("trial_id", *(c for c in SUMMARY_COLUMNS if c != "profile"))

# The signals a CoP sample holds, under their names in the trial's time series.
SAMPLED_SIGNALS: tuple[str, ...] = (
    "plant_cop_x_m",  # the true CoP, from the plant's contact forces
    "plant_cop_y_m",
    "sensors_cop_x_raw_m",  # from the noisy FSR readings
    "sensors_cop_y_raw_m",
    "sensors_cop_x_m",  # Kalman-filtered: what the controller sees
    "sensors_cop_y_m",
    "cop_x_desired_m",
    "cop_y_desired_m",
)
SAMPLE_COLUMNS: tuple[str, ...] = (
    "trial_id",
    "fx_hz",
    "fy_hz",
    "mx_deg",
    "my_deg",
    "seed",
    "sample",
    "time_s",
    *SAMPLED_SIGNALS,
    "success",
)
# Sample columns of version 0.1.0, before they took the time series' names.
FORMER_SAMPLE_NAMES = {
    "cop_true_x_m": "plant_cop_x_m",
    "cop_true_y_m": "plant_cop_y_m",
    "cop_raw_x_m": "sensors_cop_x_raw_m",
    "cop_raw_y_m": "sensors_cop_y_raw_m",
    "cop_x_m": "sensors_cop_x_m",
    "cop_y_m": "sensors_cop_y_m",
    "cop_desired_x_m": "cop_x_desired_m",
    "cop_desired_y_m": "cop_y_desired_m",
}


@dataclass(frozen=True)
class WorkOptions:
    """What a worker returns besides the summary row."""

    log_trials: str = "none"  # none | failed | all: which trials come back with an MCAP log
    cop_samples: int = 0  # evenly spaced CoP samples per trial (frequency scan)


@dataclass
class Outcome:
    """A finished trial as it travels back from a worker (picklable, small)."""

    spec: TrialSpec
    row: dict[str, Any]
    samples: list[dict[str, Any]] = field(default_factory=list)
    mcap: bytes | None = None
    pid: int = 0


_TRIALS: dict[str, Any] = {}
_LOCK = threading.Lock()


def _trial(controller: str, poses: bool = False) -> Any:
    from harness.trials.trial import Trial

    # A logged trial records the body poses too (the 3-D scene of its MCAP log).
    key = f"{controller}\0poses" if poses else controller
    trial = _TRIALS.get(key)
    if trial is None:
        if poses:
            from harness.logs.poses import PoseTrial

            trial = _TRIALS[key] = PoseTrial(controller)
        else:
            trial = _TRIALS[key] = Trial(controller)
    return trial


def error_row(spec: TrialSpec, status: str, message: str, wall: float = math.nan) -> dict:
    """The row of a trial that produced no summary (an exception, a lost worker)."""
    row: dict[str, Any] = dict.fromkeys(TRIAL_COLUMNS, math.nan)
    row.update(
        trial_id=spec.trial_id,
        scenario=f"fx={spec.fx:g}Hz fy={spec.fy:g}Hz mx={spec.mx:g}deg my={spec.my:g}deg",
        fx_hz=spec.fx,
        fy_hz=spec.fy,
        mx_deg=spec.mx,
        my_deg=spec.my,
        duration_s=spec.duration if spec.duration is not None else math.nan,
        controller=spec.controller,
        seed=spec.seed,
        status=status,
        # One line: the row must stay one CSV record and the message one readable line.
        message=" ".join(message.split())[:500],
        success=False,
        fall_cause="",
        wall_time_s=round(wall, 3) if math.isfinite(wall) else math.nan,
    )
    return row


def sample_cop(frame: pd.DataFrame, spec: TrialSpec, n: int, success: bool) -> list[dict]:
    """``n`` CoP samples evenly spaced over the recorded trial (all rows if it is shorter)."""
    if n <= 0 or frame is None or not len(frame):
        return []
    if len(frame) <= n:
        index = np.arange(len(frame))
    else:
        index = np.linspace(0, len(frame) - 1, n).round().astype(int)
    sub = frame.iloc[index]
    out = []
    for k, (_, r) in enumerate(sub.iterrows()):
        out.append(
            {
                "trial_id": spec.trial_id,
                "fx_hz": spec.fx,
                "fy_hz": spec.fy,
                "mx_deg": spec.mx,
                "my_deg": spec.my,
                "seed": spec.seed,
                "sample": k,
                "time_s": float(r["time_s"]),
                **{name: float(r[name]) for name in SAMPLED_SIGNALS},
                "success": success,
            }
        )
    return out


def run_spec(spec: TrialSpec, options: WorkOptions | None = None) -> Outcome:
    """Run one trial; never raises for the trial's own failures."""
    options = options or WorkOptions()
    # A Dask worker with several threads would run two trials at once on one closed loop
    # (and Exudyn wants one system per process): trials in one process take turns.
    with _LOCK:
        return _run_locked(spec, options)


def _run_locked(spec: TrialSpec, options: WorkOptions) -> Outcome:
    start = time.perf_counter()
    try:
        scenario = spec.scenario()
    except Exception as exc:
        row = error_row(spec, "error", f"{type(exc).__name__}: {exc}", time.perf_counter() - start)
        return Outcome(spec, row, pid=os.getpid())
    try:
        # The time series only where something is made of it (CoP samples, MCAP logs).
        keep = options.cop_samples > 0 or options.log_trials != "none"
        poses = options.log_trials != "none"
        result = _trial(spec.controller, poses).run(scenario, spec.seed, timeseries=keep)
    except Exception as exc:  # recorded, and the sweep goes on
        # A loop that raised may be half-way through a step: build a fresh one next time.
        key = f"{spec.controller}\0poses" if options.log_trials != "none" else spec.controller
        broken = _TRIALS.pop(key, None)
        if broken is not None:
            with contextlib.suppress(Exception):
                broken.close()
        row = error_row(spec, "error", f"{type(exc).__name__}: {exc}", time.perf_counter() - start)
        return Outcome(spec, row, pid=os.getpid())
    summary = result.summary
    row = {column: summary.get(column, math.nan) for column in TRIAL_COLUMNS}
    row["trial_id"] = spec.trial_id
    row["message"] = " ".join(str(row["message"] or "").split())[:500]
    success = bool(summary["success"])
    samples = sample_cop(result.timeseries, spec, options.cop_samples, success)
    log = None
    if options.log_trials == "all" or (options.log_trials == "failed" and not success):
        from harness.logs.mcap_log import trial_mcap_bytes

        log = trial_mcap_bytes(result.timeseries, summary, spec.trial_id)
    return Outcome(spec, row, samples, log, os.getpid())


def worker_pid() -> int:
    """The pid of the process this runs in (to find and, in tests, kill a worker)."""
    return os.getpid()

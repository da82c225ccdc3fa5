"""The picture of one trial (``trial.png``), drawn from its time series alone.

Six panels over time: the platform's roll and pitch; the ankle offsets the controller
commands (its ankle targets less the standing posture) with the measured ankle angles; the
controller's actions; the fore-aft and the lateral CoP (true and filtered) against the
desired CoP with the stable region as a band; the load on each foot (the plant's forces and
the noisy readings). A fall is a red line on every panel, with its cause in the title.

It needs only columns that every ``timeseries.csv`` of ``harness evaluate`` has, so the same
figure comes from a running trial and, later, from ``harness plot DIR``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from harness.common.errors import HarnessError, ParameterError
from harness.common.figures import save_png
from harness.robot.nao import FSRS, STANDING_POSTURE
from harness.trials.reward import STABLE_HALF_WIDTHS_M
from harness.trials.trial import FALL_CAUSES

REQUIRED_COLUMNS: tuple[str, ...] = (
    "time_s",
    "platform_roll_rad",
    "platform_pitch_rad",
    "controller_target_LAnklePitch_rad",
    "controller_target_LAnkleRoll_rad",
    "sensors_q_ap_rad",
    "sensors_q_ar_rad",
    "controller_action_pitch_rad",
    "controller_action_roll_rad",
    "plant_cop_x_m",
    "plant_cop_y_m",
    "sensors_cop_x_m",
    "sensors_cop_y_m",
    "cop_x_desired_m",
    "cop_y_desired_m",
    *(f"plant_fsr_{f}_N" for f in FSRS),
    "sensors_load_left_N",
    "sensors_load_right_N",
    "plant_fallen",
    "plant_fall_cause",
)


def check_columns(frame: pd.DataFrame, source: str) -> None:
    """A time series without the columns the figure needs is a user error naming them."""
    missing = [c for c in REQUIRED_COLUMNS if c not in frame.columns]
    if missing:
        shown = ", ".join(missing[:4]) + (" ..." if len(missing) > 4 else "")
        raise HarnessError(
            f"{source} is not a trial time series of `harness evaluate`: no column {shown}"
        )
    if not len(frame):
        raise HarnessError(f"{source} has no rows")


def fall(frame: pd.DataFrame) -> tuple[float, str] | None:
    """Time and cause of the fall, or None if the robot stood."""
    fallen = frame["plant_fallen"].to_numpy(bool)
    if not fallen.any():
        return None
    i = int(np.argmax(fallen))
    cause = int(frame["plant_fall_cause"].iloc[i])
    return float(frame["time_s"].iloc[i]), FALL_CAUSES.get(cause, str(cause))


def draw_trial(frame: pd.DataFrame, summary: Mapping[str, Any] | None = None) -> Figure:
    """The trial figure (a bare matplotlib Figure: no pyplot, no backend state)."""
    check_columns(frame, "the time series")
    t = frame["time_s"].to_numpy(float)
    deg = np.degrees
    fig = Figure(figsize=(11.0, 9.0))
    axes = fig.subplots(3, 2, sharex=True)
    (ax_plat, ax_ankle), (ax_act, ax_load), (ax_x, ax_y) = axes

    ax_plat.plot(t, deg(frame["platform_roll_rad"]), label="roll")
    # dashed: with f_x = f_y and m_x = m_y the two curves are one
    ax_plat.plot(t, deg(frame["platform_pitch_rad"]), ls="--", label="pitch")
    ax_plat.set_ylabel("platform angle (deg)")

    # Both ankles get the same offset (controller/ik.py): the left one stands for both.
    for axis, dof, colour in (("pitch", "Pitch", "tab:blue"), ("roll", "Roll", "tab:orange")):
        standing = STANDING_POSTURE[f"LAnkle{dof}"]
        target = frame[f"controller_target_LAnkle{dof}_rad"].to_numpy(float) - standing
        measured = frame[f"sensors_q_a{axis[0]}_rad"].to_numpy(float) - standing
        ax_ankle.plot(t, deg(target), color=colour, label=f"{axis} offset (target)")
        ax_ankle.plot(t, deg(measured), color=colour, ls=":", label=f"{axis} measured")
    ax_ankle.set_ylabel("ankle offset (deg)")

    ax_act.step(t, deg(frame["controller_action_pitch_rad"]), where="post", label="Δq pitch")
    ax_act.step(t, deg(frame["controller_action_roll_rad"]), where="post", label="Δq roll")
    ax_act.set_ylabel("action (deg per step)")

    for side, label in (("L", "left"), ("R", "right")):
        plant = frame[[f"plant_fsr_{f}_N" for f in FSRS if f[0] == side]].sum(axis=1)
        (line,) = ax_load.plot(t, plant, label=f"{label} (plant)")
        ax_load.plot(
            t,
            frame[f"sensors_load_{label}_N"],
            color=line.get_color(),
            alpha=0.4,
            lw=0.8,
            label=f"{label} (measured)",
        )
    ax_load.set_ylabel("foot load (N)")

    for ax, axis, half, name in (
        (ax_x, "x", STABLE_HALF_WIDTHS_M[0], "fore-aft"),
        (ax_y, "y", STABLE_HALF_WIDTHS_M[1], "lateral"),
    ):
        desired = frame[f"cop_{axis}_desired_m"].to_numpy(float) * 1e3
        ax.fill_between(
            t, desired - half * 1e3, desired + half * 1e3, color="tab:green", alpha=0.15,
            lw=0, label="stable region",
        )  # fmt: skip
        ax.plot(t, desired, color="tab:green", ls="--", label="desired")
        ax.plot(t, frame[f"plant_cop_{axis}_m"] * 1e3, color="k", lw=1.0, label="true")
        ax.plot(t, frame[f"sensors_cop_{axis}_m"] * 1e3, color="tab:orange", lw=0.8,
                label="filtered")  # fmt: skip
        ax.set_ylabel(f"{name} CoP {axis} (mm)")
        ax.set_xlabel("time (s)")

    fell = fall(frame)
    span = t[-1] - t[0] if t[-1] > t[0] else 1.0
    for ax in axes.flat:
        if fell is not None:
            ax.axvline(fell[0], color="tab:red", lw=1.5, label="fall")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    # The run ends at the fall: leave a margin so that its line is not the frame's edge.
    ax_plat.set_xlim(t[0], t[0] + span * (1.04 if fell is not None else 1.0))
    if fell is not None:
        ax_plat.annotate(
            f"fall {fell[0]:.2f} s", (fell[0], 1.0), xycoords=("data", "axes fraction"),
            xytext=(-4, -4), textcoords="offset points", ha="right", va="top",
            color="tab:red", fontsize=8,
        )  # fmt: skip
    fig.suptitle(_title(summary, fell), fontsize=10)
    fig.tight_layout()
    return fig


def _title(summary: Mapping[str, Any] | None, fell: tuple[float, str] | None) -> str:
    head = ""
    if summary:
        head = f"{summary.get('controller', '')}, {summary.get('scenario', '')}"
        seed = summary.get("seed")
        if seed is not None and not (isinstance(seed, float) and math.isnan(seed)):
            head += f", seed {int(seed)}"
        head += "\n"
    if fell is None:
        return head + "stood to the end"
    return head + f"fell at {fell[0]:.2f} s ({fell[1]})"


def plot_trial(frame: pd.DataFrame, path: Path, summary: Mapping[str, Any] | None = None) -> Path:
    """Write the trial figure as PNG (temporary file, then renamed)."""
    return save_png(draw_trial(frame, summary), path)


def plot_folder(folder: Path, out: Path | None = None) -> Path:
    """``trial.png`` of a finished ``harness evaluate`` folder, from its CSVs."""
    if not folder.is_dir():
        raise HarnessError(f"{str(folder)!r} is not a folder (give the --out of harness evaluate)")
    series = folder / "timeseries.csv"
    if not series.is_file():
        raise HarnessError(f"{str(folder)!r} has no timeseries.csv")
    out = out if out is not None else folder / "trial.png"
    if out.suffix.lower() != ".png":
        raise ParameterError("{out} {path!r} must end in .png", "out", path=str(out))
    try:
        frame = pd.read_csv(series)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise HarnessError(f"{str(series)!r} is not a CSV table: {exc}") from None
    check_columns(frame, repr(str(series)))
    summary = None
    if (folder / "summary.csv").is_file():
        rows = pd.read_csv(folder / "summary.csv")
        if len(rows):
            summary = rows.iloc[0].to_dict()
    return plot_trial(frame, out, summary)

"""What a data collection covered: the manifest's ``coverage`` entry (:mod:`gp.collect`)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    import pandas as pd

# recorded for the manifest's coverage only (the tuples do not use them)
COVERAGE = (
    "platform.roll",
    "platform.pitch",
    "controller.target_LAnklePitch",
    "controller.target_LAnkleRoll",
)

QUANTILES = (0.0, 0.01, 0.5, 0.99, 1.0)
QUANTILE_NAMES = ("min", "p01", "p50", "p99", "max")


def coverage_rows(frame: pd.DataFrame) -> np.ndarray:
    """Per recorded step: platform roll, pitch (rad), ankle offset pitch, roll (rad; the
    parallelogram's targets less the standing posture), filtered CoP x, y (m), CoP valid."""
    from harness.robot.nao import STANDING_POSTURE

    return np.stack(
        [
            frame["platform.roll"].to_numpy(float),
            frame["platform.pitch"].to_numpy(float),
            frame["controller.target_LAnklePitch"].to_numpy(float)
            - STANDING_POSTURE["LAnklePitch"],
            frame["controller.target_LAnkleRoll"].to_numpy(float) - STANDING_POSTURE["LAnkleRoll"],
            frame["sensors.cop_x"].to_numpy(float),
            frame["sensors.cop_y"].to_numpy(float),
            frame["sensors.cop_valid"].to_numpy(float),
        ],
        axis=-1,
    )


def coverage_summary(
    rows: np.ndarray, episodes: list[dict[str, Any]], desired: tuple[float, float]
) -> dict[str, Any]:
    """What the data cover: robot time, the share of it in episodes that ended standing,
    and the 1st/50th/99th percentiles and extremes of platform tilt (deg), ankle offset
    (rad) and CoP error (mm, where the CoP is defined)."""
    simulated = sum(ep["end_time_s"] for ep in episodes)
    standing = sum(ep["end_time_s"] for ep in episodes if not ep["fallen"])

    def spread(values: np.ndarray, scale: float) -> dict[str, float]:
        if not len(values):
            return {}
        q = np.quantile(values, QUANTILES) * scale
        return {k: round(float(v), 3) for k, v in zip(QUANTILE_NAMES, q, strict=True)}

    valid = rows[:, 6] > 0.5
    deg = 180.0 / math.pi
    return {
        "robot_time_s": round(simulated, 3),
        "standing_share": round(standing / simulated, 4) if simulated else 0.0,
        "platform_roll_deg": spread(rows[:, 0], deg),
        "platform_pitch_deg": spread(rows[:, 1], deg),
        "offset_pitch_rad": spread(rows[:, 2], 1.0),
        "offset_roll_rad": spread(rows[:, 3], 1.0),
        "cop_error_x_mm": spread(rows[valid, 4] - desired[0], 1e3),
        "cop_error_y_mm": spread(rows[valid, 5] - desired[1], 1e3),
    }


__all__ = ["COVERAGE", "coverage_rows", "coverage_summary"]

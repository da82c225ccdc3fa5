"""Scenarios: what the platform does in one trial (frequencies, magnitudes, profile, duration)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path

from harness.common.errors import HarnessError
from harness.robot.profiles import MAX_ANGLE_DEG, check_angle

MAX_FREQUENCY_HZ = 5.0
MAX_MAGNITUDE_DEG = MAX_ANGLE_DEG  # one limit, checked in one place (platform_profiles)
MIN_DURATION_S = 10.0
DEFAULT_MAX_DURATION_S = 60.0
# A trial longer than an hour of simulated time runs for hours of wall time without a word;
# a typo such as 1e9 is refused instead.
MAX_DURATION_S = 3600.0


def check_frequency(name: str, value: float) -> float:
    if not math.isfinite(value) or value < 0 or value > MAX_FREQUENCY_HZ:
        raise HarnessError(
            f"{name} = {value!r} Hz is out of range; allowed: 0 to {MAX_FREQUENCY_HZ:g} Hz"
        )
    return float(value)


def check_magnitude(name: str, value: float) -> float:
    """A platform magnitude in degrees: :func:`harness.robot.profiles.check_angle`."""
    return float(check_angle(name, value, "deg"))


@dataclass(frozen=True)
class Scenario:
    """Platform motion of a trial: roll = mx sin(2π fx t), pitch = my sin(2π fy t).

    Frequencies in Hz, magnitudes in degrees (the CLI's and the reports' units). With
    ``profile`` (a CSV ``time_s, roll_deg, pitch_deg``) the sinusoid is replaced by it.
    ``duration`` None means the default: one full period of the slowest non-zero axis, at
    least 10 s, capped by ``max_duration`` (the profile's length for a profile).
    """

    fx: float = 0.0333
    fy: float = 0.0333
    mx: float = 5.0
    my: float = 5.0
    profile: str | None = None
    duration: float | None = None
    max_duration: float = DEFAULT_MAX_DURATION_S

    def __post_init__(self) -> None:
        check_frequency("fx", self.fx)
        check_frequency("fy", self.fy)
        check_magnitude("mx", self.mx)
        check_magnitude("my", self.my)
        if self.duration is not None and (not math.isfinite(self.duration) or self.duration <= 0):
            raise HarnessError(f"duration = {self.duration!r} s must be a positive number")
        if self.duration is not None and self.duration > MAX_DURATION_S:
            raise HarnessError(
                f"duration = {self.duration:g} s is too long; allowed: up to {MAX_DURATION_S:g} s"
            )
        if not math.isfinite(self.max_duration) or self.max_duration <= 0:
            raise HarnessError(f"max duration = {self.max_duration!r} s must be positive")
        if self.profile is not None and not Path(self.profile).is_file():
            raise HarnessError(f"profile file {self.profile!r} does not exist")

    def trial_duration(self, profile_end: float | None = None) -> float:
        if self.duration is not None:
            return self.duration
        if profile_end is not None:
            return min(profile_end, self.max_duration)
        periods = [1.0 / f for f, m in ((self.fx, self.mx), (self.fy, self.my)) if f > 0 and m]
        base = max(periods) if periods else MIN_DURATION_S
        return min(max(base, MIN_DURATION_S), self.max_duration)

    def label(self) -> str:
        if self.profile is not None:
            return f"profile:{Path(self.profile).name}"
        return f"fx={self.fx:g}Hz fy={self.fy:g}Hz mx={self.mx:g}deg my={self.my:g}deg"

    def columns(self) -> dict[str, float | str]:
        """The scenario's columns of a summary row (units in the names)."""
        d = asdict(self)
        if self.profile is not None:  # the sinusoids did not run: record none of them
            d.update(fx=math.nan, fy=math.nan, mx=math.nan, my=math.nan)
        return {
            "scenario": self.label(),
            "fx_hz": d["fx"],
            "fy_hz": d["fy"],
            "mx_deg": d["mx"],
            "my_deg": d["my"],
            "profile": d["profile"] or "",
        }

"""Platform motion profiles: roll and pitch angle and rate as functions of time.

Three kinds, each validated when it is made (a bad value raises :class:`HarnessError` with a
one-line message that names the value and what is allowed):

* :class:`SinusoidProfile`: roll = m_x sin(2π f_x t + φ_x), pitch = m_y sin(2π f_y t + φ_y);
* :class:`RampProfile`: per axis a constant rate from zero until a maximum magnitude, then hold;
* :class:`CsvProfile`: a table with columns ``time_s, roll_deg, pitch_deg``, interpolated by
  a monotone cubic (PCHIP: no overshoot between samples, continuous rates); the rates are the
  derivative of that interpolant; before the first and after the last sample the angles hold.

Angles are radians inside; constructors that take degrees say so in the argument name.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from harness.common.errors import HarnessError

MAX_ANGLE_DEG = 60.0
MAX_ANGLE = math.radians(MAX_ANGLE_DEG)
CSV_COLUMNS = ("time_s", "roll_deg", "pitch_deg")


class Profile:
    """Roll and pitch (rad) and their rates (rad/s) at time ``t`` (s)."""

    def at(self, t: float) -> tuple[float, float, float, float]:
        """(roll, pitch, roll_rate, pitch_rate) at ``t``."""
        raise NotImplementedError


def _finite(name: str, value: float, unit: str) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise HarnessError(f"platform {name} = {value!r} is not a number") from None
    if not math.isfinite(x):
        raise HarnessError(f"platform {name} = {value!r} {unit} is not a finite number")
    return x


def check_finite_value(name: str, value: float, unit: str) -> float:
    """Refuse a value that is not a finite number."""
    return _finite(name, value, unit)


def check_angle(name: str, value: float, unit: str = "rad") -> float:
    """Refuse a non-finite angle or one beyond ±60° (``value`` in ``unit``: rad or deg)."""
    x = _finite(name, value, unit)
    degrees = x if unit == "deg" else math.degrees(x)
    if abs(degrees) > MAX_ANGLE_DEG + 1e-9:
        shown = f"{x:g} {unit}" + ("" if unit == "deg" else f" ({degrees:.4g}°)")
        raise HarnessError(
            f"platform {name} = {shown} is out of range; allowed: |angle| <= {MAX_ANGLE_DEG:g}°"
        )
    return x


def check_frequency(name: str, value: float) -> float:
    x = _finite(name, value, "Hz")
    if x < 0.0:
        raise HarnessError(f"platform {name} = {x:g} Hz is negative; allowed: a frequency >= 0 Hz")
    return x


def check_sinusoid_keyword(key: str, value: float) -> float:
    """Validate a sinusoid setting (``fx``, ``mx_rad``, ``mx_deg``, ``phase_x_deg``, ...) in the
    unit it was given in, so that the message names exactly the value the caller wrote."""
    names = {
        "mx_rad": "roll magnitude",
        "my_rad": "pitch magnitude",
        "mx_deg": "roll magnitude",
        "my_deg": "pitch magnitude",
        "fx": "roll frequency",
        "fy": "pitch frequency",
        "phase_x": "roll phase",
        "phase_y": "pitch phase",
        "phase_x_deg": "roll phase",
        "phase_y_deg": "pitch phase",
    }
    label = f"{names[key]} {key}"
    if key in ("fx", "fy"):
        return check_frequency(label, value)
    unit = "deg" if key.endswith("_deg") else "rad"
    if key.startswith("phase"):
        return check_finite_value(label, value, unit)
    return check_angle(label, value, unit)


@dataclass(frozen=True)
class SinusoidProfile(Profile):
    """roll = mx_rad sin(2π fx t + phase_x), pitch = my_rad sin(2π fy t + phase_y); f in Hz."""

    fx: float = 0.0
    fy: float = 0.0
    mx_rad: float = 0.0
    my_rad: float = 0.0
    phase_x: float = 0.0  # rad
    phase_y: float = 0.0  # rad

    def __post_init__(self) -> None:
        check_angle("roll magnitude mx_rad", self.mx_rad)
        check_angle("pitch magnitude my_rad", self.my_rad)
        check_frequency("roll frequency fx", self.fx)
        check_frequency("pitch frequency fy", self.fy)
        _finite("roll phase phase_x", self.phase_x, "rad")
        _finite("pitch phase phase_y", self.phase_y, "rad")

    @classmethod
    def from_degrees(
        cls,
        fx: float = 0.0,
        fy: float = 0.0,
        mx_deg: float = 0.0,
        my_deg: float = 0.0,
        phase_x_deg: float = 0.0,
        phase_y_deg: float = 0.0,
    ) -> SinusoidProfile:
        given = {"mx_deg": mx_deg, "my_deg": my_deg, "phase_x_deg": phase_x_deg,
                 "phase_y_deg": phase_y_deg}  # fmt: skip
        rad = {key: math.radians(check_sinusoid_keyword(key, v)) for key, v in given.items()}
        return cls(
            fx=fx,
            fy=fy,
            mx_rad=rad["mx_deg"],
            my_rad=rad["my_deg"],
            phase_x=rad["phase_x_deg"],
            phase_y=rad["phase_y_deg"],
        )

    def at(self, t: float) -> tuple[float, float, float, float]:
        wx = 2.0 * math.pi * self.fx
        wy = 2.0 * math.pi * self.fy
        ax = wx * t + self.phase_x
        ay = wy * t + self.phase_y
        return (
            self.mx_rad * math.sin(ax),
            self.my_rad * math.sin(ay),
            self.mx_rad * wx * math.cos(ax),
            self.my_rad * wy * math.cos(ay),
        )


@dataclass(frozen=True)
class RampProfile(Profile):
    """Per axis: angle = rate·(t - start) from ``start`` on, until |angle| reaches the
    maximum magnitude, then held (rate in rad/s, maxima in rad)."""

    roll_rate: float = 0.0
    roll_max: float = MAX_ANGLE
    pitch_rate: float = 0.0
    pitch_max: float = MAX_ANGLE
    start: float = 0.0

    def __post_init__(self) -> None:
        _finite("roll ramp rate", self.roll_rate, "rad/s")
        _finite("pitch ramp rate", self.pitch_rate, "rad/s")
        _finite("ramp start", self.start, "s")
        for name, value in (
            ("roll ramp maximum", self.roll_max),
            ("pitch ramp maximum", self.pitch_max),
        ):
            check_angle(name, value)
            if value < 0.0:
                raise HarnessError(
                    f"platform {name} = {value:g} rad is negative; allowed: a magnitude "
                    f"0 ... {MAX_ANGLE_DEG:g}°"
                )

    @classmethod
    def from_degrees(
        cls,
        roll_rate_deg_s: float = 0.0,
        roll_max_deg: float = MAX_ANGLE_DEG,
        pitch_rate_deg_s: float = 0.0,
        pitch_max_deg: float = MAX_ANGLE_DEG,
        start: float = 0.0,
    ) -> RampProfile:
        check_angle("roll ramp maximum roll_max_deg", roll_max_deg, "deg")
        check_angle("pitch ramp maximum pitch_max_deg", pitch_max_deg, "deg")
        return cls(
            roll_rate=math.radians(_finite("roll ramp rate", roll_rate_deg_s, "deg/s")),
            roll_max=math.radians(roll_max_deg),
            pitch_rate=math.radians(_finite("pitch ramp rate", pitch_rate_deg_s, "deg/s")),
            pitch_max=math.radians(pitch_max_deg),
            start=start,
        )

    @staticmethod
    def _axis(rate: float, limit: float, tau: float) -> tuple[float, float]:
        if tau <= 0.0 or rate == 0.0:
            return 0.0, 0.0
        angle = rate * tau
        if abs(angle) >= limit:
            return math.copysign(limit, rate), 0.0
        return angle, rate

    def at(self, t: float) -> tuple[float, float, float, float]:
        tau = t - self.start
        roll, droll = self._axis(self.roll_rate, self.roll_max, tau)
        pitch, dpitch = self._axis(self.pitch_rate, self.pitch_max, tau)
        return roll, pitch, droll, dpitch


class CsvProfile(Profile):
    """Tabulated profile (columns ``time_s, roll_deg, pitch_deg``), PCHIP-interpolated."""

    def __init__(
        self, time_s: np.ndarray, roll_deg: np.ndarray, pitch_deg: np.ndarray, source: str = "table"
    ) -> None:
        from scipy.interpolate import PchipInterpolator

        t = np.asarray(time_s, dtype=float)
        if t.size < 2:
            raise HarnessError(
                f"platform profile {source} has {t.size} row(s); at least 2 are needed"
            )
        for i in range(1, t.size):
            if not t[i] > t[i - 1]:
                raise HarnessError(
                    f"platform profile {source}: time_s is not increasing at data row {i + 1} "
                    f"({t[i]:g} after {t[i - 1]:g}); time_s must increase strictly"
                )
        for name, column in (("roll_deg", roll_deg), ("pitch_deg", pitch_deg)):
            for i, value in enumerate(np.asarray(column, dtype=float)):
                check_angle(f"profile {source} {name} at data row {i + 1}", value, "deg")
        self.source = source
        self.t0, self.t1 = float(t[0]), float(t[-1])
        values = np.radians(np.column_stack([roll_deg, pitch_deg]).astype(float))
        self._f = PchipInterpolator(t, values, axis=0, extrapolate=False)
        self._df = self._f.derivative()
        self._first = values[0]
        self._last = values[-1]

    @classmethod
    def from_file(cls, path: str | Path) -> CsvProfile:
        """Read a CSV file (header row with the three column names, any column order)."""
        p = Path(path)
        name = p.name
        try:
            with p.open(newline="") as fh:
                reader = csv.DictReader(fh)
                header = [h.strip() for h in (reader.fieldnames or [])]
                missing = [c for c in CSV_COLUMNS if c not in header]
                if missing:
                    raise HarnessError(
                        f"platform profile {name} lacks column(s) {', '.join(missing)}; "
                        f"required columns: {', '.join(CSV_COLUMNS)}"
                    )
                reader.fieldnames = header
                rows = list(reader)
        except OSError as exc:
            raise HarnessError(f"cannot read platform profile {str(p)!r}: {exc.strerror}") from None
        except UnicodeDecodeError as exc:
            raise HarnessError(
                f"platform profile {str(p)!r} is not UTF-8 text (byte {exc.start}); "
                f"give a CSV file with the columns {', '.join(CSV_COLUMNS)}"
            ) from None
        except csv.Error as exc:
            raise HarnessError(f"platform profile {str(p)!r} is not a CSV file: {exc}") from None
        columns: dict[str, list[float]] = {c: [] for c in CSV_COLUMNS}
        for i, row in enumerate(rows):
            for c in CSV_COLUMNS:
                cell = (row.get(c) or "").strip()
                try:
                    value = float(cell)
                except ValueError:
                    raise HarnessError(
                        f"platform profile {name}: cell {c} at data row {i + 1} = {cell!r} is "
                        "not a number"
                    ) from None
                if not math.isfinite(value):
                    raise HarnessError(
                        f"platform profile {name}: cell {c} at data row {i + 1} = {cell!r} is "
                        "not a finite number"
                    )
                columns[c].append(value)
        return cls(
            np.array(columns["time_s"]),
            np.array(columns["roll_deg"]),
            np.array(columns["pitch_deg"]),
            source=name,
        )

    def at(self, t: float) -> tuple[float, float, float, float]:
        if t <= self.t0:
            return float(self._first[0]), float(self._first[1]), 0.0, 0.0
        if t >= self.t1:
            return float(self._last[0]), float(self._last[1]), 0.0, 0.0
        angle = self._f(t)
        rate = self._df(t)
        return float(angle[0]), float(angle[1]), float(rate[0]), float(rate[1])

"""The platform component (``fmu_specs/platform.xml``): roll and pitch angle and rate.

Default profile: the sinusoid of the study, set through the parameter ports ``fx``, ``fy``
(Hz), ``mx_rad``, ``my_rad``, ``phase_x``, ``phase_y`` (rad), or through the constructor::

    PlatformComponent(fx=0.0333, fy=0.0333, mx_deg=5, my_deg=5)   # degrees, named so
    PlatformComponent(fx=0.0333, mx_rad=0.0873)                   # radians (port names)
    PlatformComponent.ramp(pitch_rate_deg_s=0.25, pitch_max_deg=20)
    PlatformComponent.from_csv("profile.csv")                     # time_s, roll_deg, pitch_deg

After ``exit_initialization`` the outputs hold the profile at the start time; after
``do_step(t, h)`` they hold it at ``t + h`` (the plant takes them as the commanded pose at
the end of its own step). Bad values raise :class:`HarnessError` naming the value.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import ClassVar

from harness.common.errors import HarnessError
from harness.cosim.component import Component, Port, PortInfo, Status
from harness.cosim.spec import ports_from_spec
from harness.robot.profiles import (
    CsvProfile,
    Profile,
    RampProfile,
    SinusoidProfile,
    check_sinusoid_keyword,
)

SINUSOID_PARAMETERS: tuple[PortInfo, ...] = (
    Port("fx", "parameter", unit="Hz", description="roll frequency"),
    Port("fy", "parameter", unit="Hz", description="pitch frequency"),
    Port("mx_rad", "parameter", unit="rad", description="roll magnitude"),
    Port("my_rad", "parameter", unit="rad", description="pitch magnitude"),
    Port("phase_x", "parameter", unit="rad", description="roll phase"),
    Port("phase_y", "parameter", unit="rad", description="pitch phase"),
)
_DEGREE_KWARGS = {
    "mx_deg": "mx_rad",
    "my_deg": "my_rad",
    "phase_x_deg": "phase_x",
    "phase_y_deg": "phase_y",
}


class PlatformComponent(Component):
    """Roll-pitch platform motion from a :class:`~harness.robot.profiles.Profile`."""

    kind: ClassVar[str] = "platform"
    direct_feedthrough: ClassVar[bool] = False  # no inputs at all
    description: ClassVar[str] = "platform motion: roll and pitch angle and rate"
    ports = (*ports_from_spec("platform"), *SINUSOID_PARAMETERS)

    def __init__(
        self, name: str = "platform", profile: Profile | None = None, **sinusoid: float
    ) -> None:
        """``profile``: a ramp or table profile; without it the sinusoid of the parameter
        ports, whose start values the keywords set (``fx``, ``fy`` in Hz; ``mx_rad``,
        ``my_rad``, ``phase_x``, ``phase_y`` in rad, or ``mx_deg``, ... in degrees)."""
        super().__init__(name)
        if profile is not None and sinusoid:
            raise HarnessError(
                "platform: give either a profile or sinusoid parameters "
                f"({', '.join(sorted(sinusoid))}), not both"
            )
        for key, value in sinusoid.items():
            port = _DEGREE_KWARGS.get(key, key)
            if port not in self.vr or self.port(port).causality.value != "parameter":
                known = ", ".join([p.name for p in SINUSOID_PARAMETERS] + list(_DEGREE_KWARGS))
                raise HarnessError(f"platform parameter {key!r} is unknown; known: {known}")
            x = check_sinusoid_keyword(key, value)
            self.set_value(port, math.radians(x) if key in _DEGREE_KWARGS else x)
        self._profile_given = profile
        self.profile: Profile = profile if profile is not None else self._sinusoid()
        self._start_values = list(self.values)
        self._out = [self.vr[n] for n in ("roll", "pitch", "roll_rate", "pitch_rate")]

    # ---- factories ---------------------------------------------------------------------------
    @classmethod
    def sinusoid(
        cls,
        fx: float = 0.0,
        fy: float = 0.0,
        mx_deg: float = 0.0,
        my_deg: float = 0.0,
        phase_x_deg: float = 0.0,
        phase_y_deg: float = 0.0,
        name: str = "platform",
    ) -> PlatformComponent:
        return cls(
            name,
            fx=fx,
            fy=fy,
            mx_deg=mx_deg,
            my_deg=my_deg,
            phase_x_deg=phase_x_deg,
            phase_y_deg=phase_y_deg,
        )

    @classmethod
    def ramp(
        cls,
        roll_rate_deg_s: float = 0.0,
        roll_max_deg: float = 60.0,
        pitch_rate_deg_s: float = 0.0,
        pitch_max_deg: float = 60.0,
        start: float = 0.0,
        name: str = "platform",
    ) -> PlatformComponent:
        profile = RampProfile.from_degrees(
            roll_rate_deg_s, roll_max_deg, pitch_rate_deg_s, pitch_max_deg, start
        )
        return cls(name, profile=profile)

    @classmethod
    def from_csv(cls, path: str | Path, name: str = "platform") -> PlatformComponent:
        return cls(name, profile=CsvProfile.from_file(path))

    # ---- life cycle --------------------------------------------------------------------------
    def _sinusoid(self) -> SinusoidProfile:
        g = self.get_value
        return SinusoidProfile(
            fx=g("fx"),
            fy=g("fy"),
            mx_rad=g("mx_rad"),
            my_rad=g("my_rad"),
            phase_x=g("phase_x"),
            phase_y=g("phase_y"),
        )

    def exit_initialization(self) -> None:
        if self._profile_given is None:
            self.profile = self._sinusoid()  # parameters are final now; validate them
        self.time = self.start_time
        self._write(self.start_time)

    def do_step(self, t: float, h: float) -> Status:
        self._write(t + h)
        self.time = t + h
        return Status.OK

    def reset(self) -> None:
        super().reset()
        self.values = list(self._start_values)

    def _write(self, t: float) -> None:
        values = self.values
        for r, x in zip(self._out, self.profile.at(t), strict=True):
            values[r] = x

    def at(self, t: float) -> tuple[float, float, float, float]:
        """The profile at ``t``: (roll, pitch, roll_rate, pitch_rate)."""
        return self.profile.at(t)

    @property
    def profile_end(self) -> float | None:
        """Last time of a tabulated profile (the platform holds still after it), else None."""
        return self.profile.t1 if isinstance(self.profile, CsvProfile) else None

"""Drive a plant component through the component protocol with a platform profile.

Shared by the plant tests; deliberately independent of harness.cosim.master, so that the plant is
tested on its own: the platform pose of step [t, t+h] is the profile at t+h, the joint
targets are held at the standing posture unless given.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from harness.cosim.component import Status
from harness.cosim.lifecycle import start_component
from harness.robot.plant import PlantComponent
from harness.robot.profiles import Profile


def smoothstep(s: float) -> tuple[float, float]:
    """3s² − 2s³ on [0, 1] and its derivative: no jerk at either end of a ramp."""
    s = min(max(s, 0.0), 1.0)
    return s * s * (3.0 - 2.0 * s), 6.0 * s * (1.0 - s)


class TiltRamp(Profile):
    """The platform ramped smoothly from level to (roll, pitch) over ``duration``, then held."""

    def __init__(self, roll: float, pitch: float, duration: float) -> None:
        self.roll, self.pitch, self.duration = roll, pitch, duration

    def at(self, t: float) -> tuple[float, float, float, float]:
        f, df = smoothstep(t / self.duration)
        rate = df / self.duration
        return self.roll * f, self.pitch * f, self.roll * rate, self.pitch * rate


class Held(Profile):
    """The platform held at a fixed pose."""

    def __init__(self, roll: float, pitch: float) -> None:
        self.pose = (roll, pitch, 0.0, 0.0)

    def at(self, t: float) -> tuple[float, float, float, float]:
        return self.pose


PLATFORM_INPUTS = ("platform_roll", "platform_pitch", "platform_roll_rate", "platform_pitch_rate")


@dataclass
class Run:
    """Recorded outputs, one row per communication point (after each step)."""

    time: np.ndarray
    values: dict[str, np.ndarray]
    status: Status
    steps: int
    message: str = ""
    fall_time: float | None = None
    extra: dict = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.values[name]


def start(plant: PlantComponent, profile: Profile, t0: float = 0.0) -> None:
    """setup_experiment .. exit_initialization with the platform at ``profile(t0)``."""
    pose = dict(zip(PLATFORM_INPUTS, profile.at(t0), strict=True))
    start_component(plant, t0, values=pose, instantiate=False)


def drive(
    plant: PlantComponent,
    profile: Profile,
    duration: float,
    h: float = 0.01,
    record: Sequence[str] = ("cop_x", "cop_y"),
    stop_at_fall: bool = True,
    targets: Callable[[float], dict[str, float]] | None = None,
    started: bool = False,
) -> Run:
    """Run ``duration`` seconds; stop at the first fall if ``stop_at_fall``."""
    if not started:
        start(plant, profile)
    vr_in = [plant.vr[n] for n in PLATFORM_INPUTS]
    vr_rec = [plant.vr[n] for n in record]
    times, rows = [], []
    status = Status.OK
    fall_time = None
    n = round(duration / h)
    t = plant.time
    for _ in range(n):
        plant.set(vr_in, profile.at(t + h))
        if targets is not None:
            for joint, value in targets(t).items():
                plant.set_value(f"target_{joint}", value)
        status = plant.do_step(t, h)
        if status is not Status.OK:
            break
        t = plant.time
        times.append(t)
        rows.append(plant.get(vr_rec))
        if plant.get_value("fallen") and fall_time is None:
            fall_time = t
            if stop_at_fall:
                break
    data = np.array(rows, dtype=float).reshape(len(rows), len(record))
    return Run(
        time=np.array(times),
        values={name: data[:, i] for i, name in enumerate(record)},
        status=status,
        steps=len(times),
        message=plant.message,
        fall_time=fall_time,
    )

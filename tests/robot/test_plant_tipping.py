"""Quasi-static tipping with the joints held at the standing posture.

A slow platform ramp tilts the standing robot until its COM passes over the support edge. The
rigid-body prediction is atan(d/h), d the horizontal distance from the COM to that edge (the
FSR contact points' hull) and h the COM height above the sole, both from the model's geometry
at rest (:func:`harness.robot.geometry.tipping_angles`). The model is not rigid (servo and
contact compliance) and the platform keeps moving while the robot goes over, hence 1.5°.
Two measured angles per direction: lift-off (the unloading contacts carry < 0.5 N, 1 % of the
weight) and the fall event of the plant (a sole rotated by more than its tilt limit).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from plant_driver import drive

from harness.cosim.component import Status
from harness.robot.geometry import tipping_angles
from harness.robot.nao import FSRS
from harness.robot.plant import LEFT_FOOT_TIPPED, RIGHT_FOOT_TIPPED, PlantComponent
from harness.robot.profiles import RampProfile

RATE = math.radians(0.3)  # rad/s; slow enough to be quasi-static (0.05° of lag per 0.17 s)
TOLERANCE_DEG = 1.5

# direction -> (axis, sign, contacts that unload as the robot tips)
DIRECTIONS = {
    "pitch+": ("pitch", 1.0, [n for n in FSRS if n[1] == "R"]),  # tips forward: heels lift
    "pitch-": ("pitch", -1.0, [n for n in FSRS if n[1] == "F"]),  # tips backward: toes lift
    # roll+ raises the left side: the robot tips right, the left foot and the right foot's
    # inner (left) contacts unload; roll- mirrored
    "roll+": ("roll", 1.0, [n for n in FSRS if n[0] == "L" or n[2] == "L"]),
    "roll-": ("roll", -1.0, [n for n in FSRS if n[0] == "R" or n[2] == "R"]),
}


@pytest.fixture(scope="module")
def plant():
    p = PlantComponent()
    p.instantiate()
    yield p
    p.terminate()


@pytest.mark.slow
@pytest.mark.parametrize("direction", list(DIRECTIONS))
def test_tips_at_the_static_angle(plant, direction) -> None:
    axis, sign, unloading = DIRECTIONS[direction]
    predicted = math.degrees(tipping_angles()[direction])
    limit = math.radians(predicted + 6.0)
    profile = RampProfile(
        roll_rate=sign * RATE if axis == "roll" else 0.0,
        pitch_rate=sign * RATE if axis == "pitch" else 0.0,
        roll_max=limit,
        pitch_max=limit,
    )
    plant.reset()
    angle_port = f"platform_body_{axis}"
    rec = (angle_port, *(f"fsr_{n}" for n in unloading))
    duration = math.radians(predicted + 5.0) / RATE
    run = drive(plant, profile, duration, record=rec)
    assert run.status is Status.OK, run.message
    assert run.fall_time is not None, f"no fall up to {math.degrees(limit):.1f}°"
    angle = np.degrees(np.abs(run[angle_port]))
    load = sum(run[f"fsr_{n}"] for n in unloading)
    lift = int(np.argmax(load < 0.5))
    assert load[lift] < 0.5
    lift_angle, fall_angle = angle[lift], angle[-1]
    print(
        f"{direction}: predicted {predicted:.2f}°, lift-off {lift_angle:.2f}°, "
        f"fall {fall_angle:.2f}°"
    )
    assert abs(lift_angle - predicted) < TOLERANCE_DEG
    assert abs(fall_angle - predicted) < TOLERANCE_DEG
    assert lift_angle <= fall_angle
    assert plant.get_value("fall_cause") in (LEFT_FOOT_TIPPED, RIGHT_FOOT_TIPPED)

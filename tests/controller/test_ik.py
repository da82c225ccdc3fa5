"""The parallelogram IK family (controller.ik, ``ik = 0``, the default) in the plant: soles
flat, pelvis level, limits kept; the accumulating, braking offset of every family.

For offsets on a grid over the whole of OFFSET_LIMITS (corners included), the plant is driven
from the standing posture to the IK posture and held there until at rest. Large pitch
offsets lean the legs far enough to put the COM beyond the heels or toes of a level platform,
so each posture is held on the platform tilt that brings its COM back over the standing CoP
(the tilt a balance controller would be compensating; level for the zero offset), computed
from the URDF geometry alone; offset and tilt ramp in together. What is checked comes from
the plant's own observations (sole and trunk orientation against the platform, contact
forces) and from forward kinematics of the measured joint angles.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import pytest
from plant_driver import TiltRamp, drive, smoothstep

from controller.ik import (
    ACTIONS,
    BRAKE_TIME,
    LIMITS,
    OFFSET_LIMITS,
    AnkleOffset,
    IKFamily,
    clip_offset,
    ik_targets,
    offset_limits,
)
from harness.robot.geometry import build_geometry, standing_geometry
from harness.robot.nao import JOINTS, STANDING_POSTURE, joint_limits
from harness.robot.plant import PlantComponent
from harness.robot.urdf import load_urdf

FLAT = math.radians(1.0)  # the tolerance of "flat" and "level"
RAMP = 3.0  # s, offset and tilt ramp in together
HOLD = 2.0  # s, then held until at rest
GRID = [
    (float(p), float(r))
    for p in np.linspace(*OFFSET_LIMITS[0], 5)
    for r in np.linspace(*OFFSET_LIMITS[1], 3)
]


def balancing_tilt(o_p: float, o_r: float) -> tuple[float, float, np.ndarray]:
    """Platform (roll, pitch) under which the COM of the IK posture is over the standing CoP,
    and that CoP (platform frame). With R = Rx(roll) Ry(pitch) the static CoP is
    (x + z tan(pitch), y − z tan(roll) / cos(pitch)) for a COM at (x, y, z)."""
    x, y, z = build_geometry(ik_targets(o_p, o_r)).com
    goal = standing_geometry().com[:2]
    pitch = math.atan((goal[0] - x) / z)
    roll = math.atan((y - goal[1]) * math.cos(pitch) / z)
    return roll, pitch, goal


def rotation_angle(R: np.ndarray) -> float:
    return math.acos(max(-1.0, min(1.0, (float(np.trace(R)) - 1.0) / 2.0)))


@pytest.fixture(scope="module")
def plant() -> Iterator[PlantComponent]:
    p = PlantComponent()
    p.instantiate()
    yield p
    p.terminate()


def test_offset_limits_are_the_joint_limits() -> None:
    urdf = load_urdf()
    for o_p in np.linspace(OFFSET_LIMITS[0, 0] - 0.5, OFFSET_LIMITS[0, 1] + 0.5, 23):
        for o_r in np.linspace(OFFSET_LIMITS[1, 0] - 0.5, OFFSET_LIMITS[1, 1] + 0.5, 13):
            targets = ik_targets(o_p, o_r)
            p, r = clip_offset(o_p, o_r)
            for side in "LR":
                # both legs alike: the parallelogram and the trunk orientation hold exactly,
                # also for an offset beyond the limits (clipped as a whole, not per joint)
                assert targets[f"{side}AnklePitch"] == pytest.approx(
                    STANDING_POSTURE[f"{side}AnklePitch"] + p, abs=1e-12
                )
                assert targets[f"{side}AnkleRoll"] == pytest.approx(r, abs=1e-12)
                assert targets[f"{side}HipRoll"] == pytest.approx(-r, abs=1e-12)
                pitch_sum = sum(
                    targets[f"{side}{j}"] for j in ("HipPitch", "KneePitch", "AnklePitch")
                )
                assert pitch_sum == pytest.approx(0.0, abs=1e-12)
                assert targets[f"{side}KneePitch"] == STANDING_POSTURE[f"{side}KneePitch"]
            for joint, value in targets.items():
                lo, hi = joint_limits(joint)
                assert lo <= value <= hi, joint
                assert urdf.joint(joint).lower <= value <= urdf.joint(joint).upper, joint
    # The limits are tight: at each edge of OFFSET_LIMITS some joint is at its limit.
    for axis in (0, 1):
        for edge in (0, 1):
            o = [0.0, 0.0]
            o[axis] = float(OFFSET_LIMITS[axis, edge])
            targets = ik_targets(*o)
            gaps = [
                min(abs(targets[j] - lo), abs(targets[j] - hi)) for j, (lo, hi) in LIMITS.items()
            ]
            assert min(gaps) < 1e-12, (axis, edge)


def test_actions_accumulate_into_the_offset() -> None:
    offset = AnkleOffset()
    rng = np.random.default_rng(5)
    total = np.zeros(2)
    for index in rng.integers(len(ACTIONS), size=500):
        total = np.clip(total + ACTIONS[index], OFFSET_LIMITS[:, 0], OFFSET_LIMITS[:, 1])
        np.testing.assert_array_equal(offset.apply(*ACTIONS[index]), total)
    offset.reset()
    np.testing.assert_array_equal(offset.value, [0.0, 0.0])


@pytest.mark.parametrize("family", list(IKFamily))
def test_the_offset_brakes_before_a_limit_instead_of_stopping_in_one_step(family) -> None:
    offset = AnkleOffset(family)
    h, rate = 0.01, 1.0
    values = []
    for _ in range(200):
        values.append(offset.advance(np.array([0.0, rate * h]), h)[1])
    v = np.diff(np.array(values)) / h
    hi = offset_limits(family)[1, 1]
    assert values[-1] == pytest.approx(hi, abs=1e-3)
    assert values[-1] <= hi
    # the rate never drops by more than h/BRAKE_TIME of itself in one step: no stop
    assert np.all(np.diff(v) >= -rate * h / BRAKE_TIME - 1e-12)
    assert v[0] == pytest.approx(rate)


@pytest.mark.parametrize(("o_p", "o_r"), GRID, ids=[f"p{p:+.2f}_r{r:+.2f}" for p, r in GRID])
def test_ik_posture_keeps_soles_flat_and_pelvis_level(plant, o_p, o_r) -> None:
    roll, pitch, cop_goal = balancing_tilt(o_p, o_r)
    goal = ik_targets(o_p, o_r)
    plant.reset()

    def targets(t: float) -> dict[str, float]:
        f = smoothstep(t / RAMP)[0]
        return ik_targets(o_p * f, o_r * f)

    rates = tuple(f"qd_{j}" for j in JOINTS)
    run = drive(plant, TiltRamp(roll, pitch, RAMP), RAMP + HOLD, record=rates, targets=targets)
    assert run.steps == round((RAMP + HOLD) / 0.01), run.message
    assert run.fall_time is None
    obs = plant.observation
    assert obs is not None
    # at rest
    assert max(abs(run[name][-1]) for name in rates) < 1e-3
    # every FSR point carries load: both soles are down on the platform
    assert obs.fsr.min() > 0.5, obs.fsr
    # soles flat on the platform and the pelvis (rigid with the trunk) level with it
    assert max(obs.foot_tilt) < FLAT, np.degrees(obs.foot_tilt)
    assert obs.trunk_tilt < FLAT, math.degrees(obs.trunk_tilt)
    # forward kinematics of the measured angles: each sole parallel to the pelvis
    measured = dict(zip(JOINTS, obs.q.tolist(), strict=True))
    poses = load_urdf().forward_kinematics("torso", measured)
    for sole in ("l_sole", "r_sole"):
        assert rotation_angle(poses[sole][0]) < FLAT, sole
    # the servos reached the posture; the targets and the posture are within the limits
    for joint in JOINTS:
        lo, hi = LIMITS[joint]
        assert lo <= goal[joint] <= hi, joint
        assert measured[joint] == pytest.approx(goal[joint], abs=0.01), joint
        assert lo - 0.01 <= measured[joint] <= hi + 0.01, joint
    # and the COM is where the geometry puts it: the CoP sits at the standing CoP
    np.testing.assert_allclose(obs.cop, cop_goal, atol=2e-3)


def test_hip_roll_held_at_zero_as_in_eq1_tilts_the_soles(plant) -> None:
    # Why the IK deviates from Eq. 1: with the hip roll fixed (Eq. 1) the ankles' roll
    # cannot lean the legs in the closed loop, so the whole robot rolls onto the soles'
    # edges instead (both soles tilt by about the ankle roll).
    roll = 0.1
    goal = dict(STANDING_POSTURE, LAnkleRoll=roll, RAnkleRoll=roll)
    plant.reset()

    def targets(t: float) -> dict[str, float]:
        f = smoothstep(t / 1.0)[0]
        return {j: STANDING_POSTURE[j] + f * (goal[j] - STANDING_POSTURE[j]) for j in JOINTS}

    drive(plant, TiltRamp(0.0, 0.0, 1.0), 2.0, targets=targets, stop_at_fall=False)
    obs = plant.observation
    assert obs is not None
    assert min(obs.foot_tilt) > 0.5 * roll
    # while the IK's parallelogram with the same ankle roll keeps them flat
    plant.reset()
    drive(
        plant,
        TiltRamp(0.0, 0.0, 1.0),
        2.0,
        targets=lambda t: ik_targets(0.0, roll * smoothstep(t)[0]),
    )
    obs = plant.observation
    assert obs is not None
    assert max(obs.foot_tilt) < FLAT

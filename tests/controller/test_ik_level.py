"""The level-pelvis IK family (controller.ik_level, ``ik = 1``): closure of the double-support
loop, limits, continuity, and in the plant: the robot stands on steep platforms at the IK of
their angle.

Geometry is checked on the posture by forward kinematics of the URDF (both soles in one
plane at their standing places, the pelvis upright for the compensated tilt); the targets
are the posture plus the servo feedforward, within the limits; the plant test ramps the
platform and the IK of its angle together, holds 5 s, and reads the soles, the pelvis and
the contact forces from the plant's own state.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import pytest
from plant_driver import TiltRamp, drive, smoothstep

from controller.ik import LIMITS, IKFamily
from controller.ik import ik_targets as any_ik_targets
from controller.ik_level import (
    LEG,
    OFFSET_LIMITS,
    correction,
    exact_correction,
    level_posture,
    link_poses,
)
from controller.ik_servo import SERVO_STIFFNESS, feedforward, static_loads
from harness.robot.geometry import ARMS_DOWN
from harness.robot.initial import platform_rotation
from harness.robot.model import PlantSettings
from harness.robot.nao import JOINTS, STANDING_POSTURE
from harness.robot.plant import PlantComponent
from harness.robot.urdf import load_urdf

URDF = load_urdf()


def ik_targets(o_p: float, o_r: float) -> dict[str, float]:
    return any_ik_targets(o_p, o_r, IKFamily.LEVEL)


def posture(o_p: float, o_r: float) -> dict[str, float]:
    """The geometric posture of an offset: the targets less the servo feedforward, what the
    loaded servos stand at."""
    return level_posture(o_p, o_r)


# offsets over the whole box, corners and the corrected corner regions included
GRID = [
    (float(p), float(r))
    for p in np.linspace(*OFFSET_LIMITS[0], 9)
    for r in np.linspace(*OFFSET_LIMITS[1], 9)
]


def sole_poses(targets: dict[str, float]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    poses = URDF.forward_kinematics("torso", {**ARMS_DOWN, **targets})
    return {side: poses[f"{side.lower()}_sole"] for side in "LR"}


def torso_in_platform(targets: dict[str, float]) -> tuple[np.ndarray, np.ndarray]:
    """Torso pose in the platform frame, from the left sole placed flat where it stands."""
    return link_poses(targets)["torso"]


def angle_between(R: np.ndarray) -> float:
    """Rotation angle of R (rad), from ‖R − I‖ = 2√2·sin(θ/2): exact near zero, where the
    trace formula's arccos loses half the digits."""
    return 2.0 * math.asin(min(1.0, float(np.linalg.norm(R - np.eye(3))) / (2.0 * math.sqrt(2.0))))


def test_zero_offset_is_the_standing_posture() -> None:
    assert ik_targets(0.0, 0.0) == STANDING_POSTURE
    assert posture(0.0, 0.0) == STANDING_POSTURE
    # and the solver itself reproduces it: a tiny offset is next to it
    tiny = ik_targets(1e-9, -1e-9)
    assert max(abs(tiny[j] - STANDING_POSTURE[j]) for j in JOINTS) < 1e-7


@pytest.mark.parametrize(("o_p", "o_r"), GRID)
def test_the_loop_closes_with_both_soles_flat_where_they_stand(o_p: float, o_r: float) -> None:
    targets = ik_targets(o_p, o_r)
    soles = sole_poses(posture(o_p, o_r))
    standing = sole_poses(STANDING_POSTURE)
    # both soles in the same orientation relative to the pelvis (flat on one platform) ...
    assert angle_between(soles["L"][0].T @ soles["R"][0]) < 1e-9
    # ... and at their standing distance, in their own frame (no foot slides)
    gap = soles["L"][0].T @ (soles["R"][1] - soles["L"][1])
    gap0 = standing["L"][0].T @ (standing["R"][1] - standing["L"][1])
    np.testing.assert_allclose(gap, gap0, atol=1e-9)
    # the targets (posture plus feedforward) and the posture both within the limits
    for joint, (lo, hi) in LIMITS.items():
        assert lo <= targets[joint] <= hi, joint
        assert lo <= posture(o_p, o_r)[joint] <= hi, joint


@pytest.mark.parametrize(
    ("pitch_deg", "roll_deg"),
    [(0, 10), (0, -25), (20, 0), (-30, 0), (38, 0), (15, 20), (30, 30), (25, -30)],
)
def test_the_ik_of_a_tilt_keeps_the_pelvis_upright_and_the_upper_body_above_the_standing_cop(
    pitch_deg: float, roll_deg: float
) -> None:
    o_p, o_r = math.radians(pitch_deg), math.radians(roll_deg)
    assert correction(o_p, o_r) == (1.0, 0.0)  # no limit in the way here
    R, p = torso_in_platform(posture(o_p, o_r))
    world = platform_rotation(o_r, o_p) @ R
    # the pelvis (rigid with the torso) is upright in the world: level in roll and pitch
    assert abs(world[2, 2] - 1.0) < 1e-12
    # the upper body's COM keeps its standing horizontal place over the standing COM's
    # projection (the pivot): upright, turned about that point, lowered straight down
    com = platform_rotation(o_r, o_p) @ (p + R @ LEG.upper_com - LEG.pivot)
    standing = LEG.torso + LEG.upper_com - LEG.pivot
    # Only the closure moves it: along the legs' plane normal, which is sideways for one
    # axis; tilted on both axes that normal (and the turned torso) has a forward part too.
    if roll_deg == 0:
        np.testing.assert_allclose(com[:2], standing[:2], atol=1e-9)
    elif pitch_deg == 0:
        assert abs(com[0] - standing[0]) < 1e-9
    else:
        assert abs(com[0] - standing[0]) < 0.015


def test_the_targets_are_the_posture_plus_a_feedforward_the_servos_carry() -> None:
    # the feedforward assumes the plant's own servo gain
    assert PlantSettings().servo_stiffness == SERVO_STIFFNESS
    urdf_effort = {j: URDF.joint(j).effort for j in JOINTS}
    standing = static_loads(np.array([[STANDING_POSTURE[j] for j in JOINTS]]), *np.zeros((2, 1)))
    for o_p, o_r in GRID:
        targets, angles = ik_targets(o_p, o_r), posture(o_p, o_r)
        ff = dict(zip(JOINTS, feedforward(o_p, o_r), strict=True))
        for joint, (lo, hi) in LIMITS.items():
            expected = min(max(angles[joint] + ff[joint], lo), hi)
            assert abs(targets[joint] - expected) < 1e-12, joint
        # the load it stands for is within every servo's torque limit (no saturated servo)
        loads = standing[0] - SERVO_STIFFNESS * np.array([ff[j] for j in JOINTS])
        for k, joint in enumerate(JOINTS):
            assert abs(loads[k]) < urdf_effort[joint], joint


def test_the_correction_is_exact_on_its_grid_and_continuous_between() -> None:
    step = math.radians(1.0)
    rng = np.random.default_rng(3)
    # at grid points the interpolated correction is the exact one
    i = rng.integers(-40, 40, size=20)
    j = rng.integers(-40, 40, size=20)
    exact = exact_correction(i * step, j * step)
    for k in range(20):
        np.testing.assert_allclose(correction(i[k] * step, j[k] * step), (exact[0][k], exact[1][k]))
    # Lipschitz along paths through the corrected corners: no jump in any joint target
    for start, end in [((-0.2, 0.2), (-0.75, 0.7)), ((-0.2, -0.2), (-0.7, -0.72))]:
        path = np.linspace(start, end, 2000)
        targets = np.array([list(ik_targets(*o).values()) for o in path])
        jumps = np.abs(np.diff(targets, axis=0)).max(axis=1)
        dist = np.linalg.norm(np.diff(path, axis=0), axis=1)
        assert (jumps / dist).max() < 20.0


def test_offsets_beyond_the_box_are_clipped_as_a_whole() -> None:
    for o_p, o_r in [(2.0, 0.0), (-2.0, 0.3), (0.1, 5.0), (-3.0, -3.0)]:
        p = min(max(o_p, OFFSET_LIMITS[0, 0]), OFFSET_LIMITS[0, 1])
        r = min(max(o_r, OFFSET_LIMITS[1, 0]), OFFSET_LIMITS[1, 1])
        assert ik_targets(o_p, o_r) == ik_targets(p, r)


# ---- in the plant ---------------------------------------------------------------------------
RAMP = 8.0  # s, platform and IK ramp in together
HOLD = 5.0  # s, then held
FLAT_SOLE = math.radians(0.5)
LEVEL_PELVIS = math.radians(1.0)


@pytest.fixture(scope="module")
def stand_on() -> Iterator:
    """Each case runs once on one plant; both tests below read its result."""
    plant = PlantComponent()
    plant.instantiate()
    seen: dict[tuple[float, float], dict] = {}

    def run(roll_deg: float, pitch_deg: float) -> dict:
        if (roll_deg, pitch_deg) not in seen:
            seen[roll_deg, pitch_deg] = _stand_on(plant, roll_deg, pitch_deg)
        return seen[roll_deg, pitch_deg]

    yield run
    plant.terminate()


def _stand_on(plant: PlantComponent, roll_deg: float, pitch_deg: float) -> dict:
    """Ramp the platform to (roll, pitch) with the IK of its angle, hold; what the plant shows."""
    roll, pitch = math.radians(roll_deg), math.radians(pitch_deg)
    plant.reset()

    def targets(t: float) -> dict[str, float]:
        f = smoothstep(t / RAMP)[0]
        return ik_targets(pitch * f, roll * f)

    run = drive(plant, TiltRamp(roll, pitch, RAMP), RAMP + HOLD, targets=targets)
    obs = plant.observation
    assert obs is not None
    # the pelvis's roll in the world, from the measured joints and the platform: the torso
    # relative to a sole (forward kinematics) times the sole's pose on the platform
    measured = dict(zip(JOINTS, obs.q.tolist(), strict=True))
    R_sole = sole_poses(measured)["L"][0]
    R_world = platform_rotation(obs.platform_roll, obs.platform_pitch) @ R_sole.T
    return {
        "fell": run.fall_time,
        "steps": run.steps,
        "sole_tilt": max(obs.foot_tilt),
        "pelvis_roll": abs(math.asin(float(R_world[2, 1]))),
        "load": obs.fsr.sum(),
    }


# The cases, all of them: each stands, with the pelvis level in roll.
STEEP = [(30, 0), (-30, 0), (32, 0), (-32, 0), (0, 38), (0, -38), (30, 30), (30, -30)]
STEEP += [(-30, 30), (-30, -30)]


@pytest.mark.slow
@pytest.mark.parametrize(("roll_deg", "pitch_deg"), STEEP)
def test_the_robot_stands_5_s_at_the_ik_of_a_steep_platform(stand_on, roll_deg, pitch_deg):
    r = stand_on(roll_deg, pitch_deg)
    assert r["fell"] is None and r["steps"] == round((RAMP + HOLD) / 0.01)
    assert r["pelvis_roll"] < LEVEL_PELVIS, math.degrees(r["pelvis_roll"])
    # both feet stay on the platform: the soles within 1° of it (see the next test for 0.5°)
    assert r["sole_tilt"] < math.radians(1.0), math.degrees(r["sole_tilt"])


# Soles flat within 0.5°, in every case. At 32° of roll and on both axes the COM projects
# 7-14 mm inside the downhill foot's outer edge: that foot carries the weight and the uphill
# one almost nothing, so without the servo feedforward the legs' unequal deflections tilted
# the soles 0.56-0.77°; with it they stand at the posture.
FLAT_CASES = STEEP


@pytest.mark.slow
@pytest.mark.parametrize(("roll_deg", "pitch_deg"), FLAT_CASES)
def test_the_soles_stay_flat_within_half_a_degree(stand_on, roll_deg, pitch_deg) -> None:
    r = stand_on(roll_deg, pitch_deg)
    assert r["sole_tilt"] < FLAT_SOLE, math.degrees(r["sole_tilt"])

"""Plant statics and protocol: weight, CoP and COM at rest, tilted platform, prescribed
platform motion, servo behaviour, reset and failure handling.

Reference values are analytic: the robot's mass from the URDF, g, the geometry of
a tilted plane; never the model's own earlier output.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from plant_driver import Held, drive, start

from harness.common.errors import HarnessError
from harness.cosim.component import Causality, Status
from harness.cosim.lifecycle import start_component
from harness.cosim.spec import check_ports
from harness.robot.exudyn_loader import exu
from harness.robot.geometry import G, standing_geometry
from harness.robot.nao import FSRS, JOINTS, STANDING_POSTURE, joint_limits
from harness.robot.plant import SOLVER_FAILURE, PlantComponent
from harness.robot.profiles import SinusoidProfile
from harness.robot.urdf import load_urdf

TOTAL_MASS = 5.3054  # kg, the sum of the URDF's link masses
WEIGHT = TOTAL_MASS * G
FSR_PORTS = tuple(f"fsr_{n}" for n in FSRS)
STILL = SinusoidProfile()


@pytest.fixture(scope="module")
def plant():
    p = PlantComponent()
    p.instantiate()
    yield p
    p.terminate()


@pytest.fixture
def fresh(plant):
    plant.reset()
    return plant


def test_urdf_mass_is_the_design_mass() -> None:
    urdf = load_urdf()
    total = sum(i.mass for i in urdf.links.values() if i is not None)
    assert total == pytest.approx(TOTAL_MASS, abs=1e-4)
    geo = standing_geometry()
    assert sum(b.mass for b in geo.bodies.values()) == pytest.approx(TOTAL_MASS, abs=1e-4)


def test_ports_match_the_spec(plant) -> None:
    check_ports(plant.name, {p.name: p for p in plant.port_list}, "plant")
    assert plant.direct_feedthrough is False
    params = set(plant.names(Causality.PARAMETER))
    assert {
        "step_size",
        "newton_tolerance",
        "contact_stiffness",
        "contact_damping",
        "fine",
    } <= params
    # an undriven plant holds the standing posture
    for j in JOINTS:
        assert plant.port(f"target_{j}").start == STANDING_POSTURE[j]


def test_standing_still_on_a_level_platform(fresh) -> None:
    rec = (
        "cop_x",
        "cop_y",
        "com_x",
        "com_y",
        "com_z",
        "feet_distance",
        "trunk_tilt",
        *FSR_PORTS,
        *(f"qd_{j}" for j in JOINTS),
        *(f"q_{j}" for j in JOINTS),
    )
    run = drive(fresh, STILL, 1.0, record=rec)
    assert run.status is Status.OK and run.fall_time is None
    total = sum(run[n] for n in FSR_PORTS)
    np.testing.assert_allclose(total, WEIGHT, rtol=0.005)  # every step of the second
    # statics: the CoP is the ground projection of the COM
    assert np.abs(run["cop_x"] - run["com_x"]).max() < 1e-3
    assert np.abs(run["cop_y"] - run["com_y"]).max() < 1e-3
    # at rest, at the standing posture (the servos deflect a little under the load)
    assert max(np.abs(run[f"qd_{j}"]).max() for j in JOINTS) < 1e-3
    for j in JOINTS:
        assert run[f"q_{j}"][-1] == pytest.approx(STANDING_POSTURE[j], abs=5e-3)
    # COM where the URDF puts it (upper body, arms down), 2 mm for the servo deflection
    com = standing_geometry().com
    assert run["com_x"][-1] == pytest.approx(com[0], abs=2e-3)
    assert run["com_y"][-1] == pytest.approx(com[1], abs=1e-4)
    assert run["com_z"][-1] == pytest.approx(com[2], abs=2e-3)
    assert run["feet_distance"][-1] == pytest.approx(0.100, abs=5e-4)  # hips 0.1 m apart
    assert run["trunk_tilt"][-1] < 5e-3


def _gravity_in_platform(roll: float, pitch: float) -> np.ndarray:
    """Unit gravity direction in the platform frame, R = Rx(roll) Ry(pitch)."""
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    R = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]]) @ np.array(
        [[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]]
    )
    return R.T @ np.array([0.0, 0.0, -1.0])


@pytest.mark.parametrize(
    ("roll_deg", "pitch_deg"), [(0.0, 10.0), (12.0, 0.0), (5.0, -5.0), (-8.0, 6.0)]
)
def test_normal_force_on_a_tilted_platform(fresh, roll_deg, pitch_deg) -> None:
    roll, pitch = math.radians(roll_deg), math.radians(pitch_deg)
    # start with the platform (and the robot on it) at the tilt, then let it settle
    rec = ("cop_x", "cop_y", "com_x", "com_y", "com_z", *FSR_PORTS)
    # 5 s: with contacts lifted (the (5°, -5°) case rests on six) the last 1 mm of the CoP
    # settles with a time constant of about 1 s
    run = drive(fresh, Held(roll, pitch), 5.0, record=rec)
    assert run.status is Status.OK and run.fall_time is None
    normal = sum(run[n][-1] for n in FSR_PORTS)
    # cos of the angle between the platform normal and gravity: n·z = cos(roll) cos(pitch)
    expected = WEIGHT * math.cos(roll) * math.cos(pitch)
    assert normal == pytest.approx(expected, rel=0.005)
    # statics: the CoP is where the line of gravity through the COM meets the platform
    g = _gravity_in_platform(roll, pitch)
    com = np.array([run["com_x"][-1], run["com_y"][-1], run["com_z"][-1]])
    cop = com[:2] + com[2] * g[:2] / (-g[2])
    assert run["cop_x"][-1] == pytest.approx(cop[0], abs=1e-3)
    assert run["cop_y"][-1] == pytest.approx(cop[1], abs=1e-3)


@pytest.mark.parametrize("fine", [False, True])
def test_platform_body_follows_its_profile(fine) -> None:
    plant = PlantComponent(fine=fine)
    plant.instantiate()
    profile = SinusoidProfile.from_degrees(fx=0.27, fy=0.0333, mx_deg=10.0, my_deg=5.0)
    run = drive(plant, profile, 4.0, record=("platform_body_roll", "platform_body_pitch"))
    assert run.status is Status.OK and run.fall_time is None
    expected = np.array([profile.at(t)[:2] for t in run.time])
    assert np.abs(run["platform_body_roll"] - expected[:, 0]).max() < 1e-6
    assert np.abs(run["platform_body_pitch"] - expected[:, 1]).max() < 1e-6
    plant.terminate()


def _crouch(depth: float) -> dict[str, float]:
    """Both legs alike: knee +depth, hip and ankle pitch share it (soles stay flat)."""
    goal = dict(STANDING_POSTURE)
    for side in "LR":
        goal[f"{side}KneePitch"] += depth
        goal[f"{side}HipPitch"] -= depth / 2
        goal[f"{side}AnklePitch"] -= depth / 2
    return goal


def test_servo_tracks_a_slow_target(fresh) -> None:
    goal = _crouch(0.3)

    def targets(t: float) -> dict[str, float]:
        s = min(t / 1.5, 1.0)
        return {j: STANDING_POSTURE[j] + s * (goal[j] - STANDING_POSTURE[j]) for j in JOINTS}

    rec = (*(f"q_{j}" for j in JOINTS), "com_z")
    run = drive(fresh, STILL, 2.5, record=rec, targets=targets)
    assert run.status is Status.OK and run.fall_time is None
    for j in JOINTS:
        assert run[f"q_{j}"][-1] == pytest.approx(goal[j], abs=0.01)
    assert run["com_z"][-1] < standing_geometry().com[2] - 0.003  # it crouched


def test_servo_reference_moves_at_no_more_than_the_speed_limit(fresh) -> None:
    goal = _crouch(0.3)  # a step: the servo references ramp at the joints' speed limits
    rec = (*(f"q_{j}" for j in JOINTS), *(f"qd_{j}" for j in JOINTS))
    run = drive(fresh, STILL, 0.04, record=rec, targets=lambda t: goal, stop_at_fall=False)
    assert run.status is Status.OK
    geo = standing_geometry()
    for j in JOINTS:
        assert np.abs(run[f"qd_{j}"]).max() < 1.05 * geo.joints[j].velocity
        moved = abs(run[f"q_{j}"][-1] - STANDING_POSTURE[j])
        assert moved < geo.joints[j].velocity * 0.04 + 0.005


def test_targets_beyond_the_joint_limits_are_clamped(fresh) -> None:
    lo, _ = joint_limits("LKneePitch")
    goal = dict(STANDING_POSTURE)
    goal["LKneePitch"] = lo - 0.5  # hyperextension request
    goal["RKneePitch"] = lo - 0.5
    run = drive(
        fresh,
        STILL,
        0.5,
        record=("q_LKneePitch", "q_RKneePitch"),
        targets=lambda t: goal,
        stop_at_fall=False,
    )
    assert run.status is Status.OK
    assert run["q_LKneePitch"].min() > lo - 0.02
    assert run["q_RKneePitch"].min() > lo - 0.02


def test_reset_returns_to_the_standing_state(fresh) -> None:
    outputs = fresh.names(Causality.OUTPUT)
    start(fresh, STILL)
    first = fresh.get([fresh.vr[n] for n in outputs])
    drive(fresh, SinusoidProfile.from_degrees(fx=0.27, mx_deg=4.0), 1.0, started=True)
    fresh.reset()
    start(fresh, STILL)
    again = fresh.get([fresh.vr[n] for n in outputs])
    assert again == first


def test_solver_failure_is_reported_not_raised() -> None:
    plant = PlantComponent()
    plant.instantiate()
    start(plant, STILL)
    plant.set_value("platform_roll", 1.0)  # 57° in one 10 ms step: beyond any physics
    plant.set_value("platform_pitch", -1.0)
    status = plant.do_step(0.0, 0.01)
    assert status is Status.ERROR
    assert "solver failure at t = 0 s" in plant.message
    assert plant.get_value("fallen") is True
    assert plant.get_value("fall_cause") == SOLVER_FAILURE
    assert plant.do_step(0.01, 0.01) is Status.ERROR  # stays failed until reset
    plant.reset()
    run = drive(plant, STILL, 0.2)
    assert run.status is Status.OK and run.fall_time is None
    plant.terminate()


def test_non_finite_input_is_an_error(fresh) -> None:
    start(fresh, STILL)
    fresh.set_value("target_LKneePitch", float("nan"))
    assert fresh.do_step(0.0, 0.01) is Status.ERROR
    assert "non-finite joint target" in fresh.message


def test_bad_parameters_are_refused() -> None:
    with pytest.raises(HarnessError, match=r"step_size = -0\.01 must be a positive number"):
        PlantComponent(step_size=-0.01).instantiate()
    with pytest.raises(HarnessError, match="plant parameter 'stepsize' is unknown"):
        PlantComponent(stepsize=0.01)


def test_a_changed_parameter_rebuilds_the_model() -> None:
    plant = PlantComponent()
    plant.instantiate()
    built = plant.handles
    plant.set_value("contact_stiffness", 2.0e5)
    start(plant, STILL)
    assert plant.handles is not built
    run = drive(plant, STILL, 0.5, record=FSR_PORTS, started=True)
    assert sum(run[n][-1] for n in FSR_PORTS) == pytest.approx(WEIGHT, rel=0.005)
    plant.terminate()


def test_communication_step_longer_than_the_solver_step() -> None:
    plant = PlantComponent()
    plant.instantiate()
    profile = SinusoidProfile.from_degrees(fx=0.27, mx_deg=5.0)
    run = drive(plant, profile, 1.0, h=0.025, record=("platform_body_roll",))
    assert run.status is Status.OK
    assert plant.loop.step_size == pytest.approx(0.025 / 3)
    expected = np.array([profile.at(t)[0] for t in run.time])
    assert np.abs(run["platform_body_roll"] - expected).max() < 1e-6
    plant.terminate()


def test_a_changed_communication_step_continues_the_run() -> None:
    plant = PlantComponent()
    plant.instantiate()
    profile = SinusoidProfile.from_degrees(fx=0.27, fy=0.27, mx_deg=5.0, my_deg=3.0)
    first = drive(plant, profile, 0.5, h=0.01, record=("cop_x", "platform_body_roll"))
    second = drive(
        plant, profile, 0.5, h=0.004, record=("cop_x", "platform_body_roll"), started=True
    )
    assert first.status is Status.OK and second.status is Status.OK
    assert plant.loop.step_size == pytest.approx(0.004)
    assert second.time[0] == pytest.approx(0.504)
    # no jump at the switch: the CoP moves about 0.3 mm per 10 ms here
    assert abs(second["cop_x"][0] - first["cop_x"][-1]) < 1e-3
    expected = np.array([profile.at(t)[0] for t in second.time])
    assert np.abs(second["platform_body_roll"] - expected).max() < 1e-6
    plant.terminate()


def test_pivot_below_the_surface(fresh) -> None:
    plant = PlantComponent(pivot_z=-0.1)
    plant.instantiate()
    roll, pitch = math.radians(4.0), math.radians(8.0)
    run = drive(plant, Held(roll, pitch), 2.5, record=FSR_PORTS)
    assert run.status is Status.OK and run.fall_time is None
    normal = sum(run[n][-1] for n in FSR_PORTS)
    assert normal == pytest.approx(WEIGHT * math.cos(roll) * math.cos(pitch), rel=0.005)
    # the platform frame's origin swings about the pivot 0.1 m below it
    mbs = plant.handles.mbs
    node = plant.handles.platform_node
    top = mbs.GetNodeOutput(node, exu.OutputVariableType.Position) + np.reshape(
        mbs.GetNodeOutput(node, exu.OutputVariableType.RotationMatrix), (3, 3)
    ) @ np.array([0.0, 0.0, 0.1])
    # R = Rx(roll) Ry(pitch): the origin is at pivot + 0.1 R e_z
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    expected = np.array([0.0, 0.0, -0.1]) + 0.1 * np.array([sp, -sr * cp, cr * cp])
    np.testing.assert_allclose(top, expected, atol=1e-9)
    plant.terminate()


def test_model_figure(tmp_path) -> None:
    from harness.robot.figure import draw

    out = tmp_path / "model.png"
    draw(path=out)
    assert out.stat().st_size > 10_000


def test_initial_state_moves_with_a_moving_platform() -> None:
    """Started on a tilted, rotating platform the robot is carried along as a rigid whole:
    every body at the rotated rest pose, with the platform's angular velocity."""
    roll, pitch, droll, dpitch = 0.1, -0.05, 0.3, -0.2
    platform = dict(
        platform_roll=roll, platform_pitch=pitch, platform_roll_rate=droll,
        platform_pitch_rate=dpitch,
    )  # fmt: skip
    plant = start_component(PlantComponent(pivot_z=-0.05), values=platform)
    mbs = plant.handles.mbs
    out = exu.OutputVariableType
    cr, sr = math.cos(roll), math.sin(roll)
    R = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]]) @ np.array(
        [[math.cos(pitch), 0, math.sin(pitch)], [0, 1, 0], [-math.sin(pitch), 0, math.cos(pitch)]]
    )
    w = np.array([droll, cr * dpitch, sr * dpitch])  # e_x droll + Rx(roll) e_y dpitch
    pivot = np.array([0.0, 0.0, -0.05])
    assert plant.get_value("platform_body_roll") == pytest.approx(roll, abs=1e-12)
    for name, node in plant.handles.body_nodes.items():
        p = np.asarray(mbs.GetNodeOutput(node, out.Position))
        v = np.asarray(mbs.GetNodeOutput(node, out.Velocity))
        omega = np.asarray(mbs.GetNodeOutput(node, out.AngularVelocity))
        A = np.reshape(mbs.GetNodeOutput(node, out.RotationMatrix), (3, 3))
        body = plant.geometry.bodies[name]
        # rest pose relative to the platform: the COM at rest (minus the contact compression)
        local = R.T @ (p - pivot) + pivot
        assert local[:2] == pytest.approx(body.com[:2], abs=2e-3), name
        np.testing.assert_allclose(R.T @ A, body.rotation, atol=2e-2)
        np.testing.assert_allclose(v, np.cross(w, p - pivot), atol=1e-12)
        np.testing.assert_allclose(omega, w, atol=1e-12)
    plant.terminate()


def test_parameters_that_cannot_stand_are_a_user_error() -> None:
    with pytest.raises(HarnessError, match=r"does not come to rest .*'servo_damping': 0\.3"):
        PlantComponent(servo_damping=0.3).instantiate()

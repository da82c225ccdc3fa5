"""The platform component and its profiles: values against closed forms, and bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from harness.common.errors import HarnessError
from harness.cosim.component import Status
from harness.cosim.lifecycle import start_component
from harness.cosim.spec import check_ports
from harness.robot.platform import PlatformComponent
from harness.robot.profiles import CsvProfile, RampProfile, SinusoidProfile


def _run(platform: PlatformComponent, h: float, n: int, t0: float = 0.0) -> np.ndarray:
    """Outputs (roll, pitch, roll_rate, pitch_rate) at t0, t0+h, ..., t0+n h."""
    start_component(platform, t0)
    out = [platform.get_value(x) for x in ("roll", "pitch", "roll_rate", "pitch_rate")]
    rows = [out]
    t = t0
    for _ in range(n):
        assert platform.do_step(t, h) is Status.OK
        t += h
        rows.append([platform.get_value(x) for x in ("roll", "pitch", "roll_rate", "pitch_rate")])
    return np.array(rows)


def test_ports_match_the_spec() -> None:
    p = PlatformComponent()
    check_ports(p.name, {q.name: q for q in p.port_list}, "platform")
    assert p.direct_feedthrough is False


def test_sinusoid_outputs_at_the_end_of_each_step() -> None:
    mx, fx, my, fy = math.radians(5.0), 0.0333, math.radians(7.0), 0.27
    p = PlatformComponent(mx_deg=5.0, fx=fx, my_deg=7.0, fy=fy, phase_y_deg=30.0)
    h, n = 0.01, 400
    rows = _run(p, h, n)
    t = np.arange(n + 1) * h
    wx, wy, py = 2 * math.pi * fx, 2 * math.pi * fy, math.radians(30.0)
    np.testing.assert_allclose(rows[:, 0], mx * np.sin(wx * t), atol=1e-15)
    np.testing.assert_allclose(rows[:, 1], my * np.sin(wy * t + py), atol=1e-15)
    np.testing.assert_allclose(rows[:, 2], mx * wx * np.cos(wx * t), atol=1e-15)
    np.testing.assert_allclose(rows[:, 3], my * wy * np.cos(wy * t + py), atol=1e-15)


def test_sinusoid_parameters_as_ports_in_radians() -> None:
    p = PlatformComponent()
    p.instantiate()
    p.set_value("mx_rad", 0.2)
    p.set_value("fx", 0.1)
    p.setup_experiment(1.0)
    p.enter_initialization()
    p.exit_initialization()  # the outputs at the start time (1 s)
    assert p.get_value("roll") == pytest.approx(0.2 * math.sin(2 * math.pi * 0.1 * 1.0), abs=1e-15)
    assert p.get_value("pitch") == 0.0
    p.reset()
    assert p.get_value("mx_rad") == 0.0


def test_ramp_rate_then_hold() -> None:
    p = PlatformComponent.ramp(pitch_rate_deg_s=-2.0, pitch_max_deg=3.0, roll_rate_deg_s=1.0)
    rows = _run(p, 0.1, 30)
    t = np.arange(31) * 0.1
    pitch = np.maximum(np.radians(-2.0) * t, np.radians(-3.0))
    np.testing.assert_allclose(rows[:, 1], pitch, atol=1e-12)
    np.testing.assert_allclose(rows[:, 0], np.radians(1.0) * t, atol=1e-12)
    rate = np.where(t < 1.5 - 1e-9, np.radians(-2.0), 0.0)
    rate[0] = 0.0  # the ramp starts at t = 0
    np.testing.assert_allclose(rows[:, 3], rate, atol=1e-12)


def test_csv_profile_interpolates_and_differentiates(tmp_path) -> None:
    t = np.linspace(0.0, 10.0, 201)
    roll = 20.0 * np.sin(0.5 * t)
    pitch = -10.0 * np.sin(0.3 * t + 0.2)
    path = tmp_path / "profile.csv"
    with path.open("w") as fh:
        fh.write("pitch_deg,time_s,roll_deg\n")  # any column order
        for a, b, c in zip(pitch, t, roll, strict=True):
            fh.write(f"{float(a)!r},{float(b)!r},{float(c)!r}\n")
    p = PlatformComponent.from_csv(path)
    rows = _run(p, 0.0125, 790)
    tt = np.arange(791) * 0.0125
    # monotone cubic (PCHIP) of samples 0.05 s apart: it flattens at the extrema, where its
    # error is largest (about 3e-5 rad here)
    np.testing.assert_allclose(rows[:, 0], np.radians(20.0 * np.sin(0.5 * tt)), atol=5e-5)
    np.testing.assert_allclose(rows[:, 1], np.radians(-10.0 * np.sin(0.3 * tt + 0.2)), atol=5e-5)
    np.testing.assert_allclose(rows[5:-5, 2], np.radians(10.0 * np.cos(0.5 * tt[5:-5])), atol=3e-3)
    # after the table: hold the last angle, rate zero
    profile = p.profile
    assert profile.at(20.0) == (
        pytest.approx(math.radians(roll[-1])),
        pytest.approx(math.radians(pitch[-1])),
        0.0,
        0.0,
    )


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"fx": -0.1}, "fx = -0.1 Hz is negative"),
        ({"fy": float("nan")}, "fy = nan Hz is not a finite number"),
        ({"fx": float("inf")}, "fx = inf Hz is not a finite number"),
        ({"mx_deg": 61.0}, "mx_deg = 61 deg is out of range"),
        ({"my_deg": -75.0}, "my_deg = -75 deg is out of range"),
        ({"mx_rad": 1.2}, "mx_rad = 1.2 rad (68.75°) is out of range"),
        ({"my_rad": float("nan")}, "my_rad = nan rad is not a finite number"),
        ({"phase_x_deg": "a"}, "phase_x_deg = 'a' is not a number"),
        ({"gx": 1.0}, "platform parameter 'gx' is unknown"),
    ],
)
def test_bad_sinusoid_parameters(kwargs, fragment) -> None:
    with pytest.raises(HarnessError, match=fragment.replace("(", r"\(").replace(")", r"\)")):
        PlatformComponent(**kwargs)


def test_bad_parameter_set_through_a_port_is_refused_at_initialization() -> None:
    p = PlatformComponent()
    p.instantiate()
    p.set_value("fy", -2.0)
    p.setup_experiment(0.0)
    p.enter_initialization()
    with pytest.raises(HarnessError, match="fy = -2 Hz is negative"):
        p.exit_initialization()


def test_bad_ramps() -> None:
    with pytest.raises(HarnessError, match="pitch_max_deg = 61 deg is out of range"):
        PlatformComponent.ramp(pitch_rate_deg_s=1.0, pitch_max_deg=61.0)
    with pytest.raises(HarnessError, match="roll ramp rate = nan"):
        RampProfile(roll_rate=float("nan"))


def _write(tmp_path, text: str):
    path = tmp_path / "p.csv"
    path.write_text(text)
    return path


def test_csv_missing_column(tmp_path) -> None:
    path = _write(tmp_path, "time_s,roll_deg\n0,1\n1,2\n")
    with pytest.raises(HarnessError, match=r"p\.csv lacks column\(s\) pitch_deg; required columns"):
        PlatformComponent.from_csv(path)


def test_csv_non_monotonic_time(tmp_path) -> None:
    path = _write(tmp_path, "time_s,roll_deg,pitch_deg\n0,0,0\n1.5,1,1\n1.2,2,2\n")
    with pytest.raises(HarnessError, match=r"not increasing at data row 3 \(1.2 after 1.5\)"):
        PlatformComponent.from_csv(path)


def test_csv_repeated_time(tmp_path) -> None:
    path = _write(tmp_path, "time_s,roll_deg,pitch_deg\n0,0,0\n1,1,1\n1,2,2\n")
    with pytest.raises(HarnessError, match="not increasing at data row 3"):
        PlatformComponent.from_csv(path)


def test_csv_non_numeric_cell(tmp_path) -> None:
    path = _write(tmp_path, "time_s,roll_deg,pitch_deg\n0,0,0\n1,abc,1\n")
    with pytest.raises(HarnessError, match="cell roll_deg at data row 2 = 'abc' is not a number"):
        PlatformComponent.from_csv(path)


def test_csv_empty_and_nan_cells(tmp_path) -> None:
    path = _write(tmp_path, "time_s,roll_deg,pitch_deg\n0,0,\n1,1,1\n")
    with pytest.raises(HarnessError, match="cell pitch_deg at data row 1 = '' is not a number"):
        PlatformComponent.from_csv(path)
    path = _write(tmp_path, "time_s,roll_deg,pitch_deg\n0,0,nan\n1,1,1\n")
    with pytest.raises(HarnessError, match="pitch_deg at data row 1 = 'nan' is not a finite"):
        PlatformComponent.from_csv(path)


def test_csv_angle_out_of_range(tmp_path) -> None:
    path = _write(tmp_path, "time_s,roll_deg,pitch_deg\n0,0,0\n1,65,1\n")
    with pytest.raises(HarnessError, match="roll_deg at data row 2 = 65 deg is out of range"):
        PlatformComponent.from_csv(path)


def test_csv_missing_file(tmp_path) -> None:
    with pytest.raises(HarnessError, match="cannot read platform profile"):
        CsvProfile.from_file(tmp_path / "nope.csv")


def test_profile_and_sinusoid_keywords_exclude_each_other() -> None:
    with pytest.raises(HarnessError, match="either a profile or sinusoid parameters"):
        PlatformComponent(profile=SinusoidProfile(), fx=1.0)


def test_profile_end(tmp_path) -> None:
    path = _write(tmp_path, "time_s,roll_deg,pitch_deg\n0,0,0\n2.5,1,1\n")
    assert PlatformComponent.from_csv(path).profile_end == 2.5
    assert PlatformComponent(fx=0.1).profile_end is None

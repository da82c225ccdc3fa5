"""Tests of the sensors component: noise statistics, CoP (Eqs. 2-5), Kalman filter, errors.

Statistical tests use fixed seeds and a tolerance of 5 standard errors of the estimate
(stated per test): with a fixed seed they are deterministic, and a correct model would fail
a 5-SE bound with another seed only with probability below 1e-6.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from harness.common.errors import HarnessError
from harness.cosim.component import ComponentError
from harness.cosim.master import Master
from harness.cosim.spec import check_ports, load_spec, spec_ports
from harness.robot.nao import JOINTS, STANDING_POSTURE
from harness.sensing.cop import CopEstimator, foot_cop, robot_cop
from harness.sensing.kalman import KalmanTuning
from harness.sensing.noise import ENCODER_STEP, NoiseModel, SensorNoise
from harness.sensing.sensors import (
    FILTERED_OUTPUTS,
    FSR_OUTPUTS,
    INPUTS,
    RAW_OUTPUTS,
    SensorsComponent,
)

H = 0.01  # control step (s)
D = 0.1  # feet distance (m)
STAND_Q = [STANDING_POSTURE[j] for j in ("LAnklePitch", "LAnkleRoll", "RAnklePitch", "RAnkleRoll")]
ALL_OUTPUTS = (*RAW_OUTPUTS, *FILTERED_OUTPUTS, *FSR_OUTPUTS, "load_left", "load_right")


def _inputs(forces, q=STAND_Q, qd=(0.0, 0.0, 0.0, 0.0), d=D) -> list[float]:
    return [*map(float, forces), *q, *qd, d]


def _drive(sensors: SensorsComponent, rows: np.ndarray, h: float = H) -> dict[str, np.ndarray]:
    """Step ``sensors`` once per row of inputs (spec order); the outputs after every step."""
    setter = sensors.make_setter(INPUTS)
    names = (*ALL_OUTPUTS, "cop_valid")
    getter = sensors.make_getter(names)
    out = np.empty((len(rows), len(names)))
    for n, row in enumerate(rows):
        setter(row)
        sensors.do_step(n * h, h)
        out[n] = getter()
    return {name: out[:, k] for k, name in enumerate(names)}


def _noise(**kw: float) -> SensorNoise:
    return SensorNoise(**{**SensorNoise.none().__dict__, **kw})


def _sample(noise: SensorNoise, forces, n: int, seed: int = 1, enc=None) -> tuple:
    model = NoiseModel(noise, seed)
    f = np.asarray(forces, dtype=float)
    e = np.zeros(8) if enc is None else np.asarray(enc, dtype=float)
    fo, eo = np.empty(8), np.empty(8)
    fsr, encs = np.empty((n, 8)), np.empty((n, 8))
    for k in range(n):
        model.measure(f, e, fo, eo)
        fsr[k], encs[k] = fo, eo
    return fsr, encs


# ---- interface -----------------------------------------------------------------------------
def test_implements_the_sensors_spec() -> None:
    s = SensorsComponent()
    check_ports(s.name, {p.name: p for p in s.port_list}, "sensors")
    assert s.kind == "sensors"
    assert s.direct_feedthrough is True
    extra = {p.name for p in s.port_list if p.causality.value != "parameter"}
    assert extra == {p.name for p in load_spec("sensors")}, "only parameters are extra ports"


# ---- noise statistics ----------------------------------------------------------------------
N_STEPS = 20_000  # x 8 sensors = 160 000 readings per test


def test_additive_noise_mean_and_sigma() -> None:
    sigma = 0.3
    fsr, _ = _sample(_noise(fsr_sigma_add=sigma), [10.0] * 8, N_STEPS)
    err = fsr.ravel() - 10.0
    n = err.size
    assert abs(err.mean()) < 5 * sigma / math.sqrt(n)  # SE of a mean
    assert abs(err.std() - sigma) < 5 * sigma / math.sqrt(2 * n)  # SE of a s.d.


def test_multiplicative_noise_scales_with_force() -> None:
    sm = 0.05
    forces = [4.0, 4.0, 4.0, 4.0, 16.0, 16.0, 16.0, 16.0]
    fsr, _ = _sample(_noise(fsr_sigma_mult=sm), forces, N_STEPS)
    for cols, f in ((slice(0, 4), 4.0), (slice(4, 8), 16.0)):
        rel = fsr[:, cols].ravel() / f - 1.0
        n = rel.size
        assert abs(rel.mean()) < 5 * sm / math.sqrt(n)
        assert abs(rel.std() - sm) < 5 * sm / math.sqrt(2 * n)


def test_combined_noise_separates_into_its_parts() -> None:
    """Var(m) = sa^2 + sm^2 F^2: two load levels recover both parts."""
    sa, sm, f1, f2 = 0.3, 0.05, 5.0, 20.0
    fsr, _ = _sample(_noise(fsr_sigma_add=sa, fsr_sigma_mult=sm), [f1] * 4 + [f2] * 4, N_STEPS)
    v1, v2 = fsr[:, :4].var(), fsr[:, 4:].var()
    n = 4 * N_STEPS
    se_v1, se_v2 = v1 * math.sqrt(2 / n), v2 * math.sqrt(2 / n)  # SE of a Gaussian variance
    sm2 = (v2 - v1) / (f2**2 - f1**2)
    sa2 = v1 - sm2 * f1**2
    se_sm2 = math.hypot(se_v1, se_v2) / (f2**2 - f1**2)
    se_sa2 = math.hypot(se_v1 * (1 + f1**2 / (f2**2 - f1**2)), se_v2 * f1**2 / (f2**2 - f1**2))
    assert abs(sm2 - sm**2) < 5 * se_sm2
    assert abs(sa2 - sa**2) < 5 * se_sa2
    assert abs(fsr[:, :4].mean() - f1) < 5 * math.sqrt(v1 / n)


def test_bias_and_per_sensor_offsets() -> None:
    fsr, _ = _sample(_noise(fsr_bias=0.5), [10.0] * 8, 100)
    assert np.all(fsr == 10.5)
    # Offsets drawn once per episode: constant within one, spread fsr_bias_sigma across them.
    fsr, _ = _sample(_noise(fsr_bias_sigma=0.2), [10.0] * 8, 50)
    assert np.all(fsr == fsr[0]) and np.ptp(fsr[0]) > 0
    offsets = np.array(
        [
            _sample(_noise(fsr_bias_sigma=0.2), [10.0] * 8, 1, seed=s)[0][0] - 10.0
            for s in range(2000)
        ]
    ).ravel()
    n = offsets.size
    assert abs(offsets.mean()) < 5 * 0.2 / math.sqrt(n)
    assert abs(offsets.std() - 0.2) < 5 * 0.2 / math.sqrt(2 * n)


def test_dropout_rate_and_value() -> None:
    p = 0.1
    fsr, _ = _sample(_noise(fsr_dropout=p, fsr_sigma_add=0.1), [10.0] * 8, N_STEPS)
    dropped = fsr.ravel() == 0.0
    n = dropped.size
    assert abs(dropped.mean() - p) < 5 * math.sqrt(p * (1 - p) / n)  # binomial SE
    kept = fsr.ravel()[~dropped]
    assert abs(kept.mean() - 10.0) < 5 * 0.1 / math.sqrt(kept.size)  # the rest is untouched
    assert np.all(_sample(_noise(fsr_dropout=1.0), [10.0] * 8, 10)[0] == 0.0)
    assert np.all(_sample(_noise(fsr_dropout=0.0), [10.0] * 8, 1000)[0] == 10.0)


def test_readings_are_never_negative() -> None:
    fsr, _ = _sample(_noise(fsr_sigma_add=0.5, fsr_bias=-0.2), [0.0] * 8, 1000)
    assert fsr.min() == 0.0 and fsr.max() > 0.0


def test_encoder_noise_mean_and_sigma() -> None:
    sq, sqd = ENCODER_STEP, 0.2
    enc = [0.1, -0.2, 0.3, 0.0, 1.0, -1.0, 0.5, 0.0]
    _, e = _sample(_noise(q_sigma=sq, qd_sigma=sqd), [0.0] * 8, N_STEPS, enc=enc)
    err = e - np.asarray(enc)
    for cols, sigma in ((slice(0, 4), sq), (slice(4, 8), sqd)):
        x = err[:, cols].ravel()
        assert abs(x.mean()) < 5 * sigma / math.sqrt(x.size)
        assert abs(x.std() - sigma) < 5 * sigma / math.sqrt(2 * x.size)


def test_default_noise_values_follow_their_sources() -> None:
    n = SensorNoise()
    assert n.q_sigma == pytest.approx(math.radians(360 / 4096))  # one 12-bit step
    assert n.qd_sigma == pytest.approx(math.sqrt(2) * n.q_sigma / 0.01)  # difference over 10 ms
    assert (n.fsr_sigma_mult, n.fsr_sigma_add, n.fsr_dropout, n.fsr_bias) == (0.05, 0.2, 0.0, 0.0)


# ---- seeding -------------------------------------------------------------------------------
def _noisy_rows(n: int) -> np.ndarray:
    return np.array([_inputs([6.5] * 8)] * n)


def test_same_seed_same_readings_and_reset_restarts_the_stream() -> None:
    noise = SensorNoise(fsr_dropout=0.05, fsr_bias_sigma=0.1)
    a = SensorsComponent(noise=noise, seed=7)
    b = SensorsComponent(noise=noise, seed=7)
    ra, rb = _drive(a, _noisy_rows(200)), _drive(b, _noisy_rows(200))
    for name in ALL_OUTPUTS:
        np.testing.assert_array_equal(ra[name], rb[name])
    a.reset()
    again = _drive(a, _noisy_rows(200))
    for name in ALL_OUTPUTS:
        np.testing.assert_array_equal(ra[name], again[name])
    other = _drive(SensorsComponent(noise=noise, seed=8), _noisy_rows(200))
    assert not np.array_equal(ra["fsr_LFL_meas"], other["fsr_LFL_meas"])


def test_seed_parameter_is_read_at_initialisation() -> None:
    a = SensorsComponent(seed=0)
    a.set_value("seed", 3)
    a.setup_experiment(0.0)
    a.enter_initialization()
    a.exit_initialization()
    b = SensorsComponent(seed=3)
    np.testing.assert_array_equal(
        _drive(a, _noisy_rows(50))["fsr_RRL_meas"], _drive(b, _noisy_rows(50))["fsr_RRL_meas"]
    )


def test_common_random_numbers_across_configurations() -> None:
    """One seed, another dropout: the readings that were not dropped are identical."""
    a = _drive(SensorsComponent(noise=SensorNoise(), seed=5), _noisy_rows(300))
    b = _drive(SensorsComponent(noise=SensorNoise(fsr_dropout=0.2), seed=5), _noisy_rows(300))
    kept = b["fsr_LFR_meas"] != 0.0
    assert 0 < kept.sum() < 300
    np.testing.assert_array_equal(a["fsr_LFR_meas"][kept], b["fsr_LFR_meas"][kept])


# ---- CoP, Eqs. 2-5, hand-computed -------------------------------------------------------------
# Sensor positions (ankle frame): left FL (0.07025, 0.0299) FR (0.07025, -0.0231)
# RL (-0.03025, 0.0299) RR (-0.02965, -0.0191); right mirrored in y.


def test_foot_cop_equal_forces_is_the_sensor_centroid() -> None:
    x, y = foot_cop([1.0, 1.0, 1.0, 1.0], "L")
    assert x == pytest.approx((0.07025 + 0.07025 - 0.03025 - 0.02965) / 4)  # 0.02015
    assert y == pytest.approx((0.0299 - 0.0231 + 0.0299 - 0.0191) / 4)  # 0.0044
    assert foot_cop([1.0, 1.0, 1.0, 1.0], "R") == pytest.approx((0.02015, -0.0044))
    assert foot_cop([0.0, 0.0, 0.0, 0.0], "L") is None


@pytest.mark.parametrize(
    ("forces", "d", "expected"),
    [
        # all equal: x = centroid, y = 0 by symmetry
        ([6.5] * 8, 0.1, ((0.07025 * 2 - 0.03025 - 0.02965) / 4, 0.0)),
        # LFL 10 N, RFL 30 N: x = 0.07025; y = 0.25 (0.0299 + 0.05) + 0.75 (0.0231 - 0.05)
        ([10, 0, 0, 0, 30, 0, 0, 0], 0.1, (0.07025, 0.25 * 0.0799 + 0.75 * -0.0269)),
        # same forces, feet 0.12 m apart: y = 0.25 (0.0299 + 0.06) + 0.75 (0.0231 - 0.06)
        ([10, 0, 0, 0, 30, 0, 0, 0], 0.12, (0.07025, 0.25 * 0.0899 + 0.75 * -0.0369)),
        # left foot lifted (1 N < 2 N threshold, ignored); right RFL 5, RFR 5, RRL 10:
        # x = (0.07025 (5 + 5) - 0.03025 * 10) / 20 = 0.02
        # y = (0.0231 * 5 - 0.0299 * 5 + 0.0191 * 10) / 20 - 0.05 = -0.04215
        ([1, 0, 0, 0, 5, 5, 10, 0], 0.1, (0.02, 0.00785 - 0.05)),
        # front of the left foot only, rear of the right foot only (Eq. 4 weights 1/3, 2/3):
        # x = (0.07025 * 10 + (-0.03025 - 0.02965) * 10) / 30
        # y = ((0.0299 - 0.0231) * 5 + 0.05 * 10 + (0.0191 - 0.0299) * 10 - 0.05 * 20) / 30
        ([5, 5, 0, 0, 0, 0, 10, 10], 0.1, (0.1035 / 30, -0.574 / 30)),
    ],
)
def test_robot_cop_hand_computed(forces, d, expected) -> None:
    r = robot_cop(forces, d)
    assert r.valid
    assert (r.x, r.y) == pytest.approx(expected, abs=1e-12)  # exact up to rounding
    s = SensorsComponent(noise=SensorNoise.none())
    out = _drive(s, np.array([_inputs(forces, d=d)]))
    assert (out["cop_x_raw"][0], out["cop_y_raw"][0]) == pytest.approx(expected, abs=1e-12)
    # first reading: the filter starts at the reading
    assert (out["cop_x"][0], out["cop_y"][0]) == pytest.approx(expected, abs=1e-12)
    assert out["load_left"][0] == pytest.approx(sum(forces[:4]))
    assert out["cop_valid"][0] == 1.0


def test_lifted_foot_has_no_cop_and_the_robot_uses_the_other() -> None:
    r = robot_cop([1, 0, 0, 0, 5, 5, 10, 0], 0.1)
    assert r.left is None
    assert r.right == pytest.approx((0.02, 0.00785))
    assert r.load_left == 1.0 and r.load_right == 20.0


def test_both_feet_unloaded_holds_the_last_value_without_nan() -> None:
    s = SensorsComponent(noise=SensorNoise.none())
    loaded = _inputs([10, 0, 0, 0, 30, 0, 0, 0])
    unloaded = _inputs([0.5, 0, 0, 0, 0, 0.5, 0, 0])  # both below 2 N
    zero = _inputs([0.0] * 8)
    out = _drive(s, np.array([loaded, unloaded, zero, unloaded, loaded]))
    assert list(out["cop_valid"]) == [1.0, 0.0, 0.0, 0.0, 1.0]
    for name in ("cop_x_raw", "cop_y_raw", "cop_x", "cop_y"):
        assert np.all(np.isfinite(out[name]))
        assert out[name][1] == out[name][0] == out[name][2] == out[name][3]
    assert (out["cop_x_raw"][4], out["cop_y_raw"][4]) == pytest.approx((0.07025, -0.0002))
    # unloaded from the first step on: finite start values, flag false
    s2 = SensorsComponent()
    first = _drive(s2, np.array([zero, zero]))
    assert list(first["cop_valid"]) == [0.0, 0.0]
    assert all(np.all(np.isfinite(v)) for v in first.values())


def test_outputs_stay_finite_under_heavy_dropout_and_random_loads() -> None:
    rng = np.random.default_rng(0)
    rows = []
    for _ in range(3000):
        f = rng.uniform(0, 15, 8) * (rng.random(8) < 0.6)
        rows.append(
            _inputs(f, q=rng.normal(0, 0.3, 4), qd=rng.normal(0, 2, 4), d=rng.uniform(0.09, 0.11))
        )
    out = _drive(SensorsComponent(noise=SensorNoise(fsr_dropout=0.5), seed=1), np.array(rows))
    assert all(np.all(np.isfinite(v)) for v in out.values())
    assert 0 < out["cop_valid"].sum() < len(rows)


def test_non_finite_input_is_an_error() -> None:
    s = SensorsComponent()
    s.make_setter(INPUTS)(_inputs([6.5] * 7 + [math.nan]))
    with pytest.raises(ComponentError, match="fsr_RRR"):
        s.do_step(0.0, H)


def test_direct_feedthrough_outputs_describe_this_steps_inputs() -> None:
    s = SensorsComponent(noise=SensorNoise.none())
    out = _drive(s, np.array([_inputs([6.5] * 8), _inputs([10, 0, 0, 0, 30, 0, 0, 0])]))
    assert out["cop_x_raw"][1] == pytest.approx(0.07025)
    assert out["fsr_LFL_meas"][1] == 10.0 and out["fsr_RFL_meas"][1] == 30.0


def test_ankle_state_is_the_mean_of_both_legs() -> None:
    s = SensorsComponent(noise=SensorNoise.none())
    out = _drive(
        s, np.array([_inputs([6.5] * 8, q=(-0.1, 0.02, -0.12, 0.04), qd=(0.3, -0.1, 0.5, -0.3))])
    )
    assert out["q_ap_raw"][0] == pytest.approx(-0.11)
    assert out["q_ar_raw"][0] == pytest.approx(0.03)
    assert out["qd_ap_raw"][0] == pytest.approx(0.4)
    assert out["qd_ar_raw"][0] == pytest.approx(-0.2)


# ---- configuration errors ------------------------------------------------------------------
@pytest.mark.parametrize(
    ("kw", "words"),
    [
        ({"fsr_sigma_add": -0.1}, ("fsr_sigma_add", "-0.1", ">= 0")),
        ({"fsr_sigma_mult": -1e-3}, ("fsr_sigma_mult", "-0.001", ">= 0")),
        ({"q_sigma": -1.0}, ("q_sigma", "-1.0", ">= 0")),
        ({"qd_sigma": math.inf}, ("qd_sigma", "inf", "finite")),
        ({"fsr_dropout": 1.5}, ("fsr_dropout", "1.5", "[0, 1]")),
        ({"fsr_dropout": -0.01}, ("fsr_dropout", "-0.01", "[0, 1]")),
        ({"fsr_bias": math.nan}, ("fsr_bias", "nan", "finite")),
        ({"fsr_sigma_add": "0.2"}, ("fsr_sigma_add", "'0.2'", ">= 0")),
    ],
)
def test_bad_noise_configuration_is_refused(kw, words) -> None:
    with pytest.raises(HarnessError) as info:
        SensorNoise(**kw)
    message = str(info.value)
    assert "\n" not in message
    for w in words:
        assert w in message


def test_bad_tuning_threshold_and_seed_are_refused() -> None:
    with pytest.raises(HarnessError, match="cop_accel_sigma = 0"):
        KalmanTuning(cop_accel_sigma=0.0)
    with pytest.raises(HarnessError, match="load_threshold = -1"):
        SensorsComponent(load_threshold=-1.0)
    with pytest.raises(HarnessError, match="seed = -2"):
        SensorsComponent(seed=-2)


def test_bad_parameter_set_on_the_port_is_refused_at_initialisation() -> None:
    s = SensorsComponent()
    s.set_value("fsr_dropout", 2.0)
    s.setup_experiment(0.0)
    s.enter_initialization()
    with pytest.raises(HarnessError, match=r"fsr_dropout = 2.0 is not allowed.*\[0, 1\]"):
        s.exit_initialization()


# ---- Kalman filter on synthetic loads --------------------------------------------------------
def _xcorr_lag(estimates: list[np.ndarray], true: np.ndarray, max_lag: int = 50) -> float:
    """Lag (steps) of the estimates behind ``true``: peak of their cross-correlation.

    For each lag k the Pearson correlation of a fixed window of an estimate with ``true``
    shifted by k (so that the estimate's noise variance, in the denominator, is the same at
    every k and cannot bias the peak), averaged over ``estimates`` (noise realisations of
    one trajectory), the peak refined by a parabola through its neighbours. One realisation
    of a 30 s-period CoP over 20 s puts the peak within about 0.8 steps (s.d.) of the lag;
    the average over 10 within about 0.25.
    """
    n = len(true)
    window = slice(max_lag, n - max_lag)
    lags = np.arange(-max_lag, max_lag + 1)
    rho = np.zeros(len(lags))
    for est in estimates:
        e = est[window]
        rho += [np.corrcoef(e, true[max_lag - k : n - max_lag - k])[0, 1] for k in lags]
    i = int(np.argmax(rho))
    if 0 < i < len(lags) - 1:
        a, b, c = rho[i - 1], rho[i], rho[i + 1]
        denom = a - 2 * b + c
        return float(lags[i] + (0.5 * (a - c) / denom if denom != 0 else 0.0))
    return float(lags[i])


LAG_SEEDS = range(10)


def _synthetic_rows(freq: float, duration: float, weight: float = 52.0) -> np.ndarray:
    """True loads whose CoP swings fore-aft and sideways at ``freq`` (Hz)."""
    t = np.arange(round(duration / H)) * H
    front = 0.5 + 0.3 * np.sin(2 * np.pi * freq * t)  # share on the front sensors
    left = 0.5 + 0.3 * np.sin(2 * np.pi * freq * t + 1.0)  # share on the left foot
    rows = []
    for a, b in zip(front, left, strict=True):
        fl = weight * b
        fr = weight * (1 - b)
        forces = [
            fl * a / 2,
            fl * a / 2,
            fl * (1 - a) / 2,
            fl * (1 - a) / 2,
            fr * a / 2,
            fr * a / 2,
            fr * (1 - a) / 2,
            fr * (1 - a) / 2,
        ]
        rows.append(_inputs(forces))
    return np.array(rows)


def _true_cop(rows: np.ndarray) -> np.ndarray:
    return np.array([(r.x, r.y) for r in (robot_cop(row[:8], row[16]) for row in rows)])


@pytest.mark.parametrize("freq", [0.0333, 0.27])
def test_filter_halves_the_cop_error_without_lag_on_synthetic_loads(freq: float) -> None:
    rows = _synthetic_rows(freq, 20.0)
    true = _true_cop(rows)
    runs = [_drive(SensorsComponent(seed=seed), rows) for seed in LAG_SEEDS]
    raw = np.column_stack([runs[0]["cop_x_raw"], runs[0]["cop_y_raw"]])
    filt = np.column_stack([runs[0]["cop_x"], runs[0]["cop_y"]])
    rms_raw = np.sqrt(np.mean(np.sum((raw - true) ** 2, axis=1)))
    rms_filt = np.sqrt(np.mean(np.sum((filt - true) ** 2, axis=1)))
    assert rms_filt <= 0.5 * rms_raw, (rms_filt, rms_raw)
    for axis, name in ((0, "cop_x"), (1, "cop_y")):
        assert abs(_xcorr_lag([r[name] for r in runs], true[:, axis])) <= 2.0


def test_filter_smooths_the_ankle_rates() -> None:
    t = np.arange(2000) * H
    q = 0.2 * np.sin(2 * np.pi * 0.27 * t)
    qd = 0.2 * 2 * np.pi * 0.27 * np.cos(2 * np.pi * 0.27 * t)
    rows = np.array(
        [_inputs([6.5] * 8, q=(a, a, a, a), qd=(b, b, b, b)) for a, b in zip(q, qd, strict=True)]
    )
    out = _drive(SensorsComponent(seed=2), rows)
    err = lambda name, ref: np.sqrt(np.mean((out[name][50:] - ref[50:]) ** 2))  # noqa: E731
    assert err("qd_ap", qd) <= 0.5 * err("qd_ap_raw", qd)
    assert err("q_ap", q) <= err("q_ap_raw", q)
    assert abs(_xcorr_lag([out["qd_ap"]], qd)) <= 2.0


def test_filter_follows_a_cop_step_within_the_documented_time() -> None:
    """KalmanTuning's docstring: 90 % of a CoP step in about 6 control steps (default noise).

    The mean response over 20 seeds, so that the noise (about 0.6 mm filtered, 25 mm step)
    averages out.
    """
    before, after = [6.5] * 8, [9.75, 9.75, 3.25, 3.25, 9.75, 9.75, 3.25, 3.25]
    rows = np.array([_inputs(before)] * 300 + [_inputs(after)] * 60)
    x0, x1 = robot_cop(before, D).x, robot_cop(after, D).x
    runs = [_drive(SensorsComponent(seed=s), rows)["cop_x"][300:] for s in range(20)]
    frac = (np.mean(runs, axis=0) - x0) / (x1 - x0)
    assert 3 <= int(np.argmax(frac >= 0.9)) <= 8


def test_cop_covariance_matches_the_monte_carlo_spread() -> None:
    """R from propagating the FSR noise through Eqs. 2-5 against the sample covariance."""
    forces = [8.0, 5.0, 7.0, 4.0, 6.0, 9.0, 3.0, 10.0]
    noise = SensorNoise()
    fsr, _ = _sample(noise, forces, 20_000, seed=4)
    cops = np.array([(r.x, r.y) for r in (robot_cop(row, D) for row in fsr)])
    est = CopEstimator()
    est.compute(forces, D)
    f = np.asarray(forces)
    R = est.covariance(noise.fsr_sigma_add**2 + (noise.fsr_sigma_mult * f) ** 2)
    sample = np.cov(cops.T)
    np.testing.assert_allclose(np.diag(sample), np.diag(R), rtol=0.05)  # SE of a variance ~1 %
    assert sample[0, 1] == pytest.approx(R[0, 1], abs=0.05 * math.sqrt(R[0, 0] * R[1, 1]))


# ---- on the plant --------------------------------------------------------------------------
@pytest.mark.slow
def test_filtered_cop_on_the_plant_beats_the_raw_cop_without_lag() -> None:
    """20 s at 0.0333 Hz, 5 deg roll and pitch, joints held: platform -> plant -> sensors.

    The filtered CoP's RMS error to the plant's true CoP is at most half the raw CoP's (this
    run, seed 0), and its lag (cross-correlation peak, per axis) at most two control steps,
    over 10 noise seeds on this run's plant trajectory: the readings the sensors got are
    recorded and replayed through fresh components (seed 0 reproduces the run exactly).
    """
    from harness.robot.plant import PlantComponent
    from harness.robot.platform import PlatformComponent

    m = Master(step=H, stop=20.0)
    m.add(PlatformComponent.sinusoid(fx=0.0333, fy=0.0333, mx_deg=5.0, my_deg=5.0, name="platform"))
    m.add(PlantComponent(name="plant"))
    m.add(SensorsComponent(name="sensors", seed=0))
    for port in ("roll", "pitch", "roll_rate", "pitch_rate"):
        m.connect(f"platform.{port}", f"plant.platform_{port}")
    for name in spec_ports("sensors", "input"):
        m.connect(f"plant.{name}", f"sensors.{name}")
    for joint in JOINTS:
        m.set(f"plant.target_{joint}", STANDING_POSTURE[joint])
    cop_names = ("cop_x_raw", "cop_y_raw", "cop_x", "cop_y")
    obs = m.observe(
        [f"plant.{n}" for n in (*INPUTS, "cop_x", "cop_y", "fallen")]
        + [f"sensors.{n}" for n in (*cop_names, "cop_valid")]
    )
    result = m.run()
    m.terminate()
    assert result.ok and result.steps == 2000, result
    frame = obs.to_dataframe()
    assert not frame["plant.fallen"].any() and frame["sensors.cop_valid"].all()
    true = frame[["plant.cop_x", "plant.cop_y"]].to_numpy()
    raw = frame[["sensors.cop_x_raw", "sensors.cop_y_raw"]].to_numpy()
    filt = frame[["sensors.cop_x", "sensors.cop_y"]].to_numpy()
    rms_raw = np.sqrt(np.mean(np.sum((raw - true) ** 2, axis=1)))
    rms_filt = np.sqrt(np.mean(np.sum((filt - true) ** 2, axis=1)))
    assert rms_filt <= 0.5 * rms_raw, (rms_filt, rms_raw)

    rows = frame[[f"plant.{n}" for n in INPUTS]].to_numpy()
    runs = [_drive(SensorsComponent(seed=seed), rows) for seed in LAG_SEEDS]
    for name in cop_names:  # the replay is the run: same readings, same filter
        np.testing.assert_array_equal(runs[0][name], frame[f"sensors.{name}"].to_numpy())
    for axis, name in ((0, "cop_x"), (1, "cop_y")):
        assert abs(_xcorr_lag([r[name] for r in runs], true[:, axis])) <= 2.0


def test_configuration_from_a_table() -> None:
    """A system file's options table gives plain mappings; unknown fields are refused."""
    s = SensorsComponent(noise={"fsr_dropout": 0.1}, tuning={"cop_accel_sigma": 1.0})
    assert s.noise == SensorNoise(fsr_dropout=0.1)
    assert s.get_value("fsr_dropout") == 0.1 and s.get_value("cop_accel_sigma") == 1.0
    with pytest.raises(HarnessError, match="no field 'fsr_sigma'"):
        SensorsComponent(noise={"fsr_sigma": 0.1})

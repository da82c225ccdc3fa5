"""Stored trials: a faster loop must give the same rows (issue 19).

The trials in ``tests/data/reference_trials/`` were run with the loop as it was before the
speed work (platform, plant, sensors with the Kalman filter, master, observers) and stored:
the summary row of each and every tenth step (and the last) of a few columns of its time
series. The test reruns them and asks for the same values: the speed work keeps every
floating-point operation of the old code in the same order, so on the CPU that wrote the
reference nothing differs, bit for bit. Another CPU rounds the plant's arithmetic
differently (the FSR forces differ by a relative 1e-9 on AVX-512 machines), so the values
are compared to a relative RTOL (an absolute ATOL near zero), far below what any change of
the loop does (one step of delay, another filter gain or integration order moves them by
1e-4 and more), and the step of a fall, its cause and every Boolean exactly.

The controllers are ones whose behaviour no other change touches: ``hold`` and
:class:`CopAnkleLaw` below, a test-only controller that writes joint targets straight from
the filtered state (no ``controller.ik``, no base class but the component protocol), so that
the sensors' and the filter's outputs feed back into the plant.

Regenerate (only on purpose, with the code the reference is meant to pin)::

    python tests/trials/test_trial_reference.py --write
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from harness.cosim.component import Component, Status
from harness.cosim.spec import ports_from_spec
from harness.robot.nao import JOINTS, STANDING_POSTURE
from harness.trials.scenario import Scenario

DATA = Path(__file__).resolve().parents[1] / "data" / "reference_trials"
EVERY = 10  # stored rows: every tenth step and the last
RTOL = 1e-6  # another CPU's rounding of the plant (module text)
ATOL = 1e-7  # the same near zero (m, rad, rad/s, N: far below any physical effect)

COLUMNS = (
    "time_s",
    "platform_roll_rad",
    "plant_fsr_LFL_N",
    "plant_q_LAnklePitch_rad",
    "plant_qd_RAnkleRoll_rad_s",
    "plant_cop_x_m",
    "plant_cop_y_m",
    "plant_com_z_m",
    "plant_fallen",
    "sensors_fsr_RRR_meas_N",
    "sensors_cop_x_raw_m",
    "sensors_cop_y_raw_m",
    "sensors_cop_x_m",
    "sensors_cop_y_m",
    "sensors_qd_ap_rad_s",
    "sensors_cop_valid",
    "controller_target_LAnklePitch_rad",
    "controller_target_RHipRoll_rad",
    "cop_err_true_m",
    "cop_err_filtered_m",
)
SUMMARY_COLUMNS = (
    "success",
    "fall_time_s",
    "fall_cause",
    "end_time_s",
    "cop_err_true_mean_m",
    "cop_err_true_p95_m",
    "cop_err_true_max_m",
    "cop_err_filtered_mean_m",
    "cop_err_filtered_p95_m",
    "cop_err_filtered_max_m",
)


class CopAnkleLaw(Component):
    """Test-only controller: integral of the low-passed CoP error into the ankles and hips.

    The leg pairs stay parallelograms (ankle +o, hip -o on each axis) so the soles stay flat;
    the law is written here on purpose, independent of ``controller.ik`` and
    ``controller.base``, whose behaviour may change.
    """

    kind = "controller"
    direct_feedthrough = True
    ports = ports_from_spec("controller")

    K_I = (8.0, -8.0)  # rad/(m s), pitch from the x error, roll from the y error
    T_LOWPASS = 0.25  # s
    LIMIT = 0.3  # rad

    def __init__(self, name: str = "controller") -> None:
        super().__init__(name)
        self._targets = [self.vr[f"target_{j}"] for j in JOINTS]
        self._write(0.0, 0.0)

    def _write(self, pitch: float, roll: float) -> None:
        values = self.values
        for joint, vr in zip(JOINTS, self._targets, strict=True):
            offset = 0.0
            if joint.endswith("AnklePitch"):
                offset = pitch
            elif joint.endswith("HipPitch"):
                offset = -pitch
            elif joint.endswith("AnkleRoll"):
                offset = roll
            elif joint.endswith("HipRoll"):
                offset = -roll
            values[vr] = STANDING_POSTURE[joint] + offset

    def exit_initialization(self) -> None:
        self._filtered = [0.0, 0.0]
        self._offset = [0.0, 0.0]
        self._write(0.0, 0.0)

    def reset(self) -> None:
        super().reset()
        self._write(0.0, 0.0)

    def do_step(self, t: float, h: float) -> Status:
        g = self.get_value
        errors = (g("cop_x") - g("cop_x_desired"), g("cop_y") - g("cop_y_desired"))
        a = h / (self.T_LOWPASS + h)
        for k in range(2):
            self._filtered[k] += a * (errors[k] - self._filtered[k])
            step = h * self.K_I[k] * self._filtered[k]
            self._offset[k] = min(max(self._offset[k] + step, -self.LIMIT), self.LIMIT)
        self._write(*self._offset)
        self.time = t + h
        return Status.OK


# (case id, controller, scenario, seed)
CASES = (
    ("hold_slow_5deg", "hold", Scenario(fx=0.0333, fy=0.0333, mx=5, my=5, duration=6.0), 0),
    ("hold_fall_20deg", "hold", Scenario(fx=0.0333, fy=0.0333, mx=20, my=20, duration=6.0), 3),
    ("law_slow_5deg", "law", Scenario(fx=0.0333, fy=0.0333, mx=5, my=5, duration=6.0), 1),
    ("law_fast_8deg", "law", Scenario(fx=0.25, fy=0.1, mx=8, my=8, duration=6.0), 2),
    ("law_fall_15deg", "law", Scenario(fx=0.1, fy=0.1, mx=15, my=15, duration=8.0), 4),
)


def run_case(controller: str, scenario: Scenario, seed: int) -> tuple[dict, pd.DataFrame]:
    from harness.trials.trial import Trial

    trial = Trial("hold")
    if controller == "law":
        trial.controller = CopAnkleLaw()
        trial.controller_name = "cop-ankle-law"
    try:
        result = trial.run(scenario, seed)
    finally:
        trial.close()
    frame = result.timeseries
    rows = sorted(set(range(0, len(frame), EVERY)) | {len(frame) - 1})
    stored = frame.iloc[rows][list(COLUMNS)].reset_index(drop=True)
    return result.summary, stored


def _read(path: Path) -> pd.DataFrame:
    return pd.read_csv(path, keep_default_na=False, na_values=[""])


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_stored_trial_is_reproduced(case):
    name, controller, scenario, seed = case
    summary, stored = run_case(controller, scenario, seed)
    expected = _read(DATA / f"{name}.csv")
    assert list(stored.columns) == list(expected.columns)
    assert len(stored) == len(expected), "the trial ended at another step"
    for column in COLUMNS:
        got = stored[column].to_numpy()
        want = expected[column].to_numpy()
        if got.dtype == bool or want.dtype == bool:
            assert np.array_equal(got.astype(bool), want.astype(bool)), column
        else:
            np.testing.assert_allclose(got.astype(float), want.astype(float), rtol=RTOL,
                                       atol=ATOL, err_msg=column)  # fmt: skip
    reference = _read(DATA / "summary.csv").set_index("case").loc[name]
    assert bool(summary["success"]) == bool(reference["success"])
    for column in SUMMARY_COLUMNS[1:]:
        want = reference[column]
        got = summary[column]
        if column == "fall_cause":
            assert (got or "") == (want if isinstance(want, str) else ""), column
        elif isinstance(want, float) and math.isnan(want):
            assert math.isnan(got), column
        else:
            assert float(got) == pytest.approx(float(want), rel=RTOL, abs=ATOL), column


def test_the_cases_include_a_fall_and_feedback():
    summary = _read(DATA / "summary.csv").set_index("case")
    assert not summary.loc["hold_fall_20deg", "success"]
    assert summary.loc["hold_slow_5deg", "success"]
    assert summary.loc["law_slow_5deg", "success"]
    assert not summary.loc["law_fall_15deg", "success"]
    # the feedback law moves the joints: its targets differ from the standing posture
    law = _read(DATA / "law_slow_5deg.csv")
    standing = STANDING_POSTURE["LAnklePitch"]
    assert np.abs(law["controller_target_LAnklePitch_rad"] - standing).max() > 1e-3


def _write() -> None:
    DATA.mkdir(parents=True, exist_ok=True)
    rows = []
    for name, controller, scenario, seed in CASES:
        summary, stored = run_case(controller, scenario, seed)
        stored.to_csv(DATA / f"{name}.csv", index=False)
        rows.append({"case": name, **{c: summary[c] for c in SUMMARY_COLUMNS}})
        print(name, {c: summary[c] for c in ("success", "fall_time_s", "cop_err_true_mean_m")})
    pd.DataFrame(rows).to_csv(DATA / "summary.csv", index=False)


if __name__ == "__main__":
    if sys.argv[1:] == ["--write"]:
        _write()
    else:
        print(__doc__)


@pytest.mark.parametrize("name", ["hold_fall_20deg", "law_fast_8deg"])
def test_summary_without_the_timeseries_is_the_same(name):
    """Without a time series only the summary's variables are recorded; same summary."""
    from harness.trials.trial import Trial

    _, controller, scenario, seed = next(c for c in CASES if c[0] == name)
    trial = Trial("hold")
    if controller == "law":
        trial.controller = CopAnkleLaw()
    try:
        full = trial.run(scenario, seed, timeseries=True)
        lean = trial.run(scenario, seed, timeseries=False)
    finally:
        trial.close()
    assert lean.timeseries is None
    a = {k: v for k, v in full.summary.items() if k != "wall_time_s"}
    b = {k: v for k, v in lean.summary.items() if k != "wall_time_s"}
    assert a.keys() == b.keys()
    for key in a:
        same = a[key] == b[key] or (
            isinstance(a[key], float) and math.isnan(a[key]) and math.isnan(b[key])
        )
        assert same, key

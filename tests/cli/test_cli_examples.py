"""``examples/trial.toml`` is one trial of ``harness evaluate`` written out as a system file:
``harness cosim`` of it gives the very values ``harness evaluate`` gives for that trial."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from cli_helpers import run_harness

ROOT = Path(__file__).resolve().parents[2]
PAIRS = {  # cosim column -> evaluate column
    "platform.roll": "platform_roll_rad",
    "plant.cop_x": "plant_cop_x_m",
    "plant.cop_y": "plant_cop_y_m",
    "sensors.cop_x": "sensors_cop_x_m",
    "controller.action_pitch": "controller_action_pitch_rad",
    "controller.action_roll": "controller_action_roll_rad",
}


def test_the_example_trial_file_is_the_evaluate_trial(tmp_path):
    cosim = run_harness("cosim", str(ROOT / "examples" / "trial.toml"), "--out",
                        str(tmp_path / "trial.csv"))  # fmt: skip
    assert cosim.returncode == 0, cosim.stderr
    evaluate = run_harness(
        "evaluate", "--controller", "ankle-pd", "--fx", "0.0333", "--fy", "0.0333", "--mx", "5",
        "--my", "5", "--duration", "10", "--seed", "0", "--no-plot", "--out", str(tmp_path / "ev"),
    )  # fmt: skip
    assert evaluate.returncode == 0, evaluate.stderr
    system = pd.read_csv(tmp_path / "trial.csv")
    trial = pd.read_csv(tmp_path / "ev" / "timeseries.csv")
    assert len(system) == len(trial) == 1001
    np.testing.assert_array_equal(system["time"], trial["time_s"])
    # The same trial: equal to the plant's rounding. On some CPUs the two command paths round
    # the plant's arithmetic differently (CoP differences of 4e-11 m, a relative 1e-8, seen on
    # AVX-512 machines); any difference of system or settings is orders of magnitude larger.
    for column, same in PAIRS.items():
        np.testing.assert_allclose(system[column], trial[same], rtol=1e-6, atol=1e-9,
                                   err_msg=column)  # fmt: skip

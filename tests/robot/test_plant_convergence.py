"""Step-size convergence: default settings against the 4x finer ``fine`` settings.

The CoP is the plant's most sensitive output (contact forces of a stiff contact). At the
study's slowest frequency the motion is quasi-static and the difference mostly measures the
Newton tolerance; at the fastest frequency of the maps (0.27 Hz) the feet lift and land
again and the difference measures the contact events. With the joints held the robot tips at
6.8° backward and 16° sideways (statics), so the fast case uses 12° roll and 4° pitch, not
20°: measured RMS 0.19 mm (max 1.8 mm, at a foot landing) with the CoP reaching 69 mm;
0.5 mm RMS is the bound that result justifies (under 1 % of the excursion).
"""

from __future__ import annotations

import numpy as np
import pytest
from plant_driver import drive

from harness.cosim.component import Status
from harness.robot.plant import PlantComponent
from harness.robot.profiles import SinusoidProfile


def _cop(fine: bool, profile: SinusoidProfile, duration: float):
    plant = PlantComponent(fine=fine)
    plant.instantiate()
    run = drive(plant, profile, duration, record=("cop_x", "cop_y", "fallen"))
    plant.terminate()
    assert run.status is Status.OK, run.message
    assert run.fall_time is None
    return np.column_stack([run["cop_x"], run["cop_y"]])


def _difference(profile: SinusoidProfile, duration: float) -> tuple[float, float, float]:
    default = _cop(False, profile, duration)
    fine = _cop(True, profile, duration)
    d = np.linalg.norm(default - fine, axis=1)
    excursion = np.abs(fine).max()
    return float(np.sqrt(np.mean(d**2))), float(d.max()), float(excursion)


@pytest.mark.slow
def test_slow_trial_converges() -> None:
    profile = SinusoidProfile.from_degrees(fx=0.0333, fy=0.0333, mx_deg=5.0, my_deg=5.0)
    rms, worst, excursion = _difference(profile, 20.0)
    print(
        f"0.0333 Hz, 5°: CoP RMS {rms * 1e3:.3f} mm, max {worst * 1e3:.3f} mm, "
        f"excursion {excursion * 1e3:.1f} mm"
    )
    assert rms < 0.5e-3


@pytest.mark.slow
def test_fast_trial_converges() -> None:
    profile = SinusoidProfile.from_degrees(fx=0.27, fy=0.27, mx_deg=12.0, my_deg=4.0)
    rms, worst, excursion = _difference(profile, 8.0)
    print(
        f"0.27 Hz, 12°/4°: CoP RMS {rms * 1e3:.3f} mm, max {worst * 1e3:.3f} mm, "
        f"excursion {excursion * 1e3:.1f} mm"
    )
    assert rms < 0.5e-3
    assert worst < 3e-3

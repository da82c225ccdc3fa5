"""The plant's true CoP stays inside the support polygon, also while a foot lifts off."""

from __future__ import annotations

import numpy as np

from harness.robot.nao import FSRS
from harness.trials.scenario import Scenario
from harness.trials.trial import run_trial


def test_true_cop_stays_between_the_contact_points_while_falling():
    # A violent fall (HGP only at 30°, seed 15): a foot lifts off while the load is nearly
    # gone. The damping of a separating compliant contact pulls for a moment; when those
    # negative forces entered the CoP's sum, the CoP was once 112 m away.
    r = run_trial("hgp", Scenario(fx=0.0333, fy=0.0333, mx=30, my=30), seed=15)
    ts = r.timeseries
    assert not r.summary["success"]
    cop = ts[["plant_cop_x_m", "plant_cop_y_m"]].to_numpy()
    valid = np.isfinite(cop).all(axis=1)
    assert valid.mean() > 0.9
    forces = ts[[f"plant_fsr_{n}_N" for n in FSRS]].to_numpy()
    assert (forces >= 0).all()
    # The FSR points of both soles span about x in [-0.03, 0.07] m and y in [-0.08, 0.08] m
    # around the ankles' midpoint; a tilted sole moves them by less than a centimetre here.
    assert np.abs(cop[valid, 1]).max() < 0.12
    assert cop[valid, 0].min() > -0.06 and cop[valid, 0].max() < 0.11

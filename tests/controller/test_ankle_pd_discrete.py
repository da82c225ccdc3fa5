"""The discrete action space can balance the robot: ankle-pd through the 121 actions."""

from __future__ import annotations

import numpy as np

from controller.ik import ACTIONS
from harness.trials.scenario import Scenario
from harness.trials.trial import Trial


def test_discrete_ankle_pd_stands_at_20_degrees_with_only_discrete_actions():
    """0.0333 Hz, 20° on both axes (the comparison scenario of the learned controllers), ten
    seeds, one of the 121 actions every 0.1 s (the default decision interval)."""
    trial = Trial("ankle-pd-discrete")
    assert trial.controller.get_value("decision_interval") == 0.1
    scenario = Scenario(fx=0.0333, fy=0.0333, mx=20, my=20)
    try:
        results = [trial.run(scenario, seed=s) for s in range(10)]
    finally:
        trial.close()
    for r in results:
        assert r.summary["success"], r.summary
        assert r.summary["cop_err_true_mean_m"] < 0.06
        frame = r.timeseries
        actions = frame[["controller_action_pitch_rad", "controller_action_roll_rad"]]
        d = np.abs(actions.to_numpy()[:, None, :] - ACTIONS[None, :, :]).sum(-1).min(-1)
        assert d.max() < 1e-12  # every action taken is one of the 121
        decisions = frame["time_s"][frame["controller_decision"].astype(bool)].to_numpy()
        np.testing.assert_allclose(np.diff(decisions), 0.1, atol=1e-9)  # one every 0.1 s

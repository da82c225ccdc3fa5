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


def _runs(controller: str, scenario: Scenario, seeds: range) -> list[dict]:
    trial = Trial(controller)
    try:
        return [trial.run(scenario, seed=s, timeseries=False).summary for s in seeds]
    finally:
        trial.close()


def test_aiming_one_interval_ahead_keeps_up_where_following_the_command_falls():
    """0.21 Hz roll at 20°: the follower that aims at the law's present command lags it by
    one interval and falls (3.1 s); aiming at the command extrapolated one interval ahead
    stands the whole trial (docs/decisions.md, "The action path at 0.1 s")."""
    scenario = Scenario(fx=0.21, fy=0.0, mx=20, my=20)
    plain = _runs("ankle-pd-discrete[decision_interval=0.1]", scenario, range(2))
    ahead = _runs("ankle-pd-discrete[decision_interval=0.1;lookahead=0.1]", scenario, range(2))
    assert not any(r["success"] for r in plain), plain
    assert all(r["success"] for r in ahead), ahead


def test_levels_crowded_toward_zero_lower_the_cop_error():
    """0.0333 Hz, 20°: the same follower with levels |x|² · 0.1 rad (finer near zero) has less
    CoP error than with the even levels, seed by seed (measured 28 against 35 mm)."""
    scenario = Scenario(fx=0.0333, fy=0.0333, mx=20, my=20)
    base = "ankle-pd-discrete[decision_interval=0.1;lookahead=0.1"
    even = _runs(base + "]", scenario, range(2))
    fine = _runs(base + ";level_exponent=2]", scenario, range(2))
    assert all(r["success"] for r in even + fine)
    worst_fine = max(r["cop_err_true_mean_m"] for r in fine)
    best_even = min(r["cop_err_true_mean_m"] for r in even)
    assert worst_fine < best_even - 0.003, (fine, even)

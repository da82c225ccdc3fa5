"""The ``hgp`` controller: table lookup, errors, and the comparison with ``random`` on the plant."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from controller.hgp import TABLE_ENV, HGPController, table_path
from controller.ik import ACTIONS, ik_targets
from gp.table import ActionTable, ReductionRule, reduce_actions
from harness.common.errors import HarnessError


def _table(path: Path, levels: int = 3) -> ActionTable:
    """A table whose best action at grid state i is i % 121, second best (i + 1) % 121."""
    m = levels**4
    costs = np.ones((m, len(ACTIONS)))
    idx = np.arange(m)
    costs[idx, idx % len(ACTIONS)] = 0.1
    costs[idx, (idx + 1) % len(ACTIONS)] = 0.2
    table, best, sizes = reduce_actions(costs, ReductionRule(k_max=3, k_min=2, margin=0.0))
    grid = np.stack([np.linspace(-1.0, 1.0, levels) * (d + 1) for d in range(4)])
    t = ActionTable(grid, ACTIONS.copy(), table, best, sizes, {"test": True})
    t.save(path)
    return t


def test_greedy_action_of_the_nearest_grid_state(tmp_path: Path):
    t = _table(tmp_path / "t.npz")
    c = HGPController(table=tmp_path / "t.npz")
    for state_hgp in ([0.9, -1.7, 0.2, 3.5], [-1.0, 0.1, 2.9, -0.3], [5.0, 5.0, -5.0, -5.0]):
        state = np.array([0.01, -0.02, *state_hgp])
        i = t.nearest_state(state_hgp)
        expected = ACTIONS[i % len(ACTIONS)]
        c.on_start()  # from the standing posture, one decision is an offset of its size
        for _ in range(round(c.decision_interval / c.step)):  # the whole ramp
            targets = c.control(0.0, state)
            assert (c.get_value("action_pitch"), c.get_value("action_roll")) == tuple(expected)
        np.testing.assert_allclose(c.offset.value, expected, atol=1e-15)
        assert targets == ik_targets(*c.offset.value)


def test_table_from_the_environment(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    _table(tmp_path / "env.npz")
    monkeypatch.setenv(TABLE_ENV, str(tmp_path / "env.npz"))
    assert table_path() == tmp_path / "env.npz"
    assert HGPController().table_file == tmp_path / "env.npz"
    assert table_path(tmp_path / "arg.npz") == tmp_path / "arg.npz"  # the argument wins


def test_missing_or_corrupt_table_says_how_to_make_one(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
):
    monkeypatch.setenv(TABLE_ENV, str(tmp_path / "none.npz"))
    with pytest.raises(HarnessError, match="harness train hgp"):
        HGPController()
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"\x00" * 64)
    with pytest.raises(HarnessError, match="not a readable artifact"):
        HGPController(table=bad)


def test_table_for_other_actions_is_refused(tmp_path: Path):
    t = _table(tmp_path / "t.npz")
    other = ActionTable(t.grid_levels, 2 * t.actions, t.table, t.costs, t.sizes, {})
    other.save(tmp_path / "other.npz")
    with pytest.raises(HarnessError, match="other actions"):
        HGPController(table=tmp_path / "other.npz")


# ---- on the plant: HGP only against random -------------------------------------------------------
# A lean table made in the test: 150 random-action episodes (one decision per 10 ms step,
# about 14 000 tuples), at most 60 tuples per action, short fits. The quick preset's table
# is bigger; this one keeps the test near a minute on 2 cores.
LEAN_EPISODES = 150
SEEDS = range(10)
STEP = 0.01  # s, the decision interval of this comparison


@pytest.fixture(scope="module")
def comparison(tmp_path_factory: pytest.TempPathFactory) -> dict[str, np.ndarray]:
    from gp.collect import CollectSettings, collect
    from gp.cost import CostSettings
    from gp.exact import FitSettings
    from gp.hgp import HGPSettings, build_table
    from harness.trials.scenario import Scenario
    from harness.trials.trial import Trial

    # The table's cost looks one decision ahead; this comparison keeps the decision at one
    # 10 ms step, where the estimator was measured to beat random (issue 7). At the default
    # 0.1 s it does not yet (filtered 0.0741 m against 0.0741 m, standing 0.84 s against
    # 1.07 s): a cost that looks further ahead is the HGP issue's work.
    data = collect(CollectSettings(episodes=LEAN_EPISODES, decision_interval=STEP), seed=0)
    settings = HGPSettings(
        n_max=60,
        n_fit=60,
        n_min=20,
        layer1_fit=FitSettings(iterations=100),
        layer2_fit_states=16,
        layer2_fit=FitSettings(iterations=100, init_lengthscale=2.0),
    )
    target = tuple(data.manifest["desired_cop_m"])
    result = build_table(
        data.states, data.action_index, data.cop_next_raw, ACTIONS, target, settings,
        CostSettings(), ReductionRule(), seed=0,
    )  # fmt: skip
    path = result.table.save(tmp_path_factory.mktemp("hgp") / "hgp_table.npz")
    scenario = Scenario(fx=0.0333, fy=0.0333, mx=20.0, my=20.0)
    rows: dict[str, np.ndarray] = {}
    for name in ("hgp", "random"):
        trial = Trial("random", controller_parameters={"decision_interval": STEP})
        if name == "hgp":  # not registered yet as an entry point: put it in by hand
            trial.controller = HGPController(name="controller", table=path)
            trial.controller_name = "hgp"
        try:
            summaries = [trial.run(scenario, seed=s, timeseries=False).summary for s in SEEDS]
        finally:
            trial.close()
        rows[name] = np.array(
            [
                (s["cop_err_true_mean_m"], s["cop_err_filtered_mean_m"], s["end_time_s"])
                for s in summaries
            ]
        )
    return rows


def test_hgp_beats_random_on_filtered_cop_error_and_stands_longer(comparison):
    """0.0333 Hz, 20° on both axes, 10 seeds. The controller sees, and its model predicts, the
    measured CoP; its filtered CoP error is lower than random's and it stays up longer.
    Measured (lean table): filtered 0.057 m vs 0.082 m, standing 1.05 s vs 0.68 s."""
    hgp, rnd = comparison["hgp"].mean(0), comparison["random"].mean(0)
    assert hgp[1] < rnd[1], (hgp, rnd)
    assert hgp[2] > rnd[2], (hgp, rnd)


def test_hgp_beats_random_on_true_cop_error(comparison):
    """The plant's true CoP error, by at least 5 %. Measured (lean table): 0.060 m vs 0.073 m.
    Both still fall within about a second (docs/decisions.md: the one-step cost picks the
    extreme actions), so counted over the whole 30 s with the error at the fall for the steps
    after it (Table 1's time-matched mean) HGP only is not better: 0.091 m vs 0.085 m."""
    hgp, rnd = comparison["hgp"].mean(0), comparison["random"].mean(0)
    assert hgp[0] < 0.95 * rnd[0], (hgp, rnd)

"""The ``hgp`` controller: table lookup, its state and interval, errors, and the shipped table
balancing on the plant."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from controller.hgp import (
    DEFAULT_TABLE,
    HGP_DECISION_INTERVAL,
    TABLE_ENV,
    HGPController,
    table_path,
)
from controller.ik import ACTIONS, ik_targets
from gp.state import COP_STATE
from gp.table import ActionTable, ReductionRule, reduce_actions
from harness.common.errors import HarnessError


def _table(path: Path, levels: int = 3, **kw) -> ActionTable:
    """A table whose best action at grid state i is i % 121, second best (i + 1) % 121."""
    m = levels**4
    costs = np.ones((m, len(ACTIONS)))
    idx = np.arange(m)
    costs[idx, idx % len(ACTIONS)] = 0.1
    costs[idx, (idx + 1) % len(ACTIONS)] = 0.2
    table, best, sizes = reduce_actions(costs, ReductionRule(k_max=3, k_min=2, margin=0.0))
    grid = np.stack([np.linspace(-1.0, 1.0, levels) * (d + 1) for d in range(4)])
    kw.setdefault("decision_interval", HGP_DECISION_INTERVAL)
    t = ActionTable(grid, ACTIONS.copy(), table, best, sizes, {"test": True}, **kw)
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


def test_cop_state_is_the_low_passed_error_beside_the_ankle_angles(tmp_path: Path):
    t = _table(tmp_path / "cop.npz", state_names=COP_STATE)
    c = HGPController(table=tmp_path / "cop.npz")
    c.on_start()
    c.set_value("cop_valid", True)
    d = c.cop_desired
    state = np.array([d[0] + 0.5, d[1] - 1.0, 0.3, 9.0, -0.7, 9.0])
    alpha = c.step / (t.cop_time_constant + c.step)
    for _ in range(round(c.decision_interval / c.step)):
        c.control(0.0, state)
    n = round(c.decision_interval / c.step)
    e_bar = np.array([0.5, -1.0]) * (1 - (1 - alpha) ** n)
    np.testing.assert_allclose(c.reader.e_bar, e_bar, rtol=1e-12)
    c.control(0.0, state)  # the next decision looks up [ē_x, q_Ap, ē_y, q_Ar]
    i = t.nearest_state([*c.reader.e_bar[:1], 0.3, *c.reader.e_bar[1:], -0.7])
    assert (c.get_value("action_pitch"), c.get_value("action_roll")) == tuple(ACTIONS[i % 121])


def test_a_decision_interval_other_than_the_tables_is_refused(tmp_path: Path):
    _table(tmp_path / "t.npz", decision_interval=0.2)
    c = HGPController(table=tmp_path / "t.npz")
    assert c.decision_interval == HGP_DECISION_INTERVAL  # the shipped table's, by default
    with pytest.raises(ValueError, match=r"made with decisions every 0.2 s; set decision_int"):
        c.on_start()


def test_an_ik_family_other_than_the_tables_is_refused(tmp_path: Path):
    _table(tmp_path / "t.npz", ik=1)
    c = HGPController(table=tmp_path / "t.npz")
    c.set_value("ik", 0)
    with pytest.raises(ValueError, match=r"made with IK family 1; set ik = 1"):
        c.on_start()
    c.set_value("ik", 1)
    c.on_start()  # the table's family is accepted


# ---- on the plant: the shipped table -------------------------------------------------------------
# The check of HGP only: it stands on a still, level platform (60 s) in every one of 10
# seeds (here), and at 0.0333 Hz, 20° on both axes (30 s) in at least 8 of 10 (in
# tests/reproduce/test_pretrained_comparison.py, from the Table 1 run that compares it). The
# table is the shipped one (`harness train hgp --preset quick --seed 0`), as `harness
# evaluate` uses it.
SEEDS = range(10)


def _hgp_trials(mx: float, duration: float) -> list[dict]:
    from harness.trials.scenario import Scenario
    from harness.trials.trial import Trial

    trial = Trial("hgp")
    try:
        scenario = Scenario(fx=0.0333, fy=0.0333, mx=mx, my=mx, duration=duration)
        return [trial.run(scenario, seed=s, timeseries=False).summary for s in SEEDS]
    finally:
        trial.close()


def test_shipped_hgp_stands_on_a_still_platform_in_every_seed():
    """Measured: 10 of 10 for 60 s (README, "Model-based estimator")."""
    assert table_path() == DEFAULT_TABLE
    rows = _hgp_trials(0.0, 60.0)
    assert [r["success"] for r in rows] == [True] * len(SEEDS), [r["end_time_s"] for r in rows]

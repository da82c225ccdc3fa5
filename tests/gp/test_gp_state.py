"""The HGP state spaces: the CoP low-pass, the state a controller reads, the table's record."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from controller.ik import ACTIONS
from gp.state import COP_STATE, PAPER_STATE, StateReader, lowpass_cop_error, state_space
from gp.table import ActionTable, ReductionRule, reduce_actions
from harness.common.errors import HarnessError

H = 0.01  # s, the communication step


def test_lowpass_is_a_first_order_filter_that_holds_while_the_cop_is_undefined():
    n, tau = 400, 0.25
    errors = np.tile([0.02, -0.01], (n, 1))
    valid = np.ones(n, dtype=bool)
    valid[100:150] = False
    out = lowpass_cop_error(errors, valid, H, tau)
    alpha = H / (tau + H)
    # a step from zero: after k valid steps the filter holds 1 - (1 - alpha)^k of it
    np.testing.assert_allclose(out[99], errors[0] * (1 - (1 - alpha) ** 100), rtol=1e-12)
    np.testing.assert_array_equal(out[100:150], np.repeat(out[99:100], 50, axis=0))
    np.testing.assert_allclose(out[-1], errors[0] * (1 - (1 - alpha) ** (n - 50)), rtol=1e-12)


def test_the_controller_reads_what_the_data_recorded_bit_for_bit():
    rng = np.random.default_rng(3)
    n = 250
    desired = (0.012, -0.004)
    states = rng.normal(0.0, 0.03, size=(n, 6))
    valid = rng.random(n) > 0.1
    errors = states[:, :2] - np.array(desired)
    recorded = lowpass_cop_error(errors, valid, H, 0.25)
    reader = StateReader(COP_STATE, 0.25)
    for k in range(n):
        reader.advance(states[k], bool(valid[k]), desired, H)
        v = reader.vector(states[k])
        assert (v[0], v[2]) == (recorded[k, 0], recorded[k, 1])
        assert (v[1], v[3]) == (states[k, 2], states[k, 4])
    reader.reset()
    np.testing.assert_array_equal(reader.e_bar, [0.0, 0.0])
    paper = StateReader(PAPER_STATE)
    np.testing.assert_array_equal(paper.vector(states[7]), states[7, 2:6])


def test_unknown_state_names_are_refused():
    assert state_space(COP_STATE) == "cop" and state_space(PAPER_STATE) == "paper"
    with pytest.raises(HarnessError, match="not a known state space"):
        state_space(("q_ap", "cop_x", "q_ar", "cop_y"))


def _table(**kw) -> ActionTable:
    m = 3**4
    costs = np.random.default_rng(0).random((m, len(ACTIONS)))
    table, best, sizes = reduce_actions(costs, ReductionRule(k_max=3, k_min=1))
    grid = np.stack([np.linspace(-1.0, 1.0, 3)] * 4)
    return ActionTable(grid, ACTIONS.copy(), table, best, sizes, {}, **kw)


def test_table_records_its_state_interval_and_time_constant(tmp_path: Path):
    t = _table(state_names=COP_STATE, decision_interval=0.5, cop_time_constant=0.3)
    back = ActionTable.load(t.save(tmp_path / "t.npz"))
    assert back.state_names == COP_STATE
    assert (back.decision_interval, back.cop_time_constant) == (0.5, 0.3)
    with pytest.raises(HarnessError, match="decision interval"):
        _table(decision_interval=0.0)
    with pytest.raises(HarnessError, match="not a known state space"):
        _table(state_names=("a", "b", "c", "d"))


def test_version_1_tables_are_read_as_the_paper_state_at_0_1_s(tmp_path: Path):
    path = _table().save(tmp_path / "v2.npz")
    with np.load(path, allow_pickle=False) as data:
        arrays = {
            k: data[k] for k in data.files if k not in ("decision_interval", "cop_time_constant")
        }
    arrays["version"] = np.array(1)
    np.savez(tmp_path / "v1.npz", **arrays)
    old = ActionTable.load(tmp_path / "v1.npz")
    assert old.state_names == PAPER_STATE and old.decision_interval == 0.1
    arrays["version"] = np.array(2)  # a version-2 file must carry its interval
    np.savez(tmp_path / "bad.npz", **arrays)
    with pytest.raises(HarnessError, match="lacks cop_time_constant, decision_interval"):
        ActionTable.load(tmp_path / "bad.npz")

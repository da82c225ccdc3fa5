"""Reduced action table: the reduction rule, the artifact, and the HGP on a known system."""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
import pytest

from controller.ik import ACTIONS
from gp.cost import CostSettings
from gp.exact import FitSettings
from gp.hgp import HGPSettings, build_table
from gp.table import ActionTable, ReductionRule, reduce_actions
from harness.common.errors import HarnessError


def _small_table(levels: int = 3, k: int = 4) -> ActionTable:
    rng = np.random.default_rng(0)
    m = levels**4
    costs = rng.random((m, len(ACTIONS)))
    table, best, sizes = reduce_actions(costs, ReductionRule(k_max=k, k_min=1, margin=0.05))
    grid = np.stack([np.linspace(-1.0 - d, 1.0 + d, levels) for d in range(4)])
    return ActionTable(grid, ACTIONS.copy(), table, best, sizes, {"note": "test"})


# ---- the reduction rule -----------------------------------------------------------------------
def test_reduction_rule_margin_caps_and_ties():
    costs = np.array(
        [
            [0.50, 0.10, 0.11, 0.30, 0.12, 0.10],  # tie at 0.10: lower index first
            [0.90, 0.20, 0.80, 0.85, 0.95, 0.99],  # one clear best, k_min fills up
            [0.10, 0.10, 0.10, 0.10, 0.10, 0.10],  # all within the margin, k_max caps
        ]
    )
    table, best, sizes = reduce_actions(costs, ReductionRule(k_max=4, k_min=2, margin=0.025))
    assert sizes.tolist() == [4, 2, 4]
    assert table[0].tolist() == [1, 5, 2, 4]
    assert table[1].tolist() == [1, 2, -1, -1]
    assert table[2].tolist() == [0, 1, 2, 3]
    assert np.isnan(best[1, 2:]).all()
    np.testing.assert_allclose(best[0], [0.10, 0.10, 0.11, 0.12])
    with pytest.raises(HarnessError):
        ReductionRule(k_max=2, k_min=3)


def test_actions_always_in_the_set_join_it_in_cost_order():
    costs = np.array(
        [
            [0.50, 0.10, 0.11, 0.30, 0.12, 0.10],  # 3 is forced in; 0 and 5 are members
            [0.90, 0.20, 0.80, 0.85, 0.95, 0.99],  # both forced ones join the k_min pair
            [0.10, 0.10, 0.10, 0.10, 0.10, 0.10],  # already members: nothing added
        ]
    )
    rule = ReductionRule(k_max=4, k_min=2, margin=0.025, always=(3, 0))
    table, best, sizes = reduce_actions(costs, rule)
    assert sizes.tolist() == [6, 4, 4]
    assert table[0].tolist() == [1, 5, 2, 4, 3, 0]
    assert table[1].tolist() == [1, 2, 3, 0, -1, -1]
    assert table[2].tolist() == [0, 1, 2, 3, -1, -1]
    np.testing.assert_allclose(best[1, :4], [0.20, 0.80, 0.85, 0.90])
    assert np.isnan(best[1, 4:]).all() and np.isnan(best[2, 4:]).all()
    with pytest.raises(HarnessError, match="beyond"):
        reduce_actions(costs, ReductionRule(always=(6,)))
    with pytest.raises(HarnessError, match="action indices"):
        ReductionRule(always=(-1,))


def test_small_actions_are_no_change_and_one_level_per_axis():
    from controller.ik import ACTION_LEVELS, NO_CHANGE, SMALL_ACTIONS

    step = ACTION_LEVELS[1] - ACTION_LEVELS[0]
    got = {tuple(np.round(ACTIONS[i] / step).astype(int)) for i in SMALL_ACTIONS}
    assert got == {(0, 0), (-1, 0), (1, 0), (0, -1), (0, 1)}
    assert SMALL_ACTIONS[0] == NO_CHANGE


# ---- the artifact -------------------------------------------------------------------------------
def test_round_trip_without_pickle(tmp_path: Path):
    t = _small_table()
    path = t.save(tmp_path / "table.npz")
    with np.load(path, allow_pickle=False) as data:  # no object arrays inside
        assert all(data[k].dtype != object for k in data.files)
    back = ActionTable.load(path)
    np.testing.assert_array_equal(back.table, t.table)
    np.testing.assert_array_equal(back.sizes, t.sizes)
    np.testing.assert_allclose(back.costs, t.costs.astype(np.float32))
    np.testing.assert_array_equal(back.grid_levels, t.grid_levels)
    assert back.provenance == {"note": "test"}
    assert back.best_action(5) == t.best_action(5)


def test_the_ik_family_round_trips_and_a_parallelogram_table_keeps_its_bytes(tmp_path: Path):
    t = _small_table()
    with np.load(t.save(tmp_path / "p.npz"), allow_pickle=False) as data:
        assert "ik" not in data.files  # tables made before the setting read the same
    assert ActionTable.load(tmp_path / "p.npz").ik == 0
    t.ik = 1
    assert ActionTable.load(t.save(tmp_path / "level.npz")).ik == 1
    with pytest.raises(HarnessError, match="IK family 2 is not one of"):
        _small_table().__class__(t.grid_levels, t.actions, t.table, t.costs, t.sizes, ik=2)


def _rewrite(src: Path, dst: Path, **changes) -> Path:
    with np.load(src, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    for key, value in changes.items():
        if value is None:
            arrays.pop(key)
        else:
            arrays[key] = value
    np.savez(dst, **arrays)
    return dst


def test_corrupt_artifacts_are_one_line_errors(tmp_path: Path):
    good = _small_table().save(tmp_path / "good.npz")
    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(b"not a zip file at all")
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(good.read_bytes()[:200])
    pickled = tmp_path / "pickled.npz"
    np.savez(pickled, format=np.array([{"a": 1}], dtype=object))
    cases = {
        garbage: "not a readable artifact",
        truncated: "not a readable artifact",
        pickled: "not a readable artifact",
        tmp_path / "missing.npz": "does not exist",
        _rewrite(good, tmp_path / "nokey.npz", sizes=None): "lacks sizes",
        _rewrite(good, tmp_path / "version.npz", version=np.array(99)): "version 99",
        _rewrite(good, tmp_path / "json.npz", provenance=np.array("{")): "not JSON",
        _rewrite(
            good, tmp_path / "index.npz", table=np.full((81, 4), 500, dtype=np.int16)
        ): "action indices",
        _rewrite(good, tmp_path / "shape.npz", sizes=np.ones(5, dtype=np.int16)): "do not fit",
    }
    for path, message in cases.items():
        with pytest.raises(HarnessError, match=message) as info:
            ActionTable.load(path)
        assert "\n" not in str(info.value)
    assert zipfile.is_zipfile(good)


def test_nearest_state_is_the_nearest_grid_point():
    t = _small_table(levels=5)
    grid = t.grid_states()
    rng = np.random.default_rng(1)
    states = rng.uniform(-4, 4, size=(300, 4))
    span = t.grid_levels[:, -1] - t.grid_levels[:, 0]
    for s in states:
        # Nearest in a scaled metric (any diagonal metric gives the same on this grid).
        brute = int((((grid - s) / span) ** 2).sum(1).argmin())
        assert t.nearest_state(s) == brute
    np.testing.assert_array_equal(t.nearest_states(states), [t.nearest_state(s) for s in states])


# ---- the HGP on a system with known linear dynamics ---------------------------------------------
A_TRUE = np.array([[0.06, 0.008, 0.0, 0.0], [0.0, 0.0, 0.10, 0.012]])  # m per rad, rad/s
B_TRUE = np.array([[0.10, 0.0], [0.01, 0.15]])  # m per rad of action
C0 = np.array([0.02, 0.0])
NOISE_SD = 3e-4
Z = (0.02, 0.0)


def _linear_data(per_action: int, seed: int):
    rng = np.random.default_rng(seed)
    n = len(ACTIONS) * per_action
    states = rng.uniform([-0.1, -0.5, -0.1, -0.5], [0.1, 0.5, 0.1, 0.5], size=(n, 4))
    action_index = rng.integers(len(ACTIONS), size=n)
    cop_next = C0 + states @ A_TRUE.T + ACTIONS[action_index] @ B_TRUE.T
    return states, action_index, cop_next + NOISE_SD * rng.standard_normal((n, 2))


def test_same_seed_same_table_and_a_different_seed_differs():
    states, action_index, cop_next = _linear_data(per_action=40, seed=1)
    settings = HGPSettings(
        n_max=35,
        n_fit=30,
        n_min=20,
        grid_levels=3,
        layer1_fit=FitSettings(iterations=20),
        layer2_fit_states=8,
        layer2_fit=FitSettings(iterations=20),
    )
    args = (states, action_index, cop_next, ACTIONS, Z, settings, CostSettings(), ReductionRule())
    a = build_table(*args, seed=3).table
    b = build_table(*args, seed=3).table
    c = build_table(*args, seed=4).table
    np.testing.assert_array_equal(a.table, b.table)
    np.testing.assert_array_equal(a.costs, b.costs)
    assert a.provenance == b.provenance
    assert not np.array_equal(a.costs, c.costs)  # the seed picks the subsets


def test_too_little_data_for_an_action_is_refused():
    states, action_index, cop_next = _linear_data(per_action=40, seed=2)
    keep = action_index != 7
    with pytest.raises(HarnessError, match="action 7 has 0 tuples"):
        build_table(
            states[keep], action_index[keep], cop_next[keep], ACTIONS, Z,
            HGPSettings(n_min=10), CostSettings(), ReductionRule(), seed=0,
        )  # fmt: skip


def test_unknown_preset_is_refused_before_any_simulation(tmp_path: Path):
    from click.testing import CliRunner

    from gp.train import get_preset
    from harness.cli.gp import hgp

    with pytest.raises(HarnessError, match="unknown HGP preset 'fast'; known presets: quick"):
        get_preset("fast")
    result = CliRunner().invoke(
        hgp, ["--preset", "fast", "--out", str(tmp_path / "out")], standalone_mode=False
    )
    assert isinstance(result.exception, HarnessError)
    assert not (tmp_path / "out").exists()

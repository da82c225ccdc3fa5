"""``harness reproduce fig4b`` and ``fig5``: learning curves over seeds from real training runs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from cli_helpers import assert_one_line_error, run_harness

from harness.reproduce.learning import (
    COLUMNS,
    DQN_ALONE,
    FIGURE_FREQUENCY_HZ,
    FIGURE_MAGNITUDE_DEG,
    HGP_ONLY,
    HYBRID,
    tenths,
)

TINY = ["--seeds", "2", "--episodes", "2", "--workers", "2"]


@pytest.fixture(scope="module")
def fig5(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("fig5") / "fig5"
    result = run_harness("reproduce", "fig5", *TINY, "--out", str(out))
    assert result.returncode == 0, result.stderr
    return out


def test_fig5_has_every_method_seed_and_episode(fig5: Path):
    table = pd.read_csv(fig5 / "fig5.csv")
    assert tuple(table.columns) == COLUMNS
    assert set(table["label"]) == {HYBRID, DQN_ALONE, HGP_ONLY}
    counts = table.groupby(["label", "seed"]).size()
    assert (counts == 2).all() and len(counts) == 6
    png = (fig5 / "fig5.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000


def test_fig5_rows_are_the_training_runs_own_curves(fig5: Path):
    table = pd.read_csv(fig5 / "fig5.csv")
    for label, folder in ((HYBRID, "hgp-dqn-lam0.6-seed1"), (DQN_ALONE, "dqn-lam0.6-seed1")):
        curve = pd.read_csv(fig5 / "runs" / folder / "curve.csv")
        mine = table[(table["label"] == label) & (table["seed"] == 1)]
        np.testing.assert_array_equal(mine["return"], curve["return"])
        np.testing.assert_array_equal(mine["cop_err_true_mean_m"], curve["cop_err_true_mean_m"])
    hybrid = table[table["label"] == HYBRID]
    alone = table[table["label"] == DQN_ALONE]
    assert hybrid["use_hgp"].all() and not alone["use_hgp"].any()


def test_hgp_only_rows_are_plain_trials_of_the_hgp_controller(fig5: Path):
    from controller.dqn_train import episode_seed
    from harness.trials.scenario import Scenario
    from harness.trials.trial import run_trial

    table = pd.read_csv(fig5 / "fig5.csv")
    row = table[(table["label"] == HGP_ONLY) & (table["seed"] == 0)].iloc[1]
    f, m = FIGURE_FREQUENCY_HZ, FIGURE_MAGNITUDE_DEG
    scenario = Scenario(fx=f, fy=f, mx=m, my=m, duration=30.0, max_duration=30.0)
    ref = run_trial("hgp-level", scenario, seed=episode_seed(0, 1), timeseries=False).summary
    assert row["end_time_s"] == pytest.approx(ref["end_time_s"])
    assert row["cop_err_true_mean_m"] == pytest.approx(ref["cop_err_true_mean_m"], rel=1e-12)


def test_runs_train_on_the_papers_scenario_from_the_first_episode(fig5: Path):
    import json

    for folder in ("hgp-dqn-lam0.6-seed0", "dqn-lam0.6-seed1"):
        preset = json.loads((fig5 / "runs" / folder / "manifest.json").read_text())["preset"]
        assert (preset["fx"], preset["fy"]) == (FIGURE_FREQUENCY_HZ, FIGURE_FREQUENCY_HZ)
        assert (preset["mx"], preset["my"]) == (FIGURE_MAGNITUDE_DEG, FIGURE_MAGNITUDE_DEG)
        assert preset["magnitude_min_deg"] is None and preset["curriculum_episodes"] == 0
        assert preset["ik"] == 1 and preset["dqn"]["epsilon_decay_steps"] == preset["max_steps"]


def test_epsilon_reaches_its_end_value_within_each_scales_runs():
    from harness.reproduce.learning import SCALES, Run, _preset

    run = Run(HYBRID, 0.6, True, True, 0)
    quick, paper = _preset(run, SCALES["quick"]), _preset(run, SCALES["paper"])
    assert quick.max_steps == quick.dqn.epsilon_decay_steps == 10_000
    # the paper's 322 episodes of up to 200 s hold at most 322 × 400 decisions of 0.5 s
    assert paper.max_steps == paper.dqn.epsilon_decay_steps == 322 * 400


def test_tenths_are_the_first_and_last_tenth_of_each_run_averaged_over_runs(fig5: Path):
    table = pd.DataFrame(
        {
            "label": ["a"] * 30 + ["b"] * 5,
            "seed": [0] * 20 + [1] * 10 + [0] * 5,
            "episode": [*range(20), *range(10), *range(5)],
            "cop_err_true_mean_m": [*np.arange(20.0), *np.arange(10.0, 0.0, -1.0), 1, 2, 3, 4, 5],
        }
    )
    got = tenths(table.sample(frac=1.0, random_state=0)).set_index("label")
    # a, seed 0: 20 episodes, tenths of 2 (0.5 and 18.5); seed 1: tenths of 1 (10 and 1)
    assert got.loc["a", "first_tenth_err_m"] == pytest.approx((0.5 + 10) / 2)
    assert got.loc["a", "last_tenth_err_m"] == pytest.approx((18.5 + 1) / 2)
    assert got.loc["b", "first_tenth_err_m"] == 1 and got.loc["b", "last_tenth_err_m"] == 5
    assert got.loc["a", "runs"] == 2 and got.loc["a", "episodes_mean"] == 15
    written = pd.read_csv(fig5 / "fig5_tenths.csv")
    assert set(written["label"]) == {HYBRID, DQN_ALONE, HGP_ONLY}


def test_rerun_continues_the_runs_instead_of_redoing_them(fig5: Path):
    before = (fig5 / "fig5.csv").read_text()
    stamp = (fig5 / "runs" / "hgp-dqn-lam0.6-seed0" / "weights.pt").stat().st_mtime_ns
    result = run_harness("reproduce", "fig5", *TINY, "--out", str(fig5))
    assert result.returncode == 0, result.stderr
    assert (fig5 / "fig5.csv").read_text() == before
    assert (fig5 / "runs" / "hgp-dqn-lam0.6-seed0" / "weights.pt").stat().st_mtime_ns == stamp


@pytest.mark.parametrize(
    ("figure", "args", "fragment"),
    [
        ("fig4b", ["--lambdas", "0,1.5"], "lambda = 1.5 must be within [0, 1]"),
        ("fig4b", ["--lambdas", "0,x"], "λ 'x' is not a number"),
        ("fig5", ["--lambda", "-1"], "lambda = -1 must be within [0, 1]"),
        ("fig5", ["--seeds", "0"], "--seeds 0 must be >= 1"),
        ("fig4b", ["--scale", "huge"], "huge"),
    ],
)
def test_bad_options_are_one_line_errors(tmp_path: Path, figure, args, fragment):
    out = tmp_path / "out"
    result = run_harness("reproduce", figure, *args, "--out", str(out))
    assert_one_line_error(result, fragment)
    assert not out.exists()

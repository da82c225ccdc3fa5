"""``harness reproduce fig4b`` and ``fig5``: learning curves over seeds from real training runs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from cli_helpers import assert_one_line_error, run_harness

from harness.reproduce.learning import COLUMNS, DQN_ALONE, HGP_ONLY, HYBRID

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
    from controller.dqn_train import episode_seed, make_preset
    from harness.trials.scenario import Scenario
    from harness.trials.trial import run_trial

    table = pd.read_csv(fig5 / "fig5.csv")
    p = make_preset("quick")
    row = table[(table["label"] == HGP_ONLY) & (table["seed"] == 0)].iloc[1]
    scenario = Scenario(fx=p.fx, fy=p.fy, mx=p.mx, my=p.my, duration=30.0, max_duration=30.0)
    ref = run_trial("hgp-level", scenario, seed=episode_seed(0, 1), timeseries=False).summary
    assert row["end_time_s"] == pytest.approx(ref["end_time_s"])
    assert row["cop_err_true_mean_m"] == pytest.approx(ref["cop_err_true_mean_m"], rel=1e-12)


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

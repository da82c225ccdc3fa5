"""The pretrained controllers against each other, from `harness reproduce table1` itself:
0.0333 Hz, 20° and Table 1's 30° on both axes, 20 seeds each (the comparison of issue 8, the
paper's Fig. 5 and Table 1).

`hgp-dqn` and `dqn` drive the level pelvis (ik = 1) and `hgp-level` is the hybrid's own table
alone; `hgp` is the parallelogram's table (ik = 0) and `ankle-pd` the classical controller
with its default (parallelogram) IK."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest
from cli_helpers import run_harness

CONTROLLERS = ("hgp-dqn", "hgp", "hgp-level", "dqn", "ankle-pd")


def _table1(tmp_path_factory: pytest.TempPathFactory, magnitude: int) -> Path:
    out: Path = tmp_path_factory.mktemp(f"table1_{magnitude}") / "t"
    result = run_harness(
        "reproduce", "table1", "--magnitude", str(magnitude), "--seeds", "20",
        "--controllers", ",".join(CONTROLLERS), "--out", str(out), "--quiet",
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    return out


def _ours(run: Path) -> pd.DataFrame:
    t = pd.read_csv(run / "table1.csv")
    return t[t["source"] == "ours"].set_index("controller")


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _table1(tmp_path_factory, 20)


@pytest.fixture(scope="module")
def table(run: Path) -> pd.DataFrame:
    return _ours(run)


@pytest.fixture(scope="module")
def table30(tmp_path_factory: pytest.TempPathFactory) -> pd.DataFrame:
    return _ours(_table1(tmp_path_factory, 30))


def test_hgp_stands_in_at_least_8_of_the_first_10_seeds(run: Path):
    """HGP only with the shipped table (the issue's check at 0.0333 Hz, 20°, 30 s). Measured:
    20 of 20 (README, "Model-based estimator")."""
    trials = pd.read_csv(run / "table1_trials.csv")
    hgp = trials[(trials["controller"] == "hgp") & (trials["seed"] < 10)]
    assert len(hgp) == 10 and (hgp["duration_s"] >= 30.0 - 1e-9).all(), hgp
    assert hgp["success"].sum() >= 8, hgp[["seed", "standing_time_s"]].to_dict("records")


def test_ankle_pd_stands_in_every_seed(table: pd.DataFrame):
    assert table.loc["ankle-pd", "success_rate"] == 1.0
    assert table.loc["ankle-pd", "n_trials"] == 20


def test_the_hybrid_stands_in_every_seed(table: pd.DataFrame):
    """The retrained hybrid stands in 20 of 20 seeds, as long as any other controller (the
    30 s trial is the most there is), and longer than its own table alone."""
    assert table.loc["hgp-dqn", "success_rate"] == 1.0
    assert table.loc["hgp-dqn", "n_trials"] == 20
    t = table["standing_time_mean_s"]
    assert t["hgp-dqn"] >= t.max() - 1e-9, t.to_dict()
    assert t["hgp-dqn"] > t["hgp-level"], t.to_dict()


def test_the_hybrid_has_the_least_cop_error(table: pd.DataFrame):
    """The paper's ordering, time-matched (a fall counts at the error at the fall): the
    fine-tuned hybrid has less CoP error than its own table alone (`hgp-level`), than the
    parallelogram table (`hgp`) and DQN(λ) alone, and no more than the classical `ankle-pd`.
    Measured: README, "What the learned controllers reach"."""
    err = table["cop_err_true_timematched_mean_m"]
    assert err["hgp-dqn"] < min(err["hgp-level"], err["hgp"], err["dqn"]), err.to_dict()
    assert err["hgp-dqn"] <= err["ankle-pd"], err.to_dict()


def test_at_30_degrees_the_hybrid_stands_in_every_seed_with_less_error_than_hgp_and_dqn(
    table30: pd.DataFrame,
):
    """Table 1's row (0.0333 Hz, ±30° on both axes): the hybrid stands in 20 of 20 seeds, as
    long as any other controller, with less time-matched CoP error than `hgp` and DQN(λ)
    alone and no more than `ankle-pd` (whose parallelogram falls at 30°). Its own table alone
    (`hgp-level`) has less error there: README, "What the learned controllers reach"."""
    assert table30.loc["hgp-dqn", "success_rate"] == 1.0
    assert table30.loc["hgp-dqn", "n_trials"] == 20
    assert (table30["magnitude_deg"] == 30).all()
    t = table30["standing_time_mean_s"]
    assert t["hgp-dqn"] >= t.max() - 1e-9, t.to_dict()
    err = table30["cop_err_true_timematched_mean_m"]
    assert err["hgp-dqn"] < min(err["hgp"], err["dqn"]), err.to_dict()
    assert err["hgp-dqn"] <= err["ankle-pd"], err.to_dict()

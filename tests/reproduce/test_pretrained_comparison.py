"""The pretrained controllers against each other, from `harness reproduce table1` itself:
0.0333 Hz, 20° on both axes, 20 seeds (the comparison of issue 8 and the paper's Fig. 5)."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest
from cli_helpers import run_harness

CONTROLLERS = ("hgp-dqn", "hgp", "dqn", "ankle-pd")


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out: Path = tmp_path_factory.mktemp("table1") / "t"
    result = run_harness(
        "reproduce", "table1", "--magnitude", "20", "--seeds", "20",
        "--controllers", ",".join(CONTROLLERS), "--out", str(out), "--quiet",
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    return out


@pytest.fixture(scope="module")
def table(run: Path) -> pd.DataFrame:
    t = pd.read_csv(run / "table1.csv")
    return t[t["source"] == "ours"].set_index("controller")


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


@pytest.mark.xfail(
    strict=True,
    reason="not reached: hgp-dqn 1.12 s, hgp 30.0 s (every seed, since its cop-state table at "
    "0.5 s decisions), dqn 1.77 s; hgp-dqn still uses the paper-state table at 0.1 s and has "
    "not been retrained on the new one (the hybrid's open issue)",
)
def test_the_hybrid_stands_longer_than_either_half(table: pd.DataFrame):
    """Fine-tuning helps over the HGP's table and over DQN(λ) with the same budget: the mean
    standing time."""
    t = table["standing_time_mean_s"]
    assert t["hgp-dqn"] > t["hgp"] > t["dqn"], t.to_dict()


@pytest.mark.xfail(
    strict=True,
    reason="not reached with the shipped weights: hgp-dqn falls in every seed after 1.12 s on "
    "average; its standing-phase true CoP error, 0.052 m, is not below hgp's 0.026 m, and "
    "ankle-pd's is 0.022 m (README, 'What the learned controllers reach')",
)
def test_the_hybrid_stands_everywhere_with_the_least_cop_error(table: pd.DataFrame):
    """The paper's ordering: hgp-dqn stands in every seed and has the lowest mean CoP error."""
    assert table.loc["hgp-dqn", "success_rate"] == 1.0
    err = table["cop_err_true_mean_m"]
    assert err["hgp-dqn"] < min(err["hgp"], err["dqn"], err["ankle-pd"]), err.to_dict()

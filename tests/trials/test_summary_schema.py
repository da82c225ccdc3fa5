"""The summary row has the columns the schema lists, in its order, and trials.csv follows it."""

from __future__ import annotations

from harness.sweeps.worker import TRIAL_COLUMNS
from harness.trials.scenario import Scenario
from harness.trials.schema import SUMMARY_COLUMNS
from harness.trials.trial import run_trial


def test_a_trial_writes_the_schema_columns_in_order() -> None:
    result = run_trial("hold", Scenario(mx=2.0, my=2.0, duration=0.05), seed=0)
    assert tuple(result.summary) == SUMMARY_COLUMNS
    assert ("trial_id", *(c for c in SUMMARY_COLUMNS if c != "profile")) == TRIAL_COLUMNS

"""Start-up: the standing reference run is cached on disk, and reading it back is exact."""

from __future__ import annotations

import pytest

import harness.trials.trial as trial_module
from harness.common.cache import CACHE_ENV


def test_standing_reference_is_cached_and_read_back_exactly(tmp_path, monkeypatch):
    monkeypatch.setenv(CACHE_ENV, str(tmp_path))
    compute = trial_module.desired_cop.__wrapped__  # without the in-process cache
    fresh = trial_module._standing_reference(0.01)
    first = compute(0.01)
    assert first == fresh
    files = list((tmp_path / "standing").glob("*.json"))
    assert len(files) == 1

    def must_not_run(step):
        raise AssertionError("the cached reference was not used")

    monkeypatch.setattr(trial_module, "_standing_reference", must_not_run)
    assert compute(0.01) == fresh  # bit for bit from the file
    # another step is another key: it would run again
    assert trial_module.standing_reference_key(0.005) != trial_module.standing_reference_key(0.01)
    with pytest.raises(AssertionError, match="not used"):
        compute(0.005)


def test_a_damaged_cache_file_is_recomputed(tmp_path, monkeypatch):
    monkeypatch.setenv(CACHE_ENV, str(tmp_path))
    key = trial_module.standing_reference_key(0.01)
    path = tmp_path / "standing" / f"{key}.json"
    path.parent.mkdir(parents=True)
    path.write_text("{not json")
    monkeypatch.setattr(trial_module, "_standing_reference", lambda step: (0.25, -0.5))
    assert trial_module.desired_cop.__wrapped__(0.01) == (0.25, -0.5)
    assert trial_module.desired_cop.__wrapped__(0.01) == (0.25, -0.5)  # rewritten, read back

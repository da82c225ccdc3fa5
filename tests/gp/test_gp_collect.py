"""Layer-1 data collection on the plant: the policies and what the manifest says they cover."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controller.ik import ACTION_LEVELS, ACTIONS
from gp.collect import CollectSettings, collect
from harness.common.errors import HarnessError, ParameterError

# 5 s episodes on a slow 10° platform: the stabilising baseline stands through them
SLOW = {"episode_length_s": 5.0, "frequency_hz": (0.0333, 0.0333), "magnitude_deg": (10.0, 10.0)}


@pytest.fixture(scope="module")
def perturbed():
    settings = CollectSettings(
        episodes=4, policy="perturbed-ankle-pd", perturb=0.3, perturb_levels=1, uniform=0.0,
        random_share=0.5, **SLOW,
    )  # fmt: skip
    return collect(settings, seed=3)


def test_the_perturbed_baseline_stands_where_random_actions_fall(perturbed):
    episodes = perturbed.manifest["episodes"]
    # random_share 0.5, interleaved evenly: episodes 1 and 3 take random actions
    assert [ep["random_actions"] for ep in episodes] == [False, True, False, True]
    baseline = [ep for ep in episodes if not ep["random_actions"]]
    random = [ep for ep in episodes if ep["random_actions"]]
    assert all(not ep["fallen"] and ep["end_time_s"] == pytest.approx(5.0) for ep in baseline)
    assert all(ep["fallen"] and ep["end_time_s"] < 5.0 for ep in random)
    # one tuple per 0.1 s decision but the last (its CoP at k + 1 is not recorded)
    assert all(ep["tuples"] == 49 for ep in baseline)
    # the baseline's decisions are small: ankle-pd's nearest level (within one level on this
    # slow platform) moved by at most one more
    rows = perturbed.episode == 0
    step = ACTION_LEVELS[1] - ACTION_LEVELS[0]
    assert np.abs(ACTIONS[perturbed.action_index[rows]]).max() <= 2 * step + 1e-12


def test_the_manifest_states_the_coverage(perturbed):
    m = perturbed.manifest
    cov = m["coverage"]
    total = sum(ep["end_time_s"] for ep in m["episodes"])
    standing = sum(ep["end_time_s"] for ep in m["episodes"] if not ep["fallen"])
    assert cov["robot_time_s"] == pytest.approx(total, abs=1e-3)
    assert cov["standing_share"] == pytest.approx(standing / total, abs=1e-4)
    for axis, magnitude in (("roll", 10.0), ("pitch", 10.0)):
        spread = cov[f"platform_{axis}_deg"]
        assert spread["min"] <= spread["p01"] <= spread["p50"] <= spread["p99"] <= spread["max"]
        # 5 s of a 30 s period from zero: the platform reaches sin(2π·0.0333·5)·10°
        reach = magnitude * math.sin(2 * math.pi * 0.0333 * 5.0)
        assert max(abs(spread["min"]), abs(spread["max"])) == pytest.approx(reach, rel=0.02)
    for key in ("offset_pitch_rad", "offset_roll_rad", "cop_error_x_mm", "cop_error_y_mm"):
        assert cov[key]["min"] < cov[key]["max"]


def test_bad_collection_settings_are_refused():
    with pytest.raises(ParameterError, match="not a collection policy"):
        CollectSettings(policy="greedy")
    with pytest.raises(HarnessError, match="shares"):
        CollectSettings(policy="perturbed-ankle-pd", perturb=0.8, uniform=0.3)
    with pytest.raises(HarnessError, match="random_share"):
        CollectSettings(random_share=1.5)
    with pytest.raises(HarnessError, match="episode length range"):
        CollectSettings(episode_length_range_s=(10.0, 5.0))

"""Every count and seed outside the sweeps has a stated bound too (harness.common.bounds):
refused at once in one line, exit status 2, nothing made."""

from __future__ import annotations

from pathlib import Path

import pytest
from cli_helpers import assert_one_line_error, run_harness

from harness.common.bounds import MAX_DECISIONS, MAX_EPISODES, MAX_SEED


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["evaluate", "--controller", "hold", "--seed", str(MAX_SEED + 1)],
         f"--seed {MAX_SEED + 1} is too large; seeds are at most {MAX_SEED}"),
        (["evaluate", "--controller", "hold", "--seed", "99999999999999999999"], "--seed"),
        (["train", "dqn", "--episodes", str(MAX_EPISODES + 1)],
         f"--episodes {MAX_EPISODES + 1} is too large; at most {MAX_EPISODES}"),
        (["train", "dqn", "--max-steps", str(10 * MAX_DECISIONS)], "--max-steps"),
        (["train", "dqn", "--seed", str(2**40)], "--seed"),
        (["train", "sb3", "--algo", "sac", "--envs", "100000"], "--envs 100000 is too large"),
        (["train", "sb3", "--algo", "ppo", "--timesteps", str(MAX_DECISIONS + 1)],
         "--timesteps"),
        (["train", "hgp", "--seed", str(MAX_SEED + 1)], "--seed"),
    ],
)  # fmt: skip
def test_counts_and_seeds_beyond_their_bound_are_refused_before_anything_is_made(
    tmp_path: Path, args: list[str], fragment: str
):
    out = tmp_path / "out"
    result = run_harness(*args, "--out", str(out), timeout=120)
    assert_one_line_error(result, fragment)
    assert not out.exists()

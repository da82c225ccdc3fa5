"""Sizes have bounds: every count of a sweep, and the trials its grid and seeds make, has a
stated upper limit, refused at once (one line naming it, exit status 2, no folder made)
rather than found by running out of memory or time."""

from __future__ import annotations

import time

import pytest
from cli_helpers import assert_one_line_error, run_harness
from sweep_helpers import checksums

import harness
from harness.common.cpus import cpu_count
from harness.sweeps import limits
from harness.sweeps.orchestrate import SweepOptions, bandwidth, magnitude

SMALL = ["--fx", "0.1", "--fy", "0.1", "--mx", "5", "--my", "5", "--duration", "0.5",
         "--executor", "serial", "--quiet"]  # fmt: skip
WORKERS = limits.MAX_WORKERS_PER_CPU * cpu_count()

CASES = [
    (["bandwidth", "--seeds", "1000000000"], "--seeds 1000000000 is too many; at most 10000"),
    (["bandwidth", "--seeds", "2", "--first-seed", "2147483647"],
     "--first-seed 2147483647 with --seeds 2 ends at seed 2147483648; seeds are at most"),
    (["bandwidth", "--workers", "100000"], f"--workers 100000 is too many for this machine; "
     f"at most {WORKERS}"),
    (["bandwidth", "--fx", "0:5:0.001", "--fy", "0:5:0.001", "--seeds", "1"],
     "5001 f_x × 5001 f_y × 1 seeds = 25010001 trials (from --fx, --fy and --seeds); at most "
     "100000 in one sweep"),
    (["bandwidth", "--fx", "0:0.27:0.03", "--fy", "0:0.27:0.03", "--seeds", "5000"],
     "10 f_x × 10 f_y × 5000 seeds = 500000 trials"),
    (["bandwidth", "--adaptive", "--coarse-step", "1000000000"],
     "--coarse-step 1000000000 is out of range; allowed: 1 to 100000"),
    (["bandwidth", "--connect-timeout", "1e9"], "--connect-timeout 1e+09 s is out of range"),
    (["bandwidth", "--max-duration", "1e9"], "--max-duration 1e+09 s is out of range; allowed: "
     "more than 0, up to 3600 s"),
    (["magnitude", "--axis", "pitch", "--seeds", "1000"],
     "× 1000 seeds × 9 probes = 7056000 trials (from --fx, --fy, --seeds and --tol-deg)"),
    (["magnitude", "--axis", "roll", "--tol-deg", "1e-12"], "--tol-deg 1e-12 is too fine"),
    (["frequency-scan", "--samples", "100000"], "--samples 100000 is out of range; allowed: "
     "1 to 10000"),
    (["frequency-scan", "--samples", "10000", "--seeds", "200"],
     "--samples 10000 × 1800 trials = 18000000 CoP samples; at most 1000000"),
    (["reproduce", "fig8", "--seeds", "1000000000"], "--seeds 1000000000 is too many"),
    (["reproduce", "table1", "--seed", "2147483647", "--seeds", "3"],
     "--seed 2147483647 with --seeds 3 ends at seed"),
    (["reproduce", "fig4b", "--seeds", "1000000000"], "--seeds 1000000000 is out of range; "
     "allowed: 1 to 10000"),
    (["reproduce", "fig5", "--episodes", "1000000000"], "--episodes 1000000000 is out of range"),
    (["reproduce", "fig5", "--workers", "100000"], "--workers 100000 is too many"),
]  # fmt: skip


@pytest.mark.parametrize(("args", "fragment"), CASES, ids=[" ".join(a) for a, _ in CASES])
def test_a_size_above_its_bound_is_refused_at_once(tmp_path, args, fragment):
    out = tmp_path / "new"
    start = time.perf_counter()
    quiet = [] if args[1:2] in (["fig4b"], ["fig5"]) else ["--quiet"]  # learning: no bar
    result = run_harness(*args, "--out", str(out), *quiet, timeout=120)
    assert_one_line_error(result, fragment)
    assert time.perf_counter() - start < 60  # refused, not run (nor allocated)
    assert not out.exists()


def test_a_bound_on_resume_leaves_the_folder_alone(tmp_path):
    out = tmp_path / "done"
    result = run_harness("bandwidth", *SMALL, "--seeds", "1", "--out", str(out))
    assert result.returncode == 0, result.stderr
    before = checksums(out)
    for extra, fragment in [
        (["--seeds", "1000000000"], "--seeds 1000000000 is too many"),
        (["--seeds", "1", "--workers", "100000"], "--workers 100000 is too many"),
    ]:
        result = run_harness("bandwidth", *SMALL, *extra, "--resume", str(out))
        assert_one_line_error(result, fragment)
    assert checksums(out) == before


def test_the_library_states_the_same_bounds(tmp_path):
    with pytest.raises(harness.ParameterError, match=r"^seeds has 10001 seeds; at most 10000"):
        SweepOptions(seeds=list(range(10_001)))
    with pytest.raises(harness.ParameterError, match=r"seed 2147483648 is out of range"):
        SweepOptions(seeds=[2**31])
    with pytest.raises(harness.ParameterError, match=r"^workers 100000 is too many"):
        SweepOptions(workers=100_000)
    # An existing cluster's workers are its own: no bound from this machine.
    assert SweepOptions(executor="dask", scheduler="tcp://x:1", workers=100_000).workers
    options = SweepOptions(seeds=list(range(2000)), out=tmp_path / "big")
    with pytest.raises(harness.ParameterError, match=r"= 200000 trials \(from fx, fy and seeds"):
        bandwidth(options, "0:0.09:0.01", "0:0.09:0.01")
    with pytest.raises(harness.ParameterError, match=r"probes = .* \(from fx, fy, seeds and tol"):
        magnitude(options, "pitch", "0:0.09:0.01", "0.1", tol_deg=0.01)
    assert not (tmp_path / "big").exists()

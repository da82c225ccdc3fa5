"""Bad input to the sweep commands: one line, exit status 2, and nothing in DIR touched."""

from __future__ import annotations

import json

import pytest
from cli_helpers import assert_one_line_error, run_harness
from sweep_helpers import snapshot

TINY = ["--fx", "0.1", "--fy", "0.1", "--mx", "5", "--my", "5", "--seeds", "1",
        "--duration", "0.5", "--executor", "serial", "--quiet"]  # fmt: skip


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A finished one-trial sweep (plus a file of the user's) that refused runs must not touch."""
    out = tmp_path_factory.mktemp("sweep") / "done"
    result = run_harness("bandwidth", *TINY, "--out", str(out))
    assert result.returncode == 0, result.stderr
    (out / "notes.txt").write_text("mine\n")
    return out


BAD = [
    (["bandwidth", "--fx", "0:1"], "2 parts"),
    (["bandwidth", "--fy", "a:b:c"], "'a' is not a number"),
    (["bandwidth", "--fx", "0:0.2:0"], "step 0 must be > 0"),
    (["bandwidth", "--fx", "0.2:0.1:0.01"], "below the start"),
    (["bandwidth", "--fx", "-0.1:0.1:0.1"], "frequency -0.1 Hz is out of range"),
    (["bandwidth", "--fy", "0:5.5:0.5"], "frequency 5.5 Hz is out of range"),
    (["frequency-scan", "--fx", "6"], "frequency 6 Hz is out of range"),
    (["bandwidth", "--mx", "61"], "magnitude 61 deg is out of range"),
    (["magnitude", "--axis", "roll", "--other-deg", "-70"], "magnitude -70 deg"),
    (["magnitude", "--axis", "roll", "--max-deg", "75"], "magnitude 75 deg"),
    (["magnitude", "--axis", "roll", "--tol-deg", "0"], "--tol-deg"),
    (["magnitude", "--axis", "yaw"], "'yaw' is not one of"),
    (["bandwidth", "--seeds", "0"], "--seeds 0 must be >= 1"),
    (["bandwidth", "--seeds", "-3"], "--seeds -3 must be >= 1"),
    (["bandwidth", "--workers", "0"], "--workers 0 must be >= 1"),
    (["bandwidth", "--duration", "0"], "--duration"),
    (["bandwidth", "--controller", "nope"], "unknown controller 'nope'"),
    (["bandwidth", "--executor", "threads"], "'threads' is not one of"),
    (["bandwidth", "--scheduler", "tcp://127.0.0.1:9"], "--scheduler needs --executor dask"),
]


@pytest.mark.parametrize(("args", "fragment"), BAD, ids=[" ".join(a) for a, _ in BAD])
def test_bad_options_are_refused_before_anything_is_written(tmp_path, args, fragment):
    out = tmp_path / "new"
    result = run_harness(*args, "--out", str(out), "--quiet")
    assert_one_line_error(result, fragment)
    assert not out.exists()


def test_a_non_empty_out_is_refused_and_left_alone(finished):
    before = snapshot(finished)
    result = run_harness("bandwidth", *TINY, "--out", str(finished))
    assert_one_line_error(result, "is not empty", "--resume")
    assert snapshot(finished) == before


def test_bad_options_on_resume_leave_the_folder_alone(finished):
    before = snapshot(finished)
    cases = [
        (["bandwidth", *TINY, "--fx", "0:1"], "2 parts"),
        (["bandwidth", *TINY, "--seeds", "2"], "seeds = [0]"),  # another config
        (["magnitude", "--axis", "pitch", *TINY[:4], *TINY[8:]], "holds a 'bandwidth' sweep"),
    ]
    for args, fragment in cases:
        assert_one_line_error(run_harness(*args, "--resume", str(finished)), fragment)
    assert snapshot(finished) == before


def test_an_unreachable_scheduler_is_one_line_and_touches_nothing(finished, tmp_path):
    before = snapshot(finished)
    # Port 9 (discard) on loopback: nothing listens there.
    args = ["bandwidth", *TINY, "--executor", "dask", "--scheduler", "tcp://127.0.0.1:9",
            "--connect-timeout", "2"]  # fmt: skip
    result = run_harness(*args, "--resume", str(finished), timeout=120)
    assert_one_line_error(result, "cannot reach the Dask scheduler", "127.0.0.1:9")
    assert snapshot(finished) == before
    fresh = tmp_path / "fresh"
    assert_one_line_error(run_harness(*args, "--out", str(fresh), timeout=120), "cannot reach")
    assert not fresh.exists()


def test_resume_of_a_folder_that_is_no_sweep(tmp_path):
    (tmp_path / "x.txt").write_text("x")
    result = run_harness("bandwidth", *TINY, "--resume", str(tmp_path))
    assert_one_line_error(result, "no manifest.json")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.txt"]


def test_the_finished_sweep_is_complete(finished):
    manifest = json.loads((finished / "manifest.json").read_text())
    assert manifest["status"] == "complete"
    assert manifest["seeds"] == [0]

"""The process executor, the store and the runner: retries, errors, Ctrl-C, torn rows."""

from __future__ import annotations

import json
import os
import signal
from pathlib import Path

import pandas as pd
import pytest
from cli_helpers import run_harness
from sweep_helpers import STANDING, read_trials, start_harness, wait_for_rows

from harness.common.cpus import local_cpus
from harness.sweeps.process_pool import ProcessExecutor
from harness.sweeps.progress import Progress
from harness.sweeps.runner import Runner
from harness.sweeps.specs import TrialSpec
from harness.sweeps.store import SweepStore
from harness.sweeps.tables import TableError
from harness.sweeps.worker import TRIAL_COLUMNS, WorkOptions, error_row


def standing_specs(n: int) -> list[TrialSpec]:
    return [TrialSpec(0.1, 0.05, 8.0, 8.0, seed, "hold", duration=4.0) for seed in range(n)]


def test_a_killed_process_worker_has_only_its_trial_retried():
    specs = standing_specs(6)
    executor = ProcessExecutor(2, WorkOptions())
    done = []
    with executor:
        for spec in specs:
            executor.submit(spec)
        first = executor.wait()
        done += first
        # The other worker is in the middle of a trial now: kill it.
        victim = next(p for p in executor.worker_pids() if p != first[0].pid)
        os.kill(victim, signal.SIGKILL)
        while executor.pending:
            done += executor.wait()
        assert victim not in executor.worker_pids()
    assert sorted(o.spec for o in done) == sorted(specs)  # every trial, once
    assert all(o.row["status"] == "ok" for o in done)
    assert executor.retried == 1
    print(f"retried {executor.retried} trial after killing worker {victim}")


def test_a_trial_that_raises_is_recorded_and_the_sweep_goes_on(tmp_path):
    good = standing_specs(1)[0]
    bad = TrialSpec(7.5, 0.05, 8.0, 8.0, 0, "hold", duration=1.0)  # 7.5 Hz: Scenario refuses it
    store = SweepStore.create(tmp_path / "s", "test", {"x": 1}, [0], "test")
    with store, ProcessExecutor(1, WorkOptions()) as executor:
        runner = Runner(store, executor, Progress(quiet=True))
        rows = runner.run_all([bad, good])
    assert rows[good]["status"] == "ok"
    assert rows[bad]["status"] == "error"
    assert "fx = 7.5 Hz is out of range" in rows[bad]["message"]
    table = pd.read_csv(tmp_path / "s" / "trials.csv")
    assert list(table.columns) == list(TRIAL_COLUMNS)
    assert sorted(table["status"]) == ["error", "ok"]


def test_a_torn_last_row_is_dropped_and_a_duplicate_refused(tmp_path):
    root = tmp_path / "s"
    store = SweepStore.create(root, "test", {"x": 1}, [0], "test")
    spec = standing_specs(1)[0]
    store.append(error_row(spec, "error", "a row of the sweep"))
    store.close()
    with open(root / "trials.csv", "a") as f:
        f.write("hold_fx0.2_fy0.2_mx8_my8_s0,fx=0.2Hz fy")  # a write cut by a crash
    again = SweepStore.resume(root, "test", {"x": 1})
    with again:
        assert list(again.known) == [spec.trial_id]
        assert len(again.trials()) == 1
        again.append(error_row(spec, "error", "the same trial again"))  # never done by a run
    assert (root / "trials.csv").read_text().endswith("\n")
    with pytest.raises(
        TableError, match=r"trials.csv line 3, column trial_id: .* is there already"
    ):
        SweepStore.resume(root, "test", {"x": 1})


def test_ctrl_c_leaves_a_valid_partial_result_that_resumes(tmp_path):
    out = tmp_path / "sigint"
    args = ["bandwidth", *STANDING, "--executor", "process", "--workers", "2", "--quiet"]
    proc = start_harness(*args, "--out", str(out))
    wait_for_rows(out, 3, proc)
    proc.send_signal(signal.SIGINT)  # what Ctrl-C does to the parent
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert stderr.strip().splitlines()[-1] == "harness: interrupted"
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "interrupted"
    assert manifest["runs"][0]["status"] == "interrupted"
    partial = read_trials(out)  # readable by pandas, whole rows
    assert 3 <= len(partial) < 12 and partial["trial_id"].is_unique
    assert manifest["runs"][0]["trials_run"] == len(partial)

    result = run_harness(*args, "--resume", str(out), timeout=300)
    assert result.returncode == 0, result.stderr
    assert f"{12 - len(partial)} run now, {len(partial)} from the folder" in result.stdout
    trials = read_trials(out)
    assert len(trials) == 12 and trials["trial_id"].is_unique
    # Rows of the interrupted run are kept as they were.
    kept = trials.set_index("trial_id").loc[partial["trial_id"]].reset_index()
    pd.testing.assert_frame_equal(kept, partial)
    assert sorted(Path(out).iterdir()) == sorted(
        out / n
        for n in (".sweep.lock", "bandwidth.png", "cells.csv", "manifest.json", "trials.csv")
    )


def test_a_trial_whose_worker_keeps_dying_is_recorded_as_lost():
    specs = standing_specs(4)
    executor = ProcessExecutor(2, WorkOptions(), max_attempts=1)  # give up at the first death
    done = []
    with executor:
        for spec in specs:
            executor.submit(spec)
        first = executor.wait()
        done += first
        victim = next(p for p in executor.worker_pids() if p != first[0].pid)
        os.kill(victim, signal.SIGKILL)
        while executor.pending:
            done += executor.wait()
    lost = [o for o in done if o.row["status"] == "worker-lost"]
    assert len(lost) == 1 and len(done) == 4
    assert "the worker died 1 time running" in lost[0].row["message"]
    assert lost[0].row["success"] is False
    assert executor.retried == 0


@pytest.mark.skipif(len(local_cpus()) < 2, reason="needs two CPUs")
def test_each_process_worker_gets_its_own_cpu():
    # The plant pins its solver thread to the CPU a trial starts on; two workers must not
    # end up sharing one.
    with ProcessExecutor(2, WorkOptions()) as executor:
        executor.submit(standing_specs(1)[0])
        executor.wait()  # the workers are up and have run their first lines
        cpus = [sorted(os.sched_getaffinity(pid)) for pid in executor.worker_pids()]
    assert sorted(cpus) == [[local_cpus()[0]], [local_cpus()[1]]]

"""Sweeps on a real Dask LocalCluster (worker processes on loopback), against serial runs.

* the same seeds give the same rows as the serial executor;
* a worker killed mid-sweep: its trial is re-run elsewhere, every trial is recorded once, and
  the death is counted (``retried_after_worker_death``) with a warning line;
* the whole sweep (CLI, its own LocalCluster) killed with SIGKILL, then resumed: every trial
  exactly once, and the resumed rows are those of an uninterrupted run.
"""

from __future__ import annotations

import json
import logging
import os
import signal

import pytest
from cli_helpers import run_harness
from sweep_helpers import (
    MIXED,
    STANDING,
    count_rows,
    kill_group,
    read_trials,
    start_harness,
    wait_for_rows,
)

distributed = pytest.importorskip("distributed")


@pytest.fixture(scope="module")
def cluster():
    cluster = distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
        silence_logs=logging.ERROR,
    )
    client = distributed.Client(cluster)
    yield cluster, client
    client.close()
    cluster.close()


@pytest.fixture(scope="module")
def serial_standing(tmp_path_factory):
    out = tmp_path_factory.mktemp("serial") / "standing"
    result = run_harness(
        "bandwidth", *STANDING, "--executor", "serial", "--quiet", "--out", str(out)
    )
    assert result.returncode == 0, result.stderr
    return read_trials(out)


def test_dask_gives_the_rows_of_the_serial_executor(cluster, tmp_path):
    _, client = cluster
    address = client.scheduler.address
    outs = {}
    for name, extra in {
        "serial": ["--executor", "serial"],
        "dask": ["--executor", "dask", "--scheduler", address],
    }.items():
        outs[name] = tmp_path / name
        result = run_harness("bandwidth", *MIXED, *extra, "--quiet", "--out", str(outs[name]))
        assert result.returncode == 0, result.stderr
    serial, dask = read_trials(outs["serial"]), read_trials(outs["dask"])
    assert len(serial) == 8 and serial["trial_id"].is_unique
    assert set(serial["success"]) == {True, False}  # the grid has both outcomes
    assert serial.equals(dask)
    manifest = json.loads((outs["dask"] / "manifest.json").read_text())
    assert manifest["runs"][0]["executor"] == "dask"
    assert manifest["runs"][0]["workers"] == 2


def test_a_worker_killed_mid_sweep_has_its_trials_rerun(cluster, tmp_path, serial_standing):
    _, client = cluster
    out = tmp_path / "killed"
    proc = start_harness(
        "bandwidth", *STANDING, "--executor", "dask", "--scheduler", client.scheduler.address,
        "--quiet", "--out", str(out),
    )  # fmt: skip
    wait_for_rows(out, 2, proc)
    pids = client.run(os.getpid)
    assert len(pids) == 2
    busy = next(w for w, keys in client.processing().items() if keys)  # one trial at a time
    os.kill(pids[busy], signal.SIGKILL)  # the nanny starts a new worker; the scheduler re-runs
    _, stderr = proc.communicate(timeout=300)
    assert proc.returncode == 0, stderr
    assert count_rows(out) == 12  # rewritten sorted at the end: every trial once
    trials = read_trials(out)
    assert trials["trial_id"].is_unique
    assert (trials["status"] == "ok").all()
    assert trials.equals(serial_standing)
    # The death is recorded as under the process executor: counted, and one warning line.
    run = json.loads((out / "manifest.json").read_text())["runs"][0]
    assert run["retried_after_worker_death"] == 1
    warnings = [line for line in stderr.splitlines() if "a dask worker died" in line]
    assert len(warnings) == 1 and "; run again" in warnings[0], stderr
    # the nanny restarts the killed worker (it imports the plant again: slow on a busy machine)
    client.wait_for_workers(2, timeout=300)
    assert pids[busy] not in client.run(os.getpid).values()


def test_a_killed_dask_worker_has_only_its_trial_retried(cluster):
    """As tests/sweeps/test_sweep_process.py's: the trial the dead worker ran, once."""
    from harness.sweeps.dask_pool import DaskExecutor
    from harness.sweeps.specs import TrialSpec
    from harness.sweeps.worker import WorkOptions

    _, client = cluster
    client.wait_for_workers(2, timeout=300)
    # The first trial is short, the second long: its worker is still at it when killed.
    specs = [TrialSpec(0.1, 0.05, 8.0, 8.0, seed, "hold", duration=d)
             for seed, d in enumerate([0.5, 8.0, 1.0, 1.0, 1.0])]  # fmt: skip
    executor = DaskExecutor(2, WorkOptions(), address=client.scheduler.address)
    done = []
    with executor:
        for seed in (10, 11):  # one trial on each worker first: both have built their loop
            executor.submit(TrialSpec(0.1, 0.05, 8.0, 8.0, seed, "hold", duration=0.2))
        while executor.pending:
            executor.wait()
        for spec in specs:
            executor.submit(spec)
        assert executor.pending == 5
        done += executor.wait()
        victim = next(p for p in executor.worker_pids() if p != done[0].pid)
        os.kill(victim, signal.SIGKILL)
        while executor.pending:
            done += executor.wait()
    assert sorted(o.spec for o in done) == sorted(specs)  # every trial, once
    assert all(o.row["status"] == "ok" for o in done)
    assert executor.retried == 1
    client.wait_for_workers(2, timeout=300)


def test_a_sweep_killed_with_sigkill_resumes_with_every_trial_once(tmp_path, serial_standing):
    out = tmp_path / "sigkill"
    args = ["bandwidth", *STANDING, "--executor", "dask", "--workers", "2", "--quiet"]
    proc = start_harness(*args, "--out", str(out))
    done = wait_for_rows(out, 3, proc)
    kill_group(proc)  # the CLI, its scheduler and its LocalCluster's workers at once
    partial = read_trials(out)
    assert 3 <= len(partial) < 12 and partial["trial_id"].is_unique
    assert json.loads((out / "manifest.json").read_text())["status"] == "running"

    result = run_harness(*args, "--resume", str(out), timeout=300)
    assert result.returncode == 0, result.stderr
    reused = int(result.stdout.split(" run now, ")[1].split(" from the folder")[0])
    assert reused == len(partial) >= done
    trials = read_trials(out)
    assert len(trials) == 12 and trials["trial_id"].is_unique
    assert trials.equals(serial_standing)
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "complete"
    assert [r["status"] for r in manifest["runs"]] == ["killed", "complete"]


def test_our_local_cluster_puts_each_worker_on_its_own_cpu():
    from harness.common.cpus import local_cpus
    from harness.sweeps.dask_pool import DaskExecutor
    from harness.sweeps.worker import WorkOptions

    if len(local_cpus()) < 2:
        pytest.skip("needs two CPUs")
    with DaskExecutor(2, WorkOptions()) as executor:
        masks = executor.client.run(lambda: sorted(os.sched_getaffinity(0)))
    assert sorted(masks.values()) == [[local_cpus()[0]], [local_cpus()[1]]]

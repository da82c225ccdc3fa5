"""The Dask executor: trials as tasks on an existing scheduler or on a LocalCluster.

A worker's death is recorded as the process executor records it: each trial the dead worker
was running is run again (``retried``, the manifest's ``retried_after_worker_death``) and a
warning line says so. Dask re-runs the task itself; how often a worker died under it is the
scheduler's count of the task (``TaskState.suspicious``), read when the trial comes back.
So that only the trial a worker was running counts, never one merely queued behind it, no
more trials are handed to the cluster than it has threads: each worker holds one at a time,
as each process worker does.
"""

from __future__ import annotations

import collections
import contextlib
import logging
import os
from collections.abc import Callable
from typing import Any

from distributed.diagnostics.plugin import WorkerPlugin

from harness.common.cpus import local_cpus, pin_process
from harness.common.errors import ParameterError
from harness.sweeps.executor import MAX_ATTEMPTS, Executor, lost_outcome
from harness.sweeps.specs import TrialSpec
from harness.sweeps.worker import Outcome, WorkOptions, error_row, run_spec

log = logging.getLogger(__name__)


class PinWorkers(WorkerPlugin):
    """LocalCluster worker ``k`` (its name) runs on the k-th CPU; restarted workers too (the
    scheduler hands plugins to every worker that joins). See :func:`pin_process` for why."""

    name = "harness-pin-cpus"

    def __init__(self, cpus: list[int]) -> None:
        self.cpus = list(cpus)

    def setup(self, worker: Any) -> None:
        try:
            index = int(str(worker.name))
        except ValueError:
            return  # not a LocalCluster worker of ours: leave it alone
        pin_process(self.cpus[index % len(self.cpus)])


class DaskExecutor(Executor):
    """Trials as Dask tasks: an existing scheduler (``address``) or a LocalCluster.

    The scheduler re-runs the tasks of a worker that died (up to ``allowed-failures``; then
    the trial is recorded as ``worker-lost``). Each worker process keeps its own closed loop
    per controller, as in the process executor.
    """

    name = "dask"

    def __init__(
        self,
        workers: int,
        options: WorkOptions,
        address: str | None = None,
        timeout_s: float = 10.0,
        max_attempts: int = MAX_ATTEMPTS,
    ) -> None:
        super().__init__(workers, options)
        self.address = address
        self.timeout_s = timeout_s
        self.max_attempts = max_attempts
        self.client: Any = None
        self.cluster: Any = None
        self._futures: dict[Any, TrialSpec] = {}
        self._queue: collections.deque[TrialSpec] = collections.deque()
        self._slots = max(1, workers)  # trials handed to the cluster at once: its threads

    def start(self) -> None:
        import dask
        from distributed import Client, LocalCluster

        if not logging.getLogger().isEnabledFor(logging.INFO):
            # Dask logs every connection at INFO; a sweep reports through its progress bar.
            logging.getLogger("distributed").setLevel(logging.ERROR)
        if self.address is not None:
            try:
                self.client = Client(self.address, timeout=f"{self.timeout_s}s")
            except (OSError, TimeoutError, ValueError) as exc:
                first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
                raise ParameterError(
                    "{scheduler} {address!r}: cannot reach the Dask scheduler ({reason})",
                    "scheduler", address=self.address, reason=first,
                ) from None  # fmt: skip
            threads = self.client.nthreads()  # every worker (scheduler_info lists a few)
            self.workers = len(threads) or self.workers
            self._slots = max(1, sum(threads.values()))
            return
        settings = {
            # A trial is retried at most max_attempts times, as under the process executor.
            "distributed.scheduler.allowed-failures": self.max_attempts - 1,
            # The worker's sampling profiler takes the GIL every 10 ms, and a trial hands the
            # GIL between the master and the plant's solver thread at every step: off, the
            # trials run 5-15 % faster.
            "distributed.worker.profile.enabled": False,
        }
        with dask.config.set(settings):
            self.cluster = LocalCluster(
                n_workers=self.workers,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                # A free port on loopback: two sweeps at once do not fight over 8787.
                dashboard_address="127.0.0.1:0",
                silence_logs=logging.ERROR,
            )
        self.client = Client(self.cluster)
        cpus = local_cpus()
        if cpus:
            self.client.register_plugin(PinWorkers(cpus))

    def submit(self, spec: TrialSpec) -> None:
        self._queue.append(spec)
        self._fill()

    def _fill(self) -> None:
        while self._queue and len(self._futures) < self._slots:
            spec = self._queue.popleft()
            future = self.client.submit(
                run_spec,
                spec,
                self.options,
                pure=False,
                key=f"trial-{spec.trial_id}-{os.urandom(4).hex()}",
            )
            self._futures[future] = spec

    def wait(self) -> list[Outcome]:
        from distributed import wait as dask_wait
        from distributed.scheduler import KilledWorker

        self._fill()
        if not self._futures:
            return []
        done, _ = dask_wait(list(self._futures), return_when="FIRST_COMPLETED")
        state = self._scheduler_state([future.key for future in done])
        out = []
        for future in done:
            spec = self._futures.pop(future)
            deaths = state["deaths"].get(future.key, 0)
            try:
                out.append(future.result())
                self._count_deaths(spec, deaths, lost=False)
            except KilledWorker:
                out.append(lost_outcome(spec, deaths or self.max_attempts))
                self._count_deaths(spec, deaths, lost=True)
            except Exception as exc:  # a task that could not run at all
                row = error_row(spec, "error", f"{type(exc).__name__}: {exc}")
                out.append(Outcome(spec, row))
        self._slots = max(1, state["threads"] or self._slots)  # workers may come and go
        self._fill()
        return out

    def _scheduler_state(self, keys: list[Any]) -> dict[str, Any]:
        """How often a worker died running each of ``keys``, and the cluster's threads; on
        a scheduler that refuses to run our function, none and the threads as they were."""
        try:
            return self.client.run_on_scheduler(_state_of(keys))
        except Exception:  # a scheduler without pickled functions: the rows are the same
            return {"deaths": {}, "threads": 0}

    def _count_deaths(self, spec: TrialSpec, deaths: int, lost: bool) -> None:
        """As the process executor: each death that was followed by another run is a retry."""
        retried = deaths - 1 if lost else deaths
        if deaths:
            times = "time" if deaths == 1 else "times"
            then = "recorded as worker-lost" if lost else "run again"
            log.warning("a dask worker died %d %s running %s; %s", deaths, times, spec, then)
        self.retried += max(0, retried)

    @property
    def pending(self) -> int:
        return len(self._queue) + len(self._futures)

    def worker_pids(self) -> list[int]:
        from harness.sweeps.worker import worker_pid

        return sorted(self.client.run(worker_pid).values())

    def close(self, abort: bool = False) -> None:
        if self.client is not None:
            if abort and self._futures:
                with contextlib.suppress(Exception):
                    self.client.cancel(list(self._futures))
            with contextlib.suppress(Exception):
                self.client.close(timeout=10)
            self.client = None
        if self.cluster is not None:
            with contextlib.suppress(Exception):
                self.cluster.close(timeout=10)
            self.cluster = None
        self._futures = {}
        self._queue.clear()


def _state_of(keys: list[Any]) -> Callable[..., dict[str, Any]]:
    """A function for ``run_on_scheduler``: the deaths under each task and the threads.

    A closure, so that it travels by value and the scheduler needs nothing of this package.
    """

    def state(dask_scheduler: Any = None) -> dict[str, Any]:
        tasks = dask_scheduler.tasks
        return {
            "deaths": {key: tasks[key].suspicious for key in keys if key in tasks},
            "threads": sum(ws.nthreads for ws in dask_scheduler.workers.values()),
        }

    return state

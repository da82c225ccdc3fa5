"""The Dask executor: trials as tasks on an existing scheduler or on a LocalCluster."""

from __future__ import annotations

import contextlib
import logging
import os
from typing import Any

from distributed.diagnostics.plugin import WorkerPlugin

from harness.common.cpus import local_cpus, pin_process
from harness.common.errors import ParameterError
from harness.sweeps.executor import MAX_ATTEMPTS, Executor, lost_outcome
from harness.sweeps.specs import TrialSpec
from harness.sweeps.worker import Outcome, WorkOptions, error_row, run_spec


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
            self.workers = len(self.client.scheduler_info().get("workers", {})) or self.workers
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

        if not self._futures:
            return []
        done, _ = dask_wait(list(self._futures), return_when="FIRST_COMPLETED")
        out = []
        for future in done:
            spec = self._futures.pop(future)
            try:
                out.append(future.result())
            except KilledWorker:
                out.append(lost_outcome(spec, self.max_attempts))
            except Exception as exc:  # a task that could not run at all
                row = error_row(spec, "error", f"{type(exc).__name__}: {exc}")
                out.append(Outcome(spec, row))
        return out

    @property
    def pending(self) -> int:
        return len(self._futures)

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

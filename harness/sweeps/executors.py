"""Where trials run: in this process, in worker processes, or on a Dask cluster.

Every executor has the same small interface: :meth:`Executor.submit` a trial,
:meth:`Executor.wait` for at least one to finish, and it retries on its own the trials of a
worker that died (up to ``max_attempts`` runs of one trial, then the trial is recorded with
``status = "worker-lost"``). A trial that raises is not retried: the worker returns it as a
row with ``status = "error"`` (:func:`harness.sweeps.worker.run_spec`).

This module has the interface, the serial executor and the choice of executor; the process
executor is :mod:`harness.sweeps.process_pool`, the Dask one :mod:`harness.sweeps.dask_pool`.
"""

from __future__ import annotations

import collections
import contextlib
import os
from abc import ABC, abstractmethod

from harness.common.errors import HarnessError
from harness.sweeps.specs import TrialSpec
from harness.sweeps.worker import Outcome, WorkOptions, error_row, run_spec

EXECUTORS = ("serial", "process", "dask")
MAX_ATTEMPTS = 3


def cpu_count() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def local_cpus() -> list[int]:
    try:
        return sorted(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return []


def pin_process(cpu: int) -> None:
    """Keep every thread of this process (and the threads it starts later) on ``cpu``.

    The plant pins its solver thread to the CPU its trial started on. Two workers whose
    trials happen to start on the same CPU would then share that one CPU for the whole
    trial; giving each local worker its own CPU first makes the plant pin there instead.
    """
    if not hasattr(os, "sched_setaffinity"):  # pragma: no cover - not Linux
        return
    try:
        threads = [int(t) for t in os.listdir("/proc/self/task")]
    except OSError:
        threads = [0]
    for tid in threads:
        with contextlib.suppress(OSError):
            os.sched_setaffinity(tid, {cpu})


def lost_outcome(spec: TrialSpec, attempts: int, detail: str = "") -> Outcome:
    times = "time" if attempts == 1 else "times"
    message = f"the worker died {attempts} {times} running this trial"
    return Outcome(spec, error_row(spec, "worker-lost", f"{message}{detail}"))


class Executor(ABC):
    """Runs trials; see the module's doc."""

    name = ""

    def __init__(self, workers: int, options: WorkOptions) -> None:
        self.workers = workers
        self.options = options
        self.retried = 0  # trials re-run because their worker died

    @abstractmethod
    def submit(self, spec: TrialSpec) -> None: ...

    @abstractmethod
    def wait(self) -> list[Outcome]:
        """Block until at least one submitted trial is done (empty when none is pending)."""

    @property
    @abstractmethod
    def pending(self) -> int: ...

    def worker_pids(self) -> list[int]:
        return [os.getpid()]

    def start(self) -> None:  # noqa: B027 - optional hook, nothing to do by default
        """Connect or start workers; raises :class:`HarnessError` when that is impossible."""

    def close(self, abort: bool = False) -> None:  # noqa: B027 - optional hook
        """Stop the workers; ``abort`` does not wait for trials in flight."""

    def __enter__(self) -> Executor:
        self.start()
        return self

    def __exit__(self, exc_type: type | None, *rest: object) -> None:
        self.close(abort=exc_type is not None)


class SerialExecutor(Executor):
    """Trials one after the other in this process (debugging, profiling, the reference)."""

    name = "serial"

    def __init__(self, options: WorkOptions) -> None:
        super().__init__(1, options)
        self._queue: collections.deque[TrialSpec] = collections.deque()

    def submit(self, spec: TrialSpec) -> None:
        self._queue.append(spec)

    def wait(self) -> list[Outcome]:
        if not self._queue:
            return []
        return [run_spec(self._queue.popleft(), self.options)]

    @property
    def pending(self) -> int:
        return len(self._queue)


def make_executor(
    name: str,
    workers: int | None,
    options: WorkOptions,
    scheduler: str | None = None,
    connect_timeout_s: float = 10.0,
) -> Executor:
    """The executor a sweep command asked for (checked, not started)."""
    if name not in EXECUTORS:
        raise HarnessError(f"--executor {name!r} is not known; use one of: {', '.join(EXECUTORS)}")
    if workers is not None and workers < 1:
        raise HarnessError(f"--workers {workers} must be >= 1")
    if scheduler is not None and name != "dask":
        raise HarnessError("--scheduler needs --executor dask")
    n = workers or cpu_count()
    if name == "serial":
        return SerialExecutor(options)
    if name == "process":
        from harness.sweeps.process_pool import ProcessExecutor

        return ProcessExecutor(n, options)
    from harness.sweeps.dask_pool import DaskExecutor

    return DaskExecutor(n, options, address=scheduler, timeout_s=connect_timeout_s)

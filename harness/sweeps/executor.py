"""The executor interface every way of running trials shares, and the serial executor.

Every executor has the same small interface: :meth:`Executor.submit` a trial,
:meth:`Executor.wait` for at least one to finish, and it retries on its own the trials of a
worker that died (up to ``MAX_ATTEMPTS`` runs of one trial, then the trial is recorded with
``status = "worker-lost"``). A trial that raises is not retried: the worker returns it as a
row with ``status = "error"`` (:func:`harness.sweeps.worker.run_spec`).
"""

from __future__ import annotations

import collections
import os
from abc import ABC, abstractmethod

from harness.sweeps.specs import TrialSpec
from harness.sweeps.worker import Outcome, WorkOptions, error_row, run_spec

MAX_ATTEMPTS = 3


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

"""The process executor: N worker processes on this machine, one pipe each.

It manages its workers itself rather than using ``concurrent.futures``: a pool there breaks
as a whole when one worker dies and cannot tell which trial killed it; here the dead
worker's trial is known, only that trial is retried and only that worker is replaced.
Workers start with ``forkserver`` (``spawn`` where there is none): the plant runs its solver
in a thread, and forking a process that holds threads is unsafe.
"""

from __future__ import annotations

import collections
import contextlib
import logging
import multiprocessing as mp
import signal
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from typing import Any

from harness.common.cpus import local_cpus, pin_process
from harness.sweeps.executor import MAX_ATTEMPTS, Executor, lost_outcome
from harness.sweeps.specs import TrialSpec
from harness.sweeps.worker import Outcome, WorkOptions, run_spec

log = logging.getLogger(__name__)


def _process_main(conn: Connection, cpu: int | None = None) -> None:
    """A worker process: trials in, outcomes out, until told to stop or the parent is gone."""
    # Ctrl-C reaches the whole process group; the parent decides what happens to the sweep.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if cpu is not None:
        pin_process(cpu)
    while True:
        try:
            message = conn.recv()
        except (EOFError, OSError):
            return
        if message is None:
            return
        spec, options = message
        outcome = run_spec(spec, options)
        try:
            conn.send(outcome)
        except (BrokenPipeError, OSError):
            return


@dataclass
class _Worker:
    process: Any
    conn: Connection
    spec: TrialSpec | None = None


def _context() -> Any:
    if "forkserver" not in mp.get_all_start_methods():
        return mp.get_context("spawn")
    ctx = mp.get_context("forkserver")
    # Imported once in the fork server (no plant, no threads yet), so that every worker
    # forked from it starts with numpy, pandas and the trial code loaded.
    ctx.set_forkserver_preload(["harness.sweeps.worker", "harness.trials.trial"])
    return ctx


class ProcessExecutor(Executor):
    """N worker processes on this machine, each reusing its closed loop across trials."""

    name = "process"

    def __init__(
        self,
        workers: int,
        options: WorkOptions,
        max_attempts: int = MAX_ATTEMPTS,
        pin: bool = True,
    ) -> None:
        super().__init__(workers, options)
        self.max_attempts = max_attempts
        self.pin = pin
        self._ctx = _context()
        self._slots: list[_Worker] = []
        self._queue: collections.deque[TrialSpec] = collections.deque()
        self._attempts: collections.Counter[TrialSpec] = collections.Counter()
        self._done: list[Outcome] = []

    def _spawn(self, slot: int) -> _Worker:
        parent, child = self._ctx.Pipe(duplex=True)
        cpus = local_cpus()
        # Worker k on the k-th CPU (a replacement gets its slot's CPU again).
        cpu = cpus[slot % len(cpus)] if self.pin and cpus else None
        process = self._ctx.Process(target=_process_main, args=(child, cpu), daemon=True)
        process.start()
        child.close()
        return _Worker(process, parent)

    def start(self) -> None:
        self._slots = [self._spawn(k) for k in range(self.workers)]

    def submit(self, spec: TrialSpec) -> None:
        self._queue.append(spec)
        self._dispatch()

    def _dispatch(self) -> None:
        for worker in self._slots:
            if worker.spec is None and self._queue:
                spec = self._queue.popleft()
                try:
                    worker.conn.send((spec, self.options))
                except (BrokenPipeError, OSError):
                    self._queue.appendleft(spec)
                    self._replace(worker, None)
                    continue
                worker.spec = spec

    def _replace(self, worker: _Worker, spec: TrialSpec | None) -> None:
        """A worker died (running ``spec``): retry the trial or give up on it; new worker."""
        with contextlib.suppress(OSError):
            worker.conn.close()
        worker.process.join(timeout=1)
        if spec is not None:
            self._attempts[spec] += 1
            attempts = self._attempts[spec]
            code = worker.process.exitcode
            log.warning("worker %s died (exit %s) running %s", worker.process.pid, code, spec)
            if attempts >= self.max_attempts:
                self._done.append(lost_outcome(spec, attempts, f" (last exit code {code})"))
            else:
                self.retried += 1
                self._queue.appendleft(spec)
        slot = self._slots.index(worker)
        self._slots[slot] = self._spawn(slot)

    def wait(self) -> list[Outcome]:
        while not self._done:
            busy = [w for w in self._slots if w.spec is not None]
            if not busy:
                break
            watched: dict[Any, _Worker] = {}
            for w in busy:
                watched[w.conn] = w
                watched[w.process.sentinel] = w
            for ready in wait(list(watched)):
                worker = watched[ready]
                if worker.spec is None or worker not in self._slots:
                    continue  # handled through its other handle in this round
                spec = worker.spec
                try:
                    # A worker that sent its result and then died still delivers it.
                    outcome = worker.conn.recv() if worker.conn.poll() else None
                except (EOFError, OSError):
                    outcome = None
                if outcome is not None:
                    worker.spec = None
                    self._done.append(outcome)
                elif not worker.process.is_alive() or ready is worker.process.sentinel:
                    worker.spec = None
                    self._replace(worker, spec)
            self._dispatch()
        done, self._done = self._done, []
        return done

    @property
    def pending(self) -> int:
        return len(self._queue) + sum(w.spec is not None for w in self._slots) + len(self._done)

    def worker_pids(self) -> list[int]:
        return [w.process.pid for w in self._slots]

    def close(self, abort: bool = False) -> None:
        for worker in self._slots:
            if abort:
                worker.process.kill()
            else:
                with contextlib.suppress(OSError):
                    worker.conn.send(None)
        for worker in self._slots:
            worker.process.join(timeout=10)
            if worker.process.is_alive():
                worker.process.kill()
                worker.process.join(timeout=5)
            with contextlib.suppress(OSError):
                worker.conn.close()
        self._slots = []

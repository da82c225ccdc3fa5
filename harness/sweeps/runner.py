"""Runs the trials a sweep asks for: known ones come from the store, the rest from workers.

Sweeps are deterministic functions of trial results: the same answers give the same next
questions. So a resumed sweep simply asks everything again; trials already in ``trials.csv``
answer at once and only the missing ones run. The same makes the output independent of the
executor: the order in which trials finish changes nothing but the order of the appended
rows, which are sorted at the end.
"""

from __future__ import annotations

import collections
import time
from collections.abc import Iterable
from typing import Any

from harness.sweeps.executor import Executor
from harness.sweeps.progress import Progress
from harness.sweeps.specs import TrialSpec
from harness.sweeps.store import SweepStore
from harness.sweeps.worker import Outcome

Result = tuple[TrialSpec, dict[str, Any]]


class Runner:
    def __init__(self, store: SweepStore, executor: Executor, progress: Progress) -> None:
        self.store = store
        self.executor = executor
        self.progress = progress
        self.ran = 0  # trials run by this invocation
        self.reused = 0  # trials answered from the folder (resume)
        self.logs = 0
        self.started = time.perf_counter()
        self._ready: collections.deque[Result] = collections.deque()
        self._requests: collections.Counter[str] = collections.Counter()
        self._specs: dict[str, TrialSpec] = {}

    def submit(self, spec: TrialSpec) -> None:
        """Ask for a trial; its result comes out of :meth:`wait` once per request."""
        tid = spec.trial_id
        known = self.store.known.get(tid)
        if known is not None:
            self.reused += 1
            self.progress.resumed(1)
            self._ready.append((spec, known))
            return
        self._requests[tid] += 1
        if self._requests[tid] == 1:
            self._specs[tid] = spec
            self.executor.submit(spec)

    @property
    def pending(self) -> int:
        return len(self._ready) + sum(self._requests.values())

    def wait(self) -> list[Result]:
        """At least one result when anything is pending (the known ones first)."""
        if self._ready:
            out = list(self._ready)
            self._ready.clear()
            return out
        out: list[Result] = []
        while not out and self._requests:
            for outcome in self.executor.wait():
                out.extend(self._record(outcome))
        return out

    def _record(self, outcome: Outcome) -> list[Result]:
        tid = outcome.spec.trial_id
        if tid not in self._requests:  # a duplicate delivery (a task run twice)
            return []
        if outcome.mcap is not None:
            self.store.write_log(tid, outcome.mcap)
            self.logs += 1
        self.store.append(outcome.row, outcome.samples)
        self.ran += 1
        self.progress.update(1)
        count = self._requests.pop(tid)
        spec = self._specs.pop(tid)
        return [(spec, self.store.known[tid])] * count

    def run_all(self, specs: Iterable[TrialSpec]) -> dict[TrialSpec, dict[str, Any]]:
        """Every trial of ``specs``, run where missing; returns spec -> row."""
        results: dict[TrialSpec, dict[str, Any]] = {}
        for spec in specs:
            self.submit(spec)
        while self.pending:
            for spec, row in self.wait():
                results[spec] = row
        return results

    def summary(self) -> dict[str, Any]:
        return {
            "trials_run": self.ran,
            "trials_reused": self.reused,
            "retried_after_worker_death": self.executor.retried,
            "logs_written": self.logs,
            "wall_time_s": round(time.perf_counter() - self.started, 3),
        }

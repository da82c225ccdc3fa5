"""The CPUs this process may run on, and pinning a process to one of them.

The plant pins its solver thread to the CPU its run starts on; parallel workers (sweep
processes, vector-environment workers) each take their own CPU first, so that two plants
never share one for good.
"""

from __future__ import annotations

import contextlib
import os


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

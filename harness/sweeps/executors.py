"""Where trials run: in this process, in worker processes, or on a Dask cluster.

This module is the choice of executor (:func:`make_executor`); the interface and the serial
executor are :mod:`harness.sweeps.executor`, the process executor
:mod:`harness.sweeps.process_pool`, the Dask one :mod:`harness.sweeps.dask_pool`.
"""

from __future__ import annotations

from harness.common.cpus import cpu_count
from harness.common.errors import ParameterError
from harness.sweeps.executor import Executor, SerialExecutor
from harness.sweeps.worker import WorkOptions

EXECUTORS = ("serial", "process", "dask")


def make_executor(
    name: str,
    workers: int | None,
    options: WorkOptions,
    scheduler: str | None = None,
    connect_timeout_s: float = 10.0,
) -> Executor:
    """The executor a sweep command asked for (checked, not started)."""
    if name not in EXECUTORS:
        raise ParameterError(
            "{executor} {value!r} is not known; use one of: {allowed}", "executor",
            value=name, allowed=", ".join(EXECUTORS),
        )  # fmt: skip
    if workers is not None and workers < 1:
        raise ParameterError("{workers} {value} must be >= 1", "workers", value=workers)
    if scheduler is not None and name != "dask":
        raise ParameterError("{scheduler} needs {executor} dask", "scheduler", "executor")
    n = workers or cpu_count()
    if name == "serial":
        return SerialExecutor(options)
    if name == "process":
        # imported here: each pool pulls in its own machinery (Dask's takes a second)
        from harness.sweeps.process_pool import ProcessExecutor

        return ProcessExecutor(n, options)
    from harness.sweeps.dask_pool import DaskExecutor

    return DaskExecutor(n, options, address=scheduler, timeout_s=connect_timeout_s)

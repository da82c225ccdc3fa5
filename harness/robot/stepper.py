"""One Exudyn time integration kept running across communication steps.

Re-entering the solver for every communication step (``InitializeSolverInitialConditions`` +
``SolveSteps`` per chunk) makes Exudyn rebuild and refactorize its Jacobian at every chunk,
which costs more than the 10 ms step itself. Instead, :class:`SolverLoop` starts one
``SolveSteps`` run in a worker thread and stops it inside the solver's pre-step function:

* at the start of every solver step the pre-step function calls ``apply(t_end)``, which sets
  the step's inputs (platform angles, servo targets) on the items;
* when the requested number of solver steps is done, the pre-step function hands control to
  the thread that called :meth:`SolverLoop.advance` and blocks until the next call.

The two threads never run at the same time (strict hand-over through two locks), so the
caller may read the system state and set item parameters while the solver waits. Modified
Newton keeps its factorized Jacobian across communication points, as inside one long run.
"""

from __future__ import annotations

import atexit
import ctypes
import os
import threading
import weakref
from collections.abc import Callable

from harness.robot.exudyn_loader import exu

# Long enough for any trial (10^6 s at 10 ms); Exudyn counts steps in a 32-bit int.
RUN_STEPS = 10**8

# Runs still parked in a worker thread end before the interpreter does: the thread sits
# inside Exudyn's solver, which should not see its system torn down under it.
_RUNNING: weakref.WeakSet[SolverLoop] = weakref.WeakSet()


@atexit.register
def _stop_all() -> None:
    for loop in list(_RUNNING):
        loop.stop()


class SolverFailureError(RuntimeError):
    """The time integration failed (Newton did not converge or the solver raised)."""


class SolverLoop:
    """Fixed-step implicit integration in a worker thread, paused at communication points.

    ``make_settings(start_time, steps, step_size)`` returns the simulation settings of a run;
    ``apply(t_end)`` is called before each solver step with that step's end time.
    """

    def __init__(
        self,
        mbs: exu.MainSystem,
        make_settings: Callable[[float, int, float], exu.SimulationSettings],
        apply: Callable[[float], None],
        pin: bool = True,
    ) -> None:
        self.mbs = mbs
        self.pin = pin
        self._make_settings = make_settings
        self._apply = apply
        self.solver: exu.MainSolverImplicitSecondOrder | None = None
        self.step_size = 0.0
        self.steps_done = 0  # solver steps of the current run
        self.newton_iterations = 0  # over all runs since the last reset_counters()
        self.jacobians = 0
        self._thread: threading.Thread | None = None
        self._go = threading.Lock()
        self._done = threading.Lock()
        self._go.acquire()
        self._done.acquire()
        self._remaining = 0
        self._stopping = False
        self._finished = False
        self._error: str | None = None
        self._cpu: int | None = None
        self._cpu_set: set[int] | None = None
        self._caller_mask: set[int] = set()
        self._caller_thread = 0

    # ---- control from the caller's thread ---------------------------------------------------
    @property
    def running(self) -> bool:
        return self._thread is not None

    def start(self, start_time: float, step_size: float) -> None:
        """Start a run from the system's initial configuration at ``start_time``."""
        if self._thread is not None:
            raise RuntimeError("solver loop already running")
        self.step_size = step_size
        self.steps_done = 0
        ss = self._make_settings(start_time, RUN_STEPS, step_size)
        self._settings = ss  # keep alive: the solver refers to it during the run
        self.solver = exu.MainSolverImplicitSecondOrder()
        self.mbs.SetPreStepUserFunction(self._pre_step)
        self._remaining = 0
        self._stopping = False
        self._finished = False
        self._error = None
        if not self.solver.InitializeSolver(self.mbs, ss):
            raise SolverFailureError("solver initialization failed")
        self._cpu = _current_cpu() if self.pin else None
        self._caller_mask = os.sched_getaffinity(0) if self._cpu is not None else set()
        # pin the waits only where the caller may run elsewhere too
        self._cpu_set = (
            {self._cpu}
            if self._cpu is not None
            and self._caller_mask != {self._cpu}
            and self._cpu in self._caller_mask
            else None
        )
        # Wait on the solver's CPU: a wake-up across cores costs more than the hand-over
        # itself. The caller is pinned there for the run, not per step: each affinity change
        # moves the thread, which on a loaded machine waits for that CPU (the figures:
        # docs/decisions.md, "The loop's speed (issue 19)"). It gets its affinity back when
        # the run ends (a trial resets the plant right after the master's run), so that
        # nothing it starts afterwards inherits the single CPU.
        self._caller_thread = threading.get_ident()
        if self._cpu_set is not None:
            os.sched_setaffinity(0, self._cpu_set)
        self._thread = threading.Thread(target=self._run, name="exudyn-solver", daemon=True)
        self._thread.start()
        _RUNNING.add(self)
        self._done.acquire()  # the run stops at its first pre-step call, before any step
        self._check()

    def advance(self, steps: int) -> None:
        """Integrate ``steps`` solver steps; returns at the communication point."""
        if self._thread is None:
            raise RuntimeError("solver loop not started")
        self._remaining = steps
        self._go.release()
        self._done.acquire()
        self._check()
        self.steps_done += steps

    def stop(self) -> None:
        """End the run; the system state afterwards is undefined (one extra step is done)."""
        if self._thread is None:
            return
        if not self._finished:
            self._stopping = True
            self._go.release()
            self._done.acquire()
        self._end_run()

    # ---- the worker thread ----------------------------------------------------------------------
    def _pre_step(self, mbs: exu.MainSystem, t: float) -> bool:
        if self._remaining == 0:
            self._done.release()
            self._go.acquire()
            if self._stopping:
                return False  # the solver does one more step, then SolveSteps returns
        self._remaining -= 1
        self._apply(t)
        return True

    def _run(self) -> None:
        if self._cpu is not None:
            _pin_current_thread(self._cpu)
        try:
            assert self.solver is not None
            ok = self.solver.SolveSteps(self.mbs, self._settings)
            if not ok and not self._stopping:
                self._error = "Newton iteration did not converge"
        except Exception as exc:  # the solver raises exu.SolverError and user-function errors
            if not self._stopping:
                self._error = f"{type(exc).__name__}: {exc}".splitlines()[0]
        finally:
            self._finished = True
            self._done.release()

    def _check(self) -> None:
        if self._error is not None:
            message = self._error
            self._end_run()
            raise SolverFailureError(message)
        if self._finished and not self._stopping:
            self._end_run()
            raise SolverFailureError(f"solver run ended after its {RUN_STEPS} steps")

    def _end_run(self) -> None:
        if self._thread is not None:
            self._thread.join()
        self._thread = None
        if self._cpu_set is not None and threading.get_ident() == self._caller_thread:
            os.sched_setaffinity(0, self._caller_mask)
        self._cpu_set = None
        _RUNNING.discard(self)
        self._collect_counters()
        self.solver = None
        self.mbs.SetPreStepUserFunction(0)

    def _collect_counters(self) -> None:
        if self.solver is not None:
            it = self.solver.it
            self.newton_iterations += it.newtonStepsCount
            self.jacobians += it.newtonJacobiCount

    def counters(self) -> tuple[int, int]:
        """(Newton iterations, Jacobian updates) so far, the current run included."""
        n, j = self.newton_iterations, self.jacobians
        if self.solver is not None:
            it = self.solver.it
            n += it.newtonStepsCount
            j += it.newtonJacobiCount
        return n, j


def _current_cpu() -> int | None:
    """The CPU the calling thread runs on (Linux), or None where that is not known."""
    if not hasattr(os, "sched_setaffinity"):
        return None  # not Linux: no pinning
    try:
        cpu = int(ctypes.CDLL(None).sched_getcpu())
    except (OSError, AttributeError, TypeError):
        return None
    return cpu if cpu >= 0 else None


def _pin_current_thread(cpu: int) -> None:
    """Keep the calling thread on ``cpu`` if the process may run there (Linux only)."""
    try:
        if cpu in os.sched_getaffinity(0):
            os.sched_setaffinity(0, {cpu})
    except (AttributeError, OSError):
        pass

"""How a run of the master ended: :class:`RunResult`, and the results of its failures.

A failing component ends the run, not the process: its status and message (the FMU's own
message where it logged one) become the result, naming the component, and what was
recorded up to the last completed communication point stays valid.
"""

from __future__ import annotations

from collections.abc import Container
from dataclasses import dataclass

from harness.cosim.component import Component, Status


@dataclass
class RunResult:
    """How a run ended: status, time, why (``reason``, ``message``), steps completed."""

    status: Status
    time: float
    reason: str
    message: str = ""
    steps: int = 0
    failed_component: str = ""

    @property
    def ok(self) -> bool:
        """Whether the run ended without an error (OK or warning)."""
        return self.status <= Status.WARNING


def culprit(exc: Exception, component: Component | None, names: Container[str]) -> str:
    """The component to blame for ``exc``: the one it names (a getter or setter of a
    transfer knows its owner), else the one in hand, else the transfer itself."""
    named = getattr(exc, "component", "")
    if named in names:
        return named
    return component.name if component is not None else "transfer"


def failed(name: str, status: Status, message: str, t: float, n: int) -> RunResult:
    """Component ``name`` failed at ``t`` after ``n`` steps."""
    # The reason names no time: RunResult.time carries it, and reports print it once.
    return RunResult(
        status,
        t,
        f"{name} failed",
        message=f"{name}: {message}",
        steps=n,
        failed_component=name,
    )


def step_failed(component: Component, status: Status, t: float, n: int) -> RunResult:
    """``component``'s ``do_step`` returned ``status`` (worse than warning) at ``t``."""
    if component.terminated:
        # The component ended the simulation (fmi2Terminated): a normal end at the last
        # communication point every component completed.
        return RunResult(
            Status.OK,
            t,
            f"{component.name} terminated the simulation",
            message=component.message,
            steps=n,
        )
    message = component.message or (f"do_step returned {Status(status).name.lower()}")
    return failed(component.name, Status(status), message, t, n)


def failed_initialization(start: float, status: Status, message: str) -> RunResult:
    """Initialisation failed (no step was made)."""
    return RunResult(status, start, "initialization failed", message=message)

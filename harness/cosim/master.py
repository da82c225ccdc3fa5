"""The co-simulation master: owns time, steps components, moves values along connections.

Roles are kept apart as in libcosim: the master owns time; the stepping scheme (Jacobi or
Gauss-Seidel, :mod:`harness.cosim.algorithms`, which also says the delay each puts on a
connection) says what one step moves and steps, in the order of :mod:`harness.cosim.ordering`;
components are stepped (:mod:`harness.cosim.component`, :mod:`harness.cosim.fmu`); observers
record (:mod:`harness.cosim.observers`); scenario events manipulate (:class:`Event`).
Initial values do not depend on the order of the components: see
:func:`harness.cosim.algorithms.settle_initial_values`.

Rules of the experiment (checked when the system is built, each breach one error line):

* the step must divide ``stop - start``, unless ``shorten_last_step`` (then the last step is
  shorter, as FMPy does, and every FMU must accept a variable communication step);
* an event acts at a communication point ``start + n h`` with ``start <= t < stop``, and after
  the start it may set an input or a ``tunable`` parameter only (FMI 2.0: a ``fixed`` one only
  before the run);
* a component that ends the simulation from inside (fmi2Discard with fmi2Terminated) ends
  the run normally at the last completed communication point.

:meth:`Master.delays` lists the delay (in steps) of every connection under the chosen scheme.
"""

from __future__ import annotations

import logging
import math
import weakref
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from harness.common.errors import HarnessError
from harness.cosim.algorithms import ALGORITHMS as SCHEMES
from harness.cosim.algorithms import Stage, StepPlan, make_stages, settle_initial_values
from harness.cosim.component import (
    Causality,
    Component,
    ComponentError,
    PortType,
    Status,
    Value,
    Variability,
    checked_value,
)
from harness.cosim.observers import Observer
from harness.cosim.ordering import Connection as Connection  # re-exported: built here
from harness.cosim.run_result import RunResult as RunResult  # re-exported: run() returns it
from harness.cosim.run_result import culprit, failed, failed_initialization, step_failed
from harness.cosim.spec import check_connection, check_ports

log = logging.getLogger(__name__)

ALGORITHMS = tuple(SCHEMES)  # the names: "gauss-seidel" (the default), "jacobi"

# Components instantiated by a master and not yet terminated by one. A component can
# outlive a master (a trial runner reuses its plant and a loaded FMU across scenarios, each
# with a master of its own): it is instantiated once, by the first master, and reset between
# runs. Kept here, not as an attribute written onto the components.
_INSTANTIATED: weakref.WeakSet[Component] = weakref.WeakSet()


@dataclass(frozen=True)
class Event:
    """A scenario event: at ``time`` set ``component.port`` (a parameter or free input)."""

    time: float
    component: str
    port: str
    value: Value


def split_variable(text: str) -> tuple[str, str]:
    """``"comp.port"`` -> ``("comp", "port")``; the port may itself contain dots."""
    name, dot, port = text.partition(".")
    if not dot or not name or not port:
        raise HarnessError(f"variable {text!r} is not of the form component.port")
    return name, port


class Master:
    """Fixed-step co-simulation master.

    ``step`` is the communication step h; ``stop - start`` must be a whole number of steps,
    unless ``shorten_last_step`` is true: then the last step ends at ``stop``.
    """

    def __init__(
        self,
        step: float,
        start: float = 0.0,
        stop: float = 1.0,
        algorithm: str = "gauss-seidel",
        shorten_last_step: bool = False,
    ) -> None:
        if algorithm not in ALGORITHMS:
            raise HarnessError(
                f"algorithm {algorithm!r} is not known; use one of: {', '.join(ALGORITHMS)}"
            )
        for label, value in (("step", step), ("start", start), ("stop", stop)):
            if not isinstance(value, int | float) or not math.isfinite(value):
                raise HarnessError(f"experiment {label} = {value!r} must be a finite number")
        if step <= 0:
            raise HarnessError(f"experiment step = {step!r} must be > 0")
        if stop <= start:
            raise HarnessError(f"experiment stop = {stop!r} must be greater than start = {start!r}")
        self.step = float(step)
        self.start = float(start)
        self.stop = float(stop)
        self.shorten_last_step = bool(shorten_last_step)
        self.last_step = self.step
        if self.shorten_last_step:
            whole = math.floor((self.stop - self.start) / self.step + 1e-9)
            rest = (self.stop - self.start) - whole * self.step
            if rest > 1e-9 * max(1.0, self.stop - self.start):
                self.n_steps = whole + 1
                self.last_step = rest
            else:
                self.n_steps = max(whole, 1)
        else:
            self.n_steps = self._whole_steps(self.stop - self.start, "stop - start")
        self.algorithm = algorithm
        self.components: dict[str, Component] = {}
        self.connections: list[Connection] = []
        self.observers: list[Observer] = []
        self.events: list[Event] = []
        self.stop_conditions: list[tuple[str, str]] = []
        self.parameters: dict[tuple[str, str], Value] = {}
        self._built = False
        self._initialized = False
        self._order: list[str] = []
        self._stages: list[Stage] = []
        self._init_stages: list[Stage] = []
        self._plan: StepPlan | None = None  # what a step does, looked up once per run
        self._stop_getters: list[tuple[str, Callable[[], list[Value]]]] = []
        self._ended: RunResult | None = None
        self._position: tuple[int, int] | None = None  # None until a run is started
        self._events_left: list[Event] = []
        self._event_index = 0

    # ---- building a system ------------------------------------------------------------------
    def _whole_steps(self, interval: float, what: str) -> int:
        n = round(interval / self.step)
        if n < 1 or abs(n * self.step - interval) > 1e-9 * max(1.0, abs(interval)):
            raise HarnessError(
                f"step {self.step!r} does not divide the interval {what} = {interval!r}; "
                "choose a step that fits a whole number of times "
                "(or shorten_last_step = true to end with a shorter step)"
            )
        return n

    def add(self, component: Component) -> Component:
        """Add ``component`` under its name (unique, without dots); returns it."""
        if component.name in self.components:
            raise HarnessError(f"component name {component.name!r} is used twice")
        if "." in component.name or not component.name:
            raise HarnessError(f"component name {component.name!r} must be non-empty, no dots")
        self.components[component.name] = component
        self._built = False
        return component

    def _resolve(self, text: str, role: str) -> tuple[Component, str]:
        name, port = split_variable(text)
        component = self.components.get(name)
        if component is None:
            known = ", ".join(self.components) or "none"
            raise HarnessError(f"{role} {text!r}: no component {name!r} (components: {known})")
        if port not in component.vr:
            raise HarnessError(
                f"{role} {text!r}: component {name!r} has no port {port!r} "
                f"(ports: {', '.join(component.vr)})"
            )
        return component, port

    def connect(self, source: str, target: str) -> Connection:
        """Connect output ``source`` (``comp.port``) to input ``target``."""
        src, sport = self._resolve(source, "connection source")
        dst, dport = self._resolve(target, "connection target")
        warning = check_connection(source, src.port(sport), target, dst.port(dport))
        if warning:
            log.warning("%s", warning)
        for c in self.connections:
            if (c.target, c.target_port) == (dst.name, dport):
                raise HarnessError(
                    f"input {target} is connected twice (from {c.source}.{c.source_port} "
                    f"and from {source})"
                )
        connection = Connection(src.name, sport, dst.name, dport)
        self.connections.append(connection)
        self._built = False
        return connection

    def set(self, variable: str, value: Value) -> None:
        """Set a parameter, an unconnected input or an initial="exact" output before the run.

        The value is checked against the port's type now (kept across resets).
        """
        component, port = self._resolve(variable, "value of")
        info = component.port(port)
        if not info.start_settable:
            raise HarnessError(
                f"{variable} is a {info.causality.value} (initial = {info.initial or 'none'!r}); "
                'only parameters, inputs and outputs with initial = "exact" can be set'
            )
        self.parameters[(component.name, port)] = checked_value(variable, info, value)

    def observe(self, variables: Sequence[str], every: int = 1) -> Observer:
        """Record ``variables`` (``comp.port``) at the start and after every ``every`` steps."""
        resolved = [self._resolve(v, "observed variable") for v in variables]
        observer = Observer(resolved, every=every)
        self.observers.append(observer)
        return observer

    def stop_when(self, variable: str) -> None:
        """End the run early as soon as the Boolean output ``variable`` is true."""
        component, port = self._resolve(variable, "stop condition")
        info = component.port(port)
        if info.causality is not Causality.OUTPUT or info.type is not PortType.BOOLEAN:
            raise HarnessError(
                f"stop condition {variable} is a {info.type.value} {info.causality.value}; "
                "a stop condition must be a Boolean output"
            )
        self.stop_conditions.append((component.name, port))

    def at(self, time: float, variable: str, value: Value) -> Event:
        """Scenario event: set parameter or free input ``variable`` to ``value`` at ``time``."""
        component, port = self._resolve(variable, "event target")
        info = component.port(port)
        if info.causality not in (Causality.PARAMETER, Causality.INPUT):
            raise HarnessError(
                f"event target {variable} is a {info.causality.value}; "
                "events change parameters and inputs"
            )
        if not (self.start <= time < self.stop):
            raise HarnessError(
                f"event time {time!r} for {variable} lies outside [{self.start}, {self.stop}): "
                "an event acts at a communication point before the stop time"
            )
        n = round((time - self.start) / self.step)
        if abs(self.start + n * self.step - time) > 1e-9 * max(1.0, abs(time)):
            below = math.floor((time - self.start) / self.step)
            before, after = (self.start + k * self.step for k in (below, below + 1))
            raise HarnessError(
                f"event time {time!r} for {variable} is not a communication point "
                f"start + n * step (the nearest are {before:g} and {after:g})"
            )
        if (
            n > 0
            and info.causality is Causality.PARAMETER
            and info.variability is not Variability.TUNABLE
        ):
            raise HarnessError(
                f"event at t = {time!r} sets {variable}, a {info.variability.value} parameter; "
                "FMI 2.0 allows only tunable parameters to change during the run "
                f"(set it at t = {self.start:g} or in 'parameters')"
            )
        value = checked_value(f"event value of {variable}", info, value)
        event = Event(float(time), component.name, port, value)
        self.events.append(event)
        self.events.sort(key=lambda e: e.time)
        self._built = False
        return event

    # ---- analysis ---------------------------------------------------------------------------
    def build(self) -> None:
        """Check the system against the specs and compute the stepping order."""
        scheme = SCHEMES[self.algorithm]
        for component in self.components.values():
            if component.kind:
                check_ports(
                    component.name, {p.name: p for p in component.port_list}, component.kind
                )
        connected = {(c.target, c.target_port) for c in self.connections}
        for event in self.events:
            if (event.component, event.port) in connected:
                raise HarnessError(
                    f"event target {event.component}.{event.port} is a connected input; "
                    "an event can only set a parameter or a free input"
                )
        if self.shorten_last_step and self.last_step != self.step:
            for component in self.components.values():
                if not component.can_handle_variable_step:
                    raise HarnessError(
                        f"shorten_last_step: component {component.name!r} cannot handle a "
                        "variable communication step (canHandleVariableCommunicationStepSize "
                        "is false); choose a step that divides stop - start"
                    )
        self._order = scheme.stepping_order(self.components, self.connections)
        self._stages = make_stages(self.components, self.connections, self._order)
        init_order = scheme.initialization_order(self.components, self.connections, self._order)
        self._init_stages = (
            self._stages
            if init_order == self._order
            else make_stages(self.components, self.connections, init_order)
        )
        self._stop_getters = [
            (f"{n}.{p}", self.components[n].make_getter([p])) for n, p in self.stop_conditions
        ]
        self._built = True

    def delays(self) -> dict[str, int]:
        """Delay of each connection in communication steps under the chosen scheme."""
        if not self._built:
            self.build()
        return SCHEMES[self.algorithm].delays(self.connections, self._order)

    @property
    def order(self) -> list[str]:
        """The names of the components in the order they step."""
        if not self._built:
            self.build()
        return list(self._order)

    # ---- running ------------------------------------------------------------------------------
    def _apply_parameters(self) -> None:
        for (name, port), value in self.parameters.items():
            self.components[name].set_value(port, value)

    def initialize(self) -> None:
        """Instantiate (once), set up, apply parameters and initialise in data-flow order."""
        if not self._built:
            self.build()
        for component in self.components.values():
            # Instantiated once, whichever master does it (see _INSTANTIATED).
            if component not in _INSTANTIATED:
                component.instantiate()
                _INSTANTIATED.add(component)
        for component in self.components.values():
            component.terminated = False
            component.setup_experiment(self.start, self.stop)
        for component in self.components.values():
            component.enter_initialization()
        self._apply_parameters()
        for event in self.events:
            if event.time <= self.start:
                self.components[event.component].set_value(event.port, event.value)
        settle_initial_values(self._init_stages)
        self._initialized = True

    def run(self) -> RunResult:
        """Step from start to stop, or until a stop condition or a failing component."""
        ended = self.start_run()
        return ended if ended is not None else self.advance()  # type: ignore[return-value]

    # A run can also be driven piecewise (an environment that hands every decision to an
    # outside agent): start_run, then advance to chosen points; run() is exactly that, in
    # one piece, so both give the same values.
    def start_run(self) -> RunResult | None:
        """Initialise (if needed), record the start and check the stop conditions; the
        result if the run ended there, else None and :meth:`advance` continues it."""
        self._ended = None
        if not self._initialized:
            try:
                self.initialize()
            except HarnessError:
                raise
            except ComponentError as exc:
                return self._end(failed_initialization(self.start, exc.status, str(exc)))
            except Exception as exc:  # a component's bug ends the run, not the process
                return self._end(
                    failed_initialization(self.start, Status.ERROR, f"{type(exc).__name__}: {exc}")
                )
        self._initialized = False  # a new run needs a new initialisation (or a reset)
        # Once per run, not per advance() (an environment's every decision): the exchange at a
        # step's start (Jacobi), then per component its moves and step (Gauss-Seidel).
        self._plan = SCHEMES[self.algorithm].step_plan(self._stages)
        self._events_left = [e for e in self.events if e.time > self.start]
        self._event_index = 0
        self._position = (0, 0)
        try:
            for observer in self.observers:
                observer.record(self.start)
            stopped = self._check_stop(self.start, 0)
        except ComponentError as exc:
            return self._end(
                failed(culprit(exc, None, self.components), exc.status, str(exc), self.start, 0)
            )
        except Exception as exc:  # a plug-in's bug ends the trial, not the sweep
            name = culprit(exc, None, self.components)
            return self._end(
                failed(name, Status.ERROR, f"{type(exc).__name__}: {exc}", self.start, 0)
            )
        return self._end(stopped) if stopped is not None else None

    def _end(self, result: RunResult) -> RunResult:
        self._ended = result
        return result

    @property
    def position(self) -> tuple[int, int]:
        """Where a started run stands: (step, index in :attr:`order` of the next component)."""
        if self._position is None:
            raise AttributeError("position: no run was started (call start_run() first)")
        return self._position

    def advance(self, until_step: int | None = None, until_stage: int = 0) -> RunResult | None:
        """Continue a started run up to step ``until_step`` (default: the stop time), and
        within that step up to (not including) the component at ``until_stage`` of
        :attr:`order`; the result if the run ended on the way, else None."""
        if self._position is None or self._plan is None:
            raise HarnessError("advance() needs a started run: call start_run() first")
        if self._ended is not None:
            return self._ended
        target = (self.n_steps, 0) if until_step is None else (until_step, until_stage)
        n, first = self._position
        events = self._events_left
        event_index = self._event_index
        next_event = events[event_index].time if event_index < len(events) else math.inf
        h = self.step
        start = self.start
        stop = self.stop
        observers = self.observers
        recording = [o for o in observers if o.every == 1]
        sparse = [o for o in observers if o.every != 1]
        has_stop = bool(self._stop_getters)
        tolerance = 1e-9 * h
        components = self.components
        # What each step does, looked up once per run (start_run, where the plan is made).
        exchange, steps = self._plan.exchange, self._plan.steps
        warning = int(Status.WARNING)
        records = [o.record for o in recording]
        # The shortened last step, if any (n == -1 never happens).
        last = self.n_steps - 1 if self.last_step != h else -1
        whole = len(steps)
        component: Component | None = None
        t = start + n * h
        try:
            while n < self.n_steps and (n, first) < target:
                t = start + n * h
                if n == last:
                    h = self.last_step
                if first == 0:
                    while next_event <= t + tolerance:
                        e = events[event_index]
                        component = components[e.component]
                        component.set_value(e.port, e.value)
                        event_index += 1
                        next_event = (
                            events[event_index].time if event_index < len(events) else math.inf
                        )
                    if exchange is not None:
                        component = None
                        exchange()
                # a pause within this step: only the components before it step now
                upto = target[1] if n == target[0] else whole
                partial = first or upto < whole
                for component, do_step, moves in steps[first:upto] if partial else steps:
                    for fetch, store in moves:
                        store(fetch())
                    status = do_step(t, h)
                    if status > warning:
                        return self._end(step_failed(component, status, t, n))
                if upto < whole:  # paused within the step
                    first = upto
                    break
                t_next = start + (n + 1) * h if n != last else stop
                for record in records:
                    record(t_next)
                for observer in sparse:
                    if (n + 1) % observer.every == 0:
                        observer.record(t_next)
                if has_stop:
                    stopped = self._check_stop(t_next, n + 1)
                    if stopped is not None:
                        return self._end(stopped)
                n, first = n + 1, 0
        except ComponentError as exc:
            # A step, an event or a transfer (getter or setter) failed: the run ends here and
            # what was recorded so far stays valid.
            return self._end(
                failed(culprit(exc, component, self.components), exc.status, str(exc), t, n)
            )
        except Exception as exc:  # a plug-in's bug ends the trial, not the sweep
            name = culprit(exc, component, self.components)
            return self._end(failed(name, Status.ERROR, f"{type(exc).__name__}: {exc}", t, n))
        self._position = (n, first)
        self._event_index = event_index
        if n >= self.n_steps:
            return self._end(RunResult(Status.OK, self.stop, "stop time", steps=self.n_steps))
        return None

    def _check_stop(self, t: float, steps: int) -> RunResult | None:
        for label, getter in self._stop_getters:
            if getter()[0]:
                return RunResult(Status.OK, t, f"stop condition {label}", steps=steps)
        return None

    def reset(self) -> None:
        """Reset every component (FMI reset) and clear the observers, for the next episode."""
        for component in self.components.values():
            component.reset()
        for observer in self.observers:
            observer.clear()
        self._initialized = False

    def terminate(self) -> None:
        """Terminate every component a master instantiated (FMI terminate, free instance)."""
        for component in self.components.values():
            if component in _INSTANTIATED:
                component.terminate()
                _INSTANTIATED.discard(component)

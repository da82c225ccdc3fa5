"""The co-simulation master: owns time, steps components, moves values along connections.

Roles are kept apart as in libcosim: the master owns time and the stepping order; components
are stepped (:mod:`harness.component`, :mod:`harness.fmu`); observers record
(:mod:`harness.observers`); scenario events manipulate (:class:`Event`).

Schemes and the delay they put on a connection ``a.y -> b.u`` (communication step h):

* **Jacobi**: every component gets its inputs from the outputs at t, then all step from t to
  t + h. Every connection carries a delay of one communication step.
* **Gauss-Seidel** (the default): components step one after the other in data-flow order and
  a component's inputs are read after its sources have stepped, i.e. at t + h: a connection
  whose source steps earlier has no delay. A loop is broken at the input of a component
  without direct feedthrough (a state-holding one, such as the plant), which steps first and
  reads the loop's value of t: that connection (the "back edge") carries one step of delay.
  A loop made only of direct-feedthrough components cannot be ordered that way (an algebraic
  loop) and is refused; Jacobi accepts it.

:meth:`Master.delays` lists the delay (in steps) of every connection under the chosen scheme.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from harness.component import Causality, Component, ComponentError, Status
from harness.errors import HarnessError
from harness.observers import Observer
from harness.spec import check_ports

ALGORITHMS = ("gauss-seidel", "jacobi")


@dataclass(frozen=True)
class Connection:
    source: str  # component name
    source_port: str
    target: str
    target_port: str

    def __str__(self) -> str:
        return f"{self.source}.{self.source_port} -> {self.target}.{self.target_port}"


@dataclass(frozen=True)
class Event:
    """A scenario event: at ``time`` set ``component.port`` (a parameter or free input)."""

    time: float
    component: str
    port: str
    value: Any


@dataclass
class RunResult:
    """How a run ended."""

    status: Status
    time: float
    reason: str
    message: str = ""
    steps: int = 0
    failed_component: str = ""

    @property
    def ok(self) -> bool:
        return self.status <= Status.WARNING


@dataclass
class _Transfer:
    """Values moved from one source component to one target component, as one batch."""

    getter: Callable[[], list[Any]]
    setter: Callable[[Sequence[Any]], None]


@dataclass
class _Stage:
    component: Component
    transfers: list[_Transfer] = field(default_factory=list)


def split_variable(text: str) -> tuple[str, str]:
    """``"comp.port"`` -> ``("comp", "port")``; the port may itself contain dots."""
    name, dot, port = text.partition(".")
    if not dot or not name or not port:
        raise HarnessError(f"variable {text!r} is not of the form component.port")
    return name, port


class Master:
    """Fixed-step co-simulation master.

    ``step`` is the communication step h; ``stop - start`` must be a whole number of steps.
    """

    def __init__(
        self,
        step: float,
        start: float = 0.0,
        stop: float = 1.0,
        algorithm: str = "gauss-seidel",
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
        self.n_steps = self._whole_steps(self.stop - self.start, "stop - start")
        self.algorithm = algorithm
        self.components: dict[str, Component] = {}
        self.connections: list[Connection] = []
        self.observers: list[Observer] = []
        self.events: list[Event] = []
        self.stop_conditions: list[tuple[str, str]] = []
        self.parameters: dict[tuple[str, str], Any] = {}
        self._built = False
        self._instantiated = False
        self._order: list[str] = []
        self._stages: list[_Stage] = []
        self._stop_getters: list[tuple[str, Callable[[], list[Any]]]] = []

    # ---- building a system ------------------------------------------------------------------
    def _whole_steps(self, interval: float, what: str) -> int:
        n = round(interval / self.step)
        if n < 1 or abs(n * self.step - interval) > 1e-9 * max(1.0, abs(interval)):
            raise HarnessError(
                f"step {self.step!r} does not divide the interval {what} = {interval!r}; "
                "choose a step that fits a whole number of times"
            )
        return n

    def add(self, component: Component) -> Component:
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
        sinfo, dinfo = src.port(sport), dst.port(dport)
        if sinfo.causality is not Causality.OUTPUT:
            raise HarnessError(
                f"connection {source} -> {target}: {source} is a {sinfo.causality.value}, "
                "a connection starts at an output"
            )
        if dinfo.causality is not Causality.INPUT:
            raise HarnessError(
                f"connection {source} -> {target}: {target} is a {dinfo.causality.value}, "
                "a connection ends at an input"
            )
        if sinfo.type is not dinfo.type:
            raise HarnessError(
                f"connection {source} -> {target}: type {sinfo.type.value} cannot feed "
                f"{dinfo.type.value}"
            )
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

    def set(self, variable: str, value: Any) -> None:
        """Set a parameter or an unconnected input before the run (kept across resets)."""
        component, port = self._resolve(variable, "value of")
        info = component.port(port)
        if info.causality not in (Causality.PARAMETER, Causality.INPUT):
            raise HarnessError(
                f"{variable} is a {info.causality.value}; only parameters and inputs can be set"
            )
        self.parameters[(component.name, port)] = value

    def observe(self, variables: Sequence[str], every: int = 1) -> Observer:
        """Record ``variables`` (``comp.port``) at the start and after every ``every`` steps."""
        resolved = [self._resolve(v, "observed variable") for v in variables]
        observer = Observer(resolved, every=every)
        self.observers.append(observer)
        return observer

    def stop_when(self, variable: str) -> None:
        """End the run early as soon as the Boolean output ``variable`` is true."""
        component, port = self._resolve(variable, "stop condition")
        if component.port(port).causality is not Causality.OUTPUT:
            raise HarnessError(f"stop condition {variable} must be an output")
        self.stop_conditions.append((component.name, port))

    def at(self, time: float, variable: str, value: Any) -> Event:
        """Scenario event: set parameter or free input ``variable`` to ``value`` at ``time``."""
        component, port = self._resolve(variable, "event target")
        info = component.port(port)
        if info.causality not in (Causality.PARAMETER, Causality.INPUT):
            raise HarnessError(
                f"event target {variable} is a {info.causality.value}; "
                "events change parameters and inputs"
            )
        if not (self.start <= time <= self.stop):
            raise HarnessError(
                f"event time {time!r} for {variable} lies outside [{self.start}, {self.stop}]"
            )
        event = Event(float(time), component.name, port, value)
        self.events.append(event)
        self.events.sort(key=lambda e: e.time)
        self._built = False
        return event

    # ---- analysis ---------------------------------------------------------------------------
    def build(self) -> None:
        """Check the system against the specs and compute the stepping order."""
        for component in self.components.values():
            kind = getattr(component, "kind", "")
            if kind:
                check_ports(component.name, {p.name: p for p in component.port_list}, kind)
        connected = {(c.target, c.target_port) for c in self.connections}
        for event in self.events:
            if (event.component, event.port) in connected:
                raise HarnessError(
                    f"event target {event.component}.{event.port} is a connected input; "
                    "an event can only set a parameter or a free input"
                )
        self._order = self._stepping_order()
        position = {name: i for i, name in enumerate(self._order)}
        self._stages = []
        for name in self._order:
            stage = _Stage(self.components[name])
            by_source: dict[str, list[Connection]] = {}
            for c in self.connections:
                if c.target == name:
                    by_source.setdefault(c.source, []).append(c)
            # Sources that step earlier first: their values are the newest (t + h).
            for source in sorted(by_source, key=position.__getitem__):
                group = by_source[source]
                stage.transfers.append(
                    _Transfer(
                        self.components[source].make_getter([c.source_port for c in group]),
                        stage.component.make_setter([c.target_port for c in group]),
                    )
                )
            self._stages.append(stage)
        self._stop_getters = [
            (f"{n}.{p}", self.components[n].make_getter([p])) for n, p in self.stop_conditions
        ]
        self._built = True

    def _stepping_order(self) -> list[str]:
        names = list(self.components)
        if self.algorithm == "jacobi":
            return names  # every connection is delayed: any order is the same
        edges = {(c.source, c.target) for c in self.connections}
        # Break loops at the inputs of components without direct feedthrough, then the
        # remaining graph must be acyclic.
        relaxed = set(edges)
        for scc in _strongly_connected(names, edges):
            if len(scc) > 1 or (scc[0], scc[0]) in edges:
                members = set(scc)
                for s, d in edges:
                    if (
                        s in members
                        and d in members
                        and not getattr(self.components[d], "direct_feedthrough", True)
                    ):
                        relaxed.discard((s, d))
        for scc in _strongly_connected(names, relaxed):
            if len(scc) > 1 or (scc[0], scc[0]) in relaxed:
                loop = " -> ".join([*scc, scc[0]])
                raise HarnessError(
                    f"algebraic loop {loop}: every component in it has direct feedthrough, "
                    "so gauss-seidel cannot order it; use algorithm = 'jacobi'"
                )
        return _topological(names, relaxed)

    def delays(self) -> dict[str, int]:
        """Delay of each connection in communication steps under the chosen scheme."""
        if not self._built:
            self.build()
        if self.algorithm == "jacobi":
            return {str(c): 1 for c in self.connections}
        position = {name: i for i, name in enumerate(self._order)}
        return {
            str(c): 0 if position[c.source] < position[c.target] else 1 for c in self.connections
        }

    @property
    def order(self) -> list[str]:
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
            # A component can outlive a master (a trial runner reuses its plant and a loaded
            # FMU across scenarios): instantiate it once, reset it between runs.
            if not getattr(component, "_instantiated_by_master", False):
                component.instantiate()
                component._instantiated_by_master = True  # type: ignore[attr-defined]
        self._instantiated = True
        for component in self.components.values():
            component.setup_experiment(self.start, self.stop)
        for component in self.components.values():
            component.enter_initialization()
        self._apply_parameters()
        for event in self.events:
            if event.time <= self.start:
                self.components[event.component].set_value(event.port, event.value)
        for stage in self._stages:
            for transfer in stage.transfers:
                transfer.setter(transfer.getter())
            stage.component.exit_initialization()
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
        self._ended: RunResult | None = None
        if not getattr(self, "_initialized", False):
            try:
                self.initialize()
            except HarnessError:
                raise
            except ComponentError as exc:
                return self._end(self._failed_initialization(exc.status, str(exc)))
            except Exception as exc:  # a component's bug ends the run, not the process
                return self._end(
                    self._failed_initialization(Status.ERROR, f"{type(exc).__name__}: {exc}")
                )
        for observer in self.observers:
            observer.record(self.start)
        stopped = self._check_stop(self.start, 0)
        if stopped is not None:
            return self._end(stopped)
        events = [e for e in self.events if e.time > self.start]
        self._events_left = events
        self._event_index = 0
        self._position = (0, 0)
        self._initialized = False  # a new run needs a new initialisation (or a reset)
        return None

    def _end(self, result: RunResult) -> RunResult:
        self._ended = result
        return result

    def advance(self, until_step: int | None = None, until_stage: int = 0) -> RunResult | None:
        """Continue a started run up to step ``until_step`` (default: the stop time), and
        within that step up to (not including) the component at ``until_stage`` of
        :attr:`order`; the result if the run ended on the way, else None."""
        if not hasattr(self, "_position"):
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
        stages = self._stages
        jacobi = self.algorithm == "jacobi"
        observers = self.observers
        recording = [o for o in observers if o.every == 1]
        sparse = [o for o in observers if o.every != 1]
        has_stop = bool(self._stop_getters)
        tolerance = 1e-9 * h
        # what each step does, looked up once
        plan = [(st.component, [(tr.getter, tr.setter) for tr in st.transfers]) for st in stages]
        records = [o.record for o in recording]
        while n < self.n_steps and (n, first) < target:
            t = start + n * h
            if first == 0:
                while next_event <= t + tolerance:
                    e = events[event_index]
                    self.components[e.component].set_value(e.port, e.value)
                    event_index += 1
                    next_event = events[event_index].time if event_index < len(events) else math.inf
                if jacobi:
                    snapshot = [[tr.getter() for tr in st.transfers] for st in stages]
                    for stage, values in zip(stages, snapshot, strict=True):
                        for tr, v in zip(stage.transfers, values, strict=True):
                            tr.setter(v)
            last = target[1] if n == target[0] else len(plan)
            for component, moves in plan[first:last] if first or last < len(plan) else plan:
                if not jacobi:
                    for getter, setter in moves:
                        setter(getter())
                try:
                    status = component.do_step(t, h)
                except ComponentError as exc:
                    return self._end(self._failed(component, exc.status, str(exc), t, n))
                except Exception as exc:  # a plug-in's bug ends the trial, not the sweep
                    return self._end(
                        self._failed(component, Status.ERROR, f"{type(exc).__name__}: {exc}", t, n)
                    )
                if status > Status.WARNING:
                    message = getattr(component, "message", "") or (
                        f"do_step returned {Status(status).name.lower()}"
                    )
                    return self._end(self._failed(component, Status(status), message, t, n))
            if last < len(plan):  # paused within the step
                first = last
                break
            t_next = start + (n + 1) * h
            for record in records:
                record(t_next)
            for observer in sparse:
                if (n + 1) % observer.every == 0:
                    observer.record(t_next)
            n, first = n + 1, 0
            if has_stop:
                stopped = self._check_stop(t_next, n)
                if stopped is not None:
                    return self._end(stopped)
        self._position = (n, first)
        self._event_index = event_index
        if n >= self.n_steps:
            return self._end(RunResult(Status.OK, self.stop, "stop time", steps=self.n_steps))
        return None

    @property
    def position(self) -> tuple[int, int]:
        """Where a started run stands: (step, index in :attr:`order` of the next component)."""
        return self._position

    def _check_stop(self, t: float, steps: int) -> RunResult | None:
        for label, getter in self._stop_getters:
            if getter()[0]:
                return RunResult(Status.OK, t, f"stop condition {label}", steps=steps)
        return None

    def _failed_initialization(self, status: Status, message: str) -> RunResult:
        return RunResult(status, self.start, "initialization failed", message=message)

    def _failed(
        self, component: Component, status: Status, message: str, t: float, n: int
    ) -> RunResult:
        return RunResult(
            status,
            t,
            f"{component.name} failed at t = {t:g} s",
            message=f"{component.name}: {message}",
            steps=n,
            failed_component=component.name,
        )

    def reset(self) -> None:
        """Reset every component (FMI reset) and clear the observers, for the next episode."""
        for component in self.components.values():
            component.reset()
        for observer in self.observers:
            observer.clear()
        self._initialized = False

    def terminate(self) -> None:
        for component in self.components.values():
            if getattr(component, "_instantiated_by_master", False):
                component.terminate()
                component._instantiated_by_master = False  # type: ignore[attr-defined]
        self._instantiated = False


def _strongly_connected(names: list[str], edges: set[tuple[str, str]]) -> list[list[str]]:
    """Tarjan's strongly connected components (iterative), each in insertion order."""
    successors: dict[str, list[str]] = {n: [] for n in names}
    for s, d in edges:
        successors[s].append(d)
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    result: list[list[str]] = []
    counter = 0
    for root in names:
        if root in index:
            continue
        work = [(root, 0)]
        while work:
            node, i = work.pop()
            if i == 0:
                index[node] = low[node] = counter
                counter += 1
                stack.append(node)
                on_stack.add(node)
            recurse = False
            for j in range(i, len(successors[node])):
                nxt = successors[node][j]
                if nxt not in index:
                    work.append((node, j + 1))
                    work.append((nxt, 0))
                    recurse = True
                    break
                if nxt in on_stack:
                    low[node] = min(low[node], index[nxt])
            if recurse:
                continue
            if low[node] == index[node]:
                scc = []
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    scc.append(w)
                    if w == node:
                        break
                result.append(sorted(scc, key=names.index))
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[node])
    return result


def _topological(names: list[str], edges: set[tuple[str, str]]) -> list[str]:
    """Kahn's algorithm; ties broken by insertion order so the order is reproducible."""
    indegree = {n: 0 for n in names}
    for _, d in edges:
        indegree[d] += 1
    order: list[str] = []
    ready = [n for n in names if indegree[n] == 0]
    while ready:
        ready.sort(key=names.index)
        node = ready.pop(0)
        order.append(node)
        for s, d in sorted(edges):
            if s == node:
                indegree[d] -= 1
                if indegree[d] == 0:
                    ready.append(d)
    return order

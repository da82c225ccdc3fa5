"""The co-simulation master: owns time, steps components, moves values along connections.

Roles are kept apart as in libcosim: the master owns time and the stepping order; components
are stepped (:mod:`harness.cosim.component`, :mod:`harness.cosim.fmu`); observers record
(:mod:`harness.cosim.observers`); scenario events manipulate (:class:`Event`).

Schemes and the delay they put on a connection ``a.y -> b.u`` (communication step h):

* **Jacobi**: every component gets its inputs from the outputs at t, then all step from t to
  t + h. Every connection carries a delay of one communication step.
* **Gauss-Seidel** (the default): components step one after the other in data-flow order and
  a component's inputs are read after its sources have stepped, i.e. at t + h: a connection
  whose source steps earlier has no delay. A loop is broken at the input of a component
  without direct feedthrough (a state-holding one, such as the plant), which steps first and
  reads the loop's value of t: that connection (the "back edge") carries one step of delay.
  Feedthrough is taken per output (FMI ModelStructure; :meth:`Component.output_dependencies`
  for native components), so a loop between components is an algebraic loop only when it
  closes at port level (an input that feeds an output directly, all the way round): that is
  refused, Jacobi accepts it. A loop that closes only between components is broken at an
  input that feeds no output directly, else at the connection into the component listed
  first.

Initialisation: in initialisation mode the values of the connections are transferred
repeatedly until they no longer change (at most one round per component, as libcosim does),
then the components leave initialisation mode in data-flow order with their inputs
transferred just before; so initial values do not depend on the order of the components.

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
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from harness.common.errors import HarnessError
from harness.cosim.component import (
    Causality,
    Component,
    ComponentError,
    PortInfo,
    PortType,
    Status,
    Variability,
)
from harness.cosim.observers import Observer
from harness.cosim.spec import check_ports

log = logging.getLogger(__name__)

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
    """Values moved from one source component to one target component, as one batch.

    ``getter``/``setter`` move the values as Python lists (initialisation compares them);
    ``fetch``/``store`` are what a step calls, ``store(fetch())``: the same pair, or for two
    FMUs a fetch into a buffer they share and a store from it (no Python objects between).
    """

    getter: Callable[[], list[Any]]
    setter: Callable[[Sequence[Any]], None]
    fetch: Callable[[], Any]
    store: Callable[..., None]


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
        self.parameters: dict[tuple[str, str], Any] = {}
        self._built = False
        self._instantiated = False
        self._order: list[str] = []
        self._stages: list[_Stage] = []
        self._init_stages: list[_Stage] = []
        self._stop_getters: list[tuple[str, Callable[[], list[Any]]]] = []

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
        if sinfo.type is PortType.REAL:
            _check_units(f"connection {source} -> {target}", source, sinfo, target, dinfo)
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
        self.parameters[(component.name, port)] = _checked_value(variable, info, value)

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

    def at(self, time: float, variable: str, value: Any) -> Event:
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
        value = _checked_value(f"event value of {variable}", info, value)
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
        if self.shorten_last_step and self.last_step != self.step:
            for component in self.components.values():
                if getattr(component, "can_handle_variable_step", True) is False:
                    raise HarnessError(
                        f"shorten_last_step: component {component.name!r} cannot handle a "
                        "variable communication step (canHandleVariableCommunicationStepSize "
                        "is false); choose a step that divides stop - start"
                    )
        self._order = self._stepping_order()
        self._stages = self._make_stages(self._order)
        # Initialisation in data-flow order whatever the scheme, so that initial values do
        # not depend on the order of the components in the file.
        init_order = self._order if self.algorithm != "jacobi" else self._data_flow_order(False)
        self._init_stages = (
            self._stages if init_order == self._order else self._make_stages(init_order)
        )
        self._stop_getters = [
            (f"{n}.{p}", self.components[n].make_getter([p])) for n, p in self.stop_conditions
        ]
        self._built = True

    def _make_stages(self, order: list[str]) -> list[_Stage]:
        position = {name: i for i, name in enumerate(order)}
        stages = []
        for name in order:
            stage = _Stage(self.components[name])
            by_source: dict[str, list[Connection]] = {}
            for c in self.connections:
                if c.target == name:
                    by_source.setdefault(c.source, []).append(c)
            # Sources that step earlier first: their values are the newest (t + h).
            for source in sorted(by_source, key=position.__getitem__):
                group = by_source[source]
                src = self.components[source]
                outputs, inputs = [c.source_port for c in group], [c.target_port for c in group]
                getter, setter = src.make_getter(outputs), stage.component.make_setter(inputs)
                make_transfer = getattr(src, "make_transfer", None)
                pair = make_transfer(outputs, stage.component, inputs) if make_transfer else None
                fetch, store = pair if pair is not None else (getter, setter)
                stage.transfers.append(_Transfer(getter, setter, fetch, store))
            stages.append(stage)
        return stages

    def _stepping_order(self) -> list[str]:
        if self.algorithm == "jacobi":
            return list(self.components)  # every connection is delayed: any order is the same
        return self._data_flow_order(True)

    def _dependencies(self) -> dict[str, dict[str, tuple[str, ...]]]:
        return {name: c.output_dependencies() for name, c in self.components.items()}

    def _algebraic_loop(self, deps: dict[str, dict[str, tuple[str, ...]]]) -> str | None:
        """A loop at port level (connections and direct feedthrough), as text, or None."""
        nodes: list[str] = []
        edges: set[tuple[str, str]] = set()
        for name, component in self.components.items():
            nodes.extend(f"{name}.{p.name}" for p in component.port_list)
            for output, inputs in deps[name].items():
                edges.update((f"{name}.{i}", f"{name}.{output}") for i in inputs)
        edges.update(
            (f"{c.source}.{c.source_port}", f"{c.target}.{c.target_port}") for c in self.connections
        )
        for scc in _strongly_connected(nodes, edges):
            if len(scc) < 2:
                continue
            members = set(scc)
            successors = {n: sorted(d for s, d in edges if s == n and d in members) for n in scc}
            path, seen = [scc[0]], {scc[0]: 0}
            while True:  # walk inside the component until a port repeats: that is a loop
                nxt = successors[path[-1]][0]
                if nxt in seen:
                    cycle = path[seen[nxt] :]
                    break
                seen[nxt] = len(path)
                path.append(nxt)
            comps = [cycle[0].partition(".")[0]]
            for port in cycle[1:]:
                owner = port.partition(".")[0]
                if owner != comps[-1]:
                    comps.append(owner)
            if comps[-1] == comps[0] and len(comps) > 1:
                comps.pop()
            rotate = min(range(len(comps)), key=lambda i: list(self.components).index(comps[i]))
            comps = comps[rotate:] + comps[:rotate]
            return f"{' -> '.join([*comps, comps[0]])} (through {' -> '.join(cycle)})"
        return None

    def _data_flow_order(self, refuse_algebraic_loops: bool) -> list[str]:
        names = list(self.components)
        deps = self._dependencies()
        if refuse_algebraic_loops:
            loop = self._algebraic_loop(deps)
            if loop is not None:
                raise HarnessError(
                    f"algebraic loop {loop}: every input on it feeds an output directly, "
                    "so gauss-seidel cannot order it; use algorithm = 'jacobi'"
                )
        feeds = {name: {i for inputs in d.values() for i in inputs} for name, d in deps.items()}
        ends: dict[tuple[str, str], set[str]] = {}
        for c in self.connections:
            ends.setdefault((c.source, c.target), set()).add(c.target_port)
        edges = set(ends)
        # A loop between components is broken where the delay lands on a state: at a
        # connection whose inputs feed no output directly (the plant, a filter).
        relaxed = set(edges)
        for scc in _strongly_connected(names, edges):
            if len(scc) > 1 or (scc[0], scc[0]) in edges:
                members = set(scc)
                for s, d in edges:
                    if s in members and d in members and not ends[(s, d)] & feeds[d]:
                        relaxed.discard((s, d))
        # What is left closes between components only (no port-level loop), or is an
        # algebraic loop that Jacobi initialises: break it at the connections into the
        # component listed first, so that the order is still reproducible.
        position = {name: i for i, name in enumerate(names)}
        for scc in _strongly_connected(names, relaxed):
            if len(scc) > 1 or (scc[0], scc[0]) in relaxed:
                members = set(scc)
                for s, d in list(relaxed):
                    if s in members and d in members and position[s] >= position[d]:
                        relaxed.discard((s, d))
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
            component.terminated = False
            component.setup_experiment(self.start, self.stop)
        for component in self.components.values():
            component.enter_initialization()
        self._apply_parameters()
        for event in self.events:
            if event.time <= self.start:
                self.components[event.component].set_value(event.port, event.value)
        stages = self._init_stages
        # Initialisation mode: transfer until nothing changes (an FMU computes its outputs
        # from its inputs here), at most one round per component (a chain of n components
        # needs n - 1 rounds in the worst order, plus one that sees no change).
        previous = None
        for _ in range(len(stages) + 1):
            values = []
            for stage in stages:
                for transfer in stage.transfers:
                    v = transfer.getter()
                    transfer.setter(v)
                    values.append(v)
            if values == previous:
                break
            previous = values
        for stage in stages:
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
        self._initialized = False  # a new run needs a new initialisation (or a reset)
        self._events_left = [e for e in self.events if e.time > self.start]
        self._event_index = 0
        self._position = (0, 0)
        try:
            for observer in self.observers:
                observer.record(self.start)
            stopped = self._check_stop(self.start, 0)
        except ComponentError as exc:
            return self._end(
                self._failed(self._culprit(exc, None), exc.status, str(exc), self.start, 0)
            )
        except Exception as exc:  # a plug-in's bug ends the trial, not the sweep
            culprit = self._culprit(exc, None)
            return self._end(
                self._failed(culprit, Status.ERROR, f"{type(exc).__name__}: {exc}", self.start, 0)
            )
        return self._end(stopped) if stopped is not None else None

    def _end(self, result: RunResult) -> RunResult:
        self._ended = result
        return result

    @property
    def position(self) -> tuple[int, int]:
        """Where a started run stands: (step, index in :attr:`order` of the next component)."""
        return self._position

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
        stop = self.stop
        stages = self._stages
        jacobi = self.algorithm == "jacobi"
        observers = self.observers
        recording = [o for o in observers if o.every == 1]
        sparse = [o for o in observers if o.every != 1]
        has_stop = bool(self._stop_getters)
        tolerance = 1e-9 * h
        components = self.components
        # What each step does, looked up once. Jacobi: every transfer reads the values of t
        # first (one flat list), then every component steps.
        plan = [
            (st.component, st.component.do_step, [(tr.fetch, tr.store) for tr in st.transfers])
            for st in stages
        ]
        steppers = [(component, do_step) for component, do_step, _ in plan]
        getters = [tr.fetch for st in stages for tr in st.transfers]
        setters = [tr.store for st in stages for tr in st.transfers]
        buffered = all(
            tr.fetch is not tr.getter for st in stages for tr in st.transfers
        )  # every fetch fills a buffer and returns nothing
        warning = int(Status.WARNING)
        records = [o.record for o in recording]
        # The shortened last step, if any (n == -1 never happens).
        last = self.n_steps - 1 if self.last_step != h else -1
        whole = len(plan)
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
                    if jacobi:
                        component = None
                        if buffered:  # FMU to FMU: fetch into the shared buffers, then store
                            for fetch in getters:
                                fetch()
                            for store in setters:
                                store()
                        else:
                            values = [getter() for getter in getters]
                            for setter, v in zip(setters, values, strict=True):
                                setter(v)
                # a pause within this step: only the components before it step now
                upto = target[1] if n == target[0] else whole
                partial = first or upto < whole
                if jacobi:
                    for component, do_step in steppers[first:upto] if partial else steppers:
                        status = do_step(t, h)
                        if status > warning:
                            return self._end(self._step_failed(component, status, t, n))
                else:
                    for component, do_step, moves in plan[first:upto] if partial else plan:
                        for getter, setter in moves:
                            setter(getter())
                        status = do_step(t, h)
                        if status > warning:
                            return self._end(self._step_failed(component, status, t, n))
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
                self._failed(self._culprit(exc, component), exc.status, str(exc), t, n)
            )
        except Exception as exc:  # a plug-in's bug ends the trial, not the sweep
            culprit = self._culprit(exc, component)
            return self._end(
                self._failed(culprit, Status.ERROR, f"{type(exc).__name__}: {exc}", t, n)
            )
        self._position = (n, first)
        self._event_index = event_index
        if n >= self.n_steps:
            return self._end(RunResult(Status.OK, self.stop, "stop time", steps=self.n_steps))
        return None

    def _culprit(self, exc: Exception, component: Component | None) -> str:
        named = getattr(exc, "component", "")
        if named in self.components:
            return named
        return component.name if component is not None else "transfer"

    def _step_failed(self, component: Component, status: Status, t: float, n: int) -> RunResult:
        if component.terminated:
            # The component ended the simulation (fmi2Terminated): a normal end at the last
            # communication point every component completed.
            return RunResult(
                Status.OK,
                t,
                f"{component.name} terminated the simulation",
                message=getattr(component, "message", ""),
                steps=n,
            )
        message = getattr(component, "message", "") or (
            f"do_step returned {Status(status).name.lower()}"
        )
        return self._failed(component.name, Status(status), message, t, n)

    def _check_stop(self, t: float, steps: int) -> RunResult | None:
        for label, getter in self._stop_getters:
            if getter()[0]:
                return RunResult(Status.OK, t, f"stop condition {label}", steps=steps)
        return None

    def _failed_initialization(self, status: Status, message: str) -> RunResult:
        return RunResult(status, self.start, "initialization failed", message=message)

    def _failed(self, name: str, status: Status, message: str, t: float, n: int) -> RunResult:
        # The reason names no time: RunResult.time carries it, and reports print it once.
        return RunResult(
            status,
            t,
            f"{name} failed",
            message=f"{name}: {message}",
            steps=n,
            failed_component=name,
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


def _check_units(where: str, source: str, sinfo: PortInfo, target: str, dinfo: PortInfo) -> None:
    """Declared units must agree; a missing one is accepted with a warning naming the port."""
    if sinfo.unit and dinfo.unit and sinfo.unit != dinfo.unit:
        raise HarnessError(
            f"{where}: unit {sinfo.unit!r} of {source} differs from unit {dinfo.unit!r} of "
            f"{target}; connected Real ports must declare the same unit (or none)"
        )
    if bool(sinfo.unit) != bool(dinfo.unit):
        missing, other, unit = (
            (source, target, dinfo.unit) if not sinfo.unit else (target, source, sinfo.unit)
        )
        log.warning(
            "%s: %s declares no unit; taken as %r, the unit of %s", where, missing, unit, other
        )


_TYPE_NEEDS = {
    PortType.REAL: "a number",
    PortType.INTEGER: "a whole number",
    PortType.BOOLEAN: "true or false",
    PortType.STRING: "a string",
}


def _checked_value(what: str, port: PortInfo, value: Any) -> Any:
    """``value`` converted to the type of ``port``, or a one-line error naming both."""
    t = port.type
    ok: Any = None
    if t is PortType.REAL:
        if isinstance(value, int | float) and not isinstance(value, bool):
            ok = float(value)
    elif t is PortType.INTEGER:
        if isinstance(value, int) and not isinstance(value, bool):
            ok = value
        elif isinstance(value, float) and value.is_integer():
            ok = int(value)
    elif t is PortType.BOOLEAN:
        if isinstance(value, bool):
            ok = value
    elif isinstance(value, str):
        ok = value
    if ok is None:
        raise HarnessError(
            f"{what} = {value!r}: {port.name} is a {t.value} {port.causality.value}, "
            f"it takes {_TYPE_NEEDS[t]}"
        )
    return ok

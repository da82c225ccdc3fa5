"""System files (TOML): components, connections, experiment, output, scenario events.

Schema::

    [experiment]
    start = 0.0            # s
    stop = 2.0             # s
    step = 0.001           # communication step, s; must divide stop - start
    shorten_last_step = false    # true: a step that does not divide it ends with a shorter one
    algorithm = "gauss-seidel"   # or "jacobi"
    stop_when = ["plant.fallen"] # optional Boolean outputs that end the run early

    [[component]]
    name = "lag"
    fmu = "models/lag.fmu"        # relative to this file; or: class = "package.module:Class"
                                  # or a plug-in name: class = "ankle-pd" (looked up
                                  # by the resolver the caller passes, e.g. the CLI's
                                  # registered controllers)
    kind = "controller"           # optional: check against fmu_specs/<kind>.xml
    parameters = { k = 2.0 }      # start values of parameters, free inputs and outputs
                                  # with initial="exact"; checked against the port's type
    options = { }                 # constructor keyword arguments (class components only)

    [[connection]]
    from = "src.y"
    to = "lag.u"

    [[event]]                     # optional scenario events, at a communication point
    time = 1.0                    # start <= time < stop; after start: inputs, tunable parameters
    variable = "lag.k"
    value = 3.0

    [output]
    variables = ["lag.y", "src.y"]   # default: every output of every component
"""

from __future__ import annotations

import importlib
import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeAlias

from harness.common.errors import HarnessError
from harness.cosim.component import (
    Causality,
    Component,
    Value,
    check_component_parameters,
    check_port_value,
)
from harness.cosim.master import ALGORITHMS, Master, RunResult

Resolver: TypeAlias = Callable[[str], type]
"""Turns a plug-in name of a system file (``class = "ankle-pd"``) into a component class.

The core knows no plug-ins: the caller passes the lookup (the CLI passes
``controller.registry.load_class``), so that system files can name registered components.
"""

# A table of a system file as tomllib parses it: unknown shape until each key is checked
# where it is read (with an error naming the table), so its values stay Any here.
Table: TypeAlias = dict[str, Any]

_TOP_KEYS = {"experiment", "component", "connection", "event", "output"}
_EXPERIMENT_KEYS = {"start", "stop", "step", "algorithm", "stop_when", "shorten_last_step"}
_COMPONENT_KEYS = {"name", "fmu", "class", "kind", "parameters", "options"}


def _number(table: Table, key: str, where: str, default: float | None = None) -> float:
    value = table.get(key, default)
    if value is None:
        raise HarnessError(f"{where}: missing '{key}' (a number)")
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise HarnessError(f"{where}: '{key}' = {value!r} must be a number")
    return float(value)


def _unknown_keys(table: Table, allowed: set[str], where: str) -> None:
    extra = sorted(set(table) - allowed)
    if extra:
        raise HarnessError(
            f"{where}: unknown key {extra[0]!r}; allowed keys: {', '.join(sorted(allowed))}"
        )


def load_class(spec: str, where: str) -> type:
    """Import ``"package.module:Class"``; ``where`` names the table in errors."""
    module_name, colon, attr = spec.partition(":")
    if not colon or not module_name or not attr:
        raise HarnessError(f"{where}: class = {spec!r} must look like 'package.module:Class'")
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise HarnessError(f"{where}: cannot import module {module_name!r} ({exc})") from None
    cls = getattr(module, attr, None)
    if cls is None:
        raise HarnessError(f"{where}: module {module_name!r} has no {attr!r}")
    return cls


def build_component(
    entry: Table, base_dir: Path, where: str, resolve: Resolver | None = None
) -> Component:
    """The component of one ``[[component]]`` table (an FMU, a class, or a plug-in name).

    ``resolve`` looks up a ``class`` that is not ``package.module:Class``; without one such a
    name is refused.
    """
    name = entry.get("name")
    if not isinstance(name, str) or not name:
        raise HarnessError(f"{where}: 'name' must be a non-empty string")
    where = f"{where} {name!r}"
    has_fmu, has_class = "fmu" in entry, "class" in entry
    if has_fmu == has_class:
        raise HarnessError(f"{where}: give exactly one of 'fmu' or 'class'")
    kind = entry.get("kind", "")
    if has_fmu:
        from harness.cosim.fmu import FMUComponent

        if entry.get("options"):
            raise HarnessError(f"{where}: 'options' apply to class components only")
        path = Path(entry["fmu"])
        if not path.is_absolute():
            path = base_dir / path
        return FMUComponent(path, name=name, kind=kind or None)
    target = str(entry["class"])
    if ":" in target:
        cls = load_class(target, where)
    elif resolve is not None:
        # A plug-in name, e.g. a registered controller (`harness controllers`): "ankle-pd".
        cls = resolve(target)
    else:
        raise HarnessError(
            f"{where}: class = {target!r} is a plug-in name, but no resolver of names was "
            "given; use 'package.module:Class'"
        )
    options = entry.get("options", {})
    if not isinstance(options, dict):
        raise HarnessError(f"{where}: 'options' must be a table")
    try:
        component = cls(name=name, **options)
    except TypeError as exc:
        raise HarnessError(f"{where}: cannot construct {entry['class']} ({exc})") from None
    except HarnessError as exc:  # e.g. a controller's missing table: name the component
        raise HarnessError(f"{where}: {exc}") from None
    if not isinstance(component, Component):
        raise HarnessError(f"{where}: {entry['class']} is not a harness Component")
    if kind and kind != component.kind:
        # A class that does not declare the kind is still checked against the named spec.
        component.kind = kind  # type: ignore[misc]  # a per-instance kind
    return component


def load_system(path: str | Path, resolve: Resolver | None = None) -> tuple[Master, list[str]]:
    """Build the master of a system file; returns it and the output variable names.

    ``resolve``: the lookup of plug-in names in ``class`` (see :data:`Resolver`).
    """
    path = Path(path)
    if not path.is_file():
        raise HarnessError(f"system file {str(path)!r} does not exist")
    try:
        data = tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise HarnessError(f"system file {str(path)!r} is not valid TOML ({exc})") from None
    _unknown_keys(data, _TOP_KEYS, f"system file {path.name}")
    experiment = data.get("experiment")
    if not isinstance(experiment, dict):
        raise HarnessError(f"system file {path.name}: missing [experiment] table")
    _unknown_keys(experiment, _EXPERIMENT_KEYS, "[experiment]")
    algorithm = experiment.get("algorithm", "gauss-seidel")
    if algorithm not in ALGORITHMS:
        raise HarnessError(
            f"[experiment] algorithm = {algorithm!r}; allowed: {', '.join(ALGORITHMS)}"
        )
    shorten = experiment.get("shorten_last_step", False)
    if not isinstance(shorten, bool):
        raise HarnessError(f"[experiment] shorten_last_step = {shorten!r} must be true or false")
    master = Master(
        step=_number(experiment, "step", "[experiment]"),
        start=_number(experiment, "start", "[experiment]", 0.0),
        stop=_number(experiment, "stop", "[experiment]"),
        algorithm=algorithm,
        shorten_last_step=shorten,
    )
    components = data.get("component", [])
    if not isinstance(components, list) or not components:
        raise HarnessError(f"system file {path.name}: no [[component]] given")
    for i, entry in enumerate(components):
        where = f"[[component]] #{i + 1}"
        _unknown_keys(entry, _COMPONENT_KEYS, where)
        master.add(build_component(entry, path.parent, where, resolve))
    for entry in components:
        parameters = entry.get("parameters", {})
        if not isinstance(parameters, dict):
            raise HarnessError(f"[[component]] {entry['name']!r}: 'parameters' must be a table")
        for port, value in parameters.items():
            master.set(f"{entry['name']}.{port}", value)
    for i, entry in enumerate(data.get("connection", [])):
        _unknown_keys(entry, {"from", "to"}, f"[[connection]] #{i + 1}")
        if "from" not in entry or "to" not in entry:
            raise HarnessError(f"[[connection]] #{i + 1}: needs 'from' and 'to'")
        master.connect(str(entry["from"]), str(entry["to"]))
    for i, entry in enumerate(data.get("event", [])):
        where = f"[[event]] #{i + 1}"
        _unknown_keys(entry, {"time", "variable", "value"}, where)
        if "variable" not in entry or "value" not in entry:
            raise HarnessError(f"{where}: needs 'time', 'variable' and 'value'")
        master.at(_number(entry, "time", where), str(entry["variable"]), entry["value"])
    for variable in experiment.get("stop_when", []):
        master.stop_when(str(variable))
    output = data.get("output", {})
    _unknown_keys(output, {"variables"}, "[output]")
    variables = output.get("variables")
    if variables is None:
        variables = [f"{c.name}.{p}" for c in master.components.values() for p in c.names("output")]
    check_parameters(master)
    master.build()
    return master, [str(v) for v in variables]


def check_parameters(master: Master) -> None:
    """Refuse, before the run, a parameter value a component would refuse when it starts.

    Each component checks the parameters it starts with (its ``parameters`` and the events
    at the start time, :meth:`Component.check_parameters`, at the master's step); a later
    event's value is checked against its port's declaration. A controller's ``ik = 2``
    then ends ``harness cosim`` with one line instead of a run that failed at its start.
    """
    given: dict[str, dict[str, Value]] = {name: {} for name in master.components}
    for (name, port), value in master.parameters.items():
        given[name][port] = value
    for event in master.events:  # in time order: the last one at the start wins
        component = master.components[event.component]
        if event.time > master.start:
            _check_event(component, event.port, event.value)
        else:
            given[event.component][event.port] = event.value
    for name, component in master.components.items():
        parameters = set(component.names(Causality.PARAMETER))
        values = {port: v for port, v in given[name].items() if port in parameters}
        check_component_parameters(component, values, master.step, f"[[component]] {name!r}")


def _check_event(component: Component, port: str, value: Value) -> None:
    info = component.port(port)
    if info.causality is Causality.PARAMETER:
        try:
            check_port_value(info, value)
        except HarnessError as exc:
            raise HarnessError(f"[[event]] {component.name}.{port}: {exc}") from None


def run_system(
    path: str | Path, out: str | Path, resolve: Resolver | None = None
) -> tuple[RunResult, Path]:
    """Run a system file and write its output CSV (``time`` + one column per variable).

    ``resolve``: the lookup of plug-in names in ``class`` (see :data:`Resolver`).
    """
    master, variables = load_system(path, resolve)
    observer = master.observe(variables)
    try:
        result = master.run()
    finally:
        master.terminate()
    written = observer.to_csv(out)
    return result, written

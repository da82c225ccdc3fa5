"""The component protocol: FMI 2.0 co-simulation semantics for native Python components.

A component has named scalar ports (FMI "model variables") and a life cycle::

    instantiate -> setup_experiment -> enter_initialization -> exit_initialization
        -> (set inputs, do_step(t, h), get outputs)* -> terminate
    reset() brings an initialised component back to the state right after instantiate.

Ports are addressed by name. The master asks once for a getter and a setter per group of
ports (:meth:`Component.make_getter`, :meth:`Component.make_setter`) and calls them every step,
so that a native component costs a list access and an FMU one batched FMI call per type.
A native component declares its ports with :func:`Port` entries in ``ports`` and keeps their
values in ``self.values`` (a plain list indexed by value reference), so that getting and setting
costs a list access. :class:`harness.cosim.fmu.FMUComponent` implements the same protocol over FMPy,
so the master cannot tell the two apart.
"""

from __future__ import annotations

import enum
import operator
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import replace
from typing import Any, ClassVar, TypeAlias

from harness.common.errors import HarnessError

# The ports and their values, re-exported: components and their users import them here.
from harness.cosim.ports import (
    Causality,
    Port,
    PortInfo,
    PortType,
    Value,
    Variability,
    check_finite,
    check_port_value,
    checked_value,
    convert_value,
    default_initial,
    parse_start,
)

# What a component's ``make_transfer`` offers: ``store(fetch())`` moves one batch of values.
Move: TypeAlias = tuple[Callable[[], object], Callable[..., None]]


class Status(enum.IntEnum):
    """FMI 2.0 status codes (fmi2Status)."""

    OK = 0
    WARNING = 1
    DISCARD = 2
    ERROR = 3
    FATAL = 4
    PENDING = 5


class ComponentError(Exception):
    """A component failed; ``status`` is the FMI status that ended the call.

    ``component``: the name of the component that failed ("" when not known), so that the
    master names the right one when a getter or setter of a transfer raises.
    """

    def __init__(self, message: str, status: Status = Status.ERROR, component: str = "") -> None:
        super().__init__(message)
        self.status = status
        self.component = component


class Component:
    """Base class of every co-simulation component.

    Subclasses list their ports in ``ports`` (a class attribute or set in ``__init__`` before
    calling ``super().__init__``) and override the life-cycle hooks they need. ``do_step``
    reads inputs from ``self.values`` and writes outputs there.

    ``direct_feedthrough``: whether an output computed in ``do_step(t, h)`` depends on the
    inputs set for that step without passing through a state (a static gain does, a filter
    or the multibody plant does not). The Gauss-Seidel master uses it to find loops it
    cannot order (algebraic loops). ``dependencies`` refines it per output (output -> the
    inputs it depends on directly, as FMI's ModelStructure); outputs it does not list follow
    ``direct_feedthrough``.

    ``terminated``: set by a component that ends the simulation from inside (FMI's
    fmi2Terminated): the master then ends the run normally at the last completed step.

    ``message``: why the last ``do_step`` failed (or ended the run), for the run's result.
    ``can_handle_variable_step``: whether the communication step may change during a run
    (FMI's canHandleVariableCommunicationStepSize), which a shortened last step needs.
    """

    ports: ClassVar[Sequence[PortInfo]] = ()
    kind: ClassVar[str] = ""  # spec in fmu_specs/ this component implements ("" = none)
    direct_feedthrough: ClassVar[bool] = True
    dependencies: ClassVar[dict[str, Sequence[str]]] = {}
    description: ClassVar[str] = ""
    can_handle_variable_step: bool = True
    terminated: bool = False
    message: str = ""

    def __init__(self, name: str = "", ports: Sequence[PortInfo] | None = None) -> None:
        declared = list(ports if ports is not None else type(self).ports)
        self.name = name or type(self).__name__
        self.port_list: list[PortInfo] = []
        self.vr: dict[str, int] = {}
        for index, port in enumerate(declared):
            if port.name in self.vr:
                raise ValueError(f"component {self.name!r}: port {port.name!r} declared twice")
            info = PortInfo(**{**port.__dict__, "value_reference": index})
            self.port_list.append(info)
            self.vr[port.name] = index
        self.values: list[Value] = [p.start for p in self.port_list]
        self.time = 0.0
        self.start_time = 0.0
        self.stop_time: float | None = None

    # ---- port access -------------------------------------------------------------------
    def port(self, name: str) -> PortInfo:
        """The port ``name``; a :class:`KeyError` listing the ports if there is none."""
        try:
            return self.port_list[self.vr[name]]
        except KeyError:
            known = ", ".join(sorted(self.vr))
            raise KeyError(
                f"component {self.name!r} has no port {name!r} (ports: {known})"
            ) from None

    def output_dependencies(self) -> dict[str, tuple[str, ...]]:
        """For every output, the inputs it depends on directly (within one step)."""
        inputs = tuple(self.names(Causality.INPUT))
        declared = type(self).dependencies
        every = inputs if self.direct_feedthrough else ()
        return {
            o: tuple(declared[o]) if o in declared else every for o in self.names(Causality.OUTPUT)
        }

    def get(self, vrs: Sequence[int]) -> list[Value]:
        """The values of the ports with value references ``vrs`` (FMI's fmi2Get*)."""
        values = self.values
        return [values[r] for r in vrs]

    def set(self, vrs: Sequence[int], values: Iterable[Value]) -> None:
        """Set the ports with value references ``vrs`` (FMI's fmi2Set*), unchecked."""
        own = self.values
        for r, v in zip(vrs, values, strict=True):
            own[r] = v

    def make_getter(self, names: Sequence[str]) -> Callable[[], list[Value]]:
        """A function returning the current values of ``names`` (built once, called per step)."""
        vrs = [self.port(n).value_reference for n in names]
        if not vrs:
            return list
        pick = operator.itemgetter(*vrs)
        if len(vrs) == 1:
            return lambda: [pick(self.values)]
        return lambda: list(pick(self.values))

    def make_setter(self, names: Sequence[str]) -> Callable[[Sequence[Value]], None]:
        """A function setting ``names`` from a sequence of values (built once, called per step)."""
        vrs = [self.port(n).value_reference for n in names]
        if vrs and vrs == list(range(vrs[0], vrs[0] + len(vrs))):
            # consecutive value references (a spec lists a port group in order): one slice
            first, n, stop = vrs[0], len(vrs), vrs[0] + len(vrs)

            def set_slice(values: Sequence[Value]) -> None:
                if len(values) != n:
                    raise ValueError(f"setter of {n} ports got {len(values)} values")
                self.values[first:stop] = values

            return set_slice

        def setter(values: Sequence[Value]) -> None:
            own = self.values
            for r, v in zip(vrs, values, strict=True):
                own[r] = v

        return setter

    def make_transfer(
        self, names: Sequence[str], target: Component, target_names: Sequence[str]
    ) -> Move | None:
        """A faster ``(fetch, store)`` pair than getter and setter for moving ``names`` of this
        component into ``target_names`` of ``target``, or None (the default): the master
        then moves the values with :meth:`make_getter` and ``target``'s :meth:`make_setter`.
        An FMU offers one towards another FMU (:meth:`FMUComponent.make_transfer`).
        """
        return None

    # Any on purpose: a port's type is a run-time fact of the port (its spec), so the caller,
    # who knows it, uses the value as that type; every other value path is typed ``Value``.
    def get_value(self, name: str) -> Any:
        """The current value of port ``name``."""
        return self.values[self.port(name).value_reference]

    def set_value(self, name: str, value: Value) -> None:
        """Set port ``name`` (an input, a parameter or an initial="exact" output) to
        ``value`` converted to the port's type."""
        port = self.port(name)
        if port.causality not in (Causality.INPUT, Causality.PARAMETER) and not (
            port.start_settable
        ):
            raise ComponentError(
                f"component {self.name!r}: port {name!r} is an {port.causality.value}, "
                'only inputs and parameters (and outputs with initial="exact") can be set'
            )
        self.values[port.value_reference] = convert_value(port.type, value)

    def names(self, causality: str | Causality) -> list[str]:
        """The names of the ports of ``causality``, in declaration order."""
        c = Causality(causality)
        return [p.name for p in self.port_list if p.causality is c]

    # ---- life cycle (FMI 2.0 co-simulation) ---------------------------------------------
    def instantiate(self) -> None:
        """Allocate resources. Called once, before the first ``setup_experiment``."""

    def setup_experiment(self, start_time: float = 0.0, stop_time: float | None = None) -> None:
        """Start (and stop, if known) of the run; the component's time goes to the start."""
        self.start_time = start_time
        self.stop_time = stop_time
        self.time = start_time

    def enter_initialization(self) -> None:
        """Parameters and start values are final after this call's ``exit_initialization``."""

    def exit_initialization(self) -> None:
        """Compute the initial outputs from parameters and inputs."""

    def do_step(self, t: float, h: float) -> Status:
        """Advance from ``t`` to ``t + h`` with the inputs held over the step."""
        self.time = t + h
        return Status.OK

    def reset(self) -> None:
        """Back to the instantiated state: every port at its start value."""
        self.values = [p.start for p in self.port_list]
        self.time = self.start_time
        self.terminated = False

    def terminate(self) -> None:
        """Release resources; the component is not used afterwards."""

    # ---- what a run may set (checked before it starts) ----------------------------------
    def check_parameters(self, values: Mapping[str, Value], step: float | None) -> None:
        """Refuse parameter values this component cannot run with, before anything runs.

        ``values``: the parameters a run sets, by name (the others keep their start values);
        ``step``: the run's communication step (s), or None where the host picks it (an
        exported FMU). Raises :class:`HarnessError` (or ``ValueError``, as the checks the
        component repeats when it starts) naming the value and what is allowed. Every command
        calls it, through :func:`check_component_parameters`, for each component it will run
        before it writes anything, so that a value refused at the start of a run never
        becomes a run that ended with an error.

        Here each value is checked against its port's declaration (:func:`check_port_value`).
        A subclass adds what no single port can say (a relation to ``step``, the settings of
        an artifact it loaded), reading the run's values with :meth:`parameter`, after
        calling ``super()``.
        """
        for name, value in values.items():
            check_port_value(self._parameter_port(name), value)

    def parameter(self, name: str, values: Mapping[str, Value]) -> Any:
        """The value parameter ``name`` will have in a run that sets ``values`` (Any as in
        :meth:`get_value`)."""
        port = self.port(name)
        return convert_value(port.type, values[name]) if name in values else port.start

    def set_starts(self, values: Mapping[str, Value]) -> None:
        """Make ``values`` (checked) the start values of these parameters, kept across
        :meth:`reset`: the starts an exported FMU declares (``NAME[key=value]``)."""
        for name, value in values.items():
            port = self._parameter_port(name)
            start = check_port_value(port, value)
            self.port_list[port.value_reference] = replace(port, start=start)
            self.values[port.value_reference] = start

    def _parameter_port(self, name: str) -> PortInfo:
        if name not in self.vr or self.port(name).causality is not Causality.PARAMETER:
            known = ", ".join(sorted(self.names(Causality.PARAMETER))) or "none"
            raise HarnessError(f"no parameter {name!r}; its parameters: {known}")
        return self.port(name)


def check_component_parameters(
    component: Component, values: Mapping[str, Value], step: float | None, what: str
) -> None:
    """:meth:`Component.check_parameters` as a command calls it: any refusal becomes one
    :class:`HarnessError` line that starts with ``what`` (how the command names the
    component), a plug-in's failing check included, never a traceback."""
    try:
        component.check_parameters(values, step)
    except (HarnessError, ValueError) as exc:
        raise HarnessError(f"{what}: {' '.join(str(exc).split())}") from None
    except Exception as exc:  # a plug-in's own check failed: still one line
        raise HarnessError(
            f"{what}: checking its parameters failed: {type(exc).__name__}: "
            f"{' '.join(str(exc).split())}"
        ) from None


__all__ = [
    "Causality",
    "Component",
    "ComponentError",
    "Move",
    "Port",
    "PortInfo",
    "PortType",
    "Status",
    "Value",
    "Variability",
    "check_component_parameters",
    "check_finite",
    "check_port_value",
    "checked_value",
    "convert_value",
    "default_initial",
    "parse_start",
]

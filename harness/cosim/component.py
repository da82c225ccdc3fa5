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
import math
import operator
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, TypeAlias

from harness.common.errors import HarnessError

# A port's value as Python holds it: FMI's Real, Integer, Boolean and String.
Value: TypeAlias = float | int | bool | str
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


class Causality(enum.StrEnum):
    """FMI 2.0 causality of a port: what it is to the outside (an input, an output, ...)."""

    PARAMETER = "parameter"
    INPUT = "input"
    OUTPUT = "output"
    LOCAL = "local"
    CALCULATED_PARAMETER = "calculatedParameter"
    INDEPENDENT = "independent"


class Variability(enum.StrEnum):
    """FMI 2.0 variability of a port: when its value may change."""

    CONSTANT = "constant"
    FIXED = "fixed"
    TUNABLE = "tunable"
    DISCRETE = "discrete"
    CONTINUOUS = "continuous"


class PortType(enum.StrEnum):
    """FMI 2.0 type of a port's value (an enumeration is read and written as an Integer)."""

    REAL = "Real"
    INTEGER = "Integer"
    BOOLEAN = "Boolean"
    STRING = "String"


@dataclass(frozen=True)
class PortInfo:
    """One scalar port, as a modelDescription ``ScalarVariable`` describes it."""

    name: str
    causality: Causality
    variability: Variability
    type: PortType
    start: Value
    unit: str = ""
    description: str = ""
    value_reference: int = -1
    # FMI "initial": "exact" (the start value is used as is and may be set before the run),
    # "approx", "calculated", or "" (an input, which has none).
    initial: str = ""

    @property
    def start_settable(self) -> bool:
        """Whether a value may be set before the run (FMI 2.0: inputs, initial="exact")."""
        return (
            self.causality is Causality.INPUT
            or (
                self.causality is Causality.PARAMETER
                and self.variability is not Variability.CONSTANT
            )
            or (
                self.causality is Causality.OUTPUT
                and self.initial == "exact"
                and self.variability is not Variability.CONSTANT
            )
        )


_CONVERT: dict[PortType, Callable[[Value], Value]] = {
    PortType.REAL: float,
    PortType.INTEGER: int,
    PortType.BOOLEAN: bool,
    PortType.STRING: str,
}
_ZERO: dict[PortType, Value] = {
    PortType.REAL: 0.0,
    PortType.INTEGER: 0,
    PortType.BOOLEAN: False,
    PortType.STRING: "",
}


def convert_value(port_type: PortType, value: Value) -> Value:
    """``value`` as the Python type of a port of ``port_type`` (float, int, bool or str).

    The one conversion by port type: native components, FMUs and declarations use it, so
    that a value set anywhere is stored as the same object type.
    """
    return _CONVERT[port_type](value)


def parse_start(text: str | None, port_type: PortType) -> Value:
    """A start value as a modelDescription writes it (text, or None: the type's zero)."""
    if text is None:
        return _ZERO[port_type]
    if port_type is PortType.BOOLEAN:
        return text.strip() in ("true", "1")
    return convert_value(port_type, text)


def default_initial(causality: Causality, variability: Variability) -> str:
    """FMI 2.0's default of ``initial`` for a causality and variability (its table 3)."""
    if causality is Causality.INPUT or causality is Causality.INDEPENDENT:
        return ""
    if causality is Causality.PARAMETER or variability is Variability.CONSTANT:
        return "exact"
    return "calculated"


def Port(  # noqa: N802 - reads like a declaration, as in FMI tooling
    name: str,
    causality: str,
    type: str = "Real",
    start: Value = 0.0,
    unit: str = "",
    variability: str | None = None,
    description: str = "",
    initial: str | None = None,
) -> PortInfo:
    """Declare a port; variability and initial default to FMI's usual ones for the causality.

    ``initial="exact"`` on an output (a state) lets a system file set its start value.
    """
    if variability is None:
        if causality == "parameter":
            variability = "fixed"
        elif type == "Real":
            variability = "continuous"
        else:
            variability = "discrete"
    port_type = PortType(type)
    if port_type is not PortType.STRING:  # a String start is kept as declared
        start = convert_value(port_type, start)
    cause, var = Causality(causality), Variability(variability)
    return PortInfo(
        name=name,
        causality=cause,
        variability=var,
        type=port_type,
        start=start,
        unit=unit,
        description=description,
        initial=default_initial(cause, var) if initial is None else initial,
    )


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


def check_finite(name: str, value: float) -> float:
    """Raise ``ValueError`` naming ``name`` when ``value`` is NaN or infinite."""
    if not math.isfinite(value):
        raise ValueError(f"{name} = {value!r} is not a finite number")
    return value


_TYPE_NEEDS = {
    PortType.REAL: "a number",
    PortType.INTEGER: "a whole number",
    PortType.BOOLEAN: "true or false",
    PortType.STRING: "a string",
}


def checked_value(what: str, port: PortInfo, value: object) -> Value:
    """``value`` converted to the type of ``port``, or a one-line error naming both.

    Stricter than :func:`convert_value`, for values a user writes (a system file, an
    event): a Boolean is not a number, a Real is not a whole number unless it is integral.
    """
    t = port.type
    ok: Value | None = None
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

"""Ports: what a component's scalar variables are (FMI 2.0 ``ScalarVariable``s) and which
values they take.

:class:`PortInfo` is one port as a modelDescription declares it (causality, variability,
type, start, unit) plus what a value set from outside may be (``min``, ``max``,
``allowed``); :func:`Port` declares one for a native component. :func:`checked_value` and
:func:`check_port_value` turn a value a user wrote (a system file, a ``NAME[key=value]``
bracket) into the port's type or refuse it with one line. :mod:`harness.cosim.component`
re-exports every name here: components import them from there.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TypeAlias

from harness.common.errors import HarnessError

# A port's value as Python holds it: FMI's Real, Integer, Boolean and String.
Value: TypeAlias = float | int | bool | str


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
    # What a value set from outside may be (None, (): anything of the type), checked by
    # :func:`check_port_value` before a run: FMI's inclusive ``min`` and ``max``, a bound
    # that the value must exceed (``min_exclusive``, which FMI cannot say: an exported FMU
    # declares ``min``), and the only values allowed (an FMI Enumeration's items, a family).
    min: float | None = None
    max: float | None = None
    min_exclusive: bool = False
    allowed: tuple[Value, ...] = ()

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
    min: float | None = None,
    max: float | None = None,
    min_exclusive: bool = False,
    allowed: Sequence[Value] = (),
) -> PortInfo:
    """Declare a port; variability and initial default to FMI's usual ones for the causality.

    ``initial="exact"`` on an output (a state) lets a system file set its start value.
    ``min``, ``max`` (inclusive; ``min_exclusive``: the value must be above ``min``) and
    ``allowed`` say what a parameter accepts: every command checks a value given for it
    against them before anything runs (:meth:`Component.check_parameters`).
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
        min=None if min is None else float(min),
        max=None if max is None else float(max),
        min_exclusive=min_exclusive,
        allowed=tuple(convert_value(port_type, v) for v in allowed),
    )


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


def check_port_value(port: PortInfo, value: object) -> Value:
    """``value`` as ``port`` takes it if its declaration accepts it, else a one-line
    :class:`HarnessError` naming the value and what is allowed: the type
    (:func:`checked_value`; a Boolean also takes 0 or 1, as the bracket form writes it), a
    finite number for a Real (no parameter means NaN or infinity), ``allowed``, and
    ``min``/``max``."""
    if (
        port.type is PortType.BOOLEAN
        and isinstance(value, int | float)
        and not isinstance(value, bool)
        and value in (0, 1)
    ):
        value = bool(value)
    unit = f" {port.unit}" if port.unit else ""
    try:
        ok = checked_value(port.name, port, value)
    except HarnessError:
        raise HarnessError(f"{port.name} = {value!r}; allowed: {_TYPE_NEEDS[port.type]}") from None
    if isinstance(ok, float) and not math.isfinite(ok):
        raise HarnessError(f"{port.name} = {ok!r}{unit}; allowed: a finite number")
    if port.allowed and ok not in port.allowed:
        listed = ", ".join(str(v) for v in port.allowed)
        about = f" ({port.description})" if port.description else ""
        raise HarnessError(f"{port.name} = {ok!r}; allowed: {listed}{about}")
    if isinstance(ok, int | float) and not isinstance(ok, bool) and not _in_range(port, ok):
        raise HarnessError(f"{port.name} = {ok!r}{unit}; allowed: {_range_text(port)}{unit}")
    return ok


def _in_range(port: PortInfo, value: float) -> bool:
    if port.min is not None and (value <= port.min if port.min_exclusive else value < port.min):
        return False
    return port.max is None or value <= port.max


def _range_text(port: PortInfo) -> str:
    low = None if port.min is None else f"{'>' if port.min_exclusive else '>='} {port.min:g}"
    high = None if port.max is None else f"<= {port.max:g}"
    if low and high and not port.min_exclusive:
        return f"{port.min:g} to {port.max:g}"
    return " and ".join(t for t in (low, high) if t)

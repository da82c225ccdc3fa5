"""Interface specs of the component kinds (``fmu_specs/*.xml``) and the check against them.

A spec is an FMI 2.0 ``modelDescription.xml`` read with :func:`fmpy.read_model_description`.
A component of a kind must have every port of the spec with the same causality, type and
unit; it may have more ports. A Real port that declares no unit at all (pythonfmu writes
none) is accepted with a warning naming it, the same rule as for connections.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, replace
from functools import cache
from pathlib import Path

from fmpy import read_model_description

from harness.common.errors import HarnessError
from harness.cosim.component import Causality, PortInfo, PortType

log = logging.getLogger(__name__)

SPEC_DIR = Path(__file__).resolve().parents[2] / "fmu_specs"
KINDS = ("platform", "plant", "sensors", "controller")


@dataclass(frozen=True)
class SpecPort:
    """One port of a spec, as its modelDescription declares it (start as text, or None)."""

    name: str
    causality: str
    type: str
    unit: str
    start: object
    min: str | None = None  # what a value set from outside may be (text), as in the spec
    max: str | None = None


def spec_path(kind: str) -> Path:
    """The spec file ``fmu_specs/<kind>.xml``; an unknown kind is a :class:`HarnessError`."""
    if kind not in KINDS:
        raise HarnessError(f"unknown component kind {kind!r}; known kinds: {', '.join(KINDS)}")
    return SPEC_DIR / f"{kind}.xml"


@cache
def load_spec(kind: str) -> tuple[SpecPort, ...]:
    """The ports of a component kind, in the spec's order."""
    md = read_model_description(str(spec_path(kind)), validate=False)
    return tuple(
        SpecPort(
            name=v.name,
            causality=v.causality,
            type=v.type,
            unit=v.unit or "",
            start=v.start,
            min=v.min,
            max=v.max,
        )
        for v in md.modelVariables
    )


def spec_ports(kind: str, causality: str) -> list[str]:
    """The names of the spec's ports of ``causality``, in the spec's order."""
    return [p.name for p in load_spec(kind) if p.causality == causality]


def check_ports(component_name: str, ports: dict[str, PortInfo], kind: str) -> None:
    """Raise :class:`HarnessError` on the first port of spec ``kind`` that ``ports`` breaks."""
    where = f"spec fmu_specs/{kind}.xml"
    for sp in load_spec(kind):
        port = ports.get(sp.name)
        if port is None:
            raise HarnessError(
                f"component {component_name!r} lacks port {sp.name!r} "
                f"({sp.causality} {sp.type} [{sp.unit or '-'}]) required by {where}"
            )
        if port.causality is not Causality(sp.causality):
            raise HarnessError(
                f"component {component_name!r} port {sp.name!r} is {port.causality.value}, "
                f"{where} requires {sp.causality}"
            )
        if port.type is not PortType(sp.type):
            raise HarnessError(
                f"component {component_name!r} port {sp.name!r} is {port.type.value}, "
                f"{where} requires {sp.type}"
            )
        if port.type is PortType.REAL and sp.unit and not port.unit:
            log.warning(
                "component %r port %r declares no unit; taken as %r, the unit %s requires",
                component_name,
                sp.name,
                sp.unit,
                where,
            )
        elif port.type is PortType.REAL and port.unit != sp.unit:
            raise HarnessError(
                f"component {component_name!r} port {sp.name!r} has unit {port.unit or '-'!r}, "
                f"{where} requires {sp.unit or '-'!r}"
            )


def ports_from_spec(kind: str) -> list[PortInfo]:
    """The spec's ports as :class:`PortInfo` declarations, for native components to reuse."""
    from harness.cosim.component import Port, parse_start

    out = []
    for sp in load_spec(kind):
        start = parse_start(sp.start, PortType(sp.type))  # type: ignore[arg-type]
        low, high = (None if b is None else float(b) for b in (sp.min, sp.max))
        port = Port(sp.name, sp.causality, type=sp.type, start=start, unit=sp.unit)
        out.append(replace(port, min=low, max=high))
    return out


def check_connection(source: str, sinfo: PortInfo, target: str, dinfo: PortInfo) -> str:
    """Raise :class:`HarnessError` if output ``source`` cannot feed input ``target``.

    Causalities, types and the declared units of Real ports must agree; a unit declared on
    one end only is accepted, and the warning naming the port is returned ("" if none).
    """
    where = f"connection {source} -> {target}"
    if sinfo.causality is not Causality.OUTPUT:
        raise HarnessError(
            f"{where}: {source} is a {sinfo.causality.value}, a connection starts at an output"
        )
    if dinfo.causality is not Causality.INPUT:
        raise HarnessError(
            f"{where}: {target} is a {dinfo.causality.value}, a connection ends at an input"
        )
    if sinfo.type is not dinfo.type:
        raise HarnessError(f"{where}: type {sinfo.type.value} cannot feed {dinfo.type.value}")
    if sinfo.type is not PortType.REAL:
        return ""
    if sinfo.unit and dinfo.unit and sinfo.unit != dinfo.unit:
        raise HarnessError(
            f"{where}: unit {sinfo.unit!r} of {source} differs from unit {dinfo.unit!r} of "
            f"{target}; connected Real ports must declare the same unit (or none)"
        )
    if bool(sinfo.unit) != bool(dinfo.unit):
        missing, other, unit = (
            (source, target, dinfo.unit) if not sinfo.unit else (target, source, sinfo.unit)
        )
        return f"{where}: {missing} declares no unit; taken as {unit!r}, the unit of {other}"
    return ""

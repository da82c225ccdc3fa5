"""Batched FMI calls of an FMU: one ctypes call per port type, buffers allocated once.

The master asks a component once for a getter and a setter per group of ports and calls
them every step (:mod:`harness.cosim.component`); for an FMU these are built here. Two FMUs
connected to each other move values through one shared buffer (:func:`make_transfer`).
"""

from __future__ import annotations

import ctypes
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Protocol

from harness.cosim.component import PortInfo, PortType, Value

if TYPE_CHECKING:
    from harness.cosim.fmu import FMUComponent

_CTYPES: dict[PortType, type[ctypes.c_double | ctypes.c_int | ctypes.c_char_p]] = {
    PortType.REAL: ctypes.c_double,
    PortType.INTEGER: ctypes.c_int,
    PortType.BOOLEAN: ctypes.c_int,
    PortType.STRING: ctypes.c_char_p,
}
_GETTERS = {
    PortType.REAL: "fmi2GetReal",
    PortType.INTEGER: "fmi2GetInteger",
    PortType.BOOLEAN: "fmi2GetBoolean",
    PortType.STRING: "fmi2GetString",
}
_SETTERS = {
    PortType.REAL: "fmi2SetReal",
    PortType.INTEGER: "fmi2SetInteger",
    PortType.BOOLEAN: "fmi2SetBoolean",
    PortType.STRING: "fmi2SetString",
}


# Hot-path calls go through a prototype that only declares the return type: ctypes then
# converts nothing (every argument is passed as a ready ctypes object), which halves the
# cost of a call against FMPy's functions with argtypes (docs/decisions.md, "FMU import and
# export"). The arguments must therefore have exactly the C types.
_RAW = ctypes.CFUNCTYPE(ctypes.c_int)


class RawFunction(Protocol):
    """An FMI function called with ready ctypes arguments; returns its fmi2Status."""

    def __call__(self, *args: object) -> int: ...


def raw(function: object) -> RawFunction:
    """``function`` (a ctypes function of a loaded FMU) without argument conversion."""
    return _RAW(ctypes.cast(function, ctypes.c_void_p).value)  # type: ignore[arg-type]


_raw = raw


def _plan(comp: FMUComponent, ports: Sequence[PortInfo], setter: bool) -> list[tuple]:
    """Group ports by type: one batched FMI call per type, buffers allocated once."""
    fmu = comp._load()
    groups: dict[PortType, list[tuple[int, PortInfo]]] = {}
    for i, p in enumerate(ports):
        groups.setdefault(p.type, []).append((i, p))
    plan = []
    for ptype, members in groups.items():
        n = len(members)
        vrs = (ctypes.c_uint * n)(*(p.value_reference for _, p in members))
        buf = (_CTYPES[ptype] * n)()
        fname = (_SETTERS if setter else _GETTERS)[ptype]
        fn = _raw(getattr(fmu.dll, fname))
        positions = [i for i, _ in members]
        plan.append((ptype, fn, fname, vrs, ctypes.c_size_t(n), buf, positions))
    return plan


def make_getter(comp: FMUComponent, ports: Sequence[PortInfo]) -> Callable[[], list[Value]]:
    """A function returning the current values of ``ports``: one FMI call per type."""
    if not ports:
        return list
    plan = _plan(comp, ports, setter=False)
    if len(plan) == 1 and plan[0][0] in (PortType.REAL, PortType.INTEGER):
        _, fn, fname, vrs, n, buf, _ = plan[0]

        def get_numbers() -> list[Value]:
            h = comp._handle
            if h is None:
                raise comp._not_instantiated()
            status = fn(h, vrs, n, buf)
            if status:
                comp._check(fname, status)
            return buf[:]

        return get_numbers

    total = len(ports)

    def get_mixed() -> list[Value]:
        h = comp._handle
        if h is None:
            raise comp._not_instantiated()
        out: list[Value] = [0.0] * total  # every position is filled below
        for ptype, fn, fname, vrs, n, buf, positions in plan:
            status = fn(h, vrs, n, buf)
            if status:
                comp._check(fname, status)
            if ptype is PortType.REAL or ptype is PortType.INTEGER:
                for i, v in zip(positions, buf, strict=True):
                    out[i] = v
            elif ptype is PortType.BOOLEAN:
                for i, v in zip(positions, buf, strict=True):
                    out[i] = v != 0
            else:
                for i, v in zip(positions, buf, strict=True):
                    out[i] = v.decode("utf-8") if v is not None else ""
        return out

    return get_mixed


def make_setter(comp: FMUComponent, ports: Sequence[PortInfo]) -> Callable[[Sequence[Value]], None]:
    """A function setting ``ports`` from a sequence of values: one FMI call per type."""
    if not ports:
        return lambda values: None
    plan = _plan(comp, ports, setter=True)
    if len(plan) == 1 and plan[0][0] is not PortType.STRING:
        _, fn, fname, vrs, n, buf, _ = plan[0]

        def set_all(values: Sequence[Value]) -> None:
            h = comp._handle
            if h is None:
                raise comp._not_instantiated()
            buf[:] = values  # ctypes converts (and refuses a wrong length)
            status = fn(h, vrs, n, buf)
            if status:
                comp._check(fname, status)

        return set_all

    def set_mixed(values: Sequence[Value]) -> None:
        h = comp._handle
        if h is None:
            raise comp._not_instantiated()
        if len(values) != len(ports):
            raise ValueError(f"expected {len(ports)} values, got {len(values)}")
        for ptype, fn, fname, vrs, n, buf, positions in plan:
            if ptype is PortType.STRING:
                buf[:] = [str(values[i]).encode("utf-8") for i in positions]
            else:
                buf[:] = [values[i] for i in positions]
            status = fn(h, vrs, n, buf)
            if status:
                comp._check(fname, status)

    return set_mixed


def make_transfer(
    source: FMUComponent,
    sources: Sequence[PortInfo],
    target: FMUComponent,
    targets: Sequence[PortInfo],
) -> tuple[Callable[[], None], Callable[..., None]] | None:
    """``(fetch, store)`` moving ``sources`` of FMU ``source`` into ``targets`` of ``target``.

    Both calls go through one ctypes buffer the two share, so that a value crosses from
    one FMU to the other without becoming a Python object (half the cost of a getter
    and a setter). ``fetch`` reads the source's outputs into the buffer, ``store`` (which
    ignores its argument, so that it stands where a setter stands) writes the buffer to
    the target: fetching every transfer before storing any is the Jacobi scheme. None
    when the ports are not of one numeric or Boolean type.
    """
    types = {p.type for p in sources} | {p.type for p in targets}
    if len(types) != 1 or PortType.STRING in types:
        return None
    ptype = types.pop()
    n = len(sources)
    buf = (_CTYPES[ptype] * n)()
    size = ctypes.c_size_t(n)
    src_vrs = (ctypes.c_uint * n)(*(p.value_reference for p in sources))
    dst_vrs = (ctypes.c_uint * n)(*(p.value_reference for p in targets))
    gname, sname = _GETTERS[ptype], _SETTERS[ptype]
    get = _raw(getattr(source._load().dll, gname))
    put = _raw(getattr(target._load().dll, sname))

    def fetch() -> None:
        h = source._handle
        if h is None:
            raise source._not_instantiated()
        status = get(h, src_vrs, size, buf)
        if status:
            source._check(gname, status)

    def store(_: object = None) -> None:
        h = target._handle
        if h is None:
            raise target._not_instantiated()
        status = put(h, dst_vrs, size, buf)
        if status:
            target._check(sname, status)

    return fetch, store

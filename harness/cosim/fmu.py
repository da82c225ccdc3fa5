"""FMI 2.0 co-simulation FMUs as components, through FMPy.

:class:`FMUComponent` implements the protocol of :mod:`harness.cosim.component` over
:class:`fmpy.fmi2.FMU2Slave`, so that the master cannot tell an FMU from a native component::

    comp = FMUComponent("controller.fmu", name="controller", kind="controller")
    comp.instantiate()
    comp.setup_experiment(0.0, 10.0)
    comp.enter_initialization()
    comp.exit_initialization()
    get = comp.make_getter(["target_LAnklePitch"])   # built once
    status = comp.do_step(0.0, 0.01)                 # then per step
    value = get()[0]

Bad files are refused with a one-line :class:`~harness.common.errors.HarnessError` when the
component is built; failures of the FMU while it runs come back as FMI statuses
(``do_step``) or as :class:`~harness.cosim.component.ComponentError` (the other calls), with
the FMU's own message when it logged one.

The parts: the archive, its extraction into the cache and its ports
(:mod:`harness.cosim.fmu_archive`, whose :func:`extract_fmu` is re-exported here), FMI
statuses, messages and the FMU's log (:mod:`harness.cosim.fmu_status`), the batched calls
of the hot path (:mod:`harness.cosim.fmu_calls`) and the life cycle (this module).
"""

from __future__ import annotations

import ctypes
import logging
import os
from collections import deque
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

import fmpy
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions
from fmpy.logging import addLoggerProxy

from harness.common.cache import (
    CACHE_ENV as CACHE_ENV,  # re-exported: tests and users import it here
)
from harness.common.errors import HarnessError
from harness.cosim import fmu_calls
from harness.cosim.component import (
    Causality,
    Component,
    ComponentError,
    PortInfo,
    Status,
    Value,
    Variability,
    convert_value,
)
from harness.cosim.fmu_archive import (
    check_members as check_members,  # re-exported: the archive's checks, where they were
)
from harness.cosim.fmu_archive import (
    describe_ports,
    output_feedthrough,
)
from harness.cosim.fmu_archive import (
    extract_fmu as extract_fmu,  # re-exported: tests and users import it here
)
from harness.cosim.fmu_archive import (
    read_fmu_description as read_fmu_description,  # re-exported, as extract_fmu
)
from harness.cosim.fmu_status import (
    ALLOCATE,
    BROKEN,
    CLOSED,
    FAILED,
    FREE,
    INITIALIZING,
    INSTANTIATED,
    LOADED,
    LOGGER_CALLBACK,
    NEW,
    STEPPING,
    FMIStatusHandling,
    log_token,
    one_line,
)
from harness.cosim.spec import check_ports

log = logging.getLogger(__name__)

_c_double = ctypes.c_double
_OK = Status.OK


class FMUComponent(FMIStatusHandling, Component):
    """An FMI 2.0 co-simulation FMU as a component.

    ``path``: the ``.fmu`` file. ``name``: the instance name (default: the file's stem).
    ``kind``: a component kind of ``fmu_specs/`` the FMU must implement (checked now).

    Ports are the FMU's model variables; ``PortInfo.value_reference`` is the FMI value
    reference (unique per type in FMI 2.0, so ``vr`` maps names to it but ``get``/``set`` by
    value reference refuse an ambiguous one). Values set before ``instantiate`` are kept and
    applied right after ``fmi2Instantiate``; ``reset`` calls ``fmi2Reset`` and sets every start
    value again, so that the instance is reused across episodes exactly like a native one.

    After a failed ``do_step`` the FMU's last logged message (or a generic one) is in
    ``message``; ``messages`` keeps the last log lines of the FMU.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        name: str | None = None,
        kind: str | None = None,
    ) -> None:
        self.path = Path(path)
        md = read_fmu_description(self.path)
        self.model_description = md
        self.name = name or self.path.stem
        self.kind = kind or ""  # type: ignore[misc]  # a per-instance kind, not the class's
        self.description = md.description or ""  # type: ignore[misc]
        self.guid: str = md.guid
        self.model_identifier: str = md.coSimulation.modelIdentifier
        self.can_handle_variable_step = bool(md.coSimulation.canHandleVariableCommunicationStepSize)

        ports = describe_ports(md, self.path)
        self.port_list: list[PortInfo] = ports.port_list
        self.vr: dict[str, int] = ports.vr
        self._ports = ports.by_name
        self._has_start = ports.has_start
        self._by_vr = ports.by_vr

        self.feedthrough = output_feedthrough(md, self.port_list)
        self.direct_feedthrough = any(self.feedthrough.values())  # type: ignore[misc]

        self.time = 0.0
        self.start_time = 0.0
        self.stop_time: float | None = None
        self.message = ""
        self.messages: deque[tuple[Status | int, str, str]] = deque(maxlen=50)
        self.unzip_dir: Path | None = None

        self._fmu: FMU2Slave | None = None
        self._handle: ctypes.c_void_p | None = None
        self._state = NEW
        self._pending: dict[str, Value] = {}
        self._error_text: str | None = None
        self._token = log_token(self)
        self._callbacks: fmi2CallbackFunctions | None = None
        self._do_step: Callable[..., int] | None = None

        if self.kind:
            self.check_spec(self.kind)

    def output_dependencies(self) -> dict[str, tuple[str, ...]]:
        """For every output, the inputs it depends on directly (the FMU's ModelStructure)."""
        return dict(self.feedthrough)

    def __repr__(self) -> str:
        return f"FMUComponent({str(self.path)!r}, name={self.name!r})"

    # ---- spec ---------------------------------------------------------------------------
    def check_spec(self, kind: str | None = None) -> None:
        """Raise :class:`HarnessError` if the FMU breaks the spec ``fmu_specs/<kind>.xml``."""
        kind = kind or self.kind
        if not kind:
            raise HarnessError(f"component {self.name!r}: no component kind to check against")
        check_ports(self.name, dict(self._ports), kind)

    # ---- ports ----------------------------------------------------------------------------
    def port(self, name: str) -> PortInfo:
        try:
            return self._ports[name]
        except KeyError:
            known = ", ".join(sorted(self._ports))
            raise KeyError(
                f"component {self.name!r} has no port {name!r} (ports: {known})"
            ) from None

    def _ports_by_vr(self, vrs: Sequence[int]) -> list[str]:
        names = []
        for r in vrs:
            found = self._by_vr.get(r)
            if not found:
                raise ComponentError(f"component {self.name!r} has no value reference {r}")
            if len({p.type for p in found}) > 1:
                raise ComponentError(
                    f"component {self.name!r}: value reference {r} is used by several types "
                    f"({', '.join(p.name for p in found)}); address the ports by name"
                )
            names.append(found[0].name)
        return names

    def get(self, vrs: Sequence[int]) -> list[Value]:
        return self.make_getter(self._ports_by_vr(vrs))()

    def set(self, vrs: Sequence[int], values: Iterable[Value]) -> None:
        self.make_setter(self._ports_by_vr(vrs))(list(values))

    def get_value(self, name: str) -> Any:  # Any as in Component.get_value
        port = self.port(name)
        if self._handle is None:
            if self._state == BROKEN:
                raise self._not_instantiated()
            return self._pending.get(name, port.start)
        return self.make_getter([name])()[0]

    def set_value(self, name: str, value: Value) -> None:
        port = self._settable(name)
        value = convert_value(port.type, value)
        if self._handle is None:
            if self._state == BROKEN:
                raise self._not_instantiated()
            # Not instantiated yet: applied right after fmi2Instantiate.
            self._pending[name] = value
            return
        self.make_setter([name])([value])

    def _settable(self, name: str) -> PortInfo:
        port = self.port(name)
        if port.causality not in (Causality.INPUT, Causality.PARAMETER) and not (
            port.start_settable
        ):
            raise ComponentError(
                f"component {self.name!r}: port {name!r} is an {port.causality.value}, "
                'only inputs and parameters (and outputs with initial="exact") can be set'
            )
        return port

    # ---- fast path (batched FMI calls, :mod:`harness.cosim.fmu_calls`) --------------------
    def make_getter(self, names: Sequence[str]) -> Callable[[], list[Value]]:
        """A function returning the current values of ``names``: one FMI call per type."""
        return fmu_calls.make_getter(self, [self.port(n) for n in names])

    def make_setter(self, names: Sequence[str]) -> Callable[[Sequence[Value]], None]:
        """A function setting ``names`` from a sequence of values: one FMI call per type."""
        return fmu_calls.make_setter(self, [self._settable(n) for n in names])

    def make_transfer(
        self, names: Sequence[str], target: Component, target_names: Sequence[str]
    ) -> tuple[Callable[[], None], Callable[..., None]] | None:
        """``(fetch, store)`` moving ``names`` into ``target_names`` of FMU ``target``
        through one buffer the two share (:func:`harness.cosim.fmu_calls.make_transfer`);
        None when the target is not an FMU or the ports do not allow it."""
        if not isinstance(target, FMUComponent) or not names:
            return None
        sources = [self.port(n) for n in names]
        targets = [target._settable(n) for n in target_names]
        return fmu_calls.make_transfer(self, sources, target, targets)

    def _call(self, fname: str, *args: object) -> None:
        if self._handle is None:
            raise self._not_instantiated()
        try:
            status = getattr(self._fmu.dll, fname)(self._handle, *args)  # type: ignore[union-attr]
        except FMICallException as e:  # pragma: no cover - raw calls do not raise it
            status = e.status
        if status:
            self._check(fname, status)

    # ---- life cycle -----------------------------------------------------------------------
    def _load(self) -> FMU2Slave:
        """Extract (cached) and load the shared library; no instance yet."""
        if self._fmu is None:
            if self._state == CLOSED:
                raise ComponentError(f"component {self.name!r} was terminated", Status.ERROR)
            unzip_dir = extract_fmu(self.path)
            library = (
                unzip_dir
                / "binaries"
                / fmpy.platform
                / f"{self.model_identifier}{fmpy.sharedLibraryExtension}"
            )
            if not library.is_file():
                raise HarnessError(
                    f"FMU {self.path} has no binary for this platform "
                    f"(binaries/{fmpy.platform}/{library.name})"
                )
            try:
                self._fmu = FMU2Slave(
                    guid=self.guid,
                    modelIdentifier=self.model_identifier,
                    unzipDirectory=str(unzip_dir),
                    instanceName=self.name,
                )
            except Exception as e:
                raise HarnessError(
                    f"FMU {self.path}: cannot load {library.name} ({one_line(e)})"
                ) from None
            self.unzip_dir = unzip_dir
            self._state = LOADED
        return self._fmu

    def instantiate(self) -> None:
        """``fmi2Instantiate`` (loading the library first), then the values set before."""
        fmu = self._load()
        if self._handle is not None:
            return
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = LOGGER_CALLBACK
        callbacks.allocateMemory = ALLOCATE
        callbacks.freeMemory = FREE
        callbacks.componentEnvironment = self._token
        addLoggerProxy(ctypes.byref(callbacks))
        self._callbacks = callbacks  # the FMU keeps a pointer to it: keep it alive
        try:
            # loggingOn: some FMUs (pythonfmu) drop even error messages without it; the
            # dispatcher sends OK-status chatter to logging.debug.
            fmu.instantiate(visible=False, callbacks=callbacks, loggingOn=True)
        except Exception as e:
            text = self._take_message("fmi2Instantiate", Status.ERROR)
            if text == "fmi2Instantiate returned error":
                text = one_line(e)
            raise ComponentError(
                f"component {self.name!r}: fmi2Instantiate failed: {text}", Status.FATAL
            ) from None
        self._handle = ctypes.c_void_p(fmu.component)
        # The library's own function: one ctypes call per step, no FMPy frame in between.
        self._do_step = fmu_calls.raw(fmu.dll.fmi2DoStep)
        self._state = INSTANTIATED
        pending, self._pending = self._pending, {}
        for name, value in pending.items():
            self.set_value(name, value)

    def setup_experiment(self, start_time: float = 0.0, stop_time: float | None = None) -> None:
        self.start_time = start_time
        self.stop_time = stop_time
        self.time = start_time
        self._call(
            "fmi2SetupExperiment",
            0,
            0.0,
            float(start_time),
            0 if stop_time is None else 1,
            0.0 if stop_time is None else float(stop_time),
        )

    def enter_initialization(self) -> None:
        """``fmi2EnterInitializationMode``."""
        self._call("fmi2EnterInitializationMode")
        self._state = INITIALIZING

    def exit_initialization(self) -> None:
        """``fmi2ExitInitializationMode``."""
        self._call("fmi2ExitInitializationMode")
        self._state = STEPPING

    def do_step(self, t: float, h: float) -> Status:
        """``fmi2DoStep``; a failure comes back as its status, with ``message`` set."""
        handle = self._handle
        if handle is None:
            if self._state == BROKEN:
                return Status.FATAL  # message kept from the fatal call
            self.message = f"component {self.name!r} is not instantiated"
            return Status.ERROR
        try:
            # noSetFMUStatePriorToCurrentPoint = 1 (fmi2Boolean is a C int): no rollback.
            status = self._do_step(handle, _c_double(t), _c_double(h), 1)  # type: ignore[misc]
        except Exception as e:  # a ctypes-level failure: report, never propagate
            self.message = f"fmi2DoStep failed: {one_line(e)}"
            self._state = FAILED
            return Status.ERROR
        if status == 0:
            self.time = t + h
            return _OK
        st = self._status("fmi2DoStep", status)
        if st is Status.WARNING:
            self.time = t + h
        elif st is Status.DISCARD and self._reports_terminated():
            # FMI 2.0: discard with fmi2Terminated = true is the FMU ending the simulation
            # (FMPy and libcosim stop there too), not a failure.
            self.terminated = True
        return st

    def _reports_terminated(self) -> bool:
        flag = ctypes.c_int(0)
        try:
            status = self._fmu.dll.fmi2GetBooleanStatus(  # type: ignore[union-attr]
                self._handle,
                3,
                ctypes.byref(flag),  # 3: fmi2Terminated
            )
        except Exception:  # an FMU without the query: an ordinary discard
            return False
        return status == Status.OK and bool(flag.value)

    def reset(self) -> None:
        """``fmi2Reset``, then every start value set again: as right after ``instantiate``."""
        if self._state == BROKEN:
            raise ComponentError(
                f"component {self.name!r} reported fmi2Fatal and cannot be reset; load it again",
                Status.FATAL,
            )
        if self._handle is None:
            self._pending.clear()
            self.time = self.start_time
            return
        self._call("fmi2Reset")
        self._state = INSTANTIATED
        self.terminated = False
        self.message = ""
        self._error_text = None
        self.time = self.start_time
        self._apply_starts()

    def _apply_starts(self) -> None:
        # An FMU's reset should restore its start values; setting them again costs one call
        # per type and makes reuse safe with FMUs that forget some.
        names = [
            p.name
            for p in self.port_list
            if p.name in self._has_start
            and p.causality in (Causality.INPUT, Causality.PARAMETER)
            and p.variability is not Variability.CONSTANT
        ]
        if names:
            self.make_setter(names)([self._ports[n].start for n in names])

    def terminate(self) -> None:
        """``fmi2Terminate`` (when initialised and healthy) and ``fmi2FreeInstance``."""
        fmu, handle, state = self._fmu, self._handle, self._state
        self._handle = None
        self._do_step = None
        self._fmu = None
        self._state = CLOSED
        if fmu is None:
            return
        if state == BROKEN:
            # After fmi2Fatal the FMI standard allows no further call, not even FreeInstance;
            # the instance is abandoned (and its library left loaded).
            return
        try:
            # FMI 2.0 allows fmi2Terminate after a step only, not in initialisation mode.
            if handle is not None and state == STEPPING:
                status = fmu.dll.fmi2Terminate(handle)
                if status > Status.WARNING:
                    log.warning(
                        "%s: fmi2Terminate: %s",
                        self.name,
                        self._take_message("fmi2Terminate", status),
                    )
            if handle is not None:
                fmu.fmi2FreeInstance(handle)
            fmu.freeLibrary()
        except Exception as e:  # releasing must not fail the run that is ending
            log.warning("%s: releasing the FMU failed: %s", self.name, one_line(e))

    def __enter__(self) -> FMUComponent:
        return self

    def __exit__(self, *exc: object) -> None:
        self.terminate()

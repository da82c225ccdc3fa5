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

Archives are extracted by :func:`extract_fmu`, once per distinct file content, into a cache
folder (``$NAO_HARNESS_CACHE/fmus/<sha256>``, default under the user cache directory).
"""

from __future__ import annotations

import ctypes
import itertools
import logging
import os
import shutil
import stat
import tempfile
import weakref
import zipfile
from collections import deque
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path, PurePosixPath
from typing import Any
from xml.etree import ElementTree

import fmpy
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.logging import addLoggerProxy

from harness.common.cache import (
    CACHE_ENV as CACHE_ENV,  # re-exported: tests and users import it here
)
from harness.common.cache import cache_dir
from harness.common.errors import HarnessError
from harness.common.io import file_sha256
from harness.cosim.component import (
    Causality,
    Component,
    ComponentError,
    PortInfo,
    PortType,
    Status,
    Variability,
    default_initial,
)
from harness.cosim.spec import check_ports

log = logging.getLogger(__name__)

"""Environment variable naming the harness's cache folder (FMUs are extracted under ``fmus/``)."""

_STATUS_LABEL = ("ok", "warning", "discard", "error", "fatal", "pending")

_PORT_TYPES = {
    "Real": PortType.REAL,
    "Integer": PortType.INTEGER,
    "Enumeration": PortType.INTEGER,  # FMI 2.0 reads and writes enumerations as integers
    "Boolean": PortType.BOOLEAN,
    "String": PortType.STRING,
}
_CTYPES = {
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
_ZERO = {PortType.REAL: 0.0, PortType.INTEGER: 0, PortType.BOOLEAN: False, PortType.STRING: ""}


# Hot-path calls go through a prototype that only declares the return type: ctypes then
# converts nothing (every argument is passed as a ready ctypes object), which halves the
# cost of a call against FMPy's functions with argtypes (measured 0.3 vs 0.8 us for
# fmi2GetReal of one value). The arguments must therefore have exactly the C types.
_RAW = ctypes.CFUNCTYPE(ctypes.c_int)
_c_double = ctypes.c_double
_OK = Status.OK


def _raw(function: Any) -> Any:
    """``function`` (a ctypes function of a loaded FMU) without argument conversion."""
    return _RAW(ctypes.cast(function, ctypes.c_void_p).value)


def _one_line(text: str) -> str:
    return " ".join(part.strip() for part in str(text).splitlines() if part.strip())


# ---- extraction ---------------------------------------------------------------------------


def check_members(path: Path, zf: zipfile.ZipFile) -> None:
    """Refuse an archive with a member that would land outside its extraction folder.

    Zip names are untrusted input: an absolute name, a drive letter, a ``..`` part or a
    symbolic link would let an FMU write (or later read) files anywhere on the machine.
    Backslashes count as separators, since some tools write Windows paths.
    """
    for info in zf.infolist():
        name = info.filename
        parts = PurePosixPath(name.replace("\\", "/")).parts
        if (
            name.startswith(("/", "\\"))
            or (parts and ":" in parts[0])
            or any(part == ".." for part in parts)
        ):
            raise HarnessError(
                f"FMU {path}: archive member {name!r} would be extracted outside its folder"
            )
        if stat.S_ISLNK(info.external_attr >> 16):
            raise HarnessError(f"FMU {path}: archive member {name!r} is a symbolic link")


def _extract_into(zf: zipfile.ZipFile, target: Path) -> None:
    root = target.resolve()
    for info in zf.infolist():
        dest = (root / info.filename.replace("\\", "/")).resolve()
        # Second line of defence after check_members: whatever the name, the resolved path
        # must stay inside the folder.
        if dest != root and not dest.is_relative_to(root):
            raise HarnessError(f"archive member {info.filename!r} resolves outside its folder")
        if info.is_dir():
            dest.mkdir(parents=True, exist_ok=True)
            continue
        dest.parent.mkdir(parents=True, exist_ok=True)
        with zf.open(info) as src, open(dest, "wb") as dst:
            shutil.copyfileobj(src, dst, 1 << 20)
        mode = (info.external_attr >> 16) & 0o777
        if mode & 0o111:  # keep executables executable (tool-coupling FMUs ship programs)
            os.chmod(dest, mode | 0o600)


def extract_fmu(path: str | os.PathLike[str]) -> Path:
    """Extract an FMU safely into the cache and return the folder; reuse an earlier extraction.

    The folder is named by the sha256 of the file, so that a changed FMU never reuses a stale
    extraction and the same FMU under two names shares one. Extraction goes to a temporary
    sibling folder that is then renamed: a rename within one file system is atomic, so a
    concurrent process sees either no folder or a complete one, and the loser of a race
    discards its copy.
    """
    path = Path(path)
    try:
        zf = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, OSError) as e:
        raise HarnessError(f"FMU {path} is not a zip archive ({_one_line(e)})") from None
    with zf:
        check_members(path, zf)
        digest = file_sha256(path)
        fmus = cache_dir() / "fmus"
        target = fmus / digest
        if (target / "modelDescription.xml").is_file():
            return target
        try:
            fmus.mkdir(parents=True, exist_ok=True)
            tmp = Path(tempfile.mkdtemp(prefix=f".{digest[:16]}-", dir=fmus))
        except OSError as e:
            raise HarnessError(f"cannot create the FMU cache folder {fmus} ({e})") from None
        try:
            try:
                _extract_into(zf, tmp)
            except HarnessError as e:
                raise HarnessError(f"FMU {path}: {e}") from None
            except (zipfile.BadZipFile, OSError, EOFError, zipfile.LargeZipFile) as e:
                raise HarnessError(f"FMU {path}: cannot extract ({_one_line(e)})") from None
            try:
                os.rename(tmp, target)
            except OSError:
                if not (target / "modelDescription.xml").is_file():
                    raise
                # Another process finished first: its copy is as good as ours.
        finally:
            if tmp.exists():
                shutil.rmtree(tmp, ignore_errors=True)
    return target


def read_fmu_description(path: str | os.PathLike[str]) -> Any:
    """Read and check the modelDescription of an FMI 2.0 co-simulation FMU (no extraction).

    Raises :class:`HarnessError` naming the file for a missing file, a file that is not a zip
    archive, an archive without a parseable ``modelDescription.xml``, another FMI version and
    an FMU without a co-simulation interface.
    """
    path = Path(path)
    if not path.exists():
        raise HarnessError(f"FMU {path} does not exist")
    if not path.is_file():
        raise HarnessError(f"FMU {path} is not a file")
    try:
        with zipfile.ZipFile(path) as zf:
            check_members(path, zf)
            try:
                xml = zf.read("modelDescription.xml")
            except KeyError:
                raise HarnessError(f"FMU {path} has no modelDescription.xml") from None
    except (zipfile.BadZipFile, OSError, EOFError) as e:
        raise HarnessError(f"FMU {path} is not a zip archive ({_one_line(e)})") from None
    # Look at the version ourselves first: FMPy's reader fails obscurely on some versions.
    try:
        root = ElementTree.fromstring(xml)
    except ElementTree.ParseError as e:
        raise HarnessError(f"FMU {path}: modelDescription.xml does not parse ({e})") from None
    version = root.get("fmiVersion")
    if version != "2.0":
        raise HarnessError(
            f"FMU {path} is FMI {version or '(no fmiVersion)'}; only FMI 2.0 is supported"
        )
    try:
        # Schema validation is left to validate(): many FMUs in use break the schema in
        # harmless ways, and what the harness needs is checked below and by the spec.
        md = read_model_description(str(path), validate=False)
    except Exception as e:  # FMPy raises bare Exceptions for semantic errors
        raise HarnessError(
            f"FMU {path}: modelDescription.xml does not parse ({_one_line(e)})"
        ) from None
    if md.coSimulation is None:
        raise HarnessError(
            f"FMU {path} has no CoSimulation interface (model exchange only); "
            "only FMI 2.0 co-simulation FMUs are supported"
        )
    return md


def _parse_start(text: str | None, ptype: PortType) -> Any:
    if text is None:
        return _ZERO[ptype]
    if ptype is PortType.REAL:
        return float(text)
    if ptype is PortType.INTEGER:
        return int(text)
    if ptype is PortType.BOOLEAN:
        return text.strip() in ("true", "1")
    return text


# ---- logging from the FMU -----------------------------------------------------------------

# FMPy's native logger proxy (which formats the variadic message) forwards to ONE Python
# function for the whole process. So every FMUComponent shares this dispatcher and puts a
# token in componentEnvironment that tells the dispatcher which component logged. Once it is
# installed, FMUs that other code runs with FMPy's default callbacks log here too (through
# `logging` instead of print); code that installs its own logger with FMPy takes the proxy
# over, and a failed FMUComponent then reports the generic "fmi2DoStep returned error".
_BY_TOKEN: dict[int, weakref.ref[FMUComponent]] = {}
_TOKENS = itertools.count(1)
_LEVELS = (
    logging.DEBUG,
    logging.WARNING,
    logging.INFO,
    logging.ERROR,
    logging.ERROR,
    logging.DEBUG,
)


def _dispatch_log(
    env: int | None,
    instance: bytes | None,
    status: int,
    category: bytes | None,
    message: bytes | None,
) -> None:
    # Called from C: an exception here would only print a traceback, so swallow everything.
    try:
        text = message.decode("utf-8", "replace") if message else ""
        cat = category.decode("utf-8", "replace") if category else ""
        ref = _BY_TOKEN.get(env or 0)
        comp = ref() if ref is not None else None
        if comp is not None:
            comp._on_log(status, cat, text)
        else:
            who = instance.decode("utf-8", "replace") if instance else "FMU"
            level = _LEVELS[status] if 0 <= status < len(_LEVELS) else logging.ERROR
            log.log(level, "%s [%s]: %s", who, cat, text)
    except Exception:  # pragma: no cover - defensive
        pass


_LOGGER_CALLBACK = fmi2CallbackLoggerTYPE(_dispatch_log)
_ALLOCATE = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
_FREE = fmi2CallbackFreeMemoryTYPE(fmpy.free)


# ---- the component --------------------------------------------------------------------------

# Life-cycle states, for the calls FMI allows in each (fmi2Terminate only once initialised,
# nothing at all after fmi2Fatal).
_NEW, _LOADED, _INSTANTIATED, _INITIALIZING, _STEPPING, _FAILED, _BROKEN, _CLOSED = range(8)


class FMUComponent(Component):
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

        self.port_list: list[PortInfo] = []
        self.vr: dict[str, int] = {}
        self._ports: dict[str, PortInfo] = {}
        self._has_start: set[str] = set()
        by_vr: dict[int, list[PortInfo]] = {}
        for v in md.modelVariables:
            ptype = _PORT_TYPES.get(v.type)
            try:
                if ptype is None:
                    raise ValueError(f"type {v.type}")
                unit = v.unit or (getattr(v.declaredType, "unit", None) or "")
                causality, variability = Causality(v.causality), Variability(v.variability)
                port = PortInfo(
                    name=v.name,
                    causality=causality,
                    variability=variability,
                    type=ptype,
                    start=_parse_start(v.start, ptype),
                    unit=unit,
                    description=v.description or "",
                    value_reference=int(v.valueReference),
                    initial=v.initial or default_initial(causality, variability),
                )
            except ValueError as e:
                raise HarnessError(
                    f"FMU {self.path}: variable {v.name!r} cannot be used ({_one_line(e)})"
                ) from None
            self.port_list.append(port)
            self._ports[port.name] = port
            self.vr[port.name] = port.value_reference
            by_vr.setdefault(port.value_reference, []).append(port)
            if v.start is not None:
                self._has_start.add(port.name)
        self._by_vr = by_vr

        self.feedthrough = self._feedthrough(md)
        self.direct_feedthrough = any(self.feedthrough.values())  # type: ignore[misc]

        self.time = 0.0
        self.start_time = 0.0
        self.stop_time: float | None = None
        self.message = ""
        self.messages: deque[tuple[Status | int, str, str]] = deque(maxlen=50)
        self.unzip_dir: Path | None = None

        self._fmu: FMU2Slave | None = None
        self._handle: ctypes.c_void_p | None = None
        self._state = _NEW
        self._pending: dict[str, Any] = {}
        self._error_text: str | None = None
        self._token = next(_TOKENS)
        _BY_TOKEN[self._token] = weakref.ref(self)
        weakref.finalize(self, _BY_TOKEN.pop, self._token, None)
        self._callbacks: fmi2CallbackFunctions | None = None
        self._do_step: Callable[..., int] | None = None

        if self.kind:
            self.check_spec(self.kind)

    def _feedthrough(self, md: Any) -> dict[str, tuple[str, ...]]:
        """For every output, the inputs it depends on directly (FMI ModelStructure/Outputs).

        FMI 2.0: an output without a ``dependencies`` attribute depends on every input; an
        empty one on none. An output missing from ModelStructure (a broken FMU) is treated
        as depending on every input, the safe assumption for algebraic-loop detection.
        """
        inputs = tuple(p.name for p in self.port_list if p.causality is Causality.INPUT)
        listed: dict[str, tuple[str, ...]] = {}
        for unknown in md.outputs:
            if unknown.variable is None:
                continue
            if unknown.dependencies is None:
                deps = inputs
            else:
                deps = tuple(d.name for d in unknown.dependencies if d.causality == "input")
            listed[unknown.variable.name] = deps
        return {
            p.name: listed.get(p.name, inputs)
            for p in self.port_list
            if p.causality is Causality.OUTPUT
        }

    def output_dependencies(self) -> dict[str, tuple[str, ...]]:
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

    def get(self, vrs: Sequence[int]) -> list[Any]:
        return self.make_getter(self._ports_by_vr(vrs))()

    def set(self, vrs: Sequence[int], values: Iterable[Any]) -> None:
        self.make_setter(self._ports_by_vr(vrs))(list(values))

    def get_value(self, name: str) -> Any:
        port = self.port(name)
        if self._handle is None:
            if self._state == _BROKEN:
                raise self._not_instantiated()
            return self._pending.get(name, port.start)
        return self.make_getter([name])()[0]

    def set_value(self, name: str, value: Any) -> None:
        port = self._settable(name)
        value = _convert(port, value)
        if self._handle is None:
            if self._state == _BROKEN:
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

    # ---- fast path ----------------------------------------------------------------------
    def _plan(self, ports: Sequence[PortInfo], setter: bool) -> list[tuple]:
        """Group ports by type: one batched FMI call per type, buffers allocated once."""
        fmu = self._load()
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

    def make_getter(self, names: Sequence[str]) -> Callable[[], list[Any]]:
        """A function returning the current values of ``names``: one FMI call per type."""
        ports = [self.port(n) for n in names]
        if not ports:
            return list
        plan = self._plan(ports, setter=False)
        comp = self
        if len(plan) == 1 and plan[0][0] in (PortType.REAL, PortType.INTEGER):
            _, fn, fname, vrs, n, buf, _ = plan[0]

            def get_numbers() -> list[Any]:
                h = comp._handle
                if h is None:
                    raise comp._not_instantiated()
                status = fn(h, vrs, n, buf)
                if status:
                    comp._check(fname, status)
                return buf[:]

            return get_numbers

        total = len(ports)

        def get_mixed() -> list[Any]:
            h = comp._handle
            if h is None:
                raise comp._not_instantiated()
            out: list[Any] = [None] * total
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

    def make_setter(self, names: Sequence[str]) -> Callable[[Sequence[Any]], None]:
        """A function setting ``names`` from a sequence of values: one FMI call per type."""
        ports = [self._settable(n) for n in names]
        if not ports:
            return lambda values: None
        plan = self._plan(ports, setter=True)
        comp = self
        if len(plan) == 1 and plan[0][0] is not PortType.STRING:
            _, fn, fname, vrs, n, buf, _ = plan[0]

            def set_all(values: Sequence[Any]) -> None:
                h = comp._handle
                if h is None:
                    raise comp._not_instantiated()
                buf[:] = values  # ctypes converts (and refuses a wrong length)
                status = fn(h, vrs, n, buf)
                if status:
                    comp._check(fname, status)

            return set_all

        def set_mixed(values: Sequence[Any]) -> None:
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
        self, names: Sequence[str], target: Component, target_names: Sequence[str]
    ) -> tuple[Callable[[], None], Callable[..., None]] | None:
        """``(fetch, store)`` moving ``names`` into ``target_names`` of FMU ``target``.

        Both calls go through one ctypes buffer the two share, so that a value crosses from
        one FMU to the other without becoming a Python object (half the cost of a getter
        and a setter). ``fetch`` reads this FMU's outputs into the buffer, ``store`` (which
        ignores its argument, so that it stands where a setter stands) writes the buffer to
        the target: fetching every transfer before storing any is the Jacobi scheme. None
        when the target is not an FMU or the ports are not of one numeric or Boolean type.
        """
        if not isinstance(target, FMUComponent) or not names:
            return None
        sources = [self.port(n) for n in names]
        targets = [target._settable(n) for n in target_names]
        types = {p.type for p in sources} | {p.type for p in targets}
        if len(types) != 1 or PortType.STRING in types:
            return None
        ptype = types.pop()
        n = len(names)
        buf = (_CTYPES[ptype] * n)()
        size = ctypes.c_size_t(n)
        src_vrs = (ctypes.c_uint * n)(*(p.value_reference for p in sources))
        dst_vrs = (ctypes.c_uint * n)(*(p.value_reference for p in targets))
        gname, sname = _GETTERS[ptype], _SETTERS[ptype]
        get = _raw(getattr(self._load().dll, gname))
        put = _raw(getattr(target._load().dll, sname))
        source = self

        def fetch() -> None:
            h = source._handle
            if h is None:
                raise source._not_instantiated()
            status = get(h, src_vrs, size, buf)
            if status:
                source._check(gname, status)

        def store(_: Any = None) -> None:
            h = target._handle
            if h is None:
                raise target._not_instantiated()
            status = put(h, dst_vrs, size, buf)
            if status:
                target._check(sname, status)

        return fetch, store

    # ---- status handling ------------------------------------------------------------------
    def _on_log(self, status: int, category: str, text: str) -> None:
        self.messages.append((status, category, text))
        if status >= Status.DISCARD:
            self._error_text = text
            log.debug("%s [%s]: %s", self.name, category, text)
        elif status == Status.WARNING:
            log.warning("%s [%s]: %s", self.name, category, text)
        else:
            log.debug("%s [%s]: %s", self.name, category, text)

    def _take_message(self, fname: str, status: int) -> str:
        text = self._error_text
        self._error_text = None
        if text:
            return _one_line(text)
        label = _STATUS_LABEL[status] if 0 <= status < 6 else f"illegal status {status}"
        return f"{fname} returned {label}"

    def _status(self, fname: str, status: int) -> Status:
        """Turn a non-OK FMI status into a :class:`Status`, log warnings, keep the message."""
        if status == Status.WARNING:
            text = self._error_text
            self._error_text = None
            if not text:
                log.warning("%s: %s returned warning", self.name, fname)
            return Status.WARNING
        if not 0 <= status <= 5 or status == Status.PENDING:
            # Asynchronous stepping is never requested, so pending is as wrong as an
            # illegal code: report an error rather than wait for a step that may not come.
            self.message = self._take_message(fname, status)
            self._state = _FAILED
            return Status.ERROR
        st = Status(status)
        self.message = self._take_message(fname, status)
        if st is Status.FATAL:
            # FMI allows no further call after fmi2Fatal: dropping the handle makes every
            # later call refuse (getters raise, do_step returns FATAL) without reaching it.
            self._state = _BROKEN
            self._handle = None
        elif st is Status.ERROR:
            self._state = _FAILED
        return st

    def _check(self, fname: str, status: int) -> None:
        """Raise :class:`ComponentError` for a status worse than warning."""
        st = self._status(fname, status)
        if st > Status.WARNING:
            raise ComponentError(
                f"component {self.name!r}: {fname}: {self.message}", st, component=self.name
            )

    def _not_instantiated(self) -> ComponentError:
        if self._state == _BROKEN:
            return ComponentError(
                f"component {self.name!r} reported fmi2Fatal ({self.message}); "
                "no further call is allowed",
                Status.FATAL,
            )
        return ComponentError(
            f"component {self.name!r} is not instantiated (call instantiate first)", Status.ERROR
        )

    def _call(self, fname: str, *args: Any) -> None:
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
            if self._state == _CLOSED:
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
                    f"FMU {self.path}: cannot load {library.name} ({_one_line(e)})"
                ) from None
            self.unzip_dir = unzip_dir
            self._state = _LOADED
        return self._fmu

    def instantiate(self) -> None:
        fmu = self._load()
        if self._handle is not None:
            return
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = _LOGGER_CALLBACK
        callbacks.allocateMemory = _ALLOCATE
        callbacks.freeMemory = _FREE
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
                text = _one_line(e)
            raise ComponentError(
                f"component {self.name!r}: fmi2Instantiate failed: {text}", Status.FATAL
            ) from None
        self._handle = ctypes.c_void_p(fmu.component)
        # The library's own function: one ctypes call per step, no FMPy frame in between.
        self._do_step = _raw(fmu.dll.fmi2DoStep)
        self._state = _INSTANTIATED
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
        self._call("fmi2EnterInitializationMode")
        self._state = _INITIALIZING

    def exit_initialization(self) -> None:
        self._call("fmi2ExitInitializationMode")
        self._state = _STEPPING

    def do_step(self, t: float, h: float) -> Status:
        """``fmi2DoStep``; a failure comes back as its status, with ``message`` set."""
        handle = self._handle
        if handle is None:
            if self._state == _BROKEN:
                return Status.FATAL  # message kept from the fatal call
            self.message = f"component {self.name!r} is not instantiated"
            return Status.ERROR
        try:
            # noSetFMUStatePriorToCurrentPoint = 1 (fmi2Boolean is a C int): no rollback.
            status = self._do_step(handle, _c_double(t), _c_double(h), 1)
        except Exception as e:  # a ctypes-level failure: report, never propagate
            self.message = f"fmi2DoStep failed: {_one_line(e)}"
            self._state = _FAILED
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
        if self._state == _BROKEN:
            raise ComponentError(
                f"component {self.name!r} reported fmi2Fatal and cannot be reset; load it again",
                Status.FATAL,
            )
        if self._handle is None:
            self._pending.clear()
            self.time = self.start_time
            return
        self._call("fmi2Reset")
        self._state = _INSTANTIATED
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
        self._state = _CLOSED
        if fmu is None:
            return
        if state == _BROKEN:
            # After fmi2Fatal the FMI standard allows no further call, not even FreeInstance;
            # the instance is abandoned (and its library left loaded).
            return
        try:
            # FMI 2.0 allows fmi2Terminate after a step only, not in initialisation mode.
            if handle is not None and state == _STEPPING:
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
            log.warning("%s: releasing the FMU failed: %s", self.name, _one_line(e))

    def __enter__(self) -> FMUComponent:
        return self

    def __exit__(self, *exc: object) -> None:
        self.terminate()


def _convert(port: PortInfo, value: Any) -> Any:
    if port.type is PortType.REAL:
        return float(value)
    if port.type is PortType.INTEGER:
        return int(value)
    if port.type is PortType.BOOLEAN:
        return bool(value)
    return str(value)

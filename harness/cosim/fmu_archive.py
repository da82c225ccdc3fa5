"""An FMU archive: safe extraction into the cache, its modelDescription and its ports.

Archives are extracted by :func:`extract_fmu`, once per distinct file content, into a cache
folder (``$NAO_HARNESS_CACHE/fmus/<sha256>``, default under the user cache directory).
:func:`read_fmu_description` reads and checks the modelDescription without extracting;
:func:`describe_ports` turns its model variables into :class:`PortInfo` and
:func:`output_feedthrough` its ModelStructure into per-output dependencies. Every problem
of a file is one line of :class:`~harness.common.errors.HarnessError` naming it.
"""

from __future__ import annotations

import os
import shutil
import stat
import tempfile
import zipfile
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath
from typing import TYPE_CHECKING, Any
from xml.etree import ElementTree

from fmpy import read_model_description

if TYPE_CHECKING:
    from fmpy.model_description import ModelDescription

from harness.common.cache import cache_dir
from harness.common.errors import HarnessError
from harness.common.io import file_sha256
from harness.cosim.component import (
    Causality,
    PortInfo,
    PortType,
    Variability,
    default_initial,
    parse_start,
)
from harness.cosim.fmu_status import one_line

_PORT_TYPES = {
    "Real": PortType.REAL,
    "Integer": PortType.INTEGER,
    "Enumeration": PortType.INTEGER,  # FMI 2.0 reads and writes enumerations as integers
    "Boolean": PortType.BOOLEAN,
    "String": PortType.STRING,
}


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
        raise HarnessError(f"FMU {path} is not a zip archive ({one_line(e)})") from None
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
                raise HarnessError(f"FMU {path}: cannot extract ({one_line(e)})") from None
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


def read_fmu_description(path: str | os.PathLike[str]) -> ModelDescription:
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
        raise HarnessError(f"FMU {path} is not a zip archive ({one_line(e)})") from None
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
            f"FMU {path}: modelDescription.xml does not parse ({one_line(e)})"
        ) from None
    if md.coSimulation is None:
        raise HarnessError(
            f"FMU {path} has no CoSimulation interface (model exchange only); "
            "only FMI 2.0 co-simulation FMUs are supported"
        )
    return md


# ---- ports --------------------------------------------------------------------------------


@dataclass
class FMUPorts:
    """The ports of an FMU: in modelDescription order, by name, by value reference.

    ``has_start``: the ports whose variable declares a start value (set again on reset).
    """

    port_list: list[PortInfo] = field(default_factory=list)
    by_name: dict[str, PortInfo] = field(default_factory=dict)
    vr: dict[str, int] = field(default_factory=dict)
    by_vr: dict[int, list[PortInfo]] = field(default_factory=dict)
    has_start: set[str] = field(default_factory=set)


def describe_ports(md: ModelDescription, path: Path) -> FMUPorts:
    """The ports of the model variables of ``md``; a variable of no usable type is refused."""
    ports = FMUPorts()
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
                start=parse_start(v.start, ptype),
                unit=unit,
                description=v.description or "",
                value_reference=int(v.valueReference),
                initial=v.initial or default_initial(causality, variability),
                **declared_bounds(v),
            )
        except ValueError as e:
            raise HarnessError(
                f"FMU {path}: variable {v.name!r} cannot be used ({one_line(e)})"
            ) from None
        ports.port_list.append(port)
        ports.by_name[port.name] = port
        ports.vr[port.name] = port.value_reference
        ports.by_vr.setdefault(port.value_reference, []).append(port)
        if v.start is not None:
            ports.has_start.add(port.name)
    return ports


def declared_bounds(v: Any) -> dict[str, Any]:
    """What a variable declares it accepts (``PortInfo``'s ``min``, ``max``, ``allowed``):
    its own ``min``/``max``, else its declared type's; an Enumeration's item values. FMPy
    keeps them as text; a bound that is not a number is an unusable variable (ValueError)."""
    declared = v.declaredType
    low = v.min if v.min is not None else getattr(declared, "min", None)
    high = v.max if v.max is not None else getattr(declared, "max", None)
    bounds: dict[str, Any] = {
        "min": None if low is None else float(low),
        "max": None if high is None else float(high),
    }
    if v.type == "Enumeration" and declared is not None and declared.items:
        bounds["allowed"] = tuple(int(item.value) for item in declared.items)
    return bounds


def output_feedthrough(
    md: ModelDescription, port_list: list[PortInfo]
) -> dict[str, tuple[str, ...]]:
    """For every output, the inputs it depends on directly (FMI ModelStructure/Outputs).

    FMI 2.0: an output without a ``dependencies`` attribute depends on every input; an
    empty one on none. An output missing from ModelStructure (a broken FMU) is treated
    as depending on every input, the safe assumption for algebraic-loop detection.
    """
    inputs = tuple(p.name for p in port_list if p.causality is Causality.INPUT)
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
        p.name: listed.get(p.name, inputs) for p in port_list if p.causality is Causality.OUTPUT
    }

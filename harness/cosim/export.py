"""Build FMI 2.0 co-simulation FMUs of native components (pythonfmu), and validate FMUs.

The generic machinery of export: :class:`ComponentAdapter` runs a native component behind a
pythonfmu slave, :func:`build_fmu` builds an FMU from a slave script without leaving traces
in this process, :func:`patch_model_description` rewrites what pythonfmu writes so that it
validates, :func:`export_component_fmu` puts these together and writes the FMU atomically,
and :func:`validate` checks any FMU. Which component to export (a controller looked up by
its registered name, :func:`controller.export.export_controller_fmu`) is the caller's
business: the core knows no plug-ins.

pythonfmu 0.7 writes no units, leaves ``ModelStructure/InitialUnknowns`` out, writes Real
start values with 16 significant digits (not always the same double) and declares every
output as depending on every input. :func:`export_component_fmu` therefore rewrites
``modelDescription.xml`` inside the archive after the build and checks the result with
:func:`fmpy.validate_fmu`.
"""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
import zipfile
from collections.abc import Mapping, Sequence
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Protocol
from xml.etree import ElementTree as ET

from harness.common.errors import HarnessError
from harness.cosim.component import (
    Causality,
    Component,
    ComponentError,
    PortInfo,
    PortType,
    Status,
    Value,
    convert_value,
)
from harness.cosim.spec import spec_path

__all__ = [
    "ComponentAdapter",
    "build_fmu",
    "export_component_fmu",
    "harness_version",
    "patch_model_description",
    "validate",
]


def harness_version() -> str:
    """The installed version of nao-balance-harness (written into exported FMUs)."""
    try:
        return version("nao-balance-harness")
    except PackageNotFoundError:  # pragma: no cover - running from a bare checkout
        return "unknown"


# ---- run time: inside the FMU ---------------------------------------------------------------


class Slave(Protocol):
    """What the adapter uses of a pythonfmu ``Fmi2Slave``."""

    def register_variable(self, variable: object) -> None: ...

    def log(self, msg: str, status: object = ...) -> None: ...


class ComponentAdapter:
    """Runs a native component behind a pythonfmu slave (used by a generated slave script).

    Every port of the component becomes an FMU variable with the same value reference (the
    native ``value_reference``, i.e. the spec's order); getters and setters read and write the
    component's ``values`` list directly, so the FMU and the native component compute with
    the very same doubles. ``component`` is instantiated here and terminated with the FMU.
    """

    def __init__(self, slave: Slave, component: Component) -> None:
        from pythonfmu import Boolean, Fmi2Causality, Fmi2Variability, Integer, Real, String

        self.slave = slave
        self.component = component
        component.instantiate()
        ctrl = component
        kinds = {
            PortType.REAL: Real,
            PortType.INTEGER: Integer,
            PortType.BOOLEAN: Boolean,
            PortType.STRING: String,
        }
        for port in sorted(ctrl.port_list, key=lambda p: p.value_reference):
            if port.causality is Causality.INDEPENDENT:
                continue  # the FMU's time is the step's, no variable for it
            var_type = kinds[port.type]
            vr = port.value_reference

            def getter(vr: int = vr) -> Value:
                return ctrl.values[vr]  # ``values`` is replaced on reset: look it up each time

            setter = None
            if port.causality in (Causality.INPUT, Causality.PARAMETER):

                def setter(value: Value, vr: int = vr, ptype: PortType = port.type) -> None:
                    ctrl.values[vr] = convert_value(ptype, value)

            variable = var_type(
                port.name,
                causality=Fmi2Causality[port.causality.value],
                variability=Fmi2Variability[port.variability.value],
                description=port.description or None,
                getter=getter,
                setter=setter,
            )
            slave.register_variable(variable)
            if variable.value_reference != vr:  # pragma: no cover - guarded by sorting above
                raise RuntimeError(f"port {port.name}: value reference {vr} not preserved")

    def setup_experiment(self, start_time: float, stop_time: float | None) -> None:
        """The slave's ``setup_experiment``, passed on to the component."""
        self.component.setup_experiment(start_time, stop_time)

    def enter_initialization(self) -> None:
        """The slave's ``enter_initialization_mode``, passed on."""
        self.component.enter_initialization()

    def exit_initialization(self) -> None:
        """The slave's ``exit_initialization_mode``, passed on."""
        self.component.exit_initialization()

    def do_step(self, t: float, h: float) -> bool:
        """The component's step as pythonfmu wants it: True, or False with the reason logged."""
        from pythonfmu.enums import Fmi2Status

        try:
            status = self.component.do_step(t, h)
        except Exception as e:
            # A failing step comes back as a status (fmi2Discard from pythonfmu) with the
            # reason logged, not as a fatal error: the host can still reset the FMU and run
            # the next trial.
            self.slave.log(f"{type(e).__name__}: {e}", Fmi2Status.error)
            return False
        if status in (Status.OK, Status.WARNING):
            return True
        self.slave.log(f"controller do_step returned {status.name.lower()}", Fmi2Status.error)
        return False

    def terminate(self) -> None:
        """The slave's ``terminate``: the component is terminated too."""
        self.component.terminate()


# ---- modelDescription rewrite -------------------------------------------------------------


def _real_text(value: Value) -> str:
    # repr() of a float is the shortest text that reads back as the same double.
    return repr(float(value))


def _start_text(port: PortInfo) -> str:
    if port.type is PortType.REAL:
        return _real_text(port.start)
    if port.type is PortType.BOOLEAN:
        return "true" if port.start else "false"
    return str(int(port.start)) if port.type is PortType.INTEGER else str(port.start)


def patch_model_description(
    fmu: str | os.PathLike[str],
    *,
    units: Mapping[str, str] | None = None,
    dependencies: Mapping[str, Sequence[str]] | None = None,
    descriptions: Mapping[str, str] | None = None,
    starts: Mapping[str, str] | None = None,
    generation_tool: str | None = None,
    extra_files: Mapping[str, str] | None = None,
    bounds: Mapping[str, tuple[float | None, float | None]] | None = None,
) -> None:
    """Rewrite ``modelDescription.xml`` of a pythonfmu FMU in place so that it validates.

    ``units``: unit of each Real variable (also declared in ``UnitDefinitions``).
    ``dependencies``: for each output, the inputs it depends on directly (absent: every
    input, FMI's default). ``descriptions``, ``starts``: texts to set on variables.
    ``ModelStructure`` is rebuilt: ``Outputs`` with explicit ``dependencies`` and the
    ``InitialUnknowns`` FMI 2.0 requires (outputs whose initial is approx or calculated).
    ``extra_files``: archive name -> text of files to add (e.g. documentation).
    ``bounds``: the ``min`` and ``max`` (None: none) of Real and Integer variables, so that a
    host checks a value against them before it runs the FMU.
    """
    fmu = Path(fmu)
    units = dict(units or {})
    with zipfile.ZipFile(fmu) as zf:
        members = [(info, zf.read(info)) for info in zf.infolist()]
    xml = next(data for info, data in members if info.filename == "modelDescription.xml")
    root = ET.fromstring(xml)
    if generation_tool:
        root.set("generationTool", generation_tool)

    variables = root.findall("ModelVariables/ScalarVariable")
    index = {v.get("name"): i + 1 for i, v in enumerate(variables)}
    for v in variables:
        name = v.get("name", "")
        child = next(iter(v))
        if descriptions and descriptions.get(name):
            v.set("description", descriptions[name])
        if name in units and child.tag == "Real" and units[name]:
            child.set("unit", units[name])
        for attribute, bound in zip(("min", "max"), (bounds or {}).get(name, ()), strict=False):
            if bound is not None and child.tag in ("Real", "Integer"):
                child.set(attribute, _real_text(bound) if child.tag == "Real" else str(int(bound)))
        if starts and name in starts:
            child.set("start", starts[name])
        elif child.tag == "Real" and (start := child.get("start")) is not None:
            child.set("start", _real_text(start))

    used = sorted({u for u in units.values() if u})
    for old in root.findall("UnitDefinitions"):
        root.remove(old)
    if used:
        unit_defs = ET.Element("UnitDefinitions")
        for u in used:
            ET.SubElement(unit_defs, "Unit", name=u)
        # FMI 2.0 schema order: ModelExchange, CoSimulation, UnitDefinitions, ...
        children = list(root)
        position = max(
            (i + 1 for i, c in enumerate(children) if c.tag in ("ModelExchange", "CoSimulation")),
            default=0,
        )
        root.insert(position, unit_defs)

    inputs = [v.get("name", "") for v in variables if v.get("causality") == "input"]
    outputs = [v for v in variables if v.get("causality") == "output"]
    for old in root.findall("ModelStructure"):
        root.remove(old)
    structure = ET.SubElement(root, "ModelStructure")
    if outputs:
        node = ET.SubElement(structure, "Outputs")
        for v in outputs:
            name = v.get("name", "")
            deps = (
                inputs if dependencies is None or name not in dependencies else dependencies[name]
            )
            ET.SubElement(
                node,
                "Unknown",
                index=str(index[name]),
                dependencies=" ".join(str(index[d]) for d in deps),
            )
        initial = [
            v
            for v in outputs
            if v.get("initial") in ("approx", "calculated")
            or (v.get("initial") is None and v.get("variability") != "constant")
        ]
        if initial:
            node = ET.SubElement(structure, "InitialUnknowns")
            for v in initial:
                # No dependencies attribute: may depend on every parameter and input (the
                # truth for a controller whose on_start reads its parameters).
                ET.SubElement(node, "Unknown", index=str(index[v.get("name")]))

    ET.indent(root, space="  ")
    text = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
    tmp = fmu.with_name(fmu.name + ".tmp")
    with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as out:
        out.writestr("modelDescription.xml", text)
        for info, data in members:
            if info.filename == "modelDescription.xml" or (
                extra_files and info.filename in extra_files
            ):
                continue
            out.writestr(info.filename, data, compress_type=zipfile.ZIP_DEFLATED)
        for name, content in (extra_files or {}).items():
            out.writestr(name, content)
    os.replace(tmp, fmu)


# ---- build --------------------------------------------------------------------------------


def build_fmu(
    script: Path,
    dest: Path,
    project_files: Sequence[Path] = (),
    **options: object,
) -> Path:
    """Build an FMU from a pythonfmu slave script, leaving this process as it was.

    pythonfmu's builder imports the script (and the project files) from temporary folders
    and puts folders on ``sys.path`` of the calling process. A module left behind would
    shadow the one inside the FMU when the FMU is later loaded into the same process, so
    the path is restored and every module imported from a file that no longer exists (or
    from the script's folder) is forgotten.
    """
    from pythonfmu.builder import FmuBuilder

    saved_path = list(sys.path)
    saved_modules = set(sys.modules)
    try:
        return Path(FmuBuilder.build_FMU(script, dest=dest, project_files=project_files, **options))
    finally:
        sys.path[:] = saved_path
        for name in set(sys.modules) - saved_modules:
            origin = getattr(sys.modules.get(name), "__file__", None)
            if name == script.stem or (
                origin and (not os.path.exists(origin) or Path(origin).parent == script.parent)
            ):
                del sys.modules[name]


def export_component_fmu(
    native: Component,
    out: Path,
    *,
    name: str,
    what: str,
    kind: str,
    module: str,
    slave_script: str,
    project_files: Sequence[Path] = (),
    extra_files: Mapping[str, str] | None = None,
) -> Path:
    """Build the FMU of ``native`` from ``slave_script`` and write it to ``out``; return it.

    ``name``, ``what``: how errors name the component ("controller 'hold'"). ``kind``: the
    spec (``fmu_specs/<kind>.xml``) whose descriptions fill the ports that have none.
    ``module``: the slave module's name inside the FMU (unique per exported component: FMUs
    loaded into one process share ``sys.modules``). ``project_files``: Python files or
    packages shipped in the FMU's ``resources``. ``extra_files``: archive name -> text (e.g.
    documentation). The units, start values and dependencies of the ports are written into
    ``modelDescription.xml``; the FMU must pass :func:`fmpy.validate_fmu` and is written
    atomically (copied next to ``out``, then renamed), so a reader never sees half of it.
    """
    from fmpy.validation import validate_fmu

    ver = harness_version()
    spec_descriptions = _spec_descriptions(kind)
    descriptions = {
        p.name: p.description or spec_descriptions.get(p.name, "") for p in native.port_list
    }
    units = {p.name: p.unit for p in native.port_list if p.type is PortType.REAL}
    starts = {
        p.name: _start_text(p)
        for p in native.port_list
        if p.causality in (Causality.INPUT, Causality.PARAMETER)
    }
    inputs = [p.name for p in native.port_list if p.causality is Causality.INPUT]
    feedthrough = bool(native.direct_feedthrough)
    dependencies = {
        p.name: (inputs if feedthrough else [])
        for p in native.port_list
        if p.causality is Causality.OUTPUT
    }

    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise HarnessError(f"cannot create folder {out.parent} ({e})") from None
    with tempfile.TemporaryDirectory(prefix="nao-export-") as tmp:
        script = Path(tmp) / f"{module}.py"
        script.write_text(slave_script)
        try:
            built = build_fmu(script, Path(tmp) / "build", list(project_files))
        except HarnessError:
            raise
        except Exception as e:
            raise HarnessError(
                f"building the FMU of {what} {name!r} failed "
                f"({type(e).__name__}: {' '.join(str(e).split())})"
            ) from None
        import pythonfmu

        patch_model_description(
            built,
            units=units,
            dependencies=dependencies,
            descriptions=descriptions,
            starts=starts,
            generation_tool=f"nao-balance-harness {ver} (PythonFMU {pythonfmu.__version__})",
            extra_files=extra_files,
            bounds={p.name: port_bounds(p) for p in native.port_list},
        )
        problems = validate_fmu(str(built))
        if problems:  # pragma: no cover - a regression in the rewrite above
            raise HarnessError(f"exported FMU of {name!r} does not validate: {problems[0]}")
        write_atomically(built, out)
    return out


def port_bounds(port: PortInfo) -> tuple[float | None, float | None]:
    """The FMI ``min`` and ``max`` of a port: its own, else those of its allowed values (an
    Integer family such as ``ik``'s). FMI's bounds are inclusive: a bound the value must
    exceed (``min_exclusive``) is written as ``min``, and the FMU refuses the bound itself
    when it starts."""
    numbers = [float(v) for v in port.allowed if not isinstance(v, bool | str)]
    low = port.min if port.min is not None else (min(numbers) if numbers else None)
    high = port.max if port.max is not None else (max(numbers) if numbers else None)
    return low, high


def write_atomically(source: Path, out: Path) -> None:
    """Copy ``source`` next to ``out``, then rename: a reader never sees a half-written file."""
    staged = out.with_name(f".{out.name}.{os.getpid()}.tmp")
    try:
        shutil.copyfile(source, staged)
        os.replace(staged, out)
    except OSError as e:
        raise HarnessError(f"cannot write {out} ({e})") from None
    finally:
        if staged.exists():
            staged.unlink()


def _spec_descriptions(kind: str) -> dict[str, str]:
    from fmpy import read_model_description

    md = read_model_description(str(spec_path(kind)), validate=False)
    return {v.name: v.description or "" for v in md.modelVariables}


# ---- validation ---------------------------------------------------------------------------


def validate(path: str | os.PathLike[str], kind: str | None = None) -> list[str]:
    """Problems of an FMU: :func:`fmpy.validate_fmu`'s, and the spec ``kind``'s if given.

    An empty list means the FMU is clean. Never raises for a bad file: the problem is listed.
    """
    from fmpy.validation import validate_fmu

    from harness.cosim.fmu import FMUComponent

    path = Path(path)
    if not path.is_file():
        return [f"{path}: no such file"]
    try:
        problems = list(validate_fmu(str(path)))
    except Exception as e:  # a file FMPy cannot even open
        problems = [f"{path}: {' '.join(str(e).split())}"]
    if kind:
        try:
            FMUComponent(path, kind=kind)
        except (HarnessError, ComponentError) as e:
            problems.append(str(e))
    return problems

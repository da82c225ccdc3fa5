"""Shared fixtures: FMUs built at test time (nothing binary is committed), FMU cache isolation.

Fixtures (all session-scoped: every FMU is built once per test run):

* ``fmu_cache``: the folder FMUs are extracted into during the tests (autouse: the user's
  cache is never touched).
* ``fmu_files``: dict name -> path of the pythonfmu test FMUs built from
  ``tests/fmu_sources/<name>.py``: ``lag``, ``gain``, ``source``, ``clock``, ``failing``,
  ``raising`` (each script documents its exact behaviour).
* ``status_fmu``: a C FMU whose doStep returns a chosen FMI status (``fmu_sources/status.c``),
  compiled with the host C compiler; tests using it are skipped without one.
* ``c_fmus``: dict name -> path of the C FMUs of ``fmu_sources/<name>.c`` (``stair``,
  ``feedthrough``, ``csource``, ``clag``, ``cgain``; see :mod:`c_fmus`), compiled with the host
  C compiler; tests using them are skipped without one.
* ``hold_fmu``: the built-in ``hold`` controller exported with :mod:`controller.export`.
* ``probe_fmu``: the test controller ``fmu_sources/probe_controller.py`` exported as
  ``probe_controller:ProbeController`` (shipped inside the FMU).

Helpers importable by test modules (``from conftest import ...``): :func:`rewrite_fmu`,
:data:`FMU_SOURCES`, :func:`fmu_sources_on_path`.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import subprocess
import sys
import zipfile
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from plugin_helpers import plugin_installed  # noqa: F401 - the fixture of the tests that install tests/plugin_pkg

FMU_SOURCES = Path(__file__).resolve().parent / "fmu_sources"

# One torch (OpenMP) thread per test worker, set before anything imports torch: the suite runs
# one worker per core, and torch's default of one thread per core in each worker
# oversubscribes the cores, where OpenMP's waiting threads spin. Measured on a GP table build
# like tests/gp/test_gp_table.py's, on two cores with other jobs running: 224 s of CPU with
# two threads, 37 s with one, the same table. Subprocesses (the CLI under test) inherit it.
if "PYTEST_XDIST_WORKER" in os.environ:
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    os.environ.setdefault("MKL_NUM_THREADS", "1")

# ModelStructure of each pythonfmu test FMU: output -> inputs it depends on directly.
# pythonfmu would declare every output as depending on every input.
TEST_FMU_DEPENDENCIES: dict[str, dict[str, list[str]]] = {
    "lag": {"y": []},
    "gain": {"y": ["u"]},
    "source": {"y": []},
    "clock": {"y": [], "done": []},
    "failing": {"y": []},
    "raising": {"y": []},
}


@contextlib.contextmanager
def fmu_sources_on_path() -> Iterator[None]:
    """``tests/fmu_sources`` importable (for ``probe_controller``) while the block runs."""
    with pytest.MonkeyPatch.context() as mp:
        mp.syspath_prepend(str(FMU_SOURCES))
        yield


def rewrite_fmu(src: Path, dst: Path, edit: Callable[[str], str]) -> Path:
    """Copy FMU ``src`` to ``dst`` with ``edit`` applied to the text of modelDescription.xml."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for info in zin.infolist():
            data = zin.read(info)
            if info.filename == "modelDescription.xml":
                data = edit(data.decode("utf-8")).encode("utf-8")
            zout.writestr(info, data)
    return dst


@pytest.fixture(scope="session", autouse=True)
def fmu_cache(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    from harness.cosim.fmu import CACHE_ENV

    path = tmp_path_factory.mktemp("harness-cache")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv(CACHE_ENV, str(path))
        yield path


def build_test_fmu(name: str, dest: Path) -> Path:
    """Build ``fmu_sources/<name>.py`` into ``dest/<name>.fmu`` with its ModelStructure fixed."""
    from harness.cosim.export import build_fmu, patch_model_description

    work = dest / f"build-{name}"
    built = build_fmu(FMU_SOURCES / f"{name}.py", work)
    patch_model_description(built, dependencies=TEST_FMU_DEPENDENCIES[name])
    target = dest / f"{name}.fmu"
    built.replace(target)
    shutil.rmtree(work, ignore_errors=True)
    return target


@pytest.fixture(scope="session")
def fmu_files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    dest = tmp_path_factory.mktemp("fmus")
    return {name: build_test_fmu(name, dest) for name in TEST_FMU_DEPENDENCIES}


_STATUS_MODEL_DESCRIPTION = """\
<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="status"
    guid="{8c4e810f-3df3-4a00-8276-176fa3c9f000}" description="doStep returns a chosen status"
    generationTool="nao-balance-harness tests"
    variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="status" canHandleVariableCommunicationStepSize="true"/>
  <LogCategories>
    <Category name="logStatusError"/>
  </LogCategories>
  <ModelVariables>
    <ScalarVariable name="fail_at" valueReference="0" causality="parameter" variability="tunable">
      <Real start="0.005"/>
    </ScalarVariable>
    <ScalarVariable name="y" valueReference="1" causality="output" variability="continuous">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="status" valueReference="0" causality="parameter" variability="tunable">
      <Integer start="3"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="2"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
"""


@pytest.fixture(scope="session")
def status_fmu(tmp_path_factory: pytest.TempPathFactory) -> Path:
    import fmpy

    compiler = shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    if compiler is None or sys.platform.startswith("win"):
        pytest.skip("no C compiler to build the C test FMU")
    headers = Path(fmpy.__file__).parent / "c-code"
    dest = tmp_path_factory.mktemp("status-fmu")
    library = dest / f"status{fmpy.sharedLibraryExtension}"
    subprocess.run(
        [compiler, "-shared", "-fPIC", "-O1", f"-I{headers}", str(FMU_SOURCES / "status.c"),
         "-o", str(library)],
        check=True,
        capture_output=True,
    )  # fmt: skip
    fmu = dest / "status.fmu"
    with zipfile.ZipFile(fmu, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("modelDescription.xml", _STATUS_MODEL_DESCRIPTION)
        zf.write(library, f"binaries/{fmpy.platform}/{library.name}")
    return fmu


@pytest.fixture(scope="session")
def c_fmus(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    from c_fmus import C_FMUS, build_c_fmu, c_compiler

    if c_compiler() is None:
        pytest.skip("no C compiler to build the C test FMUs")
    dest = tmp_path_factory.mktemp("c-fmus")
    return {name: build_c_fmu(name, dest) for name in C_FMUS}


@pytest.fixture(scope="session")
def hold_fmu(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from controller.export import export_controller_fmu

    return export_controller_fmu("hold", tmp_path_factory.mktemp("hold") / "hold.fmu")


@pytest.fixture(scope="session")
def probe_fmu(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from controller.export import export_controller_fmu

    with fmu_sources_on_path():
        return export_controller_fmu(
            "probe_controller:ProbeController",
            tmp_path_factory.mktemp("probe") / "probe.fmu",
            project_files=[FMU_SOURCES / "probe_controller.py"],
        )

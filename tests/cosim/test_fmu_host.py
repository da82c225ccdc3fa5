"""Exported controller FMUs in a C host (``tests/fmu_sources/host.c``), outside this Python.

The host loads the FMU's library with ``dlopen``, steps it and exits, as a C tool would. The
embedded interpreter is the FMU's own: libpython is preloaded (the library does not link it)
and ``PYTHONPATH`` names where the project is installed (README: "What a host needs").
"""

from __future__ import annotations

import os
import shutil
import site
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import fmpy
import pytest
from conftest import FMU_SOURCES

from controller.export import export_controller_fmu
from harness.robot.nao import STANDING_POSTURE

ROOT = Path(__file__).resolve().parents[2]
STEPS = 50
H = 0.01


def _libpython() -> Path | None:
    name = sysconfig.get_config_var("LDLIBRARY") or ""
    folder = sysconfig.get_config_var("LIBDIR") or ""
    path = Path(folder) / name
    shared = name.endswith(".so") or ".so." in name
    return path if shared and path.is_file() else None


@pytest.fixture(scope="module")
def host(tmp_path_factory) -> Path:
    compiler = shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    if compiler is None or not sys.platform.startswith("linux"):
        pytest.skip("the C host is built with a C compiler on Linux")
    if _libpython() is None:
        pytest.skip("this Python has no shared libpython to embed")
    out = tmp_path_factory.mktemp("host") / "host"
    headers = Path(fmpy.__file__).parent / "c-code"
    subprocess.run(
        [compiler, "-O1", f"-I{headers}", str(FMU_SOURCES / "host.c"), "-o", str(out), "-ldl"],
        check=True,
        capture_output=True,
    )
    return out


def _unpack(fmu: Path) -> tuple[Path, str, str, dict[str, int]]:
    """The FMU extracted: its library, GUID, resource URI and the value references."""
    folder = fmu.with_suffix("")
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(folder)
    root = ET.parse(folder / "modelDescription.xml").getroot()
    identifier = root.find("CoSimulation").get("modelIdentifier")
    library = folder / "binaries" / fmpy.platform / f"{identifier}{fmpy.sharedLibraryExtension}"
    vrs = {v.get("name"): int(v.get("valueReference")) for v in root.iter("ScalarVariable")}
    return library, root.get("guid"), (folder / "resources").as_uri(), vrs


def _run(host: Path, fmu: Path, python_path: list[str], **env: str):
    library, guid, resources, vrs = _unpack(fmu)
    environment = dict(os.environ, LD_PRELOAD=str(_libpython()), **env)
    environment["PYTHONPATH"] = os.pathsep.join(python_path)
    vr = vrs["target_LKneePitch"]
    args = [str(host), str(library), guid, resources, str(STEPS), str(H), str(vr)]
    return subprocess.run(args, env=environment, capture_output=True, text=True, timeout=300)


def _installed() -> list[str]:
    # The site-packages of this environment, and the project root for an editable install
    # (PYTHONPATH entries are not site folders: their .pth files are not read).
    return [*site.getsitepackages(), str(ROOT)]


@pytest.mark.parametrize("controller", ["hold", "ankle-pd"])
def test_a_c_host_steps_an_exported_fmu_to_a_clean_exit(host, tmp_path, controller):
    fmu = export_controller_fmu(controller, tmp_path / f"{controller}.fmu")
    done = _run(host, fmu, _installed())
    assert done.returncode == 0, (done.returncode, done.stdout, done.stderr)
    value = float(done.stdout.split("=")[-1])
    # on the still host (inputs at their start values) both hold the standing posture
    assert value == pytest.approx(STANDING_POSTURE["LKneePitch"], abs=1e-9)
    assert f"stepped {STEPS} steps" in done.stdout


def test_a_host_python_without_the_project_is_told_what_is_missing(host, tmp_path):
    fmu = export_controller_fmu("hold", tmp_path / "hold.fmu")
    # Only pythonfmu itself on the path: the project is not importable there.
    only = tmp_path / "only-pythonfmu"
    only.mkdir()
    import pythonfmu

    (only / "pythonfmu").symlink_to(Path(pythonfmu.__file__).parent)
    quiet = _run(host, fmu, [str(only)])
    assert quiet.returncode == 4, (quiet.stdout, quiet.stderr)
    assert "No module named 'harness'" in quiet.stderr
    assert "needs pythonfmu and nao-balance-harness installed" in quiet.stderr
    logged = _run(host, fmu, [str(only)], HOST_LOGGING="1")
    assert logged.returncode == 4
    fmi_lines = [line for line in logged.stderr.splitlines() if line.startswith("FMI log")]
    assert fmi_lines, logged.stderr
    assert "No module named 'harness'" in logged.stderr.split(fmi_lines[0], 1)[1]

"""Build the small C co-simulation FMUs of ``fmu_sources/`` (``<name>.c`` + ``<name>.xml``).

Used by the test fixtures (``c_fmus`` in conftest) and by ``benchmarks/master_overhead.py``,
so that the benchmark steps exactly the compiled FMUs the tests check. Each FMU is compiled
with the host C compiler against FMPy's FMI 2.0 headers; nothing binary is committed.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

FMU_SOURCES = Path(__file__).resolve().parent / "fmu_sources"

C_FMUS = ("stair", "feedthrough", "csource", "clag", "cgain")


def c_compiler() -> str | None:
    """The host C compiler, or None (then the C FMUs cannot be built)."""
    if sys.platform.startswith("win"):
        return None
    return shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")


def build_c_fmu(name: str, dest: Path, optimise: str = "-O2") -> Path:
    """Compile ``fmu_sources/<name>.c`` and pack it with ``<name>.xml`` as ``dest/<name>.fmu``."""
    import fmpy

    compiler = c_compiler()
    if compiler is None:
        raise RuntimeError("no C compiler to build the C test FMUs")
    headers = Path(fmpy.__file__).parent / "c-code"
    dest.mkdir(parents=True, exist_ok=True)
    library = dest / f"{name}{fmpy.sharedLibraryExtension}"
    subprocess.run(
        [compiler, "-shared", "-fPIC", optimise, f"-I{headers}", f"-I{FMU_SOURCES}",
         str(FMU_SOURCES / f"{name}.c"), "-o", str(library), "-lm"],
        check=True,
        capture_output=True,
    )  # fmt: skip
    fmu = dest / f"{name}.fmu"
    with zipfile.ZipFile(fmu, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        zf.write(FMU_SOURCES / f"{name}.xml", "modelDescription.xml")
        zf.write(library, f"binaries/{fmpy.platform}/{library.name}")
    library.unlink()
    return fmu

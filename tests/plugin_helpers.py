"""The test plug-in package ``tests/plugin_pkg``, installed for a test module by a fixture.

pip installs it into the running environment (no network, no build isolation); the fixture
uninstalls it at the module's end.
"""

from __future__ import annotations

import importlib
import os
import shutil
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

PLUGIN_SOURCE = Path(__file__).resolve().parent / "plugin_pkg"
PLUGIN_DIST = "nao-harness-test-plugins"


def _pip(*args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, PIP_DISABLE_PIP_VERSION_CHECK="1", PIP_NO_INPUT="1")
    return subprocess.run(
        [sys.executable, "-m", "pip", *args],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
    )


@pytest.fixture(scope="module")
def plugin_installed(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    # Built from a copy: an in-tree build would leave build/ and *.egg-info in the sources.
    src = tmp_path_factory.mktemp("plugin") / "plugin_pkg"
    shutil.copytree(
        PLUGIN_SOURCE, src, ignore=shutil.ignore_patterns("build", "*.egg-info", "__pycache__")
    )
    done = _pip("install", "--no-build-isolation", "--no-deps", "--no-index", "-q", str(src))
    assert done.returncode == 0, done.stderr
    importlib.invalidate_caches()
    try:
        yield PLUGIN_DIST
    finally:
        _pip("uninstall", "-y", "-q", PLUGIN_DIST)
        importlib.invalidate_caches()

"""The test plug-in package ``tests/plugin_pkg``, installed for a test module by a fixture.

pip installs it into the running environment (no network, no build isolation); the fixture
uninstalls it at the module's end. Under pytest-xdist the workers share the environment, so
the install is counted across them (a file lock in the run's shared temporary folder): the
first user installs it and the last one uninstalls it, and no worker pulls the package from
under another's running test.
"""

from __future__ import annotations

import contextlib
import fcntl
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


@contextlib.contextmanager
def _shared_count(folder: Path) -> Iterator[Path]:
    """The users' counter file, held under an exclusive lock."""
    with open(folder / "plugin.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            yield folder / "plugin.users"
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def _users(counter: Path) -> int:
    return int(counter.read_text()) if counter.is_file() else 0


@pytest.fixture(scope="module")
def plugin_installed(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    # this run's folder, which every xdist worker shares (each worker's base is below it)
    base = tmp_path_factory.getbasetemp()
    shared = base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base
    with _shared_count(shared) as counter:
        if _users(counter) == 0:
            # Built from a copy: an in-tree build would leave build/ and *.egg-info behind.
            src = tmp_path_factory.mktemp("plugin") / "plugin_pkg"
            shutil.copytree(
                PLUGIN_SOURCE,
                src,
                ignore=shutil.ignore_patterns("build", "*.egg-info", "__pycache__"),
            )
            args = ("install", "--no-build-isolation", "--no-deps", "--no-index", "-q")
            done = _pip(*args, str(src))
            assert done.returncode == 0, done.stderr
        counter.write_text(str(_users(counter) + 1))
    importlib.invalidate_caches()
    try:
        yield PLUGIN_DIST
    finally:
        with _shared_count(shared) as counter:
            left = _users(counter) - 1
            counter.write_text(str(left))
            if left == 0:
                _pip("uninstall", "-y", "-q", PLUGIN_DIST)
        importlib.invalidate_caches()

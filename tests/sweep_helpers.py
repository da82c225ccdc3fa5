"""Helpers of the sweep tests (no tests here): short grids, background runs, table reading.

Trials are short (``--duration``) and use the ``hold`` controller, whose falls are physical:
at 20° hold tips within a few seconds unless the platform moves slowly; at 8° it stands.
"""

from __future__ import annotations

import hashlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd

from harness.sweeps.store import TRIALS

TESTS = Path(__file__).resolve().parent

# Twelve trials that stand (about 0.5-1 s each on one core): long enough to be killed mid-way.
STANDING = ["--fx", "0.05:0.15:0.05", "--fy", "0.05,0.1", "--mx", "8", "--my", "8",
            "--seeds", "2", "--duration", "5"]  # fmt: skip
# Eight trials, some fall, some stand: a cheap map with both outcomes.
MIXED = ["--fx", "0,0.1", "--fy", "0.05,0.1", "--mx", "20", "--my", "20",
         "--seeds", "2", "--duration", "3"]  # fmt: skip


def harness_env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(TESTS), env.get("PYTHONPATH", "")])
    return env


def _default_sigint() -> None:
    # A test suite started in the background by a non-interactive shell inherits SIGINT
    # ignored, and Python then keeps it ignored: the CLI under test gets Ctrl-C's default.
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def start_harness(*args: str) -> subprocess.Popen:
    """The CLI in the background, in its own session (so that its whole group can be killed)."""
    return subprocess.Popen(
        [sys.executable, "-m", "harness.cli", *args],
        env=harness_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        preexec_fn=_default_sigint,
    )


def count_rows(folder: Path) -> int:
    path = folder / TRIALS
    if not path.is_file():
        return 0
    lines = path.read_text().splitlines()
    return max(0, len(lines) - 1)


def wait_for_rows(folder: Path, n: int, proc: subprocess.Popen, timeout: float = 120) -> int:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        rows = count_rows(folder)
        if rows >= n:
            return rows
        if proc.poll() is not None:
            raise AssertionError(f"the sweep ended before {n} rows: {proc.communicate()}")
        time.sleep(0.05)
    raise AssertionError(f"no {n} rows in {folder} after {timeout} s")


def kill_group(proc: subprocess.Popen) -> None:
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)


def read_trials(folder: Path) -> pd.DataFrame:
    """trials.csv without the wall time, sorted: what must not depend on the executor."""
    df = pd.read_csv(folder / TRIALS).drop(columns="wall_time_s")
    return df.sort_values("trial_id").reset_index(drop=True)


def checksums(folder: Path) -> dict[str, str]:
    """SHA-256 of every file under ``folder`` (and "dir" for each folder), by relative path:
    a refused run must leave exactly this."""
    out = {}
    for p in sorted(folder.rglob("*")):
        key = str(p.relative_to(folder))
        out[key] = hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() else "dir"
    return out


def snapshot(folder: Path) -> dict[str, tuple[bytes, int]]:
    """Every file's bytes and mtime under ``folder``: to show a refused run touched nothing."""
    return {
        str(p.relative_to(folder)): (p.read_bytes(), p.stat().st_mtime_ns)
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }

"""A full disk is one line: a sweep that logs every trial into a small tmpfs stops with one
line naming the folder and the free space, leaves no temporary file, writes how it ended
into the manifest, and resumes to the rows of an uninterrupted run once there is space."""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
from pathlib import Path

import pytest
from cli_helpers import assert_one_line_error, run_harness
from sweep_helpers import read_trials

from harness.logs.mcap_log import read_channels

# Four trials of 1 s, each with a log of about 230 kB: a 600 kB disk holds two of them.
LOGGED = ["--fx", "0,0.1", "--fy", "0.05", "--mx", "5", "--my", "5", "--seeds", "2",
          "--duration", "1", "--executor", "serial", "--quiet", "--log-trials", "all"]  # fmt: skip


def _mount(folder: Path, size: str, remount: bool = False) -> subprocess.CompletedProcess:
    options = f"remount,size={size}" if remount else f"size={size}"
    args = ["mount", "-o", options] if remount else ["mount", "-t", "tmpfs", "-o", options]
    return subprocess.run([*args, "tmpfs", str(folder)], capture_output=True, text=True)


@pytest.fixture
def small_disk(tmp_path):
    """A 600 kB tmpfs; skipped where this process may not mount one."""
    disk = tmp_path / "disk"
    disk.mkdir()
    if os.geteuid() != 0:
        pytest.skip("mounting a tmpfs needs root")
    done = _mount(disk, "600k")
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {done.stderr.strip() or done.returncode}")
    yield disk
    subprocess.run(["umount", "-l", str(disk)], check=False)


def leftovers(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*") if ".tmp" in p.name)


def test_a_full_disk_ends_in_one_line_and_the_sweep_resumes(small_disk, tmp_path):
    reference = tmp_path / "reference"
    result = run_harness("bandwidth", *LOGGED, "--out", str(reference))
    assert result.returncode == 0, result.stderr

    out = small_disk / "sweep"
    result = run_harness("bandwidth", *LOGGED, "--out", str(out))
    assert_one_line_error(result, f"{out}: no space left on the device (", " free)",
                          f"--resume {out}")  # fmt: skip
    assert leftovers(out) == []
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "disk-full"
    assert manifest["runs"][-1]["status"] == "disk-full"
    assert 1 <= manifest["runs"][-1]["trials_run"] < 4

    # Still full: the same line again, nothing left behind.
    result = run_harness("bandwidth", *LOGGED, "--resume", str(out))
    assert_one_line_error(result, f"{out}: no space left on the device")
    assert leftovers(out) == []
    assert json.loads((out / "manifest.json").read_text())["status"] == "disk-full"

    assert _mount(small_disk, "8m", remount=True).returncode == 0  # space freed
    result = run_harness("bandwidth", *LOGGED, "--resume", str(out))
    assert result.returncode == 0, result.stderr
    assert read_trials(out).equals(read_trials(reference))
    # one whole log per trial (their bytes hold the wall time of the trial, so differ)
    logs = sorted(p.name for p in (out / "logs").iterdir())
    assert logs == sorted(p.name for p in (reference / "logs").iterdir())
    for name in logs:
        assert read_channels(out / "logs" / name) == read_channels(reference / "logs" / name)
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "complete"
    assert [r["status"] for r in manifest["runs"]] == ["disk-full", "disk-full", "complete"]
    assert leftovers(out) == []


def test_a_sweep_that_cannot_start_on_a_full_disk_leaves_no_folder(small_disk):
    filler = small_disk / "filler"
    # fill the disk to its last block (unbuffered: nothing is left to write at the close)
    with open(filler, "wb", buffering=0) as f, contextlib.suppress(OSError):
        while True:
            f.write(b"\0" * 4096)
    out = small_disk / "sweep"
    result = run_harness("bandwidth", *LOGGED, "--out", str(out))
    assert_one_line_error(result, f"{out}: no space left on the device (0 B free); nothing was")
    assert not out.exists()
    filler.unlink()
    result = run_harness("bandwidth", *LOGGED[:-2], "--out", str(out))  # no logs: it fits
    assert result.returncode == 0, result.stderr

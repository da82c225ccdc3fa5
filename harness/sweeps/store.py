"""The output folder of a sweep: trials.csv row by row, the manifest, resume.

``trials.csv`` is the sweep's memory. Each finished trial is appended as one whole CSV line
(formatted by pandas, written with one ``write`` call and flushed), so that a killed run
leaves every finished trial on disk. Resuming first checks the folder against its manifest
(:mod:`harness.sweeps.tables`: a file, line or value this sweep did not write refuses the
resume with the folder unchanged), then drops a last line that a crash cut short and hands
the rows to the sweep as results already known: the sweep asks for the same trials again and
only the missing ones run. At the end the table is rewritten sorted (atomically), so that its
order does not depend on which worker finished first.

A full disk ends the sweep in order (:meth:`SweepStore.record_no_space`): the temporary files
of unfinished writes are removed, the manifest says ``disk-full``, and the folder resumes
once there is space again.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import errno
import fcntl
import io
import json
import os
import platform
import shutil
import subprocess
import sys
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any

import pandas as pd

from harness.common.errors import HarnessError, ParameterError
from harness.common.io import write_bytes_atomic, write_csv_atomic, write_json_atomic
from harness.sweeps.worker import FORMER_SAMPLE_NAMES, SAMPLE_COLUMNS, TRIAL_COLUMNS

TRIALS = "trials.csv"
SAMPLES = "cop_samples.csv"
CELLS = "cells.csv"
MANIFEST = "manifest.json"
LOGS = "logs"
LOCK = ".sweep.lock"
SORT_KEYS = ["fx_hz", "fy_hz", "mx_deg", "my_deg", "seed", "trial_id"]
VERSIONED = (
    "nao-balance-harness",
    "numpy",
    "pandas",
    "exudyn",
    "dask",
    "distributed",
    "mcap",
    "matplotlib",
    "fmpy",
)


# Floats must read back as written (they are keys and are compared across executors):
# pandas 3 parses round-trip by default and deprecates the option that pandas 2 needs.
_READ_OPTIONS: dict[str, Any] = (
    {"float_precision": "round_trip"} if int(pd.__version__.split(".")[0]) < 3 else {}
)


def now() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")


def git_commit() -> str:
    """``git rev-parse HEAD`` of the source tree this package runs from, or "unknown"."""
    source = Path(__file__).resolve().parents[2]
    try:
        done = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            cwd=source,
            capture_output=True,
            text=True,
            timeout=10,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    commit = done.stdout.strip()
    return commit if done.returncode == 0 and commit else "unknown"


def versions() -> dict[str, str]:
    out = {"python": platform.python_version(), "platform": platform.platform()}
    for name in VERSIONED:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def normalized(config: Mapping[str, Any]) -> dict[str, Any]:
    """The config as it reads back from JSON (tuples become lists), for comparisons."""
    return json.loads(json.dumps(dict(config), sort_keys=True, default=str))


def check_target(out: Path | None, resume: Path | None) -> tuple[Path, bool]:
    """The folder to write and whether it is a resume; refuses before anything is written."""
    if out is not None and resume is not None and out.resolve() != resume.resolve():
        raise ParameterError(
            "{out} {out_path!r} and {resume} {path!r} name two folders", "out", "resume",
            out_path=str(out), path=str(resume),
        )  # fmt: skip
    if resume is not None:
        if not (resume / MANIFEST).is_file():
            raise ParameterError(
                "{resume} {path!r} has no {manifest}; it is not a sweep", "resume",
                path=str(resume), manifest=MANIFEST,
            )  # fmt: skip
        return resume, True
    if out is None:
        raise ParameterError("give {out} DIR (a new folder) or {resume} DIR", "out", "resume")
    if out.exists() and not out.is_dir():
        raise ParameterError("{out} {path!r} exists and is not a folder", "out", path=str(out))
    if out.is_dir() and any(out.iterdir()):
        raise ParameterError(
            "{out} {path!r} is not empty; use {resume} {path!r} to continue that sweep or "
            "choose a new folder", "out", "resume", path=str(out),
        )  # fmt: skip
    return out, False


def read_manifest(root: Path) -> dict[str, Any]:
    """The manifest of ``root``, refused unless it is a JSON object of a sweep's fields."""
    path = root / MANIFEST
    try:
        manifest = json.loads(path.read_text())
    except (OSError, ValueError) as exc:  # UnicodeDecodeError is a ValueError
        reason = " ".join(str(exc).split())
        raise HarnessError(f"{path}: cannot read the manifest ({reason})") from None
    shapes = {"command": (str, "string"), "config": (dict, "object"), "seeds": (list, "array"),
              "runs": (list, "array")}  # fmt: skip
    if not isinstance(manifest, dict):
        raise HarnessError(f"{path}: not a sweep's manifest (a JSON object)")
    for key, (kind, name) in shapes.items():
        if not isinstance(manifest.get(key), kind):
            raise HarnessError(
                f"{path}: {key!r} is missing or not a JSON {name}; not a sweep's manifest"
            )
    if not all(isinstance(run, dict) for run in manifest["runs"]):
        raise HarnessError(f"{path}: 'runs' holds something other than objects")
    return manifest


def check_resumable(root: Path, command: str, config: Mapping[str, Any]) -> dict[str, Any]:
    """The manifest of ``root`` if it was written by this very command and config."""
    manifest = read_manifest(root)
    if manifest.get("command") != command:
        raise ParameterError(
            "{resume} {path!r} holds a {old!r} sweep, not {new!r}", "resume",
            path=str(root), old=manifest.get("command"), new=command,
        )  # fmt: skip
    old = manifest.get("config", {})
    new = normalized(config)
    for key in sorted(set(old) | set(new)):
        if old.get(key) != new.get(key):
            raise ParameterError(
                "{resume} {path!r} was run with {key} = {old!r}, this command has {new!r}; "
                "repeat the original options", "resume",
                path=str(root), key=key, old=old.get(key), new=new.get(key),
            )  # fmt: skip
    return manifest


def check_resume(root: Path, command: str, config: Mapping[str, Any]) -> dict[str, Any]:
    """The manifest of ``root`` once the folder has been checked for a resume of this
    command and config: the manifest, trials.csv and cop_samples.csv (reads only)."""
    from harness.sweeps.tables import check_samples, check_trials

    manifest = check_resumable(root, command, config)
    for name, folder in ((TRIALS, False), (SAMPLES, False), (LOCK, False), (LOGS, True)):
        path = root / name
        if path.exists() and path.is_dir() != folder:
            kind = "a folder" if folder else "a file"
            raise HarnessError(f"{path} is not {kind}; not a sweep's folder (resume refused)")
    trials = check_trials(root / TRIALS, manifest)
    if (root / SAMPLES).is_file():
        check_samples(root / SAMPLES, set(trials.raw["trial_id"]))
    return manifest


def no_space(exc: BaseException) -> bool:
    """Whether ``exc`` says the disk (or the user's quota) is full."""
    return isinstance(exc, OSError) and exc.errno in (errno.ENOSPC, errno.EDQUOT)


def temporary_files(root: Path) -> list[Path]:
    """Files of unfinished writes in a sweep's folder: the atomic writes' ``.NAME.*.tmp``
    (:mod:`harness.common.io`) and ``.NAME.tmp.png`` (:mod:`harness.common.figures`)."""
    found = []
    for folder in (root, root / LOGS):
        if folder.is_dir():
            found += [
                p
                for p in folder.iterdir()
                if p.name.startswith(".") and (p.name.endswith(".tmp") or ".tmp." in p.name)
            ]
    return sorted(found)


def free_space(path: Path) -> str:
    """The space left where ``path`` is, in words (``12.5 MiB``)."""
    try:
        free = float(shutil.disk_usage(path).free)
    except OSError:
        return "unknown"
    for unit in ("B", "KiB", "MiB", "GiB"):
        if free < 1024 or unit == "GiB":
            return f"{free:.0f} {unit}" if unit == "B" else f"{free:.1f} {unit}"
        free /= 1024
    return f"{free:.1f} GiB"  # pragma: no cover - the loop returns


def no_space_error(root: Path, store: SweepStore | None, resuming: bool) -> HarnessError:
    """The one line of a sweep stopped by a full disk: the folder, the space, what to do
    (``store`` None: the folder could not even be opened)."""
    free = free_space(root if root.exists() else root.parent)
    if store is None and not resuming:  # nothing was kept (SweepStore.create cleans up)
        return ParameterError(
            "{path}: no space left on the device ({free} free); nothing was written; free "
            "some space and run the command again", path=str(root), free=free,
        )  # fmt: skip
    n = len(store.known) if store is not None else None
    recorded = "its trials" if n is None else f"{n} trial" + ("" if n == 1 else "s")
    return ParameterError(
        "{path}: no space left on the device ({free} free); the sweep stopped with {recorded} "
        "recorded, its temporary files removed; free some space and continue it with "
        "{resume} {path}", "resume", path=str(root), free=free, recorded=recorded,
    )  # fmt: skip


def _overwrite(path: Path, text: str) -> None:
    """Write ``text`` over ``path`` in place: on a full disk the file's own blocks are all the
    space there is (not atomic, so only when an atomic write cannot be made)."""
    with open(path, "r+") as f:
        f.write(text)
        f.truncate()


def _repair_tail(path: Path) -> None:
    """Cut a last line that a crash left without its newline (a row is whole or absent)."""
    if not path.is_file():
        return
    with open(path, "rb+") as f:
        f.seek(0, os.SEEK_END)
        size = f.tell()
        if size == 0:
            return
        f.seek(size - 1)
        if f.read(1) == b"\n":
            return
        f.seek(0)
        data = f.read()
        f.truncate(data.rfind(b"\n") + 1)


def _read_table(
    path: Path, columns: Iterable[str], former_names: Mapping[str, str] | None = None
) -> pd.DataFrame:
    columns = list(columns)
    if not path.is_file() or path.stat().st_size == 0:
        return pd.DataFrame(columns=columns)
    df = pd.read_csv(path, **_READ_OPTIONS)
    if former_names:
        df = df.rename(columns=former_names)
    missing = [c for c in columns if c not in df.columns]
    if missing:
        raise HarnessError(f"{path}: columns {missing} are missing; not a table of this sweep")
    return df[columns]


def _header(path: Path) -> list[str]:
    with open(path, newline="") as f:
        return f.readline().rstrip("\r\n").split(",")


def _csv_lines(rows: Iterable[Mapping[str, Any]], columns: tuple[str, ...]) -> str:
    buffer = io.StringIO()
    pd.DataFrame(list(rows), columns=list(columns)).to_csv(buffer, header=False, index=False)
    return buffer.getvalue()


@dataclass
class SweepStore:
    """One sweep's folder. Use :meth:`create` or :meth:`resume`, then as a context manager."""

    root: Path
    manifest: dict[str, Any]
    known: dict[str, dict[str, Any]] = field(default_factory=dict)
    _trials: Any = None
    _samples: Any = None
    _lock: Any = None
    _run_started: bool = False  # this invocation's run is the manifest's last

    # ---- opening ---------------------------------------------------------------------------
    @classmethod
    def create(
        cls, root: Path, command: str, config: Mapping[str, Any], seeds: list[int], argv: str
    ) -> SweepStore:
        made = not root.exists()
        root.mkdir(parents=True, exist_ok=True)
        manifest = {
            "command": command,
            "argv": argv,
            "config": normalized(config),
            "seeds": list(seeds),
            "versions": versions(),
            "git_commit": git_commit(),
            "start_time": now(),
            "end_time": None,
            "status": "running",
            "runs": [],
        }
        store = cls(root, manifest)
        try:
            store._open()
        except OSError:  # a full disk, say: leave no half-made folder that --out would refuse
            store.close()
            for path in [root / LOCK, root / TRIALS, *temporary_files(root)]:
                with contextlib.suppress(OSError):
                    path.unlink(missing_ok=True)
            if made:
                with contextlib.suppress(OSError):
                    root.rmdir()
            raise
        return store

    @classmethod
    def resume(cls, root: Path, command: str, config: Mapping[str, Any]) -> SweepStore:
        manifest = check_resume(root, command, config)  # before the first byte is changed
        store = cls(root, manifest)
        store._open()
        return store

    def _open(self) -> None:
        self._lock = open(self.root / LOCK, "w")  # noqa: SIM115 - held for the store's life
        try:
            fcntl.flock(self._lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            self._lock.close()
            raise HarnessError(f"{str(self.root)!r} is being written by another sweep") from None
        for tmp in temporary_files(self.root):  # left by a run that was killed or ran out of space
            tmp.unlink(missing_ok=True)
        trials, samples = self.root / TRIALS, self.root / SAMPLES
        _repair_tail(trials)
        _repair_tail(samples)
        df = _read_table(trials, TRIAL_COLUMNS).drop_duplicates("trial_id", keep="first")
        self.known = {str(r["trial_id"]): r for r in df.to_dict("records")}
        if samples.is_file():
            # Samples are written before their trial's row: drop those of unrecorded trials.
            s = _read_table(samples, SAMPLE_COLUMNS, FORMER_SAMPLE_NAMES)
            keep = s[s["trial_id"].astype(str).isin(self.known)]
            keep = keep.drop_duplicates(["trial_id", "sample"], keep="first")
            if len(keep) != len(s) or _header(samples) != list(SAMPLE_COLUMNS):
                write_csv_atomic(keep, samples)  # new rows are appended under today's names
        self._trials = self._append_handle(trials, TRIAL_COLUMNS)
        runs = self.manifest.get("runs", [])
        if runs and runs[-1].get("status") is None:
            # The lock is ours, so the run that left this open is gone: killed or crashed.
            runs[-1]["status"] = "killed"
        self.manifest["status"] = "running"
        self.manifest["end_time"] = None
        self.save_manifest()

    @staticmethod
    def _append_handle(path: Path, columns: tuple[str, ...]) -> Any:
        new = not path.is_file() or path.stat().st_size == 0
        f = open(path, "a", newline="")  # noqa: SIM115 - closed in close()
        if new:
            f.write(",".join(columns) + "\n")
            f.flush()
        return f

    # ---- writing ---------------------------------------------------------------------------
    def append(self, row: Mapping[str, Any], samples: Sequence[Mapping[str, Any]] = ()) -> None:
        """Record one finished trial: its samples first, then its row (one whole line)."""
        if samples:
            if self._samples is None:
                self._samples = self._append_handle(self.root / SAMPLES, SAMPLE_COLUMNS)
            self._samples.write(_csv_lines(samples, SAMPLE_COLUMNS))
            self._samples.flush()
        self._trials.write(_csv_lines([row], TRIAL_COLUMNS))
        self._trials.flush()
        self.known[str(row["trial_id"])] = dict(row)

    def write_log(self, trial_id: str, data: bytes) -> Path:
        # Whole or absent: a write cut short (a full disk) leaves no temporary file behind.
        return write_bytes_atomic(data, self.root / LOGS / f"{trial_id}.mcap")

    def save_manifest(self, in_place: bool = False) -> None:
        """Write the manifest atomically; ``in_place``: over the old one if the disk is too
        full for a new file."""
        try:
            write_json_atomic(self.manifest, self.root / MANIFEST)
        except OSError as exc:
            if not (in_place and no_space(exc) and (self.root / MANIFEST).is_file()):
                raise
            text = json.dumps(self.manifest, indent=2, sort_keys=True, default=str) + "\n"
            _overwrite(self.root / MANIFEST, text)

    def start_run(self, info: Mapping[str, Any]) -> None:
        self.manifest["runs"].append({"start_time": now(), **info})
        self._run_started = True
        self.save_manifest()

    def end_run(
        self, status: str, info: Mapping[str, Any] | None = None, in_place: bool = False
    ) -> None:
        run = self.manifest["runs"][-1] if self._run_started else {}
        run.update({"end_time": now(), "status": status, **(info or {})})
        self.manifest["status"] = status
        self.manifest["end_time"] = run["end_time"]
        self.manifest["trials"] = len(self.known)
        self.save_manifest(in_place)

    def record_no_space(self, info: Mapping[str, Any]) -> None:
        """The disk is full: stop writing, remove what was half-written, and say so in the
        manifest (written over the old one if need be). Never raises: the caller reports."""
        self._close_files()  # their buffers may still reach the disk once space is freed
        for tmp in temporary_files(self.root):
            with contextlib.suppress(OSError):
                tmp.unlink()
        with contextlib.suppress(OSError):
            self.end_run("disk-full", {**info, "error": "no space left on the device"}, True)

    # ---- reading ---------------------------------------------------------------------------
    def trials(self) -> pd.DataFrame:
        """Every recorded trial, one row per id, sorted."""
        df = _read_table(self.root / TRIALS, TRIAL_COLUMNS).drop_duplicates("trial_id")
        return df.sort_values(SORT_KEYS, kind="stable").reset_index(drop=True)

    def samples(self) -> pd.DataFrame:
        df = _read_table(self.root / SAMPLES, SAMPLE_COLUMNS, FORMER_SAMPLE_NAMES)
        df = df.drop_duplicates(["trial_id", "sample"])
        return df.sort_values([*SORT_KEYS[:-1], "sample"], kind="stable").reset_index(drop=True)

    def finalize_tables(self) -> pd.DataFrame:
        """Rewrite trials.csv (and cop_samples.csv) sorted; returns the trials."""
        self._close_files()
        trials = self.trials()
        write_csv_atomic(trials, self.root / TRIALS)
        if (self.root / SAMPLES).is_file():
            write_csv_atomic(self.samples(), self.root / SAMPLES)
        self._trials = self._append_handle(self.root / TRIALS, TRIAL_COLUMNS)
        return trials

    def _close_files(self) -> None:
        for name in ("_trials", "_samples"):
            f = getattr(self, name)
            if f is not None:
                with contextlib.suppress(OSError):
                    f.close()
                setattr(self, name, None)

    def close(self) -> None:
        self._close_files()
        if self._lock is not None:
            self._lock.close()
            self._lock = None

    def __enter__(self) -> SweepStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def argv_text() -> str:
    return " ".join(["harness", *sys.argv[1:]])

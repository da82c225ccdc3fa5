"""Checking where a command will write before it runs, so that a long run is never lost to a
folder it cannot write, and a file already on disk is never replaced unasked."""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterable
from pathlib import Path

import click

from harness.common.errors import HarnessError


def _nearest_existing(path: Path) -> Path:
    """The path itself or its nearest parent that exists, as the user wrote it (relative
    paths stay relative in messages)."""
    for p in (path, *path.parents):
        if p.exists():
            return p
    return Path(".")


def check_writable(path: Path, option: str = "--out") -> None:
    """Refuse ``path`` (a folder or a file, existing or to be created) unless files can be
    created there: in the folder itself if it exists, else in its nearest existing parent.

    The check creates and removes a probe file rather than asking ``os.access``: that is the
    only test that also holds for read-only mounts, ACLs and the superuser.
    """
    if str(path) == "":
        raise HarnessError(f"{option} is empty; give a path")
    target = Path(path)
    folder = target if target.is_dir() else _nearest_existing(target.parent)
    if not folder.is_dir():
        raise HarnessError(f"{option} {str(path)!r}: {str(folder)!r} is not a folder")
    try:
        fd, probe = tempfile.mkstemp(dir=folder, prefix=".harness-probe-")
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise HarnessError(
            f"{option} {str(path)!r} cannot be written ({folder}: {reason})"
        ) from None
    os.close(fd)
    with contextlib.suppress(OSError):
        os.unlink(probe)


def check_new_file(path: Path, option: str, force: bool, suffixes: Iterable[str] = ()) -> None:
    """``path`` is a file this command will write: not a folder, not there yet (unless
    ``force``), with one of ``suffixes`` (if any), in a place that can be written."""
    if str(path) == "":
        raise HarnessError(f"{option} is empty; give a file name")
    allowed = tuple(s.lower() for s in suffixes)
    if allowed and path.suffix.lower() not in allowed:
        raise HarnessError(f"{option} {str(path)!r} must end in {' or '.join(allowed)}")
    if path.is_dir():
        raise HarnessError(f"{option} {str(path)!r} is a folder; give a file name")
    if path.exists() and not force:
        raise HarnessError(f"{option} {str(path)!r} exists; give --force to replace it")
    check_writable(path, option)


def check_output_folder(path: Path, option: str, force: bool, names: Iterable[str]) -> None:
    """``path`` is a folder this command writes ``names`` into: not a file, none of those
    files there yet (unless ``force``), in a place that can be written."""
    if str(path) == "":
        raise HarnessError(f"{option} is empty; give a folder")
    if path.exists() and not path.is_dir():
        raise HarnessError(f"{option} {str(path)!r} exists and is not a folder")
    present = [name for name in names if (path / name).exists()]
    if present and not force:
        raise HarnessError(
            f"{option} {str(path)!r} already holds {', '.join(present)}; give --force to "
            "replace them or choose a new folder"
        )
    check_writable(path, option)


class OutPath(click.Path):
    """A path option that refuses an empty value: ``Path("")`` would be the current folder,
    and ``--out=`` would silently write there."""

    def convert(self, value, param, ctx):
        if isinstance(value, str) and not value.strip():
            self.fail("is empty; give a path", param, ctx)
        return super().convert(value, param, ctx)

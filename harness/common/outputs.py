"""Checking where a command will write before it runs, so that a long run is never lost to a
folder it cannot write, and a file already on disk is never replaced unasked."""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterable
from pathlib import Path

from harness.common.errors import ParameterError


def _nearest_existing(path: Path) -> Path:
    """The path itself or its nearest parent that exists, as the user wrote it (relative
    paths stay relative in messages)."""
    for p in (path, *path.parents):
        if p.exists():
            return p
    return Path(".")


def check_writable(path: Path, parameter: str = "out") -> None:
    """Refuse ``path`` (a folder or a file, existing or to be created) unless files can be
    created there: in the folder itself if it exists, else in its nearest existing parent.

    The check creates and removes a probe file rather than asking ``os.access``: that is the
    only test that also holds for read-only mounts, ACLs and the superuser.
    """
    if str(path) == "":
        raise _error("{%s} is empty; give a path", parameter)
    target = Path(path)
    folder = target if target.is_dir() else _nearest_existing(target.parent)
    if not folder.is_dir():
        raise _error(
            "{%s} {path!r}: {folder!r} is not a folder", parameter, path, folder=str(folder)
        )
    try:
        fd, probe = tempfile.mkstemp(dir=folder, prefix=".harness-probe-")
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise _error(
            "{%s} {path!r} cannot be written ({folder}: {reason})", parameter, path,
            folder=str(folder), reason=reason,
        ) from None  # fmt: skip
    os.close(fd)
    with contextlib.suppress(OSError):
        os.unlink(probe)


def check_new_file(
    path: Path,
    parameter: str,
    force: bool,
    suffixes: Iterable[str] = (),
    force_parameter: str = "force",
) -> None:
    """``path`` (the argument ``parameter``) is a file this command will write: not a folder,
    not there yet (unless ``force``), with one of ``suffixes`` (if any), in a place that can
    be written."""
    if str(path) == "":
        raise _error("{%s} is empty; give a file name", parameter)
    allowed = tuple(s.lower() for s in suffixes)
    if allowed and path.suffix.lower() not in allowed:
        raise _error("{%s} {path!r} must end in {allowed}", parameter, path,
                     allowed=" or ".join(allowed))  # fmt: skip
    if path.is_dir():
        raise _error("{%s} {path!r} is a folder; give a file name", parameter, path)
    if path.exists() and not force:
        raise _error("{%s} {path!r} exists; give {%s} to replace it", (parameter, force_parameter),
                     path)  # fmt: skip
    check_writable(path, parameter)


def check_output_folder(path: Path, parameter: str, force: bool, names: Iterable[str]) -> None:
    """``path`` (the argument ``parameter``) is a folder this command writes ``names`` into:
    not a file, none of those files there yet (unless ``force``), in a place that can be
    written."""
    if str(path) == "":
        raise _error("{%s} is empty; give a folder", parameter)
    if path.exists() and not path.is_dir():
        raise _error("{%s} {path!r} exists and is not a folder", parameter, path)
    present = [name for name in names if (path / name).exists()]
    if present and not force:
        raise _error(
            "{%s} {path!r} already holds {present}; give {%s} to replace them or choose a new "
            "folder", (parameter, "force"), path, present=", ".join(present),
        )  # fmt: skip
    check_writable(path, parameter)


def _error(
    template: str, parameters: str | tuple[str, ...], path: Path | None = None, **values: str
) -> ParameterError:
    """A :class:`ParameterError` naming ``parameters`` (``%s`` in ``template``, in order)."""
    names = (parameters,) if isinstance(parameters, str) else parameters
    if path is not None:
        values["path"] = str(path)
    return ParameterError(template % names, *names, **values)

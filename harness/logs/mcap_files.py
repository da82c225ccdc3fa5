"""Reading an MCAP file a user names: a file that is not a whole MCAP log is one sentence.

The ``mcap`` reader reports a cut or damaged file in its own terms (``FOOTER record has
length ... that exceeds limit``, ``unknown (opcode 0) record``, a ``struct.error``), and the
protobuf and zstd decoders under it raise their own exceptions. A log is cut by an
interrupted copy or a full disk (the harness itself writes logs whole, through a temporary
file), so the reader is told apart from the file first: an MCAP file begins and ends with the
same eight magic bytes, and a file whose end is not those bytes stops inside a record. What
goes wrong after that check is damage inside the file, reported as such.
"""

from __future__ import annotations

import contextlib
import struct
from collections.abc import Iterator
from pathlib import Path

from harness.common.errors import HarnessError

MAGIC = b"\x89MCAP0\r\n"  # the MCAP specification's magic, at both ends of every file
REWRITE = "write it again with harness evaluate --log or a sweep's --log-trials"


def _errors() -> tuple[type[BaseException], ...]:
    """What the reader and its decoders raise on bytes that are not what they announce."""
    from google.protobuf.message import DecodeError
    from mcap.exceptions import McapError

    # Each seen when bytes of a real trial log were cut or overwritten at random.
    found: list[type[BaseException]] = [
        McapError,  # bad lengths, CRC mismatches, a missing end of file
        DecodeError,  # a protobuf message
        struct.error,  # a record shorter than its fields
        ValueError,  # JSON and UTF-8
        TypeError,  # a schema record that is not a FileDescriptorSet
    ]
    with contextlib.suppress(ImportError):
        import zstandard

        found.append(zstandard.ZstdError)
    return tuple(found)


def check_mcap_file(path: Path) -> None:
    """Refuse ``path`` unless it is a file that begins and ends with MCAP's magic bytes."""
    name = repr(str(path))
    if not path.is_file():
        raise HarnessError(f"{name} is not a file")
    try:
        size = path.stat().st_size
        with open(path, "rb") as f:
            head = f.read(len(MAGIC))
            if size >= 2 * len(MAGIC):
                f.seek(-len(MAGIC), 2)
                tail = f.read(len(MAGIC))
            else:
                tail = b""
    except OSError as exc:
        raise HarnessError(
            f"{name} cannot be read ({exc.strerror or type(exc).__name__})"
        ) from None
    if size == 0:
        raise HarnessError(f"{name} is empty; {REWRITE}")
    if not MAGIC.startswith(head):  # a file shorter than the magic may still be a cut log
        raise HarnessError(
            f"{name} is not an MCAP file (it does not begin with MCAP's magic bytes); give a "
            "trial log written by harness evaluate --log or a sweep's --log-trials"
        )
    if tail != MAGIC:
        raise HarnessError(f"{name} is truncated or damaged (it ends inside a record); {REWRITE}")


@contextlib.contextmanager
def reading_mcap(path: Path) -> Iterator[None]:
    """Check ``path`` (:func:`check_mcap_file`), then turn what the reader raises inside the
    block into one sentence: the file is damaged."""
    check_mcap_file(path)
    errors = _errors()
    try:
        yield
    except HarnessError:
        raise
    except OSError as exc:
        raise HarnessError(
            f"{str(path)!r} cannot be read ({exc.strerror or type(exc).__name__})"
        ) from None
    except errors:
        raise HarnessError(
            f"{str(path)!r} is damaged (a record in it cannot be read); {REWRITE}"
        ) from None

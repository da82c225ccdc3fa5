"""A trial log that is cut short or damaged is refused in a sentence about the file (one line,
exit status 2, nothing written), by `harness replay` and by the library's readers alike; the
MCAP reader's own words (record opcodes, lengths, ``struct.error``) never reach the user."""

from __future__ import annotations

import pytest
from cli_helpers import assert_one_line_error, run_harness

from harness.common.errors import HarnessError
from harness.logs.mcap_files import MAGIC
from harness.logs.mcap_log import read_channels
from harness.logs.replay import read_log

TRUNCATED = "is truncated or damaged (it ends inside a record)"
DAMAGED = "is damaged (a record in it cannot be read)"
# Fragments of the MCAP reader's messages, which say nothing to a user.
READER_WORDS = ("opcode", "record has length", "exceeds limit", "unpack", "magic:", "Errno")


@pytest.fixture(scope="module")
def log(tmp_path_factory):
    """The bytes of a real, small trial log (`harness evaluate --log`, 0.3 s of `hold`)."""
    root = tmp_path_factory.mktemp("log")
    path = root / "trial.mcap"
    result = run_harness(
        "evaluate", "--duration", "0.3", "--no-plot", "--out", str(root / "run"), "--log",
        str(path),
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    data = path.read_bytes()
    assert data.startswith(MAGIC) and data.endswith(MAGIC)
    return data


def _cuts(data: bytes) -> dict[str, bytes]:
    return {
        "the last byte missing": data[:-1],
        "the footer missing": data[:-40],
        "half": data[: len(data) // 2],
        "the header only": data[:40],
        "part of the magic": data[:3],
    }


def _damaged(data: bytes) -> bytes:
    """The log with 64 bytes in the middle of its data overwritten (its ends intact)."""
    middle = len(data) // 2
    return data[:middle] + bytes(range(64)) + data[middle + 64 :]


def _refused(result, *fragments: str) -> None:
    assert_one_line_error(result, *fragments)
    for words in READER_WORDS:
        assert words not in result.stderr, result.stderr


@pytest.mark.parametrize("cut", ["the last byte missing", "half", "part of the magic"])
def test_replay_refuses_a_truncated_log_in_one_sentence(log, tmp_path, cut):
    path = tmp_path / "trial.mcap"
    path.write_bytes(_cuts(log)[cut])
    gif = tmp_path / "trial.gif"
    _refused(run_harness("replay", str(path), "--out", str(gif)), "trial.mcap", TRUNCATED)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["trial.mcap"]  # nothing written


def test_replay_refuses_a_damaged_log_and_keeps_an_existing_gif(log, tmp_path):
    path = tmp_path / "trial.mcap"
    path.write_bytes(_damaged(log))
    gif = tmp_path / "trial.gif"
    gif.write_bytes(b"an earlier replay")
    _refused(run_harness("replay", str(path), "--out", str(gif)), "trial.mcap", DAMAGED)
    assert gif.read_bytes() == b"an earlier replay"


def test_replay_refuses_an_empty_file_and_one_that_is_no_mcap(tmp_path):
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    _refused(run_harness("replay", str(empty), "--out", str(tmp_path / "a.gif")), "is empty")
    other = tmp_path / "notes.mcap"
    other.write_text("not a log\n" * 20)
    _refused(
        run_harness("replay", str(other), "--out", str(tmp_path / "b.gif")),
        "notes.mcap", "is not an MCAP file",
    )  # fmt: skip


def test_the_library_readers_raise_one_harness_error_for_every_cut(log, tmp_path):
    path = tmp_path / "trial.mcap"
    cases = [*((TRUNCATED, data) for data in _cuts(log).values()), (DAMAGED, _damaged(log))]
    for fragment, data in cases:
        path.write_bytes(data)
        for reader in (read_log, read_channels):
            with pytest.raises(HarnessError) as caught:
                reader(path)
            message = str(caught.value)
            assert fragment in message and "\n" not in message, (reader.__name__, message)
    path.write_bytes(log)  # and the whole log still reads
    assert len(read_log(path).times_ns) == len(read_channels(path)["/cop"]) > 0

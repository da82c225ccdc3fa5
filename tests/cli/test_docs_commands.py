"""Every command of the documentation's ``bash`` blocks (README.md, docs/*.md) runs as written.

Commands are taken from the fenced ``bash`` blocks (commands quoted inline in the prose are
not extracted) and fall in three groups:

* runnable: run in order, in a scratch folder laid out like the repository (``examples/``
  copied, ``tests/`` linked, ``docs/img/`` empty, so that nothing of the checkout is
  overwritten), each expected to exit 0; then all of them again in the same folder, as a
  user who repeats them, and again each must exit 0, and neither pass may change a file of
  the repository's own (``examples/`` as copied, ``docs/``). ``harness evaluate`` gets
  ``--duration 1`` where it gives no duration: the only change made to a command, to keep
  the test short. (The README's Python API blocks run twice in ``tests/test_python_api.py``.)
* synopses (a placeholder such as ``DIR`` or ``FILE``, ``[optional]`` parts, ``a | b``
  alternatives, ``...``): every command they name must exist and take every option they show.
* expensive: the commands of :data:`EXPENSIVE`, by their exact text, with the reason. They
  must still appear in the documentation, so the list cannot go stale, and they are checked
  like synopses.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import click
import pytest

from harness.cli.main import cli

ROOT = Path(__file__).resolve().parents[2]
DOCUMENTS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]

# Exact command text -> why it is not run here (each takes minutes to hours on 2 cores).
EXPENSIVE: dict[str, str] = {
    "python3 -m venv .venv && .venv/bin/pip install -e '.[test]' && .venv/bin/harness "
    "reproduce fig8": "a fresh install and the 200-trial main job",
    "python3 -m venv .venv && .venv/bin/pip install -e '.[test]' && .venv/bin/python -m "
    "pytest": "the whole test suite",
    "harness bandwidth --controller ankle-pd --fx 0:0.27:0.03 --fy 0:0.27:0.03 --mx 20 --my 20 "
    "--seeds 3 --out results/readme/bandwidth-ankle-pd": "300 trials",
    "harness magnitude --controller ankle-pd --axis pitch --fx 0:0.27:0.09 --fy 0:0.27:0.09 "
    "--other-deg 20 --tol-deg 1 --seeds 2 --out results/readme/magnitude-pitch-ankle-pd": (
        "a bisection over 16 cells"
    ),
    "harness reproduce fig4b": "15 training runs",
    "harness reproduce fig5": "15 training runs",
    "harness reproduce fig6": "the pretrained hgp-dqn over a frequency scan",
    "harness reproduce fig7": "the pretrained hgp-dqn over a frequency scan",
    "harness reproduce fig8": "200 trials",
    "harness reproduce fig9": "about 180 trials",
    "harness reproduce table1": "80 trials",
    "harness reproduce fig8 --controller ankle-pd --out results/reproduce/fig8-ankle-pd": (
        "200 trials"
    ),
    "harness reproduce fig8 --scale paper --out results/fig8-paper": "7840 trials",
    "harness reproduce table1 --controllers hgp-dqn,hgp,dqn,ankle-pd --seeds 20": "80 trials",
}
SYNOPSIS = re.compile(r"\b(DIR|FILE|SYSTEM|NAME)\b|\[|\s\|\s|\.\.\.")
SHORT_EVALUATE = ["--duration", "1"]
PASSES = 2  # every command twice in the same folder: documented commands are safe to repeat


def _commands(path: Path) -> list[str]:
    """The commands of the ``bash`` blocks of ``path``, comments stripped, in order."""
    out: list[str] = []
    text = path.read_text(encoding="utf-8")
    for block in re.findall(r"^```bash\n(.*?)^```", text, flags=re.S | re.M):
        joined = block.replace("\\\n", " ")
        for line in joined.splitlines():
            line = re.sub(r"\s+#\s.*$", "", line).strip()
            if line and not line.startswith("#"):
                out.append(" ".join(line.split()))
    return out


def all_commands() -> list[tuple[str, str]]:
    return [(p.relative_to(ROOT).as_posix(), c) for p in DOCUMENTS for c in _commands(p)]


def _resolve(words: list[str]) -> click.Command:
    command: click.Command = cli
    ctx = click.Context(cli, info_name="harness")
    for word in words:
        assert isinstance(command, click.Group), (words, word)
        sub = command.get_command(ctx, word)
        assert sub is not None, f"harness {' '.join(words)}: no command {word!r}"
        command = sub
    return command


def check_synopsis(command: str) -> None:
    """Every command named by ``command`` exists and takes every option shown."""
    if not command.startswith("harness "):
        return  # an install line: nothing of ours to resolve
    words: list[str] = []
    alternatives: list[str] = []
    tokens = command.split()[1:]
    pending = False
    for token in tokens:
        if token == "|":
            pending = True
        elif re.fullmatch(r"[a-z][a-z0-9-]*", token):
            (alternatives if pending else words).append(token)
            pending = False
        else:
            break
    options = set(re.findall(r"(?<![\w-])--[a-z][a-z0-9-]*", command))
    for path in [words, *([*words[:-1], alt] for alt in alternatives)]:
        resolved = _resolve(path)
        known = {opt for p in resolved.params for opt in (*p.opts, *p.secondary_opts)}
        if isinstance(resolved, click.Group):
            continue  # the options belong to its subcommands
        missing = sorted(options - known)
        assert not missing, f"{command!r}: harness {' '.join(path)} has no {missing}"


def test_every_command_is_runnable_a_synopsis_or_listed_as_expensive():
    commands = [c for _, c in all_commands()]
    assert commands, "no bash blocks found"
    stale = sorted(set(EXPENSIVE) - set(commands))
    assert not stale, f"EXPENSIVE lists commands the documentation no longer has: {stale}"
    for command in commands:
        if command in EXPENSIVE or SYNOPSIS.search(command):
            check_synopsis(command)


@pytest.fixture(scope="module")
def scratch(tmp_path_factory) -> Path:
    """A folder laid out like the repository, in which the documented commands run."""
    root = tmp_path_factory.mktemp("docs-commands")
    shutil.copytree(ROOT / "examples", root / "examples", ignore=shutil.ignore_patterns("fmus"))
    (root / "tests").symlink_to(ROOT / "tests")
    (root / "docs" / "img").mkdir(parents=True)
    return root


def _environment() -> dict[str, str]:
    env = dict(os.environ)
    # The commands name `harness`, `pythonfmu` and `python` as a user with the venv active.
    env["PATH"] = os.pathsep.join([str(Path(sys.executable).parent), env.get("PATH", "")])
    return env


def _runnable() -> list[tuple[str, str]]:
    return [
        (where, c) for where, c in all_commands() if c not in EXPENSIVE and not SYNOPSIS.search(c)
    ]


def _checkout_files(root: Path) -> dict[str, bytes]:
    """The scratch folder's copy of the repository's own files, by path: what no documented
    command may replace (``examples/fmus/`` is built by the commands, and git-ignored)."""
    files = {}
    for top in ("examples", "docs"):
        for path in sorted((root / top).rglob("*")):
            relative = path.relative_to(root)
            if path.is_file() and relative.parts[:2] != ("examples", "fmus"):
                files[relative.as_posix()] = path.read_bytes()
    return files


def test_the_runnable_commands_run_as_written_twice(scratch):
    runnable = _runnable()
    assert any("examples/lag.toml" in c for _, c in runnable), runnable
    env = _environment()
    before = _checkout_files(scratch)
    for attempt in range(1, PASSES + 1):
        for where, command in runnable:
            args = command
            if command.startswith("harness evaluate") and "--duration" not in command:
                args = f"{command} {' '.join(SHORT_EVALUATE)}"
            done = subprocess.run(
                args, shell=True, cwd=scratch, env=env, capture_output=True, text=True,
                timeout=300,
            )  # fmt: skip
            assert done.returncode == 0, (attempt, where, command, done.stdout, done.stderr)
            assert "Traceback" not in done.stderr, (attempt, where, command, done.stderr)
        assert _checkout_files(scratch) == before, f"pass {attempt} changed the repository's files"


def test_the_readme_system_file_is_the_example_file():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    start = text.index("`examples/lag.toml`:\n\n```toml\n") + len(
        "`examples/lag.toml`:\n\n```toml\n"
    )
    block = text[start : text.index("```", start)]
    assert block in (ROOT / "examples" / "lag.toml").read_text(encoding="utf-8")

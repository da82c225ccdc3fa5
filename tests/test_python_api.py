"""The README's "Python API": every ``python`` block of that section runs as written, and the
package root exports its verbs without importing them up front.

The blocks run in order, each in a fresh interpreter, in a scratch folder laid out like the
repository (``examples/`` copied), so that what they write stays out of the checkout; each
runs twice there, since a user may paste a block again.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SECTION = "## Python API"


def api_blocks() -> list[str]:
    """The fenced ``python`` blocks of the README's Python API section, in order."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    start = text.index(f"\n{SECTION}\n")
    end = text.find("\n## ", start + len(SECTION) + 2)
    section = text[start : end if end != -1 else len(text)]
    return re.findall(r"^```python\n(.*?)^```", section, flags=re.S | re.M)


def _environment() -> dict[str, str]:
    env = dict(os.environ)
    # The checkout first, as for a user who installed it (editable) and runs from its root.
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), *filter(None, [env.get("PYTHONPATH")])])
    return env


@pytest.fixture(scope="module")
def scratch(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("python-api")
    shutil.copytree(ROOT / "examples", root / "examples", ignore=shutil.ignore_patterns("fmus"))
    return root


def test_the_section_has_the_four_examples():
    blocks = api_blocks()
    assert len(blocks) >= 4, blocks
    joined = "\n".join(blocks)
    for verb in ("run_trial", "bandwidth_sweep", "run_system", "train_dqn"):
        assert f"harness.{verb}(" in joined, verb


@pytest.mark.parametrize("index", range(len(api_blocks())))
def test_the_readme_python_blocks_run_as_written(scratch, index):
    code = api_blocks()[index]
    for attempt in (1, 2):  # the second run finds the first one's files
        done = subprocess.run(
            [sys.executable, "-c", code],
            cwd=scratch,
            env=_environment(),
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert done.returncode == 0, (attempt, code, done.stdout, done.stderr)
        assert "Traceback" not in done.stderr, (attempt, code, done.stderr)


def test_import_harness_stays_cheap():
    code = (
        "import sys, harness\n"
        "heavy = [m for m in ('torch', 'pandas', 'harness.api', 'harness.trials.trial') "
        "if m in sys.modules]\n"
        "assert not heavy, heavy\n"
        "assert callable(harness.run_trial) and 'harness.api' in sys.modules\n"
        "assert set(harness.__all__) <= set(dir(harness))\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], env=_environment(), capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr


def test_library_errors_name_parameters_and_the_cli_its_options(tmp_path):
    import harness
    from controller.dqn_train import DQNTraining, train

    with pytest.raises(harness.ParameterError, match=r"^seed -1 must be >= 0$"):
        train(DQNTraining(seed=-1, out=tmp_path / "dqn"))
    with pytest.raises(harness.HarnessError, match=r"^seeds = \[\]"):
        harness.SweepOptions(seeds=[])
    with pytest.raises(harness.ParameterError, match=r"^system .*no such file"):
        harness.run_system(tmp_path / "missing.toml", tmp_path / "out.csv")

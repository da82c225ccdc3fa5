"""A resumed sweep trusts nothing it has not checked: every table of the folder is read against
its schema and the manifest's grid, and anything else is refused in one line (file, line,
column), exit status 2, every file of the folder byte for byte as it was.

The command-line cases run the CLI on a copy of a finished sweep; the library cases build
folders with the store itself and cover the rest of the class in-process (fast).
"""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import pytest
from cli_helpers import assert_one_line_error, run_harness
from sweep_helpers import checksums

from harness.common.errors import HarnessError
from harness.sweeps.specs import TrialSpec
from harness.sweeps.store import SweepStore, check_resume
from harness.sweeps.tables import TableError
from harness.sweeps.worker import SAMPLE_COLUMNS, error_row

# Four trials of half a second: two f_x, two seeds.
TINY = ["--fx", "0,0.1", "--fy", "0.05", "--mx", "5", "--my", "5", "--seeds", "2",
        "--duration", "0.5", "--executor", "serial", "--quiet"]  # fmt: skip
SCAN = ["--fx", "0.1", "--fy", "0.05", "--mx", "5", "--my", "5", "--seeds", "1",
        "--samples", "3", "--duration", "0.5", "--executor", "serial", "--quiet"]  # fmt: skip


@pytest.fixture(scope="module")
def finished(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("resume") / "bandwidth"
    result = run_harness("bandwidth", *TINY, "--out", str(out))
    assert result.returncode == 0, result.stderr
    return out


@pytest.fixture(scope="module")
def scanned(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("resume") / "scan"
    result = run_harness("frequency-scan", *SCAN, "--out", str(out))
    assert result.returncode == 0, result.stderr
    return out


def rows(folder: Path, name: str = "trials.csv") -> list[str]:
    return (folder / name).read_text().splitlines(keepends=True)


def with_value(line: str, header: str, column: str, value: str) -> str:
    fields = line.rstrip("\n").split(",")
    fields[header.rstrip("\n").split(",").index(column)] = value
    return ",".join(fields) + "\n"


def foreign(line: str, header: str, **values: str) -> str:
    """A row of another sweep, consistent in itself: its id is the one its values give."""
    for column, value in values.items():
        line = with_value(line, header, column, value)
    names = header.rstrip("\n").split(",")
    f = dict(zip(names, line.rstrip("\n").split(","), strict=True))
    spec = TrialSpec(float(f["fx_hz"]), float(f["fy_hz"]), float(f["mx_deg"]),
                     float(f["my_deg"]), int(f["seed"]), f["controller"])  # fmt: skip
    return with_value(line, header, "trial_id", spec.trial_id)


def edit_trials(kind: str, lines: list[str]) -> str | bytes:
    header, first, second = lines[0], lines[1], lines[2]
    rest = "".join(lines[1:])
    edits: dict[str, str | bytes] = {
        "binary": bytes(range(256)) * 16,
        "maybe": header + with_value(first, header, "success", "maybe") + "".join(lines[2:]),
        "malformed": header + first + "hold_fx0.1,fx=0.1Hz,0.1\n" + "".join(lines[2:]),
        "outside": header + rest + foreign(second, header, fx_hz="0.3"),
        "foreign seed": header + rest + foreign(second, header, seed="7"),
        "duplicate": header + rest + second,
        "header": header.replace("fx_hz", "fx") + rest,
    }
    return edits[kind]


CLI_CASES = {
    "binary": "line 1, column trial_id: byte 0x00 is not text",
    "maybe": "line 2, column success: 'maybe' is not True or False",
    "malformed": "line 3: has 3 values, not 22",
    "outside": "line 6, column fx_hz: '0.3' is not an f_x of this sweep (0, 0.1)",
    "foreign seed": "line 6, column seed: '7' is not a seed of this sweep (0, 1)",
    "duplicate": "line 6, column trial_id: 'hold_fx0_fy0.05_mx5_my5_s1' is there already (line 3)",
    "header": "line 1: header column 3 is 'fx', not 'fx_hz'",
}


def refused_copy(src: Path, dst: Path, name: str, data: str | bytes) -> dict[str, str]:
    shutil.copytree(src, dst)
    path = dst / name
    path.write_bytes(data) if isinstance(data, bytes) else path.write_text(data)
    return checksums(dst)


@pytest.mark.parametrize("kind", list(CLI_CASES))
def test_a_bad_trials_csv_refuses_the_resume_and_changes_nothing(finished, tmp_path, kind):
    folder = tmp_path / "copy"
    before = refused_copy(finished, folder, "trials.csv", edit_trials(kind, rows(finished)))
    result = run_harness("bandwidth", *TINY, "--resume", str(folder))
    assert_one_line_error(result, f"{folder / 'trials.csv'} {CLI_CASES[kind]}", "resume refused")
    assert checksums(folder) == before


def test_a_bad_sample_or_manifest_refuses_the_resume_and_changes_nothing(scanned, tmp_path):
    lines = rows(scanned, "cop_samples.csv")
    header = lines[0]
    cases = [
        ("cop_samples.csv", header + with_value(lines[1], header, "success", "maybe"),
         "cop_samples.csv line 2, column success: 'maybe' is not True or False"),
        ("cop_samples.csv", "".join(lines) + lines[2],
         "cop_samples.csv line 5, column sample: '1' of 'hold_fx0.1_fy0.05_mx5_my5_s0' is there "
         "already (line 3)"),
        ("manifest.json", "[]\n", "manifest.json: not a sweep's manifest"),
        ("manifest.json", b"\x89PNG\r\n\x1a\n", "manifest.json: cannot read the manifest"),
    ]  # fmt: skip
    for k, (name, data, fragment) in enumerate(cases):
        folder = tmp_path / f"copy{k}"
        before = refused_copy(scanned, folder, name, data)
        result = run_harness("frequency-scan", *SCAN, "--resume", str(folder))
        assert_one_line_error(result, fragment)
        assert checksums(folder) == before, name


def test_an_intact_folder_and_a_torn_last_line_still_resume(finished, tmp_path):
    folder = tmp_path / "torn"
    shutil.copytree(finished, folder)
    with open(folder / "trials.csv", "a") as f:
        f.write("hold_fx0.2_fy0.05_mx5_my5_s0,fx=0.2Hz f\xe9")  # a crash cut this write short
    result = run_harness("bandwidth", *TINY, "--resume", str(folder))
    assert result.returncode == 0, result.stderr
    assert "(0 run now, 4 from the folder)" in result.stdout
    assert (folder / "trials.csv").read_text() == (finished / "trials.csv").read_text()


# ---- the library: the rest of the class -----------------------------------------------------
CONFIG = {
    "controller": "hold",
    "seeds": [0, 1],
    "duration_s": 2.0,
    "max_duration_s": 60.0,
    "fx_hz": [0.0, 0.1],
    "fy_hz": [0.05],
    "mx_deg": 5.0,
    "my_deg": 5.0,
}


def ok_row(spec: TrialSpec) -> dict:
    row = error_row(spec, "ok", "")
    row.update(success=True, end_time_s=spec.duration, wall_time_s=0.1)
    row.update(dict.fromkeys([c for c in row if c.startswith("cop_err_")], 0.01))
    return row


def folder_of(root: Path, config: dict, specs: list[TrialSpec], command: str = "test") -> Path:
    store = SweepStore.create(root, command, config, config["seeds"], "test")
    with store:
        for spec in specs:
            store.append(ok_row(spec))
        store.end_run("complete")
    return root


def grid_specs(config: dict = CONFIG) -> list[TrialSpec]:
    return [
        TrialSpec(fx, fy, config["mx_deg"], config["my_deg"], seed, "hold", 2.0)
        for fx in config["fx_hz"]
        for fy in config["fy_hz"]
        for seed in config["seeds"]
    ]


@pytest.fixture
def made(tmp_path) -> Path:
    return folder_of(tmp_path / "made", CONFIG, grid_specs())


def replace_value(root: Path, line: int, column: str, value: str) -> None:
    lines = rows(root)
    lines[line - 1] = with_value(lines[line - 1], lines[0], column, value)
    (root / "trials.csv").write_text("".join(lines))


def assert_refused(root: Path, fragment: str, config: dict = CONFIG, command: str = "test") -> None:
    before = checksums(root)
    with pytest.raises(TableError) as info:
        SweepStore.resume(root, command, config)
    message = str(info.value)
    assert "\n" not in message and fragment in message, message
    assert message.startswith(str(root / "trials.csv")), message
    assert checksums(root) == before


LIBRARY_CASES = [
    ("fx_hz", "nan", "column fx_hz: 'nan' is not a number"),
    ("fx_hz", "inf", "column fx_hz: 'inf' is not a number"),
    ("fx_hz", "", "column fx_hz: '' is empty"),
    ("fx_hz", "7", "column fx_hz: '7' is out of range; allowed: 0 to 5"),
    ("seed", "-1", "column seed: '-1' is not a whole number >= 0"),
    ("seed", "0.0", "column seed: '0.0' is not a whole number >= 0"),
    ("status", "fine", "column status: 'fine' is not one of: ok, warning"),
    ("status", "error", "column success: 'True' with a status other than ok"),
    ("controller", "ankle-pd", "column controller: 'ankle-pd' is not this sweep's controller"),
    ("mx_deg", "6.0", "column mx_deg: '6.0' is not this sweep's mx_deg (5)"),
    ("duration_s", "3.0", "column duration_s: '3.0' is not this sweep's trial length (2 s)"),
    ("trial_id", "hold_fx0_fy0.05_mx5_my5_s9", "is not this row's id"),
    ("cop_err_true_max_m", "-0.5", "column cop_err_true_max_m: '-0.5' is out of range"),
    ("wall_time_s", "fast", "column wall_time_s: 'fast' is not a number"),
    ("message", '"two\nlines"', "line 3: a value runs on to line 4"),
]


@pytest.mark.parametrize(("column", "value", "fragment"), LIBRARY_CASES)
def test_every_column_has_its_type_and_its_values(made, column, value, fragment):
    replace_value(made, 3, column, value)
    assert_refused(made, fragment)


def test_lines_that_are_not_rows_are_refused(made):
    lines = rows(made)
    cases = [
        (lines[0] + "\n" + "".join(lines[1:]), "line 2: is empty"),
        ("".join(lines[:2]) + lines[2].rstrip("\n") + ",extra\n" + "".join(lines[3:]),
         "line 3: has 23 values, not 22"),
        ("".join(lines).replace("hold_fx0.1", "hold\x00fx0.1", 1), "column trial_id: byte 0x00"),
        ("".join(lines).encode().replace(b"fx=0.1Hz", b"fx=0.1\xffHz", 1),
         "column scenario: byte 0xff is not text"),
        (lines[0].replace(",wall_time_s", "") + "".join(lines[1:]),
         "line 1: header column 22 is missing"),
        (b"\x89PNG\x00 and no line break", "line 1: is not a header of this sweep's table"),
        ("".join(lines).encode() + b"\x00\xff" * 20, "line 6: the text after the last line "
         "break is not the start of a row"),
        ("".join(lines) + "a," * 30, "line 6: the text after the last line break"),
    ]  # fmt: skip
    original = "".join(lines)
    for data, fragment in cases:
        path = made / "trials.csv"
        path.write_bytes(data) if isinstance(data, bytes) else path.write_text(data)
        assert_refused(made, fragment)
        path.write_text(original)
    SweepStore.resume(made, "test", CONFIG).close()  # and the intact file resumes


def test_a_folder_that_is_not_a_sweeps_is_refused(made):
    manifest = (made / "manifest.json").read_text()
    for edit, fragment in [
        (json.dumps({"command": "test"}), "manifest.json: 'config' is missing"),
        (json.dumps({**json.loads(manifest), "runs": [1]}), "'runs' holds something other"),
    ]:
        (made / "manifest.json").write_text(edit)
        with pytest.raises(HarnessError, match=fragment):
            check_resume(made, "test", CONFIG)
    (made / "manifest.json").write_text(manifest)
    (made / "logs").write_text("a file where the logs go")
    with pytest.raises(HarnessError, match=r"logs is not a folder"):
        check_resume(made, "test", CONFIG)
    (made / "logs").unlink()
    (made / "trials.csv").rename(made / "kept.csv")
    (made / "trials.csv").mkdir()
    with pytest.raises(HarnessError, match=r"trials.csv is not a file"):
        check_resume(made, "test", CONFIG)


def test_a_bad_sample_is_refused(tmp_path):
    root = folder_of(tmp_path / "samples", CONFIG, grid_specs()[:1])
    header = ",".join(SAMPLE_COLUMNS) + "\n"
    spec = grid_specs()[0]
    sample = [spec.trial_id, "0", "0.05", "5.0", "5.0", "0", "0", "0.0", *["0.01"] * 8, "True"]
    good = ",".join(sample) + "\n"
    for row, fragment in [
        (good.replace(",0.0,", ",soon,", 1), "line 2, column time_s: 'soon' is not a number"),
        (good.replace(",0,0,", ",0,-1,", 1), "line 2, column sample: '-1' is not a whole"),
        (good + good, "line 3, column sample: '0' of '" + spec.trial_id + "' is there already"),
    ]:
        (root / "cop_samples.csv").write_text(header + row)
        before = checksums(root)
        with pytest.raises(TableError, match=re.escape(fragment)):
            SweepStore.resume(root, "test", CONFIG)
        assert checksums(root) == before
    unrecorded = good.replace(spec.trial_id, grid_specs()[1].trial_id)
    (root / "cop_samples.csv").write_text(header + good + unrecorded + unrecorded)
    SweepStore.resume(root, "test", CONFIG).close()  # a cut-short trial's samples: dropped
    assert (root / "cop_samples.csv").read_text() == header + good


def test_a_magnitude_search_accepts_only_its_probes(tmp_path):
    config = {**CONFIG, "axis": "pitch", "other_deg": 20.0, "tol_deg": 5.0, "max_deg": 40.0}
    del config["mx_deg"], config["my_deg"]
    # The top, its half, a quarter on either side (40, 20, 10, 30) and 0: reachable.
    probes = [40.0, 20.0, 10.0, 30.0, 0.0]
    specs = [TrialSpec(0.1, 0.05, 20.0, m, 0, "hold", 2.0) for m in probes]
    root = folder_of(tmp_path / "mag", config, specs)
    check_resume(root, "test", config)
    replace_value(root, 2, "my_deg", "13.7")
    replace_value(root, 2, "trial_id", "hold_fx0.1_fy0.05_mx20_my13.7_s0")
    assert_refused(root, "column my_deg: '13.7' is not a probe of this search", config)
    replace_value(root, 2, "my_deg", "40.0")
    replace_value(root, 2, "mx_deg", "25.0")  # the other axis is fixed
    replace_value(root, 2, "trial_id", "hold_fx0.1_fy0.05_mx25_my40_s0")
    assert_refused(root, "column my_deg: '40.0' is not a probe", config)


def test_a_scan_with_fy_same_accepts_only_the_diagonal(tmp_path):
    config = {**CONFIG, "fx_hz": [0.1, 0.2], "fy_hz": "same"}
    specs = [TrialSpec(f, f, 5.0, 5.0, 0, "hold", 2.0) for f in (0.1, 0.2)]
    root = folder_of(tmp_path / "same", config, specs)
    check_resume(root, "test", config)
    replace_value(root, 2, "fy_hz", "0.2")
    replace_value(root, 2, "trial_id", "hold_fx0.1_fy0.2_mx5_my5_s0")
    assert_refused(root, "column fy_hz: '0.2' is not this row's f_x", config)


def test_the_default_trial_length_is_the_scenarios(tmp_path):
    config = {**CONFIG, "duration_s": None}
    spec = TrialSpec(0.05, 0.05, 5.0, 5.0, 0, "hold")  # one period: 20 s
    root = folder_of(tmp_path / "default", {**config, "fx_hz": [0.05]}, [])
    with SweepStore.resume(root, "test", {**config, "fx_hz": [0.05]}) as store:
        store.append(ok_row(spec) | {"duration_s": 20.0})
    check_resume(root, "test", {**config, "fx_hz": [0.05]})
    replace_value(root, 2, "duration_s", "10.0")
    assert_refused(root, "column duration_s: '10.0' is not this row's trial length",
                   {**config, "fx_hz": [0.05]})  # fmt: skip

"""Each option's message names exactly the forms that option takes, and a forced rerun of
`harness evaluate` leaves no file of the run before it (issue 35, item 6)."""

from __future__ import annotations

import pytest
from cli_helpers import assert_one_line_error, run_harness

from harness.common.errors import HarnessError
from harness.sweeps import ranges

LIST = "use start:stop:step or a comma list"
SCAN = "use start:stop:step, a comma list or same (f_y = f_x)"

# (arguments, what the message must hold, what it must not)
MESSAGES = [
    # frequency-scan's --fy takes `same`: its message says so, whatever is wrong
    (["frequency-scan", "--fy", "foo"], "'foo' is not a number; " + SCAN, None),
    (["frequency-scan", "--fy", "0.1,x"], SCAN, None),
    (["frequency-scan", "--fy", " "], "--fy is empty; " + SCAN, None),
    (["frequency-scan", "--fy", "9"], "allowed: 0 to 5 Hz, or same (f_y = f_x)", None),
    # ... and no other option does
    (["frequency-scan", "--fx", "same"], LIST, "same ("),
    (["bandwidth", "--fy", "foo"], LIST, "same"),
    (["bandwidth", "--fy", "same"], LIST, "same ("),
    (["magnitude", "--axis", "pitch", "--fy", "foo"], LIST, "same"),
    (["evaluate", "--fy", "foo"], "--fy = 'foo' is not a number", "same"),
    (["evaluate", "--fy", "same"], "is not a number", "same ("),
    (["reproduce", "fig8", "--fy", "foo"], LIST, "same"),
    # an option of one value says one value, not a range or a list
    (["bandwidth", "--mx", "foo"], "'foo' is not a number; give one magnitude (deg)", "comma"),
    (["magnitude", "--axis", "roll", "--other-deg", "x"], "give one magnitude (deg)", "comma"),
    (["magnitude", "--axis", "roll", "--max-deg", "x"], "give one magnitude (deg)", "comma"),
    (["frequency-scan", "--my", ""], "--my is empty; give one magnitude (deg)", "comma"),
    (["reproduce", "fig8", "--magnitude", "x"], "give one magnitude (deg)", "comma"),
    (["reproduce", "fig6", "--fy", "same"], "give one frequency (Hz)", "comma"),
    (["reproduce", "table1", "--frequency", "x"], "give one frequency (Hz)", "comma"),
]


@pytest.mark.parametrize(
    ("args", "fragment", "absent"), MESSAGES, ids=[" ".join(a) for a, _, _ in MESSAGES]
)
def test_a_bad_value_names_only_the_forms_its_option_takes(tmp_path, args, fragment, absent):
    out = tmp_path / "out"
    result = run_harness(*args, "--out", str(out))
    assert_one_line_error(result, fragment)
    if absent is not None:
        assert absent not in result.stderr, result.stderr
    assert not out.exists()


def test_the_library_says_the_same_of_a_scans_pitch_frequencies():
    assert ranges.scan_frequencies(" Same ", "fy") is None
    assert ranges.scan_frequencies("0:0.2:0.1", "fy") == [0.0, 0.1, 0.2]
    with pytest.raises(HarnessError, match=r"^fy 'foo': 'foo' is not a number; use .* or same"):
        ranges.scan_frequencies("foo", "fy")
    with pytest.raises(HarnessError, match=r"^fx 'same': .*comma list$"):
        ranges.frequencies("same", "fx")


def test_the_api_frequency_scan_names_same_for_its_fy(tmp_path):
    import harness

    options = harness.SweepOptions(out=tmp_path / "scan", executor="serial", quiet=True)
    with pytest.raises(HarnessError, match=r"^fy 'foo': .*a comma list or same \(f_y = f_x\)$"):
        harness.frequency_scan(options, fx="0.1", fy="foo")
    assert not (tmp_path / "scan").exists()


QUICK = ["evaluate", "--duration", "0.05"]


def test_a_forced_no_plot_rerun_removes_the_earlier_figure(tmp_path):
    out = tmp_path / "run"
    first = run_harness(*QUICK, "--out", str(out))
    assert first.returncode == 0, first.stderr
    assert (out / "trial.png").is_file()
    old_summary = (out / "summary.csv").read_bytes()
    again = run_harness(*QUICK, "--seed", "3", "--no-plot", "--force", "--out", str(out))
    assert again.returncode == 0, again.stderr
    # the folder holds this run alone: no figure of the seed-0 trial beside seed 3's CSVs
    assert sorted(p.name for p in out.iterdir()) == ["summary.csv", "timeseries.csv"]
    assert (out / "summary.csv").read_bytes() != old_summary


def test_a_no_plot_run_will_not_leave_an_earlier_figure_unasked(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "trial.png").write_bytes(b"an earlier figure")
    result = run_harness(*QUICK, "--no-plot", "--out", str(out))
    assert_one_line_error(result, "trial.png", "--force")
    assert sorted(p.name for p in out.iterdir()) == ["trial.png"]
    assert (out / "trial.png").read_bytes() == b"an earlier figure"

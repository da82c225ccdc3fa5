"""Ranges and lists of frequencies and magnitudes from the command line."""

from __future__ import annotations

import pytest

from harness.common.errors import HarnessError
from harness.sweeps import ranges


def test_a_range_includes_its_stop_despite_binary_steps():
    values = ranges.frequencies("0:0.27:0.01", "--fx")
    assert len(values) == 28
    assert values[0] == 0.0 and values[-1] == 0.27
    assert values[3] == 0.03  # not 0.030000000000000002
    assert ranges.parse_values("0:0.3:0.1", "--fx") == [0.0, 0.1, 0.2, 0.3]
    # A stop between grid points ends at the last point below it.
    assert ranges.parse_values("0:0.25:0.1", "--fx") == [0.0, 0.1, 0.2]


def test_a_comma_list_is_sorted_and_unique():
    assert ranges.parse_values("0.2, 0.1,0.2", "--fy") == [0.1, 0.2]
    assert ranges.magnitude("20", "--mx") == 20.0


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("0:1", "2 parts"),
        ("a:b:c", "'a' is not a number"),
        ("0:1:0", "step 0 must be > 0"),
        ("0:1:-0.1", "step -0.1 must be > 0"),
        ("1:0:0.1", "stop 0 is below the start 1"),
        ("0:1:2:3", "4 parts"),
        ("", "empty"),
        ("0.1,x", "'x' is not a number"),
        ("nan", "not a finite number"),
        ("-0.1", "frequency -0.1 Hz is out of range"),
        ("0:6:1", "frequency 6 Hz is out of range"),
    ],
)
def test_bad_frequencies_name_the_value(text, fragment):
    with pytest.raises(HarnessError, match="--fx") as info:
        ranges.frequencies(text, "--fx")
    assert fragment in str(info.value)


def test_bad_magnitudes_name_the_value():
    with pytest.raises(HarnessError, match="magnitude 61 deg is out of range"):
        ranges.magnitudes("0:61:61", "--mx")
    with pytest.raises(HarnessError, match="give one magnitude"):
        ranges.magnitude("10,20", "--my")

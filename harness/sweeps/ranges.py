"""Value lists from the command line: ``start:stop:step`` (stop included) or ``a,b,c``."""

from __future__ import annotations

import math

from harness.common.errors import HarnessError
from harness.trials.scenario import MAX_FREQUENCY_HZ, MAX_MAGNITUDE_DEG

# Values are rounded to this many decimals so that 0.1 + 2 * 0.1 is 0.3: grid points are
# compared, used as keys and written into trial ids, and must not differ in the 17th digit.
DECIMALS = 10
# A stop within this fraction of a step of the last grid point counts as reached, so that
# 0:0.27:0.01 ends at 0.27 although 0.27 / 0.01 is 26.999999999999996 in binary.
STOP_SLACK = 1e-6
MAX_POINTS = 100_000
# What an option of values accepts, said in its messages (each option says only its own forms).
LIST_FORMS = "use start:stop:step or a comma list"
SAME = "same"  # frequency-scan's --fy: f_y = f_x
SCAN_FORMS = f"use start:stop:step, a comma list or {SAME} (f_y = f_x)"


def _number(text: str, option: str, whole: str, forms: str = LIST_FORMS) -> float:
    try:
        value = float(text)
    except ValueError:
        raise HarnessError(
            f"{option} {whole!r}: {text.strip()!r} is not a number; {forms}"
        ) from None
    if not math.isfinite(value):
        raise HarnessError(f"{option} {whole!r}: {text.strip()!r} is not a finite number")
    return value


def parse_values(text: str, option: str, forms: str = LIST_FORMS) -> list[float]:
    """``"0:0.27:0.01"`` -> 0, 0.01, ..., 0.27; ``"0.1,0.2"`` -> 0.1, 0.2 (sorted, unique).

    A range has exactly three parts; the step is positive and the stop not below the start.
    ``forms`` ends the message of a value that is not a number: what the option accepts.
    """
    text = text.strip()
    if not text:
        raise HarnessError(f"{option} is empty; {forms}")
    if ":" in text:
        parts = text.split(":")
        if len(parts) != 3:
            raise HarnessError(
                f"{option} {text!r} is not a range start:stop:step (it has {len(parts)} parts)"
            )
        start, stop, step = (_number(p, option, text, forms) for p in parts)
        if step <= 0:
            raise HarnessError(f"{option} {text!r}: the step {step:g} must be > 0")
        if stop < start:
            raise HarnessError(f"{option} {text!r}: the stop {stop:g} is below the start {start:g}")
        n = math.floor((stop - start) / step + STOP_SLACK)
        if n + 1 > MAX_POINTS:
            raise HarnessError(f"{option} {text!r} has {n + 1} points; at most {MAX_POINTS}")
        values = [round(start + i * step, DECIMALS) for i in range(n + 1)]
    else:
        values = [round(_number(p, option, text, forms), DECIMALS) for p in text.split(",")]
    return sorted(set(values))


def _checked(
    text: str,
    option: str,
    low: float,
    high: float,
    unit: str,
    what: str,
    forms: str = LIST_FORMS,
    also: str = "",
) -> list[float]:
    values = parse_values(text, option, forms)
    for v in values:
        if not low <= v <= high:
            raise HarnessError(
                f"{option} {text!r}: {what} {v:g} {unit} is out of range; "
                f"allowed: {low:g} to {high:g} {unit}{also}"
            )
    return values


def frequencies(text: str, option: str) -> list[float]:
    """Platform frequencies (Hz), each in [0, 5]."""
    return _checked(text, option, 0.0, MAX_FREQUENCY_HZ, "Hz", "frequency")


def scan_frequencies(text: str, option: str) -> list[float] | None:
    """The pitch frequencies of a frequency scan: as :func:`frequencies`, or ``same`` (None:
    f_y = f_x), which its messages name as well."""
    if text.strip().lower() == SAME:
        return None
    also = f", or {SAME} (f_y = f_x)"
    return _checked(text, option, 0.0, MAX_FREQUENCY_HZ, "Hz", "frequency", SCAN_FORMS, also)


def frequency(text: str, option: str) -> float:
    """One platform frequency (Hz)."""
    values = _checked(
        text, option, 0.0, MAX_FREQUENCY_HZ, "Hz", "frequency", "give one frequency (Hz)"
    )
    if len(values) != 1:
        raise HarnessError(f"{option} {text!r}: give one frequency, not {len(values)}")
    return values[0]


def magnitudes(text: str, option: str) -> list[float]:
    """Platform magnitudes (deg), each in [-60, 60]."""
    return _checked(text, option, -MAX_MAGNITUDE_DEG, MAX_MAGNITUDE_DEG, "deg", "magnitude")


def magnitude(text: str, option: str) -> float:
    """One magnitude (deg)."""
    values = _checked(
        text,
        option,
        -MAX_MAGNITUDE_DEG,
        MAX_MAGNITUDE_DEG,
        "deg",
        "magnitude",
        "give one magnitude (deg)",
    )
    if len(values) != 1:
        raise HarnessError(f"{option} {text!r}: give one magnitude, not {len(values)}")
    return values[0]


def positive(value: float, option: str, unit: str = "s") -> float:
    if not math.isfinite(value) or value <= 0:
        raise HarnessError(f"{option} = {value!r} {unit} must be a positive number")
    return float(value)

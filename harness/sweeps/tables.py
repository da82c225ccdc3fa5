"""What a resumed sweep reads back, checked before it trusts a row of it.

``trials.csv`` is the sweep's memory (:mod:`harness.sweeps.store`): a row found there is a
trial that is not run again, and it counts in the map. So ``--resume`` first reads the file
against a schema and the manifest's grid, and refuses the folder, in one line that names the
file, the line and the column, before anything in it is changed:

* the file is text (UTF-8, no NUL byte), its header is the sweep's columns in their order,
  and every line has one value per column, on that one line;
* each column has its type and its allowed values (:data:`TRIAL_SCHEMA`): numbers where
  numbers belong, within the limits a trial has, ``True``/``False`` for ``success``, a status
  a trial can end with;
* every row belongs to the sweep of the manifest: its controller, one of its seeds, its
  frequencies and magnitudes (a magnitude search's probes), its trial length, and the trial
  id that those give; no trial id twice.

The values are converted with pandas' own parsers (``to_numeric``, the string methods), so
what passes here reads back as the same numbers in the store. A last line without its line
break is what a crash leaves: it must look like the start of a row (or of the header), and
the store cuts it. ``cop_samples.csv`` is checked the same way against its own schema.
"""

from __future__ import annotations

import codecs
import contextlib
import csv
import io
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from harness.common.errors import HarnessError
from harness.sweeps.bisection import can_probe
from harness.sweeps.limits import MAX_SAMPLES, MAX_SEED
from harness.sweeps.specs import TrialSpec, trial_id
from harness.sweeps.worker import (
    FORMER_SAMPLE_NAMES,
    SAMPLE_COLUMNS,
    SAMPLED_SIGNALS,
    TRIAL_COLUMNS,
)
from harness.trials.scenario import MAX_DURATION_S, MAX_FREQUENCY_HZ, MAX_MAGNITUDE_DEG

REFUSED = "resume refused, nothing in the folder was changed"
# How a trial can end: a master's FMI status (harness.trials.trial.summarize), a trial that
# raised (harness.sweeps.worker.error_row) or whose worker kept dying (executor).
STATUSES = ("ok", "warning", "discard", "error", "fatal", "pending", "worker-lost")


@dataclass(frozen=True)
class Column:
    """One column's type (``text``, ``float``, ``int``, ``bool``, ``choice``) and values.

    An empty value is a missing one (NaN, as pandas writes it): allowed unless ``required``.
    """

    kind: str
    required: bool = False
    low: float = -math.inf
    high: float = math.inf
    choices: tuple[str, ...] = ()


_NONNEGATIVE = Column("float", low=0.0)
_FREQUENCY = Column("float", True, 0.0, MAX_FREQUENCY_HZ)
_MAGNITUDE = Column("float", True, -MAX_MAGNITUDE_DEG, MAX_MAGNITUDE_DEG)
_SEED = Column("int", True, 0, MAX_SEED)

_TRIAL_RULES: dict[str, Column] = {
    "trial_id": Column("text", True),
    "scenario": Column("text"),
    "fx_hz": _FREQUENCY,
    "fy_hz": _FREQUENCY,
    "mx_deg": _MAGNITUDE,
    "my_deg": _MAGNITUDE,
    "duration_s": Column("float", low=0.0, high=MAX_DURATION_S),
    "controller": Column("text", True),
    "seed": _SEED,
    "status": Column("choice", True, choices=STATUSES),
    "message": Column("text"),
    "success": Column("bool", True),
    "fall_time_s": _NONNEGATIVE,
    "fall_cause": Column("text"),
    "end_time_s": _NONNEGATIVE,
    **{
        f"cop_err_{label}_{stat}_m": _NONNEGATIVE
        for label in ("true", "filtered")
        for stat in ("mean", "p95", "max")
    },
    "wall_time_s": _NONNEGATIVE,
}
_SAMPLE_RULES: dict[str, Column] = {
    "trial_id": Column("text", True),
    "fx_hz": _FREQUENCY,
    "fy_hz": _FREQUENCY,
    "mx_deg": _MAGNITUDE,
    "my_deg": _MAGNITUDE,
    "seed": _SEED,
    "sample": Column("int", True, 0, MAX_SAMPLES - 1),
    "time_s": Column("float", True, 0.0, MAX_DURATION_S),
    **dict.fromkeys(SAMPLED_SIGNALS, Column("float")),  # a CoP is NaN with both feet unloaded
    "success": Column("bool", True),
}
# In the order of the files' columns; a column added there without a rule here fails at import.
TRIAL_SCHEMA: dict[str, Column] = {name: _TRIAL_RULES[name] for name in TRIAL_COLUMNS}
SAMPLE_SCHEMA: dict[str, Column] = {name: _SAMPLE_RULES[name] for name in SAMPLE_COLUMNS}


class TableError(HarnessError):
    """A table of a sweep's folder that a resume cannot trust (one line: file, line, column)."""


def _refuse(path: Path, line: int, column: str | None, what: str) -> TableError:
    where = f"{path} line {line}" + (f", column {column}" if column else "")
    return TableError(f"{where}: {what}; {REFUSED}")


@dataclass
class Table:
    """A table as read: its values as text (``raw``), as typed (``typed``) and the line of
    the file each row is on (``lines``)."""

    path: Path
    raw: pd.DataFrame
    typed: pd.DataFrame
    lines: np.ndarray

    def refuse(self, index: int, column: str | None, what: str) -> TableError:
        return _refuse(self.path, int(self.lines[index]), column, what)

    def value(self, index: int, column: str) -> str:
        return str(self.raw[column].iloc[index])


# ---- text to records ------------------------------------------------------------------------
def _complete_text(path: Path, columns: Sequence[str]) -> tuple[str, bytes]:
    """The file's whole lines as text, and what follows the last line break; a byte of the
    lines that is not text is refused where it is."""
    try:
        data = path.read_bytes() if path.is_file() else b""
    except OSError as exc:
        raise TableError(f"{path}: cannot be read ({exc.strerror}); {REFUSED}") from None
    cut = data.rfind(b"\n") + 1
    data, tail = data[:cut], data[cut:]  # a last line cut by a crash is the store's to cut
    bad = data.find(b"\0")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        bad = exc.start if bad < 0 else min(bad, exc.start)
    if bad >= 0:
        line = data.count(b"\n", 0, bad) + 1
        field = data[data.rfind(b"\n", 0, bad) + 1 : bad].count(b",")
        column = columns[field] if field < len(columns) else None
        raise _refuse(path, line, column, f"byte {data[bad]:#04x} is not text (UTF-8)")
    return text, tail


def _check_tail(path: Path, tail: bytes, line: int, headers: Sequence[str]) -> None:
    """What follows the last newline is what a crash leaves, or nothing: the start of a row
    (text, its last character perhaps cut in two, no more values than a row has) or, on line
    1, the start of the header. Anything else (binary data without a newline) is refused."""
    if not tail:
        return
    if line == 1:
        if not any(h.encode().startswith(tail) for h in headers):
            raise _refuse(path, 1, None, "is not a header of this sweep's table (no line break)")
        return
    try:
        codecs.getincrementaldecoder("utf-8")().decode(tail, final=False)
        text = b"\0" not in tail
    except UnicodeDecodeError:
        text = False
    if not text or tail.count(b",") >= headers[0].count(",") + 1:
        what = "is not the start of a row (the only thing a crash leaves after the last line)"
        raise _refuse(path, line, None, f"the text after the last line break {what}")


def _records(path: Path, text: str, columns: Sequence[str]) -> tuple[list[list[str]], list[int]]:
    """The rows after the header (each a list of one value per column) and their lines."""
    reader = csv.reader(io.StringIO(text, newline=""), strict=True)
    rows: list[list[str]] = []
    lines: list[int] = []
    last = 0
    try:
        for fields in reader:
            line = last + 1
            if reader.line_num != line:
                # A quoted value with a line break: the sweep writes every row on one line.
                raise _refuse(path, line, None, f"a value runs on to line {reader.line_num}")
            last = reader.line_num
            if line == 1:
                _check_header(path, fields, columns)
                continue
            if not fields:
                raise _refuse(path, line, None, "is empty (a row of the sweep was expected)")
            if len(fields) != len(columns):
                values = "value" if len(fields) == 1 else "values"
                what = f"has {len(fields)} {values}, not {len(columns)} (one per column)"
                raise _refuse(path, line, None, what)
            rows.append(fields)
            lines.append(line)
    except csv.Error as exc:
        raise _refuse(path, last + 1, None, f"not a CSV line ({exc})") from None
    return rows, lines


def _check_header(path: Path, fields: list[str], columns: Sequence[str]) -> None:
    if fields == list(columns):
        return
    for k, expected in enumerate(columns):
        found = fields[k] if k < len(fields) else None
        if found != expected:
            what = f"is {found!r}" if found is not None else "is missing"
            raise _refuse(path, 1, None, f"header column {k + 1} {what}, not {expected!r}")
    raise _refuse(path, 1, None, f"the header has {len(fields)} columns, not {len(columns)}")


# ---- records to typed columns ---------------------------------------------------------------
def _typed(column: pd.Series, rule: Column) -> tuple[pd.Series, pd.Series, str]:
    """The column converted, the rows whose value is bad and what is wrong with them."""
    empty = column == ""
    if rule.kind == "text":
        return column, column.str.contains(r"[\r\n]", regex=True), "has a line break"
    if rule.kind == "bool":
        return column == "True", ~empty & ~column.isin(["True", "False"]), "is not True or False"
    if rule.kind == "choice":
        allowed = ", ".join(rule.choices)
        return column, ~empty & ~column.isin(rule.choices), f"is not one of: {allowed}"
    numbers = pd.to_numeric(column.mask(empty), errors="coerce")
    if rule.kind == "int":
        bad = ~empty & ~column.str.fullmatch(r"[0-9]+")
        what = "is not a whole number >= 0"
    else:
        bad = ~empty & ~np.isfinite(numbers)
        what = "is not a number"
    return numbers, bad, what


def _range_text(rule: Column) -> str:
    if math.isinf(rule.high):
        return f">= {rule.low:g}"
    return f"{rule.low:g} to {rule.high:g}"


def read_table(
    path: Path, schema: Mapping[str, Column], former: Mapping[str, str] | None = None
) -> Table:
    """``path`` read and checked against ``schema`` (its columns, in order; a header of the
    ``former`` names is read under today's). An absent or empty file is an empty table."""
    columns = list(schema)
    text, tail = _complete_text(path, columns)
    if former and text:
        header, _, rest = text.partition("\n")
        text = ",".join(former.get(name, name) for name in header.split(",")) + "\n" + rest
    rows, lines = _records(path, text, columns)
    raw = pd.DataFrame(rows, columns=columns, dtype=str)
    typed = pd.DataFrame(index=raw.index)
    problems: list[tuple[int, int, str]] = []  # (row, the column's place, what is wrong)
    for place, (name, rule) in enumerate(schema.items()):
        values, bad, what = _typed(raw[name], rule)
        typed[name] = values
        found = [(bad, what)]
        if rule.required:
            found.append((raw[name] == "", "is empty"))
        if rule.kind in ("float", "int"):
            outside = ~bad & values.notna() & ((values < rule.low) | (values > rule.high))
            found.append((outside, f"is out of range; allowed: {_range_text(rule)}"))
        for rows_bad, why in found:
            if rows_bad.any():
                problems.append((int(np.flatnonzero(rows_bad.to_numpy())[0]), place, why))
    table = Table(path, raw, typed, np.asarray(lines, dtype=int))
    if problems:
        row, place, what = min(problems)
        name = columns[place]
        raise table.refuse(row, name, f"{table.value(row, name)!r} {what}")
    formerly = {new: old for old, new in (former or {}).items()}
    headers = [",".join(columns), ",".join(formerly.get(c, c) for c in columns)]
    _check_tail(path, tail, text.count("\n") + 1, headers)
    return table


# ---- the rows against the sweep --------------------------------------------------------------
# A check: the column it names, the rows that pass it, what a row that fails is not.
Check = tuple[str, Callable[[pd.DataFrame], pd.Series], str]


def _numbers(value: Any) -> list[float] | None:
    """A grid axis of the config (a list or one number) as floats; None if it is neither."""
    if isinstance(value, bool):
        return None
    if isinstance(value, int | float):
        return [float(value)]
    if isinstance(value, list) and all(
        isinstance(v, int | float) and not isinstance(v, bool) for v in value
    ):
        return [float(v) for v in value]
    return None


def _span(values: Sequence[float]) -> str:
    shown = ", ".join(f"{v:g}" for v in values[:6])
    return shown + (f", ... ({len(values)} values)" if len(values) > 6 else "")


def _member(column: str, values: list[float], what: str) -> Check:
    return (column, lambda t: t[column].isin(values), f"is not {what} ({_span(values)})")


def _axis_checks(config: Mapping[str, Any]) -> list[Check]:
    """The frequencies and the fixed magnitudes of the grid, under the names the sweeps give
    them in their configs (table1: one ``frequency_hz`` and one ``magnitude_deg``)."""
    checks: list[Check] = []
    fxs = _numbers(config.get("fx_hz", config.get("frequency_hz")))
    if fxs is not None:
        checks.append(_member("fx_hz", fxs, "an f_x of this sweep"))
    if config.get("fy_hz") == "same":
        same = "is not this row's f_x (the sweep has f_y = f_x)"
        checks.append(("fy_hz", lambda t: t["fy_hz"] == t["fx_hz"], same))
    else:
        fys = _numbers(config.get("fy_hz", config.get("frequency_hz")))
        if fys is not None:
            checks.append(_member("fy_hz", fys, "an f_y of this sweep"))
    for column in ("mx_deg", "my_deg"):
        fixed = _numbers(config.get(column, config.get("magnitude_deg")))
        if fixed is not None:
            checks.append(_member(column, fixed, f"this sweep's {column}"))
    return checks


def _search_checks(config: Mapping[str, Any]) -> list[Check]:
    """A magnitude search's probes: the other axis at ``other_deg``, the searched one at a
    magnitude its bisection can reach (:func:`~harness.sweeps.bisection.can_probe`)."""
    axes = [config["axis"]] if "axis" in config else config.get("axes")
    try:
        other, top, tol = (float(config[k]) for k in ("other_deg", "max_deg", "tol_deg"))
    except (KeyError, TypeError, ValueError):
        return []
    if not isinstance(axes, list) or not axes:
        return []

    def probed(t: pd.DataFrame) -> pd.Series:
        ok = pd.Series(False, index=t.index)
        for axis in axes:  # pitch searches m_y with m_x fixed, roll the other way round
            searched, fixed = ("my_deg", "mx_deg") if axis == "pitch" else ("mx_deg", "my_deg")
            reachable = {m: can_probe(m, top, tol) for m in t[searched].unique()}
            ok |= (t[fixed] == other) & t[searched].map(reachable).astype(bool)
        return ok

    what = (
        f"is not a probe of this search ({' or '.join(axes)} from 0 to {top:g} deg to "
        f"{tol:g} deg, the other axis at {other:g} deg)"
    )
    column = {"pitch": "my_deg", "roll": "mx_deg"}.get(axes[0]) if len(axes) == 1 else None
    return [(column or "mx_deg, my_deg", probed, what)]


def _controllers(config: Mapping[str, Any]) -> dict[str, str] | None:
    """The controller column's allowed values -> the controller string the trial id is made
    of (a trial writes the name as it normalised it, an error row the name it was given)."""
    from harness.trials.trial import with_parameters

    names = config.get("controllers", [config["controller"]] if "controller" in config else None)
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        return None
    allowed = {name: name for name in names}
    for name in names:
        with contextlib.suppress(HarnessError):
            allowed.setdefault(with_parameters(name), name)
    return allowed


def _duration_checks(config: Mapping[str, Any]) -> list[Check]:
    """The trial length: the sweep's ``duration_s``, or by default the one its scenario gives
    (one period of the slower axis, capped); an error row may have none."""
    if "duration_s" not in config or "max_duration_s" not in config:
        return []
    duration, cap = config["duration_s"], float(config["max_duration_s"])
    keys = ["fx_hz", "fy_hz", "mx_deg", "my_deg"]

    def ok(t: pd.DataFrame) -> pd.Series:
        if duration is not None:
            expected = pd.Series(float(duration), index=t.index)
        else:
            from harness.trials.scenario import Scenario

            settings = list(t[keys].itertuples(index=False, name=None))
            length = {
                (fx, fy, mx, my): Scenario(fx, fy, mx, my, max_duration=cap).trial_duration()
                for fx, fy, mx, my in set(settings)
            }
            expected = pd.Series([length[k] for k in settings], index=t.index)
        return t["duration_s"].isna() | (t["duration_s"] == expected)

    if duration is not None:
        return [("duration_s", ok, f"is not this sweep's trial length ({duration:g} s)")]
    return [("duration_s", ok, f"is not this row's trial length (its period, 10 to {cap:g} s)")]


def _first_failure(table: Table, ok: pd.Series, column: str, what: str) -> None:
    bad = ~ok.to_numpy(dtype=bool)
    if bad.any():
        row = int(np.flatnonzero(bad)[0])
        value = ", ".join(table.value(row, c) for c in column.split(", "))
        raise table.refuse(row, column, f"{value!r} {what}")


def _check_unique(table: Table, keys: list[str], what: str) -> None:
    twice = table.typed.duplicated(keys).to_numpy()
    if twice.any():
        row = int(np.flatnonzero(twice)[0])
        same = (table.typed[keys] == table.typed[keys].iloc[row]).all(axis=1).to_numpy()
        earlier = int(table.lines[int(np.flatnonzero(same)[0])])
        value = repr(table.value(row, keys[-1]))
        of = "".join(f" of {table.value(row, k)!r}" for k in keys[:-1])
        raise table.refuse(row, keys[-1], f"{value}{of} is there already (line {earlier}); {what}")


def check_trials(path: Path, manifest: Mapping[str, Any]) -> Table:
    """``trials.csv`` of the sweep of ``manifest``, checked (see the module's doc)."""
    table = read_table(path, TRIAL_SCHEMA)
    t = table.typed
    if not len(t):
        return table
    _check_unique(table, ["trial_id"], "a trial is recorded once")
    ended = ~t["success"] | (t["status"] == "ok")
    _first_failure(table, ended, "success", "with a status other than ok (a trial cut short)")
    config = manifest.get("config", {})
    seeds = _numbers(config.get("seeds", manifest.get("seeds")))
    checks: list[Check] = [] if seeds is None else [_member("seed", seeds, "a seed of this sweep")]
    controllers = _controllers(config)
    if controllers is not None:
        names = ", ".join(sorted(set(controllers.values())))
        allowed = list(controllers)
        what = f"is not this sweep's controller ({names})"
        checks.append(("controller", lambda t: t["controller"].isin(allowed), what))
    checks += _axis_checks(config) + _search_checks(config) + _duration_checks(config)
    for column, ok, what in checks:
        _first_failure(table, ok(t), column, what)
    _check_ids(table, controllers)
    return table


def _check_ids(table: Table, controllers: Mapping[str, str] | None) -> None:
    """Each trial id is the one its row's values give (:func:`harness.sweeps.specs.trial_id`)."""
    t = table.typed
    names = t["controller"] if controllers is None else t["controller"].map(controllers)
    columns = (t["fx_hz"], t["fy_hz"], t["mx_deg"], t["my_deg"], t["seed"], names)
    expected = [
        trial_id(TrialSpec(fx, fy, mx, my, int(seed), name))
        for fx, fy, mx, my, seed, name in zip(*columns, strict=True)
    ]
    wrong = (t["trial_id"] != pd.Series(expected, index=t.index, dtype=str)).to_numpy()
    if wrong.any():
        row = int(np.flatnonzero(wrong)[0])
        found = table.value(row, "trial_id")
        raise table.refuse(row, "trial_id", f"{found!r} is not this row's id ({expected[row]!r})")


def check_samples(path: Path, recorded: set[str]) -> Table:
    """``cop_samples.csv`` checked against its schema, each sample of a recorded trial
    (``recorded``: their ids) there once. Samples of other trials are those of a trial that
    a crash cut short before its row: the store drops them."""
    table = read_table(path, SAMPLE_SCHEMA, FORMER_SAMPLE_NAMES)
    if len(table.typed):
        mine = table.typed["trial_id"].isin(list(recorded)).to_numpy()
        _check_unique(_subset(table, mine), ["trial_id", "sample"], "a sample is recorded once")
    return table


def _subset(table: Table, keep: np.ndarray) -> Table:
    raw, typed = table.raw[keep].reset_index(drop=True), table.typed[keep].reset_index(drop=True)
    return Table(table.path, raw, typed, table.lines[keep])


__all__ = [
    "SAMPLE_SCHEMA",
    "TRIAL_SCHEMA",
    "Column",
    "TableError",
    "check_samples",
    "check_trials",
    "read_table",
]

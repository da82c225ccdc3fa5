"""Observers record chosen variables at communication points (pandas DataFrame, CSV).

Recording is on the hot path (once per step, a hundred values in a trial), so a step costs
one tuple: the values of a native component are picked from its value list with one
``operator.itemgetter`` call, an FMU's with its batched getter, and the row is appended as a
tuple. The DataFrame is built once, column by column, when it is asked for; each column gets
the dtype that pandas would infer from its values (float, int, bool, else pandas' own
inference), so the frame is the one the row-by-row construction gave.
"""

from __future__ import annotations

import operator
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

if TYPE_CHECKING:
    from harness.cosim.component import Component, Value


def _picker(component: Component, ports: list[str]) -> Callable[[], Sequence[Value]]:
    """A function returning the current values of ``ports`` as a sequence."""
    from harness.cosim.component import Component as Native

    if type(component).make_getter is not Native.make_getter:
        return component.make_getter(ports)  # an FMU: one batched call per type
    vrs = [component.port(p).value_reference for p in ports]
    if len(vrs) == 1:
        vr = vrs[0]
        return lambda: (component.values[vr],)
    pick = operator.itemgetter(*vrs)
    # read ``values`` at every call: a component may replace the list (reset)
    return lambda: pick(component.values)


class Observer:
    """Records ``(component, port)`` pairs; columns are ``time`` and ``component.port``."""

    def __init__(self, variables: Sequence[tuple[Component, str]], every: int = 1) -> None:
        if every < 1:
            raise ValueError(f"observer every = {every!r} must be >= 1")
        self.every = every
        self.columns = ["time"] + [f"{c.name}.{p}" for c, p in variables]
        # One getter per component, so an FMU is read with one batched call per type.
        grouped: dict[str, tuple[Component, list[str]]] = {}
        for component, port in variables:
            grouped.setdefault(component.name, (component, []))[1].append(port)
        self._getters = [_picker(c, ports) for c, ports in grouped.values()]
        # Map the grouped order back to the requested column order.
        flat = [f"{c.name}.{p}" for c, ports in grouped.values() for p in ports]
        self._permutation = [flat.index(col) for col in self.columns[1:]]
        self.rows: list[tuple[Value, ...]] = []
        self.record = self._make_record()

    def _make_record(self) -> Callable[[float], None]:
        getters = self._getters
        rows = self.rows
        append = rows.append
        # Unrolled for the usual counts: one tuple built in one expression per step.
        if len(getters) == 4:  # a trial: platform, plant, sensors, controller
            g0, g1, g2, g3 = getters

            def record(t: float) -> None:
                append((t, *g0(), *g1(), *g2(), *g3()))

        elif len(getters) == 3:
            g0, g1, g2 = getters

            def record(t: float) -> None:
                append((t, *g0(), *g1(), *g2()))

        elif len(getters) == 2:
            g0, g1 = getters

            def record(t: float) -> None:
                append((t, *g0(), *g1()))

        elif len(getters) == 1:
            (g0,) = getters

            def record(t: float) -> None:
                append((t, *g0()))

        else:

            def record(t: float) -> None:
                row: list[Value] = [t]
                for getter in getters:
                    row.extend(getter())
                append(tuple(row))

        return record

    def clear(self) -> None:
        """Forget the rows recorded so far (the next episode starts empty)."""
        self.rows.clear()

    def to_dataframe(self) -> pd.DataFrame:
        """The recording: column ``time`` and one per variable, typed as pandas would."""
        if not self.rows:
            return pd.DataFrame(columns=self.columns)
        recorded = list(zip(*self.rows, strict=True))
        data = {"time": _column(recorded[0])}
        for name, i in zip(self.columns[1:], self._permutation, strict=True):
            data[name] = _column(recorded[1 + i])
        return pd.DataFrame(data, columns=self.columns)

    def to_csv(self, path: str | Path) -> Path:
        """Write the recording to ``path`` (written to a temporary file, then renamed)."""
        from harness.common.io import write_csv_atomic

        return write_csv_atomic(self.to_dataframe(), Path(path))


_FLOATS = {float, np.float64}


def _column(values: tuple[Value, ...]) -> np.ndarray:
    """One column as pandas would type it from the rows: float64, int64, bool or inferred."""
    kinds = set(map(type, values))
    if kinds <= _FLOATS or kinds <= _FLOATS | {int}:
        if int in kinds and not kinds & _FLOATS:
            return np.array(values, dtype=np.int64)
        return np.array(values, dtype=np.float64)
    if kinds == {bool}:
        return np.array(values, dtype=bool)
    return pd.Series(list(values)).to_numpy()  # anything else: pandas' own inference

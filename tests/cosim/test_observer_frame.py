"""The observer's column-wise frame is the frame the old row-by-row construction built."""

from __future__ import annotations

import numpy as np
import pandas as pd

from harness.cosim.component import Component, Port
from harness.cosim.observers import Observer


class _Mixed(Component):
    ports = (
        Port("x", "output"),
        Port("n", "output", type="Integer", start=0),
        Port("flag", "output", type="Boolean", start=False),
        Port("y", "output"),
    )


class _Listed(Component):
    """A component with its own getter (as an FMU has): lists, ints for Booleans."""

    ports = (Port("b", "output", type="Boolean", start=False), Port("z", "output"))

    def make_getter(self, names):
        vrs = [self.port(n).value_reference for n in names]
        return lambda: [int(self.values[r]) if r == 0 else self.values[r] for r in vrs]


def test_frame_matches_row_by_row_construction():
    a, b = _Mixed("a"), _Listed("b")
    variables = [(a, "y"), (b, "z"), (a, "flag"), (a, "x"), (b, "b"), (a, "n")]
    observer = Observer(variables)
    expected_rows = []
    rng = np.random.default_rng(0)
    for k in range(50):
        a.values[:] = [float(rng.normal()), k % 3, bool(k % 2), np.float64(rng.normal())]
        b.values[:] = [bool(k % 5 == 0), float(k)]
        observer.record(0.01 * k)
        expected_rows.append(
            [0.01 * k, a.values[3], b.values[1], a.values[2], a.values[0], int(b.values[0]), k % 3]
        )
    got = observer.to_dataframe()
    expected = pd.DataFrame(expected_rows, columns=observer.columns)
    pd.testing.assert_frame_equal(got, expected, check_exact=True)
    assert list(got.dtypes.astype(str)) == list(expected.dtypes.astype(str))
    observer.clear()
    assert observer.to_dataframe().empty
    observer.record(1.0)
    assert len(observer.to_dataframe()) == 1

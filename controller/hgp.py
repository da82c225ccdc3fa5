"""``hgp``: the paper's "HGP only" controller, greedy on the HGP model's expected cost.

At each decision (every ``decision_interval``, :mod:`controller.discrete`) it maps the
filtered state to the nearest grid state of the reduced action table (:mod:`gp.table`) and
takes that state's action with the least expected cost (Eq. 9) among its reduced set.

Which table: the ``table`` argument of the constructor, else the file named by the
environment variable ``NAO_HARNESS_HGP_TABLE``, else ``controller/pretrained/hgp_table.npz``
inside the installed package. Make one with ``harness train hgp --preset quick``.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from controller.discrete import DiscreteActionController
from controller.ik import ACTIONS
from harness.common.errors import HarnessError

if TYPE_CHECKING:
    from gp.table import ActionTable

TABLE_ENV = "NAO_HARNESS_HGP_TABLE"
DEFAULT_TABLE = Path(__file__).resolve().parent / "pretrained" / "hgp_table.npz"

_cache: dict[tuple[str, int, int], ActionTable] = {}


def table_path(table: str | Path | None = None) -> Path:
    """The table file the controller would use (argument, environment, shipped default)."""
    if table is not None:
        return Path(table)
    env = os.environ.get(TABLE_ENV)
    return Path(env) if env else DEFAULT_TABLE


def load_table(path: Path) -> ActionTable:
    """Load (and cache per file version) a reduced action table; a clear error if absent."""
    from gp.table import ActionTable

    if not path.is_file():
        raise HarnessError(
            f"no HGP action table at {str(path)!r}; make one with `harness train hgp "
            f"--preset quick --out DIR` and set {TABLE_ENV}=DIR/hgp_table.npz"
        )
    stat = path.stat()
    key = (str(path.resolve()), stat.st_mtime_ns, stat.st_size)
    if key not in _cache:
        table = ActionTable.load(path)
        if table.actions.shape != ACTIONS.shape or not np.allclose(table.actions, ACTIONS):
            raise HarnessError(
                f"HGP table {str(path)!r} was built for other actions than controller.ik's"
            )
        _cache.clear()  # one table in memory at a time
        _cache[key] = table
    return _cache[key]


class HGPController(DiscreteActionController):
    """Greedy on the HGP's expected cost within the reduced set of the nearest grid state."""

    description: ClassVar[str] = (
        "HGP only: least expected cost (Eq. 9) in the reduced action set of the nearest state"
    )

    def __init__(self, name: str = "controller", table: str | Path | None = None) -> None:
        super().__init__(name)
        self.table_file = table_path(table)
        self.table = load_table(self.table_file)
        n = self.table.n_states
        # The greedy choice per grid state, precomputed: the control step is a lookup.
        self._best = [int(self.table.best_action(i)) for i in range(n)]

    def choose(self, t: float, state: np.ndarray) -> int:
        return self._best[self.table.nearest_state(state[2:6])]

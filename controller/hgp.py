"""``hgp``: the paper's "HGP only" controller, greedy on the HGP model's expected cost.

At each decision (every ``decision_interval``, :mod:`controller.discrete`) it maps its state
to the nearest grid state of the reduced action table (:mod:`gp.table`) and takes that
state's action with the least expected cost (Eq. 9) among its reduced set. The table says
which state (:mod:`gp.state`: the paper's ankle angles and rates, or the low-passed CoP
error beside the ankle angles, which the controller low-passes at every step as the data
collection did) and at which decision interval its data and model were made; a
``decision_interval`` other than the table's is refused, since the model predicts one
decision of the table's length ahead. The parameter's default is the shipped table's,
:data:`HGP_DECISION_INTERVAL`.

Which table: the ``table`` argument of the constructor, else the file named by the
environment variable ``NAO_HARNESS_HGP_TABLE``, else ``controller/pretrained/hgp_table.npz``
inside the installed package (the parallelogram IK family's, ``ik = 0``, the parameter's
default). Make one with ``harness train hgp --preset quick``. The level-pelvis family's
table, ``pretrained/hgp_table_level.npz`` (``--preset quick-level``), is the hybrid's; use it
with ``hgp[ik=1]`` and ``NAO_HARNESS_HGP_TABLE`` pointing at it. A table records its family
and an ``ik`` other than its own is refused, as another decision interval is.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from controller.discrete import DiscreteActionController
from controller.ik import ACTIONS
from harness.common.errors import HarnessError
from harness.cosim.component import PortInfo, Value

if TYPE_CHECKING:
    from gp.table import ActionTable

TABLE_ENV = "NAO_HARNESS_HGP_TABLE"
DEFAULT_TABLE = Path(__file__).resolve().parent / "pretrained" / "hgp_table.npz"
# The shipped table of each IK family (controller.ik.IKFamily): the parallelogram's is the
# `hgp` controller's, the level pelvis's the hybrid's (docs/decisions.md, "The IK family of
# the learned controllers").
FAMILY_TABLES = {0: DEFAULT_TABLE, 1: DEFAULT_TABLE.with_name("hgp_table_level.npz")}
# s, the shipped table's decision interval (docs/decisions.md, "The CoP error as HGP state,
# and half-second decisions for the HGP")
HGP_DECISION_INTERVAL = 0.5

_cache: dict[tuple[str, int, int], ActionTable] = {}


def table_path(table: str | Path | None = None, ik: int = 0) -> Path:
    """The table file a controller would use: the argument, else the environment, else the
    shipped table of IK family ``ik`` (:data:`FAMILY_TABLES`)."""
    if table is not None:
        return Path(table)
    env = os.environ.get(TABLE_ENV)
    return Path(env) if env else FAMILY_TABLES.get(ik, DEFAULT_TABLE)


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


def with_defaults(
    ports: tuple[PortInfo, ...], interval: float, ik: int | None = None
) -> tuple[PortInfo, ...]:
    """``ports`` with the defaults of ``decision_interval`` (s) and, if given, ``ik`` set."""
    starts: dict[str, float | int] = {"decision_interval": interval}
    if ik is not None:
        starts["ik"] = int(ik)
    return tuple(replace(p, start=starts[p.name]) if p.name in starts else p for p in ports)


def check_made_with(
    what: str, interval: float, made_interval: float, family: int, made_family: int
) -> None:
    """Refuse a decision interval or an IK family other than the artifact's (``what``):
    its model or Q-values describe the robot decided and driven as it was made."""
    if abs(interval - made_interval) > 1e-9 * max(1.0, made_interval):
        raise ValueError(
            f"decision_interval = {interval!r} s, but {what} was made with decisions every "
            f"{made_interval:g} s; set decision_interval = {made_interval:g}"
        )
    if int(family) != int(made_family):
        raise ValueError(
            f"ik = {int(family)}, but {what} was made with IK family {int(made_family)}; "
            f"set ik = {int(made_family)}"
        )


class HGPController(DiscreteActionController):
    """Greedy on the HGP's expected cost within the reduced set of the nearest grid state."""

    description: ClassVar[str] = (
        "HGP only: least expected cost (Eq. 9) in the reduced action set of the nearest state"
    )
    ports: ClassVar = with_defaults(DiscreteActionController.ports, HGP_DECISION_INTERVAL)

    def __init__(self, name: str = "controller", table: str | Path | None = None) -> None:
        from gp.state import StateReader

        super().__init__(name)
        self.table_file = table_path(table)
        self.table = load_table(self.table_file)
        self.reader = StateReader(self.table.state_names, self.table.cop_time_constant)
        n = self.table.n_states
        # The greedy choice per grid state, precomputed: the control step is a lookup.
        self._best = [int(self.table.best_action(i)) for i in range(n)]

    def on_start(self) -> None:
        super().on_start()
        check_made_with(
            f"the HGP table {str(self.table_file)!r}",
            self.decision_interval, self.table.decision_interval, self.family, self.table.ik,
        )  # fmt: skip
        self.reader.reset()
        self._desired = self.cop_desired  # a parameter: fixed for the trial

    def check_parameters(self, values: Mapping[str, Value], step: float | None) -> None:
        """The discrete-action checks, and the table's decision interval and IK family:
        refused before a run, as ``on_start`` would refuse them."""
        super().check_parameters(values, step)
        check_made_with(
            f"the HGP table {str(self.table_file)!r}",
            float(self.parameter("decision_interval", values)), self.table.decision_interval,
            int(self.parameter("ik", values)), self.table.ik,
        )  # fmt: skip

    def control(self, t: float, state: np.ndarray) -> Mapping[str, float]:
        self.reader.advance(state, self.cop_valid, self._desired, self.step)
        return super().control(t, state)

    def choose(self, t: float, state: np.ndarray) -> int:
        return self._best[self.table.nearest_state(self.reader.vector(state))]


class LevelHGPController(HGPController):
    """``hgp`` on the level-pelvis IK family's table (``ik = 1``), the hybrid's own sets: the
    paper's "HGP only" beside the shipped ``hgp-dqn``."""

    description: ClassVar[str] = (
        "HGP only on the level-pelvis table (ik = 1): the greedy choice in hgp-dqn's own sets"
    )
    ports: ClassVar = with_defaults(DiscreteActionController.ports, HGP_DECISION_INTERVAL, 1)

    def __init__(self, name: str = "controller", table: str | Path | None = None) -> None:
        super().__init__(name, FAMILY_TABLES[1] if table is None else table)

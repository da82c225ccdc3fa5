"""The reduced action table: per grid state, the few actions the HGP model rates best.

The artifact is one ``.npz`` file (NumPy arrays only, read with ``allow_pickle=False``):

=================  ==========================  =============================================
key                shape, dtype                meaning
=================  ==========================  =============================================
``format``         (), str                     ``"nao-harness-hgp-table"``
``version``        (), int64                   format version (2; 1 is still read)
``state_names``    (4,), str                   the state space (:mod:`gp.state`):
                                               ``q_ap, qd_ap, q_ar, qd_ar`` (paper) or
                                               ``cop_err_lp_x, q_ap, cop_err_lp_y, q_ar``
``decision_interval`` (), float64              s between two decisions of the data and
                                               the model (version 2; version 1: 0.1)
``cop_time_constant`` (), float64              s, the ``cop`` state's CoP error low-pass
                                               (version 2)
``ik``             (), int64                   IK family the data drove the robot through
                                               (:class:`controller.ik.IKFamily`); written
                                               only when not 0, absent means 0
``grid_levels``    (4, G), float64             the G levels of each state dimension (m,
                                               rad, rad/s), increasing; the grid is their
                                               Cartesian product, C order (last fastest)
``actions``        (121, 2), float64           (Δq_Ap, Δq_Ar) of every action (rad),
                                               the order of ``controller.ik.ACTIONS``
``table``          (G⁴, k_max), int16          action indices per state, best first; -1 pads
``costs``          (G⁴, k_max), float32        expected cost (Eq. 9) of each entry; NaN pads
``sizes``          (G⁴,), int16                number of actions per state (≥ 1)
``provenance``     (), str                     JSON: data manifest, seeds, settings, versions
=================  ==========================  =============================================

Nearest grid state of a state s: per dimension the nearest level (on a rectilinear grid this
is the nearest grid point in any diagonal metric, as the paper's "minimum difference" asks).
"""

from __future__ import annotations

import json
import math
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gp.state import COP_TIME_CONSTANT, PAPER_STATE, state_space
from harness.common.errors import HarnessError
from harness.common.io import write_npz_atomic
from harness.robot.actions import IK_FAMILIES

FORMAT = "nao-harness-hgp-table"
VERSION = 2
READABLE_VERSIONS = (1, 2)
STATE_NAMES = PAPER_STATE  # the state of version-1 tables
V1_DECISION_INTERVAL = 0.1  # s: every version-1 table was made with 0.1 s decisions


@dataclass
class ActionTable:
    """A loaded or freshly built reduced action table (see the module docstring)."""

    grid_levels: np.ndarray
    actions: np.ndarray
    table: np.ndarray
    costs: np.ndarray
    sizes: np.ndarray
    provenance: dict[str, Any] = field(default_factory=dict)
    state_names: tuple[str, ...] = PAPER_STATE
    decision_interval: float = V1_DECISION_INTERVAL  # s
    cop_time_constant: float = COP_TIME_CONSTANT  # s, used by the ``cop`` state only
    ik: int = 0  # IK family of the data (controller.ik.IKFamily): the controllers must use it

    def __post_init__(self) -> None:
        if self.ik not in IK_FAMILIES:
            raise HarnessError(f"IK family {self.ik!r} is not one of {IK_FAMILIES}")
        self.ik = int(self.ik)
        self.state_names = tuple(str(n) for n in self.state_names)
        state_space(self.state_names)  # a clear error for an unknown state
        if not (math.isfinite(self.decision_interval) and self.decision_interval > 0):
            raise HarnessError(f"decision interval {self.decision_interval!r} s must be > 0")
        if not (math.isfinite(self.cop_time_constant) and self.cop_time_constant > 0):
            raise HarnessError(f"CoP time constant {self.cop_time_constant!r} s must be > 0")
        self._validate()
        levels = self.grid_levels
        self.n_levels = levels.shape[1]
        # Uniform grids (what the pipeline builds) map a state to its indices arithmetically
        # in the control loop; other increasing grids fall back to a search.
        self._lo = [float(v) for v in levels[:, 0]]
        self._step = [float(v) for v in (levels[:, -1] - levels[:, 0]) / max(1, self.n_levels - 1)]
        self._uniform = bool(
            np.allclose(
                levels,
                levels[:, :1] + np.outer(self._step, np.arange(self.n_levels)),
                rtol=0,
                atol=1e-12 * (1 + np.abs(levels).max()),
            )
        )
        self._strides = [self.n_levels ** (3 - d) for d in range(4)]

    # ---- queries -------------------------------------------------------------------------
    @property
    def n_states(self) -> int:
        return int(self.table.shape[0])

    @property
    def k_max(self) -> int:
        return int(self.table.shape[1])

    def grid_states(self) -> np.ndarray:
        """Every grid state, ``(G⁴, 4)``, in table order."""
        mesh = np.meshgrid(*self.grid_levels, indexing="ij")
        return np.stack([m.ravel() for m in mesh], axis=-1)

    def nearest_state(self, s: Sequence[float] | np.ndarray) -> int:
        """Index of the grid state nearest to ``s`` (in :attr:`state_names` order)."""
        index = 0
        top = self.n_levels - 1
        for d in range(4):
            v = float(s[d])
            if self._uniform:
                i = round((v - self._lo[d]) / self._step[d]) if self._step[d] > 0 else 0
            else:
                i = int(np.abs(self.grid_levels[d] - v).argmin())
            index += min(max(i, 0), top) * self._strides[d]
        return index

    def nearest_states(self, states: np.ndarray) -> np.ndarray:
        """Vectorised :meth:`nearest_state` for ``(n, 4)`` states."""
        states = np.asarray(states, dtype=float)
        idx = np.abs(states[:, :, None] - self.grid_levels[None, :, :]).argmin(-1)
        return np.ravel_multi_index(tuple(idx.T), (self.n_levels,) * 4)

    def reduced_set(self, state_index: int) -> np.ndarray:
        """The action indices of a grid state's reduced set, best first."""
        return self.table[state_index, : int(self.sizes[state_index])]

    def best_action(self, state_index: int) -> int:
        """The action with the least expected cost in the state's reduced set."""
        n = int(self.sizes[state_index])
        row = self.costs[state_index, :n]
        return int(self.table[state_index, int(np.argmin(row))])

    # ---- persistence -----------------------------------------------------------------------
    def save(self, path: Path | str) -> Path:
        """Write the artifact (compressed npz, no pickled objects); returns the path."""
        path = Path(path)
        # Written to a temporary file and renamed: never a half-written artifact.
        write_npz_atomic(
            path,
            format=np.array(FORMAT),
            version=np.array(VERSION, dtype=np.int64),
            state_names=np.array(self.state_names),
            decision_interval=np.array(float(self.decision_interval)),
            cop_time_constant=np.array(float(self.cop_time_constant)),
            grid_levels=self.grid_levels.astype(np.float64),
            actions=self.actions.astype(np.float64),
            table=self.table.astype(np.int16),
            costs=self.costs.astype(np.float32),
            sizes=self.sizes.astype(np.int16),
            provenance=np.array(json.dumps(self.provenance, sort_keys=True)),
            # only when not the default, so that a parallelogram table keeps its bytes
            **({"ik": np.array(self.ik, dtype=np.int64)} if self.ik else {}),
        )
        return path

    @classmethod
    def load(cls, path: Path | str) -> ActionTable:
        """Read an artifact written by :meth:`save`; anything malformed is a HarnessError."""
        path = Path(path)
        if not path.is_file():
            raise HarnessError(f"HGP table {str(path)!r} does not exist")
        try:
            with np.load(path, allow_pickle=False) as data:
                arrays = {k: data[k] for k in data.files}
        except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
            raise HarnessError(
                f"HGP table {str(path)!r} is not a readable artifact ({type(exc).__name__})"
            ) from None
        missing = {
            "format", "version", "grid_levels", "actions", "table", "costs", "sizes",
            "provenance",
        } - arrays.keys()  # fmt: skip
        if missing:
            raise HarnessError(f"HGP table {str(path)!r} lacks {', '.join(sorted(missing))}")
        version = int(arrays["version"])
        if str(arrays["format"]) != FORMAT or version not in READABLE_VERSIONS:
            raise HarnessError(
                f"HGP table {str(path)!r} has format {str(arrays['format'])!r} version "
                f"{version}; expected {FORMAT!r} version "
                + " or ".join(map(str, READABLE_VERSIONS))
            )
        extra: dict[str, Any] = {}
        if version >= 2:
            lacking = {"state_names", "decision_interval", "cop_time_constant"} - arrays.keys()
            if lacking:
                raise HarnessError(f"HGP table {str(path)!r} lacks {', '.join(sorted(lacking))}")
            extra = {
                "state_names": tuple(str(n) for n in arrays["state_names"]),
                "decision_interval": float(arrays["decision_interval"]),
                "cop_time_constant": float(arrays["cop_time_constant"]),
            }
            if "ik" in arrays:
                extra["ik"] = int(arrays["ik"])
        try:
            provenance = json.loads(str(arrays["provenance"]))
        except json.JSONDecodeError:
            raise HarnessError(f"HGP table {str(path)!r}: provenance is not JSON") from None
        try:
            return cls(
                grid_levels=arrays["grid_levels"].astype(np.float64),
                actions=arrays["actions"].astype(np.float64),
                table=arrays["table"].astype(np.int64),
                costs=arrays["costs"].astype(np.float64),
                sizes=arrays["sizes"].astype(np.int64),
                provenance=provenance,
                **extra,
            )
        except HarnessError as exc:
            raise HarnessError(f"HGP table {str(path)!r}: {exc}") from None

    def _validate(self) -> None:
        g, a, t, c, n = self.grid_levels, self.actions, self.table, self.costs, self.sizes
        if g.ndim != 2 or g.shape[0] != 4 or g.shape[1] < 1 or not np.isfinite(g).all():
            raise HarnessError(f"grid levels must be a finite (4, G) array, got {g.shape}")
        if g.shape[1] > 1 and not (np.diff(g, axis=1) > 0).all():
            raise HarnessError("grid levels must increase along each state dimension")
        m = g.shape[1] ** 4
        if a.ndim != 2 or a.shape[1] != 2 or not np.isfinite(a).all():
            raise HarnessError(f"actions must be a finite (n, 2) array, got {a.shape}")
        if t.shape != c.shape or t.ndim != 2 or t.shape[0] != m or n.shape != (m,):
            raise HarnessError(
                f"table {t.shape}, costs {c.shape} and sizes {n.shape} do not fit {m} states"
            )
        k = t.shape[1]
        if k < 1 or (n < 1).any() or (n > k).any():
            raise HarnessError(f"every state needs 1 to {k} actions in its reduced set")
        filled = np.arange(k)[None, :] < n[:, None]
        if ((t < 0) | (t >= len(a)))[filled].any() or (t[~filled] != -1).any():
            raise HarnessError("table entries must be action indices, padded with -1")
        if not np.isfinite(c[filled]).all():
            raise HarnessError("expected costs of the reduced sets must be finite")


@dataclass(frozen=True)
class ReductionRule:
    """Which actions enter a state's reduced set.

    All actions whose expected cost is within ``margin`` of the state's best, best first,
    at most ``k_max`` and at least ``k_min`` (so that the set is never empty and DQN(λ) has
    something to choose from even where one action dominates).
    """

    k_max: int = 10
    k_min: int = 3
    margin: float = 0.02
    # action indices put in every set besides the low-cost ones (e.g. SMALL_ACTIONS: the
    # no-change action and ±1 level on each axis, so that a balancer can always hold still
    # or make the finest correction); the set stays ordered by expected cost
    always: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        if not (1 <= self.k_min <= self.k_max) or not math.isfinite(self.margin) or self.margin < 0:
            raise HarnessError(
                f"reduction rule k_min={self.k_min}, k_max={self.k_max}, margin={self.margin} "
                "needs 1 <= k_min <= k_max and margin >= 0"
            )
        if any(int(a) != a or a < 0 for a in self.always):
            raise HarnessError(f"reduction rule always={self.always!r} needs action indices >= 0")


def reduce_actions(
    expected_costs: np.ndarray, rule: ReductionRule
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Apply ``rule`` to ``(M, n_actions)`` expected costs -> (table, costs, sizes).

    Ties are broken by the action index (a stable sort), so the table is reproducible.
    """
    c = np.asarray(expected_costs, dtype=np.float64)
    if c.ndim != 2 or not np.isfinite(c).all():
        raise HarnessError("expected costs must be a finite (states, actions) array")
    k = min(rule.k_max, c.shape[1])
    order = np.argsort(c, axis=1, kind="stable")[:, :k]
    best = np.take_along_axis(c, order, axis=1)
    within = best <= best[:, :1] + rule.margin
    sizes = np.clip(within.sum(axis=1), min(rule.k_min, k), k)
    filled = np.arange(k)[None, :] < sizes[:, None]
    if rule.always:
        forced = np.asarray(rule.always, dtype=np.int64)
        if forced.max() >= c.shape[1]:
            raise HarnessError(
                f"reduction rule always={rule.always!r} names an action beyond {c.shape[1] - 1}"
            )
        member = np.zeros(c.shape, dtype=bool)
        rows = np.broadcast_to(np.arange(c.shape[0])[:, None], order.shape)
        member[rows[filled], order[filled]] = True
        member[:, forced] = True
        sizes = member.sum(axis=1)
        # the members, cheapest first (ties by action index, as above)
        order = np.argsort(np.where(member, c, np.inf), axis=1, kind="stable")[:, : sizes.max()]
        best = np.take_along_axis(c, order, axis=1)
        filled = np.arange(order.shape[1])[None, :] < sizes[:, None]
    table = np.where(filled, order, -1)
    costs = np.where(filled, best, np.nan)
    return table, costs, sizes


__all__ = [
    "FORMAT",
    "READABLE_VERSIONS",
    "STATE_NAMES",
    "VERSION",
    "ActionTable",
    "ReductionRule",
    "reduce_actions",
]

"""Which actions DQN(λ) may choose at a decision: the HGP's reduced set of the nearest grid
state, all 121 actions ("DQN(λ) alone"), and, as an option, the previous action's neighbours.

One integer names a set (the replay memory stores it as ``next_set``, so that a λ-return's
max over the next state's actions can be recomputed at every refresh); :meth:`ActionSets.mask`
turns a batch of them into boolean masks over the 121 actions.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import torch

from gp.state import state_space
from harness.robot.actions import (
    N_ACTIONS,
    SMALL_ACTIONS,
    nearest_action,
    neighbours_of_actions,
)

if TYPE_CHECKING:
    from gp.table import ActionTable


class ActionSets:
    """Per state, which of the 121 actions DQN(λ) may choose (a boolean mask per set).

    A set is named by one integer (stored in the replay memory as ``next_set``): the table's
    grid state (or 0 without a table), and with ``neighbourhood="previous"`` also the
    previous action k: index = grid_state · 121 + k, the mask the table's set joined with the
    previous action's neighbours and the small actions (no change, one level on one axis;
    without a table: these alone)."""

    def __init__(self, table: ActionTable | None, neighbourhood: str = "") -> None:
        self.table = table
        self.neighbourhood = neighbourhood
        self.space = "all" if table is None else state_space(table.state_names)
        if table is None:
            base = torch.ones((1, N_ACTIONS), dtype=torch.bool)
            if neighbourhood:
                base = torch.zeros((1, N_ACTIONS), dtype=torch.bool)
        else:
            base = torch.zeros((table.n_states, N_ACTIONS), dtype=torch.bool)
            for i in range(table.n_states):
                base[i, torch.from_numpy(table.reduced_set(i).astype(np.int64))] = True
        self.base = base
        self.around = None
        if neighbourhood:
            # the previous action's neighbours, and always the no-change action and one
            # level on each axis alone, so that the offset can stop from any rate
            around = neighbours_of_actions()
            around[:, list(SMALL_ACTIONS)] = True
            self.around = torch.from_numpy(around)
        self._members: dict[int, np.ndarray] = {}

    @property
    def n_sets(self) -> int:
        return len(self.base) * (N_ACTIONS if self.around is not None else 1)

    def mask(self, index: torch.Tensor) -> torch.Tensor:
        """The masks of the sets ``index`` (a tensor of set indices)."""
        if self.around is None:
            return self.base[index]
        return self.base[index // N_ACTIONS] | self.around[index % N_ACTIONS]

    @property
    def masks(self) -> torch.Tensor:
        """Every set's mask (tests; built on demand)."""
        return self.mask(torch.arange(self.n_sets))

    def members_of(self, index: int) -> np.ndarray:
        """The actions of set ``index``: a table's set in its own order, others ascending."""
        found = self._members.get(index)
        if found is None:
            if self.around is None and self.table is not None:
                # the table's own order (exploration draws by position, ties go to the first)
                found = self.table.reduced_set(index).astype(np.int64)
            else:
                found = np.flatnonzero(self.mask(torch.tensor([index]))[0].numpy())
            self._members[index] = found
        return found

    @property
    def members(self) -> _Members:
        return _Members(self)

    def index(self, x: np.ndarray) -> int:
        """Which set applies to X: the nearest grid state of the table's state, read from X
        (``paper``: [q_Ap, q̇_Ap, q_Ar, q̇_Ar]; ``cop``: [ē_x, q_Ap, ē_y, q_Ar]), and with
        ``neighbourhood`` the previous action read from X's a_prev."""
        if self.table is None:
            grid = 0
        elif self.space == "paper":
            grid = self.table.nearest_state(x[2:6])
        else:
            grid = self.table.nearest_state(np.array([x[6], x[2], x[7], x[4]]))
        if self.around is None:
            return grid
        return grid * N_ACTIONS + nearest_action(x[8], x[9])


class _Members:
    """``sets.members[i]``: the actions of set i (computed on first use)."""

    def __init__(self, sets: ActionSets) -> None:
        self.sets = sets

    def __getitem__(self, index: int) -> np.ndarray:
        return self.sets.members_of(int(index))


__all__ = ["ActionSets"]

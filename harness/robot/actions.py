"""The action space of the ankle-offset controllers: one definition for ``controller/`` and ``gp/``.

An action a = [Δq_Ap, Δq_Ar] (rad) is a *change* of the ankle offset o = [o_p, o_r] per
decision; the paper gives its range and count, 11 levels per axis in [−0.1, 0.1] rad, 121
pairs. The learned controllers' levels are spaced evenly; :func:`action_levels` gives
spacings denser near zero (``docs/decisions.md``, "The action path at 0.1 s", measures
both). The pairs are pitch-major: index =
11 · i_pitch + i_roll.

What else fixes the action path:

* the decision interval, :data:`DECISION_INTERVAL` by default (the paper does not state its
  control period; a controller's parameter ``decision_interval``), over which a decision's
  change is spread at the 10 ms servo cycle (:mod:`controller.discrete`);
* the IK family (:class:`IKFamily`, the parameter ``ik``) through which the offset drives the
  10 joints; the IK itself is :mod:`controller.ik`'s.

The HGP tables (:mod:`gp.table`) record the actions, decision interval and IK family they were
made with, and the learned controllers refuse others. This module imports nothing from
``controller/`` or ``gp/``, so both take the action space from below them.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np

ACTION_LIMIT = 0.1  # rad, largest |Δq| of an action (paper: 11 levels in [-0.1, 0.1])
ACTION_LEVELS = np.linspace(-ACTION_LIMIT, ACTION_LIMIT, 11)
# The 121 discrete actions as (Δq_Ap, Δq_Ar) pairs, pitch-major: index = 11 * i_pitch + i_roll.
ACTIONS = np.array([(p, r) for p in ACTION_LEVELS for r in ACTION_LEVELS])
N_ACTIONS = len(ACTIONS)
NO_CHANGE = int(np.flatnonzero((ACTIONS == 0.0).all(axis=1))[0])
# the no-change action and the smallest change (one level) on each axis alone
SMALL_ACTIONS: tuple[int, ...] = (
    NO_CHANGE,
    NO_CHANGE - len(ACTION_LEVELS),  # pitch −1 level
    NO_CHANGE + len(ACTION_LEVELS),  # pitch +1 level
    NO_CHANGE - 1,  # roll −1 level
    NO_CHANGE + 1,  # roll +1 level
)

DECISION_INTERVAL = 0.1  # s, default: see docs/decisions.md, "A decision interval"


class IKFamily(IntEnum):
    """How the ankle offset drives the 10 joints (:func:`controller.ik.ik_targets`)."""

    PARALLEL = 0
    LEVEL = 1


IK_FAMILIES: tuple[int, ...] = tuple(int(f) for f in IKFamily)


def action_levels(exponent: float = 1.0) -> np.ndarray:
    """11 levels in [−ACTION_LIMIT, ACTION_LIMIT]: ACTION_LIMIT · sign(x)·|x|^exponent of 11
    evenly spaced x in [−1, 1]. Exponent 1 is :data:`ACTION_LEVELS` itself (the learned
    controllers' levels); above 1 the levels crowd toward zero (2: 0, ±0.004, ±0.016, ±0.036,
    ±0.064, ±0.1 rad), finer where the robot stands and as coarse at the ends."""
    if exponent == 1.0:
        return ACTION_LEVELS
    x = np.linspace(-1.0, 1.0, len(ACTION_LEVELS))
    return ACTION_LIMIT * np.sign(x) * np.abs(x) ** exponent


def nearest_action(pitch: float, roll: float) -> int:
    """The index of the action nearest to the change [pitch, roll] (rad), level by level."""
    i = int(np.abs(ACTION_LEVELS - pitch).argmin())
    j = int(np.abs(ACTION_LEVELS - roll).argmin())
    return i * len(ACTION_LEVELS) + j


def neighbours_of_actions() -> np.ndarray:
    """[121, 121] bool: row k holds action k and every action within one level of it on
    each axis (3 × 3 inside the grid, fewer at its edges)."""
    n = len(ACTION_LEVELS)
    ip, ir = np.divmod(np.arange(N_ACTIONS), n)
    return (np.abs(ip[:, None] - ip[None, :]) <= 1) & (np.abs(ir[:, None] - ir[None, :]) <= 1)


__all__ = [
    "ACTIONS",
    "ACTION_LEVELS",
    "ACTION_LIMIT",
    "DECISION_INTERVAL",
    "IK_FAMILIES",
    "NO_CHANGE",
    "N_ACTIONS",
    "SMALL_ACTIONS",
    "IKFamily",
    "action_levels",
    "nearest_action",
    "neighbours_of_actions",
]

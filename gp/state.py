"""What the HGP table is indexed by: its 4-D state, and how a controller computes it.

Two state spaces, named by the table (``ActionTable.state_names``):

* ``paper``: s = [q_Ap, q̇_Ap, q_Ar, q̇_Ar], the filtered ankle angles and rates (the paper's
  s_HGP, entries 2..5 of the 6-D state S).
* ``cop``: s = [ē_x, q_Ap, ē_y, q_Ar], the low-passed CoP error per axis beside the filtered
  ankle angle of the axis that moves it. With stiff servos the ankle angles alone are the
  controller's own offset, so a table on ``paper`` cannot see where the CoP is; the CoP error
  is what the cost (Eq. 9) scores. It is low-passed because one ankle change first moves
  the CoP the "wrong" way for a few tenths of a second (``docs/decisions.md``, "The CoP
  error as HGP state"): the raw error at a decision is mostly the transient of the last one.

The low-pass is ankle-pd's (:mod:`controller.ankle_pd`), advanced at every communication
step h with the filtered CoP error e = CoP − CoP_desired::

    ē[k+1] = ē[k] + h/(T + h) · (e[k] − ē[k])       (held while the CoP is undefined)

from ē = 0 at the start of a trial. The data collection (:mod:`gp.collect`) runs the same
recursion over the recorded steps (:func:`lowpass_cop_error`), so the tuples and the
controller see the same ē.
"""

from __future__ import annotations

import numpy as np

from controller.ankle_pd import DEFAULT_GAINS, lowpass_error
from harness.common.errors import HarnessError

PAPER_STATE = ("q_ap", "qd_ap", "q_ar", "qd_ar")
COP_STATE = ("cop_err_lp_x", "q_ap", "cop_err_lp_y", "q_ar")
STATE_SPACES: dict[str, tuple[str, ...]] = {"paper": PAPER_STATE, "cop": COP_STATE}
COP_TIME_CONSTANT = DEFAULT_GAINS.error_time_constant  # s, ankle-pd's error low-pass


def state_space(names: tuple[str, ...] | list[str]) -> str:
    """The name of the state space whose dimension names are ``names``."""
    for key, value in STATE_SPACES.items():
        if tuple(names) == value:
            return key
    known = "; ".join(f"{k}: {', '.join(v)}" for k, v in STATE_SPACES.items())
    raise HarnessError(f"HGP state {', '.join(names)} is not a known state space ({known})")


def lowpass_cop_error(
    errors: np.ndarray, valid: np.ndarray, step: float, time_constant: float
) -> np.ndarray:
    """ē after each of ``(n, 2)`` CoP errors, one per communication step (the recursion of
    the module text; a step with ``valid`` false holds ē)."""
    out = np.empty((len(errors), 2))
    e_bar = np.zeros(2)
    for k, (error, ok) in enumerate(zip(np.asarray(errors, dtype=float), valid, strict=True)):
        if ok:
            e_bar = lowpass_error(e_bar, error, step, time_constant)
        out[k] = e_bar
    return out


class StateReader:
    """The table's state from the controller's 6-D state S, one communication step at a time.

    Call :meth:`reset` at the start of a trial, :meth:`advance` at every step (it keeps the
    low-pass of the ``cop`` state) and :meth:`vector` at a decision.
    """

    def __init__(self, names: tuple[str, ...], time_constant: float = COP_TIME_CONSTANT) -> None:
        self.space = state_space(names)
        if not time_constant > 0:
            raise HarnessError(f"CoP low-pass time constant {time_constant!r} s must be > 0")
        self.time_constant = float(time_constant)
        self.e_bar = np.zeros(2)

    def reset(self) -> None:
        self.e_bar = np.zeros(2)

    def advance(
        self, state: np.ndarray, cop_valid: bool, desired: tuple[float, float], step: float
    ) -> None:
        self.e_bar = self.advanced(state, cop_valid, desired, step)

    def advanced(
        self, state: np.ndarray, cop_valid: bool, desired: tuple[float, float], step: float
    ) -> np.ndarray:
        """ē after one more step with ``state``, without keeping it (what :meth:`advance`
        would store)."""
        if self.space == "cop" and cop_valid:
            error = np.array([state[0] - desired[0], state[1] - desired[1]])
            return lowpass_error(self.e_bar, error, step, self.time_constant)
        return self.e_bar

    def vector(self, state: np.ndarray) -> np.ndarray:
        if self.space == "paper":
            return np.asarray(state[2:6], dtype=float)
        return np.array([self.e_bar[0], state[2], self.e_bar[1], state[4]])


__all__ = [
    "COP_STATE",
    "COP_TIME_CONSTANT",
    "PAPER_STATE",
    "STATE_SPACES",
    "StateReader",
    "lowpass_cop_error",
    "state_space",
]

"""The paper's reward (Section 4.1), defined once for DQN(λ) and for the trial logs.

* −10 at a fall;
* +10 while the CoP is inside the stable region S_s: the desired CoP ± 0.005 m fore-aft
  (x) and ± 0.010 m lateral (y) (the paper's X ± 0.01, Y ± 0.005 in its frame, whose X is y here);
* otherwise exp(−½ (S − S_d)ᵀ Ψ⁻¹ (S − S_d)) with Ψ = 0.5·I.

The CoP error enters that term in units of ``cop_unit`` metres (the paper's: 1, metres).
In metres the term stays above 0.97 at every error a standing robot shows, so DQN(λ)'s
quick preset measures it in centimetres (``DQNConfig.cop_unit``, docs/decisions.md).

S_d holds the desired CoP and zero ankle rates. The ankle angles are not part of it: the
paper leaves them out of the desired state because they have to follow the platform's tilt
("joint angles were not considered as part of the desired state"), and asks only that the
rates be small.
"""

from __future__ import annotations

import numpy as np

STABLE_HALF_WIDTHS_M: tuple[float, float] = (0.005, 0.010)  # fore-aft x, lateral y
REWARD_FALL = -10.0
REWARD_STABLE = 10.0
PSI = 0.5  # Ψ = 0.5·I of the Gaussian term


def in_stable_region(dx: np.ndarray | float, dy: np.ndarray | float) -> np.ndarray | bool:
    """Whether a CoP error (dx fore-aft, dy lateral, m) is inside the stable region."""
    return (np.abs(dx) <= STABLE_HALF_WIDTHS_M[0]) & (np.abs(dy) <= STABLE_HALF_WIDTHS_M[1])


def rewards(
    dx: np.ndarray | float,
    dy: np.ndarray | float,
    qd_ap: np.ndarray | float,
    qd_ar: np.ndarray | float,
    fallen: np.ndarray | bool,
    psi: float = PSI,
    stable: float = REWARD_STABLE,
    fall: float = REWARD_FALL,
    cop_unit: float = 1.0,
) -> np.ndarray:
    """The reward of arriving in each state (arrays of equal length, or scalars)."""
    ux, uy = dx / cop_unit, dy / cop_unit
    d2 = ux * ux + uy * uy + qd_ap * qd_ap + qd_ar * qd_ar
    r = np.exp(-0.5 * d2 / psi)
    r = np.where(in_stable_region(dx, dy), stable, r)
    return np.where(fallen, fall, r)


def reward(
    dx: float,
    dy: float,
    qd_ap: float,
    qd_ar: float,
    psi: float = PSI,
    stable: float = REWARD_STABLE,
    cop_unit: float = 1.0,
) -> float:
    """:func:`rewards` of one state that has not fallen, as a float: the same operations in
    the same order on Python floats, and NumPy's exp, so the same value bit for bit
    (tested), without NumPy's cost per call on scalars (an environment's every step)."""
    if abs(dx) <= STABLE_HALF_WIDTHS_M[0] and abs(dy) <= STABLE_HALF_WIDTHS_M[1]:
        return stable
    ux, uy = dx / cop_unit, dy / cop_unit
    d2 = ux * ux + uy * uy + qd_ap * qd_ap + qd_ar * qd_ar
    return float(np.exp(-0.5 * d2 / psi))


__all__ = ["PSI", "REWARD_FALL", "REWARD_STABLE", "STABLE_HALF_WIDTHS_M", "in_stable_region",
           "reward", "rewards"]  # fmt: skip

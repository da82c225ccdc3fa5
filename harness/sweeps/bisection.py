"""The arithmetic of the magnitude search (:mod:`harness.sweeps.magnitude`), on its own.

The search and the check of a resumed folder (:mod:`harness.sweeps.tables`) must agree to the
last bit on which magnitudes a search can probe, so both take them from here.
:data:`MIN_TOL_DEG` bounds the tolerance: below about 1e-9 deg the rounded midpoint stops
moving and the search would probe the same magnitude for ever.
"""

from __future__ import annotations

import math

# Midpoints are rounded to this many decimals: they are trial ids' digits and dictionary keys.
DECIMALS = 10
# The finest tolerance a search accepts (deg): far below what the platform resolves, far above
# where rounding to DECIMALS stalls the bisection.
MIN_TOL_DEG = 0.001


def midpoint(low: float, high: float) -> float:
    """The next magnitude between the largest passing and the smallest failing one."""
    return round((low + high) / 2, DECIMALS)


def max_probes(max_deg: float, tol_deg: float) -> int:
    """Upper bound of the probes of one cell: the top, the bisection, the zero check."""
    return 1 + max(0, math.ceil(math.log2(max_deg / tol_deg))) + 1


def can_probe(magnitude: float, max_deg: float, tol_deg: float) -> bool:
    """Whether a search between 0 and ``max_deg`` to ``tol_deg`` can ever probe ``magnitude``.

    The probes are the top, 0 and the nodes of the bisection tree of [0, ``max_deg``]: walk
    down the one branch ``magnitude`` lies on, as the search would.
    """
    if magnitude in (0.0, max_deg):
        return True
    low, high = 0.0, max_deg
    while high - low > tol_deg:
        mid = midpoint(low, high)
        if magnitude == mid:
            return True
        if not low < mid < high:  # rounding stalled (a tolerance far below MIN_TOL_DEG)
            return False
        low, high = (low, mid) if magnitude < mid else (mid, high)
    return False

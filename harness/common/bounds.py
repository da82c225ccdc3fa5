"""Upper bounds of the counts and seeds every command takes, stated once.

A count without a bound turns a typo into an allocation that fills the memory or a run that
never ends; a seed beyond 2³¹ − 1 does not fit the FMI Integer port that carries it to the
sensors and the controller. The sweeps' own bounds (seeds per cell, trials per sweep,
workers) are in :mod:`harness.sweeps.limits`, which takes the seed's from here.
"""

from __future__ import annotations

from harness.common.errors import ParameterError

# The seed is an FMI Integer parameter (32-bit, signed) of the controller and the sensors.
MAX_SEED = 2**31 - 1
MAX_EPISODES = 1_000_000  # episodes of one training run (the paper's Fig. 4: 322)
MAX_DECISIONS = 100_000_000  # decisions (steps) of one training run's budget


def check_seed(value: int, name: str = "seed") -> int:
    """A seed: 0 to MAX_SEED; a :class:`ParameterError` naming ``name`` otherwise."""
    if value < 0:
        raise ParameterError("{" + name + "} {value!r} must be >= 0", name, value=value)
    if value > MAX_SEED:
        raise ParameterError(
            "{" + name + "} {value!r} is too large; seeds are at most {top} (an FMI Integer)",
            name,
            value=value,
            top=MAX_SEED,
        )
    return value


def check_count(value: int, name: str, top: int, low: int = 1) -> int:
    """A count from ``low`` to ``top``; a :class:`ParameterError` naming ``name`` otherwise."""
    if value < low:
        raise ParameterError(
            "{" + name + "} {value!r} must be >= {low}", name, value=value, low=low
        )
    if value > top:
        raise ParameterError(
            "{" + name + "} {value!r} is too large; at most {top}", name, value=value, top=top
        )
    return value


__all__ = ["MAX_DECISIONS", "MAX_EPISODES", "MAX_SEED", "check_count", "check_seed"]

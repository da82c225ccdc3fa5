"""The largest sizes a sweep accepts: stated here, in the messages that refuse them, and in
the README, and checked before a list is built, a worker started or a folder made.

Without them a typo is expensive: ``--seeds 1000000000`` builds a list of a billion seeds
and runs out of memory, ``--workers 100000`` starts a hundred thousand plants, and a grid of
two 100 000-point axes is ten billion trials. The bounds are far above any sweep of the paper
(its largest, Fig. 9, is about 9 000 trials) and keep what a sweep holds in memory small: its
bookkeeping is about 1.4 kB per trial, 135 MB at :data:`MAX_TRIALS`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from harness.common.bounds import MAX_SEED
from harness.common.cpus import cpu_count
from harness.common.errors import ParameterError
from harness.sweeps import ranges

MAX_SEEDS = 10_000  # seeds per cell
MAX_TRIALS = 100_000  # trials of one sweep; a magnitude search counts every probe it may take
MAX_SAMPLES = 10_000  # CoP samples per trial
MAX_SAMPLE_ROWS = 1_000_000  # rows of cop_samples.csv, which the sweep reads whole at its end
# Local workers (processes, a LocalCluster) per CPU: each holds its own plant (some 250 MB);
# beyond one per CPU they only take turns, so four is already generous.
MAX_WORKERS_PER_CPU = 4
MAX_CONNECT_TIMEOUT_S = 3600.0
MAX_COARSE_STEP = ranges.MAX_POINTS  # a lattice step beyond the longest axis means nothing


def _error(template: str, names: str | tuple[str, ...], **values: object) -> ParameterError:
    """A :class:`ParameterError` naming ``names`` (``%s`` in ``template``, in order)."""
    names = (names,) if isinstance(names, str) else names
    return ParameterError(template % tuple(f"{{{n}}}" for n in names), *names, **values)


def _joined(names: Sequence[str]) -> str:
    """``%s``, ``%s and %s``, ``%s, %s and %s``: the template of a list of parameters."""
    return " and ".join(filter(None, [", ".join(["%s"] * (len(names) - 1)), "%s"]))


def check_seed_count(
    count: int, first: int, count_name: str = "seeds", first_name: str = "first_seed"
) -> None:
    """``count`` consecutive seeds from ``first``: 1 to MAX_SEEDS of them, none above MAX_SEED
    (checked before the list is built)."""
    if count < 1:
        raise _error("%s {count} must be >= 1", count_name, count=count)
    if count > MAX_SEEDS:
        raise _error(
            "%s {count} is too many; at most {top} seeds per cell", count_name,
            count=count, top=MAX_SEEDS,
        )  # fmt: skip
    if first < 0:
        raise _error("%s {first} must be >= 0", first_name, first=first)
    if first + count - 1 > MAX_SEED:
        raise _error(
            "%s {first} with %s {count} ends at seed {last}; seeds are at most {top} "
            "(an FMI Integer)", (first_name, count_name),
            first=first, count=count, last=first + count - 1, top=MAX_SEED,
        )  # fmt: skip


def check_seed_list(seeds: Sequence[int]) -> None:
    """A list of seeds given as such (the library's ``seeds``): 1 to MAX_SEEDS, each 0 to
    MAX_SEED."""
    if not seeds:
        raise _error("%s is empty; give one seed or more", "seeds")
    if len(seeds) > MAX_SEEDS:
        raise _error(
            "%s has {n} seeds; at most {top} per cell", "seeds", n=len(seeds), top=MAX_SEEDS
        )
    bad = [s for s in (min(seeds), max(seeds)) if not 0 <= s <= MAX_SEED]
    if bad:
        raise _error(
            "%s: seed {seed} is out of range; allowed: 0 to {top}", "seeds",
            seed=bad[0], top=MAX_SEED,
        )  # fmt: skip


def check_workers(workers: int | None, local: bool = True) -> None:
    """At least one worker; for workers on this machine, at most MAX_WORKERS_PER_CPU per CPU."""
    if workers is None:
        return
    if workers < 1:
        raise _error("%s {n} must be >= 1", "workers", n=workers)
    cpus = cpu_count()
    top = MAX_WORKERS_PER_CPU * cpus
    if local and workers > top:
        raise _error(
            "%s {n} is too many for this machine; at most {top} ({per} per CPU, {cpus} CPUs)",
            "workers", n=workers, top=top, per=MAX_WORKERS_PER_CPU, cpus=cpus,
        )  # fmt: skip


def check_trials(factors: Sequence[tuple[str, str, int]]) -> int:
    """The trials of a sweep, the product of ``factors`` (parameter, what it counts, count):
    refused above MAX_TRIALS, naming the parameters that make it."""
    total = math.prod(count for _, _, count in factors)
    if total > MAX_TRIALS:
        names = tuple(dict.fromkeys(p for p, _, _ in factors))
        product = " × ".join(f"{count} {what}" for _, what, count in factors)
        raise _error(
            "{product} = {total} trials (from " + _joined(names) + "); at most {top} in one "
            "sweep: fewer seeds or a coarser grid", names,
            product=product, total=total, top=MAX_TRIALS,
        )  # fmt: skip
    return total


def check_samples(samples: int, trials: int, name: str = "samples") -> None:
    """CoP samples per trial: 1 to MAX_SAMPLES, and at most MAX_SAMPLE_ROWS in the sweep."""
    check_count(samples, name, MAX_SAMPLES)
    if samples * trials > MAX_SAMPLE_ROWS:
        raise _error(
            "%s {n} × {trials} trials = {total} CoP samples; at most {top} in one sweep", name,
            n=samples, trials=trials, total=samples * trials, top=MAX_SAMPLE_ROWS,
        )  # fmt: skip


def check_count(value: int, name: str, top: int, low: int = 1) -> int:
    """A count option between ``low`` and ``top``."""
    if not low <= value <= top:
        raise _error(
            "%s {value} is out of range; allowed: {low} to {top}", name,
            value=value, low=low, top=top,
        )  # fmt: skip
    return value


def check_seconds(value: float, name: str, top: float) -> float:
    """A positive number of seconds, at most ``top``."""
    if not math.isfinite(value) or value <= 0 or value > top:
        raise _error(
            "%s {value} s is out of range; allowed: more than 0, up to {top:g} s", name,
            value=f"{value:g}", top=top,
        )  # fmt: skip
    return value

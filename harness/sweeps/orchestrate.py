"""A whole sweep: open its folder and executor, run the trials, write the tables and plots.

What ``harness bandwidth``, ``harness magnitude``, ``harness frequency-scan`` and the
experiments of ``harness reproduce`` share: :class:`SweepOptions` (controller, seeds, trial
length, folder, executor) and :func:`run_sweep`, which runs one sweep into a new folder
(``out``) or continues one (``resume``, see :mod:`harness.sweeps.store`) and returns a
:class:`SweepResult`. :func:`bandwidth`, :func:`magnitude` and :func:`frequency_scan` are the
three sweeps with their tables and plots; they print nothing (the CLI reports the result).
"""

from __future__ import annotations

import contextlib
import math
import signal
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from harness.common.errors import HarnessError
from harness.sweeps import limits, ranges
from harness.sweeps.bisection import MIN_TOL_DEG, max_probes
from harness.trials.scenario import MAX_DURATION_S

EXECUTORS = ("serial", "process", "dask")
LOG_TRIALS = ("none", "failed", "all")


@dataclass
class SweepOptions:
    """The settings every sweep has: what runs, how long, where the trials run and are written.

    ``controller`` is a registered name (with parameters, ``name:key=value``) or an FMU path;
    ``seeds`` the seeds of every cell; ``duration`` the trial length (s; None: one period of
    the slowest axis, at least 10 s, at most ``max_duration``); ``out`` a new folder or
    ``resume`` one to continue; ``executor`` ``serial``, ``process`` or ``dask`` (at
    ``scheduler``, or a local cluster) with ``workers`` workers (None: every core);
    ``log_trials`` writes ``<folder>/logs/<trial id>.mcap`` for no, the failed or all trials.
    """

    controller: str = "hold"
    seeds: list[int] = field(default_factory=lambda: [0])
    duration: float | None = None
    max_duration: float = 60.0
    out: Path | None = None
    resume: Path | None = None
    executor: str = "process"
    workers: int | None = None
    scheduler: str | None = None
    connect_timeout: float = 10.0
    log_trials: str = "none"
    quiet: bool = False

    def __post_init__(self) -> None:
        self.seeds = [int(s) for s in self.seeds]
        if not self.seeds or min(self.seeds) < 0:
            raise HarnessError(f"seeds = {self.seeds!r}: give one seed or more, each >= 0")
        if self.executor not in EXECUTORS:
            raise HarnessError(f"executor = {self.executor!r}; allowed: {', '.join(EXECUTORS)}")
        if self.log_trials not in LOG_TRIALS:
            raise HarnessError(
                f"log_trials = {self.log_trials!r}; allowed: {', '.join(LOG_TRIALS)}"
            )
        if self.workers is not None and self.workers < 1:
            raise HarnessError(f"workers = {self.workers!r} must be >= 1")
        if self.scheduler is not None and self.executor != "dask":
            raise HarnessError("scheduler needs executor = 'dask'")
        limits.check_seed_list(self.seeds)
        # Workers of an existing cluster are that cluster's; local ones share this machine.
        limits.check_workers(self.workers, local=self.scheduler is None)
        if self.duration is not None:
            self.duration = ranges.positive(float(self.duration), "duration")
        self.max_duration = ranges.positive(float(self.max_duration), "max_duration")
        limits.check_seconds(self.max_duration, "max_duration", MAX_DURATION_S)
        self.connect_timeout = ranges.positive(float(self.connect_timeout), "connect_timeout")
        limits.check_seconds(self.connect_timeout, "connect_timeout", limits.MAX_CONNECT_TIMEOUT_S)
        self.out = None if self.out is None else Path(self.out)
        self.resume = None if self.resume is None else Path(self.resume)

    def config(self) -> dict[str, Any]:
        """The part of the configuration that decides the results (checked on resume)."""
        return {
            "controller": self.controller,
            "seeds": self.seeds,
            "duration_s": self.duration,
            "max_duration_s": self.max_duration,
        }

    def seeds_label(self) -> str:
        """``1 seed`` or ``N seeds``, for plot titles."""
        n = len(self.seeds)
        return f"{n} seed" if n == 1 else f"{n} seeds"


@dataclass
class SweepResult:
    """What a finished sweep left in its folder ``root``.

    ``table`` is what the sweep computed (cells.csv's rows as a DataFrame, for most);
    ``trials`` the count of trials in the folder, ``trials_run`` those run now and
    ``trials_reused`` those found there; ``errors`` the trial rows that ended with an error;
    ``written`` the files written.
    """

    command: str
    controller: str
    root: Path
    table: Any
    trials: int
    trials_run: int
    trials_reused: int
    errors: list[dict[str, Any]]
    written: list[Path]

    @property
    def all_failed(self) -> bool:
        """Every trial ended with an error: the map says nothing about the controller."""
        return bool(self.trials) and len(self.errors) == self.trials


def grid_for(
    options: SweepOptions, fxs: Sequence[float], fys: Sequence[float], mx: float, my: float
) -> Any:
    """The :class:`harness.sweeps.bandwidth.Grid` of these frequencies and magnitudes."""
    from harness.sweeps.bandwidth import Grid

    return Grid(
        tuple(fxs),
        tuple(fys),
        mx,
        my,
        tuple(options.seeds),
        options.controller,
        options.duration,
        options.max_duration,
    )


def check_size(
    options: SweepOptions, cells: Sequence[tuple[str, str, int]], probes: int = 1
) -> int:
    """The trials a sweep may run (``cells``: its grid's axes as (parameter, what, count);
    ``probes``: the magnitudes a search may try per cell); refused above
    :data:`~harness.sweeps.limits.MAX_TRIALS` before anything is built or written."""
    factors = [*cells, ("seeds", "seeds", len(options.seeds))]
    if probes > 1:
        factors.append(("tol_deg", "probes", probes))
    return limits.check_trials(factors)


@contextlib.contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """SIGTERM ends a sweep like Ctrl-C: the folder is left valid and marked interrupted."""

    def handler(signum: int, frame: object) -> None:
        raise KeyboardInterrupt

    try:
        previous = signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def run_sweep(
    command: str,
    options: SweepOptions,
    config: dict[str, Any],
    drive: Callable[[Any], Any],
    finish: Callable[[Any, Any], list[Path]],
    cop_samples: int = 0,
) -> SweepResult:
    """Open the folder and the executor, run ``drive(runner)``, write tables and plots.

    ``finish(store, result)`` writes cells.csv and the plots and returns the files written.
    The folder is left valid on an error or an interrupt (marked so in the manifest).
    """
    from harness.common.outputs import check_writable
    from harness.sweeps.executors import make_executor
    from harness.sweeps.progress import Progress
    from harness.sweeps.runner import Runner
    from harness.sweeps.store import (
        SweepStore,
        argv_text,
        check_resume,
        check_target,
        no_space,
        no_space_error,
    )
    from harness.sweeps.worker import WorkOptions
    from harness.trials.trial import check_controllers

    config = {**options.config(), **config}
    # what every trial's start would refuse (ik = 2, a missing table): one error, no folder
    check_controllers(options.controller)
    root, resuming = check_target(options.out, options.resume)
    check_writable(root, "resume" if resuming else "out")
    if resuming:
        check_resume(root, command, config)  # the manifest and the tables, before any start
    work = WorkOptions(log_trials=options.log_trials, cop_samples=cop_samples)
    executor = make_executor(
        options.executor, options.workers, work, options.scheduler, options.connect_timeout
    )
    aborted = True
    store = None
    try:
        executor.start()  # an unreachable scheduler fails here, before the folder is touched
        if resuming:
            store = SweepStore.resume(root, command, config)
        else:
            store = SweepStore.create(root, command, config, options.seeds, argv_text())
        with store, _sigterm_as_interrupt():
            progress = Progress(quiet=options.quiet, description=command)
            runner = Runner(store, executor, progress)
            store.start_run(
                {"executor": executor.name, "workers": executor.workers, "argv": argv_text()}
            )
            try:
                result = drive(runner)
                progress.close()
                executor.close()
                aborted = False
                store.finalize_tables()
                written = finish(store, result)
            except KeyboardInterrupt:
                progress.close()
                store.end_run("interrupted", runner.summary())
                raise
            except BaseException as exc:
                progress.close()
                if no_space(exc):
                    store.record_no_space(runner.summary())
                    raise no_space_error(root, store, resuming) from None
                store.end_run("failed", {**runner.summary(), "error": repr(exc)})
                raise
            store.end_run("complete", runner.summary())
    except OSError as exc:  # the disk filled while the folder was made or opened
        if not no_space(exc):
            raise
        if store is not None:
            store.record_no_space({})
        raise no_space_error(root, store, resuming) from None
    finally:
        if aborted:
            executor.close(abort=True)
    s = runner.summary()
    errors = [row for row in store.known.values() if row.get("status", "ok") != "ok"]
    return SweepResult(
        command=command,
        controller=options.controller,
        root=root,
        table=result,
        trials=len(store.known),
        trials_run=s["trials_run"],
        trials_reused=s["trials_reused"],
        errors=errors,
        written=written,
    )


# ---- the three sweeps -----------------------------------------------------------------------
def frequency_list(values: str | Sequence[float], name: str) -> list[float]:
    """Frequencies (Hz) as ``start:stop:step``, a comma list or numbers: sorted, unique."""
    if isinstance(values, str):
        return ranges.frequencies(values, name)
    return ranges.frequencies(",".join(repr(float(v)) for v in values), name)


def one_magnitude(value: str | float, name: str) -> float:
    """One magnitude (deg), checked."""
    return ranges.magnitude(value if isinstance(value, str) else repr(float(value)), name)


def bandwidth(
    options: SweepOptions,
    fx: str | Sequence[float],
    fy: str | Sequence[float],
    mx: float = 20.0,
    my: float = 20.0,
    adaptive: bool = False,
    coarse_step: int = 4,
    command: str = "bandwidth",
) -> SweepResult:
    """Success rate per (f_x, f_y) cell at fixed magnitudes (the paper's Fig. 8).

    Writes trials.csv, cells.csv, manifest.json and bandwidth.png into the folder; with
    ``adaptive``, refines only near the 100 % boundary from a lattice of every
    ``coarse_step``-th frequency.
    """
    fxs, fys = frequency_list(fx, "fx"), frequency_list(fy, "fy")
    mx, my = one_magnitude(mx, "mx"), one_magnitude(my, "my")
    if coarse_step < 1:
        raise HarnessError(f"coarse_step = {coarse_step!r} must be >= 1")
    limits.check_count(coarse_step, "coarse_step", limits.MAX_COARSE_STEP)
    check_size(options, [("fx", "f_x", len(fxs)), ("fy", "f_y", len(fys))])
    grid = grid_for(options, fxs, fys, mx, my)
    config: dict[str, Any] = {
        "fx_hz": fxs, "fy_hz": fys, "mx_deg": mx, "my_deg": my, "adaptive": adaptive
    }  # fmt: skip
    if adaptive:
        config["coarse_step"] = coarse_step

    def drive(runner: Any) -> Any:
        if adaptive:
            from harness.sweeps.adaptive import AdaptiveMap

            return AdaptiveMap(grid, coarse_step).run(runner)
        from harness.sweeps.bandwidth import run_full

        return run_full(runner, grid)

    def finish(store: Any, cells: Any) -> list[Path]:
        from harness.common.io import write_csv_atomic
        from harness.reports.plots import bandwidth_map

        written = [write_csv_atomic(cells, store.root / "cells.csv")]
        title = (
            f"{options.controller}: success rate, $m_x$ = {mx:g}°, $m_y$ = {my:g}°, "
            f"{options.seeds_label()}" + (" (adaptive)" if adaptive else "")
        )
        written.append(bandwidth_map(cells, store.root / "bandwidth.png", title))
        return [store.root / "trials.csv", *written, store.root / "manifest.json"]

    return run_sweep(command, options, config, drive, finish)


def magnitude(
    options: SweepOptions,
    axis: str,
    fx: str | Sequence[float],
    fy: str | Sequence[float],
    other_deg: float = 20.0,
    tol_deg: float = 0.5,
    max_deg: float = 60.0,
    command: str = "magnitude",
) -> SweepResult:
    """Per cell, the largest magnitude on ``axis`` (pitch or roll) with 100 % success (Fig. 9).

    Found by bisection between 0 and ``max_deg`` to ``tol_deg``, the other axis at
    ``other_deg``. Writes trials.csv, cells.csv, manifest.json, magnitude_<axis>.png and
    magnitude_<axis>_3d.png.
    """
    from harness.sweeps.magnitude import AXES, MagnitudeConfig, run_search

    if axis not in AXES:
        raise HarnessError(f"axis = {axis!r}; allowed: {', '.join(AXES)}")
    fxs, fys = frequency_list(fx, "fx"), frequency_list(fy, "fy")
    other, tol, top = search_magnitudes(other_deg, tol_deg, max_deg)
    check_size(options, [("fx", "f_x", len(fxs)), ("fy", "f_y", len(fys))], max_probes(top, tol))
    search = MagnitudeConfig(axis=axis, other_deg=other, tol_deg=tol, max_deg=top)
    grid = grid_for(options, fxs, fys, math.nan, math.nan)
    config = {
        "axis": axis,
        "fx_hz": fxs,
        "fy_hz": fys,
        "other_deg": other,
        "tol_deg": tol,
        "max_deg": top,
    }

    def finish(store: Any, cells: Any) -> list[Path]:
        from harness.common.io import write_csv_atomic
        from harness.reports.plots import magnitude_maps

        written = [write_csv_atomic(cells, store.root / "cells.csv")]
        other_name = "m_x" if axis == "pitch" else "m_y"
        title = (
            f"{options.controller}: largest {axis} magnitude with 100 % success "
            f"(${other_name}$ = {other:g}°, {options.seeds_label()})"
        )
        written += magnitude_maps(
            cells, store.root / f"magnitude_{axis}.png", store.root / f"magnitude_{axis}_3d.png",
            title,
        )  # fmt: skip
        return [store.root / "trials.csv", *written, store.root / "manifest.json"]

    return run_sweep(command, options, config, lambda r: run_search(r, grid, search), finish)


def search_magnitudes(
    other: str | float,
    tol: str | float,
    top: str | float,
    names: tuple[str, str, str] = ("other_deg", "tol_deg", "max_deg"),
) -> tuple[float, float, float]:
    """The magnitude of the other axis, the tolerance and the top of a search, checked (deg).

    ``names`` name the three in the messages.
    """
    from harness.trials.scenario import MAX_MAGNITUDE_DEG

    other_name, tol_name, top_name = names
    other_deg = one_magnitude(other, other_name)
    try:
        tol_deg = float(tol)
    except ValueError:
        raise HarnessError(f"{tol_name} = {tol!r} is not a number") from None
    tol_deg = ranges.positive(tol_deg, tol_name, "deg")
    if tol_deg < MIN_TOL_DEG:
        raise HarnessError(
            f"{tol_name} {tol_deg:g} is too fine; at least {MIN_TOL_DEG:g} deg (the bisection "
            "rounds its magnitudes to 1e-10 deg)"
        )
    top_deg = one_magnitude(top, top_name)
    if top_deg <= 0:
        raise HarnessError(f"{top_name} {top_deg:g} must be > 0 (at most {MAX_MAGNITUDE_DEG:g})")
    if tol_deg >= top_deg:
        raise HarnessError(f"{tol_name} {tol_deg:g} must be smaller than {top_name} {top_deg:g}")
    return other_deg, tol_deg, top_deg


def frequency_scan(
    options: SweepOptions,
    fx: str | Sequence[float],
    fy: str | Sequence[float] | None = (0.0,),
    mx: float = 20.0,
    my: float = 20.0,
    samples: int = 100,
    command: str = "frequency-scan",
) -> SweepResult:
    """Per frequency, CoP samples evenly spaced over each trial and their bounds (Figs. 6-7).

    ``fy`` ``[0]`` scans f_x alone (Fig. 6), None (or ``"same"``) scans f_x = f_y (Fig. 7), a
    list scans every pair. Writes trials.csv, cop_samples.csv, cells.csv (bounds per axis),
    manifest.json and cop_scatter.png.
    """
    from harness.sweeps.frequency import pairs, run_scan

    fxs = frequency_list(fx, "fx")
    if isinstance(fy, str):  # text as on the command line, `same` included
        fys = ranges.scan_frequencies(fy, "fy")
    else:
        fys = None if fy is None else frequency_list(fy, "fy")
    same = fys is None
    mx, my = one_magnitude(mx, "mx"), one_magnitude(my, "my")
    if samples < 1:
        raise HarnessError(f"samples = {samples!r} must be >= 1")
    cells = pairs(fxs, fys)
    if fys is None:  # f_y = f_x: one cell per frequency
        trials = check_size(options, [("fx", "f_x", len(fxs))])
    else:
        trials = check_size(options, [("fx", "f_x", len(fxs)), ("fy", "f_y", len(fys))])
    limits.check_samples(samples, trials)
    grid = grid_for(options, fxs, fys or fxs, mx, my)
    config = {
        "fx_hz": fxs,
        "fy_hz": "same" if same else fys,
        "mx_deg": mx,
        "my_deg": my,
        "samples": samples,
    }

    def finish(store: Any, table: Any) -> list[Path]:
        from harness.common.io import write_csv_atomic
        from harness.reports.plots import cop_scatter

        written = [write_csv_atomic(table, store.root / "cells.csv")]
        title = (
            f"{options.controller}: CoP per frequency, $m_x$ = {mx:g}°, $m_y$ = {my:g}°, "
            f"{options.seeds_label()}"
        )
        written.append(cop_scatter(store.samples(), table, store.root / "cop_scatter.png", title))
        return [store.root / "trials.csv", store.root / "cop_samples.csv", *written,
                store.root / "manifest.json"]  # fmt: skip

    return run_sweep(
        command, options, config, lambda r: run_scan(r, grid, cells), finish, cop_samples=samples
    )


__all__ = [
    "SweepOptions",
    "SweepResult",
    "bandwidth",
    "check_size",
    "frequency_scan",
    "grid_for",
    "magnitude",
    "run_sweep",
    "search_magnitudes",
]

"""The sweep commands: ``harness bandwidth``, ``harness magnitude``, ``harness frequency-scan``.

Every option is checked before anything starts or is written; a bad one ends with one line
and exit status 2 (:func:`harness.cli.main`). A sweep writes into a new folder (``--out``) or
continues one (``--resume``); see :mod:`harness.sweeps.store`. The sweeps themselves are
:mod:`harness.sweeps.orchestrate`: this module parses the options into its
:class:`~harness.sweeps.orchestrate.SweepOptions`, calls it and reports.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import click

from harness.cli.names import option_names
from harness.cli.options import OutPath, decision_interval_option
from harness.common.errors import HarnessError
from harness.reproduce import paper
from harness.sweeps import limits, orchestrate, ranges
from harness.sweeps.orchestrate import SweepOptions, SweepResult
from harness.trials.scenario import MAX_DURATION_S

PAPER_GRID = paper.FREQUENCY_GRID
PAPER_SCAN = "0.0333,0.05,0.0667,0.0833,0.1,0.125,0.1667,0.2,0.25"


def positive_float(text: str | None, option: str, unit: str = "s") -> float | None:
    """The value of ``option`` (in ``unit``, named in the message), a positive number."""
    if text is None:
        return None
    try:
        value = float(text)
    except ValueError:
        raise HarnessError(f"{option} = {text!r} is not a number") from None
    return ranges.positive(value, option, unit)


def check_controller(controller: str) -> None:
    from harness.trials.trial import split_controller

    controller, _ = split_controller(controller)
    if controller.lower().endswith(".fmu"):
        if not Path(controller).is_file():
            raise HarnessError(f"--controller {controller!r}: no such FMU file")
        return
    from controller.registry import load_class

    load_class(controller)


def duration_option_list() -> list[Callable]:
    """--duration and --max-duration: the trial length (shared with `harness reproduce`)."""
    return [
        click.option(
            "--duration",
            default=None,
            help="Trial length (s); default one period of the slowest axis, 10 s at least.",
        ),
        click.option(
            "--max-duration",
            default="60",
            show_default=True,
            help="Cap of the default trial length (s).",
        ),
    ]


def executor_option_list() -> list[Callable]:
    """--resume and where trials run (shared with `harness reproduce`)."""
    return [
        click.option(
            "--resume",
            type=OutPath(path_type=Path),
            default=None,
            help="Continue the sweep in this folder (repeat the original options).",
        ),
        click.option(
            "--executor",
            type=click.Choice(["serial", "process", "dask"]),
            default="process",
            show_default=True,
            help="Where trials run.",
        ),
        click.option("--workers", type=int, default=None, help="Workers (default: all cores)."),
        click.option(
            "--scheduler",
            default=None,
            help="Address of a running Dask scheduler (with --executor dask); "
            "default: a local cluster.",
        ),
        click.option(
            "--connect-timeout",
            default="10",
            show_default=True,
            help="Seconds to wait for the Dask scheduler of --scheduler.",
        ),
        click.option(
            "--log-trials",
            type=click.Choice(["none", "failed", "all"]),
            default="none",
            show_default=True,
            help="Write DIR/logs/<trial id>.mcap for these trials.",
        ),
        click.option("--quiet", is_flag=True, help="No progress bar."),
    ]


def apply_options(f: Callable, options: list[Callable]) -> Callable:
    """Decorate ``f`` with ``options``, the first one first in ``--help``."""
    for option in reversed(options):
        f = option(f)
    return f


def common_options(f: Callable) -> Callable:
    options = [
        click.option(
            "--controller",
            default="hold",
            show_default=True,
            help="Registered controller name (see `harness controllers`) or a path to an FMU.",
        ),
        decision_interval_option(),
        click.option(
            "--seeds", default=10, show_default=True, type=int, help="Seeds per cell (>= 1)."
        ),
        click.option(
            "--first-seed", default=0, show_default=True, type=int, help="The first seed."
        ),
        *duration_option_list(),
        click.option(
            "--out", type=OutPath(path_type=Path), default=None, help="New output folder."
        ),
        *executor_option_list(),
    ]
    return apply_options(f, options)


def check_seeds(count: int, first: int, first_option: str = "--first-seed") -> list[int]:
    """The seeds ``first, first + 1, ...`` (``count`` of them), checked before the list is
    built (``--seeds 1000000000`` would fill the memory)."""
    with option_names(seeds="--seeds", first_seed=first_option):
        limits.check_seed_count(count, first)
    return list(range(first, first + count))


def duration_fields(kw: dict[str, Any]) -> dict[str, Any]:
    """Pop and check the options of :func:`duration_option_list`: SweepOptions' fields."""
    max_duration = positive_float(kw.pop("max_duration"), "--max-duration")
    assert max_duration is not None
    limits.check_seconds(max_duration, "max_duration", MAX_DURATION_S)
    return {
        "duration": positive_float(kw.pop("duration"), "--duration"),
        "max_duration": max_duration,
    }


def executor_fields(kw: dict[str, Any]) -> dict[str, Any]:
    """Pop and check the options of :func:`executor_option_list`: SweepOptions' fields."""
    workers = kw.pop("workers")
    if workers is not None and workers < 1:
        raise HarnessError(f"--workers {workers} must be >= 1")
    executor = kw.pop("executor")
    scheduler = kw.pop("scheduler")
    if scheduler is not None and executor != "dask":
        raise HarnessError("--scheduler needs --executor dask")
    limits.check_workers(workers, local=scheduler is None)
    timeout = positive_float(kw.pop("connect_timeout"), "--connect-timeout")
    assert timeout is not None
    limits.check_seconds(timeout, "connect_timeout", limits.MAX_CONNECT_TIMEOUT_S)
    return {
        "resume": kw.pop("resume"),
        "executor": executor,
        "workers": workers,
        "scheduler": scheduler,
        "connect_timeout": timeout,
        "log_trials": kw.pop("log_trials"),
        "quiet": kw.pop("quiet"),
    }


def controller_with_options(controller: str, decision_interval: str | None) -> str:
    """The controller string with ``--decision-interval`` written into it."""
    from harness.trials.trial import with_parameters

    value = positive_float(decision_interval, "--decision-interval")
    return with_parameters(controller, decision_interval=value)


def sweep_options(kw: dict[str, Any]) -> SweepOptions:
    """Pop and check the options of :func:`common_options`, in the order of --help."""
    seeds = check_seeds(kw.pop("seeds"), kw.pop("first_seed"))
    executor = executor_fields(kw)
    controller = controller_with_options(kw.pop("controller"), kw.pop("decision_interval"))
    check_controller(controller)
    durations = duration_fields(kw)
    return SweepOptions(
        controller=controller, seeds=seeds, out=kw.pop("out"), **durations, **executor
    )


def report(result: SweepResult) -> None:
    """One line about the finished sweep; exit status 1 if every trial ended with an error."""
    files = ", ".join(p.name for p in result.written)
    errored = f"; {len(result.errors)} of them ended with an error" if result.errors else ""
    click.echo(
        f"{result.root}: {result.command} of {result.controller}: {result.trials} trials "
        f"({result.trials_run} run now, {result.trials_reused} from the folder{errored}); "
        f"wrote {files}"
    )
    if result.all_failed:
        # A map made only of errors says nothing about the controller: not a success.
        first = " ".join(str(result.errors[0].get("message", "")).split())
        click.echo(
            f"harness: error: all {result.trials} trials ended with an error (status and "
            f"message in trials.csv); the first: {first}",
            err=True,
        )
        sys.exit(1)


@click.command(short_help="Success rate per (f_x, f_y) cell: the bandwidth map (Fig 8).")
@click.option("--fx", default=PAPER_GRID, show_default=True, help="Roll frequencies (Hz).")
@click.option("--fy", default=PAPER_GRID, show_default=True, help="Pitch frequencies (Hz).")
@click.option("--mx", default="20", show_default=True, help="Roll magnitude m_x (deg).")
@click.option("--my", default="20", show_default=True, help="Pitch magnitude m_y (deg).")
@click.option("--adaptive", is_flag=True, help="Refine only near the 100 % boundary.")
@click.option(
    "--coarse-step",
    default=4,
    show_default=True,
    type=int,
    help="With --adaptive: the first lattice takes every N-th grid frequency.",
)
@common_options
def bandwidth(**kw: Any) -> None:
    """Success rate per (f_x, f_y) cell at fixed magnitudes (the paper's Fig. 8).

    Writes trials.csv (one row per trial), cells.csv (one row per cell), manifest.json and
    bandwidth.png (the cells as a heat map with the outlines of the 100 % cells, of the
    paper's 100 % boundary and of ankle-pd's shipped quick-grid map) into --out.
    """
    fxs = ranges.frequencies(kw.pop("fx"), "--fx")
    fys = ranges.frequencies(kw.pop("fy"), "--fy")
    mx = ranges.magnitude(kw.pop("mx"), "--mx")
    my = ranges.magnitude(kw.pop("my"), "--my")
    adaptive = kw.pop("adaptive")
    coarse = kw.pop("coarse_step")
    if coarse < 1:
        raise HarnessError(f"--coarse-step {coarse} must be >= 1")
    limits.check_count(coarse, "coarse_step", limits.MAX_COARSE_STEP)
    options = sweep_options(kw)
    report(orchestrate.bandwidth(options, fxs, fys, mx, my, adaptive=adaptive, coarse_step=coarse))


def search_magnitudes(other_text: str, tol_text: str, top_text: str) -> tuple[float, float, float]:
    """--other-deg, --tol-deg and --max-deg of a magnitude search, checked (deg)."""
    names = ("--other-deg", "--tol-deg", "--max-deg")
    return orchestrate.search_magnitudes(other_text, tol_text, top_text, names)


@click.command(short_help="Largest magnitude with 100 % success per cell (paper Fig 9).")
@click.option(
    "--axis", type=click.Choice(["pitch", "roll"]), required=True, help="The axis searched."
)
@click.option("--fx", default=PAPER_GRID, show_default=True, help="Roll frequencies (Hz).")
@click.option("--fy", default=PAPER_GRID, show_default=True, help="Pitch frequencies (Hz).")
@click.option(
    "--other-deg", default="20", show_default=True, help="Magnitude of the other axis (deg)."
)
@click.option(
    "--tol-deg", default="0.5", show_default=True, help="Bisection stops this close (deg)."
)
@click.option("--max-deg", default="60", show_default=True, help="Top of the search (deg).")
@common_options
def magnitude(**kw: Any) -> None:
    """Per cell, the largest magnitude on one axis with 100 % success (the paper's Fig. 9).

    Found by bisection between 0 and --max-deg to --tol-deg, the other axis at --other-deg.
    Writes trials.csv, cells.csv (with a `monotonic` column and a note where a seed stood
    above a magnitude where it fell), manifest.json and the maps magnitude_<axis>.png and
    magnitude_<axis>_3d.png.
    """
    axis = kw.pop("axis")
    fxs = ranges.frequencies(kw.pop("fx"), "--fx")
    fys = ranges.frequencies(kw.pop("fy"), "--fy")
    other, tol, top = search_magnitudes(kw.pop("other_deg"), kw.pop("tol_deg"), kw.pop("max_deg"))
    report(orchestrate.magnitude(sweep_options(kw), axis, fxs, fys, other, tol, top))


@click.command("frequency-scan", short_help="CoP samples and bounds per frequency (Figs 6-7).")
@click.option("--fx", default=PAPER_SCAN, show_default=True, help="Roll frequencies (Hz).")
@click.option(
    "--fy",
    default="0",
    show_default=True,
    help="Pitch frequencies (Hz), or `same` for f_y = f_x (Fig. 7).",
)
@click.option("--mx", default="20", show_default=True, help="Roll magnitude m_x (deg).")
@click.option("--my", default="20", show_default=True, help="Pitch magnitude m_y (deg).")
@click.option("--samples", default=100, show_default=True, type=int, help="CoP samples per trial.")
@common_options
def frequency_scan(**kw: Any) -> None:
    """Per frequency, CoP samples evenly spaced over each trial and their bounds (Figs. 6-7).

    --fy 0 (default) scans f_x alone (Fig. 6), --fy same scans f_x = f_y (Fig. 7), a list
    scans every pair. Writes trials.csv, cop_samples.csv, cells.csv (bounds per axis),
    manifest.json and cop_scatter.png.
    """
    fxs = ranges.frequencies(kw.pop("fx"), "--fx")
    fys = ranges.scan_frequencies(kw.pop("fy"), "--fy")  # None: `same`, f_y = f_x
    mx = ranges.magnitude(kw.pop("mx"), "--mx")
    my = ranges.magnitude(kw.pop("my"), "--my")
    n_samples = kw.pop("samples")
    if n_samples < 1:
        raise HarnessError(f"--samples {n_samples} must be >= 1")
    limits.check_count(n_samples, "samples", limits.MAX_SAMPLES)
    options = sweep_options(kw)
    report(orchestrate.frequency_scan(options, fxs, fys, mx, my, samples=n_samples))


COMMANDS = (bandwidth, magnitude, frequency_scan)

if __name__ == "__main__":  # pragma: no cover
    sys.exit("use: harness bandwidth|magnitude|frequency-scan")

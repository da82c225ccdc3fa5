"""The sweep commands: ``harness bandwidth``, ``harness magnitude``, ``harness frequency-scan``.

Every option is checked before anything starts or is written; a bad one ends with one line
and exit status 2 (:func:`harness.cli.main`). A sweep writes into a new folder (``--out``) or
continues one (``--resume``); see :mod:`harness.sweeps.store`.
"""

from __future__ import annotations

import contextlib
import math
import signal
import sys
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import click

from harness.common.errors import HarnessError
from harness.common.outputs import OutPath
from harness.sweeps import ranges

PAPER_GRID = "0:0.27:0.01"
PAPER_SCAN = "0.0333,0.05,0.0667,0.0833,0.1,0.125,0.1667,0.2,0.25"


@dataclass
class Common:
    """The options every sweep command has, checked."""

    controller: str
    seeds: list[int]
    duration: float | None
    max_duration: float
    out: Path | None
    resume: Path | None
    executor: str
    workers: int | None
    scheduler: str | None
    connect_timeout: float
    log_trials: str
    quiet: bool

    def config(self) -> dict[str, Any]:
        """The part of the configuration that decides the results (checked on resume)."""
        return {
            "controller": self.controller,
            "seeds": self.seeds,
            "duration_s": self.duration,
            "max_duration_s": self.max_duration,
        }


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
    """The seeds ``first, first + 1, ...`` (``count`` of them), checked."""
    if count < 1:
        raise HarnessError(f"--seeds {count} must be >= 1")
    if first < 0:
        raise HarnessError(f"{first_option} {first} must be >= 0")
    return list(range(first, first + count))


def duration_fields(kw: dict[str, Any]) -> dict[str, Any]:
    """Pop and check the options of :func:`duration_option_list`: Common's fields."""
    max_duration = positive_float(kw.pop("max_duration"), "--max-duration")
    assert max_duration is not None
    return {
        "duration": positive_float(kw.pop("duration"), "--duration"),
        "max_duration": max_duration,
    }


def executor_fields(kw: dict[str, Any]) -> dict[str, Any]:
    """Pop and check the options of :func:`executor_option_list`: Common's fields."""
    workers = kw.pop("workers")
    if workers is not None and workers < 1:
        raise HarnessError(f"--workers {workers} must be >= 1")
    executor = kw.pop("executor")
    scheduler = kw.pop("scheduler")
    if scheduler is not None and executor != "dask":
        raise HarnessError("--scheduler needs --executor dask")
    return {
        "resume": kw.pop("resume"),
        "executor": executor,
        "workers": workers,
        "scheduler": scheduler,
        "connect_timeout": positive_float(kw.pop("connect_timeout"), "--connect-timeout"),
        "log_trials": kw.pop("log_trials"),
        "quiet": kw.pop("quiet"),
    }


def decision_interval_option() -> Callable:
    return click.option(
        "--decision-interval",
        default=None,
        help="Seconds between two decisions of a discrete-action controller "
        "(random, hgp, hgp-dqn, dqn, ankle-pd-discrete; default 0.1).",
    )


def controller_with_options(controller: str, decision_interval: str | None) -> str:
    """The controller string with ``--decision-interval`` written into it."""
    from harness.trials.trial import with_parameters

    value = positive_float(decision_interval, "--decision-interval")
    return with_parameters(controller, decision_interval=value)


def _common(kw: dict[str, Any]) -> Common:
    seeds = check_seeds(kw.pop("seeds"), kw.pop("first_seed"))
    executor = executor_fields(kw)
    controller = controller_with_options(kw.pop("controller"), kw.pop("decision_interval"))
    check_controller(controller)
    durations = duration_fields(kw)
    return Common(controller=controller, seeds=seeds, out=kw.pop("out"), **durations, **executor)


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
    common: Common,
    config: dict[str, Any],
    drive: Callable[[Any], Any],
    finish: Callable[[Any, Any], list[Path]],
    cop_samples: int = 0,
) -> None:
    """Open the folder and the executor, run ``drive(runner)``, write tables and plots.

    ``finish(store, result)`` writes cells.csv and the plots and returns the files written.
    """
    from harness.common.outputs import check_writable
    from harness.sweeps.executors import make_executor
    from harness.sweeps.progress import Progress
    from harness.sweeps.runner import Runner
    from harness.sweeps.store import SweepStore, argv_text, check_resumable, check_target
    from harness.sweeps.worker import WorkOptions

    config = {**common.config(), **config}
    root, resuming = check_target(common.out, common.resume)
    check_writable(root, "--resume" if resuming else "--out")
    if resuming:
        check_resumable(root, command, config)
    work = WorkOptions(log_trials=common.log_trials, cop_samples=cop_samples)
    executor = make_executor(
        common.executor, common.workers, work, common.scheduler, common.connect_timeout
    )
    aborted = True
    try:
        executor.start()  # an unreachable scheduler fails here, before the folder is touched
        if resuming:
            store = SweepStore.resume(root, command, config)
        else:
            store = SweepStore.create(root, command, config, common.seeds, argv_text())
        with store, _sigterm_as_interrupt():
            progress = Progress(quiet=common.quiet, description=command)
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
                store.end_run("failed", {**runner.summary(), "error": repr(exc)})
                raise
            store.end_run("complete", runner.summary())
    finally:
        if aborted:
            executor.close(abort=True)
    s = runner.summary()
    trials = len(store.known)
    files = ", ".join(p.name for p in written)
    errors = [row for row in store.known.values() if row.get("status", "ok") != "ok"]
    errored = f"; {len(errors)} of them ended with an error" if errors else ""
    click.echo(
        f"{root}: {command} of {common.controller}: {trials} trials "
        f"({s['trials_run']} run now, {s['trials_reused']} from the folder{errored}); "
        f"wrote {files}"
    )
    if trials and len(errors) == trials:
        # A map made only of errors says nothing about the controller: not a success.
        first = " ".join(str(errors[0].get("message", "")).split())
        click.echo(
            f"harness: error: all {trials} trials ended with an error (status and message in "
            f"trials.csv); the first: {first}",
            err=True,
        )
        sys.exit(1)


def seeds_label(common: Common) -> str:
    n = len(common.seeds)
    return f"{n} seed" if n == 1 else f"{n} seeds"


def grid_for(common: Common, fxs: list[float], fys: list[float], mx: float, my: float) -> Any:
    from harness.sweeps.bandwidth import Grid

    return Grid(
        tuple(fxs),
        tuple(fys),
        mx,
        my,
        tuple(common.seeds),
        common.controller,
        common.duration,
        common.max_duration,
    )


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
    bandwidth.png (iso-lines at 60, 70, 80, 90 and 100 %) into --out.
    """
    fxs = ranges.frequencies(kw.pop("fx"), "--fx")
    fys = ranges.frequencies(kw.pop("fy"), "--fy")
    mx = ranges.magnitude(kw.pop("mx"), "--mx")
    my = ranges.magnitude(kw.pop("my"), "--my")
    adaptive = kw.pop("adaptive")
    coarse = kw.pop("coarse_step")
    if coarse < 1:
        raise HarnessError(f"--coarse-step {coarse} must be >= 1")
    common = _common(kw)
    grid = grid_for(common, fxs, fys, mx, my)
    config = {"fx_hz": fxs, "fy_hz": fys, "mx_deg": mx, "my_deg": my, "adaptive": adaptive}
    if adaptive:
        config["coarse_step"] = coarse

    def drive(runner: Any) -> Any:
        if adaptive:
            from harness.sweeps.adaptive import AdaptiveMap

            return AdaptiveMap(grid, coarse).run(runner)
        from harness.sweeps.bandwidth import run_full

        return run_full(runner, grid)

    def finish(store: Any, cells: Any) -> list[Path]:
        from harness.common.io import write_csv_atomic
        from harness.reports.plots import bandwidth_map

        written = [write_csv_atomic(cells, store.root / "cells.csv")]
        title = (
            f"{common.controller}: success rate, $m_x$ = {mx:g}°, $m_y$ = {my:g}°, "
            f"{seeds_label(common)}" + (" (adaptive)" if adaptive else "")
        )
        written.append(bandwidth_map(cells, store.root / "bandwidth.png", title))
        return [store.root / "trials.csv", *written, store.root / "manifest.json"]

    run_sweep("bandwidth", common, config, drive, finish)


def search_magnitudes(other_text: str, tol_text: str, top_text: str) -> tuple[float, float, float]:
    """--other-deg, --tol-deg and --max-deg of a magnitude search, checked (deg)."""
    from harness.trials.scenario import MAX_MAGNITUDE_DEG

    other = ranges.magnitude(other_text, "--other-deg")
    tol = positive_float(tol_text, "--tol-deg", "deg")
    top = ranges.magnitude(top_text, "--max-deg")
    if top <= 0:
        raise HarnessError(f"--max-deg {top:g} must be > 0 (at most {MAX_MAGNITUDE_DEG:g})")
    assert tol is not None
    if tol >= top:
        raise HarnessError(f"--tol-deg {tol:g} must be smaller than --max-deg {top:g}")
    return other, tol, top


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
    common = _common(kw)
    from harness.sweeps.magnitude import MagnitudeConfig, run_search

    search = MagnitudeConfig(axis=axis, other_deg=other, tol_deg=tol, max_deg=top)
    grid = grid_for(common, fxs, fys, math.nan, math.nan)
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
            f"{common.controller}: largest {axis} magnitude with 100 % success "
            f"(${other_name}$ = {other:g}°, {seeds_label(common)})"
        )
        written += magnitude_maps(
            cells, store.root / f"magnitude_{axis}.png", store.root / f"magnitude_{axis}_3d.png",
            title,
        )  # fmt: skip
        return [store.root / "trials.csv", *written, store.root / "manifest.json"]

    run_sweep("magnitude", common, config, lambda r: run_search(r, grid, search), finish)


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
    from harness.sweeps.frequency import pairs, run_scan

    fxs = ranges.frequencies(kw.pop("fx"), "--fx")
    fy_text = kw.pop("fy")
    same = fy_text.strip().lower() == "same"
    fys = None if same else ranges.frequencies(fy_text, "--fy")
    mx = ranges.magnitude(kw.pop("mx"), "--mx")
    my = ranges.magnitude(kw.pop("my"), "--my")
    n_samples = kw.pop("samples")
    if n_samples < 1:
        raise HarnessError(f"--samples {n_samples} must be >= 1")
    common = _common(kw)
    cells = pairs(fxs, fys)
    grid = grid_for(common, fxs, fys or fxs, mx, my)
    config = {
        "fx_hz": fxs,
        "fy_hz": "same" if same else fys,
        "mx_deg": mx,
        "my_deg": my,
        "samples": n_samples,
    }

    def finish(store: Any, table: Any) -> list[Path]:
        from harness.common.io import write_csv_atomic
        from harness.reports.plots import cop_scatter

        written = [write_csv_atomic(table, store.root / "cells.csv")]
        title = (
            f"{common.controller}: CoP per frequency, $m_x$ = {mx:g}°, $m_y$ = {my:g}°, "
            f"{seeds_label(common)}"
        )
        written.append(cop_scatter(store.samples(), table, store.root / "cop_scatter.png", title))
        return [store.root / "trials.csv", store.root / "cop_samples.csv", *written,
                store.root / "manifest.json"]  # fmt: skip

    run_sweep(
        "frequency-scan",
        common,
        config,
        lambda r: run_scan(r, grid, cells),
        finish,
        cop_samples=n_samples,
    )


COMMANDS = (bandwidth, magnitude, frequency_scan)

if __name__ == "__main__":  # pragma: no cover
    sys.exit("use: harness bandwidth|magnitude|frequency-scan")

"""The ``harness`` command line.

Every user error (:class:`harness.common.errors.HarnessError`, or a malformed option) ends with one
line on stderr, ``harness: error: ...``, and exit status 2; nothing is written half-way.
"""

from __future__ import annotations

import logging
import sys
from pathlib import Path

import click

from harness.cli.options import OutPath, decision_interval_option
from harness.common.errors import HarnessError


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="nao-balance-harness")
@click.option("-v", "--verbose", is_flag=True, help="Log warnings and progress details.")
def cli(verbose: bool) -> None:
    """Co-simulation harness: how robust is a biped balance controller on a moving platform."""
    logging.basicConfig(
        level=logging.INFO if verbose else logging.WARNING,
        format="%(levelname)s %(name)s: %(message)s",
    )


@cli.command()
@click.argument("system", type=OutPath(path_type=Path))
@click.option("--out", required=True, type=OutPath(path_type=Path), help="Output CSV file.")
@click.option("--force", is_flag=True, help="Replace --out if it exists.")
def cosim(system: Path, out: Path, force: bool) -> None:
    """Run the co-simulation described by a SYSTEM file (TOML) and write its variables to CSV."""
    from controller.registry import load_class
    from harness.common.outputs import check_new_file
    from harness.cosim.system import run_system

    if system.is_dir():
        raise HarnessError(f"SYSTEM {str(system)!r} is a folder; give a system file (TOML)")
    if not system.is_file():
        raise HarnessError(f"SYSTEM {str(system)!r}: no such file; give a system file (TOML)")
    check_new_file(out, "out", force)
    result, written = run_system(system, out, resolve=load_class)
    click.echo(f"{written}: {result.reason} at t = {result.time:g} s after {result.steps} steps")
    if not result.ok:
        click.echo(f"harness: {result.status.name.lower()}: {result.message}", err=True)
        sys.exit(1)


def _float(text: str, name: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise HarnessError(f"{name} = {text!r} is not a number") from None


@cli.command()
@click.option(
    "--controller",
    default="hold",
    show_default=True,
    help="Registered controller name (see `harness controllers`) or a path to an FMU.",
)
@decision_interval_option()
@click.option("--fx", default="0.0333", show_default=True, help="Roll frequency f_x (Hz).")
@click.option("--fy", default="0.0333", show_default=True, help="Pitch frequency f_y (Hz).")
@click.option("--mx", default="5", show_default=True, help="Roll magnitude m_x (deg).")
@click.option("--my", default="5", show_default=True, help="Pitch magnitude m_y (deg).")
@click.option(
    "--profile",
    type=OutPath(path_type=Path),
    default=None,
    help="CSV profile (time_s, roll_deg, pitch_deg) instead of the sinusoids.",
)
@click.option(
    "--duration",
    default=None,
    help="Trial length (s); default one period of the slowest axis, at least 10 s, at most 60 s.",
)
@click.option(
    "--seed", default=0, show_default=True, type=int, help="Seed of noise and controller."
)
@click.option(
    "--out",
    default=Path("results/evaluate"),
    show_default=True,
    type=OutPath(path_type=Path),
    help="Folder for summary.csv, timeseries.csv and trial.png.",
)
@click.option(
    "--log",
    type=OutPath(path_type=Path),
    default=None,
    help="Also write the trial's MCAP log, with the 3-D scene for Foxglove (FILE.mcap).",
)
@click.option("--no-plot", is_flag=True, help="Do not draw trial.png.")
@click.option("--force", is_flag=True, help="Replace the files of an earlier run in --out.")
@click.pass_context
def evaluate(
    ctx: click.Context,
    controller: str,
    decision_interval: str | None,
    fx: str,
    fy: str,
    mx: str,
    my: str,
    profile: Path | None,
    duration: str | None,
    seed: int,
    out: Path,
    log: Path | None,
    no_plot: bool,
    force: bool,
) -> None:
    """Run one trial and write summary.csv (one row), timeseries.csv (every output) and
    trial.png; with --log, the MCAP log too (and the body poses in timeseries.csv)."""
    import pandas as pd

    from harness.common.io import write_csv_atomic
    from harness.common.outputs import check_new_file, check_output_folder
    from harness.trials.scenario import Scenario
    from harness.trials.trial import check_controller, check_seed, run_trial

    if profile is not None:
        _refuse_with_profile(ctx, ("fx", "fy", "mx", "my"))
    scenario = Scenario(
        fx=_float(fx, "--fx"),
        fy=_float(fy, "--fy"),
        mx=_float(mx, "--mx"),
        my=_float(my, "--my"),
        profile=str(profile) if profile is not None else None,
        duration=_float(duration, "--duration") if duration is not None else None,
    )
    if profile is not None:
        _check_profile_file(profile)
    check_seed(seed)
    # trial.png too with --no-plot: a run replaces the whole trial, an old figure included
    check_output_folder(out, "out", force, ["summary.csv", "timeseries.csv", "trial.png"])
    if log is not None:
        check_new_file(log, "log", force, (".mcap",))
    from harness.cli.sweep import controller_with_options

    controller = controller_with_options(controller, decision_interval)
    check_controller(controller)  # what its start would refuse: before any file is replaced
    if log is not None:
        from harness.logs.poses import run_pose_trial

        result = run_pose_trial(controller, scenario, seed=seed)
    else:
        result = run_trial(controller, scenario, seed=seed)
    out.mkdir(parents=True, exist_ok=True)
    write_csv_atomic(result.timeseries, out / "timeseries.csv")
    write_csv_atomic(pd.DataFrame([result.summary]), out / "summary.csv")
    if not no_plot and len(result.timeseries):  # a run that failed to start has no rows
        from harness.reports.trial_plot import plot_trial

        plot_trial(result.timeseries, out / "trial.png", result.summary)
    else:  # no figure of this run: none of an earlier one beside its CSVs either
        (out / "trial.png").unlink(missing_ok=True)
    if log is not None:
        _write_log(log, result, controller, scenario, seed)
    s = result.summary
    if s["status"] != "ok":
        verdict = f"stopped by {s['status']} at {s['end_time_s']:.2f} s"
    elif s["success"]:
        verdict = "stood"
    else:
        verdict = f"fell at {s['fall_time_s']:.2f} s ({s['fall_cause']})"
    click.echo(
        f"{out}: {controller} on {s['scenario']}, seed {seed}: {verdict}; "
        f"CoP error mean {s['cop_err_true_mean_m'] * 1000:.2f} mm "
        f"(filtered {s['cop_err_filtered_mean_m'] * 1000:.2f} mm)"
    )
    if s["status"] != "ok":
        message = _one_line(s["message"])
        if message.startswith("controller: "):  # name the controller that failed
            message = f"controller {controller!r}: {message.removeprefix('controller: ')}"
        click.echo(f"harness: {s['status']}: {message}", err=True)
        sys.exit(1)


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _refuse_with_profile(ctx: click.Context, names: tuple[str, ...]) -> None:
    """--profile replaces the sinusoids: a frequency or magnitude given with it would be
    recorded in summary.csv without having run, so the combination is refused."""
    given = [
        f"--{name}"
        for name in names
        if ctx.get_parameter_source(name) is not click.core.ParameterSource.DEFAULT
    ]
    if given:
        raise HarnessError(
            f"--profile replaces the sinusoids; {', '.join(given)} cannot be given with it"
        )


def _check_profile_file(profile: Path) -> None:
    """Read the profile once here, so that a bad file is one line before anything runs."""
    from harness.robot.profiles import CsvProfile

    CsvProfile.from_file(profile)


def _write_log(log: Path, result, controller: str, scenario, seed: int) -> None:
    from harness.common.io import write_bytes_atomic
    from harness.logs.mcap_log import trial_mcap_bytes

    name = Path(controller).stem if controller.lower().endswith(".fmu") else controller
    trial_id = (
        f"{name}_fx{scenario.fx:g}_fy{scenario.fy:g}_mx{scenario.mx:g}_my{scenario.my:g}_s{seed}"
    )
    write_bytes_atomic(trial_mcap_bytes(result.timeseries, result.summary, trial_id), log)


@cli.command()
@click.argument("folder", type=OutPath(path_type=Path))
@click.option(
    "--out",
    type=OutPath(path_type=Path),
    default=None,
    help="PNG file (default FOLDER/trial.png).",
)
def plot(folder: Path, out: Path | None) -> None:
    """Draw trial.png of a finished `harness evaluate` FOLDER from its timeseries.csv."""
    from harness.common.outputs import check_writable
    from harness.reports.trial_plot import plot_folder

    check_writable(out if out is not None else folder, "out")
    click.echo(f"{plot_folder(folder, out)}: trial plot")


@cli.command()
@click.argument("log", type=OutPath(path_type=Path))
@click.option("--out", required=True, type=OutPath(path_type=Path), help="FILE.gif or FILE.mp4.")
@click.option("--fps", default=10.0, show_default=True, type=float, help="Frames per second.")
@click.option(
    "--speed", default=1.0, show_default=True, type=float, help="Trial seconds per second shown."
)
@click.option("--size", default=400, show_default=True, type=int, help="Image width (pixels).")
def replay(log: Path, out: Path, fps: float, speed: float, size: int) -> None:
    """Render the 3-D replay of a trial LOG (.mcap with the scene) with matplotlib."""
    from harness.cli.names import option_names
    from harness.common.outputs import check_writable
    from harness.logs.replay import render

    check_writable(out, "out")  # before the frames are drawn
    with option_names(size_px="--size"):
        path, frames = render(log, out, fps=fps, speed=speed, size_px=size)
    click.echo(f"{path}: {frames} frames at {fps:g} fps")


@cli.command("export-fmu")
@click.option(
    "--controller",
    "controller_name",
    required=True,
    help="Registered controller, parameters in brackets if any (NAME[key=value;...]: the "
    "FMU's start values of those parameters).",
)
@click.option(
    "--out",
    required=True,
    type=OutPath(path_type=Path),
    help="FMU file to write (or a folder: FOLDER/<name>.fmu).",
)
@click.option("--force", is_flag=True, help="Replace --out if it exists.")
def export_fmu(controller_name: str, out: Path, force: bool) -> None:
    """Export a controller as an FMI 2.0 co-simulation FMU (pythonfmu), validated with FMPy."""
    from controller.export import export_controller_fmu
    from harness.cli.names import option_names

    with option_names(overwrite="--force"):
        path = export_controller_fmu(controller_name, out, overwrite=force)
    click.echo(f"{path}: FMI 2.0 co-simulation FMU of controller {controller_name!r}")


@cli.command()
def controllers() -> None:
    """List every registered controller with its origin and one line about it."""
    from controller.registry import available, describe

    entries = available()
    name_width = max((len(n) for n in entries), default=0) + 2
    origin_width = max((len(e.origin) for e in entries.values()), default=0) + 2
    for name, entry in entries.items():
        click.echo(f"{name:<{name_width}}{entry.origin:<{origin_width}}{describe(name)}")


from harness.cli.sweep import bandwidth, frequency_scan, magnitude  # noqa: E402 - after cli

cli.add_command(bandwidth)
cli.add_command(magnitude)
cli.add_command(frequency_scan)

from harness.cli.reproduce import reproduce  # noqa: E402 - after cli

cli.add_command(reproduce)


@cli.group()
def train() -> None:
    """Train the learned parts of a controller: the HGP action table, then DQN(λ); or a
    Stable-Baselines3 agent on the Gymnasium environment."""


from harness.cli.gp import hgp as _train_hgp  # noqa: E402 - registered under `harness train`
from harness.cli.train import dqn as _train_dqn  # noqa: E402 - registered under `harness train`
from harness.cli.train import sb3 as _train_sb3  # noqa: E402 - registered under `harness train`

train.add_command(_train_hgp)
train.add_command(_train_dqn)
train.add_command(_train_sb3)


def main(argv: list[str] | None = None) -> None:
    """Entry point: user errors become one line and exit status 2, never a traceback."""
    try:
        cli.main(args=argv, prog_name="harness", standalone_mode=False)
    except HarnessError as exc:
        from harness.cli.names import cli_message

        click.echo(f"harness: error: {cli_message(exc)}", err=True)
        sys.exit(2)
    except click.exceptions.Abort:
        click.echo("harness: interrupted", err=True)
        sys.exit(130)
    except click.ClickException as exc:
        click.echo(f"harness: error: {exc.format_message()}", err=True)
        sys.exit(exc.exit_code if exc.exit_code != 1 else 2)
    except KeyboardInterrupt:
        click.echo("harness: interrupted", err=True)
        sys.exit(130)
    sys.exit(0)


if __name__ == "__main__":
    main()

"""``harness reproduce``: the paper's evaluation experiments as commands.

``fig6``, ``fig7`` (CoP samples and bounds per frequency), ``fig8`` (bandwidth map), ``fig9``
(largest magnitudes) and ``table1`` run on the sweep machinery of
:mod:`harness.sweeps.orchestrate` (folder, manifest, resume, executors) with the paper's
settings; ``--scale quick|paper`` picks the sizes. Every option is checked, and every
controller built once, before anything is written or run; a bad one ends with one line and
exit status 2 (:func:`harness.cli.main`).

Adding an experiment from another module, e.g. ``fig4b`` in ``harness/cli/reproduce_learning.py``:
decorate its click command with :func:`reproduce_options` (or only
:func:`harness.cli.options.scale_option`), pick its sizes with
:func:`harness.reproduce.scales.resolve_scale`, and add one line to :data:`LAZY_COMMANDS`
(``"fig4b": "harness.cli.reproduce_learning:fig4b"``). Lazy registration imports the module only
when its command runs, so ``harness --help`` does not import what the experiments need.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import click

from harness.cli.options import OutPath, decision_interval_option, scale_option
from harness.cli.sweep import (
    apply_options,
    check_controller,
    check_seeds,
    controller_with_options,
    duration_fields,
    duration_option_list,
    executor_fields,
    executor_option_list,
    report,
    search_magnitudes,
)
from harness.common.errors import HarnessError
from harness.reproduce import paper
from harness.reproduce.scales import default_out, resolve_scale
from harness.sweeps import ranges
from harness.sweeps.orchestrate import SweepOptions

DEFAULT_CONTROLLER = "hgp-dqn"  # the paper's trained hybrid controller
# Table 1: the hybrid, its two halves alone (the paper's Fig. 5) and the classical baseline.
TABLE1_CONTROLLERS = ("hgp-dqn", "hgp", "dqn", "ankle-pd")
# Defaults of the options (the modules that run the experiments are imported only to run one).
TRAINING_MAGNITUDE_DEG = paper.TRAINING_MAGNITUDE_DEG.value  # Figs. 6-9
FIG6_FY_HZ = paper.TRAINING_FREQUENCY_HZ.value

# Commands defined in other modules: name -> "module:attribute", imported on first use.
LAZY_COMMANDS: dict[str, str] = {
    "fig4b": "harness.cli.reproduce_learning:fig4b",
    "fig5": "harness.cli.reproduce_learning:fig5",
}


# ---- the options every experiment shares ----------------------------------------------------
def reproduce_options(name: str, controller: bool = True) -> Callable[[Callable], Callable]:
    """--scale, --controller, --seeds, --seed, the trial length, --out and the executor's
    options (those of the sweep commands). ``controller=False`` leaves out --controller for a
    command that declares its own (table1's list)."""

    def decorate(f: Callable) -> Callable:
        options: list[Callable] = [scale_option]
        if controller:
            options.append(
                click.option(
                    "--controller",
                    default=DEFAULT_CONTROLLER,
                    show_default=True,
                    help="Registered controller name (see `harness controllers`) or an FMU.",
                )
            )
        options += [
            decision_interval_option(),
            click.option(
                "--seeds",
                type=int,
                default=None,
                help="Seeds per setting (>= 1) [default: the scale's].",
            ),
            click.option(
                "--seed",
                "--first-seed",
                "first_seed",
                type=int,
                default=0,
                show_default=True,
                help="The first seed (seeds are consecutive).",
            ),
            *duration_option_list(),
            click.option(
                "--out",
                type=OutPath(path_type=Path),
                default=None,
                help=f"New output folder [default: {default_out(name)}; with --resume: that one].",
            ),
            *executor_option_list(),
        ]
        return apply_options(f, options)

    return decorate


def with_decision_interval(controllers: list[str], decision_interval: str | None) -> list[str]:
    """``--decision-interval`` written into every controller that has that parameter (a list
    such as table1's mixes discrete-action controllers with others)."""
    if decision_interval is None:
        return controllers
    from harness.trials.trial import make_controller

    out = []
    for controller in controllers:
        try:
            has = "decision_interval" in make_controller(controller).names("parameter")
        except Exception:
            has = True  # let check_loadable report what is wrong with it
        out.append(controller_with_options(controller, decision_interval) if has else controller)
    if out == controllers:
        raise HarnessError(
            f"--decision-interval {decision_interval}: none of {', '.join(controllers)} "
            "decides at intervals (discrete-action controllers do: random, hgp, hgp-dqn, dqn, "
            "ankle-pd-discrete)"
        )
    return out


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


def check_loadable(controller: str, option: str = "--controller") -> None:
    """Build (and release) the controller once, so that one that cannot run (unknown, a
    missing FMU, ``hgp`` without its table) is refused before any trial: a sweep would
    otherwise record every trial as an error and report nothing useful."""
    check_controller(controller)
    from harness.trials.trial import make_controller

    try:
        component = make_controller(controller)
        component.instantiate()
    except HarnessError as exc:
        raise HarnessError(f"{option} {controller!r} cannot be loaded: {exc}") from None
    except Exception as exc:  # a plug-in's own failure: still one line
        raise HarnessError(
            f"{option} {controller!r} cannot be loaded: {type(exc).__name__}: {_one_line(exc)}"
        ) from None
    component.terminate()


def reproduce_common(
    name: str, kw: dict[str, Any], seeds: int, controllers: list[str] | None = None
) -> SweepOptions:
    """Pop and check the options of :func:`reproduce_options`; the controllers are built last
    (the slow check), after every cheap one."""
    seed_list = check_seeds(seeds, kw.pop("first_seed"), "--seed")
    executor = executor_fields(kw)
    durations = duration_fields(kw)
    out = kw.pop("out")
    if out is None:
        out = executor["resume"] if executor["resume"] is not None else default_out(name)
    from harness.common.outputs import check_writable
    from harness.sweeps.store import check_target

    root, resuming = check_target(out, executor["resume"])  # again in run_sweep; here first
    check_writable(root, "resume" if resuming else "out")
    if controllers is None:
        controllers = [kw.pop("controller")]
    controllers = with_decision_interval(controllers, kw.pop("decision_interval"))
    for controller in controllers:
        check_loadable(controller, "--controller" if len(controllers) == 1 else "--controllers")
    return SweepOptions(
        controller=",".join(controllers), seeds=seed_list, out=out, **durations, **executor
    )


# ---- the group ------------------------------------------------------------------------------
class ReproduceGroup(click.Group):
    """Subcommands of this module and lazily imported ones; an unknown name is one line that
    lists the experiments there are."""

    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted({*super().list_commands(ctx), *LAZY_COMMANDS})

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        if cmd_name not in self.commands and cmd_name in LAZY_COMMANDS:
            module, attribute = LAZY_COMMANDS[cmd_name].split(":")
            self.add_command(getattr(importlib.import_module(module), attribute), cmd_name)
        return super().get_command(ctx, cmd_name)

    def resolve_command(
        self, ctx: click.Context, args: list[str]
    ) -> tuple[str | None, click.Command | None, list[str]]:
        name = args[0]
        if not name.startswith("-") and self.get_command(ctx, name) is None:
            allowed = ", ".join(self.list_commands(ctx))
            raise HarnessError(f"reproduce: unknown experiment {name!r}; allowed: {allowed}")
        return super().resolve_command(ctx, args)


@click.group(cls=ReproduceGroup, invoke_without_command=True)
@click.pass_context
def reproduce(ctx: click.Context) -> None:
    """Reproduce the paper's evaluation: Figs. 6-9 and Table 1 (see docs/reproduce.md)."""
    if ctx.invoked_subcommand is None:
        allowed = ", ".join(ctx.command.list_commands(ctx))  # type: ignore[attr-defined]
        raise HarnessError(f"reproduce: give an experiment, one of: {allowed}")


def _magnitude(text: str, option: str = "--magnitude") -> float:
    return ranges.magnitude(text, option)


def _one_frequency(text: str, option: str) -> float:
    return ranges.frequency(text, option)


# ---- fig6, fig7 -----------------------------------------------------------------------------
def _scan_command(figure: str) -> Callable:
    same = figure == "fig7"
    what = "f_x = f_y" if same else f"f_x with f_y fixed at {FIG6_FY_HZ:g} Hz"

    @click.option(
        "--fx",
        default=None,
        help=f"Frequencies f_x (Hz{', f_y = f_x' if same else ''}) [default: the scale's].",
    )
    @click.option(
        "--magnitude",
        default=f"{TRAINING_MAGNITUDE_DEG:g}",
        show_default=True,
        help="m_x = m_y (deg); the paper's training magnitude.",
    )
    @reproduce_options(figure)
    def command(**kw: Any) -> None:
        from harness.reproduce import scan

        preset = resolve_scale(kw.pop("scale"), scan.SCALES, fx=kw.pop("fx"), seeds=kw.pop("seeds"))
        fy = None if same else _one_frequency(kw.pop("fy"), "--fy")
        settings = scan.ScanSettings(
            figure=figure,
            fxs=ranges.frequencies(preset.fx, "--fx"),
            fy=fy,
            magnitude=_magnitude(kw.pop("magnitude")),
            samples=preset.samples,
        )
        report(scan.run_figure(reproduce_common(figure, kw, preset.seeds), settings))

    command.__doc__ = (
        f"CoP samples and bounds per frequency, versus {what} (the paper's Fig. {figure[3:]}).\n\n"
        f"Writes {figure}.csv (per frequency: success rate, CoP errors, min/max of the sampled "
        f"CoP per axis), trials.csv, cop_samples.csv, manifest.json and {figure}.png (the "
        f"samples, and their bounds per axis against f_x)."
    )
    if not same:
        command = click.option(
            "--fy",
            default=f"{FIG6_FY_HZ:g}",
            show_default=True,
            help="The fixed pitch frequency f_y (Hz).",
        )(command)
    return reproduce.command(figure, short_help=f"CoP samples and bounds versus {what}.")(command)


fig6 = _scan_command("fig6")
fig7 = _scan_command("fig7")


# ---- fig8, fig9 -----------------------------------------------------------------------------
@reproduce.command(short_help="Success-rate bandwidth map over (f_x, f_y), with the paper's.")
@click.option("--fx", default=None, help="Roll frequencies (Hz) [default: the scale's].")
@click.option("--fy", default=None, help="Pitch frequencies (Hz) [default: the scale's].")
@click.option(
    "--magnitude",
    default=f"{TRAINING_MAGNITUDE_DEG:g}",
    show_default=True,
    help="m_x = m_y (deg); the paper's training magnitude.",
)
@reproduce_options("fig8")
def fig8(**kw: Any) -> None:
    """Success rate per (f_x, f_y) cell (the paper's Fig. 8), by the bandwidth sweep.

    Writes fig8.csv (one row per cell), trials.csv, manifest.json and fig8.png (the cells as
    a heat map with the outlines of the 100 % cells, of the paper's 100 % boundary and of
    ankle-pd's shipped quick-grid map), as `harness bandwidth` draws it.
    """
    from harness.reproduce import maps

    preset = resolve_scale(
        kw.pop("scale"), maps.BANDWIDTH_SCALES, fx=kw.pop("fx"), fy=kw.pop("fy"),
        seeds=kw.pop("seeds"),
    )  # fmt: skip
    fxs = ranges.frequencies(preset.fx, "--fx")
    fys = ranges.frequencies(preset.fy, "--fy")
    magnitude = _magnitude(kw.pop("magnitude"))
    report(maps.run_fig8(reproduce_common("fig8", kw, preset.seeds), fxs, fys, magnitude))


@reproduce.command(short_help="Largest m_y and m_x with 100 % success per (f_x, f_y) cell.")
@click.option("--fx", default=None, help="Roll frequencies (Hz) [default: the scale's].")
@click.option("--fy", default=None, help="Pitch frequencies (Hz) [default: the scale's].")
@click.option(
    "--other-deg",
    default=f"{TRAINING_MAGNITUDE_DEG:g}",
    show_default=True,
    help="Magnitude of the axis held fixed (deg); the paper's training magnitude.",
)
@click.option(
    "--tol-deg", default=None, help="Bisection stops this close (deg) [default: the scale's]."
)
@click.option("--max-deg", default="60", show_default=True, help="Top of the search (deg).")
@reproduce_options("fig9")
def fig9(**kw: Any) -> None:
    """Per cell, the largest pitch (m_y) and roll (m_x) magnitude with 100 % success (the
    paper's Fig. 9), by the magnitude sweep (bisection), the other axis at --other-deg.

    Writes fig9.csv (one row per axis and cell), trials.csv, manifest.json and the paper's
    four panels: fig9a.png (pitch, 3-D), fig9b.png (pitch), fig9c.png (roll, 3-D), fig9d.png.
    """
    from harness.reproduce import maps

    preset = resolve_scale(
        kw.pop("scale"), maps.MAGNITUDE_SCALES, fx=kw.pop("fx"), fy=kw.pop("fy"),
        seeds=kw.pop("seeds"), tol_deg=kw.pop("tol_deg"),
    )  # fmt: skip
    fxs = ranges.frequencies(preset.fx, "--fx")
    fys = ranges.frequencies(preset.fy, "--fy")
    other, tol, top = search_magnitudes(kw.pop("other_deg"), preset.tol_deg, kw.pop("max_deg"))
    search = maps.SearchSettings(other_deg=other, tol_deg=tol, max_deg=top)
    report(maps.run_fig9(reproduce_common("fig9", kw, preset.seeds), fxs, fys, search))


# ---- table1 ---------------------------------------------------------------------------------
def parse_controllers(text: str) -> list[str]:
    names = [name.strip() for name in text.split(",")]
    if not text.strip() or any(not name for name in names):
        raise HarnessError(f"--controllers {text!r}: give a comma list of controller names")
    duplicates = sorted({name for name in names if names.count(name) > 1})
    if duplicates:
        raise HarnessError(f"--controllers {text!r} names {', '.join(duplicates)} twice")
    return names


@reproduce.command(short_help="Success rate, CoP error, standing time per controller, vs paper.")
@click.option(
    "--controllers",
    "--controller",
    "controllers",
    default=",".join(TABLE1_CONTROLLERS),
    show_default=True,
    help="Comma list of registered controllers or FMUs.",
)
@click.option(
    "--frequency", default=f"{FIG6_FY_HZ:g}", show_default=True, help="f_x = f_y (Hz), Table 1's."
)
@click.option(
    "--magnitude",
    default=f"{paper.TABLE1_MAGNITUDE_DEG.value:g}",
    show_default=True,
    help="m_x = m_y (deg), Table 1's ±30°.",
)
@reproduce_options("table1", controller=False)
def table1(**kw: Any) -> None:
    """Table 1: per controller, at one platform setting over --seeds seeds: success rate,
    CoP error (standing phase and time-matched), standing time; and the paper's values.

    Writes table1.csv (one row per controller, source `ours`, and the paper's rows, source
    `paper`), table1_trials.csv (per trial, with the fall penalty), table1_columns.csv (what
    each column is), trials.csv, cop_samples.csv, manifest.json and table1.png.
    """
    from harness.reproduce import table1 as t1

    preset = resolve_scale(kw.pop("scale"), t1.SCALES, seeds=kw.pop("seeds"))
    controllers = parse_controllers(kw.pop("controllers"))
    frequency = _one_frequency(kw.pop("frequency"), "--frequency")
    magnitude = _magnitude(kw.pop("magnitude"))
    common = reproduce_common("table1", kw, preset.seeds, controllers)
    report(t1.run_table(common, controllers, frequency, magnitude))


COMMANDS = (fig6, fig7, fig8, fig9, table1)

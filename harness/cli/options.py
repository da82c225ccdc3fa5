"""Options that several commands share: a path that cannot be empty, the training preset,
seed and folder of ``harness train``, and the ``--scale`` of ``harness reproduce``."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import click

from harness.reproduce.scales import SCALES

F = TypeVar("F", bound=Callable[..., Any])


class OutPath(click.Path):
    """A path option that refuses an empty value: ``Path("")`` would be the current folder,
    and ``--out=`` would silently write there."""

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:
        if isinstance(value, str) and not value.strip():
            self.fail("is empty; give a path", param, ctx)
        return super().convert(value, param, ctx)


def decision_interval_option() -> Callable[[F], F]:
    """``--decision-interval`` of the commands that run trials (evaluate, sweeps, reproduce)."""
    return click.option(
        "--decision-interval",
        default=None,
        help="Seconds between two decisions of a discrete-action controller "
        "(random, hgp, hgp-dqn, dqn, ankle-pd-discrete; default 0.1, for hgp its table's "
        "and for hgp-dqn and dqn their weights': 0.5 for the shipped ones).",
    )


def scale_option(f: F) -> F:
    """``--scale quick|paper`` (default quick); the experiment turns it into sizes with
    :func:`harness.reproduce.scales.resolve_scale`."""
    return click.option(
        "--scale",
        type=click.Choice(SCALES),
        default="quick",
        show_default=True,
        help="quick: coarse and small (minutes on 2 cores); paper: the paper's sizes.",
    )(f)


def _former_profile_name(ctx: click.Context, _param: click.Parameter, value: str | None) -> None:
    """``--profile`` was ``--preset``'s name before "profile" came to mean only the platform's
    motion; it still works, silently (command lines already written down use it), and is
    eager so that it is read before ``--preset``."""
    if value is not None:
        ctx.meta["former_profile"] = value


def _preset(ctx: click.Context, _param: click.Parameter, value: str | None) -> str:
    return value if value is not None else ctx.meta.get("former_profile", "quick")


def training_options(preset_help: str, out_default: Path | None, out_help: str) -> Callable[[F], F]:
    """``--preset NAME`` (hidden former name ``--profile``), ``--seed N``, ``--out DIR``."""

    def decorate(command: F) -> F:
        options = [
            click.option("--preset", callback=_preset, help=f"{preset_help}  [default: quick]"),
            click.option(
                "--profile",
                hidden=True,
                is_eager=True,
                expose_value=False,
                callback=_former_profile_name,
            ),
            click.option(
                "--seed", default=0, show_default=True, type=int, help="Seed of the whole run."
            ),
            click.option(
                "--out",
                default=out_default,
                show_default=out_default is not None,
                type=OutPath(path_type=Path),
                help=out_help,
            ),
        ]
        for option in reversed(options):
            command = option(command)
        return command

    return decorate

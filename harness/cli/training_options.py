"""The options every ``harness train`` command shares: the preset, the seed, the folder."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import click

from harness.common.outputs import OutPath

F = TypeVar("F", bound=Callable[..., Any])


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

"""``harness reproduce fig4b`` and ``fig5``: the learning-curve figures
(:mod:`harness.reproduce.learning`), registered lazily by :mod:`harness.cli.reproduce`."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import click

from harness.cli.options import OutPath, scale_option
from harness.common.errors import HarnessError
from harness.reproduce.scales import default_out


def _options(name: str) -> Callable[[Callable], Callable]:
    def decorate(f: Callable) -> Callable:
        for option in reversed(
            [
                scale_option,
                click.option("--seeds", type=int, default=None,
                             help="Training seeds per curve (default: the scale's)."),
                click.option("--seed", type=int, default=0, show_default=True,
                             help="First seed."),
                click.option("--episodes", type=int, default=None,
                             help="Episodes per run (default: the scale's)."),
                click.option("--workers", type=int, default=2, show_default=True,
                             help="Runs in parallel (processes)."),
                click.option("--out", type=OutPath(path_type=Path),
                             default=default_out(name), show_default=True,
                             help="Folder for the runs, the CSV and the PNG."),
            ]
        ):  # fmt: skip
            f = option(f)
        return f

    return decorate


def _numbers(text: str) -> list[float]:
    values = []
    for part in text.split(","):
        try:
            values.append(float(part))
        except ValueError:
            raise HarnessError(f"λ {part.strip()!r} is not a number") from None
    return values


@click.command("fig4b")
@_options("fig4b")
@click.option("--lambdas", default="0,0.6,0.8", show_default=True, help="Comma-separated λ values.")
def fig4b(
    scale: str, seeds: int | None, seed: int, episodes: int | None, workers: int, out: Path,
    lambdas: str,
) -> None:  # fmt: skip
    """Learning curves of HGP + DQN(λ) for several λ over seeds (paper, Fig. 4b)."""
    from harness.reproduce import learning

    sizes = learning.learning_sizes(scale, seeds, episodes)
    _run("fig4b", learning.fig4b_runs(_numbers(lambdas), sizes.seeds, seed), sizes, seed, workers,
         out)  # fmt: skip


@click.command("fig5")
@_options("fig5")
@click.option("--lambda", "lam", type=float, default=0.6, show_default=True, help="λ.")
def fig5(
    scale: str, seeds: int | None, seed: int, episodes: int | None, workers: int, out: Path,
    lam: float,
) -> None:  # fmt: skip
    """Hybrid against DQN(λ) alone and HGP only, over seeds (paper, Fig. 5c)."""
    from harness.reproduce import learning

    sizes = learning.learning_sizes(scale, seeds, episodes)
    _run("fig5", learning.fig5_runs(lam, sizes.seeds, seed), sizes, seed, workers, out)


def _run(name: str, runs: list, sizes: object, seed: int, workers: int, out: Path) -> None:
    """Check the rest before any run starts (the λ were checked making the runs), then run."""
    from harness.reproduce import learning

    learning.check_run_settings(seed, workers, out)
    click.echo(f"{learning.run_figure(name, runs, sizes, out, workers)}: {len(runs)} runs")

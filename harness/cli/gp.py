"""The ``hgp`` click command (registered by ``harness.cli`` under ``harness train``)."""

from __future__ import annotations

from pathlib import Path

import click

from harness.cli.options import training_options


@click.command("hgp")
@training_options(
    "Pipeline settings: quick (the cop state at 0.5 s decisions, minutes), quick-level (the "
    "same for the level-pelvis IK, ik = 1: the hybrid's table), paper-quick (the paper's "
    "state and random data, minutes) or paper (the paper's data budget, hours).",
    Path("results/train/hgp"),
    "Folder for transitions.npz, hgp_table.npz and manifest.json.",
)
@click.option(
    "--decision-interval",
    default=None,
    type=float,
    help="Seconds between two decisions of the data-collection policy (and of the table) "
    "[default: the preset's, 0.5 for quick, 0.1 for paper-quick and paper].",
)
def hgp(preset: str, seed: int, decision_interval: float | None, out: Path) -> None:
    """Collect data on the plant, fit the two-layer HGP, write the reduced action table that
    the `hgp` controller loads."""
    from gp.train import HGPTraining, train
    from harness.common.outputs import check_writable

    run = HGPTraining(preset, seed, out, decision_interval)
    run.resolved()  # an unknown preset fails before any simulation starts
    check_writable(out, "out")  # before the data collection, not after it
    result = train(run)
    m = result.manifest
    click.echo(
        f"{result.table_path}: {m['grid_states']} states, "
        f"{m['reduced_set_size_mean']:.1f} actions per state on average, from {m['tuples']} "
        f"tuples ({m['falls']} episodes ended in a fall) in {m['timings_s']['total_s']:.0f} s"
    )
    click.echo(
        f"use it: NAO_HARNESS_HGP_TABLE={result.table_path} harness evaluate --controller hgp"
    )

"""The ``dqn`` click command (registered by ``harness.cli`` under ``harness train``)."""

from __future__ import annotations

from pathlib import Path

import click

from harness.cli.names import option_names
from harness.cli.options import OutPath, training_options

# The library's parameters whose options are not named by click's rule (``max_steps`` ->
# ``--max-steps``, see harness.cli.names.option_name).
DQN_OPTIONS = {"use_hgp": "--no-hgp"}


@click.command("dqn")
@click.option(
    "--lambda",
    "lam",
    default=None,
    type=float,
    help="λ of the λ-returns, within [0, 1] (default: the preset's, 0.6 as in the paper).",
)
@training_options(
    "Training settings: quick (minutes) or paper (322 episodes of 20 000 steps).",
    Path("results/train/dqn"),
    "Folder for curve.csv/png, checkpoint.pt, weights.pt and manifest.json.",
)
@click.option("--resume", is_flag=True, help="Continue the run in --out from its checkpoint.")
@click.option(
    "--no-hgp",
    is_flag=True,
    help="All 121 actions in every state (the paper's 'DQN(λ) alone'), no HGP table.",
)
@click.option(
    "--table",
    default=None,
    type=OutPath(path_type=Path),
    help="HGP reduced action table (default: as the hgp controller finds it).",
)
@click.option("--episodes", default=None, type=int, help="Override the preset's episode count.")
@click.option(
    "--max-steps", default=None, type=int, help="Override the preset's budget of decisions."
)
@click.option(
    "--decision-interval",
    default=None,
    type=float,
    help="Seconds between two of the learner's decisions [default: the preset's, 0.5 for quick].",
)
@click.option(
    "--inputs",
    default=None,
    help="What the Q-network reads, comma-separated from state (S), cop_lowpass (ē) and "
    "previous_action [default: the preset's; quick: all three].",
)
@click.option(
    "--ik",
    default=None,
    type=int,
    help="IK family the actions drive: 0 parallelogram, 1 level pelvis [default: the "
    "preset's, 1 for quick]; the HGP table must be of the same family (default: the shipped "
    "one of it).",
)
def dqn(
    lam: float | None,
    preset: str,
    seed: int,
    out: Path,
    resume: bool,
    no_hgp: bool,
    table: Path | None,
    episodes: int | None,
    max_steps: int | None,
    decision_interval: float | None,
    inputs: str | None,
    ik: int | None,
) -> None:
    """Train DQN(λ) on the co-simulated robot (with the HGP's reduced action sets unless
    --no-hgp); the `hgp-dqn` and `dqn` controllers load the weights it writes."""
    import sys

    from tqdm import tqdm

    from controller.dqn_train import DQNTraining, train
    from harness.common.outputs import check_writable

    run = DQNTraining(
        preset=preset, seed=seed, out=out, lam=lam, use_hgp=not no_hgp, episodes=episodes,
        max_steps=max_steps, decision_interval=decision_interval, table=table, resume=resume,
        inputs=None if inputs is None else tuple(v.strip() for v in inputs.split(",")),
        ik=ik,
    )  # fmt: skip
    with option_names(**DQN_OPTIONS):
        settings = run.resolved()
        # Episodes are the unit the user sets; the bar shows them on a terminal only.
        bar = tqdm(total=settings.episodes, unit="episode", file=sys.stderr,
                   disable=not sys.stderr.isatty(), dynamic_ncols=True)  # fmt: skip

        def progress(done: int, total: int) -> None:
            bar.n = done
            bar.refresh()

        check_writable(out, "out")  # before hours of training, not after
        try:
            result = train(run, progress)
        finally:
            bar.close()
    m = result.manifest
    click.echo(
        f"{result.weights_path}: {m['episodes_run']} episodes, {m['steps']} steps, "
        f"{m['successes']} without a fall, in {m['wall_time_s']:.0f} s ({m['steps_per_s']:.0f} "
        "steps/s)"
    )
    variable = "NAO_HARNESS_HGP_DQN_WEIGHTS" if not no_hgp else "NAO_HARNESS_DQN_WEIGHTS"
    name = "hgp-dqn" if not no_hgp else "dqn"
    click.echo(f"use it: {variable}={result.weights_path} harness evaluate --controller {name}")


@click.command("sb3")
@click.option(
    "--algo",
    required=True,
    type=click.Choice(["sac", "ppo", "dqn"]),
    help="Stable-Baselines3 algorithm: sac and ppo act on the Box action, dqn on the 121.",
)
@training_options(
    "Training budget: quick (20 000 decisions) or long (500 000).",
    None,
    "Folder for model.zip, env.json, curve.csv/png, checkpoints/ and manifest.json "
    "[default: results/train/sb3-ALGO].",
)
@click.option(
    "--envs", default=1, show_default=True, type=int, help="Environments (one process each)."
)
@click.option("--timesteps", default=None, type=int, help="Override the preset's decisions.")
def sb3(
    algo: str, preset: str, seed: int, out: Path | None, envs: int, timesteps: int | None
) -> None:
    """Train a Stable-Baselines3 agent on the environment nao_harness/PlatformBalance-v0;
    the controller `sb3:DIR/model.zip` evaluates it in every command."""
    import sys

    from tqdm import tqdm

    from controller.sb3_train import SB3Training, train
    from harness.common.outputs import check_writable

    run = SB3Training(algo, preset, seed, out, envs, timesteps)
    settings = run.resolved()
    total = settings.timesteps if timesteps is None else timesteps
    bar = tqdm(total=max(total, 0), unit="decision", file=sys.stderr,
               disable=not sys.stderr.isatty(), dynamic_ncols=True)  # fmt: skip

    def progress(done: int, total: int) -> None:
        bar.n = done
        bar.refresh()

    check_writable(run.folder(), "out")  # before the training, not after
    try:
        result = train(run, progress)
    finally:
        bar.close()
    m = result.manifest
    click.echo(
        f"{result.model_path}: {m['timesteps']} decisions, {m['episodes_run']} episodes, "
        f"{m['successes']} without a fall, in {m['wall_time_s']:.0f} s ({m['steps_per_s']:.0f} "
        "decisions/s)"
    )
    click.echo(f"use it: harness evaluate --controller sb3:{result.model_path}")

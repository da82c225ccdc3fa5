"""``harness train dqn``: DQN(λ) episodes on the co-simulated robot, curves and checkpoints.

Every episode is one closed-loop run of the harness (:class:`harness.trials.trial.Trial`:
platform -> plant -> sensors -> controller through the co-simulation master), stepped one
decision at a time as the Gymnasium environment :class:`harness.trials.envs.PlatformBalanceEnv`,
the one way every learner steps the loop: the agent acts on the state the controller reads,
and the environment's controller applies its action. An episode ends at a fall or after
``episode_length_s``; then robot and platform are reset to their initial state (FMI reset),
as in the paper, and the next one starts.

Outputs in ``--out``:

* ``curve.csv``: one row per episode: ``episode, return, steps, end_time_s, success,
  cop_err_true_mean_m, cop_err_filtered_mean_m, epsilon, loss, wall_time_s``;
* ``curve.png``: return and mean CoP error per episode;
* ``checkpoint.pt``: everything to continue exactly (network, optimiser, replay memory,
  random generators), written every ``checkpoint_every`` episodes and at the end;
  ``--resume`` continues from it;
* ``weights.pt``: the trained Q-network and its configuration, what the ``hgp-dqn`` and
  ``dqn`` controllers load (:mod:`controller.dqn`);
* ``manifest.json``: command, preset, seed, counts, wall time, versions, SHA-256 of files.
"""

from __future__ import annotations

import json
import logging
import math
import platform
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import torch

from controller.dqn_lambda import DQNLambda
from controller.dqn_observation import observation
from controller.dqn_presets import PRESETS, DQNPreset, get_preset, make_preset
from harness.common.bounds import check_seed
from harness.common.errors import HarnessError, ParameterError
from harness.common.io import file_sha256, write_csv_atomic, write_json_atomic

log = logging.getLogger(__name__)

WEIGHTS_FORMAT = "nao-harness-dqn-weights"
WEIGHTS_VERSION = 1
CURVE_COLUMNS = (
    "episode",
    "return",
    "steps",
    "end_time_s",
    "success",
    "cop_err_true_mean_m",
    "cop_err_filtered_mean_m",
    "epsilon",
    "loss",
    "wall_time_s",
)


@dataclass(frozen=True)
class DQNTraining:
    """One DQN(λ) training run (``harness train dqn``): what :func:`train` takes.

    ``preset`` is a name of :data:`PRESETS` or a :class:`DQNPreset`; ``lam``,
    ``use_hgp``, ``episodes``, ``max_steps``, ``decision_interval``, ``inputs`` and ``ik`` (the
    IK family) override it where not None. ``table`` is the HGP table (default:
    ``NAO_HARNESS_HGP_TABLE``, else the shipped table of the run's IK family); ``resume``
    continues the run in ``out`` from its checkpoint.
    """

    preset: str | DQNPreset = "quick"
    seed: int = 0
    out: Path | str = Path("results/train/dqn")
    lam: float | None = None
    use_hgp: bool | None = None
    episodes: int | None = None
    max_steps: int | None = None
    decision_interval: float | None = None
    table: Path | str | None = None
    resume: bool = False
    inputs: tuple[str, ...] | None = None
    ik: int | None = None

    def resolved(self) -> DQNPreset:
        """The preset with the overrides put in (checked)."""
        base = self.preset if isinstance(self.preset, DQNPreset) else get_preset(self.preset)
        return make_preset(
            base,
            lam=self.lam,
            use_hgp=base.dqn.use_hgp if self.use_hgp is None else self.use_hgp,
            episodes=self.episodes,
            max_steps=self.max_steps,
            decision_interval=self.decision_interval,
            inputs=self.inputs,
            ik=self.ik,
        )


def train(run: DQNTraining, progress: Callable[[int, int], None] | None = None) -> TrainResult:
    """Run (or continue, with ``run.resume``) the training run ``run``; see :func:`train_dqn`."""
    table = None if run.table is None else Path(run.table)
    return train_dqn(run.resolved(), run.seed, run.out, run.resume, table, progress)


def episode_seed(seed: int, episode: int) -> int:
    """The sensors' noise seed of one episode, derived from the run's seed."""
    return int(np.random.SeedSequence([seed, episode, 0xE9]).generate_state(1)[0])


def episode_options(preset: DQNPreset, seed: int) -> dict[str, float] | None:
    """The scenario settings one episode draws (``reset(options=...)``), from its episode
    seed: with ``preset.magnitude_min_deg``, its roll and pitch magnitudes, each uniform from
    [magnitude_min_deg, mx] and [magnitude_min_deg, my] (the environment's curriculum then
    scales them), and with ``preset.frequency_max_hz`` its roll and pitch frequencies, each
    uniform from [0, frequency_max_hz]; None where every episode has the preset's scenario."""
    low = preset.magnitude_min_deg
    options: dict[str, float] = {}
    if low is not None:
        m = np.random.default_rng([seed, 7]).uniform(low, (preset.mx, preset.my))
        options.update(mx=round(float(m[0]), 3), my=round(float(m[1]), 3))
    if preset.frequency_max_hz is not None:
        f = np.random.default_rng([seed, 8]).uniform(0.0, preset.frequency_max_hz, 2)
        options.update(fx=round(float(f[0]), 4), fy=round(float(f[1]), 4))
    return options or None


# ---- the weights artifact -----------------------------------------------------------------------
def save_weights(
    path: Path, agent: DQNLambda, provenance: dict[str, Any], table_sha256: str | None
) -> Path:
    """The trained network and what it needs to be rebuilt (loads with weights_only=True)."""
    payload = {
        "format": WEIGHTS_FORMAT,
        "version": WEIGHTS_VERSION,
        "config": json.dumps(asdict(agent.config), sort_keys=True),
        "cop_desired": list(agent.cop_desired),
        "table_sha256": table_sha256 or "",
        "provenance": json.dumps(provenance, sort_keys=True),
        "q": agent.q.state_dict(),
    }
    return _torch_save_atomic(payload, path)


def _torch_save_atomic(payload: dict[str, Any], path: Path) -> Path:
    tmp = path.with_name(path.name + ".tmp")
    torch.save(payload, tmp)
    tmp.replace(path)  # never a half-written file in place of a good one
    return path


# ---- one episode ---------------------------------------------------------------------------------
def run_episode(
    env: Any, agent: DQNLambda, seed: int, options: dict[str, Any] | None = None
) -> dict[str, Any]:
    """One training episode on the environment (:class:`harness.trials.envs.PlatformBalanceEnv`,
    the trial loop paused at each decision); returns its curve row (without wall time)."""
    steps_before = agent.steps
    rewards_before = agent.reward_total
    _, info = env.reset(seed=seed, options=options)
    # X = [S, ē, a_prev] from S as the controller reads it (float64, not the float32 copy)
    state = observation(info["state"], info["cop_error_lp"], info["previous_action"])
    while True:
        last_state = state
        _, _, fallen, truncated, info = env.step(agent.act(state))
        state = observation(info["state"], info["cop_error_lp"], info["previous_action"])
        if fallen or truncated:
            break
    # A fall is terminal; its transition starts at the last decision's state.
    agent.end_episode(fallen, last_state)
    stats = info["episode_stats"]
    return {
        "return": round(agent.reward_total - rewards_before, 6),
        "steps": agent.steps - steps_before,
        "end_time_s": round(float(info["time_s"]), 4),
        "success": not fallen,
        "cop_err_true_mean_m": stats["cop_err_true_mean_m"],
        "cop_err_filtered_mean_m": stats["cop_err_filtered_mean_m"],
        "epsilon": round(agent.config.epsilon(agent.steps), 6),
        "loss": agent.last_loss,
        # not a curve column: the manifest counts them (a fall to the learner)
        "solver_failure": "solver_failure" in info,
    }


# ---- the run ------------------------------------------------------------------------------------
@dataclass
class TrainResult:
    out: Path
    curve: pd.DataFrame
    weights_path: Path
    manifest: dict[str, Any]


def load_table_for(preset: DQNPreset, table: Path | None) -> tuple[Any | None, str | None]:
    """The reduced action table (hgp-dqn) and its SHA-256; none for DQN(λ) alone."""
    if not preset.dqn.use_hgp:
        return None, None
    from controller.hgp import load_table, table_path

    path = table_path(table, preset.ik)
    hgp_table = load_table(path)
    if hgp_table.ik != preset.ik:
        raise HarnessError(
            f"HGP table {str(path)!r} models the robot driven through IK family "
            f"{hgp_table.ik}, but the run's actions drive IK family {preset.ik}"
        )
    return hgp_table, file_sha256(path)


def train_dqn(
    preset: DQNPreset,
    seed: int,
    out: Path | str,
    resume: bool = False,
    table: Path | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> TrainResult:
    """Run (or continue) a training run; every artifact is written into ``out``."""
    check_seed(seed)
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ParameterError("{out} {path!r} exists and is not a folder", "out", path=str(out))
    checkpoint = out / "checkpoint.pt"
    if resume and not checkpoint.is_file():
        raise ParameterError(
            "{resume}: no checkpoint.pt in {path!r} to continue from", "resume", path=str(out)
        )
    if not resume and checkpoint.exists():
        raise ParameterError(
            "{out} {path!r} already holds a training run; use {resume} or a new folder",
            "out",
            "resume",
            path=str(out),
        )
    hgp_table, table_sha = load_table_for(preset, table)
    settings = {"preset": asdict(preset), "seed": seed, "table_sha256": table_sha}
    out.mkdir(parents=True, exist_ok=True)

    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # a small network: one thread is fastest, and reproducible
    try:
        return _train(preset, seed, out, resume, hgp_table, table_sha, settings, progress)
    finally:
        torch.set_num_threads(threads)  # the caller's setting, e.g. for the GP fits


def _train(
    preset: DQNPreset,
    seed: int,
    out: Path,
    resume: bool,
    hgp_table: Any | None,
    table_sha: str | None,
    settings: dict[str, Any],
    progress: Callable[[int, int], None] | None,
) -> TrainResult:
    from harness.trials.envs import PlatformBalanceEnv
    from harness.trials.trial import CONTROL_STEP, desired_cop

    checkpoint = out / "checkpoint.pt"
    cop_d = desired_cop(CONTROL_STEP)
    agent = DQNLambda(preset.dqn, cop_d, hgp_table, seed=seed)
    rows: list[dict[str, Any]] = []
    start_episode = 0
    wall_before = 0.0
    if resume:
        state = _load_checkpoint(checkpoint)
        if _learning_settings(json.loads(state["settings"])) != _learning_settings(
            json.loads(json.dumps(settings))
        ):
            raise ParameterError(
                "{resume}: the checkpoint in {path!r} was made with other settings "
                "(preset, seed, λ, {use_hgp} or table); use the same ones or a new folder",
                "resume",
                "use_hgp",
                path=str(out),
            )
        agent.load_state_dict(state["agent"])
        rows = json.loads(state["curve"])
        for row in rows:  # checkpoints of version 0.1.0 named the column wall_s
            if "wall_s" in row:
                row["wall_time_s"] = row.pop("wall_s")
        start_episode = len(rows)
        wall_before = float(state.get("wall_time_s", state.get("wall_s", 0.0)))
    # The trial loop as the environment every learner steps; one decision per env step.
    env = PlatformBalanceEnv(
        fx=preset.fx, fy=preset.fy, mx=preset.mx, my=preset.my,
        duration=preset.episode_length_s, decision_interval=preset.decision_interval,
        curriculum_episodes=preset.curriculum_episodes, curriculum_start=preset.curriculum_start,
        ik=preset.ik,
    )  # fmt: skip
    env.episodes = start_episode  # the curriculum's clock, where a resumed run left it
    wall = time.perf_counter()
    try:
        for episode in range(start_episode, preset.episodes):
            if agent.steps >= preset.max_steps:
                log.info("step budget of %d reached after %d episodes", preset.max_steps,
                         episode)  # fmt: skip
                break
            eseed = episode_seed(seed, episode)
            row = {"episode": episode,
                   **run_episode(env, agent, eseed, episode_options(preset, eseed))}  # fmt: skip
            row["wall_time_s"] = round(wall_before + time.perf_counter() - wall, 3)
            rows.append(row)
            if progress is not None:
                progress(episode + 1, preset.episodes)
            if (episode + 1) % preset.checkpoint_every == 0:
                _save_checkpoint(checkpoint, agent, settings, rows)
    finally:
        env.close()
    _save_checkpoint(checkpoint, agent, settings, rows)
    curve = pd.DataFrame(rows, columns=list(CURVE_COLUMNS))
    write_csv_atomic(curve, out / "curve.csv")
    from harness.reports.plots import learning_curve

    learning_curve(curve, out / "curve.png", title=_title(preset))
    command = _command(preset, seed)
    provenance = {"command": command, **settings, "episodes_run": len(rows)}
    weights = save_weights(out / "weights.pt", agent, provenance, table_sha)
    total_wall = float(rows[-1]["wall_time_s"]) if rows else 0.0
    manifest = {
        "command": command,
        **settings,
        "episodes_run": len(rows),
        "steps": agent.steps,
        "updates": agent.updates,
        "refreshes": agent.refreshes,
        "memory": len(agent.memory),
        "successes": int(sum(bool(r["success"]) for r in rows)),
        "solver_failures": int(sum(bool(r.get("solver_failure")) for r in rows)),
        "wall_time_s": round(total_wall, 2),
        "steps_per_s": round(agent.steps / total_wall, 1) if total_wall > 0 else math.nan,
        "files": {"weights.pt": file_sha256(weights), "curve.csv": file_sha256(out / "curve.csv")},
        "versions": {
            "python": platform.python_version(),
            "torch": torch.__version__,
            "numpy": np.__version__,
        },
    }
    write_json_atomic(manifest, out / "manifest.json")
    return TrainResult(out, curve, weights, manifest)


def _command(preset: DQNPreset, seed: int) -> str:
    """The command line that makes this run (the named preset plus its overrides)."""
    named = PRESETS.get(preset.name)
    words = [f"harness train dqn --lambda {preset.dqn.lam:g} --preset {preset.name}"]
    words.append(f"--seed {seed}")
    if not preset.dqn.use_hgp:
        words.append("--no-hgp")
    if named is None or preset.episodes != named.episodes:
        words.append(f"--episodes {preset.episodes}")
    if named is None or preset.max_steps != named.max_steps:
        words.append(f"--max-steps {preset.max_steps}")
    if named is None or preset.decision_interval != named.decision_interval:
        words.append(f"--decision-interval {preset.decision_interval:g}")
    if named is None or preset.dqn.inputs != named.dqn.inputs:
        words.append(f"--inputs {','.join(preset.dqn.inputs)}")
    if named is None or preset.ik != named.ik:
        words.append(f"--ik {preset.ik}")
    return " ".join(words)


def _learning_settings(settings: dict[str, Any]) -> dict[str, Any]:
    """What decides the learning; the episode count and step budget only say when to stop,
    so a resumed run may extend them. Checkpoints of version 0.1.0 call the preset
    "profile"; checkpoints from before the IK family was a setting drove the parallelogram."""
    settings = dict(settings)
    named = settings.pop("preset", None) or settings.pop("profile")
    preset = {k: v for k, v in named.items() if k not in ("episodes", "max_steps")}
    preset.setdefault("ik", 0)
    preset.setdefault("magnitude_min_deg", None)  # before per-episode magnitudes existed
    preset.setdefault("frequency_max_hz", None)  # before per-episode frequencies existed
    if isinstance(preset.get("dqn"), dict):  # before sets around the previous action existed
        preset["dqn"] = {"neighbourhood": "", **preset["dqn"]}
    return {**settings, "preset": preset}


def _title(preset: DQNPreset) -> str:
    which = "HGP + DQN(λ)" if preset.dqn.use_hgp else "DQN(λ) alone"
    return (
        f"{which}, λ = {preset.dqn.lam:g}: {preset.fx:g} / {preset.fy:g} Hz, "
        f"{preset.magnitudes()} roll/pitch"
    )


def _save_checkpoint(
    path: Path, agent: DQNLambda, settings: dict[str, Any], rows: list[dict[str, Any]]
) -> None:
    payload = {
        "format": "nao-harness-dqn-checkpoint",
        "settings": json.dumps(settings, sort_keys=True),
        "agent": agent.state_dict(),
        "curve": json.dumps(rows),
        "wall_time_s": float(rows[-1]["wall_time_s"]) if rows else 0.0,
    }
    _torch_save_atomic(payload, path)


def _load_checkpoint(path: Path) -> dict[str, Any]:
    try:
        state = torch.load(path, weights_only=True)
    except Exception as exc:
        raise HarnessError(
            f"checkpoint {str(path)!r} is not readable ({type(exc).__name__})"
        ) from None
    if not isinstance(state, dict) or state.get("format") != "nao-harness-dqn-checkpoint":
        raise HarnessError(f"{str(path)!r} is not a DQN(λ) checkpoint")
    return state


__all__ = [
    "CURVE_COLUMNS",
    "PRESETS",
    "DQNPreset",
    "DQNTraining",
    "TrainResult",
    "episode_options",
    "get_preset",
    "make_preset",
    "save_weights",
    "train",
    "train_dqn",
]

"""``harness train sb3``: a Stable-Baselines3 agent (SAC, PPO or DQN) on PlatformBalance-v0.

The agent trains on :class:`harness.trials.envs.PlatformBalanceEnv`, the trial loop itself, with
the scenario of ``harness train dqn`` (0.0333 Hz, 20° on both axes, episodes of at most
30 s) and the scaled observation. SAC and PPO act through the ``Box`` action (the change
per decision), DQN through the paper's 121 actions.

Outputs in ``--out``:

* ``curve.csv``, ``curve.png``: one row per episode, the columns of ``harness train dqn``
  (``epsilon`` is empty; ``loss`` is the agent's last training loss, SAC's critic loss);
* ``checkpoints/``: the model every ``checkpoint_every`` decisions (SB3's own zip);
* ``model.zip``: the trained model, ``SAC.load``/``PPO.load``/``DQN.load`` read it, and so
  does the controller ``sb3:DIR/model.zip``;
* ``env.json``: what the controller needs to act as in training (algorithm, action space,
  observation, decision interval);
* ``manifest.json``: command, preset, seed, counts, wall time, versions, SHA-256 of files.
"""

from __future__ import annotations

import json
import math
import platform
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from controller.dqn_train import CURVE_COLUMNS
from harness.common.bounds import MAX_DECISIONS, check_count, check_seed
from harness.common.cpus import cpu_count
from harness.common.errors import HarnessError, ParameterError
from harness.common.io import file_sha256, write_csv_atomic, write_json_atomic

ALGORITHMS = ("sac", "ppo", "dqn")
ENV_FILE = "env.json"
ENV_FORMAT = "nao-harness-sb3-env"


@dataclass(frozen=True)
class SB3Preset:
    """How long to train, on which scenario, and the network size (kept small to ship)."""

    name: str
    timesteps: int  # decisions over the whole run
    episode_length_s: float = 30.0
    fx: float = 0.0333
    fy: float = 0.0333
    mx: float = 20.0
    my: float = 20.0
    checkpoint_every: int = 5_000
    net_arch: tuple[int, ...] = (64, 64)
    extra: dict[str, Any] = field(default_factory=dict)


PRESETS: dict[str, SB3Preset] = {
    # 20 000 decisions: the budget the DQN(λ) networks had when the SB3 rows were measured.
    "quick": SB3Preset(name="quick", timesteps=20_000),
    "long": SB3Preset(name="long", timesteps=500_000, checkpoint_every=50_000),
}


def get_preset(name: str) -> SB3Preset:
    try:
        return PRESETS[name]
    except KeyError:
        raise HarnessError(
            f"unknown sb3 preset {name!r}; known presets: {', '.join(PRESETS)}"
        ) from None


def env_settings(algo: str, preset: SB3Preset) -> dict[str, Any]:
    """The environment's settings for an algorithm (what ``env.json`` records)."""
    return {
        "action_space": "discrete" if algo == "dqn" else "box",
        "observation": "scaled",
        "fx": preset.fx,
        "fy": preset.fy,
        "mx": preset.mx,
        "my": preset.my,
        "duration": preset.episode_length_s,
    }


def _algorithm(algo: str) -> Any:
    from stable_baselines3 import DQN, PPO, SAC

    return {"sac": SAC, "ppo": PPO, "dqn": DQN}[algo]


def _callback(rows: list[dict[str, Any]], progress: Callable[[int, int], None] | None,
              total: int, wall0: float) -> Any:  # fmt: skip
    from stable_baselines3.common.callbacks import BaseCallback

    class CurveRows(BaseCallback):
        """One curve row per finished episode (from the environment's episode_stats)."""

        def _on_step(self) -> bool:
            for info in self.locals.get("infos", []):
                stats = info.get("episode_stats")
                if stats is None:
                    continue
                values = self.model.logger.name_to_value
                loss = values.get("train/critic_loss", values.get("train/loss", math.nan))
                rows.append({"episode": len(rows), **stats, "epsilon": math.nan,
                             "loss": float(loss),
                             "wall_time_s": round(time.perf_counter() - wall0, 3)})  # fmt: skip
            if progress is not None:
                progress(min(self.num_timesteps, total), total)
            return True

    return CurveRows()


@dataclass
class SB3Result:
    out: Path
    curve: pd.DataFrame
    model_path: Path
    manifest: dict[str, Any]


def train_sb3(
    algo: str,
    preset: SB3Preset,
    seed: int,
    out: Path | str,
    envs: int = 1,
    timesteps: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> SB3Result:
    """Train one agent; every artifact is written into ``out`` (refused if it holds one)."""
    if algo not in ALGORITHMS:
        raise ParameterError(
            "{algo} {value!r} is not known; allowed: {allowed}",
            "algo",
            value=algo,
            allowed=", ".join(ALGORITHMS),
        )
    check_seed(seed)
    # one process and plant per environment: beyond four per CPU they only take turns
    check_count(envs, "envs", 4 * cpu_count())
    if timesteps is not None:
        check_count(timesteps, "timesteps", MAX_DECISIONS)
    total = preset.timesteps if timesteps is None else int(timesteps)
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ParameterError("{out} {path!r} exists and is not a folder", "out", path=str(out))
    if (out / "model.zip").exists() or (out / "checkpoints").exists():
        raise ParameterError(
            "{out} {path!r} already holds a training run; use a new folder", "out", path=str(out)
        )
    import torch
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    from harness.trials.envs import PlatformBalanceEnv, env_fns

    settings = env_settings(algo, preset)
    out.mkdir(parents=True, exist_ok=True)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # small networks: one thread is fastest, and reproducible
    if envs == 1:
        vec = DummyVecEnv([lambda: PlatformBalanceEnv(**settings)])
    else:
        vec = SubprocVecEnv(env_fns(envs, **settings), start_method="spawn")
    rows: list[dict[str, Any]] = []
    wall0 = time.perf_counter()
    kwargs = dict(preset.extra)
    if algo == "ppo":
        # SB3's rollout of 2048 decisions, shorter only for a run shorter than that.
        kwargs["n_steps"] = min(2048, max(8, total // envs))
        kwargs["batch_size"] = min(64, kwargs["n_steps"] * envs)
    try:
        model = _algorithm(algo)(
            "MlpPolicy", vec, seed=seed, device="cpu", verbose=0,
            policy_kwargs={"net_arch": list(preset.net_arch)}, **kwargs,
        )  # fmt: skip
        checkpoints = CheckpointCallback(
            max(1, preset.checkpoint_every // envs), str(out / "checkpoints"), name_prefix=algo
        )
        model.learn(total, callback=CallbackList([checkpoints, _callback(rows, progress, total,
                                                                         wall0)]))  # fmt: skip
        wall = time.perf_counter() - wall0
        model_path = out / "model.zip"
        tmp = out / "model.tmp.zip"
        model.save(tmp)
        tmp.replace(model_path)  # never a half-written model in place of a good one
    finally:
        vec.close()
        torch.set_num_threads(threads)
    write_json_atomic(
        {"format": ENV_FORMAT, "algo": algo, "decision_interval": 0.1, **settings},
        out / ENV_FILE,
    )
    curve = pd.DataFrame(rows, columns=list(CURVE_COLUMNS))
    write_csv_atomic(curve, out / "curve.csv")
    from harness.reports.plots import learning_curve

    learning_curve(curve, out / "curve.png", title=_title(algo, preset))
    command = f"harness train sb3 --algo {algo} --preset {preset.name} --seed {seed}"
    if envs != 1:
        command += f" --envs {envs}"
    if timesteps is not None:
        command += f" --timesteps {total}"
    import stable_baselines3

    manifest = {
        "command": command,
        "algo": algo,
        "preset": asdict(preset),
        "seed": seed,
        "envs": envs,
        "timesteps": int(model.num_timesteps),
        "episodes_run": len(rows),
        "successes": int(sum(bool(r["success"]) for r in rows)),
        "wall_time_s": round(wall, 2),
        "steps_per_s": round(model.num_timesteps / wall, 1) if wall > 0 else math.nan,
        "files": {name: file_sha256(out / name) for name in ("model.zip", ENV_FILE, "curve.csv")},
        "versions": {
            "python": platform.python_version(),
            "torch": torch.__version__,
            "stable_baselines3": stable_baselines3.__version__,
            "numpy": np.__version__,
        },
    }
    write_json_atomic(manifest, out / "manifest.json")
    return SB3Result(out, curve, model_path, manifest)


@dataclass(frozen=True)
class SB3Training:
    """One Stable-Baselines3 training run (``harness train sb3``): what :func:`train` takes.

    ``algo`` is ``sac``, ``ppo`` or ``dqn``; ``preset`` a name of :data:`PRESETS` or an
    :class:`SB3Preset`; ``timesteps`` overrides its budget of decisions where not None;
    ``envs`` environments run in as many processes; ``out`` defaults to
    ``results/train/sb3-ALGO``.
    """

    algo: str
    preset: str | SB3Preset = "quick"
    seed: int = 0
    out: Path | str | None = None
    envs: int = 1
    timesteps: int | None = None

    def resolved(self) -> SB3Preset:
        """The preset (checked)."""
        return self.preset if isinstance(self.preset, SB3Preset) else get_preset(self.preset)

    def folder(self) -> Path:
        """Where the run writes."""
        return Path(f"results/train/sb3-{self.algo}") if self.out is None else Path(self.out)


def train(run: SB3Training, progress: Callable[[int, int], None] | None = None) -> SB3Result:
    """Train the agent of ``run``; see :func:`train_sb3`."""
    return train_sb3(run.algo, run.resolved(), run.seed, run.folder(), run.envs, run.timesteps,
                     progress)  # fmt: skip


def save_model(model: Any, out: Path | str, env: Any) -> Path:
    """Save an SB3 model trained on a :class:`~harness.trials.envs.PlatformBalanceEnv` (``env``, or
    a wrapper of it) as ``out/model.zip`` with the ``env.json`` the ``sb3:`` controller reads;
    for models trained by a script of one's own."""
    algo = type(model).__name__.lower()
    if algo not in ALGORITHMS:
        raise HarnessError(f"an SB3 {type(model).__name__} model: the sb3 controller loads "
                           f"{', '.join(a.upper() for a in ALGORITHMS)}")  # fmt: skip
    env = getattr(env, "unwrapped", env)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    tmp = out / "model.tmp.zip"
    model.save(tmp)
    tmp.replace(out / "model.zip")
    write_json_atomic(
        {"format": ENV_FORMAT, "algo": algo, "decision_interval": env.decision_interval,
         "action_space": env.action_kind, "observation": env.observation_kind,
         **{k: v for k, v in env.scenario_settings.items() if v is not None}},
        out / ENV_FILE,
    )  # fmt: skip
    return out / "model.zip"


def _title(algo: str, preset: SB3Preset) -> str:
    return (
        f"SB3 {algo.upper()}: {preset.fx:g} Hz / {preset.mx:g}° roll, "
        f"{preset.fy:g} Hz / {preset.my:g}° pitch"
    )


def read_env_file(model: Path) -> dict[str, Any]:
    """The ``env.json`` beside a model; a clear HarnessError if it is missing or foreign."""
    path = model.with_name(ENV_FILE)
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        raise HarnessError(
            f"no readable {ENV_FILE} beside {str(model)!r}; `harness train sb3` writes one"
        ) from None
    if not isinstance(data, dict) or data.get("format") != ENV_FORMAT:
        raise HarnessError(f"{str(path)!r} is not the environment file of an sb3 model")
    if data.get("algo") not in ALGORITHMS:
        raise HarnessError(f"{str(path)!r}: algo {data.get('algo')!r} is not one of sac, ppo, dqn")
    return data


__all__ = [
    "ALGORITHMS",
    "PRESETS",
    "SB3Preset",
    "SB3Training",
    "get_preset",
    "read_env_file",
    "save_model",
    "train",
    "train_sb3",
]

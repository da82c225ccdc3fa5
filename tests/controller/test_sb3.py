"""Stable-Baselines3 baselines: `harness train sb3` (tiny runs), the sb3 controllers acting
in a trial as the model acts in the environment, shipped models, one-line errors."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from cli_helpers import assert_one_line_error, run_harness

from controller.dqn_train import CURVE_COLUMNS
from harness.trials.scenario import Scenario
from harness.trials.trial import STATE_PORTS, Trial

PRETRAINED = Path(__file__).resolve().parents[2] / "controller" / "pretrained"


@pytest.fixture(scope="module")
def tiny(tmp_path_factory) -> Path:
    """A PPO model after 64 decisions (two rollouts of 32), through the command line."""
    out = tmp_path_factory.mktemp("sb3") / "ppo"
    result = run_harness("train", "sb3", "--algo", "ppo", "--timesteps", "64", "--seed", "3",
                         "--out", str(out))  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert "use it: harness evaluate --controller sb3:" in result.stdout
    return out


def test_training_writes_model_env_curve_checkpoints_and_manifest(tiny: Path) -> None:
    for name in ("model.zip", "env.json", "curve.csv", "curve.png", "manifest.json"):
        assert (tiny / name).is_file(), name
    curve = pd.read_csv(tiny / "curve.csv")
    assert list(curve.columns) == list(CURVE_COLUMNS)
    assert len(curve) >= 1 and curve["steps"].sum() <= 64
    manifest = json.loads((tiny / "manifest.json").read_text())
    assert manifest["command"].startswith("harness train sb3 --algo ppo --preset quick --seed 3")
    assert manifest["timesteps"] >= 64
    env = json.loads((tiny / "env.json").read_text())
    assert (env["algo"], env["action_space"], env["observation"]) == ("ppo", "box", "scaled")


def test_the_controller_acts_in_a_trial_as_the_model_in_the_environment(tiny: Path) -> None:
    from stable_baselines3 import PPO

    from harness.trials.envs import PlatformBalanceEnv

    model = PPO.load(tiny / "model.zip", device="cpu")
    settings = {"fx": 0.1, "fy": 0.2, "mx": 10.0, "my": 10.0, "duration": 2.0}
    env = PlatformBalanceEnv(action_space="box", observation="scaled", **settings)
    try:
        obs, _ = env.reset(seed=5)
        states = []
        while True:
            action, _ = model.predict(obs, deterministic=True)
            obs, _, terminated, truncated, info = env.step(action)
            states.append(info["state"])
            if terminated or truncated:
                break
    finally:
        env.close()
    trial = Trial(f"sb3:{tiny / 'model.zip'}")
    try:
        result = trial.run(Scenario(**settings), seed=5)
    finally:
        trial.close()
    frame = result.timeseries
    units = ("m", "m", "rad", "rad_s", "rad", "rad_s")
    columns = [f"sensors_{p}_{u}" for p, u in zip(STATE_PORTS, units, strict=True)]
    # the states after each decision interval, as the environment returned them
    seen = frame[columns].to_numpy()[11::10][: len(states)]
    np.testing.assert_array_equal(np.array(states)[: len(seen)], seen)
    assert len(seen) >= len(states) - 1


def test_same_seed_same_curve(tiny: Path, tmp_path: Path) -> None:
    out = tmp_path / "again"
    result = run_harness("train", "sb3", "--algo", "ppo", "--timesteps", "64", "--seed", "3",
                         "--out", str(out))  # fmt: skip
    assert result.returncode == 0, result.stderr
    a = pd.read_csv(tiny / "curve.csv").drop(columns=["wall_time_s"])
    b = pd.read_csv(out / "curve.csv").drop(columns=["wall_time_s"])
    pd.testing.assert_frame_equal(a, b)


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["--algo", "a2c"], "'a2c' is not one of"),
        (["--algo", "sac", "--preset", "huge"], "unknown sb3 preset 'huge'"),
        (["--algo", "sac", "--seed", "-1"], "--seed -1 must be >= 0"),
        (["--algo", "sac", "--envs", "0"], "--envs 0 must be >= 1"),
    ],
)
def test_bad_training_options_are_one_line_errors(tmp_path: Path, args, fragment) -> None:
    result = run_harness("train", "sb3", *args, "--out", str(tmp_path / "x"))
    assert_one_line_error(result, fragment)
    assert not (tmp_path / "x").exists()


def test_an_existing_run_is_not_overwritten(tiny: Path) -> None:
    before = (tiny / "model.zip").read_bytes()
    result = run_harness("train", "sb3", "--algo", "ppo", "--timesteps", "8", "--out", str(tiny))
    assert_one_line_error(result, "already holds a training run")
    assert (tiny / "model.zip").read_bytes() == before


def test_a_missing_model_is_a_one_line_error(tmp_path: Path) -> None:
    result = run_harness("evaluate", "--controller", f"sb3:{tmp_path / 'none.zip'}",
                         "--out", str(tmp_path / "e"), "--no-plot")  # fmt: skip
    assert_one_line_error(result, "no SB3 model at")
    assert not (tmp_path / "e").exists()


@pytest.mark.parametrize("name", ["sb3_sac", "sb3_ppo"])
def test_shipped_models_are_small_and_load(name: str) -> None:
    from controller.registry import load_class

    model = PRETRAINED / name / "model.zip"
    assert model.stat().st_size < 400_000
    controller = load_class(name.replace("_", "-"))()
    assert controller.settings["action_space"] == "box"

"""``harness train dqn`` on the plant, the ``hgp-dqn`` and ``dqn`` controllers, the shipped
artifacts, and the one-line errors."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch
from cli_helpers import assert_one_line_error, run_harness

from controller.dqn import PRETRAINED, DQNController, HGPDQNController
from controller.dqn_observation import observation
from controller.dqn_train import (
    CURVE_COLUMNS,
    episode_options,
    episode_seed,
    make_preset,
    train_dqn,
)
from harness.common.errors import HarnessError
from harness.common.io import file_sha256

# Short episodes keep this near half a minute on 2 cores; learning starts at once (a 4 s
# episode is at most 8 decisions of the quick preset's 0.5 s, so the minibatch and the
# refresh are small too).
EPISODES = 4


def _preset(use_hgp: bool = True, episodes: int = EPISODES):
    p = make_preset("quick", lam=0.6, use_hgp=use_hgp, episodes=episodes)
    dqn = replace(p.dqn, learning_starts=16, batch_size=16, refresh_every=20)
    return replace(p, episode_length_s=4.0, checkpoint_every=2, dqn=dqn)


@pytest.fixture(scope="module")
def straight(tmp_path_factory: pytest.TempPathFactory):
    out = tmp_path_factory.mktemp("dqn") / "straight"
    return train_dqn(_preset(), seed=3, out=out)


def _curve_without_wall(path: Path) -> pd.DataFrame:
    return pd.read_csv(path).drop(columns=["wall_time_s"])


def test_training_writes_curve_checkpoint_weights_and_manifest(straight):
    out = straight.out
    curve = pd.read_csv(out / "curve.csv")
    assert tuple(curve.columns) == CURVE_COLUMNS
    assert curve["episode"].tolist() == list(range(EPISODES))
    assert (curve["steps"] > 0).all() and (curve["end_time_s"] <= 4.0 + 1e-9).all()
    assert curve["loss"].notna().iloc[-1]  # it learned
    png = (out / "curve.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 5000
    m = json.loads((out / "manifest.json").read_text())
    assert m["steps"] == int(curve["steps"].sum())
    assert m["files"]["weights.pt"] == file_sha256(out / "weights.pt")
    assert m["table_sha256"] == file_sha256(PRETRAINED / "hgp_table_level.npz")  # quick's ik
    payload = torch.load(out / "weights.pt", weights_only=True)
    assert json.loads(payload["config"])["lam"] == 0.6


def test_each_episode_draws_its_magnitudes_uniformly_from_the_presets_range():
    p = make_preset("quick")
    assert (p.magnitude_min_deg, p.mx, p.my) == (20.0, 30.0, 30.0)
    draws = [episode_options(p, episode_seed(0, e)) for e in range(400)]
    assert draws == [episode_options(p, episode_seed(0, e)) for e in range(400)]  # seeded
    mx, my = (np.array([d[k] for d in draws]) for k in ("mx", "my"))
    assert mx.min() >= 20.0 and mx.max() <= 30.0 and my.min() >= 20.0 and my.max() <= 30.0
    # uniform on [20, 30]: mean 25, standard deviation 10 / sqrt(12) = 2.89; axes independent
    for m in (mx, my):
        assert abs(m.mean() - 25.0) < 0.5 and abs(m.std() - 2.89) < 0.3
    assert abs(np.corrcoef(mx, my)[0, 1]) < 0.15
    assert episode_options(replace(p, magnitude_min_deg=None), 5) is None
    with pytest.raises(HarnessError, match=r"magnitude_min_deg = 31.0 must be within \[0, 30\]"):
        replace(p, magnitude_min_deg=31.0)


def test_the_environment_scales_an_episodes_drawn_magnitudes_by_the_curriculum():
    from harness.trials.envs import PlatformBalanceEnv

    p = make_preset("quick")
    env = PlatformBalanceEnv(mx=p.mx, my=p.my, duration=1.0, decision_interval=0.5, ik=1,
                             curriculum_episodes=60, curriculum_start=0.25)  # fmt: skip
    try:
        options = episode_options(p, episode_seed(0, 0))
        env.reset(seed=1, options=options)  # the first episode: a quarter of the draw
        assert env.scenario.mx == pytest.approx(0.25 * options["mx"])
        assert env.scenario.my == pytest.approx(0.25 * options["my"])
    finally:
        env.close()


def test_resume_continues_exactly_where_it_stopped(straight, tmp_path: Path):
    out = tmp_path / "split"
    train_dqn(_preset(episodes=2), seed=3, out=out)
    train_dqn(_preset(episodes=EPISODES), seed=3, out=out, resume=True)
    pd.testing.assert_frame_equal(
        _curve_without_wall(out / "curve.csv"), _curve_without_wall(straight.out / "curve.csv")
    )
    a = torch.load(out / "weights.pt", weights_only=True)["q"]
    b = torch.load(straight.out / "weights.pt", weights_only=True)["q"]
    for k in a:
        torch.testing.assert_close(a[k], b[k], rtol=0, atol=0)


def test_same_seed_same_rows_and_another_seed_other_rows(straight, tmp_path: Path):
    again = train_dqn(_preset(episodes=2), seed=3, out=tmp_path / "again")
    pd.testing.assert_frame_equal(
        _curve_without_wall(again.out / "curve.csv"),
        _curve_without_wall(straight.out / "curve.csv").iloc[:2],
    )
    other = train_dqn(_preset(episodes=2), seed=4, out=tmp_path / "other")
    assert not _curve_without_wall(other.out / "curve.csv").equals(
        _curve_without_wall(again.out / "curve.csv")
    )


def test_trained_weights_drive_the_hgp_dqn_controller_greedily(straight):
    c = HGPDQNController(weights=straight.weights_path)
    rng = np.random.default_rng(0)
    seen = set()
    for _ in range(25):
        s = observation(rng.normal(size=6) * 0.1, rng.normal(size=2) * 0.02, rng.normal(size=2))
        members = c.sets.members[c.sets.index(s)]
        seen.add(c.sets.index(s))
        with torch.no_grad():
            q = c.q(torch.tensor(s, dtype=torch.float32)[None])[0].numpy()
        assert c.decide(s) == members[int(np.argmax(q[members]))]
    assert len(seen) > 5  # the sets of many grid states


def test_the_weights_decision_interval_is_the_default_and_another_is_refused(straight):
    c = HGPDQNController(weights=straight.weights_path)
    assert c.trained_interval == 0.5 and c.decision_interval == 0.5
    c.set_value("decision_interval", 0.1)
    with pytest.raises(ValueError, match=r"made with decisions every 0.5 s; set decision_int"):
        c.on_start()


def test_the_weights_ik_family_is_checked_and_a_table_of_another_family_refused(
    straight, tmp_path: Path
):
    c = HGPDQNController(weights=straight.weights_path)
    assert c.trained_ik == 1 and c.get_value("ik") == 1  # the quick preset's, the default
    c.set_value("ik", 0)
    with pytest.raises(ValueError, match=r"made with IK family 1; set ik = 1"):
        c.on_start()
    # the parallelogram's table under a run that drives the level pelvis
    with pytest.raises(HarnessError, match="IK family 0, but the run's actions drive IK family 1"):
        train_dqn(_preset(), seed=0, out=tmp_path / "run", table=PRETRAINED / "hgp_table.npz")
    assert not (tmp_path / "run").exists()


def test_the_kind_of_weights_must_match_the_controller(straight):
    with pytest.raises(HarnessError, match="trained as HGP"):
        DQNController(weights=straight.weights_path)


def test_a_table_other_than_the_trained_one_is_refused(straight, tmp_path: Path):
    from gp.table import ActionTable

    t = ActionTable.load(PRETRAINED / "hgp_table_level.npz")
    t.provenance = {"changed": True}
    t.save(tmp_path / "other.npz")
    with pytest.raises(HarnessError, match="not the one the weights"):
        HGPDQNController(weights=straight.weights_path, table=tmp_path / "other.npz")


def test_pretrained_artifacts_load_by_default_and_are_small():
    for name in ("hgp_dqn.pt", "dqn.pt", "hgp_table.npz", "hgp_table_level.npz"):
        path = PRETRAINED / name
        assert path.is_file(), path
        assert path.stat().st_size < 1_000_000, (name, path.stat().st_size)
    assert HGPDQNController().weights_file == PRETRAINED / "hgp_dqn.pt"
    assert DQNController().weights_file == PRETRAINED / "dqn.pt"
    made = (PRETRAINED / "README.md").read_text()
    assert "harness train dqn" in made and "--seed" in made


# ---- one-line errors ---------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["--lambda", "1.5"], "lambda = 1.5 must be within [0, 1]"),
        (["--lambda", "-0.2"], "lambda = -0.2 must be within [0, 1]"),
        (["--preset", "huge"], "unknown DQN preset 'huge'"),
        (["--profile", "huge"], "unknown DQN preset 'huge'"),  # the former name
        (["--seed", "-1"], "--seed -1 must be >= 0"),
        (["--episodes", "0"], "--episodes 0 must be >= 1"),
        (["--resume"], "no checkpoint.pt"),
        (["--ik", "2"], "--ik 2 is not an IK family; allowed: 0, 1"),
    ],
)
def test_bad_training_options_are_one_line_errors(tmp_path: Path, args, fragment):
    out = tmp_path / "run"
    result = run_harness("train", "dqn", "--out", str(out), *args)
    assert_one_line_error(result, fragment)
    assert not out.exists() or not any(out.iterdir())  # nothing written


def test_an_existing_run_is_not_overwritten(straight):
    before = (straight.out / "curve.csv").read_bytes()
    result = run_harness("train", "dqn", "--out", str(straight.out))
    assert_one_line_error(result, "already holds a training run")
    assert (straight.out / "curve.csv").read_bytes() == before


def _evaluate(tmp_path: Path, controller: str, env_var: str, weights: Path):
    import os

    os.environ[env_var] = str(weights)
    try:
        return run_harness(
            "evaluate", "--controller", controller, "--duration", "0.5",
            "--out", str(tmp_path / "eval"),
        )  # fmt: skip
    finally:
        del os.environ[env_var]


def test_weights_of_another_network_are_a_one_line_error(straight, tmp_path: Path):
    payload = torch.load(straight.weights_path, weights_only=True)
    cfg = json.loads(payload["config"])
    cfg["hidden"] = [32]
    payload["config"] = json.dumps(cfg)
    torch.save(payload, tmp_path / "w.pt")
    result = _evaluate(tmp_path, "hgp-dqn", "NAO_HARNESS_HGP_DQN_WEIGHTS", tmp_path / "w.pt")
    assert_one_line_error(result, "do not match the network (32,)")
    assert not (tmp_path / "eval").exists()


def test_a_corrupt_weights_file_is_a_one_line_error(tmp_path: Path):
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"PK\x03\x04 not really a torch file")
    result = _evaluate(tmp_path, "dqn", "NAO_HARNESS_DQN_WEIGHTS", bad)
    assert_one_line_error(result, "not a readable torch file")
    assert not (tmp_path / "eval").exists()

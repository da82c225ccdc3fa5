"""DQN(λ)'s training steps the loop through the Gymnasium environment, with the results of
its former loop (the learner as a controller inside the trial) bit for bit.

``tests/data/dqn_reference/`` holds the curve (without wall times) and the SHA-256 of the
Q-network's tensors of a short run made with that former loop (6 episodes of 2 s, seed 3,
small minibatch so that learning starts at once), with the quick preset and the paper-state
HGP table (``paper_table.npz``) of that time: the paper's learner (S alone, 0.1 s decisions)
is still the same computation after the observation X and the cop-state sets were added.
"""

from __future__ import annotations

import hashlib
from dataclasses import replace
from pathlib import Path

import pandas as pd
import torch

from controller.dqn_lambda import DQNConfig
from controller.dqn_train import DQNPreset, train_dqn

DATA = Path(__file__).resolve().parents[1] / "data" / "dqn_reference"


def test_training_through_the_environment_gives_the_stored_run(tmp_path: Path) -> None:
    # The quick preset as it was then: 0.1 s decisions, the paper's DQNConfig.
    former = DQNPreset(name="quick", episodes=1500, episode_length_s=30.0, max_steps=150_000)
    dqn = replace(DQNConfig(lam=0.6), learning_starts=16, batch_size=16, refresh_every=20)
    p = replace(former, episodes=6, episode_length_s=2.0, checkpoint_every=2, dqn=dqn)
    result = train_dqn(p, seed=3, out=tmp_path / "run", table=DATA / "paper_table.npz")
    curve = pd.read_csv(tmp_path / "run" / "curve.csv").drop(columns=["wall_time_s"])
    pd.testing.assert_frame_equal(curve, pd.read_csv(DATA / "curve.csv"), check_exact=True)
    q = torch.load(result.weights_path, weights_only=True)["q"]
    digest = hashlib.sha256()
    for key in sorted(q):
        digest.update(key.encode())
        digest.update(q[key].numpy().tobytes())
    assert digest.hexdigest() == (DATA / "q_sha256.txt").read_text().strip()

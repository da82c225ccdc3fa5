"""DQN(λ)'s training steps the loop through the Gymnasium environment, with the results of
its former loop (the learner as a controller inside the trial) bit for bit.

``tests/data/dqn_reference/`` holds the curve (without wall times) and the SHA-256 of the
Q-network's tensors of a short run made with that former loop (6 episodes of 2 s, seed 3,
small minibatch so that learning starts at once).
"""

from __future__ import annotations

import hashlib
from dataclasses import replace
from pathlib import Path

import pandas as pd
import torch

from controller.dqn_train import make_preset, train_dqn

DATA = Path(__file__).resolve().parents[1] / "data" / "dqn_reference"


def test_training_through_the_environment_gives_the_stored_run(tmp_path: Path) -> None:
    p = make_preset("quick", lam=0.6, use_hgp=True, episodes=6)
    dqn = replace(p.dqn, learning_starts=16, batch_size=16, refresh_every=20)
    result = train_dqn(replace(p, episode_length_s=2.0, checkpoint_every=2, dqn=dqn), seed=3,
                       out=tmp_path / "run")  # fmt: skip
    curve = pd.read_csv(tmp_path / "run" / "curve.csv").drop(columns=["wall_time_s"])
    pd.testing.assert_frame_equal(curve, pd.read_csv(DATA / "curve.csv"), check_exact=True)
    q = torch.load(result.weights_path, weights_only=True)["q"]
    digest = hashlib.sha256()
    for key in sorted(q):
        digest.update(key.encode())
        digest.update(q[key].numpy().tobytes())
    assert digest.hexdigest() == (DATA / "q_sha256.txt").read_text().strip()

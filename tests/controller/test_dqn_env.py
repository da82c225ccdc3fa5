"""DQN(λ)'s training steps the loop through the Gymnasium environment, with the results of
its former loop (the learner as a controller inside the trial).

``tests/data/dqn_reference/`` holds the curve (without wall times) and the SHA-256 of the
Q-network's tensors of a short run made with that former loop (6 episodes of 2 s, seed 3,
small minibatch so that learning starts at once), with the quick preset and the paper-state
HGP table (``paper_table.npz``) of that time: the paper's learner (S alone, 0.1 s decisions)
is still the same computation after the observation X and the cop-state sets were added.

On the CPU that made the reference the run is the same bit for bit, weights included. Another
CPU rounds the plant's arithmetic differently (the CoP errors differ by about 1e-11 m, a
relative 1e-9; the float32 losses, which carry it through every gradient step, by a relative
1e-6), so the curve is compared to a relative 1e-7 there and the losses to 1e-5, which any
change of the computation exceeds by far, and the weights' digest only where the curve is
exact.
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
    reference = pd.read_csv(DATA / "curve.csv")
    # the float32 network's losses carry the plant's rounding through every gradient step
    pd.testing.assert_frame_equal(
        curve.drop(columns=["loss"]), reference.drop(columns=["loss"]), check_exact=False,
        rtol=1e-7, atol=0.0,
    )  # fmt: skip
    pd.testing.assert_series_equal(curve["loss"], reference["loss"], rtol=1e-5, atol=0.0)
    for column in ("episode", "steps", "success"):  # the decisions themselves: exact
        assert curve[column].equals(reference[column]), column
    if not curve.equals(reference):
        return  # another CPU's rounding (module text): the weights differ in the same way
    q = torch.load(result.weights_path, weights_only=True)["q"]
    digest = hashlib.sha256()
    for key in sorted(q):
        digest.update(key.encode())
        digest.update(q[key].numpy().tobytes())
    assert digest.hexdigest() == (DATA / "q_sha256.txt").read_text().strip()

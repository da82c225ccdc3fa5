"""Environment throughput: decisions per second of one PlatformBalance-v0 against
``gymnasium.vector.AsyncVectorEnv`` of 2 (one plant per process, each on its own CPU:
``harness.trials.envs.env_fns``), measured side by side.

Each round steps one environment for ``--steps`` decisions in this process, then the vector
environment of ``--envs`` for ``--steps`` vector steps (``--envs`` decisions each), both
after a warm-up (processes started, loops built, standing reference cached). Episodes are
standing trials of 10 s at 0.0333 Hz, 5° with the no-change action, so none ends at a fall
and the cost per decision is the same everywhere; an episode's end resets (autoreset).
A third kind, ``trial_loop``, runs the same episodes as trials (the controller inside the
loop, no environment), for the environment's own cost per decision. Rounds alternate
``--repeat`` times; the ratio of the best of each kind and each round's own ratio (the load
of a shared machine changes between rounds) are printed, and the table is written as CSV::

    python benchmarks/env_throughput.py --out results/benchmarks/env_throughput.csv
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path

import numpy as np
import pandas as pd

from controller.ik import NO_CHANGE
from harness.trials.envs import PlatformBalanceEnv, env_fns

SETTINGS = {"mx": 5.0, "my": 5.0, "duration": 10.0}


def make_env() -> PlatformBalanceEnv:
    return PlatformBalanceEnv(**SETTINGS)


def single(steps: int) -> float:
    env = make_env()
    try:
        env.reset(seed=0)
        for _ in range(20):  # warm-up
            env.step(NO_CHANGE)
        env.reset(seed=1)
        t0 = time.perf_counter()
        for _ in range(steps):
            _, _, terminated, truncated, _ = env.step(NO_CHANGE)
            if terminated or truncated:
                env.reset()
        return steps / (time.perf_counter() - t0)
    finally:
        env.close()


def trial_loop(steps: int) -> float:
    """The same episodes run by the trial itself (no environment): what a controller inside
    the loop, as DQN(λ)'s learner is, pays per decision."""
    from controller.external import ExternalActionController
    from harness.trials.scenario import Scenario
    from harness.trials.trial import Trial

    trial = Trial("hold")
    trial.controller = ExternalActionController(name="controller")  # holds the no-change action
    scenario = Scenario(fx=0.0333, fy=0.0333, **SETTINGS)
    try:
        trial.run(scenario, seed=0, timeseries=False)  # warm-up
        done, wall = 0, 0.0
        seed = 1
        while done < steps:
            t0 = time.perf_counter()
            result = trial.run(scenario, seed=seed, timeseries=False)
            wall += time.perf_counter() - t0
            done += round(result.run.time / 0.1)
            seed += 1
        return done / wall
    finally:
        trial.close()


def vector(envs: object, n: int, steps: int) -> float:
    actions = np.full(n, NO_CHANGE)
    envs.reset(seed=list(range(n)))  # type: ignore[attr-defined]
    t0 = time.perf_counter()
    for _ in range(steps):
        envs.step(actions)  # type: ignore[attr-defined]
    return n * steps / (time.perf_counter() - t0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", type=int, default=2)
    parser.add_argument("--steps", type=int, default=300, help="decisions per measurement")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--out", type=Path, default=Path("results/benchmarks/env_throughput.csv"))
    args = parser.parse_args()
    from gymnasium.vector import AsyncVectorEnv

    envs = AsyncVectorEnv(env_fns(args.envs, **SETTINGS), context="spawn")
    rows = []
    try:
        vector(envs, args.envs, 20)  # warm-up: processes up, loops built
        for r in range(args.repeat):
            rows.append({"round": r, "kind": "single", "envs": 1,
                         "decisions_per_s": single(args.steps)})  # fmt: skip
            rows.append({"round": r, "kind": "trial_loop", "envs": 1,
                         "decisions_per_s": trial_loop(args.steps)})  # fmt: skip
            rows.append({"round": r, "kind": "async_vector", "envs": args.envs,
                         "decisions_per_s": vector(envs, args.envs, args.steps)})  # fmt: skip
    finally:
        envs.close()
    frame = pd.DataFrame(rows)
    best = frame.groupby("kind")["decisions_per_s"].max()
    ratio = best["async_vector"] / best["single"]
    # Each round's own ratio too: the load of a shared machine changes between rounds.
    per_round = frame.pivot(index="round", columns="kind", values="decisions_per_s")
    round_ratio = per_round["async_vector"] / per_round["single"]
    frame["round_ratio"] = frame["round"].map(round_ratio.round(3))
    frame["cpus"] = os.cpu_count()
    frame["machine"] = platform.machine()
    frame["ratio_best"] = round(ratio, 3)
    print(frame.to_string(index=False))
    print(f"AsyncVectorEnv({args.envs}) / one environment: {ratio:.2f}x decisions per second "
          f"(best of {args.repeat})")  # fmt: skip
    print(f"the same, round by round: {', '.join(f'{r:.2f}x' for r in round_ratio)} "
          f"(median {round_ratio.median():.2f}x)")  # fmt: skip
    overhead = best["trial_loop"] / best["single"]
    print(f"trial loop without the environment / one environment: {overhead:.3f}x")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    frame.to_csv(args.out, index=False)


if __name__ == "__main__":
    main()

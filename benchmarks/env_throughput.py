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

``--mode loop`` measures the learner's path against the trial loop instead, in one process
pinned to one CPU (``--cpu``, default the first of this process's set; the plant's solver
thread shares it), on one scenario (0.0333 Hz, 5° on both axes, ``--duration`` s, 20 by
default): the trial loop with ``hold`` (:meth:`harness.trials.trial.Trial.run` without the
time series, as ``benchmarks/loop_speed.py`` runs it: ``loop_hold``), the same loop with the
environment's controller inside it (``loop_external``: the ramp, offset and IK that every
decision goes through, without the environment), and ``PlatformBalance-v0`` stepped with the
no-change action (the joints held, as ``hold`` holds them, so the plant does the same work)
at each of ``--intervals`` (0.5, 0.1 and 0.02 s). Every measurement is one whole episode
(set-up, reset or build, included) from seed 1 on; the kinds take turns within a round, in
an order that rotates from round to round. It prints each kind's real-time factor (best and
median of ``--repeat`` rounds, by wall and by process CPU time) and the ratio of the
environment's to the ``hold`` loop's (goal >= 0.9), best to best and round by round::

    python benchmarks/env_throughput.py --mode loop --repeat 5 \
        --out results/benchmarks/env_vs_loop.csv
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from controller.ik import NO_CHANGE
from harness.trials.envs import PlatformBalanceEnv, env_fns

SETTINGS: dict[str, Any] = {"mx": 5.0, "my": 5.0, "duration": 10.0}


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


# ---- --mode loop: the environment against the trial loop, on one CPU ----------------------
LOOP_SCENARIO: dict[str, Any] = {"fx": 0.0333, "fy": 0.0333, "mx": 5.0, "my": 5.0}
INTERVALS = (0.5, 0.1, 0.02)


class Timed:
    """One kind of the loop mode: ``once(seed)`` runs one whole episode and returns
    (simulated s, wall s, process CPU s)."""

    def __init__(self, kind: str, interval: float | None, duration: float) -> None:
        from controller.external import ExternalActionController
        from harness.trials.scenario import Scenario
        from harness.trials.trial import Trial

        self.kind, self.interval = kind, interval
        self.case = kind if interval is None else f"{kind} {interval:g} s"
        self.scenario = Scenario(**LOOP_SCENARIO, duration=duration)
        self.env: PlatformBalanceEnv | None = None
        self.trial: Trial | None = None
        if kind == "env":
            self.env = PlatformBalanceEnv(**LOOP_SCENARIO, duration=duration,
                                          decision_interval=interval)  # fmt: skip
        elif kind == "loop_external":
            self.trial = Trial("hold")
            self.trial.controller = ExternalActionController(name="controller")
            self.trial.controller_parameters = {"decision_interval": float(interval or 0.1)}
        else:
            self.trial = Trial("hold")
        self.once(0, warm=True)  # imports, the first solver run, the standing reference

    def once(self, seed: int, warm: bool = False) -> tuple[float, float, float]:
        wall, cpu = time.perf_counter(), time.process_time()
        if self.env is not None:
            env = self.env
            env.reset(seed=seed, options={"duration": 1.0} if warm else None)
            while True:
                _, _, terminated, truncated, info = env.step(NO_CHANGE)
                if terminated or truncated:
                    break
            simulated = float(info["time_s"])
        else:
            assert self.trial is not None
            scenario = self.scenario
            if warm:
                from dataclasses import replace

                scenario = replace(scenario, duration=1.0)
            result = self.trial.run(scenario, seed=seed, timeseries=False)
            simulated = float(result.run.time)
        return simulated, time.perf_counter() - wall, time.process_time() - cpu

    def close(self) -> None:
        if self.env is not None:
            self.env.close()
        if self.trial is not None:
            self.trial.close()


def loop_mode(args: argparse.Namespace) -> None:
    """The environment's real-time factor over the trial loop's, side by side on one CPU."""
    from harness.common.cpus import local_cpus, pin_process
    from harness.common.io import write_csv_atomic

    cpu = args.cpu if args.cpu is not None else local_cpus()[0]
    pin_process(cpu)  # before any solver thread starts: every thread stays on this CPU
    intervals = [float(v) for v in args.intervals.split(",") if v]
    kinds = [Timed("loop_hold", None, args.duration)]
    kinds += [Timed("loop_external", iv, args.duration) for iv in intervals]
    kinds += [Timed("env", iv, args.duration) for iv in intervals]
    rows = []
    try:
        for r in range(args.repeat):
            shift = r % len(kinds)  # the order rotates: no kind always runs first
            for k in kinds[shift:] + kinds[:shift]:
                simulated, wall, cpu_s = k.once(seed=1 + r)
                rows.append({"round": r, "case": k.case, "kind": k.kind,
                             "decision_interval_s": k.interval,
                             "simulated_s": round(simulated, 4), "wall_s": round(wall, 4),
                             "cpu_s": round(cpu_s, 4), "rtf_wall": simulated / wall,
                             "rtf_cpu": simulated / cpu_s})  # fmt: skip
    finally:
        for k in kinds:
            k.close()
    frame = pd.DataFrame(rows)
    loop = frame[frame["kind"] == "loop_hold"].set_index("round")
    frame["ratio_to_loop"] = frame["rtf_wall"] / frame["round"].map(loop["rtf_wall"])
    grouped = frame.groupby("case", sort=False)
    best = grouped["rtf_wall"].max()
    loop_best = float(loop["rtf_wall"].max())
    summary = pd.DataFrame({
        "rtf_wall_best": best.round(2),
        "rtf_wall_median": grouped["rtf_wall"].median().round(2),
        "rtf_cpu_best": grouped["rtf_cpu"].max().round(2),
        "ratio_best": (best / loop_best).round(3),
        "ratio_round_median": grouped["ratio_to_loop"].median().round(3),
        "ratio_round_min": grouped["ratio_to_loop"].min().round(3),
    })  # fmt: skip
    frame = frame.join(summary, on="case")
    frame["rtf_wall"] = frame["rtf_wall"].round(3)
    frame["rtf_cpu"] = frame["rtf_cpu"].round(3)
    frame["ratio_to_loop"] = frame["ratio_to_loop"].round(3)
    frame["cpu"] = cpu
    frame["machine"] = platform.machine()
    print(f"environment vs trial loop, {args.duration:g} s at 0.0333 Hz, 5° roll and pitch, "
          f"CPU {cpu}, {args.repeat} rounds (real-time factors; ratio: over the hold "
          "loop's)")  # fmt: skip
    print(summary.to_string())
    for iv in intervals:
        row = summary.loc[f"env {iv:g} s"]
        print(f"PlatformBalance-v0 at {iv:g} s / trial loop (hold): {row['ratio_best']:.3f} "
              f"best to best, round by round median {row['ratio_round_median']:.3f} "
              f"(goal >= 0.9)")  # fmt: skip
    write_csv_atomic(frame, args.out)
    print(f"wrote {args.out}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mode", choices=("vector", "loop"), default="vector",
                        help="vector: AsyncVectorEnv against one environment; loop: one "
                        "environment against the trial loop, on one CPU")  # fmt: skip
    parser.add_argument("--envs", type=int, default=2)
    parser.add_argument("--steps", type=int, default=300, help="decisions per measurement")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--duration", type=float, default=20.0,
                        help="loop mode: simulated s per episode")  # fmt: skip
    parser.add_argument("--intervals", default=",".join(map(str, INTERVALS)),
                        help="loop mode: the environment's decision intervals (s)")  # fmt: skip
    parser.add_argument("--cpu", type=int, default=None, help="loop mode: CPU to pin to")
    parser.add_argument("--out", type=Path, default=None,
                        help="CSV file (default results/benchmarks/env_throughput.csv, "
                        "loop mode env_vs_loop.csv)")  # fmt: skip
    args = parser.parse_args()
    if args.out is None:
        name = "env_vs_loop.csv" if args.mode == "loop" else "env_throughput.csv"
        args.out = Path("results/benchmarks") / name
    if args.mode == "loop":
        loop_mode(args)
        return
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

"""Sweep throughput: trials per second under the serial, process and dask executors.

The same small grid (standing trials of ``hold``, so every trial runs its full length) is
swept once per executor, in one run, each into its own temporary folder through the same
runner and store as the CLI. Two figures per executor:

* ``steady``: trials per second once every worker has built its closed loop (each worker
  first runs one warm-up trial that is not counted) - what a long sweep gets;
* ``end_to_end``: trials per second including starting the workers (and, for dask, the
  LocalCluster) - what a short sweep gets.

Speed-ups are relative to serial. With ``--repeat N`` the executors run round-robin N
times and the best run of each is kept. Prints a table and writes it as CSV::

    python benchmarks/sweep_throughput.py --workers 2 --out results/benchmarks/sweep_throughput.csv
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from pathlib import Path

import pandas as pd

from harness.sweeps.dask_pool import DaskExecutor
from harness.sweeps.executor import Executor, SerialExecutor
from harness.sweeps.process_pool import ProcessExecutor
from harness.sweeps.progress import Progress
from harness.sweeps.runner import Runner
from harness.sweeps.specs import TrialSpec
from harness.sweeps.store import SweepStore
from harness.sweeps.worker import WorkOptions


def grid(seeds: int, duration: float) -> list[TrialSpec]:
    return [
        TrialSpec(fx, fy, 8.0, 8.0, seed, "hold", duration=duration)
        for fx in (0.05, 0.1, 0.15)
        for fy in (0.05, 0.1)
        for seed in range(seeds)
    ]


def warmup_specs(n: int, duration: float) -> list[TrialSpec]:
    # Seeds far from the measured ones: distinct trials, same cost.
    return [TrialSpec(0.1, 0.1, 8.0, 8.0, 1000 + k, "hold", duration=duration) for k in range(n)]


def measure(executor: Executor, specs: list[TrialSpec], duration: float) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        store = SweepStore.create(Path(tmp) / "s", "benchmark", {}, [], "benchmark")
        t0 = time.perf_counter()
        with store:
            executor.start()
            try:
                runner = Runner(store, executor, Progress(quiet=True))
                # One warm-up trial per worker, run together: every worker builds its loop.
                runner.run_all(warmup_specs(executor.workers, duration))
                t1 = time.perf_counter()
                rows = runner.run_all(specs)
                t2 = time.perf_counter()
            finally:
                executor.close()
    assert all(r["status"] == "ok" for r in rows.values()), "a benchmark trial failed"
    trial_cpu = sum(float(r["wall_time_s"]) for r in rows.values())
    return {
        "executor": executor.name,
        "workers": executor.workers,
        "trials": len(specs),
        "steady_s": round(t2 - t1, 3),
        "end_to_end_s": round(t2 - t0, 3),
        "steady_trials_per_s": round(len(specs) / (t2 - t1), 3),
        "end_to_end_trials_per_s": round(len(specs) / (t2 - t0), 3),
        "mean_trial_wall_s": round(trial_cpu / len(specs), 3),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seeds", type=int, default=4, help="seeds per cell (6 cells)")
    parser.add_argument("--duration", type=float, default=5.0, help="trial length (s)")
    parser.add_argument("--repeat", type=int, default=1, help="runs per executor (best kept)")
    parser.add_argument("--out", type=Path, default=Path("results/benchmarks/sweep_throughput.csv"))
    args = parser.parse_args()
    specs = grid(args.seeds, args.duration)
    options = WorkOptions()
    makers = {
        "serial": lambda: SerialExecutor(options),
        "process": lambda: ProcessExecutor(args.workers, options),
        "dask": lambda: DaskExecutor(args.workers, options),
    }
    runs = []
    # Round-robin repeats, best of each: a machine shared with other work slows some runs;
    # interleaving spreads that over the executors and the best run is the least disturbed.
    for repeat in range(args.repeat):
        for name, make in makers.items():
            print(
                f"{name} (run {repeat + 1}): {len(specs)} trials of {args.duration:g} s", flush=True
            )
            result = measure(make(), specs, args.duration)
            runs.append({**result, "repeat": repeat, "load_avg_1min": os.getloadavg()[0]})
    every = pd.DataFrame(runs)
    best = every.loc[every.groupby("executor", sort=False)["steady_trials_per_s"].idxmax()]
    results = best.assign(runs=args.repeat).to_dict("records")
    table = pd.DataFrame(results)
    base = table.loc[table["executor"] == "serial"].iloc[0]
    table["steady_speedup"] = (table["steady_trials_per_s"] / base["steady_trials_per_s"]).round(3)
    table["end_to_end_speedup"] = (
        table["end_to_end_trials_per_s"] / base["end_to_end_trials_per_s"]
    ).round(3)
    table["cpus"] = os.cpu_count()
    table["machine"] = platform.processor() or platform.machine()
    print(table.drop(columns=["machine"]).to_string(index=False))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    table.to_csv(args.out, index=False)
    every_out = args.out.with_name(f"{args.out.stem}_runs.csv")
    every.to_csv(every_out, index=False)
    print(
        every[["executor", "repeat", "steady_trials_per_s", "mean_trial_wall_s"]].to_string(
            index=False
        )
    )
    print(f"wrote {args.out} and {every_out} (every run)")


if __name__ == "__main__":
    main()

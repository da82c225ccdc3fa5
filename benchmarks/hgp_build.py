"""Time and memory of the HGP build: layer 1 (121 × 2 GPs) and layer 2 (14 641 × 2 GPs).

Runs on synthetic tuples shaped like the plant's (4-D state, 121 actions, CoP(t+1) of a
smooth function plus noise), so that it measures the estimator alone, without simulation.
Layer 2 is the full problem of the paper: 11⁴ = 14 641 grid states × 121 actions × 2 outputs,
then the cost over the horizon (:mod:`gp.horizon`, the quick preset's 2 decisions and 16
rollouts per state and action by default), which the goal of 60 s for layer 2 includes.

Printed and written to CSV (``--out``, default ``results/benchmarks/hgp_build.csv``), one row
per stage: wall and CPU seconds, peak Python heap (tracemalloc: Python objects and NumPy
arrays; torch allocates outside it), and the peak resident set during the stage above the
resident set at its start (``rss_stage_peak_mib``: sampled every 5 ms with psutil, which the
harness already depends on through dask; it includes torch's tensors). ``rss_peak_mib`` is
the process's peak so far (``ru_maxrss``).

    python benchmarks/hgp_build.py [--threads 2] [--n-max 200] [--chunk 128]
        [--horizon 2] [--rollouts 16] [--out CSV]
"""

from __future__ import annotations

import argparse
import platform
import resource
import sys
import threading
import time
import tracemalloc
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import psutil
import torch

from controller.ik import ACTIONS, NO_CHANGE
from gp.cost import CostSettings, expected_saturating_cost
from gp.exact import DTYPE
from gp.hgp import HGPSettings, fit_layer1, fit_layer2, grid_points, layer2_predict, state_grid
from gp.horizon import horizon_costs
from gp.table import ReductionRule, reduce_actions

DEFAULT_OUT = Path("results/benchmarks/hgp_build.csv")


def _rss_mib() -> float:
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / 1024.0 if sys.platform != "darwin" else peak / 2**20  # KiB on Linux


class RssSampler:
    """Peak resident set of this process while the block runs (a sampling thread)."""

    def __init__(self, every_s: float = 0.005) -> None:
        self.every_s = every_s
        self.process = psutil.Process()
        self.start = self.peak = self.process.memory_info().rss
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self._stop.wait(self.every_s):
            self.peak = max(self.peak, self.process.memory_info().rss)

    def __enter__(self) -> RssSampler:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()
        self.peak = max(self.peak, self.process.memory_info().rss)


def measure(name: str, fn: Callable[[], Any], rows: list[dict[str, Any]]) -> Any:
    tracemalloc.start()
    with RssSampler() as rss:
        wall, cpu = time.perf_counter(), time.process_time()
        out = fn()
        wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    _, py_peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    row = {
        "stage": name,
        "wall_time_s": round(wall, 3),
        "cpu_s": round(cpu, 3),
        "python_peak_mib": round(py_peak / 2**20, 2),
        "rss_stage_peak_mib": round((rss.peak - rss.start) / 2**20, 1),
        "rss_peak_mib": round(_rss_mib(), 1),
    }
    rows.append(row)
    print(
        f"{name:<16} wall {row['wall_time_s']:7.2f} s  cpu {row['cpu_s']:7.2f} s  "
        f"python peak {row['python_peak_mib']:7.2f} MiB  stage RSS peak "
        f"+{row['rss_stage_peak_mib']:7.1f} MiB  (process peak {row['rss_peak_mib']:.0f} MiB)",
        flush=True,
    )
    return out


def synthetic(per_action: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    n = per_action * len(ACTIONS)
    lo = np.array([-0.16, -1.0, -0.06, -1.1])
    hi = np.array([-0.05, 1.0, 0.06, 1.1])
    s = rng.uniform(lo, hi, size=(n, 4))
    a_idx = rng.integers(len(ACTIONS), size=n)
    a = ACTIONS[a_idx]
    u = (s - lo) / (hi - lo)
    cop = np.stack(
        [
            0.002 + 0.03 * np.sin(3 * u[:, 0]) + 0.01 * u[:, 1] + 0.05 * a[:, 0],
            0.04 * np.tanh(2 * (u[:, 2] - 0.5)) + 0.01 * u[:, 3] - 0.06 * a[:, 1],
        ],
        axis=-1,
    )
    return s, a_idx, cop + 0.005 * rng.standard_normal((n, 2))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--n-max", type=int, default=200, help="tuples per action (layer 1)")
    parser.add_argument("--n-fit", type=int, default=100, help="of them, for the fit")
    parser.add_argument("--chunk", type=int, default=128, help="grid states per layer-2 block")
    parser.add_argument("--horizon", type=int, default=2, help="decisions the cost sums")
    parser.add_argument("--rollouts", type=int, default=16, help="paths per state and action")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)
    settings = HGPSettings(
        n_max=args.n_max, n_fit=args.n_fit, layer1_chunk=512, layer2_chunk=args.chunk
    )
    # Enough tuples that the smallest action still has n_max of them.
    states, a_idx, cop = synthetic(int(1.5 * args.n_max), args.seed)
    rows: list[dict[str, Any]] = []
    print(
        f"HGP build: {len(ACTIONS)} actions, {args.n_max} tuples/action, grid "
        f"{settings.grid_levels}^4, torch {torch.__version__}, {args.threads} threads"
    )
    layer1 = measure(
        "layer1_fit",
        lambda: fit_layer1(states, a_idx, cop, len(ACTIONS), settings, args.seed),
        rows,
    )
    levels = state_grid(states, settings)
    grid = grid_points(levels)
    mean1, var1 = measure(
        "layer1_predict", lambda: layer1.predict(grid, chunk=settings.layer1_chunk), rows
    )
    hyper2 = measure(
        "layer2_fit", lambda: fit_layer2(mean1, var1, ACTIONS, settings, args.seed + 1), rows
    )
    mean2, var2 = measure(
        "layer2_predict",
        lambda: layer2_predict(mean1, var1, ACTIONS, hyper2, chunk=settings.layer2_chunk),
        rows,
    )

    target, weights = torch.tensor([0.002, 0.0], dtype=DTYPE), CostSettings().weights()

    def step_cost(mean: torch.Tensor, var: torch.Tensor) -> torch.Tensor:
        return expected_saturating_cost(mean, var, target, weights)

    costs, _ = measure(
        "layer2_horizon",
        lambda: horizon_costs(
            mean2,
            var2,
            levels,
            ACTIONS,
            NO_CHANGE,
            step_cost,
            args.horizon,
            args.rollouts,
            args.seed + 2,
        ),
        rows,
    )
    measure("table", lambda: reduce_actions(costs.numpy(), ReductionRule()), rows)
    layer2_total = sum(r["wall_time_s"] for r in rows if r["stage"].startswith("layer2"))
    frame = pd.DataFrame(rows)
    for key, value in {
        "threads": args.threads,
        "n_per_action": layer1.n_per_action,
        "grid_states": grid.shape[0],
        "actions": len(ACTIONS),
        "layer2_chunk": args.chunk,
        "horizon": args.horizon,
        "rollouts": args.rollouts,
        "torch": torch.__version__,
        "machine": platform.machine(),
    }.items():
        frame[key] = value
    args.out.parent.mkdir(parents=True, exist_ok=True)
    frame.to_csv(args.out, index=False)
    print(
        f"layer 2 total (fit + predict + horizon of {args.horizon}): {layer2_total:.1f} s "
        f"(goal < 60 s); wrote {args.out}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

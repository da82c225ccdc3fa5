"""DQN(λ): training steps per second and the cost of one greedy decision, side by side.

Training, measured in one run:

* ``update``: one minibatch gradient step (Eq. 17/19) on a filled replay memory, alone;
* ``refresh``: recomputing every λ-return of a full memory (Algorithm 1 over D), alone;
* ``closed loop``: whole training episodes on the plant (``harness train dqn``'s own loop:
  plant, sensors, master, acting, T and D, learning), decisions per second of wall time,
  one run alone;
* ``closed loop, 2 processes``: the two runs (``hgp-dqn`` and ``dqn``) at once, one process
  each, as ``harness reproduce fig4b``/``fig5`` spread their seeds over the cores: decisions
  per second in all and per core, and the ratio to one run alone.

Decisions: the time of one control decision of each controller on recorded states (the
filtered states of a real trial), in µs, and its ratio to the ``hgp`` table lookup:
``hgp-dqn`` (Q-network, argmax within the reduced set), ``dqn`` (argmax over 121),
``hgp`` (table lookup) and ``ankle-pd`` (its control law). The decision of hgp-dqn and dqn
is :meth:`controller.dqn._GreedyQController.decide` on X (the recorded S with ē and a_prev
zero); ``control`` adds the IK. In the rows of the two processes, ``ratio_to_hgp`` holds the
ratio to the same run alone.

Prints a table and writes a CSV::

    python benchmarks/dqn_speed.py [--episodes 5] [--repeats 5] [--out FILE.csv]
"""

from __future__ import annotations

import argparse
import platform as host
import statistics
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from controller.dqn_lambda import DQNConfig, DQNLambda
from controller.dqn_observation import OBSERVATION, observation
from harness.common.io import write_csv_atomic

DEFAULT_OUT = Path("results/benchmarks/dqn_speed.csv")
FIELDS = ("what", "setting", "count", "repeats", "median", "min", "unit", "ratio_to_hgp")


def _filled_agent(n: int, use_hgp: bool) -> DQNLambda:
    from controller.dqn_train import get_preset
    from controller.hgp import load_table, table_path

    # the table the quick preset's hybrid chooses in (that of its IK family)
    table = load_table(table_path(None, get_preset("quick").ik)) if use_hgp else None
    agent = DQNLambda(DQNConfig(use_hgp=use_hgp, memory_size=n), (0.0, 0.0), table, seed=0)
    rng = np.random.default_rng(0)
    block = {
        "state": rng.normal(scale=0.1, size=(n, len(OBSERVATION))).astype(np.float32),
        "action": rng.integers(121, size=n),
        "reward": rng.random(n),
        "next_state": rng.normal(scale=0.1, size=(n, len(OBSERVATION))).astype(np.float32),
        "next_set": rng.integers(table.n_states if table else 1, size=n),
        "terminal": rng.random(n) < 0.01,
        "block_end": rng.random(n) < 0.05,
    }
    block["block_end"][-1] = True
    agent.memory.add_block(block, np.zeros(n))
    return agent


def _timed(fn, count: int, repeats: int) -> list[float]:
    out = []
    for _ in range(repeats):
        t = time.perf_counter()
        for _ in range(count):
            fn()
        out.append((time.perf_counter() - t) / count)
    return out


def bench_updates(repeats: int) -> list[dict]:
    agent = _filled_agent(100_000, use_hgp=True)
    c = agent.config
    agent.config = replace(c, refresh_every=10**12)

    def update() -> None:
        agent.steps += 1
        agent._learn()

    per = _timed(update, 500, repeats)
    refresh = _timed(agent.refresh, 1, repeats)
    rates = [1.0 / p for p in per]
    return [
        _row("update", f"batch {c.batch_size}, net {c.hidden}", 500, repeats, per, 1e6, "us"),
        _row("refresh", "all 100 000 λ-returns of D", 1, repeats, refresh, 1e3, "ms"),
        _row("update rate", f"batch {c.batch_size}", 500, repeats, rates, 1.0, "updates/s"),
    ]


def _train_once(use_hgp: bool, episodes: int) -> dict:
    from controller.dqn_train import make_preset, train_dqn

    torch.set_num_threads(1)
    preset = make_preset("quick", use_hgp=use_hgp, episodes=episodes)
    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        m = train_dqn(preset, seed=0, out=Path(tmp) / "run").manifest
    return {"steps": m["steps"], "wall": time.perf_counter() - t}


def bench_closed_loop(episodes: int) -> list[dict]:
    from concurrent.futures import ProcessPoolExecutor

    rows, alone = [], {}
    for use_hgp in (True, False):
        name = "hgp-dqn" if use_hgp else "dqn"
        run = _train_once(use_hgp, episodes)
        alone[name] = run["steps"] / run["wall"]
        setting = f"{name}: {episodes} episodes, {run['steps']} decisions, alone"
        rows.append(_row("closed loop", setting, run["steps"], 1, [alone[name]], 1, "decisions/s"))
    # Both at once, one process each (as the learning figures run their seeds).
    with ProcessPoolExecutor(2) as pool:
        t = time.perf_counter()
        runs = list(pool.map(_train_once, (True, False), (episodes, episodes)))
        wall = time.perf_counter() - t
    total = sum(r["steps"] for r in runs)
    each = [r["steps"] / r["wall"] for r in runs]
    for name, rate in zip(("hgp-dqn", "dqn"), each, strict=True):
        row = _row("closed loop, 2 processes", f"{name}, beside the other", 1, 1, [rate], 1,
                   "decisions/s")  # fmt: skip
        row["ratio_to_hgp"] = round(rate / alone[name], 2)  # here: against the run alone
        rows.append(row)
    rows.append(_row("closed loop, 2 processes", "both: decisions per core", total, 1,
                     [total / wall / 2], 1, "decisions/s/core"))  # fmt: skip
    rows.append(_row("closed loop, 2 processes", "both: in all", total, 1, [total / wall], 1,
                     "decisions/s"))  # fmt: skip
    return rows


def _recorded_states() -> np.ndarray:
    from harness.trials.scenario import Scenario
    from harness.trials.trial import run_trial

    result = run_trial("ankle-pd", Scenario(fx=0.0333, fy=0.0333, mx=20, my=20, duration=10.0))
    ts = result.timeseries
    cols = ["sensors_cop_x_m", "sensors_cop_y_m", "sensors_q_ap_rad", "sensors_qd_ap_rad_s",
            "sensors_q_ar_rad", "sensors_qd_ar_rad_s"]  # fmt: skip
    return ts[cols].to_numpy(dtype=float)


def bench_decisions(repeats: int) -> list[dict]:
    from controller.registry import load_class

    states = _recorded_states()
    rows = []
    timings = {}
    for name in ("hgp", "hgp-dqn", "dqn", "ankle-pd"):
        c = load_class(name)(name="controller")
        c.exit_initialization()
        if hasattr(c, "decide"):
            xs = np.array([observation(s) for s in states])
            it = iter(np.tile(xs, (repeats + 1, 1)))
            timings[name] = _timed(lambda c=c, it=it: c.decide(next(it)), len(states), repeats)
        else:  # the whole control law is the decision
            it = iter(np.tile(states, (repeats + 1, 1)))
            timings[name] = _timed(
                lambda c=c, it=it: c.control(0.0, next(it)), len(states), repeats
            )
    base = statistics.median(timings["hgp"])
    for name, per in timings.items():
        what = "decide" if name in ("hgp-dqn", "dqn") else "control"
        row = _row("decision", f"{name} ({what})", len(states), repeats, per, 1e6, "us")
        row["ratio_to_hgp"] = round(statistics.median(per) / base, 2)
        rows.append(row)
    return rows


def _row(what, setting, count, repeats, values, scale, unit) -> dict:
    return {
        "what": what,
        "setting": setting,
        "count": count,
        "repeats": repeats,
        "median": round(statistics.median(values) * scale, 3),
        "min": round(min(values) * scale, 3),
        "unit": unit,
        "ratio_to_hgp": float("nan"),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=5, help="closed-loop episodes (5)")
    parser.add_argument("--repeats", type=int, default=5, help="repeats of each timing (5)")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help=f"CSV ({DEFAULT_OUT})")
    args = parser.parse_args()
    torch.set_num_threads(1)  # as in training: one thread for the small network
    rows = bench_updates(args.repeats) + bench_decisions(args.repeats)
    rows += bench_closed_loop(args.episodes)
    table = pd.DataFrame(rows, columns=FIELDS)
    print(f"{host.processor() or host.machine()}, torch {torch.__version__}, 1 thread")
    print(table.to_string(index=False))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    write_csv_atomic(table, args.out)
    print(f"written: {args.out}")


if __name__ == "__main__":
    main()

"""Real-time factor of the closed loop against the plant alone, side by side in one run.

On one CPU (the process is pinned first, so the plant's solver thread and the loop share it,
as in ``benchmarks/plant_speed.py``), over the benchmark scenario (0.0333 Hz, 5° on both
axes, 10 ms communication step):

* the plant alone, driven through its protocol with the joints held (``plant_speed.py``'s
  default setting);
* the trial loop (platform, plant, sensors with the Kalman filter, controller, master,
  observers: :meth:`harness.trials.trial.Trial.run`) with ``hold``, ``ankle-pd`` and ``hgp-dqn``
  (greedy on its pretrained network), each with the per-step time series recorded and
  without it (then only the summary's variables are recorded);
* the start-up of ``harness evaluate`` (a new process for a one-step trial, with the
  standing reference cached and, once, with an empty cache), next to a bare
  ``python -c pass``.

Each row runs ``--repeats`` times and reports the best (the least disturbed by other load)
and the median. A trial that falls counts its simulated time up to the fall. Printed with
the ratios to the plant alone and written to CSV::

    python benchmarks/loop_speed.py [--duration 60] [--repeats 3] [--cpu N]
                                    [--controllers hold,ankle-pd,hgp-dqn] [--out FILE.csv]

Columns: what, controller, timeseries, simulated_s, wall_s_best, rtf_wall_best,
rtf_wall_median, rtf_cpu_best (simulated / process CPU seconds), loop_rtf_best (the master's
run alone, without building the frame and the summary), ratio_to_plant (rtf_wall_best over
the plant alone's), us_per_step_best, startup_s_best, startup_s_median.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import pandas as pd

from harness.common.io import write_csv_atomic

STEP = 0.01  # s, the NAO control cycle = communication step
DEFAULT_OUT = Path("results/benchmarks/loop_speed.csv")
FIELDS = (
    "what",
    "controller",
    "timeseries",
    "simulated_s",
    "repeats",
    "wall_s_best",
    "rtf_wall_best",
    "rtf_wall_median",
    "rtf_cpu_best",
    "loop_rtf_best",
    "ratio_to_plant",
    "us_per_step_best",
    "startup_s_best",
    "startup_s_median",
    "cpu",
)
INPUTS = ("platform_roll", "platform_pitch", "platform_roll_rate", "platform_pitch_rate")


def plant_alone(duration: float) -> dict[str, float]:
    """One run of the plant alone, joints held (as ``plant_speed.py`` default)."""
    from harness.cosim.component import Status
    from harness.cosim.lifecycle import start_component
    from harness.robot.plant import PlantComponent
    from harness.robot.profiles import SinusoidProfile

    profile = SinusoidProfile.from_degrees(fx=0.0333, fy=0.0333, mx_deg=5.0, my_deg=5.0)
    plant = start_component(
        PlantComponent(), values=dict(zip(INPUTS, profile.at(0.0), strict=True))
    )
    vr_in = [plant.vr[n] for n in INPUTS]
    vr_out = [plant.vr[n] for n in plant.names("output")]
    n = round(duration / STEP)
    wall0, cpu0 = time.perf_counter(), time.process_time()
    t = 0.0
    for _ in range(n):
        plant.set(vr_in, profile.at(t + STEP))
        if plant.do_step(t, STEP) is not Status.OK:
            raise RuntimeError(f"plant failed: {plant.message}")
        plant.get(vr_out)
        t += STEP
    wall = time.perf_counter() - wall0
    cpu = time.process_time() - cpu0
    plant.terminate()
    return {"wall": wall, "cpu": cpu, "loop": wall, "simulated": n * STEP}


class TrialRunner:
    """One reusable closed loop per controller (as a sweep worker keeps it)."""

    def __init__(self, controller: str, duration: float) -> None:
        from harness.trials.scenario import Scenario
        from harness.trials.trial import Trial, desired_cop

        desired_cop(STEP)
        self.trial = Trial(controller)
        if "torch" in sys.modules:
            # one CPU: torch's own thread pool would only compete with the loop for it
            # (DQN training runs with one torch thread too)
            import torch

            torch.set_num_threads(1)
        self.scenario = Scenario(fx=0.0333, fy=0.0333, mx=5.0, my=5.0, duration=duration)
        short = Scenario(fx=0.0333, fy=0.0333, mx=5.0, my=5.0, duration=1.0)
        self.trial.run(short, 0, timeseries=True)  # warm: imports, first solver run

    def run(self, timeseries: bool) -> dict[str, float]:
        wall0, cpu0 = time.perf_counter(), time.process_time()
        result = self.trial.run(self.scenario, 0, timeseries=timeseries)
        wall = time.perf_counter() - wall0
        cpu = time.process_time() - cpu0
        return {
            "wall": wall,
            "cpu": cpu,
            "loop": float(result.summary["wall_time_s"]),
            "simulated": float(result.run.time),
        }

    def close(self) -> None:
        self.trial.close()


def summarize(runs: list[dict[str, float]]) -> dict[str, float]:
    best = min(runs, key=lambda r: r["wall"] / r["simulated"])
    sim = best["simulated"]
    return {
        "simulated_s": round(sim, 3),
        "repeats": len(runs),
        "wall_s_best": round(best["wall"], 4),
        "rtf_wall_best": round(sim / best["wall"], 2),
        "rtf_wall_median": round(statistics.median(r["simulated"] / r["wall"] for r in runs), 2),
        "rtf_cpu_best": round(max(r["simulated"] / r["cpu"] for r in runs), 2),
        "loop_rtf_best": round(max(r["simulated"] / r["loop"] for r in runs), 2),
        "us_per_step_best": round(best["wall"] / round(sim / STEP) * 1e6, 1),
    }


def startup(repeats: int) -> list[dict[str, object]]:
    """Wall time of ``harness evaluate`` for a one-step trial, in new processes."""
    harness = [sys.executable, "-m", "harness.cli"]
    env = dict(os.environ)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        cache = Path(tmp) / "cache"

        def once(cache_dir: Path, n: int) -> float:
            env["NAO_HARNESS_CACHE"] = str(cache_dir)
            out = Path(tmp) / f"evaluate{n}"
            t0 = time.perf_counter()
            command = [*harness, "evaluate", "--controller", "hold", "--duration", str(STEP)]
            subprocess.run(
                [*command, "--out", str(out)],
                check=True,
                env=env,
                capture_output=True,
            )
            return time.perf_counter() - t0

        cold = [once(Path(tmp) / f"cold{k}", k) for k in range(1)]
        warm = [once(cache, 100 + k) for k in range(repeats + 1)][1:]  # the first fills it
        bare = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-c", "pass"], check=True)
            bare.append(time.perf_counter() - t0)
    for what, values in (
        ("evaluate start-up, standing reference cached", warm),
        ("evaluate start-up, empty cache", cold),
        ("python -c pass", bare),
    ):
        rows.append(
            {
                "what": what,
                "repeats": len(values),
                "startup_s_best": round(min(values), 3),
                "startup_s_median": round(statistics.median(values), 3),
            }
        )
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0, help="simulated seconds")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--cpu", type=int, default=None, help="CPU to pin to (default: first)")
    parser.add_argument("--controllers", default="hold,ankle-pd,hgp-dqn")
    parser.add_argument("--no-startup", action="store_true", help="skip the start-up rows")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="CSV file to write")
    args = parser.parse_args(argv)

    allowed = os.sched_getaffinity(0)
    cpu = args.cpu if args.cpu is not None else min(allowed)
    os.sched_setaffinity(0, {cpu})  # one core for the whole process, before any thread starts
    assert threading.active_count() == 1

    rows: list[dict[str, object]] = []
    plant = {"what": "plant alone, joints held", "controller": "", "timeseries": ""}
    plant.update(summarize([plant_alone(args.duration) for _ in range(args.repeats)]))
    rows.append(plant)
    for name in [c for c in args.controllers.split(",") if c]:
        runner = TrialRunner(name, args.duration)
        try:
            # interleaved, so that a disturbance hits both settings alike
            runs: dict[bool, list[dict[str, float]]] = {True: [], False: []}
            for _ in range(args.repeats):
                for flag in (False, True):
                    runs[flag].append(runner.run(flag))
        finally:
            runner.close()
        for flag in (False, True):
            row = {"what": "trial loop", "controller": name, "timeseries": flag}
            row.update(summarize(runs[flag]))
            rows.append(row)
    base = float(plant["rtf_wall_best"])
    for row in rows:
        if "rtf_wall_best" in row:
            row["ratio_to_plant"] = round(float(row["rtf_wall_best"]) / base, 3)
        row["cpu"] = cpu
    if not args.no_startup:
        os.sched_setaffinity(0, allowed)  # new processes as a user starts them
        for row in startup(args.repeats):
            row["cpu"] = ""
            rows.append(row)

    print(
        f"closed loop vs plant alone, {args.duration:g} s at 0.0333 Hz, 5° roll and pitch, "
        f"{STEP * 1e3:g} ms step, CPU {cpu}, best of {args.repeats}"
    )
    print("what  controller  timeseries  RTF wall (median)  RTF cpu  loop RTF  us/step  ratio")
    for r in rows:
        if "rtf_wall_best" in r:
            print(
                f"{r['what']}  {r['controller']}  {r['timeseries']}  {r['rtf_wall_best']} "
                f"({r['rtf_wall_median']})  {r['rtf_cpu_best']}  {r['loop_rtf_best']}  "
                f"{r['us_per_step_best']}  {r.get('ratio_to_plant', '')}"
            )
        else:
            print(f"{r['what']}: {r['startup_s_best']} s (median {r['startup_s_median']} s)")
    write_csv_atomic(pd.DataFrame(rows, columns=FIELDS), args.out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

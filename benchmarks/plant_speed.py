"""Real-time factor of the plant alone, on one core.

The plant component is driven through its protocol over the benchmark trial (60 s of
platform motion at 0.0333 Hz, 5° in both axes, joints held at the standing posture, 10 ms
communication steps) at its default and at its ``fine`` settings. The process is pinned to
one CPU first (both of the plant's threads then share it). Each setting runs ``--repeats``
times; the best repeat is reported (the least disturbed by other load), with the median.

Printed and written to CSV, one row per setting::

    python benchmarks/plant_speed.py [--duration 60] [--repeats 3] [--cpu N] [--out FILE.csv]
                                     [--exudyn fast|normal]

Columns: wall-clock and process-CPU real-time factors (simulated / elapsed seconds), the
split of CPU time between the solver thread and the calling thread, Newton iterations per
solver step and per communication step, Jacobian updates, and the ratio to the default.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import threading
import time
from pathlib import Path

import pandas as pd

from harness.common.io import write_csv_atomic

STEP = 0.01  # s, the NAO control cycle = communication step
DEFAULT_OUT = Path("results/benchmarks/plant_speed.csv")
FIELDS = (
    "setting",
    "simulated_s",
    "comm_step_s",
    "solver_step_s",
    "repeats",
    "wall_s_best",
    "rtf_wall_best",
    "rtf_wall_median",
    "rtf_cpu_best",
    "cpu_solver_thread_us_per_step",
    "cpu_caller_thread_us_per_step",
    "newton_per_solver_step",
    "newton_per_comm_step",
    "jacobians",
    "rtf_ratio_to_default",
    "cpu",
    "exudyn_fast",
)
INPUTS = ("platform_roll", "platform_pitch", "platform_roll_rate", "platform_pitch_rate")


def _one_run(fine: bool, duration: float) -> dict[str, float]:
    from harness.cosim.component import Status
    from harness.cosim.lifecycle import start_component
    from harness.robot.plant import PlantComponent
    from harness.robot.profiles import SinusoidProfile

    profile = SinusoidProfile.from_degrees(fx=0.0333, fy=0.0333, mx_deg=5.0, my_deg=5.0)
    plant = start_component(
        PlantComponent(fine=fine), values=dict(zip(INPUTS, profile.at(0.0), strict=True))
    )
    vr_in = [plant.vr[n] for n in INPUTS]
    vr_out = [plant.vr[n] for n in plant.names("output")]
    n = round(duration / STEP)
    caller_cpu = 0.0
    wall0, cpu0 = time.perf_counter(), time.process_time()
    t = 0.0
    for _ in range(n):
        c = time.thread_time()
        plant.set(vr_in, profile.at(t + STEP))
        if plant.do_step(t, STEP) is not Status.OK:
            raise RuntimeError(f"plant failed: {plant.message}")
        plant.get(vr_out)
        caller_cpu += time.thread_time() - c
        t += STEP
    wall = time.perf_counter() - wall0
    cpu = time.process_time() - cpu0
    stats = plant.solver_statistics
    solver_step = plant.loop.step_size
    plant.terminate()
    substeps = round(STEP / solver_step)
    return {
        "wall": wall,
        "cpu": cpu,
        "caller_cpu": caller_cpu,
        "steps": n,
        "solver_step": solver_step,
        "newton": stats["newton_iterations"],
        "jacobians": stats["jacobians"],
        "substeps": substeps,
    }


def measure(fine: bool, duration: float, repeats: int) -> dict[str, object]:
    runs = [_one_run(fine, duration) for _ in range(repeats)]
    best = min(runs, key=lambda r: r["wall"])
    n = best["steps"]
    return {
        "setting": "fine" if fine else "default",
        "simulated_s": duration,
        "comm_step_s": STEP,
        "solver_step_s": best["solver_step"],
        "repeats": repeats,
        "wall_s_best": round(best["wall"], 4),
        "rtf_wall_best": round(duration / best["wall"], 2),
        "rtf_wall_median": round(statistics.median(duration / r["wall"] for r in runs), 2),
        "rtf_cpu_best": round(duration / min(r["cpu"] for r in runs), 2),
        "cpu_solver_thread_us_per_step": round((best["cpu"] - best["caller_cpu"]) / n * 1e6, 1),
        "cpu_caller_thread_us_per_step": round(best["caller_cpu"] / n * 1e6, 1),
        "newton_per_solver_step": round(best["newton"] / (n * best["substeps"]), 3),
        "newton_per_comm_step": round(best["newton"] / n, 3),
        "jacobians": best["jacobians"],
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0, help="simulated seconds")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--cpu", type=int, default=None, help="CPU to pin to (default: first)")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="CSV file to write")
    parser.add_argument(
        "--exudyn",
        choices=("fast", "normal"),
        default="normal",
        help="Exudyn module: the regular one (the plant's) or the fast one (no range checks)",
    )
    args = parser.parse_args(argv)
    if "exudyn" not in sys.modules:
        sys.exudynFast = args.exudyn == "fast"  # read by harness.robot.exudyn_loader
    from harness.robot.exudyn_loader import FAST

    cpu = args.cpu if args.cpu is not None else min(os.sched_getaffinity(0))
    os.sched_setaffinity(0, {cpu})  # one core for the whole process, before any thread starts
    assert threading.active_count() == 1

    rows = [measure(False, args.duration, args.repeats), measure(True, args.duration, args.repeats)]
    base = rows[0]["rtf_wall_best"]
    for row in rows:
        row["rtf_ratio_to_default"] = round(float(row["rtf_wall_best"]) / float(base), 3)
        row["cpu"] = cpu
        row["exudyn_fast"] = FAST

    print(
        f"plant alone, {args.duration:g} s at 0.0333 Hz, 5° roll and pitch, joints held, "
        f"{STEP * 1e3:g} ms communication step, CPU {cpu}, best of {args.repeats}"
    )
    header = (
        "setting",
        "solver step",
        "RTF wall",
        "(median)",
        "RTF cpu",
        "solver us/step",
        "caller us/step",
        "Newton/solver step",
        "Newton/comm step",
        "Jacobians",
        "ratio",
    )
    print("  ".join(header))
    for r in rows:
        print(
            "  ".join(
                str(x)
                for x in (
                    r["setting"],
                    f"{float(r['solver_step_s']) * 1e3:g} ms",
                    r["rtf_wall_best"],
                    r["rtf_wall_median"],
                    r["rtf_cpu_best"],
                    r["cpu_solver_thread_us_per_step"],
                    r["cpu_caller_thread_us_per_step"],
                    r["newton_per_solver_step"],
                    r["newton_per_comm_step"],
                    r["jacobians"],
                    r["rtf_ratio_to_default"],
                )
            )
        )
    write_csv_atomic(pd.DataFrame(rows, columns=FIELDS), args.out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

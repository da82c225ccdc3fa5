"""Cost of the sensors component per step, as a fraction of the plant's per step.

One run drives platform -> plant -> sensors in a plain loop, in the master's Gauss-Seidel
order (each component's inputs set from its sources' outputs of the same step), and times
every ``do_step`` of the plant and of the sensors with ``time.perf_counter``; the input
transfers are timed with their component. The sensors thus see the plant's real readings.
The same sensors are then timed alone on those recorded readings, repeated, for a steadier
figure. Without an importable plant the script measures the sensors alone on synthetic
standing loads and says so.

Prints a table and writes a CSV (one row per measurement)::

    python benchmarks/sensors_cost.py [--duration 10] [--repeats 5] [--out FILE.csv]
"""

from __future__ import annotations

import argparse
import importlib
import platform as host
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from harness.common.io import write_csv_atomic
from harness.cosim.component import Component
from harness.cosim.spec import spec_ports
from harness.robot.nao import JOINTS, STANDING_POSTURE
from harness.sensing.sensors import INPUTS, SensorsComponent

STEP = 0.01  # s, the control step
DEFAULT_OUT = Path("results/benchmarks/sensors_cost.csv")
FIELDS = (
    "component",
    "setting",
    "steps",
    "repeats",
    "time_per_step_us_median",
    "time_per_step_us_mean",
    "time_per_step_us_min",
    "fraction_of_plant_median",
    "fraction_of_plant_mean",
)


def _row(
    component: str,
    setting: str,
    per_step: list[float],
    steps: int,
    repeats: int,
    plant: list[float] | None,
) -> dict[str, object]:
    """One CSV row from per-step (or per-repeat mean) times in seconds."""
    med, mean = statistics.median(per_step), statistics.fmean(per_step)
    row: dict[str, object] = {
        "component": component,
        "setting": setting,
        "steps": steps,
        "repeats": repeats,
        "time_per_step_us_median": round(med * 1e6, 2),
        "time_per_step_us_mean": round(mean * 1e6, 2),
        "time_per_step_us_min": round(min(per_step) * 1e6, 2),
        "fraction_of_plant_median": "",
        "fraction_of_plant_mean": "",
    }
    if plant:
        row["fraction_of_plant_median"] = round(med / statistics.median(plant), 4)
        row["fraction_of_plant_mean"] = round(mean / statistics.fmean(plant), 4)
    return row  # fmt: skip


def _time_sensors_alone(rows: np.ndarray, repeats: int) -> list[float]:
    """Seconds per step of the sensors (input setter + do_step) over ``rows``, per repeat."""
    sensors = SensorsComponent(name="sensors")
    setter = sensors.make_setter(INPUTS)
    rows_list = rows.tolist()
    out = []
    for _ in range(repeats):
        sensors.reset()
        clock = time.perf_counter
        t0 = clock()
        for n, row in enumerate(rows_list):
            setter(row)
            sensors.do_step(n * STEP, STEP)
        out.append((clock() - t0) / len(rows_list))
    return out


def _synthetic_rows(steps: int) -> np.ndarray:
    q = [STANDING_POSTURE[j] for j in ("LAnklePitch", "LAnkleRoll", "RAnklePitch", "RAnkleRoll")]
    t = np.arange(steps) * STEP
    rows = np.empty((steps, len(INPUTS)))
    share = 0.5 + 0.2 * np.sin(2 * np.pi * 0.0333 * t)
    rows[:, 0:4] = (52.0 * share / 4)[:, None]
    rows[:, 4:8] = (52.0 * (1 - share) / 4)[:, None]
    rows[:, 8:12] = q
    rows[:, 12:16] = 0.0
    rows[:, 16] = 0.1
    return rows


def _plant_loop(duration: float) -> tuple[list[float], list[float], np.ndarray]:
    """Platform -> plant -> sensors for ``duration`` s at 0.0333 Hz, 5 deg, joints held."""
    from harness.robot.plant import PlantComponent
    from harness.robot.platform import PlatformComponent

    platform = PlatformComponent.sinusoid(
        fx=0.0333, fy=0.0333, mx_deg=5.0, my_deg=5.0, name="platform"
    )
    plant = PlantComponent(name="plant")
    sensors = SensorsComponent(name="sensors")
    components: tuple[Component, ...] = (platform, plant, sensors)
    motion = ("roll", "pitch", "roll_rate", "pitch_rate")
    to_plant = (platform.make_getter(motion), plant.make_setter([f"platform_{p}" for p in motion]))
    sensor_inputs = spec_ports("sensors", "input")
    to_sensors = (plant.make_getter(sensor_inputs), sensors.make_setter(sensor_inputs))
    steps = round(duration / STEP)
    for c in components:
        c.instantiate()
        c.setup_experiment(0.0, steps * STEP)
        c.enter_initialization()
    for joint in JOINTS:
        plant.set_value(f"target_{joint}", STANDING_POSTURE[joint])
    platform.exit_initialization()
    to_plant[1](to_plant[0]())
    plant.exit_initialization()
    to_sensors[1](to_sensors[0]())
    sensors.exit_initialization()
    clock = time.perf_counter
    t_plant, t_sensors, rows = [], [], []
    for n in range(steps):
        t = n * STEP
        platform.do_step(t, STEP)
        t0 = clock()
        to_plant[1](to_plant[0]())
        plant.do_step(t, STEP)
        t1 = clock()
        values = to_sensors[0]()
        to_sensors[1](values)
        sensors.do_step(t, STEP)
        t2 = clock()
        t_plant.append(t1 - t0)
        t_sensors.append(t2 - t1)
        rows.append(values)
        if plant.get_value("fallen"):
            break
    for c in components:
        c.terminate()
    return t_plant, t_sensors, np.array(rows, dtype=float)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=10.0, help="simulated s (default 10)")
    parser.add_argument("--repeats", type=int, default=5, help="repeats of the sensors alone")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help=f"CSV ({DEFAULT_OUT})")
    args = parser.parse_args(argv)
    if not args.duration > 0 or args.repeats < 1:
        parser.error("--duration must be > 0 and --repeats >= 1")

    rows_out: list[dict[str, object]] = []
    try:
        importlib.import_module("harness.robot.plant")
        importlib.import_module("harness.robot.platform")

        have_plant = True
    except ImportError as exc:
        have_plant = False
        print(f"plant not available ({exc}): measuring the sensors alone", file=sys.stderr)

    if have_plant:
        t_plant, t_sensors, recorded = _plant_loop(args.duration)
        n = len(t_plant)
        # Median and mean per step: the median is robust to the solver's occasional slow
        # steps, the mean is what a sweep pays.
        rows_out.append(_row("plant", "in the loop", t_plant, n, 1, t_plant))
        rows_out.append(_row("sensors", "in the loop", t_sensors, n, 1, t_plant))
        alone = _time_sensors_alone(recorded, args.repeats)
        rows_out.append(
            _row("sensors", "alone, on the loop's recorded inputs", alone, n, args.repeats,
                 t_plant)
        )  # fmt: skip
    else:
        steps = round(args.duration / STEP)
        alone = _time_sensors_alone(_synthetic_rows(steps), args.repeats)
        rows_out.append(
            _row("sensors", "alone, synthetic standing loads (no plant)", alone, steps,
                 args.repeats, None)
        )  # fmt: skip

    print(
        f"cost per {STEP * 1e3:g} ms step ({host.python_implementation()} "
        f"{host.python_version()}, {host.machine()})"
    )
    header = ("component", "setting", "median us", "mean us", "of plant (median)", "(mean)")
    print(f"{header[0]:<9} {header[1]:<44} {header[2]:>10} {header[3]:>9} {header[4]:>18} "
          f"{header[5]:>7}")  # fmt: skip
    for r in rows_out:
        fm, fa = r["fraction_of_plant_median"], r["fraction_of_plant_mean"]
        print(f"{r['component']:<9} {r['setting']:<44} {r['time_per_step_us_median']:>10.1f} "
              f"{r['time_per_step_us_mean']:>9.1f} {fm!s:>18} {fa!s:>7}")  # fmt: skip
    write_csv_atomic(pd.DataFrame(rows_out, columns=FIELDS), args.out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

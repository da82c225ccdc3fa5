"""How far one ankle-offset change swings the true CoP, spread over different intervals.

The measurement behind the decision interval (``docs/decisions.md``, "A discrete-action
controller decides every 0.1 s"): from the standing posture on the level platform, the
offset changes by one action (default 0.02 rad, the smallest non-zero one) on one axis,
ramped linearly over ``spread`` seconds at the 10 ms servo cycle, through each IK family of
:mod:`controller.ik`; the plant runs 1 s (or to a fall) and the true CoP's excursion from
its start is recorded. Printed and written to CSV::

    python benchmarks/action_swing.py [--action 0.02] [--out FILE.csv]

Columns: IK family, axis, spread (s), the CoP's largest excursion each way along that axis
(mm), whether the robot fell, and the excursion relative to the 10 ms spread.

A second table (``..._rate_shape.csv`` beside it) compares the two ways a discrete-action
controller spreads its decisions (:func:`controller.discrete.spread_change`, the parameter
``ramp``): a step of the rate at each decision (0) against a rate ramped from the previous
decision's (1), for short sequences of decisions every 0.1 s (one action then no change;
three of the same; one then its opposite), through the controllers' own spreading code.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

from harness.common.io import write_csv_atomic

STEP = 0.01
SPREADS = (0.01, 0.05, 0.1, 0.2, 0.3)
DEFAULT_OUT = Path("results/benchmarks/action_swing.csv")


def _start(plant) -> None:
    from harness.cosim.lifecycle import start_component

    plant.reset()
    start_component(plant, instantiate=False)


def _step(plant, offset: np.ndarray, family: int, t: float, axis: int) -> tuple[float, bool, float]:
    """One servo step with the joints at the IK of ``offset``: (time, fallen, CoP on axis)."""
    from controller.ik import ik_targets
    from harness.cosim.component import Status

    for joint, value in ik_targets(*offset, family).items():
        plant.set_value(f"target_{joint}", value)
    assert plant.do_step(t, STEP) is Status.OK, plant.message
    cop = plant.get_value("cop_x" if axis == 0 else "cop_y")
    return plant.time, bool(plant.get_value("fallen")), cop


def swing(
    plant, family: int, axis: int, action: float, spread: float, duration: float = 1.0
) -> dict:
    from controller.ik import IKFamily

    _start(plant)
    n_ramp = max(1, round(spread / STEP))
    cops, t, fell = [], 0.0, False
    for k in range(round(duration / STEP)):
        o = np.zeros(2)
        o[axis] = action * min(k + 1, n_ramp) / n_ramp
        t, fell, cop = _step(plant, o, family, t, axis)
        if fell:
            break
        cops.append(cop)
    c = (np.array(cops) - cops[0]) * 1000.0
    return {
        "ik": IKFamily(family).name.lower(),
        "axis": "pitch" if axis == 0 else "roll",
        "spread_s": spread,
        "action_rad": action,
        "cop_max_mm": round(float(c.max()), 2),
        "cop_min_mm": round(float(c.min()), 2),
        "fell": fell,
    }


SEQUENCES = {"one": (1, 0, 0), "three": (1, 1, 1, 0, 0), "reverse": (1, -1, 0, 0)}
DECISION_STEPS = 10  # 0.1 s decisions at the 10 ms servo cycle


def rate_shape(plant, family: int, axis: int, action: float, name: str, ramp: int) -> dict:
    """The CoP's excursion for one sequence of decisions spread with ``ramp``."""
    from controller.discrete import spread_change
    from controller.ik import IKFamily

    _start(plant)
    offset, rate, cops, t, fell = np.zeros(2), np.zeros(2), [], 0.0, False
    sequence = SEQUENCES[name] + (0,) * 5  # then 0.5 s of no change
    jerk = 0.0
    for k in sequence:
        change = np.zeros(2)
        change[axis] = k * action
        before = rate.copy()
        steps, rate = spread_change(change, DECISION_STEPS, rate, ramp)
        jerk = max(jerk, float(np.abs(np.diff(np.vstack([before, steps]), axis=0)).max()))
        for step in steps:
            offset += step
            t, fallen, cop = _step(plant, offset, family, t, axis)
            fell = fell or fallen
            cops.append(cop)
    c = (np.array(cops) - cops[0]) * 1000.0
    return {
        "ik": IKFamily(family).name.lower(),
        "axis": "pitch" if axis == 0 else "roll",
        "sequence": name,
        "ramp": ramp,
        "cop_swing_mm": round(float(c.max() - c.min()), 2),
        "largest_rate_jump_rad_s": round(jerk / STEP, 3),
        "fell": fell,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--action", type=float, default=0.02, help="change (rad)")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="CSV file")
    args = parser.parse_args(argv)
    from harness.robot.plant import PlantComponent

    plant = PlantComponent()
    plant.instantiate()
    from controller.ik import IKFamily

    rows = [
        swing(plant, family, axis, args.action, s)
        for family in IKFamily
        for axis in (0, 1)
        for s in SPREADS
    ]
    shapes = pd.DataFrame(
        [
            rate_shape(plant, family, axis, args.action, name, ramp)
            for family in IKFamily
            for axis in (0, 1)
            for name in SEQUENCES
            for ramp in (0, 1)
        ]
    )
    plant.terminate()
    step_swing = shapes.groupby(["ik", "axis", "sequence"])["cop_swing_mm"].transform("first")
    shapes["swing_ratio_to_step"] = (shapes["cop_swing_mm"] / step_swing).round(3)
    table = pd.DataFrame(rows)
    for rows_of_one_axis in table.groupby(["ik", "axis"]).groups.values():
        sel = table.index.isin(rows_of_one_axis)
        width = table.loc[sel, "cop_max_mm"] - table.loc[sel, "cop_min_mm"]
        table.loc[sel, "swing_ratio_to_10ms"] = (width / width.iloc[0]).round(3)
    print(table.to_string(index=False))
    print()
    print(shapes.to_string(index=False))
    write_csv_atomic(table, args.out)
    shapes_out = args.out.with_name(args.out.stem + "_rate_shape.csv")
    write_csv_atomic(shapes, shapes_out)
    print(f"wrote {args.out} and {shapes_out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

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


def swing(
    plant, family: int, axis: int, action: float, spread: float, duration: float = 1.0
) -> dict:
    from controller.ik import IKFamily, ik_targets
    from harness.cosim.component import Status
    from harness.cosim.lifecycle import start_component

    plant.reset()
    start_component(plant, instantiate=False)
    n_ramp = max(1, round(spread / STEP))
    cops, t, fell = [], 0.0, False
    for k in range(round(duration / STEP)):
        o = np.zeros(2)
        o[axis] = action * min(k + 1, n_ramp) / n_ramp
        for joint, value in ik_targets(*o, family).items():
            plant.set_value(f"target_{joint}", value)
        assert plant.do_step(t, STEP) is Status.OK, plant.message
        t = plant.time
        if plant.get_value("fallen"):
            fell = True
            break
        cops.append(plant.get_value("cop_x" if axis == 0 else "cop_y"))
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
    plant.terminate()
    table = pd.DataFrame(rows)
    for rows_of_one_axis in table.groupby(["ik", "axis"]).groups.values():
        sel = table.index.isin(rows_of_one_axis)
        width = table.loc[sel, "cop_max_mm"] - table.loc[sel, "cop_min_mm"]
        table.loc[sel, "swing_ratio_to_10ms"] = (width / width.iloc[0]).round(3)
    print(table.to_string(index=False))
    write_csv_atomic(table, args.out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""What one trial of a sweep is, and the id that names it in every output."""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from harness.trials.scenario import DEFAULT_MAX_DURATION_S, Scenario


@dataclass(frozen=True, order=True)
class TrialSpec:
    """One trial: the scenario's numbers, the controller and the seed.

    Frozen and ordered: specs are dictionary keys, and sorting them gives the order of the
    rows in the final ``trials.csv``, the same whatever order the trials finished in.
    """

    fx: float
    fy: float
    mx: float
    my: float
    seed: int
    controller: str
    duration: float | None = None
    max_duration: float = DEFAULT_MAX_DURATION_S

    def scenario(self) -> Scenario:
        return Scenario(
            fx=self.fx,
            fy=self.fy,
            mx=self.mx,
            my=self.my,
            duration=self.duration,
            max_duration=self.max_duration,
        )

    @property
    def cell(self) -> tuple[float, float]:
        return (self.fx, self.fy)

    @property
    def trial_id(self) -> str:
        return trial_id(self)


def _num(value: float) -> str:
    # 10 significant digits: grid values are rounded to 10 decimals and bisection midpoints
    # are short binary fractions, so this never merges two different trials.
    return f"{value:.10g}"


def controller_label(controller: str) -> str:
    """A file-name-safe label of a controller name or FMU path."""
    name = Path(controller).stem if controller.lower().endswith(".fmu") else controller
    return re.sub(r"[^A-Za-z0-9_-]+", "-", name).strip("-") or "controller"


def trial_id(spec: TrialSpec) -> str:
    """``hold_fx0.1_fy0.2_mx20_my20_s3``: unique within a sweep (one controller, one duration
    setting), stable across runs, usable as a file name (the MCAP log of the trial)."""
    return (
        f"{controller_label(spec.controller)}_fx{_num(spec.fx)}_fy{_num(spec.fy)}"
        f"_mx{_num(spec.mx)}_my{_num(spec.my)}_s{spec.seed}"
    )


def seed_list(count: int, first: int = 0) -> list[int]:
    return list(range(first, first + count))

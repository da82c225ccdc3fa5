"""What the plant's solver thread applies over one communication step, as one immutable plan.

The caller's thread computes the plan from the step's inputs (:func:`plan_step`, a pure
function that needs no Exudyn); the solver thread, before each of its solver steps, reads the
platform pose and the servo references at that step's end from it (:meth:`StepPlan.at`).
Nothing else passes between the two threads during a step.

Over a communication step [t, t + h] the platform follows the cubic Hermite interpolation
between the commanded poses and rates at t and t + h (no jump at the communication points),
and the servo references move linearly from their values at t towards the clamped joint
targets, by no more than each joint's speed limit times h.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

# (roll, pitch, roll_rate, pitch_rate) of the platform: rad and rad/s
PlatformPose = tuple[float, float, float, float]


@dataclass(frozen=True)
class StepPlan:
    """One communication step as the solver thread sees it."""

    steps: int  # solver steps in the communication step
    platform_start: PlatformPose  # commanded at t
    platform_end: PlatformPose  # commanded at t + h
    refs_start: tuple[float, ...]  # servo references at t, in JOINTS order (rad)
    refs_end: tuple[float, ...]  # servo references at t + h

    def at(self, substep: int, solver_step: float) -> tuple[float, float, tuple[float, ...]]:
        """Platform roll, pitch (rad) and servo references at the end of solver step
        ``substep`` (1 .. ``steps``) of length ``solver_step`` (s)."""
        n = self.steps
        if substep >= n:
            return self.platform_end[0], self.platform_end[1], self.refs_end
        s = substep / n
        roll, pitch = hermite(self.platform_start, self.platform_end, s, n * solver_step)
        refs = tuple(a + s * (b - a) for a, b in zip(self.refs_start, self.refs_end, strict=True))
        return roll, pitch, refs


def solver_steps(h: float, nominal_step: float) -> int:
    """Solver steps in a communication step of ``h`` (s): the fewest no longer than nominal."""
    return max(1, math.ceil(h / nominal_step - 1e-9))


def servo_goal(
    targets: Sequence[float], lower: Sequence[float], upper: Sequence[float]
) -> tuple[float, ...]:
    """The joint targets clamped to the joint limits: where the servos head."""
    return tuple(min(max(x, lo), hi) for x, lo, hi in zip(targets, lower, upper, strict=True))


def plan_step(
    platform_start: PlatformPose,
    platform_end: PlatformPose,
    refs_start: tuple[float, ...],
    goal: tuple[float, ...],
    speed: Sequence[float],
    h: float,
    steps: int,
) -> StepPlan:
    """The plan of a communication step of ``h`` (s): the servo references move from
    ``refs_start`` towards ``goal`` by at most ``speed`` (rad/s, per joint) times ``h``.

    When the references are at their goal already, ``refs_end`` is ``refs_start`` itself
    (the solver thread then sets nothing)."""
    if goal != refs_start:
        refs_end = []
        for a, g, v in zip(refs_start, goal, speed, strict=True):
            lim = v * h
            refs_end.append(a + min(max(g - a, -lim), lim))
        refs = tuple(refs_end)
    else:
        refs = refs_start
    return StepPlan(steps, platform_start, platform_end, refs_start, refs)


def hermite(a: PlatformPose, b: PlatformPose, s: float, h: float) -> tuple[float, float]:
    """Cubic Hermite interpolation of (roll, pitch) between the poses and rates ``a`` and
    ``b`` at the fraction ``s`` of a step of length ``h``."""
    s2 = s * s
    s3 = s2 * s
    h00 = 2 * s3 - 3 * s2 + 1
    h10 = s3 - 2 * s2 + s
    h01 = -2 * s3 + 3 * s2
    h11 = s3 - s2
    roll = h00 * a[0] + h10 * h * a[2] + h01 * b[0] + h11 * h * b[2]
    pitch = h00 * a[1] + h10 * h * a[3] + h01 * b[1] + h11 * h * b[3]
    return roll, pitch

"""Inverse kinematics of the paper's 2-D action (Section 2, Eq. 1): ankle offset -> 10 joints.

An action a = [Δq_Ap, Δq_Ar] (rad) is the *change* of the ankle offset o = [o_p, o_r] per
decision (:mod:`controller.discrete`); the changes accumulate into the offset
(:class:`AnkleOffset`) and :func:`ik_targets` maps the offset to the 10 joint targets, in one
of two families (the controllers' parameter ``ik``):

* ``PARALLEL`` (0, the default): the knees keep their standing angle; both ankles roll by
  o_r and both hips by −o_r, so legs and pelvis form a parallelogram (the pelvis stays
  parallel to the platform, the soles flat), and the ankles pitch by o_p and the hips by
  −o_p (the trunk keeps its orientation to the soles). It moves few joints and stays smooth
  through zero, and it keeps ``ankle-pd``'s bandwidth; its range ends where the hip roll's
  inner limit does: static limits 27.6° of roll, +45°/−26° of pitch.
* ``LEVEL`` (1): the paper's Eq. 1 completed for the closed double-support loop
  (:mod:`controller.ik_level`): o is the tilt the posture compensates, the pelvis stays
  upright on it, the uphill leg shortens through its knee and hip pitch, both ankle rolls
  equal both hip rolls, and a feedforward of the static joint loads over the servo
  stiffness puts the loaded servos at that posture. The robot stands at roll ±32°, pitch
  ±38° and (±30°, ±30°) with it, soles flat within 0.5°,
  and ``ankle-pd`` stands at Table 1's ±30°; but around zero roll the uphill knee must bend
  7 rad per rad of roll, and at platform frequencies above about 0.06 Hz ``ankle-pd`` falls
  with it where it stands with ``PARALLEL`` (``docs/decisions.md``).

Each family keeps the offset in its own box (:func:`offset_limits`), where every target is
within both the NAO tables and the URDF the plant is built from (:data:`LIMITS`).
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np

from harness.cosim.component import Port

# The action space is defined below controller/ and gp/ (both import it); named here too,
# where the IK that its offsets drive lives.
from harness.robot.actions import (  # noqa: F401
    ACTION_LEVELS,
    ACTION_LIMIT,
    ACTIONS,
    NO_CHANGE,
    SMALL_ACTIONS,
    IKFamily,
)
from harness.robot.nao import STANDING_POSTURE
from harness.robot.urdf import target_limits

BRAKE_TIME = 0.1  # s, time constant of the approach to an offset limit (AnkleOffset.advance)
BRAKE_ZONE = 0.1  # rad from a limit where the brake acts


IK_PORT = Port(
    "ik",
    "parameter",
    type="Integer",
    start=int(IKFamily.PARALLEL),
    description="IK family of the ankle offset: 0 parallelogram (knees fixed), 1 level pelvis",
    allowed=tuple(int(f) for f in IKFamily),
)


LIMITS: dict[str, tuple[float, float]] = target_limits()

# PARALLEL: joint -> (offset axis: 0 pitch, 1 roll; sign of the offset in that joint's target)
IK_MAP: dict[str, tuple[int, float]] = {
    f"{side}{joint}": effect
    for side in "LR"
    for joint, effect in (
        ("AnklePitch", (0, 1.0)),
        ("HipPitch", (0, -1.0)),
        ("AnkleRoll", (1, 1.0)),
        ("HipRoll", (1, -1.0)),
    )
}


def _parallel_limits() -> np.ndarray:
    lo = np.array([-np.inf, -np.inf])
    hi = np.array([np.inf, np.inf])
    for joint, (axis, sign) in IK_MAP.items():
        q0 = STANDING_POSTURE[joint]
        jlo, jhi = LIMITS[joint]
        a, b = sorted(((jlo - q0) / sign, (jhi - q0) / sign))
        lo[axis] = max(lo[axis], a)
        hi[axis] = min(hi[axis], b)
    return np.stack([lo, hi], axis=1)


# PARALLEL's box [[o_p_min, o_p_max], [o_r_min, o_r_max]]: every joint within LIMITS.
OFFSET_LIMITS = _parallel_limits()


@cache
def offset_limits(family: int = IKFamily.PARALLEL) -> np.ndarray:
    """The family's offset box [[o_p_min, o_p_max], [o_r_min, o_r_max]] (rad)."""
    if IKFamily(family) is IKFamily.PARALLEL:
        return OFFSET_LIMITS
    from controller import ik_level

    return ik_level.OFFSET_LIMITS


def clip_offset(
    offset_pitch: float, offset_roll: float, family: int = IKFamily.PARALLEL
) -> tuple[float, float]:
    """The offset moved into the family's box (each axis clipped on its own)."""
    (p_lo, p_hi), (r_lo, r_hi) = offset_limits(family)
    return float(min(max(offset_pitch, p_lo), p_hi)), float(min(max(offset_roll, r_lo), r_hi))


def ik_targets(
    offset_pitch: float, offset_roll: float, family: int = IKFamily.PARALLEL
) -> dict[str, float]:
    """The 10 joint targets (rad) of ankle offset [o_p, o_r] (rad) in an IK family.

    The offset is clipped to the family's box first, as a whole, so that the joints of an
    axis move together; the zero offset is :data:`harness.robot.nao.STANDING_POSTURE`.
    """
    o_p, o_r = clip_offset(float(offset_pitch), float(offset_roll), family)
    if IKFamily(family) is IKFamily.LEVEL:
        from controller.ik_servo import level_targets

        return level_targets(o_p, o_r)
    targets = dict(STANDING_POSTURE)
    for joint, (axis, sign) in IK_MAP.items():
        targets[joint] += sign * (o_p, o_r)[axis]
    return targets


class AnkleOffset:
    """The accumulated ankle offset [o_p, o_r] of a controller that acts by changes."""

    def __init__(self, family: int = IKFamily.PARALLEL) -> None:
        self.value = np.zeros(2)
        self.limits = offset_limits(family)
        self._bounds = [(float(lo), float(hi)) for lo, hi in self.limits]

    def reset(self) -> None:
        self.value[:] = 0.0

    def apply(self, action_pitch: float, action_roll: float) -> np.ndarray:
        """Add a change at once, kept within the family's box; returns the offset."""
        self.value[0] += action_pitch
        self.value[1] += action_roll
        np.clip(self.value, self.limits[:, 0], self.limits[:, 1], out=self.value)
        return self.value

    def advance(self, change: np.ndarray, h: float) -> np.ndarray:
        """Move by ``change`` in one servo step of ``h`` s, braking near the limits.

        Within BRAKE_ZONE of a limit the offset moves toward it at most distance·h/BRAKE_TIME
        per step, so it approaches the limit exponentially and its rate falls to zero
        smoothly: stopping in one step excites the servos' lean mode (a 9 Hz ringing of the
        contact forces). At rates up to BRAKE_ZONE/BRAKE_TIME (1 rad/s, the largest action
        per 0.1 s) the brake is continuous; farther out a change passes unchanged.
        """
        k = min(1.0, h / BRAKE_TIME)
        value = self.value
        # Axis by axis in floats: what NumPy's where and clip did on the two-element arrays,
        # value for value, without their cost per call (every servo step of a controller).
        for i, (lo, hi) in enumerate(self._bounds):
            x = float(value[i])
            down = k * (lo - x) if x - lo < BRAKE_ZONE else -math.inf
            up = k * (hi - x) if hi - x < BRAKE_ZONE else math.inf
            value[i] = _clip(x + _clip(float(change[i]), down, up), lo, hi)
        return value


def _clip(x: float, lo: float, hi: float) -> float:
    """``np.clip`` of one float: NaN passes, and a bound wins a tie (as NumPy's does)."""
    if x != x:
        return x
    x = x if x > lo else lo
    return x if x < hi else hi

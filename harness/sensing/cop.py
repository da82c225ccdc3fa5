"""Centre of pressure (CoP) from the 8 FSR readings: Eqs. 2-5 of the reference paper.

Per foot, in its ankle frame (x forward, y left, sole plane), Eqs. 2-3::

    x_foot = sum_i x_i F_i / F_foot,   y_foot = sum_i y_i F_i / F_foot,   F_foot = sum_i F_i

Robot CoP in the platform frame, Eqs. 4-5. The paper's X runs across the feet and its ``dx``
separates them; here that axis is y (frames: docs/model.md). The left ankle is at (0, +d/2),
the right at (0, -d/2), with d the feet distance measured every step::

    x = (x_L F_L + x_R F_R) / (F_L + F_R)
    y = ((y_L + d/2) F_L + (y_R - d/2) F_R) / (F_L + F_R)

A foot whose load is below ``load_threshold`` has no defined CoP and is left out (the robot
CoP is then the other foot's); with both feet below it the robot CoP is undefined and
:meth:`CopEstimator.compute` returns ``False``, leaving the last valid values in place. Why
2 N: docs/decisions.md, "Sensing" (CoP and unloaded feet).

Measurement covariance (for the Kalman filter). With P_i the position of sensor i in the
platform frame and W the summed load of the feet used, the robot CoP is c = sum_i P_i m_i / W,
so dc/dm_i = (P_i - c) / W and, to first order, with independent readings of variance v_i::

    R = sum_i v_i (P_i - c)(P_i - c)^T / W^2
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from harness.robot.nao import FSR_POSITIONS, FSRS

DEFAULT_LOAD_THRESHOLD = 2.0  # N

FSR_X: tuple[float, ...] = tuple(FSR_POSITIONS[n][0] for n in FSRS)
FSR_Y: tuple[float, ...] = tuple(FSR_POSITIONS[n][1] for n in FSRS)


def foot_cop(forces: Sequence[float], foot: str) -> tuple[float, float] | None:
    """Eqs. 2-3: the CoP of one foot (``"L"`` or ``"R"``) in its ankle frame, from its 4 forces.

    ``None`` when the foot carries no load (the CoP is undefined).
    """
    offset = {"L": 0, "R": 4}[foot]
    load = sum(forces)
    if not load > 0.0:
        return None
    x = sum(FSR_X[offset + k] * f for k, f in enumerate(forces)) / load
    y = sum(FSR_Y[offset + k] * f for k, f in enumerate(forces)) / load
    return x, y


@dataclass(frozen=True)
class CopResult:
    x: float  # robot CoP, platform frame (m); the held value when not valid
    y: float
    load_left: float  # N
    load_right: float
    left: tuple[float, float] | None  # foot CoP in its ankle frame, None when unloaded
    right: tuple[float, float] | None
    valid: bool


class CopEstimator:
    """Eqs. 2-5 on one step's readings, with the last valid CoP held (no allocation per step)."""

    def __init__(self, load_threshold: float = DEFAULT_LOAD_THRESHOLD) -> None:
        self.load_threshold = float(load_threshold)
        self.R = np.zeros((2, 2))
        self.reset()

    def reset(self) -> None:
        self.x = 0.0
        self.y = 0.0
        self.load_left = 0.0
        self.load_right = 0.0
        self.left: tuple[float, float] | None = None
        self.right: tuple[float, float] | None = None
        self.valid = False
        self._half_d = 0.0
        self._w = 0.0

    def compute(self, m: Sequence[float], feet_distance: float) -> bool:
        """CoP of the readings ``m`` (8 forces, spec order); ``False`` when undefined (held)."""
        X, Y = FSR_X, FSR_Y
        fl = m[0] + m[1] + m[2] + m[3]
        fr = m[4] + m[5] + m[6] + m[7]
        self.load_left = fl
        self.load_right = fr
        thr = self.load_threshold
        half_d = 0.5 * feet_distance
        w = sx = sy = 0.0
        # "> 0" as well, so that a zero threshold never divides by zero.
        if fl >= thr and fl > 0.0:
            mx = X[0] * m[0] + X[1] * m[1] + X[2] * m[2] + X[3] * m[3]
            my = Y[0] * m[0] + Y[1] * m[1] + Y[2] * m[2] + Y[3] * m[3]
            self.left = (mx / fl, my / fl)
            w = fl
            sx = mx
            sy = my + half_d * fl
        else:
            self.left = None
        if fr >= thr and fr > 0.0:
            mx = X[4] * m[4] + X[5] * m[5] + X[6] * m[6] + X[7] * m[7]
            my = Y[4] * m[4] + Y[5] * m[5] + Y[6] * m[6] + Y[7] * m[7]
            self.right = (mx / fr, my / fr)
            w += fr
            sx += mx
            sy += my - half_d * fr
        else:
            self.right = None
        if w <= 0.0:
            self.valid = False
            self._w = 0.0
            return False
        self.x = sx / w
        self.y = sy / w
        self.valid = True
        self._half_d = half_d
        self._w = w
        return True

    def covariance(self, variances: Sequence[float], floor: float = 0.0) -> np.ndarray:
        """First-order covariance of the last valid CoP from the readings' ``variances``.

        Written into and returned as ``self.R`` (2x2); ``floor`` is added to the diagonal.
        """
        w = self._w
        rxx = rxy = ryy = 0.0
        if w > 0.0:
            cx, cy, half_d = self.x, self.y, self._half_d
            for used, start, shift in ((self.left, 0, half_d), (self.right, 4, -half_d)):
                if used is None:
                    continue
                for i in range(start, start + 4):
                    dx = FSR_X[i] - cx
                    dy = FSR_Y[i] + shift - cy
                    v = variances[i]
                    rxx += v * dx * dx
                    rxy += v * dx * dy
                    ryy += v * dy * dy
            inv_w2 = 1.0 / (w * w)
            rxx *= inv_w2
            rxy *= inv_w2
            ryy *= inv_w2
        R = self.R
        R[0, 0] = rxx + floor
        R[0, 1] = R[1, 0] = rxy
        R[1, 1] = ryy + floor
        return R


def robot_cop(
    forces: Sequence[float],
    feet_distance: float,
    load_threshold: float = DEFAULT_LOAD_THRESHOLD,
) -> CopResult:
    """Eqs. 2-5 for one set of 8 forces (spec order ``harness.robot.nao.FSRS``); NaN-free.

    When both feet are unloaded ``valid`` is false and x, y are 0 (nothing to hold here).
    """
    est = CopEstimator(load_threshold)
    valid = est.compute([float(f) for f in forces], float(feet_distance))
    return CopResult(est.x, est.y, est.load_left, est.load_right, est.left, est.right, valid)

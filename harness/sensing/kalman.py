"""Kalman filter of the state S = [cop_x, cop_y, q_ap, qd_ap, q_ar, qd_ar] (filterpy).

Four constant-velocity (white-noise acceleration) axes, the CoP x and y and the ankle pitch
and roll, in one filterpy ``KalmanFilter`` (8 states, 6 measurements; F, Q and the initial P
block-diagonal, R coupling only the CoP x and y): one call, because at this size filterpy's
per-call overhead, not the matrix size, is the cost. Constant velocity follows the platform's
slow sinusoids without steady-state lag; the CoP rate is a state, the ankle rate is measured.
Q per axis is ``Q_discrete_white_noise``; R of the CoP follows the load each step
(:meth:`harness.sensing.cop.CopEstimator.covariance`), R of the ankles is the encoder
variance halved, with a floor. The filter starts from the first readings; while the CoP is
undefined only the ankles are updated and the CoP block restarts from the next valid reading.
The tuning and its measured effect: docs/decisions.md, "Sensing" (Kalman filter).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, fields

import numpy as np

from harness.common.errors import HarnessError
from harness.common.lazy import deferred_imports

# filterpy's package imports all of SciPy's heavy parts; KalmanFilter needs none of them.
with deferred_imports(
    "filterpy.stats", "scipy.linalg", "scipy.sparse", "scipy.sparse.linalg", "scipy.ndimage"
):
    from filterpy.kalman import KalmanFilter

# Floors of the measurement variances (m^2, rad^2, (rad/s)^2): far below any real noise.
COP_VAR_FLOOR = 1e-12
ANGLE_VAR_FLOOR = 1e-12
RATE_VAR_FLOOR = 1e-10

# State layout: [cop_x, cop_x_dot, cop_y, cop_y_dot, q_ap, qd_ap, q_ar, qd_ar];
# measurement layout: S = [cop_x, cop_y, q_ap, qd_ap, q_ar, qd_ar].
_MEAS_STATE = (0, 2, 4, 5, 6, 7)


def _field(default: float, unit: str, description: str) -> float:
    return field(default=default, metadata={"unit": unit, "description": description})


@dataclass(frozen=True)
class KalmanTuning:
    """Process noise and initial uncertainty of the filter; all finite and > 0.

    With the default noise the defaults follow 90 % of a CoP step in about 6 control steps
    (checked by ``tests/sensing``); the rest of their effect: docs/decisions.md, "Sensing".
    """

    cop_accel_sigma: float = _field(0.3, "m/s2", "CoP white-noise acceleration s.d.")
    ankle_accel_sigma: float = _field(10.0, "rad/s2", "ankle white-noise acceleration s.d.")
    cop_velocity0_sigma: float = _field(0.05, "m/s", "initial CoP velocity s.d.")

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if (
                isinstance(value, bool)
                or not isinstance(value, int | float)
                or not math.isfinite(value)
                or value <= 0.0
            ):
                raise HarnessError(
                    f"Kalman tuning {f.name} = {value!r} is not allowed: "
                    "it must be a finite number > 0"
                )
            object.__setattr__(self, f.name, float(value))


class _Workspace:
    """Preallocated operands of one filterpy predict/update for a measurement of ``m`` rows."""

    def __init__(self, H: np.ndarray, R: np.ndarray) -> None:
        m, n = H.shape
        self.H = H
        self.HT = H.T  # a view, as filterpy's ``H.T``
        self.R = R
        self.Hx = np.zeros((m, 1))
        self.y = np.zeros((m, 1))
        self.PHT = np.zeros((n, m))
        self.S = np.zeros((m, m))
        self.SI = np.zeros((m, m))
        self.K = np.zeros((n, m))
        self.KT = self.K.T
        self.Ky = np.zeros((n, 1))
        self.KH = np.zeros((n, n))
        self.I_KH = np.zeros((n, n))
        self.I_KHT = self.I_KH.T
        self.KR = np.zeros((n, m))


class StateFilter:
    """The filter of S over filterpy's ``KalmanFilter``; :meth:`step` once per control step.

    filterpy holds the model and the estimate (``kf.x``, ``kf.P``); each step runs its predict
    and update equations into arrays allocated once, without its per-call copies, so the
    estimate equals ``kf.predict(); kf.update(z, R, H)`` bit for bit
    (``tests/sensing/test_kalman_inplace.py``) at less cost. Why: docs/decisions.md, "The
    loop's speed (issue 19)".
    """

    def __init__(self, tuning: KalmanTuning, angle_var: float, rate_var: float) -> None:
        self.tuning = tuning
        kf = KalmanFilter(dim_x=8, dim_z=6)
        H = np.zeros((6, 8))
        for row, col in enumerate(_MEAS_STATE):
            H[row, col] = 1.0
        kf.H = H
        self._H = H
        self._H_ankles = H[2:, :].copy()
        self._R_ankles = np.diag(
            [
                max(angle_var, ANGLE_VAR_FLOOR),
                max(rate_var, RATE_VAR_FLOOR),
                max(angle_var, ANGLE_VAR_FLOOR),
                max(rate_var, RATE_VAR_FLOOR),
            ]
        )
        kf.R = np.zeros((6, 6))
        kf.R[2:, 2:] = self._R_ankles
        self._R_cop_block = kf.R[:2, :2]  # a view: this step's CoP covariance goes there
        self.kf = kf
        self._z = np.zeros((6, 1))
        self._z_ankles = self._z[2:]
        self._h = math.nan
        self.started = False
        self._cop_fresh = True
        # The estimate lives in these two arrays for the filter's lifetime (kf.x, kf.P).
        self._x = np.zeros((8, 1))
        self._P = np.zeros((8, 8))
        self._x_new = np.zeros((8, 1))
        self._FP = np.zeros((8, 8))
        self._FPF = np.zeros((8, 8))
        self._A = np.zeros((8, 8))
        self._B = np.zeros((8, 8))
        self._C = np.zeros((8, 8))
        self._I = np.eye(8)
        self._full = _Workspace(H, kf.R)
        self._ankles = _Workspace(self._H_ankles, self._R_ankles)
        self._alpha_sq = float(kf._alpha_sq)

    def _set_step(self, h: float) -> None:
        """F and Q for step h, rebuilt only when h changes."""
        kf = self.kf
        F = np.eye(8)
        for k in (0, 2, 4, 6):
            F[k, k + 1] = h
        q_cop = white_noise_q(h, self.tuning.cop_accel_sigma**2)
        q_ank = white_noise_q(h, self.tuning.ankle_accel_sigma**2)
        Q = np.zeros((8, 8))
        for k, q in ((0, q_cop), (2, q_cop), (4, q_ank), (6, q_ank)):
            Q[k : k + 2, k : k + 2] = q
        kf.F = F
        kf.Q = Q
        self._F, self._FT, self._Q = F, F.T, Q
        self._h = h

    def reset(self) -> None:
        self.started = False
        self._cop_fresh = True

    def _start_cop(self, z: Sequence[float], R_cop: np.ndarray) -> None:
        kf = self.kf
        x, P = kf.x, kf.P
        P[:4, :] = 0.0
        P[:, :4] = 0.0
        v0 = self.tuning.cop_velocity0_sigma**2
        x[0, 0], x[1, 0], x[2, 0], x[3, 0] = z[0], 0.0, z[1], 0.0
        P[0, 0], P[0, 2], P[2, 0], P[2, 2] = R_cop[0, 0], R_cop[0, 1], R_cop[1, 0], R_cop[1, 1]
        P[1, 1] = P[3, 3] = v0
        self._cop_fresh = False

    def _start(self, z: Sequence[float], cop_valid: bool, R_cop: np.ndarray) -> None:
        kf = self.kf
        x, P = self._x, self._P
        x.fill(0.0)
        P.fill(0.0)
        ra = self._R_ankles
        for k, (col, var) in enumerate(zip((4, 5, 6, 7), np.diag(ra), strict=True)):
            x[col, 0] = z[2 + k]
            P[col, col] = var
        kf.x = x
        kf.P = P
        self.started = True
        self._cop_fresh = True
        if cop_valid:
            self._start_cop(z, R_cop)

    def _predict(self) -> None:
        """``KalmanFilter.predict()``: x = F x; P = alpha^2 F P F' + Q (in place)."""
        x, P, F = self._x, self._P, self._F
        dot = np.dot
        dot(F, x, out=self._x_new)
        x[...] = self._x_new
        dot(F, P, out=self._FP)
        dot(self._FP, self._FT, out=self._FPF)
        np.multiply(self._alpha_sq, self._FPF, out=self._FPF)
        np.add(self._FPF, self._Q, out=P)

    def _update(self, z: np.ndarray, w: _Workspace) -> None:
        """``KalmanFilter.update(z, R=w.R, H=w.H)``, in place."""
        x, P = self._x, self._P
        dot = np.dot
        H, R = w.H, w.R
        dot(H, x, out=w.Hx)
        np.subtract(z, w.Hx, out=w.y)  # y = z - H x
        dot(P, w.HT, out=w.PHT)  # PHT = P H'
        dot(H, w.PHT, out=w.S)  # S = H PHT + R
        np.add(w.S, R, out=w.S)
        w.SI[...] = _inv(w.S)  # SI = inv(S), filterpy's default ``inv``
        dot(w.PHT, w.SI, out=w.K)  # K = PHT SI
        dot(w.K, w.y, out=w.Ky)  # x = x + K y
        np.add(x, w.Ky, out=x)
        dot(w.K, H, out=w.KH)  # I_KH = I - K H
        np.subtract(self._I, w.KH, out=w.I_KH)
        dot(w.I_KH, P, out=self._A)  # P = (I_KH P) I_KH' + (K R) K'
        dot(self._A, w.I_KHT, out=self._B)
        dot(w.K, R, out=w.KR)
        dot(w.KR, w.KT, out=self._C)
        np.add(self._B, self._C, out=P)

    def step(self, h: float, z: Sequence[float], cop_valid: bool, R_cop: np.ndarray) -> list[float]:
        """Filter one measurement ``z`` (6 values, S order) taken ``h`` after the previous one.

        ``R_cop`` (2x2) is the CoP measurement covariance of this step; ``cop_valid`` false
        means ``z[0:2]`` is not a measurement. Returns the estimate of S.
        """
        if not self.started:
            self._start(z, cop_valid, R_cop)
            return self.estimate()
        if h != self._h:
            self._set_step(h)
        self._predict()
        zc = self._z
        zc[:, 0] = z
        if cop_valid and not self._cop_fresh:
            self._R_cop_block[...] = R_cop
            self._update(zc, self._full)
        else:
            if cop_valid:
                # first valid CoP after a gap (or at the start): restart the CoP block there
                self._start_cop(z, R_cop)
            else:
                self._cop_fresh = True
            self._update(self._z_ankles, self._ankles)
        return self.estimate()

    def estimate(self) -> list[float]:
        """The current estimate of S: [cop_x, cop_y, q_ap, qd_ap, q_ar, qd_ar]."""
        x = self._x[:, 0].tolist()
        return [x[0], x[2], x[4], x[5], x[6], x[7]]


def white_noise_q(dt: float, var: float) -> np.ndarray:
    """filterpy's ``Q_discrete_white_noise(2, dt, var)``, the same arithmetic, without SciPy.

    filterpy builds the 2x2 matrix and passes it through ``scipy.linalg.block_diag`` (a copy
    for one block), whose import cost more than a second of start-up for one copy
    (``tests/sensing/test_kalman_inplace.py`` checks the two agree bit for bit).
    """
    return np.array([[0.25 * dt**4, 0.5 * dt**3], [0.5 * dt**3, dt**2]], dtype=float) * var


def _inv(S: np.ndarray) -> np.ndarray:
    """``numpy.linalg.inv`` (filterpy's ``KalmanFilter.inv``) without its per-call checks.

    The gufunc behind ``numpy.linalg.inv`` where this NumPy has it (the same LAPACK call, so
    the same result); S is symmetric positive definite here (R has a floor), so the
    singular-matrix error the wrapper would raise cannot happen.
    """
    return _INV(S, signature="d->d") if _INV is not None else np.linalg.inv(S)


try:  # pragma: no branch - present in every NumPy this project supports
    from numpy.linalg import _umath_linalg

    _INV: Callable[..., np.ndarray] | None = _umath_linalg.inv
except (ImportError, AttributeError):  # pragma: no cover
    _INV = None

"""The sensors component (kind ``sensors``, ``fmu_specs/sensors.xml``): plant -> controller.

Each step it reads the plant's true FSR forces, ankle angles and rates and the feet distance,
and produces what the robot would measure and what the controller uses:

1. noisy readings (:mod:`harness.sensing.noise`): FSRs with multiplicative and additive Gaussian
   noise, optional per-sensor offset and dropout (a dropped reading reads 0); encoder angle
   and rate noise; seeded, so that one seed gives one stream of readings;
2. the CoP per foot and for the robot from the noisy readings, Eqs. 2-5 of the paper, in the
   platform frame (:mod:`harness.sensing.cop`); undefined when both feet are unloaded: the last
   valid value is held and ``cop_valid`` is false;
3. the raw state S = [cop_x, cop_y, q_ap, qd_ap, q_ar, qd_ar] and its Kalman estimate
   (:mod:`harness.sensing.kalman`).

Ankle pitch and roll in S are the means of the left and right ankles: both legs act alike,
and NAO's left and right ankle axes point the same way (URDF: pitch about +y, roll about
+x), so the mean is their common motion, with half the encoder noise variance.

Direct feedthrough: the outputs after ``do_step(t, h)`` are the readings (and the filter's
estimate, which includes them) of the inputs set for that step, without a delay.

Parameters (extra ports, beyond the spec): ``seed`` and every field of
:class:`~harness.sensing.noise.SensorNoise`, :class:`~harness.sensing.kalman.KalmanTuning` and
``load_threshold``. They are read and validated at ``exit_initialization`` (and by
``reset``), so a master can set them by name; the constructor's arguments are their start
values. ``reset`` brings them back to those start values (FMI reset) and restarts the random
stream from ``seed``.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Mapping
from dataclasses import fields
from typing import ClassVar, TypeVar

import numpy as np

from harness.common.errors import HarnessError
from harness.cosim.component import Component, ComponentError, Port, PortInfo, Status
from harness.cosim.spec import ports_from_spec
from harness.robot.nao import FSRS
from harness.sensing.cop import DEFAULT_LOAD_THRESHOLD, CopEstimator
from harness.sensing.kalman import COP_VAR_FLOOR, KalmanTuning, StateFilter
from harness.sensing.noise import N_ENCODER, N_FSR, NoiseModel, SensorNoise

ENCODER_INPUTS: tuple[str, ...] = (
    "q_LAnklePitch",
    "q_LAnkleRoll",
    "q_RAnklePitch",
    "q_RAnkleRoll",
    "qd_LAnklePitch",
    "qd_LAnkleRoll",
    "qd_RAnklePitch",
    "qd_RAnkleRoll",
)
INPUTS: tuple[str, ...] = (*(f"fsr_{n}" for n in FSRS), *ENCODER_INPUTS, "feet_distance")
RAW_OUTPUTS: tuple[str, ...] = (
    "cop_x_raw",
    "cop_y_raw",
    "q_ap_raw",
    "qd_ap_raw",
    "q_ar_raw",
    "qd_ar_raw",
)
FILTERED_OUTPUTS: tuple[str, ...] = ("cop_x", "cop_y", "q_ap", "qd_ap", "q_ar", "qd_ar")
FSR_OUTPUTS: tuple[str, ...] = tuple(f"fsr_{n}_meas" for n in FSRS)

T = TypeVar("T", SensorNoise, KalmanTuning)


def _parameter_ports(
    noise: SensorNoise, tuning: KalmanTuning, load_threshold: float, seed: int
) -> list[PortInfo]:
    ports = [Port("seed", "parameter", type="Integer", start=seed, description="noise seed")]
    for config in (noise, tuning):
        for f in fields(config):
            ports.append(
                Port(
                    f.name,
                    "parameter",
                    start=getattr(config, f.name),
                    unit=f.metadata["unit"],
                    description=f.metadata["description"],
                )
            )
    ports.append(
        Port(
            "load_threshold",
            "parameter",
            start=load_threshold,
            unit="N",
            description="foot load below which its CoP is undefined",
        )
    )
    return ports


class SensorsComponent(Component):
    """Noisy FSRs and encoders, CoP (Eqs. 2-5) and Kalman-filtered state S.

    ``noise`` defaults to :class:`SensorNoise` (its documented defaults), ``tuning`` to
    :class:`KalmanTuning`; either may also be a mapping of field names to values (as a
    system file's ``options`` table gives it), missing fields keeping their defaults.
    ``load_threshold`` (N) is the foot load below which that foot's CoP is undefined;
    ``seed`` seeds the noise.
    """

    kind: ClassVar[str] = "sensors"
    direct_feedthrough: ClassVar[bool] = True
    description: ClassVar[str] = "noisy FSRs and encoders, CoP (paper Eqs. 2-5), Kalman filter"

    def __init__(
        self,
        name: str = "sensors",
        noise: SensorNoise | Mapping[str, float] | None = None,
        tuning: KalmanTuning | Mapping[str, float] | None = None,
        load_threshold: float = DEFAULT_LOAD_THRESHOLD,
        seed: int = 0,
    ) -> None:
        noise = _config(SensorNoise, noise)
        tuning = _config(KalmanTuning, tuning)
        _check_threshold(load_threshold)
        _check_seed(seed)
        ports = ports_from_spec("sensors") + _parameter_ports(noise, tuning, load_threshold, seed)
        super().__init__(name, ports)
        vr = self.vr
        self._get_inputs = operator.itemgetter(*(vr[n] for n in INPUTS))
        self._raw_vrs = tuple(vr[n] for n in RAW_OUTPUTS)
        self._filtered_vrs = tuple(vr[n] for n in FILTERED_OUTPUTS)
        self._fsr_out_vrs = tuple(vr[n] for n in FSR_OUTPUTS)
        self._load_vrs = (vr["load_left"], vr["load_right"])
        self._valid_vr = vr["cop_valid"]
        # the output groups as slices of the value list (the spec lists each group in order)
        self._fsr_out_slice = _slice(self._fsr_out_vrs)
        self._raw_slice = _slice(self._raw_vrs)
        self._filtered_slice = _slice(self._filtered_vrs)
        # Work arrays of the per-step path, allocated once.
        self._fsr_true = np.zeros(N_FSR)
        self._enc_true = np.zeros(N_ENCODER)
        self._fsr_meas = np.zeros(N_FSR)
        self._enc_meas = np.zeros(N_ENCODER)
        self._fsr_var = np.zeros(N_FSR)
        self._configure()

    # ---- configuration -------------------------------------------------------------------
    def _configure(self) -> None:
        """(Re)build noise, CoP and filter from the parameter ports; restart the stream."""
        get = self.get_value
        self.noise = SensorNoise(**{f.name: get(f.name) for f in fields(SensorNoise)})
        self.tuning = KalmanTuning(**{f.name: get(f.name) for f in fields(KalmanTuning)})
        self.load_threshold = _check_threshold(get("load_threshold"))
        self.seed = _check_seed(get("seed"))
        self._noise = NoiseModel(self.noise, self.seed)
        self._cop = CopEstimator(self.load_threshold)
        # The mean of two independent encoders has half the variance of one.
        self._filter = StateFilter(
            self.tuning, 0.5 * self.noise.q_sigma**2, 0.5 * self.noise.qd_sigma**2
        )

    @property
    def foot_cops(self) -> tuple[tuple[float, float] | None, tuple[float, float] | None]:
        """Last step's CoP of the left and right foot in its ankle frame (None: unloaded)."""
        return self._cop.left, self._cop.right

    # ---- life cycle ----------------------------------------------------------------------
    def exit_initialization(self) -> None:
        self._configure()
        # Initial outputs from the initial inputs, when the master has set them (the feet
        # carry load); otherwise the filter starts from the first step's readings.
        inputs = self._get_inputs(self.values)
        if sum(inputs[:N_FSR]) >= max(self.load_threshold, 1e-9):
            self._sense(0.0)

    def reset(self) -> None:
        super().reset()
        self._configure()

    def do_step(self, t: float, h: float) -> Status:
        self._sense(h)
        self.time = t + h
        return Status.OK

    # ---- the per-step path ---------------------------------------------------------------
    def _sense(self, h: float) -> None:
        v = self.values
        inputs = self._get_inputs(v)
        if not math.isfinite(sum(inputs)):
            bad = [n for n, x in zip(INPUTS, inputs, strict=True) if not math.isfinite(x)]
            raise ComponentError(f"sensors {self.name!r}: non-finite input {', '.join(bad)}")
        self._fsr_true[:] = inputs[:N_FSR]
        self._enc_true[:] = inputs[N_FSR : N_FSR + N_ENCODER]
        feet_distance = inputs[N_FSR + N_ENCODER]
        self._noise.measure(self._fsr_true, self._enc_true, self._fsr_meas, self._enc_meas)
        m = self._fsr_meas.tolist()
        e = self._enc_meas.tolist()
        cop = self._cop
        valid = cop.compute(m, feet_distance)
        if valid:
            variances = self._noise.reading_variances(m)
            R_cop = cop.covariance(variances, COP_VAR_FLOOR)
        else:
            R_cop = cop.R  # unused: the CoP rows are not updated
        # Encoder order: q LAP, LAR, RAP, RAR, then qd likewise.
        raw = [
            cop.x,
            cop.y,
            0.5 * (e[0] + e[2]),
            0.5 * (e[4] + e[6]),
            0.5 * (e[1] + e[3]),
            0.5 * (e[5] + e[7]),
        ]
        est = self._filter.step(h, raw, valid, R_cop)
        v[self._fsr_out_slice] = m
        v[self._load_vrs[0]] = cop.load_left
        v[self._load_vrs[1]] = cop.load_right
        v[self._valid_vr] = valid
        # While the CoP is undefined its raw and filtered outputs keep their last values.
        if valid:
            v[self._raw_slice] = raw
            v[self._filtered_slice] = est
        else:
            raw_vrs, filtered_vrs = self._raw_vrs, self._filtered_vrs
            for k in range(2, 6):
                v[raw_vrs[k]] = raw[k]
                v[filtered_vrs[k]] = est[k]


def _slice(vrs: tuple[int, ...]) -> slice:
    if list(vrs) != list(range(vrs[0], vrs[0] + len(vrs))):
        raise ValueError(f"sensors output group {vrs!r} is not contiguous")
    return slice(vrs[0], vrs[0] + len(vrs))


def _config(cls: type[T], value: T | Mapping[str, float] | None) -> T:
    if value is None:
        return cls()
    if isinstance(value, cls):
        return value
    if isinstance(value, Mapping):
        known = [f.name for f in fields(cls)]
        unknown = [k for k in value if k not in known]
        if unknown:
            raise HarnessError(
                f"sensors {cls.__name__} has no field {unknown[0]!r}; fields: {', '.join(known)}"
            )
        return cls(**value)
    raise HarnessError(
        f"sensors {cls.__name__.lower()} = {value!r} is not allowed: give a {cls.__name__} "
        "or a table of its fields"
    )


def _check_threshold(value: float) -> float:
    ok = isinstance(value, int | float) and not isinstance(value, bool)
    if not (ok and math.isfinite(value) and value >= 0):
        raise HarnessError(
            f"sensors load_threshold = {value!r} is not allowed: it must be a finite number >= 0 N"
        )
    return float(value)


def _check_seed(value: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 0:
        raise HarnessError(f"sensors seed = {value!r} is not allowed: it must be an integer >= 0")
    return int(value)

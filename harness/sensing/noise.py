"""Noise model of NAO's foot force sensors (FSRs) and ankle joint encoders.

One reading of FSR ``i`` with true force ``F_i`` (N)::

    m_i = max(0, F_i * (1 + sigma_mult * e_i) + sigma_add * a_i + b_i)   (kept with prob. 1 - p)
    m_i = 0                                                              (dropped, prob. p)

with ``e_i, a_i ~ N(0, 1)`` fresh every step and ``b_i = fsr_bias + fsr_bias_sigma * c_i``,
``c_i ~ N(0, 1)`` drawn once per episode (each sensor has its own offset, constant over the
episode, as an uncalibrated FSR does). The clip at 0 is physical: a force-sensing resistor
measures compression only; it also keeps every foot CoP inside its sensors' hull. A dropped
reading reads 0, what an FSR that lost contact reads (holding the last value would hide the
fault).

Encoders: ``q_meas = q + q_sigma * n``, ``qd_meas = qd + qd_sigma * n'`` with independent
``n, n' ~ N(0, 1)``.

Every step draws the same number of variates (24 normals, 8 uniforms) whatever the
configuration, so that two configurations run with one seed see the same random numbers
(common random numbers): a sweep over one noise parameter changes only that parameter's effect.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

from harness.common.errors import HarnessError

# One step of NAO's 12-bit magnetic rotary encoders (2 pi / 4096 rad = 0.088 deg).
ENCODER_STEP = 2.0 * math.pi / 4096.0
# The control step of the study (s); NAO's DCM also runs at 10 ms.
CONTROL_STEP = 0.01

N_FSR = 8
N_ENCODER = 8  # 4 angles then 4 rates, in the order of the spec's inputs


def _field(default: float, unit: str, description: str, kind: str) -> float:
    return field(default=default, metadata={"unit": unit, "description": description, "kind": kind})


@dataclass(frozen=True)
class SensorNoise:
    """Noise of the 8 FSR readings and of the ankle encoders; validated on construction.

    Defaults: 5 % multiplicative and 0.2 N additive FSR noise (estimates, not NAO
    measurements), no bias or dropout (a calibrated, healthy robot), one encoder step
    (2 pi / 4096 rad) on the angles and ``sqrt(2) q_sigma / 0.01 s`` on the rates (NAO
    differences its encoders over the 10 ms step). Where the figures come from:
    docs/decisions.md, "Sensing" (Noise model).
    """

    fsr_sigma_add: float = _field(0.2, "N", "FSR additive noise standard deviation", "sigma")
    fsr_sigma_mult: float = _field(
        0.05, "", "FSR multiplicative noise standard deviation (fraction of force)", "sigma"
    )
    fsr_bias: float = _field(0.0, "N", "FSR offset added to every reading", "finite")
    fsr_bias_sigma: float = _field(
        0.0, "N", "spread of the per-sensor offset, drawn once per episode", "sigma"
    )
    fsr_dropout: float = _field(0.0, "", "probability that an FSR reading reads 0", "probability")
    q_sigma: float = _field(ENCODER_STEP, "rad", "encoder angle noise standard deviation", "sigma")
    qd_sigma: float = _field(
        math.sqrt(2.0) * ENCODER_STEP / CONTROL_STEP,
        "rad/s",
        "joint rate noise standard deviation",
        "sigma",
    )

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            allowed = {
                "sigma": "a standard deviation must be a finite number >= 0",
                "finite": "it must be a finite number",
                "probability": "a probability must be a finite number in [0, 1]",
            }[f.metadata["kind"]]
            unit = f" {f.metadata['unit']}" if f.metadata["unit"] else ""
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise HarnessError(f"sensor noise {f.name} = {value!r} is not allowed: {allowed}")
            ok = math.isfinite(value)
            if ok and f.metadata["kind"] == "sigma":
                ok = value >= 0.0
            elif ok and f.metadata["kind"] == "probability":
                ok = 0.0 <= value <= 1.0
            if not ok:
                raise HarnessError(
                    f"sensor noise {f.name} = {value!r}{unit} is not allowed: {allowed}"
                )
            object.__setattr__(self, f.name, float(value))

    @classmethod
    def none(cls) -> SensorNoise:
        """Perfect sensors: every reading equals the true value."""
        return cls(**{f.name: 0.0 for f in fields(cls)})


class NoiseModel:
    """Applies :class:`SensorNoise` with a seeded :class:`numpy.random.Generator`.

    :meth:`reseed` restarts the stream, so the same seed gives the same readings.
    """

    def __init__(self, noise: SensorNoise, seed: int = 0) -> None:
        self.noise = noise
        self._normals = np.empty(2 * N_FSR + N_ENCODER)
        # Views made once: the generator refills the same buffer every step.
        self._e_mult = self._normals[:N_FSR]
        self._e_add = self._normals[N_FSR : 2 * N_FSR]
        self._e_enc = self._normals[2 * N_FSR :]
        self._uniforms = np.empty(N_FSR)
        self._dropped = np.empty(N_FSR, dtype=bool)
        # Standard deviation of each normal variate, so that one multiply scales them all.
        self._scale = np.array(
            [noise.fsr_sigma_mult] * N_FSR
            + [noise.fsr_sigma_add] * N_FSR
            + [noise.q_sigma] * 4
            + [noise.qd_sigma] * 4
        )
        self.bias = np.zeros(N_FSR)
        self.reseed(seed)

    def reseed(self, seed: int) -> None:
        """Restart the random stream from ``seed`` and draw this episode's sensor offsets."""
        self.rng = np.random.default_rng(seed)
        # Drawn even when the spread is 0, so that the step stream is the same either way.
        self.bias[:] = self.rng.standard_normal(N_FSR)
        self.bias *= self.noise.fsr_bias_sigma
        self.bias += self.noise.fsr_bias
        self._has_bias = bool(np.any(self.bias != 0.0))

    def measure(
        self, fsr: np.ndarray, encoders: np.ndarray, fsr_out: np.ndarray, enc_out: np.ndarray
    ) -> None:
        """Noisy readings of the true ``fsr`` (8 forces) and ``encoders`` (4 q, 4 qd), in place."""
        noise = self.noise
        rng = self.rng
        rng.standard_normal(out=self._normals)
        rng.random(out=self._uniforms)
        self._normals *= self._scale
        # FSR: F (1 + sm e) + sa a + b, then clip and drop; all in place (no allocation).
        # (Adding a zero bias and dropping with probability 0 change nothing and are skipped;
        # the uniforms are drawn all the same, so that the stream does not depend on it.)
        np.multiply(self._e_mult, fsr, out=fsr_out)
        fsr_out += fsr
        fsr_out += self._e_add
        if self._has_bias:
            fsr_out += self.bias
        np.maximum(fsr_out, 0.0, out=fsr_out)
        if noise.fsr_dropout > 0.0:
            np.less(self._uniforms, noise.fsr_dropout, out=self._dropped)
            np.copyto(fsr_out, 0.0, where=self._dropped)
        np.add(self._e_enc, encoders, out=enc_out)

    def reading_variance(self, readings: np.ndarray, out: np.ndarray) -> np.ndarray:
        """First-order variance of each FSR reading around its true force, from the reading.

        ``(sigma_mult^2 + p) m^2 + sigma_add^2``: the multiplicative part scales with the force
        (estimated by the reading itself), a dropout of probability p adds about p F^2. The
        per-episode offsets are not white noise and are left out (a filter cannot average them).
        """
        noise = self.noise
        np.multiply(readings, readings, out=out)
        out *= noise.fsr_sigma_mult**2 + noise.fsr_dropout
        out += noise.fsr_sigma_add**2
        return out

    def reading_variances(self, readings: list[float]) -> list[float]:
        """:meth:`reading_variance` of a list of readings, as a list (the same arithmetic:
        eight Python multiplications cost less than three NumPy calls and a conversion)."""
        noise = self.noise
        c = noise.fsr_sigma_mult**2 + noise.fsr_dropout
        a = noise.fsr_sigma_add**2
        return [m * m * c + a for m in readings]

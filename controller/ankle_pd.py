"""``ankle-pd``: the classical ankle strategy, through the IK of :mod:`controller.ik`.

Per axis (pitch acts on the fore-aft CoP error e_x, roll on the lateral error e_y; both
legs alike), with e = CoP − CoP_desired from the filtered state::

    ē[k+1] = ē[k] + h/(T + h) · (e[k] − ē[k])              low-pass of the CoP error
    v[k+1] = v[k] + h · k_ii · s · ē                       second integral (ramp tracking)
    u[k+1] = u[k] + h · (k_i · s · ē + v)                  integral: the lean the tilt needs
    o*     = u + k_p · s · ē − k_d · q̇_ankle               CoP and ankle-rate feedback
    o      = o* moved by at most r_max · h from the last o, within OFFSET_LIMITS

and the targets are ``ik_targets(o_p, o_r)``; the action reported is the change of o per
step, as for the discrete-action controllers.

Signs s (not gains: they follow from the geometry). A platform pitch θ > 0 (rotation about
+y: front edge down) moves the CoP forward by about z_COM·tan θ; an ankle pitch offset
o_p > 0 leans the legs backward and moves the COM back by about 0.16 m per rad, so
s_pitch = +1. A platform roll > 0 (left side up) moves the CoP to the right (−y); o_r > 0
leans the legs to the left, so s_roll = −1.

Why an integral and not a high proportional gain. The CoP answers an ankle step first the
"wrong" way (the ankle torque that accelerates the body pushes the CoP ahead of where the
COM goes: the LIPM's zero at √(g/z) ≈ 6 rad/s in the right half-plane), then settles where
the COM went. Proportional feedback on the CoP through that zero is positive feedback at
high frequency, and any jitter of the target (a noisy rate term) turns into large CoP
excursions through the ankle's acceleration. The integral sets the lean the tilt needs and
is smooth; the low-pass T keeps the loop stable (in the rigid-body model the loop is stable
for c·k_i < ω_z²·T, c = 0.16 m/rad the COM shift per rad of offset). The second integral
removes the lag of a plain integral behind the ramp of a slow platform (the pitch error at
20° and 0.0333 Hz falls from 7 to 4 mm).

Gains (:class:`AnklePDGains`, also parameter ports, so that a system file or an FMU host
can change them) were tuned on the plant by grid search on tuning seeds apart from the
tests'; the search, the loop's measured stability edge and the results are in
``docs/decisions.md``. Above about 0.15 Hz the loop (crossover about 2 rad/s, set by the
zero) cannot follow the platform.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields
from typing import Any

import numpy as np

from controller.base import Controller
from controller.discrete import ik_family
from controller.ik import IK_PORT, AnkleOffset, IKFamily, ik_targets, offset_limits
from harness.cosim.component import Port, PortInfo
from harness.cosim.spec import ports_from_spec

# Sign of the offset change that moves the CoP back, per axis (pitch, roll): see above.
SIGNS = np.array([1.0, -1.0])


def _gain(default: float, unit: str, description: str, **bounds: Any) -> Any:
    """A gain field; ``bounds`` are its port's ``min`` / ``min_exclusive`` (what it accepts)."""
    return field(default=default, metadata={"unit": unit, "description": description, **bounds})


@dataclass(frozen=True)
class AnklePDGains:
    """Gains per axis (pitch, roll) and the shaping of the command; see the module text."""

    ki_pitch: float = _gain(12.0, "rad/(m.s)", "integral gain on the fore-aft CoP error")
    ki_roll: float = _gain(12.0, "rad/(m.s)", "integral gain on the lateral CoP error")
    kii_pitch: float = _gain(4.0, "rad/(m.s2)", "second-integral gain, fore-aft")
    kii_roll: float = _gain(4.0, "rad/(m.s2)", "second-integral gain, lateral")
    kp_pitch: float = _gain(0.0, "rad/m", "proportional gain on the fore-aft CoP error")
    kp_roll: float = _gain(0.0, "rad/m", "proportional gain on the lateral CoP error")
    kd_pitch: float = _gain(0.0, "s", "gain on the filtered ankle pitch rate")
    kd_roll: float = _gain(0.0, "s", "gain on the filtered ankle roll rate")
    error_time_constant: float = _gain(
        0.25, "s", "time constant T of the CoP error low-pass", min=0.0
    )
    # well below the servos' 4.16 rad/s, so that the hip and ankle of an axis move together
    rate_limit: float = _gain(
        1.0, "rad/s", "largest rate of change of the ankle offset", min=0.0, min_exclusive=True
    )


DEFAULT_GAINS = AnklePDGains()


def lowpass_error(e_bar: np.ndarray, error: np.ndarray, h: float, tau: float) -> np.ndarray:
    """One step of h s of the first-order CoP error low-pass ē (time constant tau):
    ē + h/(tau + h)·(e − ē). The one recursion of ankle-pd, the HGP's ``cop`` state
    (:mod:`gp.state`) and its data collection, so that all three see the same ē."""
    return e_bar + h / (tau + h) * (error - e_bar)


def gain_ports() -> list[PortInfo]:
    """One parameter port per gain: a system file or an FMU host can retune the controller."""
    return [
        Port(
            f.name,
            "parameter",
            start=getattr(DEFAULT_GAINS, f.name),
            unit=f.metadata["unit"],
            description=f"ankle-pd: {f.metadata['description']}",
            min=f.metadata.get("min"),
            min_exclusive=f.metadata.get("min_exclusive", False),
        )
        for f in fields(AnklePDGains)
    ]


class AnklePDLaw:
    """The law of the module text on its own: CoP error in, continuous ankle offset out.

    Shared by ``ankle-pd`` (which applies the offset every servo step) and
    ``ankle-pd-discrete`` (which follows it with the discrete actions).
    """

    def __init__(self, gains: AnklePDGains, family: int = IKFamily.PARALLEL) -> None:
        for name, value in asdict(gains).items():
            if not math.isfinite(value):
                raise ValueError(f"ankle-pd parameter {name} = {value!r} is not finite")
        if gains.error_time_constant < 0.0 or gains.rate_limit <= 0.0:
            raise ValueError(
                f"ankle-pd parameters error_time_constant = {gains.error_time_constant!r} s "
                f"and rate_limit = {gains.rate_limit!r} rad/s must be >= 0 and > 0"
            )
        self._ki = np.array([gains.ki_pitch, gains.ki_roll])
        self._kii = np.array([gains.kii_pitch, gains.kii_roll])
        self._kp = np.array([gains.kp_pitch, gains.kp_roll])
        self._kd = np.array([gains.kd_pitch, gains.kd_roll])
        self._tau = gains.error_time_constant
        self._rate = gains.rate_limit
        self.error = np.zeros(2)  # ē, low-passed CoP error (m)
        self.v = np.zeros(2)  # second integral (rad/s)
        self.u = np.zeros(2)  # integral (rad)
        self.limits = offset_limits(family)
        self.offset = AnkleOffset(family)  # o, the commanded ankle offset (rad)

    def update(
        self, state: np.ndarray, cop_valid: bool, cop_desired: tuple[float, float], h: float
    ) -> np.ndarray:
        """Advance one step of ``h`` s; returns the offset o (rad, pitch and roll)."""
        lo, hi = self.limits[:, 0], self.limits[:, 1]
        if cop_valid:
            # Without a valid CoP (both feet unloaded) the memory is held, not fed a stale
            # value.
            e = np.array([state[0] - cop_desired[0], state[1] - cop_desired[1]])
            self.error = lowpass_error(self.error, e, h, self._tau)
            push = SIGNS * self.error
            # Anti-windup: an axis whose integral sits at a joint limit and is pushed further
            # out stops integrating, and its second integral may only pull back.
            at_hi = (self.u >= hi) & (push > 0)
            at_lo = (self.u <= lo) & (push < 0)
            self.v = np.where(
                at_hi, np.minimum(self.v, 0.0), np.where(at_lo, np.maximum(self.v, 0.0), self.v)
            )
            self.v += np.where(at_hi | at_lo, 0.0, h * self._kii * push)
            self.u = np.clip(self.u + h * (self._ki * push + self.v), lo, hi)
        rates = np.array([state[3], state[5]])
        wanted = self.u + self._kp * SIGNS * self.error - self._kd * rates
        step = self._rate * h
        change = np.clip(wanted - self.offset.value, -step, step)
        # the offset brakes before a limit instead of stopping there in one step
        return self.offset.advance(change, h)


class AnklePDController(Controller):
    description = "classical ankle strategy: integral feedback of the CoP error through the IK"
    ports = (*ports_from_spec("controller"), IK_PORT, *gain_ports())

    def gains(self) -> AnklePDGains:
        """The gains of this trial, read from the parameter ports."""
        values = {name: float(self.get_value(name)) for name in asdict(DEFAULT_GAINS)}
        return AnklePDGains(**values)

    def on_start(self) -> None:
        self.family = ik_family(int(self.get_value("ik")))
        self.law = AnklePDLaw(self.gains(), self.family)
        self._last = np.zeros(2)

    def control(self, t: float, state: np.ndarray) -> Mapping[str, float]:
        offset = self.law.update(state, self.cop_valid, self.cop_desired, self.step)
        change = offset - self._last
        self._last = offset.copy()
        self.set_action(change[0], change[1])
        return ik_targets(offset[0], offset[1], self.family)

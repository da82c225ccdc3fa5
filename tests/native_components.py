"""Small native components with analytic behaviour, for the master's tests."""

from __future__ import annotations

from harness.cosim.component import Component, Port, Status


class Lag(Component):
    """Discrete first-order lag: y[n+1] = y[n] + a (k u[n] - y[n]); no direct feedthrough."""

    direct_feedthrough = False
    ports = (
        Port("u", "input"),
        Port("y", "output"),
        # read at every step, so an event may change it during the run
        Port("k", "parameter", start=1.0, variability="tunable"),
        Port("a", "parameter", start=0.5),
        Port("y0", "parameter", start=0.0),
    )

    def exit_initialization(self) -> None:
        self.values[1] = self.values[4]

    def do_step(self, t: float, h: float) -> Status:
        v = self.values
        v[1] = v[1] + v[3] * (v[2] * v[0] - v[1])
        return Status.OK


class Gain(Component):
    """y = k u (direct feedthrough)."""

    direct_feedthrough = True
    ports = (
        Port("u", "input"),
        Port("y", "output"),
        Port("k", "parameter", start=1.0, variability="tunable"),
    )

    def do_step(self, t: float, h: float) -> Status:
        self.values[1] = self.values[2] * self.values[0]
        return Status.OK


class Clock(Component):
    """y = t at the end of the step; ``done`` becomes true at t >= t_stop."""

    direct_feedthrough = False
    ports = (
        Port("y", "output"),
        Port("done", "output", type="Boolean", start=False),
        Port("t_stop", "parameter", start=1e9),
    )

    def exit_initialization(self) -> None:
        self.values[0] = self.start_time

    def do_step(self, t: float, h: float) -> Status:
        self.values[0] = t + h
        self.values[1] = t + h >= self.values[2] - 1e-12
        return Status.OK


class Faulty(Component):
    """Raises inside do_step from ``t_fail`` on (a plug-in with a bug)."""

    ports = (Port("y", "output"), Port("t_fail", "parameter", start=0.5))

    def do_step(self, t: float, h: float) -> Status:
        if t >= self.values[1] - 1e-12:
            raise RuntimeError("sensor cable unplugged")
        return Status.OK

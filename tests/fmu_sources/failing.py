"""Test FMU ``failing``: ``do_step`` reports failure from a given time on.

``y`` counts the steps done. A step that starts at or after ``fail_at`` (s) logs
"failing on purpose at t=<t>" with status error and returns False, which pythonfmu 0.7
turns into fmi2Discard with fmi2Terminated = true, i.e. the FMU ends the simulation (a
pythonfmu slave cannot return fmi2Error from doStep; the C FMU ``status.c`` covers that).
"""

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Status


class Failing(Fmi2Slave):
    description = "doStep fails (fmi2Discard) once t >= fail_at"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.y = 0.0
        self.fail_at = 0.005
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output))
        self.register_variable(
            Real("fail_at", causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable)
        )

    def do_step(self, current_time, step_size):
        if current_time >= self.fail_at - 1e-12:
            self.log(f"failing on purpose at t={current_time:g}", Fmi2Status.error)
            return False
        self.y += 1.0
        return True

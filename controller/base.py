"""The controller plug-in API: a component of kind ``controller`` (``fmu_specs/controller.xml``).

A new controller subclasses :class:`Controller` and implements :meth:`Controller.control`::

    class Lean(Controller):
        description = "leans the ankles forward a little"

        def control(self, t, state):
            targets = dict(self.standing)
            targets["LAnklePitch"] += 0.05
            targets["RAnklePitch"] += 0.05
            return targets

and registers it in its own package's ``pyproject.toml``; ``harness controllers`` then lists
it and ``harness evaluate --controller lean`` runs it, with no edit to the harness::

    [project.entry-points."nao_harness.controllers"]
    lean = "my_package.lean:Lean"

What a controller may read (everything else about the plant is hidden from it, as on the
robot, whose only balance sensors in the study are the foot FSRs and the joint encoders):

* ``state`` (argument of :meth:`Controller.control`): the filtered state of the step's start,
  S = [X_CoP, Y_CoP, q_Ap, q̇_Ap, q_Ar, q̇_Ar] (inputs ``cop_x, cop_y, q_ap, qd_ap, q_ar,
  qd_ar``), a NumPy array of 6 floats:

  - ``state[0]``, ``state[1]``: the CoP of the whole robot (m) in the platform frame (x
    forward, y left, origin on the platform top below the midpoint of the ankles at the
    standing posture), from the noisy FSR readings through Eqs. 2-5 and a Kalman filter;
  - ``state[2]``, ``state[4]``: ankle pitch and roll (rad), the mean of both legs' encoders
    (both legs act alike), filtered; NAO's joint convention: pitch about +y (positive lifts
    the toes, i.e. with the foot flat it leans the shank backward), roll about +x;
  - ``state[3]``, ``state[5]``: their rates (rad/s), filtered.

* ``t`` (argument): the time (s) at the start of the step; :attr:`Controller.step` is the
  step h (s) of the call (the communication step, 0.01 s in a trial).
* :attr:`Controller.cop_valid` (input ``cop_valid``): False while both feet are unloaded
  (the CoP is then undefined and ``state[0:2]`` hold the last valid value).
* :attr:`Controller.cop_desired` (parameters ``cop_x_desired``, ``cop_y_desired``, m): the
  CoP measured standing on the level platform with no disturbance, the goal of the study.
* :attr:`Controller.seed` (parameter ``seed``): the trial's seed, for a stochastic controller.
* :attr:`Controller.standing`: the standing posture (10 joint angles by name, rad), the
  targets at the start of every trial.

What it returns: the 10 joint targets by joint name (rad), written to the outputs
``target_<joint>``; the plant's position servos follow them within their torque and speed
limits, and clamp them to the joint limits. A controller may map an ankle offset to the
targets with :func:`controller.ik.ik_targets` and report what it changed on the outputs
``action_pitch``, ``action_roll`` with :meth:`Controller.set_action`. A controller that acts
through the paper's 121 discrete actions subclasses
:class:`controller.discrete.DiscreteActionController` instead and only chooses an action
index per decision; the decision interval, the ramp, the offset and the IK are done there.

Life cycle: :meth:`Controller.on_start` runs at the start of every trial, after the
parameters are set (seed a generator there, clear integrators); :meth:`Controller.control`
runs once per step. The same instance serves many trials (``reset`` between them), and a
native controller can be exported to an FMI 2.0 FMU (``harness export-fmu``) unchanged. An
exception raised by ``on_start`` or ``control`` ends that trial with status ``error`` and the
exception's message; the next trial runs normally.

Parameters: a parameter port says what it accepts (``Port(..., min=, max=, allowed=)``), and
every command checks the values it was given against that before it writes anything
(:meth:`~harness.cosim.component.Component.check_parameters`). A controller that refuses
more in ``on_start`` (a relation between parameters, to the step, to a file it loaded)
overrides ``check_parameters(values, step)`` too, calls ``super()`` and raises ``ValueError``
with one line, so that a user meets the refusal before a run instead of as a failed one.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import ClassVar

import numpy as np

from harness.cosim.component import Component, ComponentError, PortInfo, Status
from harness.cosim.spec import ports_from_spec
from harness.robot.nao import JOINTS, STANDING_POSTURE

STATE_INPUTS: tuple[str, ...] = ("cop_x", "cop_y", "q_ap", "qd_ap", "q_ar", "qd_ar")


class Controller(Component):
    """Base class of native controllers: state in, 10 joint targets out."""

    kind: ClassVar[str] = "controller"
    # The targets of step [t, t+h] are computed from the inputs at t: the output depends on
    # the input directly (a controller is a static map of its input plus its own memory).
    direct_feedthrough: ClassVar[bool] = True
    ports: ClassVar[Sequence[PortInfo]] = ports_from_spec("controller")

    def __init__(self, name: str = "controller") -> None:
        super().__init__(name)
        self.standing: dict[str, float] = dict(STANDING_POSTURE)
        self._state_vrs = [self.vr[n] for n in STATE_INPUTS]
        self._target_vrs = [self.vr[f"target_{j}"] for j in JOINTS]
        self._action_vrs = (self.vr["action_pitch"], self.vr["action_roll"])
        self._write_targets(self.standing)
        self._step = 0.01  # the communication step, known for sure once do_step is called
        self._start_error = ""

    def _write_targets(self, targets: Mapping[str, float]) -> None:
        values = self.values
        for j, vr in zip(JOINTS, self._target_vrs, strict=True):
            values[vr] = float(targets[j])

    def set_action(self, pitch: float, roll: float) -> None:
        """Report the action [Δq_Ap, Δq_Ar] (rad) taken this step on the action outputs."""
        self.values[self._action_vrs[0]] = float(pitch)
        self.values[self._action_vrs[1]] = float(roll)

    @property
    def seed(self) -> int:
        return int(self.get_value("seed"))

    @property
    def cop_desired(self) -> tuple[float, float]:
        return float(self.get_value("cop_x_desired")), float(self.get_value("cop_y_desired"))

    @property
    def cop_valid(self) -> bool:
        return bool(self.get_value("cop_valid"))

    @property
    def step(self) -> float:
        """The step h (s) of the current call (the last one's between calls)."""
        return self._step

    def exit_initialization(self) -> None:
        self._start_error = ""
        try:
            self.on_start()
        except Exception as exc:
            # The master initialises every component before the first step and does not
            # expect a failure there; a plug-in's bug is reported by the first do_step
            # instead, so that it ends this trial with a status, not the whole run.
            self._start_error = f"on_start failed: {type(exc).__name__}: {exc}"
        self._write_targets(self.standing)

    def reset(self) -> None:
        super().reset()
        self._start_error = ""
        self._write_targets(self.standing)

    def do_step(self, t: float, h: float) -> Status:
        if self._start_error:
            raise ComponentError(self._start_error)
        self._step = h
        state = np.array(self.get(self._state_vrs), dtype=float)
        try:
            targets = self.control(t, state)
        except ComponentError:
            raise  # a status the controller chose
        except Exception as exc:  # a plug-in's bug: say where it came from
            raise ComponentError(
                f"{type(self).__name__}.control raised {type(exc).__name__}: {exc}"
            ) from exc
        if not isinstance(targets, Mapping):
            raise ComponentError(
                f"{type(self).__name__}.control returned a {type(targets).__name__}; it must "
                "return a mapping of the 10 joint names to targets in rad (e.g. "
                "controller.ik.ik_targets(o_p, o_r) or self.standing)"
            )
        try:
            self._write_targets(targets)
        except KeyError as exc:
            raise ComponentError(
                f"{type(self).__name__}.control returned no target for joint {exc.args[0]!r}; "
                f"it must return one for each of {', '.join(JOINTS)}"
            ) from None
        self.time = t + h
        return Status.OK

    # ---- what a plug-in overrides ---------------------------------------------------------
    def on_start(self) -> None:
        """Called when the trial starts (after parameters such as ``seed`` are set)."""

    def control(self, t: float, state: np.ndarray) -> Mapping[str, float]:
        """Joint targets (rad, by joint name) for the step that starts at ``t``."""
        raise NotImplementedError

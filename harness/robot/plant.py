"""The plant component: NAO legs on the roll-pitch platform (``fmu_specs/plant.xml``).

Build one, drive it through the component protocol::

    plant = PlantComponent()                 # or PlantComponent(fine=True, pivot_z=-0.05)
    plant.instantiate()                      # builds the Exudyn model, settles it standing
    plant.setup_experiment(0.0)
    plant.enter_initialization(); plant.exit_initialization()
    plant.set_value("platform_pitch", 0.01)  # commanded pose at the END of the next step
    plant.do_step(0.0, 0.01)
    plant.get_value("cop_x")

Inputs of ``do_step(t, h)`` are the commanded platform pose and rate at ``t + h`` and the
joint targets for the step. Inside the step the platform follows the cubic Hermite
interpolation between the commanded poses and rates at ``t`` and ``t + h`` (no jump at the
communication points); the servo references move from their previous value towards the
clamped target at no more than the joint's speed limit.

Numerical and model settings are parameter ports (listed in :data:`PARAMETERS`), which the
constructor's keyword arguments preset. The model is built at ``instantiate`` (rebuilt at
``exit_initialization`` only if a parameter changed since) and kept across ``reset``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import fields, replace
from typing import ClassVar, cast

import numpy as np

from harness.common.errors import HarnessError
from harness.cosim.component import Component, Port, PortInfo, Status, Value
from harness.cosim.spec import ports_from_spec
from harness.robot.exudyn_loader import exu
from harness.robot.geometry import PlantGeometry, standing_geometry
from harness.robot.initial import rotated_state, set_state, settle
from harness.robot.model import ModelHandles, PlantSettings, build_model, solver_settings
from harness.robot.nao import FSRS, JOINTS, STANDING_POSTURE
from harness.robot.state import Observation, StateReader
from harness.robot.step_plan import PlatformPose, StepPlan, plan_step, servo_goal, solver_steps
from harness.robot.stepper import SolverFailureError, SolverLoop

# fall_cause values of fmu_specs/plant.xml
NO_FALL, LEFT_FOOT_TIPPED, RIGHT_FOOT_TIPPED, TRUNK_OVER, SOLVER_FAILURE = range(5)

_DEFAULTS = PlantSettings()
# Fall thresholds (documented in docs/model.md). A sole rotated against the platform by more
# than FOOT_TILT_LIMIT has tipped over its edge: that is beyond the largest static point of
# no return of the standing robot (16° about the outer foot edge, level platform), so a foot
# that rocks on an edge and comes back is not a fall. The trunk is over when its axis is more
# than TRUNK_TILT_LIMIT from the vertical.
FOOT_TILT_LIMIT = math.radians(20.0)
TRUNK_TILT_LIMIT = math.radians(60.0)

PARAMETERS: tuple[PortInfo, ...] = (
    Port(
        "step_size",
        "parameter",
        start=_DEFAULTS.step_size,
        unit="s",
        description="solver step (the communication step is split into equal solver steps"
        " no longer than this)",
    ),
    Port(
        "newton_tolerance",
        "parameter",
        start=_DEFAULTS.newton_tolerance,
        description="relative Newton tolerance",
    ),
    Port(
        "contact_stiffness",
        "parameter",
        start=_DEFAULTS.contact_stiffness,
        unit="N/m",
        description="normal stiffness of each FSR contact point",
    ),
    Port(
        "contact_damping",
        "parameter",
        start=_DEFAULTS.contact_damping,
        unit="N.s/m",
        description="normal damping of each FSR contact point",
    ),
    Port(
        "servo_stiffness",
        "parameter",
        start=_DEFAULTS.servo_stiffness,
        unit="N.m/rad",
        description="proportional gain of the joint position servos",
    ),
    Port(
        "servo_damping",
        "parameter",
        start=_DEFAULTS.servo_damping,
        unit="N.m.s/rad",
        description="damping gain of the joint position servos",
    ),
    Port("pivot_x", "parameter", start=0.0, unit="m", description="platform pivot, platform frame"),
    Port("pivot_y", "parameter", start=0.0, unit="m", description="platform pivot, platform frame"),
    Port("pivot_z", "parameter", start=0.0, unit="m", description="platform pivot, platform frame"),
    Port(
        "fine",
        "parameter",
        type="Boolean",
        start=False,
        description="4x finer solver step and Newton tolerance (convergence reference)",
    ),
    Port(
        "foot_tilt_limit",
        "parameter",
        start=FOOT_TILT_LIMIT,
        unit="rad",
        description="sole rotation against the platform beyond which a foot has tipped",
    ),
    Port(
        "trunk_tilt_limit",
        "parameter",
        start=TRUNK_TILT_LIMIT,
        unit="rad",
        description="trunk axis angle from the vertical beyond which the trunk is over",
    ),
)
_SETTING_PORTS = (
    "step_size",
    "newton_tolerance",
    "contact_stiffness",
    "contact_damping",
    "servo_stiffness",
    "servo_damping",
)


def _plant_ports() -> list[PortInfo]:
    ports = []
    for p in ports_from_spec("plant"):
        if p.name.startswith("target_"):
            # Start at the standing posture rather than the spec's 0: a plant that nobody
            # drives keeps standing instead of straightening its knees.
            p = replace(p, start=STANDING_POSTURE[p.name[len("target_") :]])
        ports.append(p)
    return ports + list(PARAMETERS)


class PlantComponent(Component):
    """Exudyn model of the NAO legs standing on the roll-pitch platform."""

    kind: ClassVar[str] = "plant"
    direct_feedthrough: ClassVar[bool] = False
    description: ClassVar[str] = "NAO legs on the 2-DoF platform (Exudyn multibody model)"
    ports = _plant_ports()

    def __init__(self, name: str = "plant", **parameters: Value) -> None:
        super().__init__(name)
        known = {p.name for p in PARAMETERS}
        for key, value in parameters.items():
            if key not in known:
                raise HarnessError(
                    f"plant parameter {key!r} is unknown; known: {', '.join(sorted(known))}"
                )
            self.set_value(key, value)
        self._start_values = list(self.values)
        self.geometry: PlantGeometry = standing_geometry()
        self.handles: ModelHandles | None = None
        self.loop: SolverLoop | None = None
        self.reader: StateReader | None = None
        self._built_settings: PlantSettings | None = None
        self._rest_state: list | None = None
        self.message = ""
        self.observation: Observation | None = None
        self._failed = False
        vr = self.vr
        self._vr_platform = [
            vr[n]
            for n in (
                "platform_roll",
                "platform_pitch",
                "platform_roll_rate",
                "platform_pitch_rate",
            )
        ]
        self._vr_targets = [vr[f"target_{j}"] for j in JOINTS]
        self._fsr_slice = _contiguous([vr[f"fsr_{n}"] for n in FSRS])
        self._q_slice = _contiguous([vr[f"q_{j}"] for j in JOINTS])
        self._qd_slice = _contiguous([vr[f"qd_{j}"] for j in JOINTS])
        joints = self.geometry.joints
        self._lower = [joints[j].lower for j in JOINTS]
        self._upper = [joints[j].upper for j in JOINTS]
        self._speed = [joints[j].velocity for j in JOINTS]
        # the step the solver thread is in (set by do_step, read by _apply) and its progress
        self._plan = _standing_plan()
        self._substep = 0
        self._ref_set: tuple[float, ...] = self._plan.refs_end  # what the servos have now
        self._goal: tuple[float, ...] = self._plan.refs_end  # clamped targets
        self._targets_seen: list[float] | None = None  # targets the goal was computed from
        self._h_seen: float | None = None  # step size the substep count is for
        self._substeps = 1
        self._set_refs: list[Callable[[float], None]] = []

    # ---- settings ------------------------------------------------------------------------------
    def settings(self) -> PlantSettings:
        """The model settings given by the parameter ports (before ``fine`` is applied)."""
        g = self.get_value
        values = {}
        for name in _SETTING_PORTS:
            value = float(g(name))
            if not math.isfinite(value) or value <= 0.0:
                raise HarnessError(f"plant parameter {name} = {value!r} must be a positive number")
            values[name] = value
        pivot = (float(g("pivot_x")), float(g("pivot_y")), float(g("pivot_z")))
        if not all(math.isfinite(v) and abs(v) <= 1.0 for v in pivot):
            raise HarnessError(f"plant pivot = {pivot!r} m must be finite and within 1 m")
        return PlantSettings(**values, pivot=pivot, fine=bool(g("fine")))

    def _build(self) -> None:
        settings = self.settings()
        if self.handles is not None and settings == self._built_settings:
            return
        self._stop_loop()
        effective = settings.effective()
        handles = build_model(self.geometry, effective)
        try:
            self._rest_state = settle(handles)
        except exu.SolverError:
            changed = {
                f.name: getattr(settings, f.name)
                for f in fields(settings)
                if getattr(settings, f.name) != getattr(_DEFAULTS, f.name)
            }
            raise HarnessError(
                "the plant model does not come to rest standing with the parameters "
                f"{changed or 'defaults'}: the solver failed (step too large or damping too low?)"
            ) from None
        self.handles = handles
        self._built_settings = settings
        self.reader = StateReader(handles, self.geometry)
        self.loop = SolverLoop(handles.mbs, self._run_settings, self._apply)
        self._servo_items = [handles.servos[j] for j in JOINTS]
        self._set_refs = [handles.servo_refs[j].SetValue for j in JOINTS]
        self._set_roll, self._set_pitch = (r.SetValue for r in handles.platform_refs)

    def _run_settings(self, start_time: float, steps: int, step_size: float):
        assert self.handles is not None
        return solver_settings(
            replace(self.handles.settings, step_size=step_size), start_time, steps
        )

    # ---- life cycle ----------------------------------------------------------------------------
    def instantiate(self) -> None:
        self._build()

    def exit_initialization(self) -> None:
        self._build()
        self._stop_loop()
        self._failed = False
        self.message = ""
        self.time = self.start_time
        roll, pitch, roll_rate, pitch_rate = (float(x) for x in self.get(self._vr_platform))
        for name, value in zip(
            ("platform_roll", "platform_pitch", "platform_roll_rate", "platform_pitch_rate"),
            (roll, pitch, roll_rate, pitch_rate),
            strict=True,
        ):
            if not math.isfinite(value):
                raise HarnessError(f"plant input {name} = {value!r} is not a finite number")
        assert self.handles is not None and self._rest_state is not None
        set_state(
            self.handles,
            rotated_state(self.handles, self._rest_state, roll, pitch, roll_rate, pitch_rate),
        )
        self._set_platform_offsets(roll, pitch)
        # the commanded platform pose now is where the next step's interpolation starts
        self._plan = _standing_plan((roll, pitch, roll_rate, pitch_rate))
        refs = self._plan.refs_end
        self._ref_set = refs
        self._goal = refs
        self._targets_seen = None
        self._h_seen = None
        for set_ref, value in zip(self._set_refs, refs, strict=True):
            set_ref(value)
        self.values[self.vr["fallen"]] = False
        self.values[self.vr["fall_cause"]] = NO_FALL
        self._write_outputs(self._observe())

    def do_step(self, t: float, h: float) -> Status:
        if self._failed:
            return Status.ERROR
        loop = self.loop
        assert loop is not None
        values = cast("list[float]", self.values)  # the inputs read here are all Reals
        r_roll, r_pitch, r_roll_rate, r_pitch_rate = self._vr_platform
        plat = (
            float(values[r_roll]),
            float(values[r_pitch]),
            float(values[r_roll_rate]),
            float(values[r_pitch_rate]),
        )
        targets = [values[r] for r in self._vr_targets]
        if not all(map(math.isfinite, plat)):
            return self._fail(f"non-finite platform input {plat!r} at t = {t:.6g} s")
        if targets != self._targets_seen:
            if not all(map(math.isfinite, targets)):
                return self._fail(f"non-finite joint target in {targets!r} at t = {t:.6g} s")
            self._targets_seen = targets
            self._goal = servo_goal(targets, self._lower, self._upper)
        if h != self._h_seen:
            self._h_seen = h
            self._substeps = solver_steps(h, self._nominal_step())
        steps = self._substeps
        dt = h / steps
        last = self._plan
        self._plan = plan_step(
            last.platform_end, plat, last.refs_end, self._goal, self._speed, h, steps
        )
        self._substep = 0
        try:
            if loop.running and abs(dt - loop.step_size) > 1e-12 * max(1.0, dt):
                self._restart_loop()
            if not loop.running:
                loop.start(t, dt)
            loop.advance(steps)
        except SolverFailureError as exc:
            return self._fail(f"solver failure at t = {t:.6g} s: {exc}")
        obs = self._observe()
        if not obs.finite:
            return self._fail(f"non-finite state at t = {t + h:.6g} s")
        self._write_outputs(obs)
        self.time = t + h
        return Status.OK

    def reset(self) -> None:
        self._stop_loop()
        super().reset()
        self.values = list(self._start_values)
        self._failed = False
        self.message = ""
        if self.handles is not None and self._rest_state is not None:
            set_state(self.handles, self._rest_state)

    def terminate(self) -> None:
        self._stop_loop()

    # ---- solver inputs (called by the solver thread before each solver step) -------------------
    def _apply(self, t_end: float) -> None:
        """Inputs of the next solver step (called in the solver thread): platform pose and
        servo references at that step's end."""
        self._substep += 1
        assert self.loop is not None
        roll, pitch, refs = self._plan.at(self._substep, self.loop.step_size)
        self._set_roll(roll)
        self._set_pitch(pitch)
        if refs is not self._ref_set:
            for set_ref, new, old in zip(self._set_refs, refs, self._ref_set, strict=True):
                if new != old:
                    set_ref(new)
            self._ref_set = refs

    def _set_platform_offsets(self, roll: float, pitch: float) -> None:
        self._set_roll(roll)
        self._set_pitch(pitch)

    # ---- outputs ---------------------------------------------------------------------------------
    def _observe(self) -> Observation:
        assert self.reader is not None
        obs = self.reader.read()
        self.observation = obs
        return obs

    def _write_outputs(self, obs: Observation) -> None:
        values = self.values
        vr = self.vr
        # a damped contact pulls while it separates; an FSR cannot read that
        values[self._fsr_slice] = np.maximum(obs.fsr, 0.0).tolist()
        values[self._q_slice] = obs.q.tolist()
        values[self._qd_slice] = obs.qd.tolist()
        values[vr["platform_body_roll"]] = obs.platform_roll
        values[vr["platform_body_pitch"]] = obs.platform_pitch
        if not math.isnan(obs.cop[0]):
            values[vr["cop_x"]] = float(obs.cop[0])
            values[vr["cop_y"]] = float(obs.cop[1])
        com = obs.com.tolist()
        values[vr["com_x"]], values[vr["com_y"]], values[vr["com_z"]] = com
        values[vr["feet_distance"]] = obs.feet_distance
        values[vr["trunk_tilt"]] = obs.trunk_tilt
        if not values[vr["fallen"]]:
            cause = NO_FALL
            left, right = obs.foot_tilt
            limit = float(values[vr["foot_tilt_limit"]])
            if left > limit or right > limit:
                cause = LEFT_FOOT_TIPPED if left >= right else RIGHT_FOOT_TIPPED
            elif obs.trunk_vertical_tilt > float(values[vr["trunk_tilt_limit"]]):
                cause = TRUNK_OVER
            if cause != NO_FALL:
                values[vr["fallen"]] = True
                values[vr["fall_cause"]] = cause

    # ---- helpers ---------------------------------------------------------------------------------
    def _nominal_step(self) -> float:
        assert self._built_settings is not None
        return self._built_settings.effective().step_size

    def _fail(self, message: str) -> Status:
        self._failed = True
        self.message = message
        self._stop_loop()
        if not self.values[self.vr["fallen"]]:
            # a solver failure after a fall keeps the fall's cause
            self.values[self.vr["fallen"]] = True
            self.values[self.vr["fall_cause"]] = SOLVER_FAILURE
        return Status.ERROR

    def _stop_loop(self) -> None:
        if self.loop is not None and self.loop.running:
            self.loop.stop()

    def _restart_loop(self) -> None:
        """New solver step size: end the run (which computes one more step when it stops)
        and continue from the state of this communication point."""
        assert self.handles is not None and self.loop is not None
        sd = self.handles.mbs.systemData
        state = [np.array(v) for v in sd.GetSystemState()]
        acc = np.array(sd.GetODE2Coordinates_tt())
        self.loop.stop()
        sd.SetSystemState(state, exu.ConfigurationType.Initial)
        sd.SetSystemState(state, exu.ConfigurationType.Current)
        sd.SetODE2Coordinates_tt(acc, exu.ConfigurationType.Initial)

    @property
    def solver_statistics(self) -> dict[str, float]:
        """Newton iterations and Jacobian updates since the last (re)build."""
        if self.loop is None:
            return {"newton_iterations": 0, "jacobians": 0}
        n, j = self.loop.counters()
        return {"newton_iterations": n, "jacobians": j}


def _contiguous(refs: list[int]) -> slice:
    """The value references of a port group as a slice (the spec lists them in order)."""
    if refs != list(range(refs[0], refs[0] + len(refs))):
        raise ValueError(f"port group {refs!r} is not contiguous")
    return slice(refs[0], refs[0] + len(refs))


def _standing_plan(platform: PlatformPose = (0.0, 0.0, 0.0, 0.0)) -> StepPlan:
    """The plan "at rest": the servos at the standing posture, the platform at ``platform``."""
    refs = tuple(STANDING_POSTURE[j] for j in JOINTS)
    return StepPlan(1, platform, platform, refs, refs)

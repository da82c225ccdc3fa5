"""One trial: platform -> plant -> sensors -> controller -> plant, stepped by the master.

:func:`run_trial` builds the closed loop of one scenario, runs it until the scenario's end or
a fall, and returns the summary row and, on request, the time series of every output.

Connections (Gauss-Seidel; the plant has no direct feedthrough, so the loop is broken at the
plant's joint-target inputs)::

    platform.{roll,pitch,roll_rate,pitch_rate} -> plant.platform_*        (no delay)
    plant.{fsr_*, q/qd of the ankles, feet_distance} -> sensors.*          (no delay)
    sensors.{cop_x, cop_y, q_ap, qd_ap, q_ar, qd_ar, cop_valid} -> controller.*   (no delay)
    controller.target_* -> plant.target_*                                  (one step: the
        targets computed from the state at t act over [t, t + h], as on the robot)
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import tempfile
import time
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import TypeAlias

import numpy as np
import pandas as pd

from harness.common import bounds
from harness.common.cache import cache_dir
from harness.common.errors import HarnessError
from harness.cosim.component import Component, Status, check_component_parameters
from harness.cosim.master import Master, RunResult
from harness.cosim.spec import spec_ports
from harness.robot.nao import FSRS, JOINTS
from harness.trials.scenario import Scenario

CONTROL_STEP = 0.01  # s, the NAO control cycle and the default communication step
FALL_CAUSES = {0: "", 1: "left foot tipped", 2: "right foot tipped", 3: "trunk over", 4: "solver"}
STATE_PORTS = ("cop_x", "cop_y", "q_ap", "qd_ap", "q_ar", "qd_ar")
ANKLES = ("LAnklePitch", "LAnkleRoll", "RAnklePitch", "RAnkleRoll")
# The variables the summary row is computed from (the whole time series holds them too).
SUMMARY_VARIABLES = (
    "plant.cop_x",
    "plant.cop_y",
    "plant.fallen",
    "plant.fall_cause",
    "sensors.cop_x_raw",
    "sensors.cop_y_raw",
    "sensors.cop_x",
    "sensors.cop_y",
)


# A trial's row of summary.csv: column name (units in it) -> number, flag or text.
SummaryRow: TypeAlias = dict[str, float | int | bool | str]


@dataclass
class TrialResult:
    summary: SummaryRow
    timeseries: pd.DataFrame | None
    run: RunResult


def split_controller(controller: str) -> tuple[str, dict[str, float]]:
    """``NAME`` or ``NAME[param=value;...]`` -> (NAME, parameters): a registered controller
    or an FMU path, with values for its parameter ports (``--decision-interval`` of the
    commands writes ``[decision_interval=...]``)."""
    text = controller.strip()
    if not text.endswith("]") or "[" not in text:
        return text, {}
    name, _, inner = text[:-1].partition("[")
    parameters: dict[str, float] = {}
    for item in filter(None, (part.strip() for part in inner.split(";"))):
        key, eq, value = item.partition("=")
        try:
            if not eq:
                raise ValueError
            parameters[key.strip()] = float(value)
        except ValueError:
            raise HarnessError(
                f"controller {controller!r}: parameter {item!r} is not NAME=NUMBER "
                "(several are separated by ';')"
            ) from None
    return name.strip(), parameters


def with_parameters(controller: str, **parameters: float | None) -> str:
    """The controller string with these parameter values added (None: left out)."""
    name, values = split_controller(controller)
    values.update({k: float(v) for k, v in parameters.items() if v is not None})
    if not values:
        return name
    return f"{name}[{';'.join(f'{k}={_number_text(v)}' for k, v in values.items())}]"


def _number_text(value: float) -> str:
    # The short form where it reads back as the same number, else all its digits: the
    # string is what runs (a trial re-reads it), so ki_pitch=12.3456789 must stay that.
    short = f"{value:g}"
    return short if float(short) == value else repr(value)


def make_controller(controller: str, name: str = "controller") -> Component:
    """A controller component from a registered name or a path to an FMU (parameters in
    brackets, :func:`split_controller`, are checked here and set by :class:`Trial`)."""
    controller, parameters = split_controller(controller)
    component = _new_controller(controller, name)
    known = component.names("parameter")
    for key in parameters:
        if key not in known:
            raise HarnessError(
                f"controller {controller!r} has no parameter {key!r}; its parameters: "
                f"{', '.join(sorted(known))}"
            )
    return component


def check_controller(controller: str, step: float | None = CONTROL_STEP) -> None:
    """Refuse, with one line, a controller (``NAME[key=value;...]`` or an FMU path) that
    would not start with these parameters at communication step ``step`` (s; None: not
    known, as for an exported FMU).

    The one check that every command and library function running or exporting a
    controller makes before it creates or replaces any output: the controller is built once
    (a registered one reads its table, weights or model; an FMU only its modelDescription,
    nothing is instantiated), and its bracket parameters are checked against what it
    declares (:meth:`~harness.cosim.component.Component.check_parameters`: each port's type
    and range, and what its class adds, e.g. a decision interval of whole steps, the IK
    family of its table). The run checks them again when it starts.
    """
    component = _built(controller)
    try:
        values = split_controller(controller)[1]
        check_component_parameters(component, values, step, f"controller {controller!r}")
    finally:
        component.terminate()


def check_controllers(controllers: str, step: float | None = CONTROL_STEP) -> None:
    """:func:`check_controller` of each controller of a sweep's ``controller``: one, or
    several joined by ``,`` (``harness reproduce table1``'s)."""
    for controller in controllers.split(","):
        check_controller(controller, step)


def _built(controller: str) -> Component:
    """:func:`make_controller`, whose every failure is one line (a plug-in's too)."""
    try:
        return make_controller(controller)
    except HarnessError:
        raise
    except Exception as exc:
        raise HarnessError(
            f"controller {controller!r} cannot be created: {type(exc).__name__}: "
            f"{' '.join(str(exc).split())}"
        ) from None


def _new_controller(controller: str, name: str) -> Component:
    if controller.lower().endswith(".fmu"):
        from harness.cosim.fmu import FMUComponent

        return FMUComponent(Path(controller), name=name, kind="controller")
    from controller.registry import load_class

    return load_class(controller)(name=name)


def make_platform(scenario: Scenario) -> Component:
    from harness.robot.platform import PlatformComponent

    if scenario.profile is not None:
        return PlatformComponent.from_csv(scenario.profile, name="platform")
    return PlatformComponent.sinusoid(
        fx=scenario.fx, fy=scenario.fy, mx_deg=scenario.mx, my_deg=scenario.my, name="platform"
    )


@cache
def desired_cop(step: float = CONTROL_STEP) -> tuple[float, float]:
    """CoP of the standing robot on the level platform, undisturbed (as in the paper).

    Measured on the plant itself: one second of standing still with every joint held, the
    true CoP at the end. The run costs a model build and a second of simulation at every
    start of a process, so its result is kept in the harness's cache folder, keyed by the
    step, the Exudyn and NumPy versions and the bytes of every file the plant is made of
    (:func:`standing_reference_key`): any change to the model runs it again.
    """
    key = standing_reference_key(step)
    path = cache_dir() / "standing" / f"{key}.json"
    try:
        data = json.loads(path.read_text())
        return float(data["cop_x"]), float(data["cop_y"])
    except (OSError, ValueError, KeyError, TypeError):
        pass
    cop = _standing_reference(step)
    with contextlib.suppress(OSError):  # a cache that cannot be written only costs time
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".standing-", suffix=".json")
        with os.fdopen(fd, "w") as f:
            json.dump({"step": step, "cop_x": cop[0], "cop_y": cop[1]}, f)
        os.replace(tmp, path)
    return cop


# What the standing reference depends on: the plant, its platform, the master, the specs.
_REFERENCE_SOURCES = (
    "harness/robot/*.py",
    "harness/cosim/master.py",
    "harness/cosim/component.py",
    "harness/cosim/ports.py",
    "harness/cosim/spec.py",
    "harness/robot/data/*",
    "fmu_specs/plant.xml",
    "fmu_specs/platform.xml",
)


def standing_reference_key(step: float) -> str:
    """The cache key of the standing reference: a hash of everything its result depends on."""
    import exudyn

    from harness.cosim.spec import SPEC_DIR

    roots = {"harness": Path(__file__).resolve().parents[1], "fmu_specs": SPEC_DIR}
    digest = hashlib.sha256()
    digest.update(f"{step!r} {exudyn.__version__} {np.__version__}".encode())
    for pattern in _REFERENCE_SOURCES:
        top, _, rest = pattern.partition("/")
        for file in sorted(roots[top].glob(rest)):
            if file.is_file():
                digest.update(file.name.encode())
                digest.update(file.read_bytes())
    return digest.hexdigest()[:32]


def _standing_reference(step: float) -> tuple[float, float]:
    from harness.robot.plant import PlantComponent
    from harness.robot.platform import PlatformComponent

    m = Master(step=step, stop=1.0)
    m.add(PlatformComponent.sinusoid(0.0, 0.0, 0.0, 0.0, name="platform"))
    plant = m.add(PlantComponent(name="plant"))
    for port in ("roll", "pitch", "roll_rate", "pitch_rate"):
        m.connect(f"platform.{port}", f"plant.platform_{port}")
    from harness.robot.nao import STANDING_POSTURE

    for joint in JOINTS:
        m.set(f"plant.target_{joint}", STANDING_POSTURE[joint])
    result = m.run()
    if not result.ok:  # pragma: no cover - the standing model is tested to stand
        raise RuntimeError(f"standing reference failed: {result.message}")
    cop = (float(plant.get_value("cop_x")), float(plant.get_value("cop_y")))
    m.terminate()
    return cop


class Trial:
    """The closed loop of one controller; reusable across scenarios and seeds (reset)."""

    def __init__(
        self,
        controller: str,
        step: float = CONTROL_STEP,
        controller_parameters: dict[str, float] | None = None,
    ) -> None:
        from harness.robot.plant import PlantComponent
        from harness.sensing.sensors import SensorsComponent

        self.controller_name = with_parameters(controller, **(controller_parameters or {}))
        self.step = step
        self.controller = make_controller(self.controller_name)
        self.controller_parameters = split_controller(self.controller_name)[1]
        self.plant = PlantComponent(name="plant")
        self.sensors = SensorsComponent(name="sensors")

    def build(self, scenario: Scenario, seed: int) -> tuple[Master, float]:
        platform = make_platform(scenario)
        profile_end = getattr(platform, "profile_end", None)
        duration = scenario.trial_duration(profile_end)
        # A whole number of control steps (the scenario's end rounded down).
        n = max(1, math.floor(duration / self.step + 1e-9))
        m = Master(step=self.step, stop=n * self.step)
        for component in (platform, self.plant, self.sensors, self.controller):
            m.add(component)
        for port in ("roll", "pitch", "roll_rate", "pitch_rate"):
            m.connect(f"platform.{port}", f"plant.platform_{port}")
        for name in spec_ports("sensors", "input"):
            m.connect(f"plant.{name}", f"sensors.{name}")
        for name in (*STATE_PORTS, "cop_valid"):
            m.connect(f"sensors.{name}", f"controller.{name}")
        for joint in JOINTS:
            m.connect(f"controller.target_{joint}", f"plant.target_{joint}")
        m.stop_when("plant.fallen")
        x_d, y_d = desired_cop(self.step)
        m.set("controller.cop_x_desired", x_d)
        m.set("controller.cop_y_desired", y_d)
        m.set("controller.seed", seed)
        for key, value in self.controller_parameters.items():
            m.set(f"controller.{key}", value)
        m.set("sensors.seed", seed)
        return m, n * self.step

    def run(self, scenario: Scenario, seed: int = 0, timeseries: bool = True) -> TrialResult:
        m, duration = self.build(scenario, seed)
        # Without a time series only what the summary needs is recorded.
        observed = _observed_variables(m) if timeseries else list(SUMMARY_VARIABLES)
        observer = m.observe(observed)
        wall = time.perf_counter()
        try:
            result = m.run()
        finally:
            wall = time.perf_counter() - wall
        # Reset for the next trial: the same instances (and a loaded FMU) are reused. First,
        # so that the plant's solver run ends (and the caller's CPU affinity is back) before
        # the frame is built from the recording.
        for component in m.components.values():
            component.reset()
        frame = _timeseries(observer.to_dataframe(), desired_cop(self.step))
        summary = summarize(scenario, self.controller_name, seed, duration, result, frame)
        summary["wall_time_s"] = round(wall, 3)
        return TrialResult(summary, frame if timeseries else None, result)

    def close(self) -> None:
        for component in (self.plant, self.sensors, self.controller):
            component.terminate()


def _observed_variables(m: Master) -> list[str]:
    out: list[str] = []
    for name in ("platform", "plant", "sensors", "controller"):
        component = m.components[name]
        out.extend(f"{name}.{p}" for p in component.names("output"))
    return out


def _unit_suffix(unit: str) -> str:
    return {"rad/s": "rad_s", "": ""}.get(unit, unit.replace("/", "_"))


def _timeseries(df: pd.DataFrame, cop_d: tuple[float, float]) -> pd.DataFrame:
    """Rename ``comp.port`` columns to ``comp_port_unit`` and add the CoP errors."""
    from harness.cosim.spec import load_spec

    units: dict[str, str] = {}
    for kind in ("platform", "plant", "sensors", "controller"):
        for p in load_spec(kind):
            units[f"{kind}.{p.name}"] = p.unit if p.type == "Real" else ""
    renamed = {"time": "time_s"}
    for column in df.columns[1:]:
        suffix = _unit_suffix(units.get(column, ""))
        base = column.replace(".", "_")
        renamed[column] = f"{base}_{suffix}" if suffix else base
    out = df.rename(columns=renamed)
    x_d, y_d = cop_d
    out["cop_x_desired_m"] = x_d
    out["cop_y_desired_m"] = y_d
    sources = {
        "true": "plant_cop_{}_m",
        "raw": "sensors_cop_{}_raw_m",
        "filtered": "sensors_cop_{}_m",
    }
    for label, pattern in sources.items():
        dx = out[pattern.format("x")] - x_d
        dy = out[pattern.format("y")] - y_d
        out[f"cop_err_{label}_m"] = np.hypot(dx, dy)
    return out


def _stats(values: pd.Series) -> tuple[float, float, float]:
    v = values.to_numpy(dtype=float)
    return float(v.mean()), float(np.percentile(v, 95)), float(v.max())


def summarize(
    scenario: Scenario,
    controller: str,
    seed: int,
    duration: float,
    result: RunResult,
    frame: pd.DataFrame,
) -> SummaryRow:
    """The summary row of a trial (units in the column names)."""
    fallen = bool(frame["plant_fallen"].iloc[-1]) if len(frame) else False
    cause = int(frame["plant_fall_cause"].iloc[-1]) if len(frame) else 0
    status = "ok" if result.ok else Status(result.status).name.lower()
    row: SummaryRow = {
        **scenario.columns(),
        "duration_s": duration,
        "controller": controller,
        "seed": seed,
        "status": status,
        "message": result.message,
        "success": bool(result.ok and not fallen),
        "fall_time_s": float(result.time) if fallen else math.nan,
        "fall_cause": FALL_CAUSES.get(cause, str(cause)) if fallen else "",
        "end_time_s": float(result.time),
    }
    # Steps after a fall are not in the frame (the run stops there); the error statistics
    # cover the whole recorded trial, standing phase only when it fell.
    for label in ("true", "filtered"):
        mean, p95, peak = _stats(frame[f"cop_err_{label}_m"])
        row[f"cop_err_{label}_mean_m"] = mean
        row[f"cop_err_{label}_p95_m"] = p95
        row[f"cop_err_{label}_max_m"] = peak
    return row


def check_seed(seed: int) -> int:
    """A trial's seed: 0 to 2³¹ − 1 (:func:`harness.common.bounds.check_seed`)."""
    return bounds.check_seed(seed)


def run_trial(
    controller: str, scenario: Scenario, seed: int = 0, timeseries: bool = True
) -> TrialResult:
    """Run one trial of ``controller`` (name or FMU path) on ``scenario``."""
    check_seed(seed)
    trial = Trial(controller)
    try:
        return trial.run(scenario, seed, timeseries=timeseries)
    finally:
        trial.close()


__all__ = [
    "CONTROL_STEP",
    "FSRS",
    "Trial",
    "TrialResult",
    "check_controller",
    "desired_cop",
    "run_trial",
    "split_controller",
    "with_parameters",
]

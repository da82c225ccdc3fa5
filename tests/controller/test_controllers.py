"""Controllers: discovery through entry points, the baselines, FMU export, failures, bad input.

The plug-in package ``tests/plugin_pkg`` is installed into the running environment for this
module (pip, no network, no build isolation) and uninstalled at its end.
"""

from __future__ import annotations

import math
import re
import textwrap
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from cli_helpers import assert_one_line_error, run_harness
from conftest import rewrite_fmu
from plugin_helpers import PLUGIN_DIST

from controller.ankle_pd import AnklePDController, AnklePDGains
from controller.base import STATE_INPUTS, Controller
from controller.export import export_controller_fmu
from controller.ik import ACTIONS, OFFSET_LIMITS, ik_targets
from controller.random import RandomController
from controller.registry import available, describe, load_class
from harness.cosim.component import Status
from harness.cosim.export import validate
from harness.cosim.fmu import FMUComponent
from harness.cosim.lifecycle import start_component
from harness.cosim.spec import check_ports
from harness.robot.nao import JOINTS, STANDING_POSTURE
from harness.trials.scenario import Scenario
from harness.trials.trial import Trial, desired_cop

BUILT_INS = ("hold", "random", "ankle-pd")
H = 0.01
SEEDS = range(10)


# ---- helpers ------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def ankle_pd_fmu(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("ankle-pd") / "ankle-pd.fmu"
    result = run_harness("export-fmu", "--controller", "ankle-pd", "--out", str(out))
    assert result.returncode == 0, result.stderr
    return out


def start(controller: Controller, **parameters: float) -> None:
    start_component(controller, values=parameters)


def step(
    controller: Controller, t: float, state: list[float], valid: bool = True
) -> dict[str, float]:
    for name, value in zip(STATE_INPUTS, state, strict=True):
        controller.set_value(name, value)
    controller.set_value("cop_valid", valid)
    assert controller.do_step(t, H) is Status.OK
    return {j: controller.get_value(f"target_{j}") for j in JOINTS}


# ---- the registry -------------------------------------------------------------------------


def test_built_ins_are_registered_with_origin_and_description() -> None:
    entries = available()
    for name in BUILT_INS:
        assert entries[name].origin == "nao-balance-harness"
        line = describe(name)
        assert line and not line.startswith("(cannot load"), line
        cls = load_class(name)
        assert issubclass(cls, Controller)
        # every built-in is a component of kind controller that matches the spec
        check_ports(name, {p.name: p for p in cls().port_list}, "controller")


def test_a_plugin_package_is_listed_and_runs_a_trial(plugin_installed, tmp_path) -> None:
    listing = run_harness("controllers")
    assert listing.returncode == 0, listing.stderr
    rows = {line.split()[0]: line for line in listing.stdout.splitlines()}
    assert set(BUILT_INS) | {"plugin-lean", "plugin-raising"} <= set(rows)
    assert PLUGIN_DIST in rows["plugin-lean"]
    assert "leans the legs" in rows["plugin-lean"]

    out = tmp_path / "run"
    result = run_harness(
        "evaluate", "--controller", "plugin-lean", "--duration", "2", "--mx", "2", "--my", "2",
        "--seed", "4", "--out", str(out),
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    summary = pd.read_csv(out / "summary.csv")
    assert len(summary) == 1
    row = summary.iloc[0]
    assert (row["controller"], row["status"], bool(row["success"])) == ("plugin-lean", "ok", True)
    assert row["duration_s"] == pytest.approx(2.0)
    series = pd.read_csv(out / "timeseries.csv")
    assert series["time_s"].iloc[-1] == pytest.approx(2.0)
    # the plug-in's own law reached the plant: 0.02 rad of ankle pitch after one second
    lean = series["controller_target_LAnklePitch_rad"].iloc[-1] - STANDING_POSTURE["LAnklePitch"]
    assert lean == pytest.approx(0.02, abs=1e-12)
    assert series["plant_q_LAnklePitch_rad"].iloc[-1] - STANDING_POSTURE[
        "LAnklePitch"
    ] == pytest.approx(0.02, abs=3e-3)


# ---- failures -----------------------------------------------------------------------------


def test_a_plugin_that_raises_ends_with_status_error(plugin_installed, tmp_path) -> None:
    out = tmp_path / "run"
    result = run_harness(
        "evaluate", "--controller", "plugin-raising", "--seed", "1", "--duration", "2",
        "--out", str(out),
    )  # fmt: skip
    assert result.returncode == 1, (result.stdout, result.stderr)
    assert "Traceback" not in result.stderr
    assert "test plug-in failure at t = 0.50 s" in result.stderr
    row = pd.read_csv(out / "summary.csv").iloc[0]
    assert row["status"] == "error"
    assert "RuntimeError: test plug-in failure at t = 0.50 s (seed 1)" in row["message"]
    assert not bool(row["success"])
    assert row["end_time_s"] == pytest.approx(0.5)
    # the time series up to the failure is written too
    assert pd.read_csv(out / "timeseries.csv")["time_s"].iloc[-1] == pytest.approx(0.5)


class StartFails(Controller):
    description = "test controller whose on_start raises"

    def on_start(self) -> None:
        raise KeyError("no such table")

    def control(self, t: float, state: np.ndarray) -> Mapping[str, float]:
        return self.standing


def test_a_loop_of_trials_goes_on_after_a_failing_one(plugin_installed) -> None:
    scenario = Scenario(mx=5.0, my=5.0, duration=1.0)
    trial = Trial("plugin-raising")
    try:
        results = [trial.run(scenario, seed, timeseries=False) for seed in (0, 1, 2, 3)]
    finally:
        trial.close()
    statuses = [r.summary["status"] for r in results]
    assert statuses == ["ok", "error", "ok", "error"]
    assert [r.summary["end_time_s"] for r in results] == pytest.approx([1.0, 0.5, 1.0, 0.5])
    assert "seed 3" in results[3].summary["message"]
    assert results[2].summary["success"]

    # A controller that fails while the trial starts: the trial ends at its first step.
    trial = Trial("hold")
    trial.controller = StartFails(name="controller")
    try:
        failed = trial.run(scenario, 0, timeseries=False).summary
    finally:
        trial.close()
    assert failed["status"] == "error"
    assert failed["end_time_s"] == 0.0
    assert "on_start failed: KeyError" in failed["message"]


def test_an_unknown_controller_is_a_one_line_error(tmp_path) -> None:
    out = tmp_path / "run"
    result = run_harness("evaluate", "--controller", "nope", "--out", str(out))
    assert_one_line_error(result, "'nope'", *BUILT_INS)
    assert not out.exists()


@pytest.mark.parametrize(
    ("edit", "fragment"),
    [
        (lambda xml: xml.replace('name="target_LKneePitch"', 'name="target_LKnee"'),
         "lacks port 'target_LKneePitch'"),
        (lambda xml: re.sub(r'(name="target_RAnkleRoll" valueReference="\d+" )causality="output"',
                            r'\1causality="local"', xml),
         "'target_RAnkleRoll' is local"),
    ],
    ids=["missing-port", "wrong-causality"],
)  # fmt: skip
def test_an_fmu_that_breaks_the_spec_is_refused(hold_fmu, tmp_path, edit, fragment) -> None:
    bad = rewrite_fmu(hold_fmu, tmp_path / "bad.fmu", edit)
    out = tmp_path / "run"
    result = run_harness("evaluate", "--controller", str(bad), "--duration", "1", "--out", str(out))
    assert_one_line_error(result, fragment, "controller.xml")
    assert not out.exists()


# ---- FMUs ---------------------------------------------------------------------------------


def test_exported_ankle_pd_gives_the_native_trial(ankle_pd_fmu, tmp_path) -> None:
    assert validate(ankle_pd_fmu, kind="controller") == []
    runs = {}
    for label, controller in (("native", "ankle-pd"), ("fmu", str(ankle_pd_fmu))):
        out = tmp_path / label
        result = run_harness(
            "evaluate", "--controller", controller, "--fx", "0.1", "--fy", "0.1", "--mx", "10",
            "--my", "10", "--duration", "10", "--seed", "3", "--out", str(out),
        )  # fmt: skip
        assert result.returncode == 0, result.stderr
        runs[label] = (pd.read_csv(out / "summary.csv"), pd.read_csv(out / "timeseries.csv"))
    (s_native, t_native), (s_fmu, t_fmu) = runs["native"], runs["fmu"]
    assert s_fmu["controller"].iloc[0] == str(ankle_pd_fmu)  # the name given, nothing else
    ignore = ["wall_time_s", "controller"]
    pd.testing.assert_frame_equal(s_native.drop(columns=ignore), s_fmu.drop(columns=ignore))
    pd.testing.assert_frame_equal(t_native, t_fmu, check_exact=True)
    # not a trivial agreement: the controller acted
    assert t_native["controller_action_pitch_rad"].abs().max() > 1e-3
    assert t_native["controller_action_roll_rad"].abs().max() > 1e-3


def test_every_built_in_exports_to_a_valid_fmu(tmp_path) -> None:
    for name in BUILT_INS:
        fmu = export_controller_fmu(name, tmp_path / f"{name}.fmu")
        assert validate(fmu, kind="controller") == [], name
    # The seeded stream of random actions is the same through the FMU.
    comp = FMUComponent(tmp_path / "random.fmu", name="controller", kind="controller")
    native = RandomController()
    outputs = {}
    for label, c in (("fmu", comp), ("native", native)):
        start(c, seed=9)
        outputs[label] = [list(step(c, n * H, [0.0] * 6).values()) for n in range(50)]
        c.terminate()
    np.testing.assert_array_equal(outputs["fmu"], outputs["native"])


def test_cosim_runs_the_closed_loop_with_native_and_fmu_controllers(ankle_pd_fmu, tmp_path):
    # The trial's loop written as a system file: `harness cosim` takes any controller, as a
    # class or as an FMU, and gives the same run as `harness evaluate`.
    x_d, y_d = desired_cop()
    system = textwrap.dedent(
        """
        [experiment]
        start = 0.0
        stop = 3.0
        step = 0.01
        algorithm = "gauss-seidel"
        stop_when = ["plant.fallen"]

        [[component]]
        name = "platform"
        class = "harness.robot.platform:PlatformComponent"
        options = {{ fx = 0.1, fy = 0.1, mx_deg = 10.0, my_deg = 10.0 }}

        [[component]]
        name = "plant"
        class = "harness.robot.plant:PlantComponent"

        [[component]]
        name = "sensors"
        class = "harness.sensing.sensors:SensorsComponent"
        parameters = {{ seed = 5 }}

        [[component]]
        name = "controller"
        {controller}
        kind = "controller"
        parameters = {{ seed = 5, cop_x_desired = {x_d!r}, cop_y_desired = {y_d!r} }}
        """
    )
    from harness.cosim.spec import spec_ports

    links = [
        (f"platform.{p}", f"plant.platform_{p}")
        for p in ("roll", "pitch", "roll_rate", "pitch_rate")
    ]
    links += [(f"plant.{p}", f"sensors.{p}") for p in spec_ports("sensors", "input")]
    links += [(f"sensors.{p}", f"controller.{p}") for p in (*STATE_INPUTS, "cop_valid")]
    links += [(f"controller.target_{j}", f"plant.target_{j}") for j in JOINTS]
    variables = [f"controller.target_{j}" for j in JOINTS] + ["plant.cop_x", "plant.cop_y"]
    tail = "".join(f'\n[[connection]]\nfrom = "{a}"\nto = "{b}"\n' for a, b in links)
    tail += f"\n[output]\nvariables = {variables!r}\n".replace("'", '"')
    frames = {}
    for label, line in (
        ("class", 'class = "controller.ankle_pd:AnklePDController"'),
        ("fmu", f"fmu = {str(ankle_pd_fmu)!r}".replace("'", '"')),
    ):
        path = tmp_path / f"{label}.toml"
        path.write_text(system.format(controller=line, x_d=x_d, y_d=y_d) + tail)
        out = tmp_path / f"{label}.csv"
        result = run_harness("cosim", str(path), "--out", str(out))
        assert result.returncode == 0, result.stderr
        frames[label] = pd.read_csv(out)
    pd.testing.assert_frame_equal(frames["class"], frames["fmu"], check_exact=True)
    trial = Trial("ankle-pd")
    try:
        series = trial.run(Scenario(fx=0.1, fy=0.1, mx=10.0, my=10.0, duration=3.0), 5).timeseries
    finally:
        trial.close()
    assert series is not None
    for joint in JOINTS:
        np.testing.assert_array_equal(
            frames["class"][f"controller.target_{joint}"], series[f"controller_target_{joint}_rad"]
        )
    np.testing.assert_array_equal(frames["class"]["plant.cop_x"], series["plant_cop_x_m"])


# ---- the baselines ------------------------------------------------------------------------


def test_random_is_uniform_over_the_121_actions_and_seeded() -> None:
    controller = RandomController()
    start(controller, seed=11)
    picks = [controller.choose(0.0, np.zeros(6)) for _ in range(121 * 100)]
    counts = np.bincount(picks, minlength=len(ACTIONS))
    expected = len(picks) / len(ACTIONS)
    chi2 = float(((counts - expected) ** 2 / expected).sum())
    # 120 degrees of freedom: mean 120, s.d. 15.5; 200 is beyond p = 1e-5
    assert chi2 < 200, chi2
    assert counts.min() > 0
    # the same seed repeats the stream after a reset; another seed does not
    controller.reset()
    start(controller, seed=11)
    again = [step(controller, n * H, [0.0] * 6) for n in range(50)]
    controller.reset()
    start(controller, seed=12)
    other = [step(controller, n * H, [0.0] * 6) for n in range(50)]
    first = RandomController()
    start(first, seed=11)
    want = [step(first, n * H, [0.0] * 6) for n in range(50)]
    assert again == want
    assert other != want


def test_ankle_pd_leans_against_the_cop_error() -> None:
    controller = AnklePDController()
    start(controller, cop_x_desired=0.002, cop_y_desired=0.0)
    gains = AnklePDGains()
    # CoP ahead (+x): lean back (o_p > 0); CoP to the right (-y): lean left (o_r > 0)
    state = [0.012, -0.010, 0.0, 0.0, 0.0, 0.0]
    previous = np.zeros(2)

    def offset_of(targets: Mapping[str, float]) -> np.ndarray:
        o = controller.law.offset.value.copy()
        assert targets == ik_targets(*o)
        return o

    for n in range(100):
        targets = step(controller, n * H, state)
        o = offset_of(targets)
        change = o - previous
        assert np.all(change >= 0.0) and np.all(change <= gains.rate_limit * H + 1e-12)
        assert np.allclose(change, [controller.get_value("action_pitch"),
                                    controller.get_value("action_roll")], atol=1e-15)  # fmt: skip
        previous = o
    assert previous[0] > 0.005 and previous[1] > 0.005
    # no valid CoP: the offset holds
    for n in range(100, 150):
        held = offset_of(step(controller, n * H, state, valid=False))
    np.testing.assert_array_equal(held, previous)
    # a long push winds the offset to the joint limit but not the integrators beyond it
    for n in range(150, 1150):
        o = offset_of(step(controller, n * H, state))
    np.testing.assert_allclose(o, OFFSET_LIMITS[:, 1], atol=1e-12)
    reverse = [-0.008, 0.010, 0.0, 0.0, 0.0, 0.0]
    for n in range(1150, 1200):  # half a second
        o = offset_of(step(controller, n * H, reverse))
    assert np.all(o < OFFSET_LIMITS[:, 1] - 0.01)


def test_bad_ankle_pd_gains_end_the_trial_with_a_message() -> None:
    trial = Trial("ankle-pd")
    trial.controller.set_value("error_time_constant", -1.0)
    try:
        summary = trial.run(Scenario(duration=1.0), 0, timeseries=False).summary
    finally:
        trial.close()
    assert summary["status"] == "error"
    assert "error_time_constant = -1.0" in summary["message"]


def test_ankle_pd_stands_where_hold_falls() -> None:
    # 20° roll and pitch at 0.0333 Hz for one period (30 s), ten seeds.
    scenario = Scenario(fx=0.0333, fy=0.0333, mx=20.0, my=20.0)
    rows = []
    for name in ("hold", "ankle-pd"):
        trial = Trial(name)
        try:
            rows += [trial.run(scenario, seed, timeseries=False).summary for seed in SEEDS]
        finally:
            trial.close()
    table = pd.DataFrame(rows)
    print()
    print(
        table[["controller", "seed", "success", "fall_time_s", "fall_cause",
               "cop_err_true_mean_m", "cop_err_filtered_mean_m"]].to_string(index=False)
    )  # fmt: skip
    hold = table[table["controller"] == "hold"]
    pd_rows = table[table["controller"] == "ankle-pd"]
    assert (table["status"] == "ok").all()
    assert not hold["success"].any(), hold[["seed", "fall_time_s"]]
    assert pd_rows["success"].all(), pd_rows[["seed", "fall_time_s"]]
    # the whole trial: one period of the platform, about 30 s
    assert (pd_rows["duration_s"] > 30.0).all()
    np.testing.assert_allclose(pd_rows["end_time_s"], pd_rows["duration_s"], rtol=0, atol=1e-9)
    mean_err = float(pd_rows["cop_err_true_mean_m"].mean())
    print(
        f"hold: {len(hold)}/{len(hold)} fell (mean {hold['fall_time_s'].mean():.2f} s); "
        f"ankle-pd: 0/{len(pd_rows)} fell, mean CoP error {mean_err * 1000:.1f} mm"
    )
    # far inside the support (its lateral edges are 80 mm from the desired CoP); most of
    # the error is the 20° roll that the hip-roll limit leaves uncompensated
    assert math.isfinite(mean_err) and mean_err < 0.04


def _ankle_pd_trials(
    scenario: Scenario, seeds: range, timeseries: bool = False, controller: str = "ankle-pd"
) -> list:
    trial = Trial(controller)
    try:
        return [trial.run(scenario, seed, timeseries=timeseries) for seed in seeds]
    finally:
        trial.close()


def test_ankle_pd_stands_at_30_degrees_on_both_axes_with_the_level_ik() -> None:
    """Table 1's setting, 0.0333 Hz and ±30° on both axes, ten seeds: with the level-pelvis IK
    (``ik = 1``, the paper's Eq. 1) ankle-pd stands; with the parallelogram it falls at 5.5 s.
    Measured: 18.7 mm mean true CoP error."""
    scenario = Scenario(fx=0.0333, fy=0.0333, mx=30.0, my=30.0)
    results = _ankle_pd_trials(scenario, SEEDS, controller="ankle-pd[ik=1]")
    for r in results:
        assert r.summary["status"] == "ok" and r.summary["success"], r.summary
    errors = [r.summary["cop_err_true_mean_m"] for r in results]
    assert float(np.mean(errors)) < 0.03


def test_ankle_pd_moves_the_contact_forces_smoothly() -> None:
    """At 0.0333 Hz, 20°, seeds 0-2: the summed FSR force of each foot never changes by more
    than 1.5 N from one 10 ms step to the next. (Where an offset stopped at its limit in one
    step, or the uphill knee started to bend at once as the roll crossed zero, single steps
    jumped 2.8-4.4 N; braked and rounded, measured at most 0.33 N.) Both IK families."""
    scenario = Scenario(fx=0.0333, fy=0.0333, mx=20.0, my=20.0)
    results = _ankle_pd_trials(scenario, range(3), True)
    results += _ankle_pd_trials(scenario, range(3), True, controller="ankle-pd[ik=1]")
    for r in results:
        frame = r.timeseries
        assert frame is not None and r.summary["success"]
        for foot in "LR":
            force = frame[[c for c in frame.columns if c.startswith(f"plant_fsr_{foot}")]]
            jumps = np.abs(np.diff(force.sum(axis=1).to_numpy()))
            assert jumps.max() < 1.5, (foot, jumps.max(), frame["time_s"].iloc[jumps.argmax()])

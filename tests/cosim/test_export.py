"""Controller export: FMU built with pythonfmu, validated, and equal to the native controller."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from conftest import fmu_sources_on_path
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from controller.export import export_controller_fmu, resolve_controller
from controller.hold import HoldController
from harness.common.errors import HarnessError
from harness.cosim.component import Component, Status
from harness.cosim.export import validate
from harness.cosim.fmu import FMUComponent
from harness.cosim.master import Master
from harness.cosim.spec import load_spec, ports_from_spec, spec_path

STATE = ["cop_x", "cop_y", "q_ap", "qd_ap", "q_ar", "qd_ar", "cop_valid"]
H = 0.01


def recorded_inputs(steps: int, seed: int = 0) -> list[list[object]]:
    """A recorded input sequence: random filtered states, CoP validity switching."""
    rng = np.random.default_rng(seed)
    rows = []
    for n in range(steps):
        state = rng.normal(scale=[0.01, 0.01, 0.1, 0.5, 0.1, 0.5]).tolist()
        rows.append([*state, n % 7 != 3])
    return rows


def replay(
    comp: Component, inputs: list[list[object]], parameters: dict[str, object]
) -> np.ndarray:
    """Outputs after each step of ``comp`` fed with ``inputs``, as the master would do."""
    outputs = comp.names("output")
    comp.setup_experiment(0.0, len(inputs) * H)
    comp.enter_initialization()
    for name, value in parameters.items():
        comp.set_value(name, value)
    comp.exit_initialization()
    set_state, get_out = comp.make_setter(STATE), comp.make_getter(outputs)
    rows = [get_out()]
    for n, row in enumerate(inputs):
        set_state(row)
        assert comp.do_step(n * H, H) is Status.OK
        rows.append(get_out())
    return np.array(rows, dtype=float)


def run_native(cls: type, inputs, parameters) -> np.ndarray:
    native = cls()
    native.instantiate()
    return replay(native, inputs, parameters)


def test_hold_round_trip(hold_fmu):
    assert validate_fmu(str(hold_fmu)) == []
    assert validate(hold_fmu, kind="controller") == []
    comp = FMUComponent(hold_fmu, name="controller", kind="controller")
    comp.instantiate()
    inputs = recorded_inputs(150)
    parameters = {"seed": 3, "cop_x_desired": 0.004, "cop_y_desired": -0.002}
    got = replay(comp, inputs, parameters)
    want = run_native(HoldController, inputs, parameters)
    assert comp.names("output") == HoldController().names("output")
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    comp.terminate()


def test_exported_ports_are_the_spec(hold_fmu):
    comp = FMUComponent(hold_fmu)
    spec = {p.name: p for p in ports_from_spec("controller")}
    assert [p.name for p in comp.port_list] == [s.name for s in load_spec("controller")]
    for port in comp.port_list:
        want = spec[port.name]
        assert (port.causality, port.variability, port.type, port.unit) == (
            want.causality,
            want.variability,
            want.type,
            want.unit,
        ), port.name
        if port.causality.value in ("input", "parameter"):
            assert port.start == want.start, port.name
    md = read_model_description(str(hold_fmu))
    spec_md = read_model_description(str(spec_path("controller")), validate=False)
    assert [v.description for v in md.modelVariables] == [
        v.description for v in spec_md.modelVariables
    ]
    # Outputs depend on every input (as the native controller's direct_feedthrough says),
    # and the InitialUnknowns pythonfmu leaves out are there.
    inputs = {v.name for v in md.modelVariables if v.causality == "input"}
    assert all({d.name for d in u.dependencies} == inputs for u in md.outputs)
    assert {u.variable.name for u in md.initialUnknowns} == set(comp.names("output"))
    assert comp.direct_feedthrough is HoldController.direct_feedthrough


def test_seed_and_desired_cop_work_through_the_fmu(probe_fmu):
    with fmu_sources_on_path():
        probe = resolve_controller("probe_controller:ProbeController")
    assert validate_fmu(str(probe_fmu)) == []
    comp = FMUComponent(probe_fmu, name="probe", kind="controller")
    comp.instantiate()
    inputs = recorded_inputs(200, seed=1)
    runs = {}
    for label, parameters in {
        "base": {"seed": 7, "cop_x_desired": 0.01, "cop_y_desired": -0.02},
        "seed": {"seed": 8, "cop_x_desired": 0.01, "cop_y_desired": -0.02},
        "cop": {"seed": 7, "cop_x_desired": 0.0, "cop_y_desired": -0.02},
    }.items():
        got = replay(comp, inputs, parameters)
        comp.reset()  # the same instance serves every episode
        want = run_native(probe, inputs, parameters)
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12, err_msg=label)
        runs[label] = got
    # The parameters reach the controller: changing one changes the targets.
    assert np.abs(runs["seed"] - runs["base"]).max() > 1e-4
    assert np.abs(runs["cop"] - runs["base"]).max() > 1e-4
    # A second episode after reset repeats the first exactly.
    again = replay(comp, inputs, {"seed": 7, "cop_x_desired": 0.01, "cop_y_desired": -0.02})
    np.testing.assert_array_equal(again, runs["base"])
    comp.terminate()


def test_exported_controller_in_the_master(probe_fmu):
    def run(controller: Component) -> np.ndarray:
        from native_components import Clock

        m = Master(step=0.05, stop=2.0)
        m.add(Clock("clock"))
        m.add(controller)
        m.connect("clock.y", "probe.cop_x")
        m.set("probe.cop_valid", True)
        m.set("probe.seed", 11)
        obs = m.observe(["probe.target_LAnklePitch", "probe.target_RAnkleRoll"])
        assert m.run().status is Status.OK
        m.terminate()
        return obs.to_dataframe().to_numpy()

    with fmu_sources_on_path():
        native = resolve_controller("probe_controller:ProbeController")(name="probe")
    fmu = FMUComponent(probe_fmu, name="probe", kind="controller")
    np.testing.assert_allclose(run(fmu), run(native), rtol=0, atol=1e-12)


def test_export_to_a_folder_names_the_file(tmp_path):
    out = export_controller_fmu("hold", tmp_path / "fmus")
    assert out == tmp_path / "fmus" / "hold.fmu"
    assert [p.name for p in out.parent.iterdir()] == ["hold.fmu"]  # no temporaries left
    with zipfile.ZipFile(out) as zf:
        names = zf.namelist()
    assert "documentation/index.html" in names
    assert "resources/nao_controller_hold.py" in names
    md = read_model_description(str(out))
    assert md.coSimulation.modelIdentifier == "NaoController_hold"
    assert "nao-balance-harness" in md.generationTool


def test_unknown_controller_lists_the_known_ones(tmp_path):
    with pytest.raises(HarnessError, match=r"unknown controller 'nope'.*hold") as excinfo:
        export_controller_fmu("nope", tmp_path / "x.fmu")
    assert "\n" not in str(excinfo.value)
    assert not (tmp_path / "x.fmu").exists()


@pytest.mark.parametrize(
    ("spec", "words"),
    [
        ("no_such_module_here:Thing", "cannot import controller"),
        ("controller.hold:NoSuchClass", "cannot import controller"),
        ("harness.cosim.component:Component", "not a subclass of controller.base.Controller"),
    ],
)
def test_bad_controller_targets(tmp_path, spec, words):
    with pytest.raises(HarnessError, match=words) as excinfo:
        export_controller_fmu(spec, tmp_path / "x.fmu")
    assert "\n" not in str(excinfo.value)


def test_missing_project_file(tmp_path):
    with pytest.raises(HarnessError, match="does not exist"):
        export_controller_fmu("hold", tmp_path / "x.fmu", project_files=[tmp_path / "none.py"])


def test_validate_reports_problems_instead_of_raising(tmp_path, fmu_files):
    assert validate(tmp_path / "missing.fmu") == [f"{tmp_path / 'missing.fmu'}: no such file"]
    junk = tmp_path / "junk.fmu"
    junk.write_bytes(b"not a zip")
    assert validate(junk)
    # A valid FMU that is not a controller: clean alone, a list of problems as a controller.
    assert validate(fmu_files["lag"]) == []
    problems = validate(fmu_files["lag"], kind="controller")
    assert len(problems) == 1 and "lacks port 'cop_x'" in problems[0]


def test_export_leaves_no_stale_modules(hold_fmu):
    # The builder imported the slave script; a stale copy would shadow the one in the FMU.
    assert (
        "nao_controller_hold" not in sys.modules
        or Path(sys.modules["nao_controller_hold"].__file__).exists()
    )


def test_exported_fmu_runs_in_a_fresh_python_with_fmpy(probe_fmu, tmp_path):
    # Another host loop (FMPy's simulate_fmu) in a process that did not build the FMU: the
    # controller module must come from inside the FMU, the project from the installation.
    out = tmp_path / "result.npy"
    script = (
        "import sys, numpy as np\n"
        "from fmpy import simulate_fmu\n"
        "r = simulate_fmu(sys.argv[1], stop_time=0.5, output_interval=0.01,\n"
        "    start_values={'seed': 3, 'cop_valid': True, 'cop_x_desired': 0.01},\n"
        "    output=['target_LAnklePitch', 'target_RAnklePitch'])\n"
        "np.save(sys.argv[2], np.stack([r['target_LAnklePitch'], r['target_RAnklePitch']], 1))\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", script, str(probe_fmu), str(out)],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    got = np.load(out)
    with fmu_sources_on_path():
        probe = resolve_controller("probe_controller:ProbeController")
    zero_state = [[0.0] * 6 + [True]] * 50
    native = probe()
    native.instantiate()
    parameters = {"seed": 3, "cop_valid": True, "cop_x_desired": 0.01}
    want = replay(native, zero_state, parameters)
    outputs = native.names("output")
    columns = [outputs.index("target_LAnklePitch"), outputs.index("target_RAnklePitch")]
    np.testing.assert_allclose(got, want[:, columns], rtol=0, atol=1e-12)

"""FMUComponent: real FMUs (built at test time) through FMPy, against their exact behaviour."""

from __future__ import annotations

import logging
import math
import os
import stat
import zipfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
from conftest import rewrite_fmu
from native_components import Lag as NativeLag

from harness.common.errors import HarnessError
from harness.cosim.component import Causality, ComponentError, PortType, Status, Variability
from harness.cosim.export import validate
from harness.cosim.fmu import FMUComponent, extract_fmu
from harness.cosim.master import Master
from harness.cosim.spec import check_ports


def started(path: Path, name: str | None = None, **values: float) -> FMUComponent:
    comp = FMUComponent(path, name=name)
    comp.instantiate()
    comp.setup_experiment(0.0, 1.0)
    comp.enter_initialization()
    for port, value in values.items():
        comp.set_value(port, value)
    comp.exit_initialization()
    return comp


def one_line_error(excinfo: pytest.ExceptionInfo[BaseException], *words: str) -> str:
    text = str(excinfo.value)
    assert "\n" not in text, text
    for word in words:
        assert word in text, text
    return text


# ---- behaviour ------------------------------------------------------------------------------


def test_lag_gives_the_exact_sequence(fmu_files):
    k, a, y0, u = 2.0, 0.3, 1.0, 0.5
    lag = started(fmu_files["lag"], k=k, a=a, y0=y0)
    set_u, get_y = lag.make_setter(["u"]), lag.make_getter(["y"])
    got = [get_y()[0]]
    for n in range(30):
        set_u([u])
        assert lag.do_step(n * 0.01, 0.01) is Status.OK
        got.append(get_y()[0])
    want = [k * u + (y0 - k * u) * (1 - a) ** n for n in range(31)]
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-14)
    assert lag.time == pytest.approx(0.3)
    lag.terminate()


def test_source_is_its_function_of_time(fmu_files):
    src = started(fmu_files["source"], amplitude=2.0, frequency=0.5, offset=0.1)
    get = src.make_getter(["y"])
    assert get()[0] == pytest.approx(0.1)
    h = 0.05
    for n in range(20):
        src.do_step(n * h, h)
        t = (n + 1) * h
        assert get()[0] == pytest.approx(0.1 + 2.0 * math.sin(math.pi * t), abs=1e-12)
    src.terminate()


def test_gain_and_feedthrough_from_model_structure(fmu_files):
    gain = FMUComponent(fmu_files["gain"])
    lag = FMUComponent(fmu_files["lag"])
    src = FMUComponent(fmu_files["source"])
    assert gain.direct_feedthrough and gain.feedthrough == {"y": ("u",)}
    assert not lag.direct_feedthrough and lag.feedthrough == {"y": ()}
    assert not src.direct_feedthrough
    g = started(fmu_files["gain"], k=-3.0)
    g.set_value("u", 1.5)
    g.do_step(0.0, 0.1)
    assert g.get_value("y") == -4.5


def test_absent_dependencies_mean_every_input(fmu_files, tmp_path):
    # FMI 2.0: an output without a dependencies attribute depends on all inputs.
    fmu = rewrite_fmu(
        fmu_files["lag"], tmp_path / "lag.fmu", lambda x: x.replace(' dependencies=""', "")
    )
    comp = FMUComponent(fmu)
    assert comp.direct_feedthrough and comp.feedthrough == {"y": ("u",)}


def test_ports_from_the_model_description(fmu_files, hold_fmu):
    lag = FMUComponent(fmu_files["lag"], name="L")
    assert lag.name == "L"
    assert [p.name for p in lag.port_list] == ["u", "y", "k", "a", "y0"]
    assert [p.value_reference for p in lag.port_list] == [0, 1, 2, 3, 4]
    assert lag.names("parameter") == ["k", "a", "y0"]
    assert lag.names(Causality.INPUT) == ["u"]
    k = lag.port("k")
    assert (k.causality, k.variability, k.type, k.start) == (
        Causality.PARAMETER,
        Variability.TUNABLE,
        PortType.REAL,
        1.0,
    )
    with pytest.raises(KeyError, match="has no port 'nope'"):
        lag.port("nope")
    hold = FMUComponent(hold_fmu)
    assert hold.port("cop_x").unit == "m"
    assert hold.port("qd_ap").unit == "rad/s"
    assert hold.port("seed").type is PortType.INTEGER
    assert hold.port("cop_valid").type is PortType.BOOLEAN
    assert hold.port("cop_valid").start is False


def test_values_before_instantiate_are_kept_and_applied(fmu_files):
    lag = FMUComponent(fmu_files["lag"])
    lag.set_value("k", 4.0)
    assert lag.get_value("k") == 4.0
    assert lag.get_value("a") == 0.5  # the start value
    lag.instantiate()
    assert lag.get_value("k") == 4.0
    with pytest.raises(ComponentError, match="only inputs and parameters"):
        lag.set_value("y", 1.0)
    lag.terminate()


def test_mixed_types_batched_and_value_references_per_type(fmu_files, status_fmu):
    clock = started(fmu_files["clock"], t_stop=0.3)
    get = clock.make_getter(["done", "y"])
    for n in range(3):
        assert get() == [False, pytest.approx(0.1 * n)]
        clock.do_step(0.1 * n, 0.1)
    assert get() == [True, pytest.approx(0.3)]
    clock.terminate()

    # Real vr 0 (fail_at) and Integer vr 0 (status): FMI value references are per type.
    comp = started(status_fmu)
    assert comp.make_getter(["status", "fail_at"])() == [3, 0.005]
    comp.make_setter(["fail_at", "status"])([0.5, 2])
    assert comp.get_value("status") == 2 and comp.get_value("fail_at") == 0.5
    assert comp.get([1]) == [0.0]
    with pytest.raises(ComponentError, match="several types"):
        comp.get([0])
    comp.terminate()


def test_getter_before_instantiate_refuses_instead_of_crashing(fmu_files):
    lag = FMUComponent(fmu_files["lag"])
    get = lag.make_getter(["y"])
    with pytest.raises(ComponentError, match="not instantiated"):
        get()
    assert lag.do_step(0.0, 0.1) is Status.ERROR


# ---- extraction cache -------------------------------------------------------------------


def test_extraction_is_cached_by_content(fmu_files, tmp_path, fmu_cache):
    first = extract_fmu(fmu_files["lag"])
    assert first.parent == fmu_cache / "fmus"
    marker = first / "marker"
    marker.write_text("left by the test")
    assert extract_fmu(fmu_files["lag"]) == first
    assert marker.exists()  # not extracted again
    copy = tmp_path / "another-name.fmu"
    copy.write_bytes(fmu_files["lag"].read_bytes())
    assert extract_fmu(copy) == first  # keyed by content, not by name
    a, b = FMUComponent(fmu_files["lag"]), FMUComponent(copy)
    a.instantiate()
    b.instantiate()
    assert a.unzip_dir == b.unzip_dir == first
    a.terminate()
    b.terminate()
    assert extract_fmu(fmu_files["gain"]) != first
    assert not [p for p in first.parent.iterdir() if p.name.startswith(".")]


def test_concurrent_extractions_agree(fmu_files, tmp_path, monkeypatch):
    monkeypatch.setenv("NAO_HARNESS_CACHE", str(tmp_path / "cache"))
    with ThreadPoolExecutor(4) as pool:
        folders = set(pool.map(lambda _: extract_fmu(fmu_files["source"]), range(8)))
    assert len(folders) == 1
    (folder,) = folders
    assert (folder / "modelDescription.xml").is_file()
    assert [p.name for p in folder.parent.iterdir()] == [folder.name]  # no temporaries left


# ---- reset ------------------------------------------------------------------------------------


def test_reset_reuses_the_instance_with_identical_results(fmu_files):
    lag = FMUComponent(fmu_files["lag"])
    lag.instantiate()
    set_u, get_y = lag.make_setter(["u"]), lag.make_getter(["y"])

    def episode() -> list[float]:
        lag.setup_experiment(0.0, 1.0)
        lag.enter_initialization()
        lag.set_value("a", 0.2)
        lag.set_value("y0", -1.0)
        lag.exit_initialization()
        out = []
        for n in range(40):
            set_u([math.sin(0.3 * n)])
            assert lag.do_step(0.025 * n, 0.025) is Status.OK
            out.append(get_y()[0])
        return out

    first = episode()
    handle = lag._handle
    lag.reset()
    assert lag._handle is handle  # the same instance, not a new one
    assert lag.get_value("a") == 0.5 and lag.get_value("u") == 0.0  # start values again
    assert episode() == first
    lag.terminate()
    lag.terminate()  # idempotent


def test_master_runs_fmus_like_the_native_components(fmu_files):
    def loop(make) -> np.ndarray:
        m = Master(step=0.1, stop=2.0)
        m.add(make("A"))
        m.add(make("B"))
        m.connect("A.y", "B.u")
        m.connect("B.y", "A.u")
        for name, value in {"A.a": 0.3, "B.a": 0.6, "A.k": 0.8, "B.k": -1.5, "A.y0": 1.0}.items():
            m.set(name, value)
        obs = m.observe(["A.y", "B.y"])
        runs = []
        for _ in range(2):  # a second episode after reset reuses the FMU instances
            assert m.run().status is Status.OK
            runs.append(obs.to_dataframe()[["A.y", "B.y"]].to_numpy())
            m.reset()
        m.terminate()
        np.testing.assert_array_equal(runs[0], runs[1])
        return runs[0]

    native = loop(NativeLag)
    fmu = loop(lambda name: FMUComponent(fmu_files["lag"], name=name))
    np.testing.assert_allclose(fmu, native, rtol=0, atol=1e-15)


def test_master_stop_condition_on_a_boolean_fmu_output(fmu_files):
    m = Master(step=0.1, stop=1.0)
    clock = m.add(FMUComponent(fmu_files["clock"], name="clock"))
    m.set("clock.t_stop", 0.3)
    m.stop_when("clock.done")
    result = m.run()
    assert result.reason == "stop condition clock.done"
    assert result.steps == 3
    clock.terminate()


# ---- statuses ---------------------------------------------------------------------------------


def test_do_step_discard_is_a_status_with_the_fmus_message(fmu_files):
    comp = started(fmu_files["failing"], fail_at=0.03)
    statuses = [comp.do_step(0.01 * n, 0.01) for n in range(4)]
    assert statuses == [Status.OK, Status.OK, Status.OK, Status.DISCARD]
    assert comp.message == "failing on purpose at t=0.03"
    comp.reset()  # allowed after discard
    assert comp.message == ""
    comp.terminate()


def test_python_exception_in_the_fmu_is_fatal_not_a_crash(fmu_files):
    comp = started(fmu_files["raising"], fail_at=0.02)
    get = comp.make_getter(["y"])
    assert comp.do_step(0.0, 0.01) is Status.OK
    assert comp.do_step(0.01, 0.01) is Status.OK
    assert comp.do_step(0.02, 0.01) is Status.FATAL
    assert "raising on purpose at t=0.02" in comp.message
    assert "\n" not in comp.message
    # After fmi2Fatal nothing may reach the FMU again.
    assert comp.do_step(0.03, 0.01) is Status.FATAL
    with pytest.raises(ComponentError, match="fmi2Fatal") as excinfo:
        get()
    assert excinfo.value.status is Status.FATAL
    with pytest.raises(ComponentError, match="fmi2Fatal"):
        comp.get_value("y")
    with pytest.raises(ComponentError, match="fmi2Fatal"):
        comp.set_value("fail_at", 1.0)
    with pytest.raises(ComponentError, match="cannot be reset"):
        comp.reset()
    comp.terminate()


def test_master_reports_the_failing_fmu(status_fmu):
    # A discard without fmi2Terminated is a failure of the FMU.
    m = Master(step=0.01, stop=0.1)
    comp = m.add(FMUComponent(status_fmu, name="bad"))
    m.set("bad.fail_at", 0.05)
    m.set("bad.status", 2)
    result = m.run()
    assert result.status is Status.DISCARD
    assert result.failed_component == "bad"
    assert result.message == "bad: step at t=0.05 returns status 2"
    assert result.steps == 5
    comp.terminate()


def test_a_pythonfmu_step_returning_false_ends_the_run_like_fmpy(fmu_files):
    # pythonfmu turns do_step -> False into fmi2Discard with fmi2Terminated = true: FMPy's
    # simulate_fmu ends there cleanly, and so does the master, keeping the FMU's message.
    from fmpy import simulate_fmu

    m = Master(step=0.01, stop=0.1)
    comp = m.add(FMUComponent(fmu_files["failing"], name="bad"))
    m.set("bad.fail_at", 0.05)
    obs = m.observe(["bad.y"])
    result = m.run()
    comp.terminate()
    assert result.ok and result.status is Status.OK
    assert result.reason == "bad terminated the simulation"
    assert result.message == "failing on purpose at t=0.05"
    assert (result.time, result.steps, result.failed_component) == (pytest.approx(0.05), 5, "")
    peer = simulate_fmu(
        str(fmu_files["failing"]), stop_time=0.1, output_interval=0.01,
        start_values={"fail_at": 0.05},
    )  # fmt: skip
    df = obs.to_dataframe()
    assert df["time"].iloc[-1] == pytest.approx(peer["time"][-1])
    np.testing.assert_array_equal(df["bad.y"], peer["y"][: len(df)])


@pytest.mark.parametrize(
    ("status", "expected"),
    [(3, Status.ERROR), (2, Status.DISCARD), (4, Status.FATAL)],
)
def test_c_fmu_statuses_with_formatted_messages(status_fmu, status, expected):
    comp = started(status_fmu, status=status, fail_at=0.2)
    assert [comp.do_step(0.1 * n, 0.1) for n in range(2)] == [Status.OK, Status.OK]
    assert comp.do_step(0.2, 0.1) is expected
    assert comp.message == f"step at t=0.2 returns status {status}"
    assert comp.time == pytest.approx(0.2)  # the failed step did not advance time
    comp.terminate()


def test_c_fmu_error_reported_by_the_master(status_fmu):
    m = Master(step=0.1, stop=1.0)
    comp = m.add(FMUComponent(status_fmu, name="st"))
    m.set("st.fail_at", 0.4)
    result = m.run()
    assert result.status is Status.ERROR
    assert result.message == "st: step at t=0.4 returns status 3"
    assert result.time == pytest.approx(0.4)
    comp.terminate()


def test_warning_is_logged_and_the_run_goes_on(status_fmu, caplog):
    comp = started(status_fmu, status=1, fail_at=0.1)
    with caplog.at_level(logging.WARNING, logger="harness.cosim.fmu"):
        statuses = [comp.do_step(0.1 * n, 0.1) for n in range(4)]
    assert statuses == [Status.OK] + [Status.WARNING] * 3
    assert comp.get_value("y") == 4.0  # every step was done
    assert comp.time == pytest.approx(0.4)
    assert "step at t=0.1 returns status 1" in caplog.text
    comp.terminate()


# ---- bad files ------------------------------------------------------------------------------


def test_missing_fmu(tmp_path):
    path = tmp_path / "nothing.fmu"
    with pytest.raises(HarnessError) as excinfo:
        FMUComponent(path)
    one_line_error(excinfo, str(path), "does not exist")


@pytest.mark.parametrize("how", ["random bytes", "truncated", "empty"])
def test_corrupt_fmu(fmu_files, tmp_path, how):
    data = fmu_files["lag"].read_bytes()
    content = {
        "random bytes": np.random.default_rng(0).bytes(4096),
        "truncated": data[: len(data) // 2],
        "empty": b"",
    }[how]
    path = tmp_path / "broken.fmu"
    path.write_bytes(content)
    with pytest.raises(HarnessError) as excinfo:
        FMUComponent(path)
    one_line_error(excinfo, str(path), "not a zip archive")


def test_model_exchange_only_fmu(fmu_files, tmp_path):
    def to_model_exchange(xml: str) -> str:
        start = xml.index("<CoSimulation")
        end = xml.index("/>", start) + 2
        return xml[:start] + '<ModelExchange modelIdentifier="Lag"/>' + xml[end:]

    path = rewrite_fmu(fmu_files["lag"], tmp_path / "me.fmu", to_model_exchange)
    with pytest.raises(HarnessError) as excinfo:
        FMUComponent(path)
    one_line_error(excinfo, str(path), "no CoSimulation interface")


@pytest.mark.parametrize("version", ["1.0", "3.0"])
def test_other_fmi_versions(fmu_files, tmp_path, version):
    path = rewrite_fmu(
        fmu_files["lag"],
        tmp_path / "v.fmu",
        lambda x: x.replace('fmiVersion="2.0"', f'fmiVersion="{version}"'),
    )
    with pytest.raises(HarnessError) as excinfo:
        FMUComponent(path)
    one_line_error(excinfo, str(path), f"FMI {version}", "only FMI 2.0")


@pytest.mark.parametrize(
    "edit",
    [
        lambda x: x[: len(x) // 2],  # cut in the middle: not well-formed
        lambda x: x.replace('valueReference="1"', 'valueReference="one"'),
        lambda x: x.replace('index="2"', 'index="99"'),
    ],
    ids=["not-xml", "bad-value-reference", "bad-index"],
)
def test_model_description_that_does_not_parse(fmu_files, tmp_path, edit):
    path = rewrite_fmu(fmu_files["lag"], tmp_path / "bad.fmu", edit)
    with pytest.raises(HarnessError) as excinfo:
        FMUComponent(path)
    one_line_error(excinfo, str(path), "modelDescription.xml does not parse")


def test_archive_without_model_description(tmp_path):
    path = tmp_path / "nomd.fmu"
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("resources/readme.txt", "hello")
    with pytest.raises(HarnessError) as excinfo:
        FMUComponent(path)
    one_line_error(excinfo, str(path), "no modelDescription.xml")


def _with_member(src: Path, dst: Path, info: zipfile.ZipInfo, data: bytes) -> Path:
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            zout.writestr(item, zin.read(item))
        zout.writestr(info, data)
    return dst


@pytest.mark.parametrize(
    ("member", "mode"),
    [
        ("../evil.txt", 0),
        ("resources/../../evil.txt", 0),
        ("/tmp/evil.txt", 0),
        ("C:/evil.txt", 0),
        ("resources\\..\\..\\evil.txt", 0),
        ("resources/link", stat.S_IFLNK | 0o777),
    ],
)
def test_archive_member_outside_its_folder(fmu_files, tmp_path, fmu_cache, member, mode):
    info = zipfile.ZipInfo(member)
    if mode:
        info.external_attr = mode << 16
    path = _with_member(fmu_files["lag"], tmp_path / "evil.fmu", info, b"../../../etc/passwd")
    before = set((fmu_cache / "fmus").iterdir()) if (fmu_cache / "fmus").exists() else set()
    with pytest.raises(HarnessError) as excinfo:
        FMUComponent(path)
    one_line_error(excinfo, str(path), repr(member))
    with pytest.raises(HarnessError):
        extract_fmu(path)
    after = set((fmu_cache / "fmus").iterdir()) if (fmu_cache / "fmus").exists() else set()
    assert after == before  # nothing extracted
    assert not (tmp_path / "evil.txt").exists()


def test_fmu_without_a_binary_for_this_platform(fmu_files, tmp_path):
    path = tmp_path / "nobin.fmu"
    with zipfile.ZipFile(fmu_files["lag"]) as zin, zipfile.ZipFile(path, "w") as zout:
        for item in zin.infolist():
            if not item.filename.startswith("binaries/"):
                zout.writestr(item, zin.read(item))
    comp = FMUComponent(path)  # the description is fine
    with pytest.raises(HarnessError) as excinfo:
        comp.instantiate()
    one_line_error(excinfo, str(path), "no binary for this platform")


# ---- spec ---------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("edit", "words"),
    [
        (lambda x: x.replace('name="cop_y"', 'name="cop_y_renamed"'), ["lacks port 'cop_y'"]),
        (
            lambda x: x.replace(
                'name="cop_valid" valueReference="6" causality="input"',
                'name="cop_valid" valueReference="6" causality="output"',
            ),
            ["'cop_valid' is output", "requires input"],
        ),
        (
            lambda x: x.replace(
                '<Real start="0.0" unit="rad/s" />', '<Real start="0.0" unit="deg/s" />', 1
            ),
            ["'qd_ap' has unit 'deg/s'", "requires 'rad/s'"],
        ),
        (
            lambda x: x.replace('<Integer start="0" min="0" />', '<Real start="0.0" />'),
            ["'seed' is Real", "requires Integer"],
        ),
    ],
    ids=["missing-port", "wrong-causality", "wrong-unit", "wrong-type"],
)
def test_fmu_that_breaks_the_controller_spec(hold_fmu, tmp_path, edit, words):
    path = rewrite_fmu(hold_fmu, tmp_path / "broken-controller.fmu", edit)
    comp = FMUComponent(path, name="ctl")  # fine without a kind
    with pytest.raises(HarnessError) as excinfo:
        check_ports(comp.name, {p.name: p for p in comp.port_list}, "controller")
    one_line_error(excinfo, "controller.xml", *words)
    with pytest.raises(HarnessError) as excinfo:
        comp.check_spec("controller")
    one_line_error(excinfo, *words)
    with pytest.raises(HarnessError):
        FMUComponent(path, name="ctl", kind="controller")
    m = Master(step=0.01, stop=0.1)
    comp.kind = "controller"
    m.add(comp)
    with pytest.raises(HarnessError):
        m.build()  # the master checks the kind of every component
    assert any(words[0] in p for p in validate(path, kind="controller"))


def test_test_fmus_validate_clean(fmu_files, status_fmu):
    for name, path in {**fmu_files, "status": status_fmu}.items():
        assert validate(path) == [], name


def test_cache_env_var_names_the_folder(fmu_files, tmp_path, monkeypatch):
    monkeypatch.setenv("NAO_HARNESS_CACHE", str(tmp_path / "elsewhere"))
    folder = extract_fmu(fmu_files["gain"])
    assert folder.parent == tmp_path / "elsewhere" / "fmus"
    assert os.path.isfile(folder / "modelDescription.xml")

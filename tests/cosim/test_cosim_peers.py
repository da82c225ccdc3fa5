"""The master against libcosim (libcosimpy), a fixed-step Jacobi master, on compiled C FMUs:
where the semantics match, the recorded values are the same bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from harness.cosim.fmu import FMUComponent
from harness.cosim.master import Master

libcosimpy = pytest.importorskip("libcosimpy")

# libcosim keeps time in integer nanoseconds and hands t = n * h_ns / 1e9 to the FMUs, the
# master t = start + n * h: a step that is a power of two makes both exact, so that a source
# that depends on time gets the same arguments in both.
H = 0.125
STEPS = 30
CHAIN = {"src": "csource", "lag": "clag", "gain": "cgain"}
PARAMETERS = {
    "src.amplitude": 1.5,
    "src.frequency": 0.7,
    "lag.k": 2.0,
    "lag.a": 0.3,
    "gain.k": -3.0,
}
OUTPUTS = {"src": "y", "lag": "y", "gain": "y"}


def libcosim_series(paths, names, connections, parameters, observed, steps):
    """Run libcosim; return {variable: samples at steps 0..steps}."""
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.ERROR)
    execution = CosimExecution.from_step_size(step_size=round(H * 1e9))
    index, refs = {}, {}
    for name, kind in names.items():
        index[name] = execution.add_local_slave(
            CosimLocalSlave(fmu_path=str(paths[kind]), instance_name=name)
        )
        refs[name] = {v.name.decode(): v.reference for v in execution.slave_variables(index[name])}
    for variable, value in parameters.items():
        name, port = variable.split(".")
        execution.real_initial_value(index[name], refs[name][port], value)
    for source, target in connections:
        (s, sp), (d, dp) = source.split("."), target.split(".")
        execution.connect_real_variables(index[s], refs[s][sp], index[d], refs[d][dp])
    observer = CosimObserver.create_time_series()
    execution.add_observer(observer)
    for variable in observed:
        name, port = variable.split(".")
        observer.start_time_series(index[name], refs[name][port], CosimVariableType.REAL)
    assert execution.step(steps)
    out = {}
    for variable in observed:
        name, port = variable.split(".")
        i, r = index[name], refs[name][port]
        # libcosimpy trims its sample arrays at the zeros of the step numbers, step 0
        # included: read step 0 with a two-sample window, then steps 1..n.
        first = observer.time_series_real_samples(i, r, from_step=0, sample_count=2)[2]
        rest = observer.time_series_real_samples(i, r, from_step=1, sample_count=steps)[2]
        out[variable] = np.array(first[:1] + rest)
    return out


def master_series(paths, names, connections, parameters, observed, steps):
    m = Master(step=H, stop=steps * H, algorithm="jacobi")
    for name, kind in names.items():
        m.add(FMUComponent(paths[kind], name=name))
    for source, target in connections:
        m.connect(source, target)
    for variable, value in parameters.items():
        m.set(variable, value)
    obs = m.observe(observed)
    assert m.run().ok
    m.terminate()
    df = obs.to_dataframe()
    return {v: df[v].to_numpy() for v in observed}


def test_jacobi_chain_is_bit_identical_to_libcosim(c_fmus):
    connections = [("src.y", "lag.u"), ("lag.y", "gain.u")]
    observed = [f"{n}.{p}" for n, p in OUTPUTS.items()]
    ours = master_series(c_fmus, CHAIN, connections, PARAMETERS, observed, STEPS)
    peer = libcosim_series(c_fmus, CHAIN, connections, PARAMETERS, observed, STEPS)
    for variable in observed:
        assert len(ours[variable]) == STEPS + 1
        np.testing.assert_array_equal(ours[variable], peer[variable], err_msg=variable)
    assert np.abs(ours["gain.y"]).max() > 1.0  # the chain carried something


@pytest.mark.parametrize("order", [("ft2", "ft1", "src"), ("src", "ft1", "ft2")])
def test_initial_values_through_feedthrough_match_libcosim_in_any_order(c_fmus, order):
    names = {name: "feedthrough" for name in order}
    connections = [("src.real_out", "ft1.real_in"), ("ft1.real_out", "ft2.real_in")]
    parameters = {"src.real_in": 2.0}
    observed = ["src.real_out", "ft1.real_out", "ft2.real_out"]
    ours = master_series(c_fmus, names, connections, parameters, observed, 3)
    peer = libcosim_series(c_fmus, names, connections, parameters, observed, 3)
    assert ours["ft2.real_out"][0] == peer["ft2.real_out"][0] == 2.0
    for variable in observed:
        np.testing.assert_array_equal(ours[variable], peer[variable], err_msg=variable)

"""Per-step cost of the co-simulation master, like for like against bare loops and libcosimpy.

One system, a chain ``src.y -> lag.u``, ``lag.y -> gain.u`` (a sine source, a discrete lag, a
static gain), stepped with the Jacobi scheme (every component reads the outputs of t, then
all step), the scheme of libcosim's fixed-step algorithm, so that every variant does the same
work: three ``doStep``, two reads and two writes of one Real per step, in the same order.

The FMUs are the compiled C FMUs of ``tests/fmu_sources`` (``csource``, ``clag``, ``cgain``),
built here with the tests' own toolchain (``tests/c_fmus.py``: the host C compiler and FMPy's
FMI headers). Compiled FMUs cost a fraction of a microsecond per call and take no GIL, so the
rows measure the masters, not the FMUs (pythonfmu FMUs would add 7-9 us per step and the GIL
hand-offs would penalise libcosim's worker threads).

Variants (``observer``: the three outputs recorded at every step, or none):

* ``bare-ctypes``: a hand-written Jacobi loop calling the FMI functions directly with
  preallocated buffers: the floor, the FMUs' own cost;
* ``bare-fmpy``: the same loop with FMPy's ``FMU2Slave`` API (what a user writes without a
  master);
* ``master jacobi`` / ``master jacobi + observer``: :class:`harness.cosim.master.Master` with the
  FMUs as :class:`harness.cosim.fmu.FMUComponent`, without and with an :class:`Observer` of the
  three outputs;
* ``master gauss-seidel``: the master's default scheme (a different delay on the chain: not
  like for like, listed for reference);
* ``libcosimpy`` / ``libcosimpy + observer``: libcosim's fixed-step Jacobi on the same files,
  without an observer and with its time-series observer on the three outputs;
* ``bare-native`` / ``master-native``: the same chain as native components (what the master
  costs when the components cost almost nothing; Gauss-Seidel).

The step is h = 2**-9 s (about 2 ms), so that t is exact both in the master (``start + n h``) and in
libcosim (integer nanoseconds): every Jacobi variant then ends with the same ``gain.y`` bit
for bit, which is checked. Each variant is run ``--repeat`` times; the best run gives the
per-step time (the least disturbed by the machine), the median is reported too. Results are
printed and written to a CSV (``--out``, default ``results/benchmarks/master_overhead.csv``).

Usage::

    python benchmarks/master_overhead.py --steps 20000 --repeat 5
"""

from __future__ import annotations

import argparse
import ctypes
import math
import os
import platform
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parent.parent
# 2**-9 s = 1953125 ns: exact in binary and in libcosim's integer nanoseconds.
H = 2.0**-9

# Parameters of the chain (start values of the FMUs are overridden with these).
AMPLITUDE, FREQUENCY = 1.0, 2.0
LAG_K, LAG_A = 2.0, 0.1
GAIN_K = -3.0


# ---- the FMUs -------------------------------------------------------------------------------


def build_fmus(folder: Path) -> dict[str, Path]:
    """The C FMUs of the tests, compiled by the tests' own build module (tests/c_fmus.py)."""
    sys.path.insert(0, str(ROOT / "tests"))
    from c_fmus import build_c_fmu

    return {kind: build_c_fmu(kind, folder) for kind in ("csource", "clag", "cgain")}


# ---- native components of the same behaviour ----------------------------------------------


def native_components() -> tuple:
    from harness.cosim.component import Component, Port, Status

    class Source(Component):
        direct_feedthrough = False
        ports = (
            Port("y", "output"),
            Port("amplitude", "parameter", start=1.0),
            Port("frequency", "parameter", start=1.0),
        )

        def do_step(self, t: float, h: float) -> Status:
            v = self.values
            v[0] = v[1] * math.sin(2.0 * math.pi * v[2] * (t + h))
            return Status.OK

    class Lag(Component):
        direct_feedthrough = False
        ports = (
            Port("u", "input"),
            Port("y", "output"),
            Port("k", "parameter", start=1.0),
            Port("a", "parameter", start=0.5),
        )

        def do_step(self, t: float, h: float) -> Status:
            v = self.values
            v[1] = v[1] + v[3] * (v[2] * v[0] - v[1])
            return Status.OK

    class Gain(Component):
        direct_feedthrough = True
        ports = (Port("u", "input"), Port("y", "output"), Port("k", "parameter", start=1.0))

        def do_step(self, t: float, h: float) -> Status:
            v = self.values
            v[1] = v[2] * v[0]
            return Status.OK

    return Source, Lag, Gain


PARAMETERS = {
    "src.amplitude": AMPLITUDE,
    "src.frequency": FREQUENCY,
    "lag.k": LAG_K,
    "lag.a": LAG_A,
    "gain.k": GAIN_K,
}


# ---- variants: each returns (seconds per step, final gain.y) ------------------------------


def run_master(
    components: list, steps: int, algorithm: str, observe: bool = False
) -> tuple[float, float]:
    from harness.cosim.master import Master

    m = Master(step=H, stop=steps * H, algorithm=algorithm)
    for c in components:
        m.add(c)
    m.connect("src.y", "lag.u")
    m.connect("lag.y", "gain.u")
    for name, value in PARAMETERS.items():
        m.set(name, value)
    if observe:
        m.observe(["src.y", "lag.y", "gain.y"])
    m.initialize()  # not timed: instantiation and initialisation
    t0 = time.perf_counter()
    result = m.run()
    elapsed = time.perf_counter() - t0
    assert result.ok, result
    y = m.components["gain"].get_value("y")
    m.terminate()
    return elapsed / steps, y


def master_native(steps: int, paths: dict[str, Path]) -> tuple[float, float]:
    Source, Lag, Gain = native_components()
    return run_master([Source("src"), Lag("lag"), Gain("gain")], steps, "gauss-seidel")


def master_fmu(
    algorithm: str, observe: bool = False
) -> Callable[[int, dict[str, Path]], tuple[float, float]]:
    def run(steps: int, paths: dict[str, Path]) -> tuple[float, float]:
        from harness.cosim.fmu import FMUComponent

        comps = [FMUComponent(paths[kind], name=name) for name, kind in _NAMES.items()]
        return run_master(comps, steps, algorithm, observe)

    return run


_NAMES = {"src": "csource", "lag": "clag", "gain": "cgain"}


def bare_native(steps: int, paths: dict[str, Path]) -> tuple[float, float]:
    Source, Lag, Gain = native_components()
    src, lag, gain = Source("src"), Lag("lag"), Gain("gain")
    for comp in (src, lag, gain):
        comp.instantiate()
        comp.setup_experiment(0.0, steps * H)
        comp.enter_initialization()
    src.values[1], src.values[2] = AMPLITUDE, FREQUENCY
    lag.values[2], lag.values[3] = LAG_K, LAG_A
    gain.values[2] = GAIN_K
    for comp in (src, lag, gain):
        comp.exit_initialization()
    sv, lv, gv = src.values, lag.values, gain.values
    t0 = time.perf_counter()
    for n in range(steps):
        t = n * H
        src.do_step(t, H)
        lv[0] = sv[0]
        lag.do_step(t, H)
        gv[0] = lv[1]
        gain.do_step(t, H)
    return (time.perf_counter() - t0) / steps, gv[1]


def _fmpy_slaves(paths: dict[str, Path]) -> tuple[dict, dict]:
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    slaves, vrs = {}, {}
    for name, kind in _NAMES.items():
        md = read_model_description(str(paths[kind]))
        fmu = FMU2Slave(
            guid=md.guid,
            modelIdentifier=md.coSimulation.modelIdentifier,
            unzipDirectory=extract(str(paths[kind])),
            instanceName=name,
        )
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        slaves[name] = fmu
        vrs[name] = {v.name: v.valueReference for v in md.modelVariables}
    for variable, value in PARAMETERS.items():
        name, port = variable.split(".")
        slaves[name].setReal([vrs[name][port]], [value])
    for fmu in slaves.values():
        fmu.exitInitializationMode()
    return slaves, vrs


def _free(slaves: dict) -> None:
    for fmu in slaves.values():
        fmu.terminate()
        fmu.freeInstance()


def bare_fmpy(steps: int, paths: dict[str, Path]) -> tuple[float, float]:
    slaves, vrs = _fmpy_slaves(paths)
    src, lag, gain = slaves["src"], slaves["lag"], slaves["gain"]
    src_y, lag_u, lag_y = [vrs["src"]["y"]], [vrs["lag"]["u"]], [vrs["lag"]["y"]]
    gain_u = [vrs["gain"]["u"]]
    t0 = time.perf_counter()
    for n in range(steps):
        t = n * H
        a, b = src.getReal(src_y), lag.getReal(lag_y)  # Jacobi: the outputs of t first
        lag.setReal(lag_u, a)
        gain.setReal(gain_u, b)
        src.doStep(t, H)
        lag.doStep(t, H)
        gain.doStep(t, H)
    elapsed = time.perf_counter() - t0
    y = gain.getReal([vrs["gain"]["y"]])[0]
    _free(slaves)
    return elapsed / steps, y


def bare_ctypes(steps: int, paths: dict[str, Path]) -> tuple[float, float]:
    slaves, vrs = _fmpy_slaves(paths)
    one = ctypes.c_double * 1
    vr = ctypes.c_uint * 1
    # Prototypes without argtypes, every argument a ready ctypes object: the cheapest
    # call ctypes offers (FMUComponent's hot path calls the FMU the same way).
    raw = ctypes.CFUNCTYPE(ctypes.c_int)

    def address(f: object) -> int:
        return ctypes.cast(f, ctypes.c_void_p).value

    calls = {}
    for name, fmu in slaves.items():
        d = fmu.dll
        calls[name] = (
            ctypes.c_void_p(fmu.component),
            raw(address(d.fmi2DoStep)),
            raw(address(d.fmi2GetReal)),
            raw(address(d.fmi2SetReal)),
        )
    n1, dh, double = ctypes.c_size_t(1), ctypes.c_double(H), ctypes.c_double
    (hs, step_s, get_s, _), (hl, step_l, get_l, set_l), (hg, step_g, _, set_g) = (
        calls["src"],
        calls["lag"],
        calls["gain"],
    )
    src_y, lag_u, lag_y = vr(vrs["src"]["y"]), vr(vrs["lag"]["u"]), vr(vrs["lag"]["y"])
    gain_u = vr(vrs["gain"]["u"])
    buf_a, buf_b = one(), one()
    t0 = time.perf_counter()
    for n in range(steps):
        t = double(n * H)
        get_s(hs, src_y, n1, buf_a)  # Jacobi: the outputs of t first
        get_l(hl, lag_y, n1, buf_b)
        set_l(hl, lag_u, n1, buf_a)
        set_g(hg, gain_u, n1, buf_b)
        step_s(hs, t, dh, 1)
        step_l(hl, t, dh, 1)
        step_g(hg, t, dh, 1)
    elapsed = time.perf_counter() - t0
    y = slaves["gain"].getReal([vrs["gain"]["y"]])[0]
    _free(slaves)
    return elapsed / steps, y


def libcosim(observe: bool) -> Callable[[int, dict[str, Path]], tuple[float, float]]:
    def run(steps: int, paths: dict[str, Path]) -> tuple[float, float]:
        from libcosimpy.CosimEnums import CosimVariableType
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimObserver import CosimObserver
        from libcosimpy.CosimSlave import CosimLocalSlave

        log_output_level(CosimLogLevel.ERROR)
        execution = CosimExecution.from_step_size(step_size=round(H * 1e9))  # nanoseconds
        index = {}
        for name, kind in _NAMES.items():
            index[name] = execution.add_local_slave(
                CosimLocalSlave(fmu_path=str(paths[kind]), instance_name=name)
            )
        refs = {
            name: {v.name.decode(): v.reference for v in execution.slave_variables(i)}
            for name, i in index.items()
        }
        for variable, value in PARAMETERS.items():
            name, port = variable.split(".")
            execution.real_initial_value(index[name], refs[name][port], value)
        src, lag, gain = index["src"], index["lag"], index["gain"]
        execution.connect_real_variables(src, refs["src"]["y"], lag, refs["lag"]["u"])
        execution.connect_real_variables(lag, refs["lag"]["y"], gain, refs["gain"]["u"])
        series = None
        if observe:
            series = CosimObserver.create_time_series()
            execution.add_observer(series)
            for name in _NAMES:
                series.start_time_series(index[name], refs[name]["y"], CosimVariableType.REAL)
        # The first step instantiates and initialises the FMUs: not timed, but counted, so
        # that the run has as many steps as the others and ends with the same value.
        if not execution.step(1):
            raise RuntimeError("libcosim could not take the first step")
        rest = max(steps - 1, 1)
        t0 = time.perf_counter()
        ok = execution.step(rest)
        elapsed = time.perf_counter() - t0
        if not ok:
            raise RuntimeError(f"libcosim stepping failed (status {execution.status()})")
        y = math.nan  # without an observer libcosim gives no value back
        if series is not None:
            samples = series.time_series_real_samples(
                gain, refs["gain"]["y"], from_step=1 + rest, sample_count=1
            )
            y = samples[2][0]
        return elapsed / rest, y

    return run


VARIANTS: dict[str, Callable[[int, dict[str, Path]], tuple[float, float]]] = {
    "bare-ctypes": bare_ctypes,
    "bare-fmpy": bare_fmpy,
    "master jacobi": master_fmu("jacobi"),
    "master jacobi + observer": master_fmu("jacobi", observe=True),
    "master gauss-seidel": master_fmu("gauss-seidel"),
    "libcosimpy": libcosim(observe=False),
    "libcosimpy + observer": libcosim(observe=True),
    "bare-native": bare_native,
    "master-native": master_native,
}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=20000, help="steps per run (h = 2**-9 s)")
    parser.add_argument("--repeat", type=int, default=5, help="runs per variant (best counts)")
    parser.add_argument(
        "--out",
        type=Path,
        default=ROOT / "results" / "benchmarks" / "master_overhead.csv",
        help="CSV file to write",
    )
    args = parser.parse_args(argv)
    if args.steps < 1 or args.repeat < 1:
        parser.error("--steps and --repeat must be >= 1")

    with tempfile.TemporaryDirectory(prefix="master-overhead-") as tmp:
        # FMUs are built and extracted here, never in the user's cache.
        os.environ["NAO_HARNESS_CACHE"] = str(Path(tmp) / "cache")
        paths = build_fmus(Path(tmp))
        rows = []
        for name, variant in VARIANTS.items():
            try:
                runs = [variant(args.steps, paths) for _ in range(args.repeat)]
            except Exception as e:  # report a peer that cannot run, do not hide it
                print(f"{name}: failed: {type(e).__name__}: {e}", file=sys.stderr)
                rows.append({"variant": name, "error": f"{type(e).__name__}: {e}"})
                continue
            per_step = [seconds * 1e6 for seconds, _ in runs]
            rows.append(
                {
                    "variant": name,
                    "steps": args.steps,
                    "repeat": args.repeat,
                    "best_us_per_step": min(per_step),
                    "median_us_per_step": statistics.median(per_step),
                    "final_gain_y": runs[-1][1],
                    "error": "",
                }
            )

    table = pd.DataFrame(rows).set_index("variant")
    best = table["best_us_per_step"]

    def ratio(a: str, b: str) -> float:
        return float(best.get(a, math.nan) / best.get(b, math.nan))

    table["ratio_to_bare_ctypes"] = best / best.get("bare-ctypes", math.nan)
    table["ratio_to_libcosimpy_observer"] = best / best.get("libcosimpy + observer", math.nan)
    table["python"] = platform.python_version()
    table["machine"] = platform.machine()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    table.reset_index().to_csv(args.out, index=False)

    with pd.option_context("display.width", 120, "display.float_format", "{:.3f}".format):
        print(table[["best_us_per_step", "median_us_per_step", "final_gain_y"]])
    # Like for like, every Jacobi variant that returns a value ends at the same gain.y.
    jacobi = ["bare-ctypes", "bare-fmpy", "master jacobi", "master jacobi + observer"]
    jacobi.append("libcosimpy + observer")
    finals = {v: table["final_gain_y"].get(v, math.nan) for v in jacobi}
    same = len({float(y) for y in finals.values() if not math.isnan(y)}) == 1
    print()
    print(f"Jacobi variants end with the same gain.y bit for bit: {'yes' if same else finals}")
    jo, lo = "master jacobi + observer", "libcosimpy + observer"
    mj = "master jacobi"
    lines = [
        ("master jacobi + observer / libcosimpy + observer", ratio(jo, lo), "  (goal <= 1)"),
        ("master jacobi / libcosimpy (no observers)", ratio(mj, "libcosimpy"), ""),
        ("master jacobi / bare ctypes floor", ratio(mj, "bare-ctypes"), "  (goal <= 2)"),
        ("master jacobi / bare FMPy loop", ratio(mj, "bare-fmpy"), ""),
        ("master (native) / bare native loop", ratio("master-native", "bare-native"), ""),
    ]
    for label, value, goal in lines:
        print(f"{label:<49}: {value:.2f}{goal}")
    overhead = best.get("master jacobi", math.nan) - best.get("bare-ctypes", math.nan)
    print(f"master's own time per step (minus the FMI calls): {overhead:.2f} us")
    print(f"written to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

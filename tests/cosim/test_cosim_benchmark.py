"""``benchmarks/master_overhead.py`` runs like for like: the same rows, the same final value."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import pandas as pd
import pytest
from c_fmus import c_compiler

BENCHMARK = Path(__file__).resolve().parents[2] / "benchmarks" / "master_overhead.py"

pytest.importorskip("libcosimpy")


def test_master_overhead_compares_like_for_like(tmp_path, monkeypatch, capsys):
    if c_compiler() is None:
        pytest.skip("no C compiler to build the C test FMUs")
    monkeypatch.setenv("NAO_HARNESS_CACHE", str(tmp_path / "cache"))
    spec = importlib.util.spec_from_file_location("master_overhead", BENCHMARK)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    out = tmp_path / "overhead.csv"
    assert module.main(["--steps", "200", "--repeat", "1", "--out", str(out)]) == 0
    table = pd.read_csv(out).set_index("variant")
    jacobi = [
        "bare-ctypes",
        "bare-fmpy",
        "master jacobi",
        "master jacobi + observer",
        "libcosimpy + observer",
    ]
    assert set(jacobi) | {"libcosimpy", "master gauss-seidel"} <= set(table.index)
    assert table["error"].isna().all(), table["error"]  # no variant failed
    finals = table.loc[jacobi, "final_gain_y"].tolist()
    assert len(set(finals)) == 1 and not math.isnan(finals[0])  # bit for bit, every peer
    assert table.loc["master gauss-seidel", "final_gain_y"] != finals[0]  # another scheme
    assert "Jacobi variants end with the same gain.y bit for bit: yes" in capsys.readouterr().out

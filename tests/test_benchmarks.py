"""Every script in benchmarks/ runs at its tiny size: a changed API breaks a test, not a table.

A smoke test, not a benchmark: each script's ``main(["--tiny"])`` runs in this
process (its imports are paid once) and must print its table; no figure is
checked, since they mean nothing at that size. A new script needs a ``--tiny``
mode to pass.
"""

from __future__ import annotations

import importlib.util
import sys
import tempfile
from pathlib import Path

import pytest

from tests.fmu.native_tools import require_c_compiler

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"
SCRIPTS = sorted(BENCHMARKS.glob("bench_*.py"))

#: What a script needs beyond the package, checked before it runs.
NEEDS = {
    "bench_codegen": require_c_compiler,
    "bench_fmu": require_c_compiler,
    "bench_fmu_isolation": require_c_compiler,
}


def test_there_are_benchmarks_to_run():
    assert len(SCRIPTS) >= 11, SCRIPTS


@pytest.mark.parametrize("script", SCRIPTS, ids=[s.stem for s in SCRIPTS])
def test_a_benchmark_runs_at_its_tiny_size_and_prints_its_table(
    script, capsys, monkeypatch, tmp_path
):
    if script.stem in NEEDS:
        NEEDS[script.stem]()
    monkeypatch.setattr(sys, "dont_write_bytecode", True)  # no __pycache__ in the checkout
    monkeypatch.setattr(sys, "path", [str(BENCHMARKS), *sys.path])  # the scripts import each other
    monkeypatch.setenv("BLOCKS_CACHE_DIR", str(tmp_path / "cache"))  # a script may set its own
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))  # the scripts' temporary folders,
    monkeypatch.setenv("TMPDIR", str(tmp_path))  # and their processes', go with the test's
    spec = importlib.util.spec_from_file_location(f"smoke_{script.stem}", script)
    module = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, spec.name, module)  # what dataclasses look a module up by
    spec.loader.exec_module(module)
    returned = module.main(["--tiny"])
    assert returned in (None, 0)
    printed = capsys.readouterr().out
    assert len(printed.strip().splitlines()) >= 3, printed

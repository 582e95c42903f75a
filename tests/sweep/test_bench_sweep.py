"""benchmarks/bench_sweep.py runs at a tiny size (a smoke test: it runs and prints its
figures, nothing timed is asserted), so that a changed API breaks a test, not the docs."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_sweep.py"


def test_the_sweep_benchmark_runs_tiny(tmp_path):
    env = {**os.environ, "TMPDIR": str(tmp_path), "DASK_TEMPORARY_DIRECTORY": str(tmp_path)}
    out = subprocess.run(
        [sys.executable, str(SCRIPT), "--tiny", "--quick", "--workers", "1"],
        capture_output=True,
        text=True,
        env=env,
        timeout=1800,
    )
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[0].startswith("Figure 1, 1 s per member, 64 members in 4 chunks of 16")
    assert any(line.startswith("1. hand numba, 64 runs on 1 process: ") for line in lines)
    chunk = next(line for line in lines if line.startswith("2. one chunk of 16"))
    assert "MB at most; before: " in chunk
    assert any("metrics now vs before: bit-equal but none" in line for line in lines)
    assert any(line.startswith("4. sweep, 1 worker: ") for line in lines)
    assert not list(tmp_path.iterdir())  # the benchmark's folders are removed

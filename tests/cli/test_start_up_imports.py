"""What ``blocks check``, ``blocks list`` and a warm ``blocks run`` import: nothing they do not use.

python-control (with scipy.signal, scipy.stats and matplotlib.pyplot: about two seconds of
CPU), scipy.linalg (a third of a second), the solver's tables (scipy.integrate) and numba
are imported when a block runs or is analysed, not when the library loads or a diagram is
checked: the Figure 1 filters hand their matrices to ``lti`` (``Matrices``), which samples
them with scipy.linalg alone when they first run and keeps the sampled matrices in the
compile cache, so a second run of Figure 1 imports neither python-control nor
scipy.linalg, and numba only on the compiled engine. Checked by what a fresh process has
imported, not by timing it.
"""

from __future__ import annotations

import json
import math
import os
import resource
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
HEAVY = (
    "control",
    "scipy.signal",
    "scipy.integrate",
    "scipy.linalg",
    "matplotlib.pyplot",
    "numba",
)

PROBE = """
import json, sys
from blocks.cli.main import main
try:
    code = main(sys.argv[1:])
except SystemExit as exc:
    code = exc.code
print(json.dumps({"code": code, "heavy": [m for m in %r if m in sys.modules]}))
"""


def imported_by(*argv: str, timeout: float = 120) -> dict:
    done = subprocess.run(
        [sys.executable, "-c", PROBE % (HEAVY,), *argv],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=timeout,
        check=False,
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_checking_a_diagram_without_lti_blocks_imports_none_of_the_heavy_packages():
    seen = imported_by("check", "diagrams/pid_lookup.yaml")
    assert seen == {"code": 0, "heavy": []}


def test_checking_figure1_imports_none_of_them():
    seen = imported_by("check", "diagrams/figure1.yaml")
    assert seen == {"code": 0, "heavy": []}


def test_listing_the_block_types_imports_none_of_them():
    seen = imported_by("list")
    assert seen == {"code": 0, "heavy": []}


def run_figure1(out: Path, *options: str) -> list[str]:
    return ["run", "diagrams/figure1.yaml", "--no-plots", "--out", str(out), *options]


@pytest.fixture(scope="module")
def warm_figure1(tmp_path_factory):
    """Figure 1 run once on each engine: its program and sampled matrices are in the cache."""
    out = tmp_path_factory.mktemp("warm") / "results"
    for engine in ("compiled", "python"):
        # the compiled engine's first compile: seconds of CPU, more on a loaded machine
        seen = imported_by(*run_figure1(out, "--duration", "0.1", "--engine", engine), timeout=900)
        assert seen["code"] == 0
    return out


def test_a_warm_run_on_the_python_engine_imports_none_of_them(warm_figure1):
    """No python-control and no scipy.linalg (the sampled matrices are kept), no numba."""
    seen = imported_by(*run_figure1(warm_figure1, "--duration", "0.1", "--engine", "python"))
    assert seen == {"code": 0, "heavy": []}


#: What the compiled engine imports: numba, and scipy.linalg, which numba's machine-code
#: loader imports itself (numba.np.arraymath uses scipy.linalg.cython_blas).
COMPILED = ["scipy.linalg", "numba"]


def test_a_warm_run_on_the_compiled_engine_imports_numba_alone(warm_figure1):
    seen = imported_by(*run_figure1(warm_figure1, "--duration", "0.1", "--engine", "compiled"))
    assert seen == {"code": 0, "heavy": COMPILED}


def test_a_warm_default_run_imports_numba_only_if_it_chose_the_compiled_engine(warm_figure1):
    """auto on a warm cache: a short run stays on the python engine (starting numba would
    cost more than it saves), a long one loads the compiled program; both say why."""
    chosen = {}
    for duration in ("0.1", "60"):
        seen = imported_by(*run_figure1(warm_figure1, "--duration", duration))
        meta = json.loads((warm_figure1 / "metadata.json").read_text())
        assert seen == {"code": 0, "heavy": COMPILED if meta["engine"] == "compiled" else []}
        estimates = meta["engine_estimates"]
        assert estimates["program_cached"] is True
        assert (estimates["compile_s"] < estimates["saving_s"]) == (meta["engine"] == "compiled")
        chosen[duration] = meta["engine"]
    assert chosen == {"0.1": "python", "60": "compiled"}


def test_running_the_filter_makes_its_python_control_system_the_same_as_before():
    import numpy as np

    from blocks.library import ImpedanceFilter
    from blocks.library.lazy_import import control

    block = ImpedanceFilter(M=2.0, B=5.0, K=30.0, dt=0.01, method="zoh")
    written = block.system
    assert isinstance(written, control.StateSpace)
    eager = control.sample_system(written, 0.01, method="zoh")
    for ours, theirs in zip(block.matrices, (eager.A, eager.B, eager.C, eager.D), strict=True):
        assert np.array_equal(ours, np.asarray(theirs, dtype=float))
    assert block.feedthrough_map["xa_ddot"] == frozenset({"F_error"})
    assert block.feedthrough_map["xa"] == frozenset()


def cpu_seconds_of(argv: list[str]) -> float:
    """The least CPU time (user + system, s) of three runs of ``argv`` in a fresh process.

    CPU time, not wall time, so that other work on the machine weighs less; the least of
    three, so that the first run's writing of bytecode caches does not count (the variable
    that forbids writing them is dropped, as a user's shell does not set it).
    """
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    best = math.inf
    for _ in range(3):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        subprocess.run(argv, cwd=ROOT, env=env, capture_output=True, check=True, timeout=120)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        used = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        best = min(best, used)
    return best


def test_start_up_costs_a_bounded_multiple_of_starting_python():
    """``blocks --help``, ``list`` and ``check figure1`` against ``python -c pass``.

    Measured here (2 cores): pass 0.013 s of CPU; --help 0.28 s (21×), list 0.38 s (29×),
    check 0.46 s (36×); in wall time about 0.17, 0.26 and 0.34 s. A heavy import creeping
    back in (python-control with scipy.signal and matplotlib costs about a second) would
    at least double them; the bound leaves room for a slower file system.
    """
    baseline = cpu_seconds_of([sys.executable, "-c", "pass"])
    for argv in (["--help"], ["list"], ["check", "diagrams/figure1.yaml"]):
        ratio = cpu_seconds_of([sys.executable, "-m", "blocks", *argv]) / baseline
        assert ratio < 60, f"blocks {' '.join(argv)}: {ratio:.0f}x python -c pass"


def test_a_warm_run_costs_a_bounded_multiple_of_starting_python(warm_figure1):
    """A warm ``blocks run figure1 --no-plots`` (0.1 s simulated) against ``python -c pass``.

    Measured here (2 cores, load 5): pass 0.025 s of CPU, the run 40× that: importing
    blocks, numpy, PyYAML and jsonschema, loading and building the diagram, tracing it
    and writing the results. python-control creeping back in (2.1 s) would more than
    triple it.
    """
    baseline = cpu_seconds_of([sys.executable, "-c", "pass"])
    argv = [sys.executable, "-m", "blocks", *run_figure1(warm_figure1, "--duration", "0.1")]
    ratio = cpu_seconds_of(argv) / baseline
    assert ratio < 60, f"blocks run figure1 (warm): {ratio:.0f}x python -c pass"

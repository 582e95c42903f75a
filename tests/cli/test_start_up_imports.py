"""What ``blocks check`` and ``blocks list`` import: nothing heavy that they do not use.

python-control (with scipy.signal, scipy.stats and matplotlib.pyplot: about a
second), the solver's tables (scipy.integrate) and numba are imported when a
block runs or is analysed, not when the library loads or a diagram is checked:
the Figure 1 filters hand their matrices to ``lti`` (``Matrices``), which makes
the python-control system when the filter first runs. Checked by what a fresh
process has imported, not by timing it.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
HEAVY = ("control", "scipy.signal", "scipy.integrate", "matplotlib.pyplot", "numba")

PROBE = """
import json, sys
from blocks.cli.main import main
try:
    code = main(sys.argv[1:])
except SystemExit as exc:
    code = exc.code
print(json.dumps({"code": code, "heavy": [m for m in %r if m in sys.modules]}))
"""


def imported_by(*argv: str) -> dict:
    done = subprocess.run(
        [sys.executable, "-c", PROBE % (HEAVY,), *argv],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=120,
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

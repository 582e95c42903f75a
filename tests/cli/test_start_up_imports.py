"""What ``blocks check`` imports: nothing heavy that the diagram does not use.

python-control (with scipy.signal, scipy.stats and matplotlib.pyplot: about a
second), the solver's tables (scipy.integrate) and numba are imported when a
block or a run needs them, not when the library loads; a diagram without LTI
blocks is checked without any of them. Checked by what a fresh process has
imported, not by timing it.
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


def test_checking_figure1_imports_python_control_for_its_filters_and_nothing_to_run():
    seen = imported_by("check", "diagrams/figure1.yaml")
    assert seen["code"] == 0
    assert "control" in seen["heavy"]  # the filters are python-control systems
    assert "numba" not in seen["heavy"]  # nothing is compiled to check a file

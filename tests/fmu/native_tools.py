"""What some FMU tests need from the machine, found by trying it: a C compiler, ecospy's library.

On a machine with Python and pip only, the tests that need one of them skip with
the reason; every other test runs. Each probe runs once per session.

CI (``.ci/run``) installs them and sets ``BLOCKS_TESTS_REQUIRE_NATIVE=1``, which
turns a skip into a failure, so that a broken installation cannot hide tests.
"""

from __future__ import annotations

import csv
import functools
import importlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

#: Set (to anything but empty or 0) to fail instead of skipping when a tool is missing.
REQUIRE_ENV = "BLOCKS_TESTS_REQUIRE_NATIVE"


def missing_tool(reason: str) -> None:
    """Skip the test for want of a tool on this machine (fail instead where CI requires it)."""
    if os.environ.get(REQUIRE_ENV, "") not in ("", "0"):
        pytest.fail(f"{reason} ({REQUIRE_ENV} is set: this machine must have it)")
    pytest.skip(reason)


def compiler() -> str:
    """The C compiler the tests and the exporter use: ``$CC``, else ``gcc``."""
    return os.environ.get("CC", "gcc")


@functools.cache
def _compiler_problem() -> str | None:
    """None if the compiler builds a shared library here, else why not."""
    cc = compiler()
    if shutil.which(cc) is None:
        return f"no C compiler: {cc!r} is not on PATH (install gcc to build the test FMUs)"
    with tempfile.TemporaryDirectory(prefix="blocks-cc-probe-") as work:
        source = Path(work) / "probe.c"
        source.write_text("int blocks_probe(void) { return 1; }\n")
        done = subprocess.run(
            [cc, "-shared", "-fPIC", "-o", str(Path(work) / "probe.so"), str(source)],
            capture_output=True,
            text=True,
            check=False,
        )
    if done.returncode != 0:
        return f"the C compiler {cc!r} cannot build a shared library: {done.stderr.strip()}"
    return None


def require_c_compiler() -> None:
    """Skip the calling test (or fixture) unless a C compiler builds shared libraries here."""
    problem = _compiler_problem()
    if problem:
        missing_tool(problem)


@functools.cache
def _ecospy() -> ModuleType | str:
    try:
        return importlib.import_module("ecospy")
    except ImportError as exc:
        return f"ecospy is not installed ({exc})"
    except OSError as exc:  # its native library loads at import: a system library is missing
        return (
            f"ecospy's native library cannot be loaded: {exc} (on Debian/Ubuntu: apt-get "
            "install libtbb12)"
        )


def require_ecospy() -> ModuleType:
    """The ecospy module, imported (which loads its native library), or skip saying why not."""
    found = _ecospy()
    if isinstance(found, str):
        missing_tool(found)
    return found


def run_ecos_host(
    path: Path, folder: Path, step: float, stop: float, columns: list[str]
) -> tuple[np.ndarray, np.ndarray]:
    """Run ecos's command-line host on an FMU or an SSP package in ``folder``.

    Returns the steps (time / ``step``) and the values of ``columns``
    (``instance::variable``) from the CSV it writes. The host prints numbers in
    the stream's default format (6 significant digits): compare to rounding.
    """
    ecospy = require_ecospy()  # the host links the same native libraries
    host = folder / "ecos"
    # pip installs it without the executable bit: run a copy that has it.
    shutil.copyfile(Path(ecospy.__file__).parent / "binaries" / "ecos", host)
    host.chmod(0o755)
    command = [str(host), "simulate", "--path", str(path), "--stepSize", str(step)]
    done = subprocess.run(
        [*command, "--stopTime", str(stop), "-l", "err"],
        cwd=folder,
        env={**os.environ, "TMPDIR": str(folder)},  # it unpacks a package into ecos_ssp_* there
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert done.returncode == 0, done.stdout + done.stderr
    (table,) = folder.glob("*.csv")
    with open(table, newline="") as f:
        rows = list(csv.reader(f, skipinitialspace=True))
    header = rows[0]
    where = {name.removesuffix("[REAL]"): i for i, name in enumerate(header)}
    data = np.array([[float(c) for c in row] for row in rows[1:]])
    steps = np.rint(data[:, header.index("time")] / step).astype(int)
    return steps, data[:, [where[c] for c in columns]]

"""The compilers the standalone C is checked with, found on the machine or skipped with why.

gcc (``$CC``) through tests/fmu/native_tools.py's probe; clang and
``arm-none-eabi-gcc`` by name. Where ``BLOCKS_TESTS_REQUIRE_NATIVE`` is set (CI)
a missing gcc or arm-none-eabi-gcc fails instead of skipping; clang is checked
where it is installed only (CI does not install it).
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

from tests.fmu.native_tools import compiler, missing_tool, require_c_compiler

#: What the C is compiled with in the tests, as production C is.
STRICT = ("-std=c99", "-O2", "-ffp-contract=off", "-Wall", "-Wextra", "-Wpedantic", "-Werror")
#: A Cortex-M7 with a double-precision FPU (double), a Cortex-M4F with a single one (float).
ARM_TARGETS = {
    "double": ("-mcpu=cortex-m7", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv5-d16"),
    "float": ("-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16"),
}


def gcc() -> str:
    """The C compiler of the tests (``$CC``, else gcc), or skip saying why not."""
    require_c_compiler()
    return compiler()


def clang() -> str:
    """clang, where it is installed (skipped otherwise, in CI too: CI installs none)."""
    if shutil.which("clang") is None:
        pytest.skip("clang is not installed")
    return "clang"


def arm_gcc() -> str:
    """arm-none-eabi-gcc, or skip (fail in CI) saying how to install it."""
    if shutil.which("arm-none-eabi-gcc") is None:
        missing_tool(
            "no arm-none-eabi-gcc: the Cortex-M cross-compile needs it (on Debian: apt-get "
            "install gcc-arm-none-eabi)"
        )
    return "arm-none-eabi-gcc"


def compile_c(cc: str, args: list[str], cwd: Path) -> str:
    """Run the compiler; assert it succeeded; return what it printed (warnings fail -Werror)."""
    done = subprocess.run([cc, *args], cwd=cwd, capture_output=True, text=True, check=False)
    assert done.returncode == 0, f"{cc} {' '.join(args)}:\n{done.stderr}"
    return done.stdout + done.stderr

"""Fixtures of the FMU tests: FMUs built from C sources with the system's gcc, from scratch.

A fixture that compiles skips its tests, with the reason, where no C compiler works.
"""

from __future__ import annotations

import shutil
import subprocess
import zipfile
from pathlib import Path

import fmpy
import pytest

from .native_tools import compiler, require_c_compiler

HERE = Path(__file__).parent
FMI_HEADERS = Path(fmpy.__file__).parent / "c-code"


def build_lag_fmu(
    target: Path, model_description: str | None = None, binary: bool = True, fmi: int = 2
) -> Path:
    """The hand-written first-order-lag FMU, compiled with gcc and zipped to ``target``.

    ``fmi=2`` builds ``lag/`` (FMI 2.0), ``fmi=3`` builds ``lag3/`` (FMI 3.0).
    ``model_description`` replaces the XML text (to break it); ``binary=False``
    leaves the shared library out.
    """
    name, platform = ("lag", "linux64") if fmi == 2 else ("lag3", "x86_64-linux")
    return build_c_fmu(name, platform, target, model_description, binary)


def build_c_fmu(
    name: str,
    platform: str,
    target: Path,
    model_description: str | None = None,
    binary: bool = True,
) -> Path:
    """The hand-written FMU in folder ``name`` (``name.c``, modelDescription.xml), zipped."""
    require_c_compiler()
    source = HERE / name
    work = target.parent / (target.stem + "_build")
    lib = work / "binaries" / platform / f"{name}.so"
    lib.parent.mkdir(parents=True, exist_ok=True)
    subprocess.run(
        [
            compiler(),
            "-shared",
            "-fPIC",
            "-O2",
            f"-I{FMI_HEADERS}",
            "-o",
            str(lib),
            str(source / f"{name}.c"),
            "-lm",
        ],
        check=True,
    )
    text = model_description or (source / "modelDescription.xml").read_text()
    with zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("modelDescription.xml", text)
        if binary:
            z.write(lib, f"binaries/{platform}/{name}.so")
        z.write(source / f"{name}.c", f"sources/{name}.c")
    shutil.rmtree(work)
    return target


def counter_diagram(path: Path, duration: float, start_values: str = "{}") -> str:
    """A diagram file's text: a constant 1 drives the counter FMU at ``path`` (every 10 ms),
    whose ``steps`` are recorded; ``start_values`` is a YAML flow mapping."""
    return f"""\
name: counting
base_step: 0.01
duration: {duration}
blocks:
  u: {{type: constant, value: 1.0}}
  counter:
    type: fmu
    path: {path}
    dt: 0.01
    inputs: [u]
    outputs: [steps]
    start_values: {start_values}
connections:
  - u.y -> counter.u
record: [counter.steps]
"""


@pytest.fixture(scope="session")
def lag_fmu(tmp_path_factory) -> Path:
    """Path of the hand-written FMI 2.0 lag FMU, built once per session."""
    return build_lag_fmu(tmp_path_factory.mktemp("lag") / "lag.fmu")


@pytest.fixture(scope="session", params=[2, 3], ids=["fmi2", "fmi3"])
def any_lag_fmu(request, tmp_path_factory) -> Path:
    """The hand-written lag FMU in FMI 2.0 and in FMI 3.0."""
    return build_lag_fmu(tmp_path_factory.mktemp("lag") / "lag.fmu", fmi=request.param)


@pytest.fixture(scope="session", params=["2.0", "3.0"])
def arm_fmu(request, tmp_path_factory) -> Path:
    """The Figure 1 arm exported as a native FMU, FMI 2.0 and 3.0, built from scratch."""
    from blocks.library import block_class
    from fmu.export import export_fmu

    require_c_compiler()
    folder = tmp_path_factory.mktemp(f"arm{request.param[0]}")
    return export_fmu(block_class("two_link_arm")(), "arm", folder / "arm.fmu", request.param)


@pytest.fixture(scope="session")
def arm_fmu2(tmp_path_factory) -> Path:
    """The arm as an FMI 2.0 FMU only."""
    from blocks.library import block_class
    from fmu.export import export_fmu

    require_c_compiler()
    folder = tmp_path_factory.mktemp("arm2only")
    return export_fmu(block_class("two_link_arm")(), "arm", folder / "arm.fmu", "2.0")


@pytest.fixture(scope="session")
def ball_fmu(tmp_path_factory) -> Path:
    """The hand-written bouncing-ball FMU (FMI 2.0 model exchange, state and time events)."""
    return build_c_fmu("ball", "linux64", tmp_path_factory.mktemp("ball") / "ball.fmu")


@pytest.fixture(scope="session")
def counter_fmu(tmp_path_factory) -> Path:
    """The hand-written counter FMU: FMI 2.0 Integer/Boolean/Enumeration ports, stop, crashes."""
    return build_c_fmu("counter", "linux64", tmp_path_factory.mktemp("counter") / "counter.fmu")


@pytest.fixture(scope="session")
def vec3_fmu(tmp_path_factory) -> Path:
    """The hand-written FMI 3.0 vector FMU: array variables, Int32 and Boolean ports, stop."""
    return build_c_fmu("vec3", "x86_64-linux", tmp_path_factory.mktemp("vec3") / "vec3.fmu")

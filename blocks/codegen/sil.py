"""Software in the loop: the generated C of a part against a simulation of the whole diagram.

:func:`sil_case` simulates the diagram with the part's inputs (the outputs of
the blocks that drive them) and outputs recorded, and generates the part's C.
:func:`run_cases` compiles the C of one or several parts into ONE program with
the system's C compiler (each part's ``example_main.c``, its ``main`` renamed,
behind a dispatcher), runs each part on the inputs its simulation recorded, and
compares every output with the simulation's: in double precision compiled with
``-std=c99 -O2 -ffp-contract=off`` they must be the same bits. The report gives
the largest difference per output port, the time a step took (median and
largest over the run, read with ``clock_gettime`` around each call) and the
footprint: the bytes of the instance struct (``sizeof``, from a compiled probe)
and of the object's constant data (its ``.rodata`` and ``.data.rel.ro`` sections,
where binutils' ``size`` is installed), and the operations per step.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from blocks.codegen.errors import SilError
from blocks.codegen.generate import GeneratedPart, generate_part, write_part
from blocks.codegen.sources import EXACT_FLAGS
from blocks.engine.diagram import Diagram, Endpoint
from blocks.engine.scoped_names import split_last
from blocks.engine.simulator import Simulator
from blocks.engine.subsystem import input_driver
from blocks.errors import SimulationError

#: The warnings the generated code is compiled with, as production C is.
WARNINGS = ("-Wall", "-Wextra", "-Wpedantic", "-Werror")


@dataclass
class SilCase:
    """A part and what the simulation of its diagram gave it.

    ``inputs`` (steps x input components) are what the part's input ports saw,
    ``expected`` (steps x output components) what its outputs were; ``stopped``
    the simulation's error when it stopped early (its rows are kept).
    """

    part: GeneratedPart
    inputs: np.ndarray
    expected: np.ndarray
    stopped: str | None = None

    @property
    def steps(self) -> int:
        """Ticks the simulation recorded."""
        return self.expected.shape[0]


@dataclass(frozen=True)
class OutputDifference:
    """The largest difference between the C and the simulation at one output port."""

    port: str
    max_difference: float
    bit_equal: bool
    #: The largest magnitude of the simulation's values there (to read the difference against).
    scale: float = 0.0

    @property
    def relative(self) -> float:
        """``max_difference`` over the largest magnitude (0 where the output is all zero)."""
        return self.max_difference / self.scale if self.scale > 0 else self.max_difference


@dataclass
class SilReport:
    """The result of one part in the loop (see the module doc)."""

    name: str
    compiler: str
    flags: tuple[str, ...]
    precision: str
    steps_simulated: int
    steps_run: int
    outputs: list[OutputDifference]
    step_ns_median: float
    step_ns_max: float
    instance_bytes: int
    constant_bytes: int | None
    code_bytes: int | None
    operations_mean: float
    operations_max: int
    status: str | None = None  # what the C printed when a step returned a status
    simulation_stopped: str | None = None
    columns: list[str] = field(default_factory=list)

    @property
    def bit_equal(self) -> bool:
        """Every output the same bits as the simulation's, over every step of the run."""
        return (
            self.steps_run == self.steps_simulated
            and self.status is None
            and all(o.bit_equal for o in self.outputs)
        )

    def lines(self) -> list[str]:
        """The report as text lines."""
        flags = " ".join(self.flags)
        out = [
            f"part {self.name}: {self.steps_run} of {self.steps_simulated} steps run in C "
            f"({self.precision}, {self.compiler} {flags})",
        ]
        if self.status:
            out.append(f"  the C stopped: {self.status}")
        if self.simulation_stopped:
            out.append(f"  the simulation stopped: {self.simulation_stopped}")
        width = max((len(o.port) for o in self.outputs), default=0)
        for o in self.outputs:
            same = "bit-equal" if o.bit_equal else f"({o.relative:.2g} of its largest value)"
            out.append(
                f"  {o.port:<{width}}  max |C - simulation| = {o.max_difference:.3g}  {same}"
            )
        out.append(
            f"  time per step: median {self.step_ns_median:.0f} ns, max {self.step_ns_max:.0f} ns"
        )
        rodata = "?" if self.constant_bytes is None else f"{self.constant_bytes}"
        text = "?" if self.code_bytes is None else f"{self.code_bytes}"
        out.append(
            f"  footprint: instance {self.instance_bytes} B (sizeof), constant data {rodata} B, "
            f"code {text} B; operations per step {self.operations_mean:.0f} "
            f"(most {self.operations_max})"
        )
        return out


def find_compiler(compiler: str | None = None) -> str:
    """The C compiler to use: ``compiler``, else ``$CC``, else ``cc``; SilError if absent."""
    chosen = compiler or os.environ.get("CC") or "cc"
    if shutil.which(chosen) is None:
        raise SilError(f"no C compiler {chosen!r} on PATH: the check needs one (gcc or clang)")
    return chosen


def sil_case(
    diagram: Diagram,
    block_names: Sequence[str],
    *,
    name: str | None = None,
    base_step: float | None = None,
    precision: str = "double",
    duration: float | None = None,
    engine: str = "auto",
) -> SilCase:
    """Generate the part and simulate ``diagram`` for ``duration`` s, recording its ports."""
    part = generate_part(diagram, block_names, name=name, base_step=base_step, precision=precision)
    inputs = [(m, Endpoint(*split_last(m.label))) for m in part.members.inputs]
    signals: list[str] = []
    for _, end in inputs:
        driver = input_driver(diagram, end)  # a subsystem's input: what drives it outside
        if driver is not None and str(driver) not in signals:
            signals.append(str(driver))
    outputs = [m.label for m in part.members.outputs]
    signals += [s for s in outputs if s not in signals]
    run = _recording(diagram, signals)
    simulator = Simulator(run, base_step=part.base_step, engine=engine)
    stopped = None
    try:
        results = simulator.run(duration if duration is not None else 1.0)
    except SimulationError as exc:
        if exc.results is None:
            raise
        results, stopped = exc.results, str(exc)
    steps = len(results.t)
    columns = []
    for member, end in inputs:
        driver = input_driver(diagram, end)
        values = (
            np.zeros((steps, member.size))
            if driver is None
            else np.asarray(results[str(driver)], dtype=float).reshape(steps, -1)
        )
        columns.append(values)
    table = np.hstack(columns) if columns else np.zeros((steps, 0))
    expected = [np.asarray(results[s], dtype=float).reshape(steps, -1) for s in outputs]
    return SilCase(part, table, np.hstack(expected) if expected else np.zeros((steps, 0)), stopped)


def _recording(diagram: Diagram, signals: list[str]) -> Diagram:
    """A copy of ``diagram`` (the same blocks, its recorders left out) recording ``signals``."""
    copy = diagram.without_recorders()  # a subsystem's output (controller.Fa) records too
    taken = set(copy.blocks)
    recorder = "sil_recorder"
    while recorder in taken:
        recorder += "_"
    if signals:
        copy.record(*signals, recorder=recorder)
    return copy


def run_cases(
    cases: Sequence[SilCase],
    folder: str | os.PathLike | None = None,
    *,
    compiler: str | None = None,
    flags: Sequence[str] = EXACT_FLAGS,
) -> list[SilReport]:
    """Compile every case's part into one program, run each, and compare (module doc).

    The sources and the CSV files go to ``folder`` (kept), else to a temporary
    folder that is removed.
    """
    cc = find_compiler(compiler)
    names = [c.part.name for c in cases]
    if len(set(names)) != len(names):
        raise SilError(f"two parts have one name: {', '.join(names)}")
    if folder is None:
        with tempfile.TemporaryDirectory(prefix="blocks-sil-") as work:
            return _run_in(cases, Path(work), cc, tuple(flags))
    root = Path(folder)
    root.mkdir(parents=True, exist_ok=True)
    return _run_in(cases, root, cc, tuple(flags))


def _compile(cc: str, args: list[str], cwd: Path) -> None:
    done = subprocess.run([cc, *args], cwd=cwd, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise SilError(f"compiling with {cc} failed:\n{(done.stderr or done.stdout).strip()}")


def _run_in(cases: Sequence[SilCase], root: Path, cc: str, flags: tuple) -> list[SilReport]:
    units, objects, probes = [], [], []
    for case in cases:
        part = case.part
        write_part(part, root / part.name)
        unit = root / f"sil_{part.name}.c"
        unit.write_text(
            f'#define main {part.name}_example_main\n#include "{part.name}/example_main.c"\n'
        )
        units.append(unit.name)
        objects.append(root / part.name / f"{part.name}.o")
        probes.append(f'    printf("%lu\\n", (unsigned long)sizeof({part.name}_t));')
    dispatch = ["#include <stdio.h>", "#include <string.h>"]
    dispatch += [f'#include "{c.part.name}/{c.part.name}.h"' for c in cases]
    dispatch += [f"int {c.part.name}_example_main(int argc, char **argv);" for c in cases]
    dispatch += ["int main(int argc, char **argv) {", "    if (argc < 2) return 2;"]
    dispatch += ['    if (strcmp(argv[1], "--sizeof") == 0) {', *probes, "        return 0;"]
    dispatch.append("    }")
    for c in cases:
        n = c.part.name
        dispatch.append(
            f'    if (strcmp(argv[1], "{n}") == 0) return {n}_example_main(argc - 1, argv + 1);'
        )
    dispatch += ["    return 2;", "}", ""]
    (root / "sil_main.c").write_text("\n".join(dispatch))
    common = [*flags, *WARNINGS]
    if cases and cases[0].part.precision == "float":
        common.append("-Wdouble-promotion")
    for obj in objects:  # the parts alone, as a user builds them
        _compile(cc, [*common, "-c", "-o", str(obj), str(obj.with_suffix(".c"))], root)
    include = [f"-I{root / c.part.name}" for c in cases]
    # The mains use POSIX clock_gettime; -Wpedantic stays on for them too.
    _compile(
        cc,
        [*common, *include, "-o", "sil_main", "sil_main.c", *units, *map(str, objects), "-lm"],
        root,
    )
    sizes = subprocess.run(
        [str(root / "sil_main"), "--sizeof"], capture_output=True, text=True, check=False
    ).stdout.split()
    reports = []
    for case, obj, size in zip(cases, objects, sizes, strict=True):
        reports.append(_run_case(case, root, cc, flags, obj, int(size)))
    return reports


def _run_case(
    case: SilCase, root: Path, cc: str, flags: tuple, obj: Path, instance_bytes: int
) -> SilReport:
    part = case.part
    here = root / part.name
    t = np.arange(case.inputs.shape[0]) * part.base_step
    header = ",".join(["t", *part.input_columns])
    rows = np.column_stack([t, case.inputs]) if case.inputs.size else t[:, None]
    np.savetxt(here / "inputs.csv", rows, fmt="%.17g", delimiter=",", header=header, comments="")
    done = subprocess.run(
        [str(root / "sil_main"), part.name, "inputs.csv", "outputs.csv", "times.csv"],
        cwd=here,
        capture_output=True,
        text=True,
        check=False,
    )
    status = None
    if done.returncode == 1:
        status = done.stderr.strip()
    elif done.returncode != 0:
        raise SilError(f"the part {part.name} did not run: {done.stderr.strip()}")
    got = np.loadtxt(here / "outputs.csv", delimiter=",", skiprows=1, ndmin=2)
    got = got[:, 1:] if got.size else np.zeros((0, case.expected.shape[1]))
    times = np.loadtxt(here / "times.csv", skiprows=1, ndmin=1)
    n = min(got.shape[0], case.steps)
    got, expected = got[:n], case.expected[:n]
    outputs, at = [], 0
    for member in part.members.outputs:
        a, b = got[:, at : at + member.size], expected[:, at : at + member.size]
        at += member.size
        diff = np.abs(a - b)
        diff[np.isnan(a) & np.isnan(b)] = 0.0
        diff[np.isnan(diff)] = np.inf
        worst = float(np.max(diff)) if diff.size else 0.0
        same = part.precision == "double" and bool(
            np.array_equal(a.view(np.uint64), b.view(np.uint64))
        )
        finite = np.abs(b[np.isfinite(b)])
        scale = float(np.max(finite)) if finite.size else 0.0
        outputs.append(OutputDifference(member.label, worst, same, scale))
    rodata, code = _sections(obj)
    return SilReport(
        name=part.name,
        compiler=cc,
        flags=flags,
        precision=part.precision,
        steps_simulated=case.steps,
        steps_run=n,
        outputs=outputs,
        step_ns_median=float(np.median(times)) if times.size else 0.0,
        step_ns_max=float(np.max(times)) if times.size else 0.0,
        instance_bytes=instance_bytes,
        constant_bytes=rodata,
        code_bytes=code,
        operations_mean=part.operations.mean,
        operations_max=part.operations.most,
        status=status,
        simulation_stopped=case.stopped,
        columns=part.output_columns,
    )


def _sections(obj: Path, tool: str = "size") -> tuple[int | None, int | None]:
    """Bytes of an object's constant data (``.rodata*``, and ``.data.rel.ro*``: the tables of
    pointers to strings, constant once relocated) and code (``.text*``), or None."""
    if shutil.which(tool) is None:
        return None, None
    done = subprocess.run([tool, "-A", str(obj)], capture_output=True, text=True, check=False)
    if done.returncode != 0:
        return None, None
    rodata = code = 0
    for line in done.stdout.splitlines():
        parts = line.split()
        if len(parts) >= 2 and parts[1].isdigit():
            if parts[0].startswith((".rodata", ".data.rel.ro")):
                rodata += int(parts[1])
            elif parts[0].startswith(".text"):
                code += int(parts[1])
    return rodata, code


def check_part(
    diagram: Diagram,
    block_names: Sequence[str],
    *,
    name: str | None = None,
    base_step: float | None = None,
    precision: str = "double",
    duration: float | None = None,
    engine: str = "auto",
    folder: str | os.PathLike | None = None,
    compiler: str | None = None,
) -> SilReport:
    """The software-in-the-loop check of one part (:func:`sil_case`, then :func:`run_cases`)."""
    case = sil_case(
        diagram,
        block_names,
        name=name,
        base_step=base_step,
        precision=precision,
        duration=duration,
        engine=engine,
    )
    return run_cases([case], folder, compiler=compiler)[0]


__all__ = [
    "OutputDifference",
    "SilCase",
    "SilReport",
    "check_part",
    "find_compiler",
    "run_cases",
    "sil_case",
]

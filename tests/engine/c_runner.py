"""A diagram's generated C (``blocks.engine.trace.c_source``) run in this process, tick by tick.

The C is compiled with the FMU exporter's flags (``fmu.export.build.CFLAGS``: no fused
multiply-add) into a shared library under the test's own folder and called through
ctypes, so a test can compare the C's outputs with the engines' bit for bit.
"""

from __future__ import annotations

import ctypes
import subprocess
from pathlib import Path

import numpy as np

from blocks import Diagram, Simulator
from blocks.engine.trace.c_source import c_program
from blocks.engine.trace.diagram_trace import Layout, trace_plan
from fmu.export.build import CFLAGS

from ..fmu.native_tools import compiler, require_c_compiler


def run_c(diagram: Diagram, base_step: float, ticks: int, folder: Path) -> dict[str, np.ndarray]:
    """The recorded signals of ``ticks`` ticks of the diagram's C program, by name (T × width).

    Every recorder must hit at every tick (a single-rate diagram).
    """
    require_c_compiler()
    sim = Simulator(diagram, base_step=base_step, engine="interpreted")
    trace = trace_plan(sim.plan)
    program = c_program(trace)
    source, library = folder / "program.c", folder / "program.so"
    source.write_text(program.source)
    flags = [f for f in CFLAGS if f != "-Wextra"]
    subprocess.run([compiler(), *flags, "-o", str(library), str(source), "-lm"], check=True)
    lib = ctypes.CDLL(str(library))
    pointer = ctypes.POINTER(ctypes.c_double)
    lib.blocks_program_tick.argtypes = [ctypes.c_int, ctypes.c_double, *[pointer] * 4, ctypes.c_int]
    start = sim.initial_state()
    X = np.array([float(c) for s in start.states for c in s])
    V = np.array([float(c) for v in start.values for c in v])
    C = np.array(program.constants, dtype=float)
    S = np.zeros(max(1, program.scratch))

    def at(a: np.ndarray):
        return (a if a.size else np.zeros(1)).ctypes.data_as(pointer)

    rows = []
    for k in range(ticks):
        p = (
            program.startup[k]
            if k < len(program.startup)
            else program.phases[k % len(program.phases)]
        )
        code = lib.blocks_program_tick(p, k * base_step, at(X), at(V), at(C), at(S), 1)
        if code != 0:
            raise RuntimeError(f"tick {k}: {program.faults[code - 1]}")
        rows.append(V.copy())
    values = np.array(rows)
    layout = Layout.of(sim.plan)
    signals = {}
    for name, block in diagram.blocks.items():
        for port, comps in zip(block.output_ports, layout.output_components(name), strict=True):
            signals[f"{name}.{port.name}"] = values[:, comps]
    return signals

"""FMU block overhead: time per communication step of the ``fmu`` block vs a bare FMPy loop.

Run: ``python benchmarks/bench_fmu.py [--tiny]``. The FMU is the Figure 1 arm exported
as a native FMI 2.0 FMU (built here, into a temporary folder). Measured in the
same run, best of several repeats, per step of 1 ms:

* ``raw``: ``fmi2DoStep`` alone through ctypes (the model's own C work);
* ``bare``: the loop an FMPy user writes: ``setReal`` of the two inputs,
  ``doStep``, ``getReal`` of the ten outputs, with FMPy's ``FMU2Slave``;
* ``block``: a diagram ``Constant -> fmu`` run by the simulator, recording the
  arm's outputs (scheduler, recorder and the block's own work included), the
  FMU in this process (``isolate=False``);
* ``isolated``: the same with the FMU in its child process (the default; the
  child's start is not counted);
* ``engine``: the same diagram with a stand-in block that does nothing, so
  ``block - engine`` is the fmu block's own work per step.

Overhead is the time beyond ``raw``. Goal: the block's overhead at most 2x the
bare loop's.
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from blocks import Block, Diagram, Simulator
from blocks.library import Constant, block_class
from fmu.block import FMUBlock
from fmu.export import export_fmu

H = 1e-3
OUTPUTS = [f"{s}[{i}]" for s in ("q", "qd", "x", "x_dot", "F") for i in (1, 2)]


def fmpy_slave(path: Path):
    md = read_model_description(str(path))
    folder = extract(str(path))
    slave = FMU2Slave(
        guid=md.guid, unzipDirectory=folder, modelIdentifier=md.coSimulation.modelIdentifier
    )
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    vrs = {v.name: v.valueReference for v in md.modelVariables}
    return slave, [vrs["Fa[1]"], vrs["Fa[2]"]], [vrs[n] for n in OUTPUTS], folder


def raw_loop(path: Path, steps: int) -> float:
    slave, inputs, _, folder = fmpy_slave(path)
    slave.setReal(inputs, [3.0, 12.0])
    do_step, component = slave._functions["fmi2DoStep"], slave.component
    started = time.perf_counter()
    for k in range(steps):
        if do_step(component, k * H, H, 1) > 1:
            raise RuntimeError("doStep failed")
    elapsed = time.perf_counter() - started
    slave.terminate()
    slave.freeInstance()
    shutil.rmtree(folder, ignore_errors=True)
    return elapsed


def bare_loop(path: Path, steps: int) -> float:
    slave, inputs, outputs, folder = fmpy_slave(path)
    log = []
    started = time.perf_counter()
    for k in range(steps):
        slave.setReal(inputs, [3.0, 12.0])
        log.append(slave.getReal(outputs))
        slave.doStep(k * H, H)
    elapsed = time.perf_counter() - started
    slave.terminate()
    slave.freeInstance()
    shutil.rmtree(folder, ignore_errors=True)
    return elapsed


class StandIn(Block):
    """A block with the FMU block's ports that does nothing: the engine's share of a step."""

    def __init__(self) -> None:
        ports = [(p.name, p.width) for p in block_class("two_link_arm")().output_ports]
        super().__init__(inputs={"Fa": 2}, outputs=dict(ports), feedthrough=False, sample_time=H)
        self._out = tuple((0.0,) * w for _, w in ports)

    def initial_state(self) -> tuple:
        return (0,)

    def output(self, t, state, inputs):
        return self._out

    def update(self, t, state, inputs):
        return (state[0] + 1,)


def engine_run(path: Path, steps: int) -> float:
    return block_run(path, steps, StandIn())


def isolated_run(path: Path, steps: int) -> float:
    block = FMUBlock(str(path), dt=H)
    block.prepare()  # the child's start is not a step's cost
    elapsed = block_run(path, steps, block)
    block.close()
    return elapsed


def block_run(path: Path, steps: int, block: Block | None = None) -> float:
    d = Diagram("bench_fmu")
    d.add("Fa", Constant([3.0, 12.0]))
    d.add("arm", block or FMUBlock(str(path), dt=H, isolate=False))
    d.connect("Fa.y", "arm.Fa")
    d.record("arm.q", "arm.qd", "arm.x", "arm.x_dot", "arm.F")
    sim = Simulator(d)
    started = time.perf_counter()
    sim.run((steps - 1) * H)
    elapsed = time.perf_counter() - started
    if block is None:
        d.blocks["arm"].close()
    return elapsed


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=2000, help="communication steps per run")
    parser.add_argument("--repeats", type=int, default=5, help="runs; the best one counts")
    parser.add_argument("--tiny", action="store_true", help="10 steps, one run (a smoke test)")
    args = parser.parse_args(argv)
    if args.tiny:
        args.steps, args.repeats = 10, 1
    with tempfile.TemporaryDirectory() as folder:
        path = export_fmu(block_class("two_link_arm")(), "arm", Path(folder) / "arm.fmu")
        best = {}
        runs = (
            ("raw", raw_loop),
            ("bare", bare_loop),
            ("block", block_run),
            ("isolated", isolated_run),
            ("engine", engine_run),
        )
        for name, fn in runs:
            best[name] = min(fn(path, args.steps) for _ in range(args.repeats)) / args.steps
    us = {k: v * 1e6 for k, v in best.items()}
    overhead_bare = us["bare"] - us["raw"]
    overhead_block = us["block"] - us["raw"]
    print(f"FMU block vs bare FMPy loop, arm FMU (FMI 2.0), {args.steps} steps of {H} s")
    print(f"  raw fmi2DoStep (ctypes)      {us['raw']:8.2f} us/step")
    print(f"  bare FMPy loop               {us['bare']:8.2f} us/step  overhead {overhead_bare:.2f}")
    print(
        f"  fmu block in a diagram       {us['block']:8.2f} us/step  overhead {overhead_block:.2f}"
    )
    print(f"  the same, FMU isolated       {us['isolated']:8.2f} us/step  (a round trip per step)")
    print(f"  engine alone (stand-in block) {us['engine']:7.2f} us/step  (scheduler, recorder)")
    print(f"  the block's own FMI work     {us['block'] - us['engine']:8.2f} us/step")
    ratio = overhead_block / overhead_bare
    own = (us["block"] - us["engine"] - us["raw"]) / overhead_bare
    print(f"  overhead ratio block / bare  {ratio:8.2f}   (goal <= 2; engine's share included)")
    print(f"  the block's own overhead / bare {own:5.2f}   (engine's share taken out)")
    print(f"  total time ratio block / bare {us['block'] / us['bare']:7.2f}")


if __name__ == "__main__":
    main()

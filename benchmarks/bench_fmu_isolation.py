"""What isolating an FMU costs: Figure 1 with its arm FMU in a child process (the default) or not.

Run from the repository root, after exporting the arm::

    blocks fmu export diagrams/figure1.yaml arm -o build/arm.fmu
    python benchmarks/bench_fmu_isolation.py

(``--tiny``: the arm exported here, into a temporary folder, and one short run of each
kind, for a smoke test.) It runs ``diagrams/figure1_fmu.yaml`` (10 s of 1 ms steps:
10,000 communication steps) with ``arm.isolate`` true and false, alternately, and prints
per communication step:

* ``wall``: the run's wall-clock time (best and median of the repeats);
* ``cpu``: the CPU time of this process plus, isolated, the child's (best and median);
* the start of the child (``prepare``: Python, the fmu package, the archive read
  again, the binary loaded), once per run, apart.

Wall-clock figures on a shared machine vary; the CPU times are steadier.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

from blocks.diagram_file import load_diagram
from blocks.engine import Simulator

ROOT = Path(__file__).resolve().parents[1]
_TICK = os.sysconf("SC_CLK_TCK")


def child_cpu(pid: int | None) -> float:
    """CPU seconds (user + system) process ``pid`` has used; 0 for none."""
    if pid is None:
        return 0.0
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / _TICK


def one_run(fmu: Path, isolate: bool, duration: float) -> tuple[float, float, float, float, int]:
    """(wall s, cpu s, start wall s, start cpu s, steps) of one Figure 1 run with the arm FMU."""
    loaded = load_diagram(
        ROOT / "diagrams" / "figure1_fmu.yaml",
        overrides={"arm.path": str(fmu.resolve()), "arm.isolate": str(isolate).lower()},
        duration=duration,
    )
    sim = Simulator(loaded.diagram, base_step=loaded.base_step, solver=loaded.solver)
    sim.prepare(sim.ticks_for(duration))  # compiling is not the FMU's cost
    arm = loaded.diagram.blocks["arm"]
    started, started_cpu = time.perf_counter(), time.process_time()
    arm.prepare()  # isolated: start the child here, so that the run measures the steps
    start = time.perf_counter() - started
    process = getattr(arm._run, "process", None)
    pid = process.pid if process is not None else None
    cpu0, child0 = time.process_time(), child_cpu(pid)
    start_cpu = cpu0 - started_cpu + child0
    wall0 = time.perf_counter()
    results = sim.run(duration)
    wall = time.perf_counter() - wall0
    cpu = time.process_time() - cpu0 + child_cpu(pid) - child0
    assert results.status == "completed", results.status
    steps = len(results.t)
    arm.close()
    return wall, cpu, start, start_cpu, steps


def export_arm(folder: Path) -> Path:
    """Figure 1's arm exported as a native FMU into ``folder`` (what ``blocks fmu export`` does)."""
    from fmu.export import interface, write_fmu

    loaded = load_diagram(ROOT / "diagrams" / "figure1.yaml")
    found = interface(loaded.diagram, ["arm"], loaded.base_step, None)
    return write_fmu(found, folder / "arm.fmu", "2.0")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--fmu", type=Path, default=ROOT / "build" / "arm.fmu")
    parser.add_argument("--repeats", type=int, default=5, help="runs of each kind")
    parser.add_argument("--duration", type=float, default=10.0, help="simulated s per run")
    parser.add_argument("--tiny", action="store_true", help="the arm exported here, 20 ms, once")
    args = parser.parse_args(argv)
    if args.tiny:
        with tempfile.TemporaryDirectory() as folder:
            args.fmu, args.repeats, args.duration = export_arm(Path(folder)), 1, 0.02
            report(args)
        return
    if not args.fmu.is_file():
        parser.error(f"no {args.fmu}: blocks fmu export diagrams/figure1.yaml arm -o {args.fmu}")
    report(args)


def report(args: argparse.Namespace) -> None:
    """Run each kind ``args.repeats`` times and print the figures per communication step."""
    measured: dict[bool, list[tuple[float, float, float, float, int]]] = {True: [], False: []}
    for _ in range(args.repeats):
        for isolate in (False, True):
            measured[isolate].append(one_run(args.fmu, isolate, args.duration))
    steps = measured[True][0][4]
    print(f"Figure 1 with the arm FMU, {steps} steps of 1 ms, {args.repeats} runs each")
    per_step = {}
    for isolate, name in ((False, "in-process (isolate: false)"), (True, "isolated (default)")):
        walls = [w / s * 1e6 for w, _, _, _, s in measured[isolate]]
        cpus = [c / s * 1e6 for _, c, _, _, s in measured[isolate]]
        per_step[isolate] = (min(walls), min(cpus))
        print(
            f"  {name:28} wall {min(walls):6.1f} (median {statistics.median(walls):6.1f}) us/step"
            f"   cpu {min(cpus):6.1f} (median {statistics.median(cpus):6.1f}) us/step"
        )
    starts = [st for _, _, st, _, _ in measured[True]]
    start_cpus = [sc for _, _, _, sc, _ in measured[True]]
    print(
        f"  starting the child: wall {min(starts):.2f} s (median {statistics.median(starts):.2f}"
        f" s), cpu {min(start_cpus):.2f} s (median {statistics.median(start_cpus):.2f} s)"
    )
    wall_in, cpu_in = per_step[False]
    wall_iso, cpu_iso = per_step[True]
    print(
        f"  isolation costs {wall_iso - wall_in:.1f} us/step wall ({wall_iso / wall_in:.2f}x), "
        f"{cpu_iso - cpu_in:.1f} us/step cpu ({cpu_iso / cpu_in:.2f}x), best runs"
    )


if __name__ == "__main__":
    main()

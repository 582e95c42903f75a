"""A run with sensitivities against the p + 1 plain runs that forward differences would take.

Run: ``python benchmarks/bench_sensitivities.py`` (``--tiny``: 0.5 s simulated, for a smoke
test). Figure 1 (diagrams/figure1.yaml), 10 s at 1 kHz, with respect to p = 3 parameters
(arm.ke, controller.Gamma, arm.be), compiled (numba), in CPU time of this process, best of
several rounds after a warm-up that compiles both programs:

* **a study's point**: one :meth:`Sensitivities.run` at new parameter values (the blocks
  built again and traced, the probes, the kept tangent program's constants replaced, the
  run) against p + 1 plain runs at p + 1 points, each a ``Simulator`` of the diagram with
  those values and its compiled run (built, traced, the cached program found, the run);
* **the loops alone**: the tangent program's compiled loop against p + 1 runs of the plain
  compiled loop, nothing else;
* **tune**: ``blocks tune diagrams/figure1_tune.yaml`` (in this process: the file loaded,
  the probes, every run of the search, the files written) in plain runs' worth: its CPU
  time over that of one plain run as above.

The goals (issue 24): the first ratio at most 0.5, and the tuning within 40 runs' worth.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PARAMETERS = ["arm.ke", "controller.Gamma", "arm.be"]


def cpu(fn, rounds: int) -> float:
    """The least CPU seconds of ``rounds`` calls of ``fn``."""
    best = float("inf")
    for _ in range(rounds):
        start = time.process_time()
        fn()
        best = min(best, time.process_time() - start)
    return best


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tiny", action="store_true", help="0.5 s simulated, one round")
    args = parser.parse_args(argv)
    from blocks.design import Sensitivities
    from blocks.design.parameters import with_values
    from blocks.design.probes import probe
    from blocks.diagram_file import load_diagram
    from blocks.engine.simulator import Simulator

    duration = 0.5 if args.tiny else 10.0
    rounds = 1 if args.tiny else 5
    file = load_diagram(ROOT / "diagrams" / "figure1.yaml")
    study = Sensitivities(file.diagram, PARAMETERS, base_step=file.base_step, engine="compiled")
    p = len(PARAMETERS)
    points = iter(study.nominal * (1 + 1e-3 * k) for k in range(1, 10_000))

    def plain_run(values) -> None:
        sim = Simulator(with_values(study.diagram, study.parameters, values), engine="compiled")
        sim.run(duration)

    study.run(duration)  # warm-up: compiles (or loads) the tangent program
    plain_run(study.nominal)  # and the plain one
    sensitive = cpu(lambda: study.run(duration, next(points)), rounds)
    plain = cpu(lambda: [plain_run(next(points)) for _ in range(p + 1)], rounds)
    print(f"Figure 1, {duration:g} s, p = {p} ({', '.join(PARAMETERS)}), compiled")
    print(f"  a run with sensitivities at a new point: {1e3 * sensitive:.1f} ms")
    print(f"  {p + 1} plain runs at {p + 1} points:            {1e3 * plain:.1f} ms")
    print(f"  ratio {sensitive / plain:.2f} (goal <= 0.5)")

    from blocks.design.sensitivity import _run_compiled

    ticks = study._simulator.ticks_for(duration)
    probed = probe(study.diagram, study.parameters, study.nominal, study.base_step)
    prepared = study._prepared(probed, ticks)
    prepared.compiled_loop()
    loop_alone = cpu(lambda: _run_compiled(study, prepared, probed, ticks), rounds)
    sim = Simulator(file.diagram, engine="compiled")
    sim.run(duration)
    plain_loop = cpu(lambda: [sim.run(duration) for _ in range(p + 1)], rounds)
    print(
        f"  the loops alone: tangent {1e3 * loop_alone:.1f} ms, {p + 1} plain "
        f"{1e3 * plain_loop:.1f} ms, ratio {loop_alone / plain_loop:.2f}"
    )
    one_plain = cpu(lambda: plain_run(next(points)), rounds)

    if args.tiny:
        return
    from blocks.cli.main import main as blocks

    with tempfile.TemporaryDirectory() as folder:
        diagram = Path(folder) / "figure1_tune.yaml"
        diagram.write_text((ROOT / "diagrams" / "figure1_tune.yaml").read_text())
        command = ["tune", str(diagram), "--out", str(Path(folder) / "tune")]
        command += ["--engine", "compiled", "--no-plots"]
        times = []
        for _ in range(2):  # the first may compile the study's tangent program
            start = time.process_time()
            quiet = contextlib.redirect_stdout(io.StringIO())
            with quiet, contextlib.redirect_stderr(io.StringIO()):
                code = blocks(command)
            times.append(time.process_time() - start)
        first, tuning = times
        import json

        report = json.loads((Path(folder) / "tune" / "report.json").read_text())
    assert code == 0, code
    print(
        f"blocks tune diagrams/figure1_tune.yaml: {tuning:.2f} s of CPU, "
        f"{report['iterations']} iterations, {report['runs']} runs with sensitivities, "
        f"cost {report['cost']['start']:.5g} -> {report['cost']['tuned']:.5g}"
    )
    print(
        f"  = {tuning / one_plain:.1f} plain runs' worth (one: {1e3 * one_plain:.1f} ms; "
        f"goal <= 40); the first tune in this process took {first:.2f} s"
    )


if __name__ == "__main__":
    main()

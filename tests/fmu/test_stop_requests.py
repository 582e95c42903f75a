"""An FMU that asks to end the simulation ends the run normally: status 'stopped', rows kept.

FMI 2.0: ``fmi2DoStep`` returns Discard and ``fmi2GetBooleanStatus(fmi2Terminated)`` is
true (the counter FMU); FMI 3.0: ``fmi3DoStep`` sets ``terminateSimulation`` (the vector
FMU). Both do so in the step that would pass their parameter ``stop_at``.
"""

from __future__ import annotations

from blocks.engine import Diagram, Simulator
from blocks.library import Constant
from fmu.block import FMUBlock


def counter_run(path, duration: float, fused: bool = False, **start_values):
    d = Diagram()
    d.add("counter", FMUBlock(str(path), dt=0.01, inputs=["u"], start_values=start_values))
    d.add("u", Constant(1.0))
    d.connect("u.y", "counter.u")
    d.record("counter.y", "counter.steps")
    return Simulator(d, fused=fused).run(duration)


def test_fmi2_terminated_is_a_normal_end(counter_fmu):
    results = counter_run(counter_fmu, 1.0, stop_at=0.05)  # the interpreted loop
    assert results.status == "stopped"
    meta = results.metadata
    assert meta["stopped_by"] == "counter"
    assert abs(meta["stop_time"] - 0.05) < 1e-12
    assert "FMU counter.fmu asked to end the simulation" in meta["stop_reason"]
    assert "fmi2Terminated" in meta["stop_reason"]
    assert "the counter has reached stop_at" in meta["stop_reason"]  # its log message
    # Rows up to and including the tick whose step asked to stop.
    assert results.t.tolist() == [0.0, 0.01, 0.02, 0.03, 0.04, 0.05]
    assert results["counter.steps"][:, 0].tolist() == [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]


def test_the_generated_loop_stops_there_too(counter_fmu):
    results = counter_run(counter_fmu, 1.0, fused=True, stop_at=0.05)
    assert results.status == "stopped"
    assert abs(results.metadata["stop_time"] - 0.05) < 1e-12
    # Whether the stopping tick's own row is kept is the engine's business (see docs/fmu.md).
    assert results.t.tolist()[:5] == [0.0, 0.01, 0.02, 0.03, 0.04] and len(results.t) <= 6


def test_fmi3_terminate_simulation_is_a_normal_end(vec3_fmu):
    d = Diagram()
    d.add("vec", FMUBlock(str(vec3_fmu), dt=0.01, outputs=["y"], start_values={"stop_at": 0.02}))
    d.add("u", Constant([1.0, 1.0, 1.0]))
    d.add("k", Constant(0.0))
    d.add("flag", Constant(0.0))
    for name in ("u", "k", "flag"):
        d.connect(f"{name}.y", f"vec.{name}")
    d.record("vec.y")
    results = Simulator(d, fused=False).run(1.0)
    assert results.status == "stopped"
    assert results.metadata["stopped_by"] == "vec"
    assert "terminateSimulation" in results.metadata["stop_reason"]
    assert results.t.tolist() == [0.0, 0.01, 0.02]
    assert results["vec.y"][:, 1].tolist() == [0.0, 0.01, 0.02]


def test_a_run_after_a_stop_starts_the_fmu_afresh(counter_fmu):
    d = Diagram()
    d.add("counter", FMUBlock(str(counter_fmu), dt=0.01, inputs=[], start_values={"stop_at": 0.03}))
    d.record("counter.steps")
    sim = Simulator(d)
    first, second = sim.run(1.0), sim.run(1.0)
    assert first.status == second.status == "stopped"
    assert (first["counter.steps"] == second["counter.steps"]).all()


def test_blocks_run_exits_0_and_says_why_it_stopped(counter_fmu, tmp_path, capsys):
    import json

    from blocks.cli.main import main

    diagram = tmp_path / "stopping.yaml"
    diagram.write_text(
        "name: stopping\nbase_step: 0.01\nduration: 1.0\nblocks:\n"
        f"  counter: {{type: fmu, path: {counter_fmu}, dt: 0.01, inputs: [],"
        " start_values: {stop_at: 0.05}}\n"
        "record: [counter.steps]\n"
    )
    out = tmp_path / "out"
    assert main(["run", str(diagram), "--out", str(out), "--no-plots"]) == 0
    meta = json.loads((out / "metadata.json").read_text())
    assert meta["status"] == "stopped"
    assert "asked to end the simulation" in json.dumps(meta)

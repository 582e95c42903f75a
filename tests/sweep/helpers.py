"""What the sweep tests share: their diagrams, and one member run on its own."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from blocks.diagram_file import load_diagram
from blocks.engine.simulator import Simulator
from blocks.sweep.metrics import evaluate_metrics

HERE = Path(__file__).resolve().parent
#: pid_multirate.yaml with a sweep: reference.final x limit.upper, 8 members in chunks of 4.
PID = HERE / "pid_sweep.yaml"
#: y[k+1] = 1 + a y[k]: members with a huge a overflow at tick 2.
BLOWUP = HERE / "blowup.yaml"


def lag(step: float, duration: float, tail: str = "") -> str:
    """A diagram file: the first-order lag y' = k (r - y) with its effort saturated at
    ±u_max, ticking every ``step`` s for ``duration`` s; ``tail`` adds sections (record:,
    plots:, sweep:)."""
    return f"""\
name: lag
description: A first-order lag y' = k (r - y) with its effort saturated.
base_step: {step}
duration: {duration}
parameters: {{k: 5.0, u_max: 2.0, r: 1.0}}
blocks:
  reference: {{type: step, step_time: 0.1, final: r}}
  error: {{type: sum, signs: "+-"}}
  gain: {{type: gain, K: k}}
  limit: {{type: saturation, lower: -u_max, upper: u_max}}
  state: {{type: integrator, dt: {step}}}
connections:
  - reference.y -> error.u1
  - state.y -> error.u2
  - error.y -> gain.u
  - gain.y -> limit.u
  - limit.y -> state.u
{tail}"""


def single_run_metrics(path, values, metrics, duration=None, overrides=None):
    """The metrics of one member run alone: scalar overrides, the file's own recorder."""
    file = load_diagram(path, overrides=(overrides or {}) | values, duration=duration)
    sim = Simulator(file.diagram, base_step=file.base_step, engine="interpreted")
    results = sim.run(file.duration)
    signals = {name: results[name] for name in results.signals}
    found, failed = evaluate_metrics(metrics, signals, results.t, file.parameters, 1)
    assert not failed
    return {name: float(v[0]) for name, v in found.items()}, results


def closed_form(a: float, ticks: int, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """t and y of blowup.yaml: y[k] = (1 - a^k) / (1 - a)."""
    k = np.arange(ticks)
    return k * dt, (1 - a**k) / (1 - a)

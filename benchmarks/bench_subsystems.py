"""Loading a diagram built of subsystem instances against the same diagram written flat.

Run: ``python benchmarks/bench_subsystems.py`` (``--tiny``: a small case, for a smoke test).
The diagram is a chain of N instances of a subsystem file of 10 blocks (gains, a constant
and a sum, a saturation, a unit delay; each instance its own gain, passed as a parameter),
1,000 blocks for N = 100; the flat file writes the same blocks, values and wires at the top
level. Both are loaded by ``load_diagram`` (read, checked, built, flattened, scheduled),
the subsystem file read afresh each time (its cache emptied), best of several, in CPU
time of this process. The goal: the subsystems cost at most 2x the flat file.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

#: The subsystem: y = sat(K4 K3 (K2 K1 u + bias)) delayed, through 10 blocks.
COMPONENT = """\
parameters: {k: 1.0, bias: 0.1}
inputs: {u: {to: g1.u, width: 1}}
outputs: {y: {from: delay.y, width: 1}}
blocks:
  g1: {type: gain, K: k}
  g2: {type: gain, K: 0.5}
  c: {type: constant, value: bias}
  add: {type: sum, signs: "++"}
  g3: {type: gain, K: 2.0}
  g4: {type: gain, K: 1.0}
  limit: {type: saturation, lower: -10, upper: 10}
  g5: {type: gain, K: 1.0}
  g6: {type: gain, K: 1.0}
  delay: {type: unit_delay, dt: 0.001}
connections:
  - g1.y -> g2.u
  - g2.y -> add.u1
  - c.y -> add.u2
  - add.y -> g3.u
  - g3.y -> g4.u
  - g4.y -> limit.u
  - limit.y -> g5.u
  - g5.y -> g6.u
  - g6.y -> delay.u
"""


def gain(i: int) -> float:
    return 1.0 + 0.001 * i


def nested_text(n: int) -> str:
    lines = ["base_step: 0.001", "duration: 1.0", "blocks:", "  source: {type: constant}"]
    for i in range(n):
        lines.append(f"  s{i}: {{type: subsystem, file: part.yaml, parameters: {{k: {gain(i)}}}}}")
    lines.append("connections:")
    lines.append("  - source.y -> s0.u")
    lines += [f"  - s{i}.y -> s{i + 1}.u" for i in range(n - 1)]
    lines.append(f"record: [s{n - 1}.y]")
    return "\n".join(lines) + "\n"


def flat_text(n: int) -> str:
    """The same diagram written flat: each instance's blocks with its values, ``s3_g1``."""
    blocks = COMPONENT.split("blocks:\n")[1].split("connections:\n")[0].splitlines()
    wires = COMPONENT.split("connections:\n")[1].splitlines()
    lines = ["base_step: 0.001", "duration: 1.0", "blocks:", "  source: {type: constant}"]
    for i in range(n):
        for line in blocks:
            name, spec = line.strip().split(": ", 1)
            spec = spec.replace("K: k}", f"K: {gain(i)}}}").replace("value: bias", "value: 0.1")
            lines.append(f"  s{i}_{name}: {spec}")
    lines.append("connections:")
    lines.append("  - source.y -> s0_g1.u")
    for i in range(n):
        for wire in wires:
            a, b = (end.strip() for end in wire.strip("- ").split("->"))
            lines.append(f"  - s{i}_{a} -> s{i}_{b}")
        if i + 1 < n:
            lines.append(f"  - s{i}_delay.y -> s{i + 1}_g1.u")
    lines.append(f"record: [s{n - 1}_delay.y]")
    return "\n".join(lines) + "\n"


def load_time(path: Path, repeats: int) -> float:
    """Best CPU time (s) of ``load_diagram(path)``, the subsystem files read afresh."""
    from blocks.diagram_file import load_diagram, subsystems

    best = float("inf")
    for _ in range(repeats):
        subsystems._FILES.clear()
        start = time.process_time()
        load_diagram(path)
        best = min(best, time.process_time() - start)
    return best


def measure(instances: int, repeats: int) -> dict[str, float]:
    """Load times of the nested and the flat file, and their ratio; checks they agree."""
    import numpy as np

    from blocks.diagram_file import load_diagram
    from blocks.engine.simulator import Simulator

    with tempfile.TemporaryDirectory() as folder:
        root = Path(folder)
        (root / "part.yaml").write_text(COMPONENT)
        (root / "nested.yaml").write_text(nested_text(instances))
        (root / "flat.yaml").write_text(flat_text(instances))
        nested, flat = load_diagram(root / "nested.yaml"), load_diagram(root / "flat.yaml")
        assert len(nested.diagram.blocks) == len(flat.diagram.blocks) == 10 * instances + 2
        a = Simulator(nested.diagram, base_step=0.001, engine="interpreted").run(0.2)
        b = Simulator(flat.diagram, base_step=0.001, engine="interpreted").run(0.2)
        assert np.array_equal(a[f"s{instances - 1}.y"], b[f"s{instances - 1}_delay.y"])
        load_time(root / "flat.yaml", 1)  # warm: the library imported, the types described
        times = {
            "nested_s": load_time(root / "nested.yaml", repeats),
            "flat_s": load_time(root / "flat.yaml", repeats),
        }
    times["ratio"] = times["nested_s"] / times["flat_s"]
    return times


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--tiny", action="store_true", help="10 instances, 2 repeats")
    parser.add_argument("--instances", type=int, default=100)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)
    instances, repeats = (10, 2) if args.tiny else (args.instances, args.repeats)
    found = measure(instances, repeats)
    print(f"loading {10 * instances + 2} blocks, CPU ms, best of {repeats}:")
    rows = ((f"{instances} subsystem instances", "nested_s"), ("written flat", "flat_s"))
    for label, key in rows:
        print(f"  {label:<26}{found[key] * 1e3:8.1f} ms")
    print(f"  ratio {found['ratio']:.2f} (goal <= 2)")


if __name__ == "__main__":
    main()

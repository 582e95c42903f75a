"""blocks: a block-diagram control-systems toolkit.

Draw a control system as connected blocks (in Python or a YAML file), simulate
it on a multi-rate integer time base, analyse its linear parts with
python-control, and co-simulate with FMUs.
"""

from blocks.engine import (
    Block,
    Diagram,
    Members,
    Port,
    Recorder,
    Results,
    SampleTime,
    Simulator,
)

__version__ = "0.1.0"


def simulate(diagram: Diagram, duration: float, **options: object) -> Results:
    """Run ``diagram`` from t = 0 to ``duration`` (s); options go to :class:`Simulator`."""
    return Simulator(diagram, **options).run(duration)  # type: ignore[arg-type]


__all__ = [
    "Block",
    "Diagram",
    "Members",
    "Port",
    "Recorder",
    "Results",
    "SampleTime",
    "Simulator",
    "__version__",
    "simulate",
]

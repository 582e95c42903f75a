"""Integer, Boolean and Enumeration ports both ways, and FMI 3.0 arrays as ports of their width.

Port components are floats: an integer input takes a whole number (in its type's
range), a Boolean 0 or 1, and anything else stops the run naming the block, the
port and the value. Outputs come back as floats.
"""

from __future__ import annotations

import pytest

from blocks.engine import Diagram, Simulator
from blocks.errors import SimulationError
from blocks.library import Constant
from fmu.block import FMUBlock


def counter_diagram(path, n=3.0, mode=2.0, on=1.0, u=1.0) -> Diagram:
    d = Diagram()
    d.add("counter", FMUBlock(str(path), dt=0.01))
    for name, value in (("u", u), ("n", n), ("mode", mode), ("on", on)):
        d.add(f"{name}_src", Constant(value))
        d.connect(f"{name}_src.y", f"counter.{name}")
    d.record("counter.y", "counter.twice_n", "counter.steps", "counter.next_mode", "counter.off")
    return d


def test_integer_boolean_and_enumeration_ports_both_ways(counter_fmu):
    block = FMUBlock(str(counter_fmu), dt=0.01)
    assert [(p.name, p.width) for p in block.input_ports] == [
        ("u", 1),
        ("n", 1),
        ("mode", 1),
        ("on", 1),
    ]
    assert block.feedthrough_map["twice_n"] == frozenset({"n"})
    block.close()
    results = Simulator(counter_diagram(counter_fmu)).run(0.05)
    assert results["counter.twice_n"][:, 0].tolist() == [6.0] * 6
    assert results["counter.steps"][:, 0].tolist() == [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]
    assert results["counter.next_mode"][:, 0].tolist() == [3.0] * 6
    assert results["counter.off"][:, 0].tolist() == [0.0] * 6
    assert all(isinstance(v, float) for v in results["counter.steps"][:, 0].tolist())


@pytest.mark.parametrize(
    ("inputs", "message"),
    [
        ({"n": 2.5}, r"input port 'n' = 2.5 is not a whole number \(Integer\)"),
        ({"n": 2.0**40}, r"input port 'n' = 1099511627776.0 is not a whole number from "),
        ({"on": 0.5}, r"input port 'on' = 0.5 is not 0 or 1 \(a Boolean\)"),
        ({"on": 2.0}, r"input port 'on' = 2.0 is not 0 or 1"),
        ({"mode": float("nan")}, r"input port 'mode' = nan is not a whole number"),
    ],
)
def test_a_value_the_variable_cannot_take_names_block_port_and_value(counter_fmu, inputs, message):
    with pytest.raises(SimulationError, match=message) as error:
        Simulator(counter_diagram(counter_fmu, **inputs)).run(0.05)
    text = str(error.value)
    assert "t = 0 s (tick 0): block 'counter'" in text
    assert "FMU counter.fmu" in text and "as FMU variable" in text


def test_fmi3_arrays_are_ports_of_their_width(vec3_fmu):
    block = FMUBlock(str(vec3_fmu), dt=0.01)
    # u has <Dimension start="3"/>; y's dimension is the structural parameter n (start 2).
    assert [(p.name, p.width) for p in block.input_ports] == [("u", 3), ("k", 1), ("flag", 1)]
    assert [(p.name, p.width) for p in block.output_ports] == [
        ("y", 2),
        ("twice_k", 1),
        ("not_flag", 1),
    ]
    d = Diagram()
    d.add("u", Constant([1.0, 2.0, 4.0]))
    d.add("k", Constant(-3.0))
    d.add("flag", Constant(1.0))
    d.add("vec", block)
    for name in ("u", "k", "flag"):
        d.connect(f"{name}.y", f"vec.{name}")
    d.record("vec.y", "vec.twice_k", "vec.not_flag")
    results = Simulator(d).run(0.03)
    assert results["vec.y"].tolist() == [[7.0, 0.0], [7.0, 0.01], [7.0, 0.02], [7.0, 0.03]]
    assert results["vec.twice_k"][:, 0].tolist() == [-6.0] * 4
    assert results["vec.not_flag"][:, 0].tolist() == [0.0] * 4


def test_fmi3_array_start_values_and_the_sizing_parameter(vec3_fmu):
    with pytest.raises(SimulationError, match=r"input port 'flag' = 3.0 is not 0 or 1"):
        block = FMUBlock(str(vec3_fmu), dt=0.01)
        block.output(0.0, (0,), [(0.0, 0.0, 0.0), (0.0,), (3.0,)])
    block.close()
    from fmu.errors import FMUFileError

    with pytest.raises(FMUFileError, match="'n' gives the size of array 'y'"):
        FMUBlock(str(vec3_fmu), dt=0.01, start_values={"n": 3})
    with pytest.raises(FMUFileError, match="array 'u' has 3 elements; give a list of as many"):
        FMUBlock(str(vec3_fmu), dt=0.01, start_values={"u": [1.0, 2.0]})


def test_fmi3_float64_arrays_take_the_fast_path(vec3_fmu):
    block = FMUBlock(str(vec3_fmu), dt=0.01, inputs=["u"], outputs=["y"], isolate=False)
    assert block.output(0.0, (0,), [(1.0, 2.0, 3.0)]) == ((6.0, 0.0),)
    assert block.update(0.0, (0,), [(1.0, 2.0, 5.0)]) == (1,)  # changed input: set again
    assert block.output(0.01, (1,), [(1.0, 2.0, 5.0)]) == ((8.0, 0.01),)
    assert block._run.output.__module__ == "fmu.fast_path"
    block.close()

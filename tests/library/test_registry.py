"""Meta-tests over the block registry (python-control's kwargs/docstring tests are the model).

Every registered block type documents every constructor parameter, keeps each
one as an attribute (so diagrams can be saved and rebuilt), and refuses an
unknown keyword.
"""

import control
import pytest

from blocks.errors import DiagramError
from blocks.library import block_class, block_types, describe

TYPES = sorted(block_types())


def test_the_basic_library_is_registered():
    expected = {
        "constant",
        "step",
        "sine",
        "time_function",
        "gain",
        "sum",
        "mux",
        "demux",
        "saturation",
        "unit_delay",
        "zero_order_hold",
        "lti",
        "recorder",
        "function",
        "discrete_callable",
    }
    assert expected <= set(TYPES)


@pytest.mark.parametrize("name", TYPES)
def test_every_parameter_is_documented(name):
    info = describe(name)
    assert info.summary, f"{name} has no docstring"
    undocumented = [p.name for p in info.parameters if not p.doc]
    assert not undocumented, f"{name}: parameters without docs: {undocumented}"


#: Constructor arguments for the block types whose parameters have no defaults.
EXAMPLES = {
    "time_function": {"function": abs},
    "lti": {"system": control.tf([1.0], [1.0, 1.0]), "dt": 0.1},
    "recorder": {"signals": ["a.y"], "widths": [1]},
    "function": {"function": abs, "inputs": {"u": 1}},
    "discrete_callable": {"output": abs, "update": abs},
    "zero_order_hold": {"dt": 0.1},
}


def example(name):
    cls = block_class(name)
    required = [p.name for p in describe(name).parameters if p.required]
    if name in EXAMPLES:
        return cls(**EXAMPLES[name])
    if required:
        pytest.skip(f"{name} needs {required}; its own tests build it")
    return cls()


@pytest.mark.parametrize("name", TYPES)
def test_parameters_rebuild_an_equal_block(name):
    block = example(name)
    params = block.parameters()
    assert set(params) == {p.name for p in describe(name).parameters}
    again = type(block)(**params)
    assert again.parameters().keys() == params.keys()
    assert [p.width for p in again.output_ports] == [p.width for p in block.output_ports]
    assert [p.width for p in again.input_ports] == [p.width for p in block.input_ports]


@pytest.mark.parametrize("name", TYPES)
def test_unknown_keywords_are_refused(name):
    cls = block_class(name)
    with pytest.raises(TypeError):
        cls(no_such_parameter=1)


def test_unknown_type_suggests_the_closest_names():
    with pytest.raises(DiagramError, match="unknown block type 'gian'; did you mean gain"):
        block_class("gian")

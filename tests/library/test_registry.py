"""Meta-tests over the block registry (python-control's kwargs/docstring tests are the model).

Every registered block type documents every constructor parameter, keeps each
one as an attribute (so diagrams can be saved and rebuilt), and refuses an
unknown keyword.
"""

import copy

import control
import pytest

from blocks import Block
from blocks.diagram_file import DiagramFileError, load_text
from blocks.errors import DiagramError, UnknownParameterError
from blocks.library import PID, block_class, block_types, describe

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
    parameters = tuple(p.name for p in describe(name).parameters)
    with pytest.raises(UnknownParameterError) as refused:
        cls(no_such_parameter=1)
    assert isinstance(refused.value, TypeError)  # as Python's own error is: `except` keeps working
    assert str(refused.value) == (
        f"{name} has no parameter 'no_such_parameter' (its parameters: {', '.join(parameters)})"
    )
    assert refused.value.suggestion is None and refused.value.parameters == parameters


@pytest.mark.parametrize("name", TYPES)
def test_a_misspelt_keyword_gets_the_did_you_mean_of_a_diagram_file(name):
    """``PID(Td=...)`` was a bare TypeError where the YAML front end named the parameters;
    every block type answers from the one function, before its constructor runs."""
    cls = block_class(name)
    parameters = [p.name for p in describe(name).parameters]
    for parameter in parameters:
        misspelt = parameter.swapcase() if len(parameter) < 4 else parameter + parameter[-1]
        if misspelt in parameters:
            continue
        with pytest.raises(UnknownParameterError) as refused:
            cls(**{misspelt: 1})  # the required parameters missing too: the keyword is first
        assert refused.value.suggestion == parameter, misspelt
        assert f"has no parameter {misspelt!r}; did you mean {parameter!r}? (its" in str(
            refused.value
        )
        yaml = f"blocks:\n  b: {{type: {name}, {misspelt}: 1}}\n"
        with pytest.raises(DiagramFileError) as in_a_file:
            load_text(yaml, "d.yaml")
        first = str(in_a_file.value).splitlines()[0]  # then the required parameters missing
        assert first == f"d.yaml:2:{15 + len(name)}: block 'b': {refused.value}"


def test_pid_with_td_lists_its_parameters():
    with pytest.raises(TypeError, match=r"pid has no parameter 'Td' \(its parameters: Kp, Ki, Kd"):
        PID(Kp=1.0, Td=0.1)


def test_a_subclass_outside_the_registry_is_answered_the_same_way():
    class Doubler(Block):
        def __init__(self, gain: float = 2.0, width: int = 1) -> None:
            self.gain, self.width = gain, width
            super().__init__(inputs={"u": width}, outputs={"y": width})

    with pytest.raises(UnknownParameterError, match=r"Doubler has no parameter 'gian'; did you"):
        Doubler(gian=3.0)
    assert Doubler(gain=3.0).gain == 3.0
    assert copy.deepcopy(Doubler(width=2)).width == 2  # copies make blocks without arguments
    with pytest.raises(TypeError, match="positional"):
        Doubler(1.0, 2, 3)  # Python's own error for what is not a keyword


def test_a_replaced_constructor_is_read_anew(monkeypatch):
    """The keywords are read per __init__ function, so a patched one (a test's counter)
    does not leave its signature behind for the class."""
    init = PID.__init__
    monkeypatch.setattr(PID, "__init__", lambda self, *args, **kwargs: init(self))
    assert PID(anything=1).Kp == 1.0  # a **kwargs constructor takes any keyword
    monkeypatch.setattr(PID, "__init__", init)
    with pytest.raises(UnknownParameterError):
        PID(anything=1)


def test_unknown_type_suggests_the_closest_names():
    with pytest.raises(DiagramError, match="unknown block type 'gian'; did you mean gain"):
        block_class("gian")

"""Random and mutated diagram files: the loader answers with a DiagramError or a diagram, never
with any other exception."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from blocks.diagram_file import load_text
from blocks.errors import DiagramError
from tests.yaml.test_loader_errors import GOOD

ROOT = Path(__file__).resolve().parents[2]
SEEDS = [GOOD] + [p.read_text() for p in sorted((ROOT / "diagrams").glob("*.yaml"))]
TOKENS = [
    ":",
    "- ",
    "[",
    "]",
    "{",
    "}",
    ",",
    "'",
    '"',
    "&a ",
    "*a",
    "!!python/object:os.system",
    "!!binary",
    "1e999",
    "-1",
    "0",
    ".nan",
    "~",
    "->",
    ".",
    "x",
    "type: gain",
    "  ",
    "\t",
    "#",
    "<<: *a",
    "? ",
    "|",
    ">",
    "2001-02-03",
    "0x1F",
    "yes",
    "__class__",
    "k.y",
]


@st.composite
def mutated(draw):
    lines = draw(st.sampled_from(SEEDS)).splitlines()
    for _ in range(draw(st.integers(1, 4))):
        if not lines:
            break
        i = draw(st.integers(0, len(lines) - 1))
        kind = draw(st.sampled_from(["delete", "duplicate", "swap", "insert", "char", "cut"]))
        if kind == "delete":
            del lines[i]
        elif kind == "duplicate":
            lines.insert(i, lines[i])
        elif kind == "swap":
            j = draw(st.integers(0, len(lines) - 1))
            lines[i], lines[j] = lines[j], lines[i]
        elif kind == "cut":
            lines = lines[:i]
        else:
            line = lines[i]
            pos = draw(st.integers(0, len(line)))
            token = (
                draw(st.sampled_from(TOKENS))
                if kind == "insert"
                else draw(st.characters(codec="utf-8", exclude_categories=("Cs",)))
            )
            end = pos if kind == "insert" else pos + 1
            lines[i] = line[:pos] + token + line[end:]
    return "\n".join(lines) + "\n"


def load_or_diagram_error(text: str) -> None:
    try:
        load_text(text, "fuzz.yaml")
    except DiagramError as exc:
        assert str(exc)  # has a message
        for error in getattr(exc, "errors", [exc]):
            assert error.location, error


@settings(max_examples=250, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mutated())
def test_mutated_files(text):
    load_or_diagram_error(text)


@settings(max_examples=150, deadline=None)
@given(st.text(max_size=200))
def test_random_text(text):
    load_or_diagram_error(text)


@settings(max_examples=100, deadline=None)
@given(
    st.recursive(
        st.none()
        | st.booleans()
        | st.floats()
        | st.integers()
        | st.text(max_size=8)
        | st.sampled_from(["s", "1/(s+1)", "z**2", "k", "s**0.5", "1/s**2"]),
        lambda children: (
            st.lists(children, max_size=4)
            | st.dictionaries(
                st.sampled_from(
                    [
                        "type",
                        "K",
                        "dt",
                        "tf",
                        "ss",
                        "zpk",
                        "num",
                        "den",
                        "A",
                        "B",
                        "C",
                        "D",
                        "zeros",
                        "poles",
                        "gain",
                        "members",
                    ]
                ),
                children,
                max_size=4,
            )
        ),
        max_leaves=20,
    )
)
def test_random_block_parameters(value):
    import yaml

    text = yaml.safe_dump(
        {"blocks": {"a": {"type": "gain", "K": value}, "b": {"type": "lti", "system": value}}}
    )
    load_or_diagram_error(text)


# -- hostile classes: each must end in a located DiagramError or a diagram, quickly ---------

HOSTILE_BASE = """\
base_step: BASE_STEP
duration: DURATION
blocks:
  c: {type: constant, value: VALUE}
  d: {type: unit_delay, dt: DT}
  f: {type: function, function: "REFERENCE", inputs: {u: 1}}
  g: {type: lti, dt: 0.01, system: {tf: "SYSTEM"}}
connections: [c.y -> d.u, d.y -> f.u, f.y -> g.u]
record: [g.y]
"""

_NUMBERS = st.sampled_from(
    ["1", "0.01", "1e308", "-1e308", ".inf", "-.inf", ".nan", "1e17", "1e-300", "0", "-1"]
)


@st.composite
def nested(draw):
    depth = draw(st.integers(0, 120))
    opening, closing = draw(st.sampled_from([("[", "]"), ("{x: ", "}"), ("[&a ", ", *a]")]))
    return opening * depth + "1" + closing * depth


@st.composite
def transfer_function(draw):
    inner = draw(st.sampled_from(["s", "s + 1", "1/s", "s**2 + 0.5*s + 1", "z"]))
    for _ in range(draw(st.integers(1, 3))):
        power = draw(st.integers(-(10**6), 10**6) | st.sampled_from(["1e300", "0.5", "n"]))
        inner = f"({inner})**{power}"
    return inner


REFERENCE_PARTS = st.sampled_from(
    ["this", "os", "s", "join", "__class__", "__subclasses__", "_x", "sys", "", "1", "class"]
)


@st.composite
def reference(draw):
    module = ".".join(draw(st.lists(REFERENCE_PARTS, min_size=1, max_size=3)))
    name = ".".join(draw(st.lists(REFERENCE_PARTS, min_size=1, max_size=3)))
    return f"{module}:{name}"


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    base_step=st.just("0.01") | _NUMBERS,  # a good one half the time: the later stages run
    duration=st.just("1") | _NUMBERS,
    dt=st.just("0.01") | _NUMBERS,
    value=nested(),
    code=reference(),
    system=transfer_function(),
)
def test_hostile_files(base_step, duration, dt, value, code, system):
    import sys

    imported_before = "this" in sys.modules
    text = (
        HOSTILE_BASE.replace("BASE_STEP", base_step)
        .replace("DURATION", duration)
        .replace("DT", dt)
        .replace("VALUE", value)
        .replace("REFERENCE", code)
        .replace("SYSTEM", system)
    )
    try:
        load_text(f"parameters: {{n: 100000}}\n{text}", "fuzz.yaml", resolve_code=False)
    except DiagramError as exc:
        for error in getattr(exc, "errors", [exc]):
            assert error.location, error
    assert imported_before or "this" not in sys.modules  # check never imports code


@settings(max_examples=60, deadline=None)
@given(value=nested() | transfer_function() | st.text(max_size=60))
def test_hostile_set_values(value):
    try:
        load_text(GOOD, "fuzz.yaml", overrides={"src.value": value, "k": value})
    except DiagramError as exc:
        for error in getattr(exc, "errors", [exc]):
            assert error.location, error


# -- every parameter of every block type, given a hostile value --------------------------------

#: Parameters that a block of the type cannot be built without, and good values for them.
REQUIRED = {
    "lti": {"system": '{tf: "1/(s + 1)"}', "dt": "0.01"},
    "zero_order_hold": {"dt": "0.01"},
    "recorder": {"signals": "[c.y]", "widths": "[1]"},
    "function": {"function": "'t'"},
    "time_function": {"function": "'t'"},
    "discrete_callable": {"output": "'t'", "update": "'t'"},
    "from_file": {"file": "table.csv"},
    "fmu": {"path": "model.fmu", "dt": "0.01"},
}
HOSTILE_NUMBERS = [
    "-1", "0", ".inf", "-.inf", ".nan", "1e308", "-1e308", "1e-300", "2.5", "100000000000",
    "true", "[]", "[1]", "[[1]]", "[.nan]", "{x: 1}", "'1/0'", "{members: [1, .nan]}",
    '{tf: "1/z", dt: -1}', "{tf: {num: [1], den: [1, .nan]}, dt: .inf}",
]  # fmt: skip


def _parameters() -> list[tuple[str, str]]:
    from blocks.library.registry import block_types, describe

    return [(t, p.name) for t in block_types() for p in describe(t).parameters]


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # numpy's, on the NaN it is given
@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(_parameters()), st.sampled_from(HOSTILE_NUMBERS))
@example(("lti", "system"), '{tf: "1/z", dt: -1}')  # the reproducers: tracebacks once
@example(("lti", "system"), '{tf: "1/z", dt: -.inf}')
@example(("lti", "system"), '{tf: "1/z", dt: [1]}')
@example(("two_link_arm", "substeps"), "1e308")
@example(("pid", "width"), "100000000000")
def test_every_block_parameter_given_a_hostile_number(parameter, value):
    """A located error or a diagram, for each block type's parameters: never a traceback.

    The block is the only one, so that the error is its own (its inputs are left
    unconnected: a located error too, reported once its parameters are right).
    """
    block_type, name = parameter
    params = dict(REQUIRED.get(block_type, {}), **{name: value})
    body = ", ".join(f"{k}: {v}" for k, v in params.items())
    text = f"base_step: 0.01\nblocks:\n  b: {{type: {block_type}, {body}}}\n"
    load_or_diagram_error(text)

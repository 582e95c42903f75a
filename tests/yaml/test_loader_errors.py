"""Every mistake in a diagram file is reported at its exact FILE:LINE:COLUMN."""

from __future__ import annotations

import textwrap

import pytest

from blocks.diagram_file import DiagramFileError, load_text
from blocks.errors import BlocksError, DiagramError

GOOD = """\
name: t
base_step: 0.001
duration: 0.01
parameters:
  k: 2.0
blocks:
  src:
    type: constant
    value: [1.0, 2.0]
  g:
    type: gain
    K: k
    width: 2
connections:
  - src.y -> g.u
record: [g.y]
"""


def errors_of(text: str, **options) -> list[str]:
    with pytest.raises(DiagramFileError) as info:
        load_text(textwrap.dedent(text), "d.yaml", **options)
    lines = str(info.value).splitlines()
    assert all(e.location for e in info.value.errors)
    return lines


def test_the_good_file_loads():
    loaded = load_text(GOOD, "d.yaml")
    assert list(loaded.diagram.blocks) == ["src", "g", "recorder"]
    assert loaded.base_step == 0.001 and loaded.duration == 0.01
    assert loaded.locations["g"] == "d.yaml:10:3"


CASES = {
    "yaml syntax": (
        GOOD.replace("value: [1.0, 2.0]", "value: [1.0, 2.0"),
        ["d.yaml:10:4: YAML syntax: "],
    ),
    "unknown top-level key": (
        GOOD.replace("duration:", "duraton:"),
        ["d.yaml:3:1: unknown key 'duraton' in the file; did you mean 'duration'?"],
    ),
    "unknown block type": (
        GOOD.replace("type: gain", "type: gian"),
        ["d.yaml:11:11: block 'g': unknown block type 'gian'; did you mean gain"],
    ),
    "unknown parameter": (
        GOOD.replace("width: 2", "widht: 2"),
        [
            "d.yaml:13:5: block 'g': gain has no parameter 'widht'; did you mean 'width'? "
            "(its parameters: K, width)"
        ],
    ),
    "missing parameter": (
        GOOD.replace(
            "    type: gain\n    K: k\n    width: 2", "    type: zero_order_hold\n    width: 2"
        ),
        ["d.yaml:10:3: block 'g': zero_order_hold needs the parameter 'dt'"],
    ),
    "ill-typed parameter": (
        GOOD.replace("width: 2", "width: 2.5"),
        ["d.yaml:13:12: block 'g' parameter 'width': must be a whole number, got 2.5"],
    ),
    "parameter refused by the constructor": (
        GOOD.replace("    type: gain\n    K: k\n    width: 2", "    type: sum\n    signs: '+*'"),
        ["d.yaml:12:12: block 'g': sum: signs must be a string of + and -"],
    ),
    "undefined name in an expression": (
        GOOD.replace("K: k", "K: 2 * kk"),
        ["d.yaml:12:8: block 'g' parameter 'K': undefined name 'kk' in '2 * kk'; did you mean k?"],
    ),
    "undefined name in a parameter": (
        GOOD.replace("k: 2.0", "k: 2.0\n  m: q + 1"),
        ["d.yaml:6:6: parameter 'm': undefined name 'q' in 'q + 1'"],
    ),
    "expression refused": (
        GOOD.replace("K: k", "K: k.__class__"),
        ["d.yaml:12:8: block 'g' parameter 'K': attribute access not allowed in 'k.__class__'"],
    ),
    "element of a vector": (
        GOOD.replace("value: [1.0, 2.0]", "value: [1.0, nope]"),
        ["d.yaml:9:18: block 'src' parameter 'value': undefined name 'nope'"],
    ),
    "unknown port": (
        GOOD.replace("src.y -> g.u", "src.y -> g.x"),
        ["d.yaml:15:14: g.x: block 'g' has no input port 'x' (its inputs: u (2))"],
    ),
    "output used as input": (
        GOOD.replace("src.y -> g.u", "src.y -> g.y"),
        ["d.yaml:15:14: g.y: block 'g' has no input port 'y'; 'y' is an output port"],
    ),
    "unknown block in a connection": (
        GOOD.replace("src.y -> g.u", "sorc.y -> g.u"),
        ["d.yaml:15:5: sorc.y: no block called 'sorc'; did you mean src?"],
    ),
    "width mismatch": (
        GOOD.replace("width: 2", "width: 3"),
        ["d.yaml:15:14: cannot connect src.y (width 2) to g.u (width 3): widths differ"],
    ),
    "unconnected input": (
        GOOD.replace("  - src.y -> g.u\n", "  []\n"),
        ["d.yaml:10:3: input g.u (width 2) is not connected"],
    ),
    "input driven twice": (
        GOOD.replace("  - src.y -> g.u\n", "  - src.y -> g.u\n  - g.y -> g.u\n"),
        ["d.yaml:16:12: input g.u is driven twice: by src.y and by g.y"],
    ),
    "connection syntax": (
        GOOD.replace("src.y -> g.u", "src.y => g.u"),
        ["d.yaml:15:5: connection 1: a connection is written source.port -> target.port"],
    ),
    "unknown recorded port": (
        GOOD.replace("record: [g.y]", "record: [g.y, g.z]"),
        ["d.yaml:16:15: g.z: block 'g' has no output port 'z' (its outputs: y (2))"],
    ),
    "non-positive duration": (
        GOOD.replace("duration: 0.01", "duration: 0"),
        ["d.yaml:3:11: 'duration': must be a positive number of seconds"],
    ),
    "negative base step from an expression": (
        GOOD.replace("base_step: 0.001", "base_step: -k"),
        ["d.yaml:2:12: base_step must be positive and finite, got -2.0 s"],
    ),
    "sample time not a multiple of the base step": (
        GOOD.replace(
            "    type: gain\n    K: k\n    width: 2",
            "    type: zero_order_hold\n    width: 2\n    dt: 0.0015",
        ),
        [
            "d.yaml:13:9: block 'g': sample period 0.0015 s is not a whole multiple of the base "
            "step 0.001 s"
        ],
    ),
    "duplicate key": (
        GOOD.replace("    K: k\n", "    K: k\n    K: 3\n"),
        ["d.yaml:13:5: duplicate key 'K' (first at line 12)"],
    ),
    "block name": (
        GOOD.replace("  g:\n", "  2g:\n").replace("g.", "2g."),
        ["d.yaml:10:3: '2g' in 'blocks': names start with a letter"],
    ),
    "plot component out of range": (
        GOOD + "plots:\n  - signals: ['g.y[2]']\n",
        ["d.yaml:18:15: g.y has width 2: component [2] does not exist"],
    ),
    "record mapping": (
        GOOD.replace("record: [g.y]", "record: {signal: [g.y]}"),
        ["d.yaml:16:10: unknown key 'signal' in 'record'; did you mean 'signals'?"],
    ),
    "plot without signals": (
        GOOD + "plots:\n  - title: x\n    axes: [{signals: [g.y], ylable: q}]\n",
        ["d.yaml:19:29: unknown key 'ylable' in plot 1, axes 1; did you mean 'ylabel'?"],
    ),
    "a file that is not a mapping": ("- 1\n- 2\n", ["d.yaml:1:1: a diagram file is a mapping"]),
}


@pytest.mark.parametrize("case", list(CASES))
def test_error_location(case):
    text, expected = CASES[case]
    lines = errors_of(text)
    for want in expected:
        assert any(line.startswith(want) for line in lines), (want, lines)


def test_algebraic_loop_names_each_block_at_its_line():
    text = """\
    base_step: 0.001
    blocks:
      a:
        type: gain
      b:
        type: gain
    connections:
      - a.y -> b.u
      - b.y -> a.u
    """
    lines = errors_of(text)
    assert lines[0].startswith("d.yaml:3:3: algebraic loop through blocks a, b: a.u -> a.y")
    assert lines[1].startswith("d.yaml:5:3: block 'b' is in the algebraic loop too (b.u -> b.y)")


def test_all_errors_of_a_file_at_once():
    text = (
        GOOD.replace("type: gain", "type: gian")
        .replace("value: [1.0, 2.0]", "value: [1.0, 2.0]\n    colour: red")
        .replace("k: 2.0", "k: 2.0\n  m: z")
    )
    lines = errors_of(text)
    assert [line.split(": ")[0] for line in lines] == ["d.yaml:6:6", "d.yaml:11:5", "d.yaml:13:11"]


def test_a_failed_parameter_does_not_cascade():
    lines = errors_of(GOOD.replace("k: 2.0", "k: nothing"))
    assert len(lines) == 1 and lines[0].startswith("d.yaml:5:6: parameter 'k'")


def test_errors_are_diagram_errors_without_other_exceptions():
    with pytest.raises(DiagramError):
        load_text("blocks: {a: {type: gain, K: '1/0'}}", "d.yaml")
    with pytest.raises(BlocksError):
        load_text(": : :", "d.yaml")


def test_lti_literal_mistakes():
    text = GOOD.replace(
        "    type: gain\n    K: k\n    width: 2",
        "    type: lti\n    system: {tf: {num: [1], dem: [1, 1]}}\n    dt: 0.001",
    )
    lines = errors_of(text)
    assert lines[0].startswith(
        "d.yaml:12:13: block 'g' parameter 'system': tf: unknown field 'dem'"
    )


def test_override_mistakes_name_the_option():
    lines = errors_of(GOOD, overrides={"kk": "3"})
    assert lines == [
        "--set kk=3: no parameter called 'kk'; did you mean k?; use "
        "block.param=VALUE for a block's parameter"
    ]
    lines = errors_of(GOOD, overrides={"g.K": "[1, zz]"})
    assert lines[0].startswith("--set g.K=[1, zz]: block 'g' parameter 'K': undefined name 'zz'")


def test_yaml_syntax_error_gives_the_context():
    lines = errors_of(GOOD.replace("value: [1.0, 2.0]", "value: [1.0, 2.0"))
    assert lines[0].startswith("d.yaml:10:4: YAML syntax: ")
    assert lines[0].endswith("(while parsing a flow sequence that starts at line 9)")


def test_a_parameter_nothing_uses_is_a_warning():
    loaded = load_text(GOOD.replace("k: 2.0", "k: 2.0\n  unused: 3"), "d.yaml")
    assert loaded.warnings == ["d.yaml:6:3: warning: parameter 'unused' is never used"]
    assert load_text(GOOD, "d.yaml").warnings == []


MERGED = """\
base_step: 0.001
blocks:
  c: {type: constant, value: [1.0, 2.0]}
  s1: &sum2
    type: sum
    signs: "++"
    width: 2
  s2:
    <<: *sum2
    signs: "+-"
connections: [c.y -> s1.u1, c.y -> s1.u2, s1.y -> s2.u1, c.y -> s2.u2]
"""


def test_merge_keys_share_settings_and_locate_mistakes_at_the_anchor():
    blocks = load_text(MERGED, "m.yaml").diagram.blocks
    assert (blocks["s2"].signs, blocks["s2"].width) == ("+-", 2)
    lines = errors_of(MERGED.replace('signs: "++"', 'signs: "++"\n    widht: 3'))
    assert [line.split(": ")[0:2] for line in lines] == [
        ["d.yaml:7:5", "block 's1'"],
        ["d.yaml:7:5", "block 's2'"],
    ]
    lines = errors_of(MERGED.replace("<<: *sum2", "<<: [1, 2]"))
    assert lines[0].startswith("d.yaml:9:10: a merge key (<<) takes a mapping")

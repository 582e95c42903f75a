"""Small inputs that asked for huge work or ended in a traceback: each is one located line.

Deep nesting, non-finite sample times, durations past the tick cap, runs whose
records outgrow the memory, transfer functions of huge degree, ``--set`` alias
bombs, too many blocks, ``analyze --at 1e308``.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from blocks.cli.main import main
from blocks.diagram_file import DiagramFileError, load_text
from blocks.diagram_file.limits import MAX_LTI_ORDER, MAX_TICKS
from blocks.diagram_file.locate import node_cap

BASE = """\
base_step: 0.01
duration: 1
blocks:
  c: {type: constant, value: 1}
  g: {type: gain}
connections: [c.y -> g.u]
record: [g.y]
"""

#: 7 levels of 9 aliases each: 9**7 (4.8 million) numbers from under 300 characters.
BOMB = "[&a [1, 2, 3, 4, 5, 6, 7, 8, 9], " + ", ".join(
    f"&{name} [{', '.join([f'*{prev}'] * 9)}]" for prev, name in zip("abcde", "bcdef", strict=True)
)
BOMB += ", [" + ", ".join(["*f"] * 9) + "]]"
ONES = ", ".join(["1"] * 300)
POLES = ", ".join(["-1"] * 300)


def one_error(text: str, **kwargs) -> str:
    """The single located message loading ``text`` gives."""
    with pytest.raises(DiagramFileError) as caught:
        load_text(text, "d.yaml", **kwargs)
    lines = str(caught.value).splitlines()
    assert len(lines) == 1, lines
    return lines[0]


@pytest.mark.parametrize(
    "value",
    [
        "[" * 5000 + "]" * 5000,  # libyaml's own nesting limit
        "[" * 60 + "]" * 60,
        "{x: " * 60 + "1" + "}" * 60,
        "&a [*a]",  # a list that contains itself
    ],
)
def test_deep_nesting_is_refused_at_its_line(value):
    message = one_error(BASE.replace("value: 1", f"value: {value}"))
    assert message.startswith("d.yaml:4:")
    assert "nest" in message


def test_deep_block_style_nesting():
    deep = "".join("  " * (i + 3) + "-\n" for i in range(900))
    message = one_error(
        BASE.replace("  c: {type: constant, value: 1}\n", f"  c:\n    value:\n{deep}")
    )
    assert message.startswith("d.yaml:") and "more than 50 levels deep" in message


def node_visits(monkeypatch) -> list[int]:
    """A list that grows by one for every YAML node the loader's walker reaches."""
    from blocks.diagram_file.locate import _Walker

    visits: list[int] = []
    visit = _Walker.visit

    def counted(self, node, depth):
        visits.append(depth)
        return visit(self, node, depth)

    monkeypatch.setattr(_Walker, "visit", counted)
    return visits


def test_chains_of_merge_keys_stay_within_the_caps(monkeypatch):
    """39 levels of doubling merges would be 2**39 keys; the walk stops at the node cap."""
    chain = "".join(f"  a{k}: &a{k} {{<<: [*a{k - 1}, *a{k - 1}]}}\n" for k in range(1, 40))
    text = f"parameters:\n  a0: &a0 {{x: 1}}\n{chain}" + BASE
    visits = node_visits(monkeypatch)
    assert "nodes (aliases?)" in one_error(text)
    assert len(visits) == node_cap(text) + 1  # the work is the cap's, not the expansion's


@pytest.mark.parametrize("dt", [".inf", "-.inf", ".nan", "-1", "0"])
def test_sample_times_that_are_not_positive_and_finite(dt):
    message = one_error(BASE.replace("g: {type: gain}", f"g: {{type: unit_delay, dt: {dt}}}"))
    assert message.startswith("d.yaml:5:")
    assert "block 'g'" in message


@pytest.mark.parametrize("duration", ["1e308", "1e17", "1e300 * 1e3"])
def test_a_duration_past_the_tick_cap(duration):
    message = one_error(BASE.replace("duration: 1", f"duration: {duration}"))
    assert message.startswith("d.yaml:2:11: duration")
    assert f"more than {MAX_TICKS:.0e} base steps of 0.01 s, the cap of a run" in message


def test_a_duration_option_past_the_tick_cap():
    message = one_error(BASE, duration=1e300)
    assert message.startswith("--duration: duration 1e+300 s: more than")


def test_records_larger_than_the_disk_are_a_warning(monkeypatch):
    monkeypatch.setattr("blocks.diagram_file.run_size.free_disk", lambda: 2**30)
    loaded = load_text(BASE.replace("duration: 1", "duration: 1e11"), "d.yaml")
    (warning,) = loaded.warnings
    assert warning.startswith("d.yaml:2:11: warning: the run records 1e+13 rows of 1 values")
    assert "(about 746 TiB on disk), more than the disk has free (1 GiB)" in warning
    decimated = BASE.replace("duration: 1", "duration: 1e7").replace(
        "record: [g.y]", "record: {signals: [g.y], dt: 1}"
    )
    assert load_text(decimated, "d.yaml").warnings == []  # 1e7 rows of 82 bytes


@pytest.mark.parametrize(
    ("system", "message"),
    [
        ('{tf: "1/(s + 1)**100000"}', "degree 100000, past the cap of"),
        ('{tf: "((s + 1)**20)**20"}', "degree 400, past the cap of"),
        ('{tf: "s**1e300"}', "degree 1000000000000000052504760255204420248704468581"),
        ('{tf: "s**n"}', "degree 1000, past the cap"),
        ('{tf: "1/s**-300"}', "degree 300, past the cap"),
        ("{tf: {num: [1], den: [" + ONES + "]}}", "order 299, past the cap"),
        ("{zpk: {zeros: [], poles: [" + POLES + "], gain: 1}}", "300 poles"),
        ('{tf: "s**0.5"}', "Exponent must be an integer"),
    ],
)
def test_huge_transfer_functions_are_refused(system, message):
    text = BASE.replace("g: {type: gain}", f"g: {{type: lti, dt: 0.01, system: {system}}}")
    error = one_error(f"parameters: {{n: 1000}}\n{text}")
    assert error.startswith("d.yaml:6:") and "block 'g' parameter 'system'" in error
    assert message in error


def test_the_largest_transfer_function_allowed_is_read():
    from blocks.diagram_file.lti_literals import degree
    from blocks.diagram_file.values import Reader

    system = Reader(env={}).read({"tf": f"1/(s + 1)**{MAX_LTI_ORDER}"})
    assert degree(system) == MAX_LTI_ORDER


def test_a_set_alias_bomb_is_capped(tmp_path, capsys, monkeypatch):
    assert len(BOMB) < 300
    path = tmp_path / "d.yaml"
    path.write_text(BASE)
    visits = node_visits(monkeypatch)
    assert main(["check", str(path), "--set", f"c.value={BOMB}"]) == 2
    # The file's nodes, then the --set value's up to its cap (4.8 million if expanded).
    assert len(visits) <= node_cap(BASE) + node_cap(BOMB) + 1
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("--set c.value=[&a [1, 2")
    assert "nodes (aliases?), the cap" in err[0]


def test_a_set_value_nested_too_deeply(tmp_path, capsys):
    path = tmp_path / "d.yaml"
    path.write_text(BASE)
    assert main(["check", str(path), "--set", "c.value=" + "[" * 80 + "]" * 80]) == 2
    assert "more than 50 levels deep, the cap" in capsys.readouterr().err


def test_too_many_blocks(monkeypatch):
    monkeypatch.setattr("blocks.diagram_file.loader.MAX_BLOCKS", 1)
    assert one_error(BASE) == "d.yaml:3:1: the file has 2 blocks, more than the cap of 1"


def test_analyze_at_a_time_past_the_tick_cap(tmp_path: Path, capsys):
    path = tmp_path / "d.yaml"
    path.write_text(BASE)
    code = main(["analyze", str(path), "--closed-loop", "--at", "1e308", "--no-plots"])
    assert code == 2
    err = capsys.readouterr().err
    assert err == (
        f"blocks analyze: error: --at 1e+308: more than {MAX_TICKS:.0e} base steps of 0.01 s, "
        "the cap of a run\n"
    )


def test_a_tiny_period_is_refused_at_its_line():
    text = BASE.replace("base_step: 0.01\n", "").replace("constant, value: 1", "sine")
    message = one_error(text.replace("g: {type: gain}", "g: {type: unit_delay, dt: 1e-300}"))
    assert message.startswith(
        "d.yaml:4:29: block 'g': the sample time 1e-300 s (offset 0.0 s) is finer than the "
        "engine resolves (1e-12 s)"
    ), message


def test_a_huge_width_is_refused_at_its_line():
    text = BASE.replace("g: {type: gain}", "g: {type: sine, width: 100000000000}")
    message = one_error(text.replace("connections: [c.y -> g.u]\n", ""))
    assert message == (
        "d.yaml:5:26: block 'g' parameter 'width': must be a whole number of at most 1000000 in "
        "size (the cap of a width or a count), got 1e+11"
    )


def test_a_width_past_the_cap_that_no_parameter_gives_is_refused_at_the_block():
    widths = ", ".join(["600000"] * 2)  # each within the cap, the mux's output past it
    text = BASE.replace("g: {type: gain}", f"g: {{type: mux, widths: [{widths}]}}")
    message = one_error(text.replace("connections: [c.y -> g.u]\n", ""))
    assert message == (
        "d.yaml:5:26: block 'g': port 'y' has width 1200000, more than the cap of 1000000"
    )


@pytest.mark.parametrize(
    "value", ['!!python/object/apply:os.system ["echo no"]', "!!set {1, 2}", "!custom [1]"]
)
def test_tagged_collections_are_refused_not_ignored(value):
    message = one_error(BASE.replace("value: 1", f"value: {value}"))
    assert message.startswith("d.yaml:4:30: YAML tag ")
    assert "is not allowed (a diagram file takes plain mappings and lists)" in message


# -- parameters of one number: a list, a boolean, a NaN or a huge whole number is refused ---

ONE_NUMBER = """\
base_step: 0.01
blocks:
  b: {type: TYPE, PARAM: VALUE}
"""


@pytest.mark.parametrize(
    ("block", "param"),
    [
        ("sine", "frequency"),  # these ran, then failed at t = 0 with a TypeError
        ("sine", "phase"),
        ("step", "step_time"),
        ("ramp", "slope"),
        ("unit_delay", "dt"),  # `dt: true` was a period of 1 s
        ("pulse", "period"),
    ],
)
@pytest.mark.parametrize("value", ["[1]", "[]", "[[1]]", "true", ".nan", "{x: 1}", "'0 * inf'"])
def test_a_parameter_of_one_number_takes_one_number(block, param, value):
    text = ONE_NUMBER.replace("TYPE", block).replace("PARAM", param).replace("VALUE", value)
    message = one_error(text)
    column = text.splitlines()[2].index(f"{param}: {value}") + len(param) + 3  # 1-based
    assert message.startswith(f"d.yaml:3:{column}: block 'b' parameter '{param}': "), message
    assert "must be one number" in message
    assert "Error" not in message  # no exception class: the value is named in plain words


@pytest.mark.parametrize("value", ["1e308", "100000000000", "2**70", "-1e20"])
def test_a_whole_number_parameter_is_capped(value):
    text = BASE.replace("g: {type: gain}", f"g: {{type: two_link_arm, substeps: {value}}}")
    message = one_error(text.replace("connections: [c.y -> g.u]\n", "").replace("g.y", "g.q"))
    assert message.startswith("d.yaml:5:37: block 'g' parameter 'substeps': ")
    assert "a whole number of at most 1000000 in size (the cap of a width or a count)" in message


def test_a_huge_width_is_refused_before_the_block_allocates(monkeypatch):
    """A pid of width 10**7 allocated its gain vectors before the width cap was checked."""
    import tracemalloc

    monkeypatch.setattr("blocks.diagram_file.values.MAX_COUNT", 1000)
    text = BASE.replace("g: {type: gain}", "g: {type: pid, width: 10000000}")
    text = text.replace("connections: [c.y -> g.u]\n", "")
    tracemalloc.start()
    try:
        message = one_error(text)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert message.startswith("d.yaml:5:25: block 'g' parameter 'width': ")
    assert "at most 1000 in size" in message
    assert peak < 20 * 2**20  # eight vectors of 10**7 floats would be 640 MB


def test_reference_lines_and_markers_are_finite_numbers():
    """They went into metadata.json as NaN and Infinity, which JSON does not have."""
    text = BASE + (
        "plots:\n"
        "  - {signals: [g.y], hlines: [.inf, {value: '0 * inf'}],\n"
        "     markers: [{signal: g.y, reaches: .nan}]}\n"
    )
    with pytest.raises(DiagramFileError) as caught:
        load_text(text, "d.yaml")
    assert str(caught.value).splitlines() == [
        "d.yaml:9:31: reference line: must be a finite number, got inf",
        "d.yaml:9:45: reference line: must be a finite number, got nan",
        "d.yaml:10:39: marker: must be a finite number, got nan",
    ]

"""Every mistake of a subsystem is reported in the file where it is written, at its line,
followed by the chain of the blocks that include it; the including file's mistakes name
the subsystem file."""

from __future__ import annotations

import pytest

from blocks.cli.main import main
from blocks.diagram_file import DiagramFileError, load_diagram

from .test_subsystems import write

#: A subsystem file whose parameter ``bias`` has no default.
AFFINE = """\
parameters:
  k: 2.0
  bias: ~
  n: 1
inputs:
  u: {to: gain.u, width: n}
outputs:
  y: add.y
blocks:
  gain: {type: gain, K: k, width: n}
  offset: {type: constant, value: bias}
  add: {type: sum, signs: "++", width: n}
connections:
  - gain.y -> add.u1
  - offset.y -> add.u2
"""


def errors_of(path, **options) -> list[str]:
    with pytest.raises(DiagramFileError) as caught:
        load_diagram(path, **options)
    return str(caught.value).splitlines()


def test_the_including_file_s_mistakes_name_the_subsystem_file(tmp_path):
    path = write(
        tmp_path,
        {
            "top.yaml": """\
            base_step: 1.0
            duration: 1.0
            blocks:
              source: {type: constant, value: [1.0, 2.0]}
              a: {type: subsystem, file: affine.yaml, parameters: {kk: 1}}
              b: {type: subsystem, file: missing.yaml}
              c: {type: subsystem, file: ../outside.yaml}
              d: {type: subsystem, file: affine.yaml, parameters: {bias: 1}}
            connections: [source.y -> a.u, source.y -> d.u]
            record: [d.gain.z]
            """,
            "affine.yaml": AFFINE,
            "../outside.yaml": "inputs: {u: g.u}\nblocks: {g: {type: gain}}\n",
        },
    )
    top, sub = tmp_path / "top.yaml", tmp_path / "affine.yaml"
    assert errors_of(path) == [
        f"{top}:5:56: subsystem 'a': {sub} has no parameter 'kk'; did you mean k? "
        "(its parameters: k, bias, n)",
        f"{top}:5:3: subsystem 'a': {sub} needs the parameter 'bias' (declared without a "
        f"default at {sub}:3:3); pass it in `parameters:`",
        f"{top}:6:30: subsystem 'b': no such subsystem file 'missing.yaml' (looked in {tmp_path})",
        f"{top}:7:30: subsystem 'c': '../outside.yaml' leads out of the diagram's folder (to "
        f"{tmp_path.parent / 'outside.yaml'}); a subsystem file comes from the folder of the "
        f"diagram, {tmp_path}, or a folder of the search path ($BLOCKS_SUBSYSTEM_PATH)",
        # the width mismatch across the border: d.u has the width of gain.u, n = 1
        f"{top}:9:44: cannot connect source.y (width 2) to d.u (width 1): widths differ",
        f"{top}:10:10: d.gain.z: block 'd.gain' has no output port 'z' (its outputs: y (1))",
    ]


def test_a_search_path_lets_a_file_come_from_elsewhere(tmp_path, monkeypatch):
    library = tmp_path / "library"
    write(library, {"affine.yaml": AFFINE.replace("bias: ~", "bias: 0.5")})
    path = write(
        tmp_path / "work",
        {
            "top.yaml": """\
            base_step: 1.0
            blocks:
              source: {type: constant}
              a: {type: subsystem, file: affine.yaml}
            connections: [source.y -> a.u]
            """
        },
    )
    assert "no such subsystem file 'affine.yaml'" in errors_of(path)[0]
    assert "a.gain" in load_diagram(path, search_path=[library]).diagram.blocks
    monkeypatch.setenv("BLOCKS_SUBSYSTEM_PATH", str(library))
    assert "a.gain" in load_diagram(path).diagram.blocks


def test_mistakes_inside_are_located_in_the_subsystem_file_with_the_chain(tmp_path):
    path = write(
        tmp_path,
        {
            "top.yaml": """\
            base_step: 1.0
            duration: 1.0
            blocks:
              source: {type: constant, value: 1.0}
              bad: {type: subsystem, file: parts/bad.yaml}
            connections: [source.y -> bad.u]
            """,
            "parts/bad.yaml": """\
            record: [g.y]
            inputs:
              u: [g.u, gg.u]
              v: {to: h.u, width: 3}
              w: g.u
            outputs:
              y: g.x
            blocks:
              g: {type: gain, widht: 2}
              h: {type: gain, width: 2}
            """,
        },
    )
    bad = tmp_path / "parts" / "bad.yaml"
    chain = f" (in subsystem 'bad' of {tmp_path / 'top.yaml'}:5:3)"
    assert errors_of(path) == [
        f"{bad}:1:1: a subsystem file says nothing of running: 'record' belongs in the "
        f"diagram that includes it{chain}",
        f"{bad}:9:19: block 'g': gain has no parameter 'widht'; did you mean 'width'? (its "
        f"parameters: K, width){chain}",
        f"{bad}:3:12: gg.u: no block called 'gg'; did you mean g?{chain}",
        f"{bad}:4:23: subsystem input 'v' is declared of width 3, but h.u has width 2{chain}",
    ]
    (tmp_path / "parts" / "bad.yaml").write_text(
        bad.read_text().replace("record: [g.y]\n", "").replace(", widht: 2", "")
    )
    chain = f" (in subsystem 'bad' of {tmp_path / 'top.yaml'}:5:3)"
    assert errors_of(path) == [
        f"{bad}:2:12: gg.u: no block called 'gg'; did you mean g?{chain}",
        f"{bad}:3:23: subsystem input 'v' is declared of width 3, but h.u has width 2{chain}",
        f"{bad}:4:6: subsystem input 'w': g.u is driven by input 'u' already (an input is "
        f"driven by one wire){chain}",
        f"{bad}:6:6: g.x: block 'g' has no output port 'x' (its outputs: y (1)){chain}",
    ]


def test_an_include_cycle_is_refused_naming_its_files(tmp_path):
    path = write(
        tmp_path,
        {
            "top.yaml": """\
            blocks:
              source: {type: constant}
              cyc: {type: subsystem, file: a.yaml}
            connections: [source.y -> cyc.u]
            """,
            "a.yaml": """\
            inputs: {u: g.u}
            outputs: {y: g.y}
            blocks:
              g: {type: gain}
              inner: {type: subsystem, file: sub/b.yaml}
            """,
            "sub/b.yaml": """\
            inputs: {u: g.u}
            outputs: {y: g.y}
            blocks:
              g: {type: gain}
              back: {type: subsystem, file: ../a.yaml}
            """,
        },
    )
    a, b = tmp_path / "a.yaml", tmp_path / "sub" / "b.yaml"
    assert errors_of(path) == [
        f"{b}:5:33: subsystem 'back': include cycle: {a} includes {b} includes {a} (in "
        f"subsystem 'inner' of {a}:5:3, in subsystem 'cyc' of {tmp_path / 'top.yaml'}:3:3)"
    ]


def test_depth_beyond_the_cap_is_refused(tmp_path):
    def nest(n: int) -> str:
        if n == 0:
            return "{type: gain}"
        interface = "inputs: {u: x.u}, outputs: {y: x.y}"
        return f"{{type: subsystem, {interface}, blocks: {{x: {nest(n - 1)}}}}}"

    text = "base_step: 1.0\nblocks:\n  c: {type: constant}\n  d: DEEP\nconnections: [c.y -> d.u]\n"
    text = text.replace("DEEP", nest(16))
    (tmp_path / "ok.yaml").write_text(text)
    assert "d" + ".x" * 16 in load_diagram(tmp_path / "ok.yaml").diagram.blocks
    (tmp_path / "deep.yaml").write_text(text.replace(nest(16), nest(17)))
    (error,) = errors_of(tmp_path / "deep.yaml")
    assert "subsystem 'x': subsystems nest more than 16 deep here, the cap" in error
    assert error.endswith(f"in subsystem 'd' of {tmp_path / 'deep.yaml'}:4:3)")


def test_loops_and_unconnected_inputs_inside_are_reported_at_their_blocks(tmp_path):
    path = write(
        tmp_path,
        {
            "top.yaml": """\
            base_step: 1.0
            duration: 1.0
            blocks:
              loop:
                type: subsystem
                inputs: {u: g.u}
                outputs: {y: g.y}
                blocks:
                  g: {type: gain}
            connections: [loop.y -> loop.u]
            """
        },
    )
    top = tmp_path / "top.yaml"
    assert errors_of(path) == [
        f"{top}:9:7: algebraic loop through blocks loop.g: loop.g.u -> loop.g.y -> loop.g.u; "
        "break it with a block without direct feedthrough (a unit delay, or a state) (in "
        f"subsystem 'loop' of {top}:4:3)"
    ]
    top.write_text(
        top.read_text().replace("g: {type: gain}", "g: {type: gain}\n      s: {type: sum}")
    )
    assert errors_of(path) == [
        f"{top}:10:7: input s.u{i} (width 1) is not connected (in subsystem 'loop' of {top}:4:3)"
        for i in (1, 2)
    ]


def test_a_subsystem_file_is_not_run_and_a_subsystem_is_file_or_inline(tmp_path, capsys):
    path = write(
        tmp_path,
        {
            "affine.yaml": AFFINE,
            "both.yaml": """\
            blocks:
              s: {type: subsystem, file: affine.yaml, blocks: {g: {type: gain}}}
            """,
        },
    )
    assert main(["run", str(path)]) == 2
    assert f"{path}:5:1: this file is a subsystem (it declares inputs:)" in capsys.readouterr().err
    (error,) = errors_of(tmp_path / "both.yaml")
    assert "a subsystem has file: (its interface is the file's) or blocks:" in error


def test_a_subsystem_that_expands_past_the_block_cap_is_refused(tmp_path, monkeypatch):
    import blocks.diagram_file.subsystems as subsystems

    monkeypatch.setattr(subsystems, "MAX_BLOCKS", 5)
    path = write(
        tmp_path,
        {
            "top.yaml": """\
            blocks:
              source: {type: constant}
              a: {type: subsystem, file: affine.yaml, parameters: {bias: 1}}
              b: {type: subsystem, file: affine.yaml, parameters: {bias: 1}}
            connections: [source.y -> a.u, source.y -> b.u]
            """,
            "affine.yaml": AFFINE,
        },
    )
    (error,) = errors_of(path)
    assert error == (
        f"{tmp_path / 'top.yaml'}:3:3: subsystem 'a': the subsystems expand the diagram to "
        "more than 5 blocks, the cap"
    )


def test_a_mistake_of_a_file_used_many_times_is_said_once(tmp_path):
    blocks = "\n".join(f"  s{i}: {{type: subsystem, file: bad.yaml}}" for i in range(5))
    path = write(
        tmp_path,
        {
            "top.yaml": f"base_step: 1.0\nblocks:\n{blocks}\n",
            "bad.yaml": "outputs: {y: g.y}\nblocks:\n  g: {type: constant, valeu: 1}\n",
        },
    )
    (error,) = errors_of(path)
    assert error.startswith(f"{tmp_path / 'bad.yaml'}:3:23: block 'g': constant has no parameter")
    assert error.endswith(f"(in subsystem 's0' of {tmp_path / 'top.yaml'}:3:3)")


def test_blocks_check_checks_a_subsystem_file_with_its_defaults_or_set(tmp_path, capsys):
    path = write(tmp_path, {"affine.yaml": AFFINE})
    assert main(["check", str(path)]) == 2
    assert "needs the parameter 'bias'" in capsys.readouterr().err
    assert main(["check", str(path), "--set", "bias=1"]) == 0
    out = capsys.readouterr().out
    assert out.strip() == f"{path}: ok (a subsystem of 3 blocks; inputs u [1]; outputs y [1])"

"""Random and mutated diagram files: the loader answers with a DiagramError or a diagram, never
with any other exception."""

from __future__ import annotations

from pathlib import Path

from hypothesis import HealthCheck, given, settings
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

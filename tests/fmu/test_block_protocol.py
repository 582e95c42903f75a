"""The fmu block speaks the engine's plain protocol: output and update, nothing per backend."""

from __future__ import annotations

from pathlib import Path

import pytest

import fmu
from fmu.block import FMUBlock
from fmu.names import name_problems

PACKAGE = Path(fmu.__file__).parent


def test_no_kernels_and_not_rewindable():
    assert "kernels" not in vars(FMUBlock)
    assert FMUBlock.rewindable is False
    assert FMUBlock.linearizable is False
    assert not (PACKAGE / "kernels.py").exists()


def test_no_module_of_the_package_uses_the_engines_backends():
    users = [
        str(p.relative_to(PACKAGE))
        for p in PACKAGE.rglob("*.py")
        if "blocks.engine.backend" in p.read_text()
    ]
    assert users == []


@pytest.mark.parametrize(
    "name", ["x", "body.v", "q[1]", "a.b[1,2].c", "der(x)", "der(a.b,2)", "'a name!'", "_x1"]
)
def test_legal_structured_names(name):
    assert name_problems([name], "structured") == []


@pytest.mark.parametrize("name", ["2x", "a..b", "x[]", "der(x", "a b", "'x", "x[1.5]"])
def test_illegal_structured_names(name):
    assert name_problems([name], "structured") != []
    assert name_problems([name], "flat") == []  # any text without line breaks or tabs


def test_flat_names_may_not_break_lines():
    assert name_problems(["a\nb"], "flat") != []

"""Generate the arm's run-time code from its symbolic model.

``python -m blocks.library.arm.codegen`` writes ``generated.py``: straight-line
Python in two factories, ``plant_functions`` and ``regressor_functions``, that
take the backend's ``cos``/``sin`` (so the same text serves Python floats, numpy
member arrays and traced values) and bind the physical parameters as constants.
It is the arm's one definition: the compiled engines and the exported FMU's C
are generated from its traced programs, not from a second printer.
``--check`` compares instead of writing (exit 1 on a difference). sympy is
needed here only, never at run time.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from blocks.library.arm import symbolic as S
from blocks.library.arm.emit_python import python_module

HERE = Path(__file__).parent
PY_PATH = HERE / "generated.py"


def generate() -> dict[Path, str]:
    """The text of every generated file, by path."""
    model = S.build_model()
    return {PY_PATH: python_module(model)}


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--check", action="store_true", help="compare, do not write")
    args = parser.parse_args(argv)
    stale = []
    for path, text in generate().items():
        if args.check:
            if not path.exists() or path.read_text() != text:
                stale.append(path)
        else:
            path.write_text(text)
            print(f"wrote {path}")
    for path in stale:
        print(f"{path} differs from what codegen writes", file=sys.stderr)
    return 1 if stale else 0


if __name__ == "__main__":
    sys.exit(main())

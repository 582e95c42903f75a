"""``blocks analyze DIAGRAM BLOCK`` for any traceable block, and ``--blocks a,b,c`` for a group.

    blocks analyze DIAGRAM pid --at 10                  the PID linearized at the run's t = 10 s
    blocks analyze DIAGRAM --blocks controller,arm      a group, from its inputs to its outputs
    blocks analyze DIAGRAM arm --trim --state arm.state[0]=-1.3 --state arm.state[1]=2.6
                                                        trimmed: the arm held still there

The operating point is the run at ``--at T`` (default 0, the initial state),
with ``--state block.state[i]=V`` and ``--input block.port[i]=V`` replacing
values (a whole port or state: ``block.port=V1,V2``). With ``--trim`` those
values are fixed, ``--target block.port[i]=V`` holds outputs, and the rest is
solved for so that the updates (derivatives) vanish. :mod:`blocks.cli.analyze`
calls :func:`linearized`; an LTI block without ``--trim``, ``--state`` or
``--input`` keeps its own report there (as written and as simulated).
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path
from typing import Any

from blocks.engine.simulator import Simulator

#: A value: a number, or numbers separated by commas (optionally in brackets).
_NUMBER_LIST = re.compile(r"^\s*\[?\s*([^\[\]]*?)\s*\]?\s*$")


class ValueSyntaxError(ValueError):
    """A ``--state``/``--input``/``--target`` item that is not NAME=NUMBER[,NUMBER...]."""


def parse_values(items: list[str], option: str) -> dict[str, list[float]]:
    """``NAME=V`` or ``NAME=V1,V2,...`` items as {NAME: [V, ...]}; ValueSyntaxError otherwise."""
    found: dict[str, list[float]] = {}
    for item in items:
        name, sep, text = item.partition("=")
        match = _NUMBER_LIST.match(text)
        if not sep or not name.strip() or not match or not match.group(1):
            raise ValueSyntaxError(f"{option} {item!r}: write NAME=VALUE or NAME=V1,V2,...")
        try:
            values = [float(v) for v in match.group(1).split(",")]
        except ValueError:
            raise ValueSyntaxError(
                f"{option} {item!r}: the values must be numbers, separated by commas"
            ) from None
        if name.strip() in found:
            raise ValueSyntaxError(f"{option} {name.strip()!r} is given twice")
        found[name.strip()] = values
    return found


def wants_linearization(args: argparse.Namespace) -> bool:
    """Whether the options ask for an operating point (so that LTI blocks are linearized too)."""
    return bool(args.trim or args.state or args.input)


def linearized(
    sim: Simulator,
    selections: list[list[str]],
    args: argparse.Namespace,
    out: Path | None,
) -> tuple[list[dict[str, Any]], list[str], list[Path]]:
    """(JSON entries, texts, written figures) of each selection linearized as ``args`` say."""
    from blocks.analysis.block_linearization import linearize_blocks, trim_blocks
    from blocks.analysis.frequency_response import frequency_response
    from blocks.analysis.step_response import step_response

    states = parse_values(args.state, "--state")
    inputs = parse_values(args.input, "--input")
    targets = parse_values(args.target, "--target")
    at = args.at if args.at is not None else 0.0
    found = []
    for names in selections:
        if args.trim:
            found.append(
                trim_blocks(sim, names, at=at, states=states, inputs=inputs, outputs=targets)
            )
        else:
            found.append(linearize_blocks(sim, names, at=at, states=states, inputs=inputs))
    documents, texts, figures = [], [], []
    for lin in found:
        report = lin.report()
        documents.append(
            lin.to_json()
            | {
                "bode": frequency_response(report).to_json(),
                "step": step_response(report).to_json(),
            }
        )
        texts.append(lin.table())
        if out is not None:
            from blocks.analysis.lti_plots import write_lti_figures

            figures += write_lti_figures(report, out, prefix="analysis-")
    return documents, texts, figures

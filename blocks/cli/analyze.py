"""``blocks analyze``: linear analysis of a diagram file from the command line.

    blocks analyze DIAGRAM [BLOCK ...]            LTI blocks: poles, zeros, DC gain, ωn, ζ;
                                                  any other block linearized at --at T
    blocks analyze DIAGRAM --blocks a,b,c         a group of blocks linearized at --at T
    blocks analyze DIAGRAM BLOCK --trim [--state S=V] [--input U=V] [--target Y=V]
                                                  ... at a trim (updates or derivatives zero)
    blocks analyze DIAGRAM --closed-loop --at T   the sampled loop's poles at t = T s
    blocks analyze DIAGRAM --closed-loop --at T --loop-at SIGNAL
                                                  ... and the loop transfer broken at SIGNAL
    blocks analyze DIAGRAM --closed-loop --at T --transfer FROM TO
                                                  ... and the response from FROM to TO

With --closed-loop a diagram whose states are all continuous gets its
continuous loop (A = df/dy, the exact Jacobian of the traced right-hand side,
poles s; loop transfers L(jω)); a hybrid one (discrete and continuous blocks)
its sampled loop over one hyperperiod, the solver integrating between ticks.

Without BLOCK every LTI block of the diagram is analysed. A block that is not
LTI (a PID, the arm, a controller), or a group ``--blocks a,b,c``, is linearized
from its inputs to its outputs around an operating point, from the exact
Jacobian of its traced program (:mod:`blocks.cli.analyze_blocks`). Tables go to
standard output (``--json``: one JSON document instead); figures are written
as PNG into ``--out`` (default ``DIAGRAM-analysis/`` next to the working
directory; ``--no-plots`` writes none). Exit codes: 0 done, 1 the run failed
before the time asked for, 2 a mistake in the command or the diagram.

The main command line (``blocks/cli/main.py``) imports this module lazily and
calls :func:`add_parser` and the handler it registers.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

EXIT_OK, EXIT_RUN_FAILED, EXIT_USAGE = 0, 1, 2

EXAMPLES = """examples:
  blocks analyze diagrams/figure1.yaml impedance        poles, zeros, Bode of one LTI block
  blocks analyze diagrams/pid_lookup.yaml pid --at 10   the PID linearized at t = 10 s
  blocks analyze diagrams/figure1.yaml --blocks lambda_filter,controller --at 8
  blocks analyze diagrams/figure1.yaml arm --trim --target arm.x=0.5,0
  blocks analyze diagrams/figure1.yaml --closed-loop --at 8
  blocks analyze diagrams/figure1.yaml --closed-loop --at 2 --loop-at controller.Fa
  blocks analyze diagrams/figure1.yaml --closed-loop --at 8 --transfer trajectory.xd arm.x
  blocks analyze diagrams/figure1.yaml --closed-loop --at 5.15 --set impedance.force_sign=literal

exit codes: 0 done, 1 the run failed before --at, 2 a mistake in the command or the diagram"""


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``analyze`` on an ``argparse`` subparsers object; returns its parser."""
    parser = subparsers.add_parser(
        "analyze",
        help="linear analysis: LTI block poles and Bode plots, poles of the sampled loop",
        description="Linear analysis of a diagram file: LTI blocks as written and as simulated,\n"
        "and the closed-loop poles of the sampled loop around a point of its run.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("diagram", help="the diagram file (YAML)")
    parser.add_argument(
        "blocks",
        nargs="*",
        metavar="BLOCK",
        help="blocks to analyse: an LTI block as written and simulated, any other traceable "
        "block linearized around an operating point",
    )
    parser.add_argument(
        "--blocks",
        dest="group",
        metavar="A,B,C",
        help="linearize this group of blocks as one system, from its inputs to its outputs",
    )
    parser.add_argument(
        "--closed-loop",
        action="store_true",
        help="linearize the whole sampled loop around its run at --at T",
    )
    parser.add_argument(
        "--at",
        type=float,
        metavar="T",
        help="time of the run, s: of the closed loop, or of a block's operating point (default 0)",
    )
    parser.add_argument(
        "--trim",
        action="store_true",
        help="linearize at a trim: the states and inputs where the updates (or derivatives) "
        "vanish, with --state and --input fixed and --target outputs held",
    )
    parser.add_argument(
        "--state",
        action="append",
        default=[],
        metavar="BLOCK.state[i]=V",
        help="a state of the operating point (fixed in a trim); a whole state: BLOCK.state=V1,V2",
    )
    parser.add_argument(
        "--input",
        action="append",
        default=[],
        metavar="BLOCK.PORT[i]=V",
        help="an input of the operating point (fixed in a trim); a whole port: BLOCK.PORT=V1,V2",
    )
    parser.add_argument(
        "--target",
        action="append",
        default=[],
        metavar="BLOCK.PORT[i]=V",
        help="with --trim: an output value the trim must reach",
    )
    parser.add_argument(
        "--loop-at",
        metavar="SIGNAL",
        help="with --closed-loop: break the loop at block.port[i] and give its loop transfer",
    )
    parser.add_argument(
        "--transfer",
        nargs=2,
        metavar=("FROM", "TO"),
        help="with --closed-loop: frequency response from a disturbance added to signal FROM "
        "to signal TO",
    )
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="override a parameter (NAME) or a block parameter (block.param) of the file",
    )
    parser.add_argument("--json", action="store_true", help="print JSON instead of tables")
    parser.add_argument("--out", metavar="DIR", help="directory for the PNG figures")
    parser.add_argument("--no-plots", action="store_true", help="write no figures")
    parser.set_defaults(handler=run)
    return parser


def run(args: argparse.Namespace) -> int:
    """Handle ``blocks analyze``; returns the exit code."""
    from blocks.cli.analyze_blocks import ValueSyntaxError
    from blocks.cli.common import output_folder
    from blocks.cli.main import UsageError
    from blocks.errors import BlocksError, DiagramError, SimulationError

    try:
        _check_options(args)
        # LTI analysis runs nothing of the diagram: its code is imported only to run the loop
        overrides = _overrides(args.set)
        loaded = _load(args.diagram, overrides, resolve_code=args.closed_loop)
        if not args.closed_loop and _linearizes(loaded.diagram, args):
            loaded = _load(args.diagram, overrides, resolve_code=True)  # the run reaches --at
        diagram, base_step = loaded.diagram, loaded.base_step
        out = None if args.no_plots else Path(args.out or f"{Path(args.diagram).stem}-analysis")
        if out is not None:
            output_folder(out, "--out", make=False)  # made when the first figure is written
        if args.closed_loop:
            document, text, figures = _closed_loop(diagram, base_step, args, out, loaded.solver)
        else:
            document, text, figures = _blocks(diagram, base_step, args, out, loaded.solver)
    except (_Usage, UsageError, ValueSyntaxError) as exc:
        print(f"blocks analyze: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except SimulationError as exc:
        print(f"blocks analyze: the run failed: {exc}", file=sys.stderr)
        failed_at = getattr(exc, "time", None)
        if args.at is not None and failed_at is not None and failed_at < args.at:
            print(
                "blocks analyze: linearize at an earlier time, before the run fails",
                file=sys.stderr,
            )
        return EXIT_RUN_FAILED
    except (DiagramError, BlocksError, OSError) as exc:
        print(f"blocks analyze: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    if args.json:
        print(json.dumps({**document, "figures": [str(f) for f in figures]}, indent=2))
    else:
        print(text)
        for f in figures:
            print(f"wrote {f}")
    return EXIT_OK


def _check_options(args: argparse.Namespace) -> None:
    """Refuse combinations of options that mean nothing (a usage error, before loading)."""
    from blocks.cli.analyze_blocks import wants_linearization

    if (args.loop_at or args.transfer) and not args.closed_loop:
        raise _Usage("--loop-at and --transfer need --closed-loop")
    if args.closed_loop and args.at is None:
        raise _Usage("--closed-loop needs --at T, the time of the run to linearize at (s)")
    if args.closed_loop and (args.blocks or args.group):
        raise _Usage("give either BLOCK names (or --blocks) or --closed-loop, not both")
    if args.group is not None and args.blocks:
        raise _Usage("give either BLOCK names, each linearized alone, or --blocks A,B,C, not both")
    if args.closed_loop and (wants_linearization(args) or args.target):
        raise _Usage("--trim, --state, --input and --target are for a block or --blocks")
    if args.target and not args.trim:
        raise _Usage("--target needs --trim: it is an output value the trim must reach")
    if wants_linearization(args) and len(args.blocks) + (args.group is not None) != 1:
        raise _Usage("--trim, --state and --input need one block, or one --blocks group")
    if args.group is not None and not [n for n in args.group.split(",") if n.strip()]:
        raise _Usage("--blocks: give the blocks of the group, separated by commas")
    if args.at is not None and not (math.isfinite(args.at) and args.at >= 0):
        raise _Usage(f"--at {args.at:g}: the time to linearize at must be >= 0 s")


def _linearizes(diagram, args: argparse.Namespace) -> bool:
    """Whether some block is linearized (not analysed as an LTI block): the run is needed."""
    from blocks.cli.analyze_blocks import wants_linearization
    from blocks.library.lti import LTI

    if args.group is not None or wants_linearization(args):
        return True
    return any(not isinstance(diagram.blocks.get(name), LTI) for name in args.blocks)


def load_diagram(path: str, overrides: dict[str, str] | None = None, *, resolve_code: bool = True):
    """The diagram of the file ``path`` and its base step (s), through the YAML front end.

    ``resolve_code=False`` imports no ``module:function`` of the file (nothing runs).
    """
    loaded = _load(path, overrides, resolve_code=resolve_code)
    return loaded.diagram, loaded.base_step


def _load(path: str, overrides: dict[str, str] | None, *, resolve_code: bool):
    """The loaded diagram file (diagram, base step, solver section, ...)."""
    from blocks.diagram_file import load_diagram as load_file
    from blocks.diagram_file.loader import shipped_hint

    if not Path(path).is_file():
        raise _Usage(f"{path}: no such diagram file{shipped_hint(Path(path).name)}")
    return load_file(path, overrides=overrides or None, resolve_code=resolve_code)


def main(argv: list[str] | None = None) -> int:
    """``python -m blocks.cli.analyze ...``: this command alone (the same as ``blocks analyze``)."""
    parser = argparse.ArgumentParser(prog="blocks")
    add_parser(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(["analyze", *(sys.argv[1:] if argv is None else argv)])
    return args.handler(args)


def _overrides(items: list[str]) -> dict[str, str]:
    result = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise _Usage(f"--set {item!r}: write NAME=VALUE")
        result[name.strip()] = value.strip()
    return result


class _Usage(Exception):
    """A mistake in the command line itself."""


def _blocks(diagram, base_step, args: argparse.Namespace, out: Path | None, solver=None):
    """(document, text, figures) of the BLOCK names (LTI or linearized) or the --blocks group."""
    from blocks.analysis import analyze_lti
    from blocks.cli.analyze_blocks import wants_linearization
    from blocks.errors import DiagramError
    from blocks.library.lti import LTI

    names = list(args.blocks)
    if not names and args.group is None:
        names = [n for n, b in diagram.blocks.items() if isinstance(b, LTI)]
        if not names:
            raise DiagramError(
                f"diagram {diagram.name!r} has no LTI block to analyse; name a block to "
                "linearize it, or give --blocks A,B,C"
            )
    as_lti = not wants_linearization(args)
    lti = [n for n in names if as_lti and isinstance(diagram.blocks.get(n), LTI)]
    selections = [[n] for n in names if n not in lti]
    if args.group is not None:
        selections.append([n.strip() for n in args.group.split(",") if n.strip()])
    reports = [analyze_lti(diagram.block(name), name) for name in lti]
    figures: list[Path] = []
    linear_docs, linear_texts = [], []
    if selections:
        from blocks.cli.analyze_blocks import linearized
        from blocks.engine.simulator import Simulator

        if args.at is not None:
            _check_time(args.at, diagram, base_step)
        sim = Simulator(diagram, base_step=base_step, solver=solver)
        linear_docs, linear_texts, figures = linearized(sim, selections, args, out)
    if out is not None:
        from blocks.analysis.lti_plots import write_lti_figures

        for report in reports:
            figures += write_lti_figures(report, out, prefix="analysis-")
    from blocks.analysis.frequency_response import frequency_response
    from blocks.analysis.step_response import step_response

    document: dict[str, Any] = {
        "diagram": diagram.name,
        "blocks": [
            r.to_json()
            | {"bode": frequency_response(r).to_json(), "step": step_response(r).to_json()}
            for r in reports
        ],
    }
    if selections:
        document["linearized"] = linear_docs
    texts = [r.table() for r in reports] + linear_texts
    return document, "\n\n".join(texts), figures


def _check_time(at: float, diagram, base_step: float | None) -> None:
    """Refuse (usage error) a time of the run past the tick cap of the YAML front end."""
    from blocks.diagram_file.limits import MAX_TICKS, tick_count
    from blocks.engine.backend import SCALAR
    from blocks.engine.schedule import compile_plan

    step = compile_plan(diagram, SCALAR, base_step).base_step
    ticks = tick_count(at, step)
    if not ticks <= MAX_TICKS:
        raise _Usage(
            f"--at {at:g}: more than {MAX_TICKS:.0e} base steps of {step:g} s, the cap of a run"
        )


def _closed_loop(diagram, base_step, args, out: Path | None, solver=None):
    from blocks.analysis import linearize_loop
    from blocks.analysis.linearize import run_state_at
    from blocks.analysis.loop_kind import loop_kind
    from blocks.engine.simulator import Simulator

    _check_time(args.at, diagram, base_step)
    sim = Simulator(diagram, base_step=base_step, solver=solver)
    sim, start = run_state_at(sim, at=args.at)
    from blocks.analysis.analysis_point import resolve_signal

    for signal in [args.loop_at, *(args.transfer or [])]:
        if signal:
            resolve_signal(sim, signal)  # a mistyped signal fails before anything is written
    kind = loop_kind(sim)
    if kind.kind == "continuous":
        from blocks.cli.analyze_continuous import continuous_closed_loop

        return continuous_closed_loop(sim, start, args, out)
    lin = linearize_loop(sim, state=start)
    document: dict[str, Any] = {"diagram": diagram.name, "closed_loop": lin.to_json()}
    text = lin.table()
    if kind.kind == "hybrid":
        note = (
            "hybrid loop: the map over one hyperperiod by central finite differences, the "
            f"solver integrating the continuous states between ticks ({kind.why})"
        )
        document["closed_loop"] |= {"kind": "hybrid", "method": "finite differences", "note": note}
        text += f"\n  {note}"
    figures: list[Path] = []
    if out is not None:
        from blocks.analysis.figures import save_figure
        from blocks.analysis.loop_plots import loop_poles_figure

        name = f"analysis-{diagram.name}-loop-t{lin.time:g}.png"
        figures.append(save_figure(loop_poles_figure(lin), out / name))
    if args.loop_at:
        from blocks.analysis.loop_report import loop_report

        summary, loop_text, loop_figures = loop_report(sim, start, args.loop_at, out)
        document["loop_transfer"] = summary
        text += "\n\n" + loop_text
        figures += loop_figures
    if args.transfer:
        from blocks.analysis.transfer_report import transfer_report

        summary, transfer_text, transfer_figures = transfer_report(sim, start, *args.transfer, out)
        document["transfer"] = summary
        text += "\n\n" + transfer_text
        figures += transfer_figures
    return document, text, figures


if __name__ == "__main__":
    sys.exit(main())

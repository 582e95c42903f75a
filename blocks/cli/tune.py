"""``blocks tune``: the parameter values that minimize a metric of the run, subject to others.

What is tuned comes from the file's ``tune:`` section (docs/yaml-reference.md#tune)
and the flags, which replace or add to it: ``--param NAME=LOWER:UPPER``,
``--minimize EXPR``, ``--subject-to EXPR``. Each iteration prints one line on
stderr; the result is a diagram file with the tuned values written in where the
old ones stood (comments kept), and a report folder (report.json, history.csv,
cost.png, before_after.png). A search that finds nothing better than the start
says so, and the file written holds the start values. Exit 0 when the search ran
(improved or not), 2 for a mistake in what was asked, 1 when a run failed.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

from blocks.cli.design_files import add_study_arguments, duration_of, finish, setup, study
from blocks.cli.main import EXIT_OK, UsageError


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(
        "tune",
        help="tune parameters: minimize a metric of the run subject to others (scipy, exact "
        "gradients)",
        description="Find the values of DIAGRAM's parameters that minimize a metric of its run "
        "subject to constraints on other metrics and to bounds on each parameter, with "
        "scipy.optimize (SLSQP or trust-constr) and the exact gradients of the run's "
        "sensitivities. The file's tune: section says what; the flags replace or add to it. "
        "Writes the tuned diagram (its comments kept) and a report folder.",
    )
    add_study_arguments(parser, "tune", "tune")
    parser.add_argument(
        "--param",
        action="append",
        metavar="NAME=LOWER:UPPER",
        help="a tuned parameter (a parameter's name or block.param) and its bounds; replaces "
        "the section's entry of that name (repeatable)",
    )
    parser.add_argument("--minimize", metavar="EXPR", help="the cost, a metric (rms(xi.y[0]))")
    parser.add_argument(
        "--subject-to",
        action="append",
        metavar="EXPR",
        help="a constraint, metric <= bound or metric >= bound; given, they replace the "
        "section's (repeatable)",
    )
    parser.add_argument("--method", choices=("SLSQP", "trust-constr"), help="default SLSQP")
    parser.add_argument("--max-iterations", type=int, metavar="N", help="default 40")
    parser.add_argument(
        "--tolerance",
        type=float,
        metavar="TOL",
        help="the cost's tolerance, relative to its start (default 1e-4)",
    )
    parser.set_defaults(handler=handle)
    return parser


def handle(args: argparse.Namespace) -> int:
    from blocks.design.spec import MAX_ITERATIONS, TOLERANCE
    from blocks.design.tune import TuneProblem, tune
    from blocks.sweep.metrics import signal_names

    ready = setup(args, "tune", "NAME=LOWER:UPPER")
    file, spec = ready.file, ready.spec
    cost_text = args.minimize or (spec.minimize if spec else None)
    if not cost_text:
        raise UsageError("give the cost to minimize: --minimize EXPR, or tune: minimize: EXPR")
    given = args.subject_to is not None
    constraint_texts = args.subject_to if given else (list(spec.subject_to) if spec else [])
    cost, constraints = _checked_metrics(
        file, cost_text, constraint_texts, args.minimize is not None, given
    )
    read = [cost, *(c.value for c in constraints)]
    signals = sorted(set().union(*map(signal_names, read)))
    runs = study(file, ready.varied, ready.sets, args.engine, signals)
    names = list(runs.names)
    problem = TuneProblem(
        study=runs,
        duration=duration_of(file, spec.duration if spec else None, args),
        cost=cost,
        constraints=tuple(constraints),
        lower=np.array([v.lower for v in ready.varied]),
        upper=np.array([v.upper for v in ready.varied]),
        start=ready.starts(runs.nominal),
        environment={k: v for k, v in file.parameters.items() if isinstance(v, (int, float))},
        metric_names=[n if n in file.parameters else None for n in names],
        method=args.method or (spec.method if spec else "SLSQP"),
        max_iterations=args.max_iterations or (spec.max_iterations if spec else MAX_ITERATIONS),
        tolerance=args.tolerance or (spec.tolerance if spec else TOLERANCE),
    )
    subject = "".join(f", subject to {c.text}" for c in constraints)
    print(f"blocks tune: {file.path}: minimize {cost.text}{subject}", file=sys.stderr)
    result = tune(problem, progress=lambda line: print(f"blocks tune: {line}", file=sys.stderr))
    print(result.message)
    for name, a, b in zip(names, result.start.values, result.best.values, strict=True):
        print(f"  {name} = {b:.10g}  (start {a:.10g})")
    for c, a, b in zip(constraints, result.start.constraints, result.best.constraints, strict=True):
        print(f"  {c.text}: {_met(b, c)} (start {_met(a, c)})")

    def write_report(out: Path, cpu: float, written: Path, left: list[str]) -> None:
        _report(out, args, result, problem, cpu, written, left)

    finish(ready, runs, result.best.values, "tuned", write_report)
    return EXIT_OK


def _met(value: float, constraint: Any) -> str:
    from blocks.design.tune import FEASIBILITY

    return "met" if value <= FEASIBILITY * constraint.scale else "not met"


def _checked_metrics(
    file: Any, cost: str, constraints: list[str], flags: bool, constraint_flags: bool
) -> tuple[Any, list[Any]]:
    """The cost and the constraints parsed; a flag's mistakes as errors located at the flag
    (the section's were checked, at their lines, when the file loaded)."""
    from blocks.design.tune import parse_constraint
    from blocks.diagram_file import DiagramFileError
    from blocks.diagram_file.sweep_section import check_metric
    from blocks.diagram_file.values import Reader
    from blocks.errors import DiagramError
    from blocks.expressions import ExpressionError
    from blocks.sweep.metrics import parse_metric

    reader = Reader(env=dict(file.parameters))
    errors: list[DiagramError] = []
    texts = [("--minimize", cost, flags)] + [
        ("--subject-to", c, constraint_flags) for c in constraints
    ]
    for option, text, given in texts:
        if not given:
            continue
        _expression, found = check_metric(option, text, reader, file.diagram)
        errors += [DiagramError(message, location=option) for message, _ in found if message]
        if option == "--subject-to" and not found:
            try:
                parse_constraint(text)
            except ExpressionError as exc:
                errors.append(DiagramError(exc.message, location=f"--subject-to {text!r}"))
    if errors:
        raise DiagramFileError(errors)
    return parse_metric(cost), [parse_constraint(c) for c in constraints]


def _report(
    out: Path,
    args: argparse.Namespace,
    result: Any,
    problem: Any,
    cpu: float,
    written: Path,
    left: list[str],
) -> None:
    from blocks.design import report
    from blocks.sweep.metrics import signal_references

    names = list(result.names)
    fields = {
        "diagram": str(args.diagram),
        "tuned_diagram": str(written),
        "minimize": problem.cost.text,
        "subject_to": [c.text for c in problem.constraints],
        "method": problem.method,
        "improved": result.improved,
        "message": result.message,
        "parameters": {
            n: {"start": float(a), "tuned": float(b), "bounds": [float(lo), float(hi)]}
            for n, a, b, lo, hi in zip(
                names,
                result.start.values,
                result.best.values,
                problem.lower,
                problem.upper,
                strict=True,
            )
        },
        "cost": {"start": result.start.cost, "tuned": result.best.cost},
        "constraints": {
            c.text: {"start": float(a), "tuned": float(b)}
            for c, a, b in zip(
                problem.constraints, result.start.constraints, result.best.constraints, strict=True
            )
        },
        "iterations": len(result.history) - 1,
    }
    report.write_summary(
        out, "tune", names, result.history, fields, runs=result.runs, cpu=cpu, not_written=left
    )
    if args.no_plots:
        return
    report.cost_figure(out, result.history, f"minimize {problem.cost.text}")
    components: list[tuple[str, int]] = []
    for expression in [problem.cost, *(c.value for c in problem.constraints)]:
        for signal, component in signal_references(expression).values():
            if (signal, component or 0) not in components:
                components.append((signal, component or 0))
    if components:
        report.before_after_figure(
            out, components, result.start.run, result.best.run, "start (dashed) and tuned (solid)"
        )

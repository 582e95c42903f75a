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
import time
from pathlib import Path
from typing import Any

from blocks.cli.common import output_folder
from blocks.cli.design_files import (
    add_study_arguments,
    duration_of,
    load,
    merged,
    output_path,
    parse_varied,
    study,
    write_diagram,
)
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

    started = time.process_time()
    out = output_folder(Path(args.out), "--out", make=False)
    target = output_path(args, "tune")
    file, sets = load(args)
    spec = file.tune
    flags = parse_varied(args.param, "--param", bounds_required=True)
    varied = merged(spec.parameters if spec else (), flags)
    if not varied:
        raise UsageError(
            f"{file.path} has no tune: section: name what to tune with --param NAME=LOWER:UPPER"
        )
    cost_text = args.minimize or (spec.minimize if spec else None)
    if not cost_text:
        raise UsageError("give the cost to minimize: --minimize EXPR, or tune: minimize: EXPR")
    constraint_texts = (
        args.subject_to if args.subject_to is not None else (list(spec.subject_to) if spec else [])
    )
    cost, constraints = _checked_metrics(
        file,
        cost_text,
        constraints=constraint_texts,
        flags=args.minimize is not None,
        constraint_flags=args.subject_to is not None,
    )
    from blocks.sweep.metrics import signal_names

    read = [cost, *(c.value for c in constraints)]
    runs = study(file, varied, sets, args.engine, sorted(set().union(*map(signal_names, read))))
    import numpy as np

    start = np.array(
        [v.start if v.start is not None else x for v, x in zip(varied, runs.nominal, strict=True)]
    )
    names = list(runs.names)
    problem = TuneProblem(
        study=runs,
        duration=duration_of(file, spec.duration if spec else None, args),
        cost=cost,
        constraints=tuple(constraints),
        lower=np.array([v.lower for v in varied]),
        upper=np.array([v.upper for v in varied]),
        start=start,
        environment={k: v for k, v in file.parameters.items() if isinstance(v, (int, float))},
        metric_names=[n if n in file.parameters else None for n in names],
        method=args.method or (spec.method if spec else "SLSQP"),
        max_iterations=args.max_iterations or (spec.max_iterations if spec else MAX_ITERATIONS),
        tolerance=args.tolerance or (spec.tolerance if spec else TOLERANCE),
    )
    print(
        f"blocks tune: {file.path}: minimize {cost.text}"
        + "".join(f", subject to {c.text}" for c in constraints),
        file=sys.stderr,
    )
    result = tune(problem, progress=lambda line: print(f"blocks tune: {line}", file=sys.stderr))
    written, left = write_diagram(file, runs.parameters, result.best.values, sets, target)
    output_folder(out, "--out")
    _report(out, args, result, problem, time.process_time() - started, written, left)
    print(result.message)
    for name, a, b in zip(names, result.start.values, result.best.values, strict=True):
        print(f"  {name} = {b:.10g}  (start {a:.10g})")
    for c, a, b in zip(constraints, result.start.constraints, result.best.constraints, strict=True):
        print(
            f"  {c.text}: {'met' if b <= 1e-6 * c.scale else 'not met'} "
            f"(start {'met' if a <= 1e-6 * c.scale else 'not met'})"
        )
    print(f"tuned diagram: {written}")
    if left:
        print(f"  (give again: --set {' --set '.join(left)})")
    print(f"report: {out}")
    return EXIT_OK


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
    data = {
        "command": "tune",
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
        "runs": result.runs,
        "cpu_s": cpu,
        "not_written": left,
        "history": result.history,
    }
    report.write_json(out, data)
    report.write_history(out, result.history, names)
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

"""A sweep's metrics: one number per member from its recorded signals, by a safe expression.

A metric is an expression of the diagram file's syntax (:mod:`blocks.expressions`,
parsed and evaluated by it: no ``eval``) over

* signals ``block.port[i]`` (component i, 0-based, as plots write them; a
  width-1 port may be written ``block.port``), each a time series;
* ``t``, the time (s) of the rows;
* the diagram's parameters that are numbers (a swept one has each member's value);

reduced over time to one number per member by

====================== ==========================================================
``max(x)``, ``min(x)`` the largest / smallest value over the run (with two or more
                       arguments: the elementwise max / min, as in parameters)
``final(x)``           the value at the last row (t = duration)
``mean(x)``            the mean of the rows
``rms(x)``             the root mean square of the rows
``integral(x)``        the trapezoidal integral over time (unit of x times s)
``first_time(c)``      the first t at which the condition c holds (NaN: never)
====================== ==========================================================

and by the time-domain specifications of :mod:`blocks.expressions.time_specs`
(python-control's ``step_info`` definitions, measured from the window's first
value to its last):

=================================== ==============================================
``rise_time(y, t0, t1, low, high)`` s from ``low`` to ``high`` of the step (0.1, 0.9)
``settling_time(y, t0, t1, band)``  s until y stays within ``band`` of it (0.02)
``overshoot(y)``, ``undershoot(y)`` % of the step past the final value / the wrong way
``peak(y)``, ``peak_time(y)``       the largest |y|, and when (s from the window's start)
``steady_state_error(y, r)``        r − y at the last row (r a number or a signal)
``iae(e)``, ``ise(e)``, ``itae(e)`` ∫|e| dt, ∫e² dt, ∫(t − t0)|e| dt
=================================== ==============================================

``mean``, ``rms``, ``integral``, ``first_time`` and these take a window
``(x, t0, t1)``: the rows with t0 <= t <= t1 (s; NaN when the window holds no
row; the integrals count the intervals between two rows inside it); the options
of ``rise_time`` and ``settling_time`` follow the window and may be left out from
the right. A windowed max is written with a condition:
``max(abs(arm.F[0]) if t >= 5 else 0)``.

Evaluation is vectorized over the members of a run: a signal is an array
members x rows, a reduction keeps one column (members x 1), a swept parameter
is a column too, so that broadcasting pairs each member with its own values.
Arithmetic that fails for some members (0/0, log of a negative) gives NaN or
inf for those members only. This module evaluates a metric over a run's whole
signals; a sweep's chunk reduces most metrics as the rows come instead
(:mod:`blocks.sweep.reducers`), to the same values.

>>> e = parse_metric("first_time(arm.x[0] >= x1e)")
>>> sorted(signal_names(e)), sorted(parameter_names(e))
(['arm.x'], ['x1e'])
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from blocks.errors import ParameterError
from blocks.expressions import Expression, ExpressionError, parse_expression, time_specs
from blocks.expressions.nodes import Call, Node, Num, Var, children


@dataclass(frozen=True)
class Windowed:
    """A reduction ``f(signals..., t0, t1, options...)``: ``signals`` leading arguments
    (reduced over time), then an optional window, then optional ``options`` (numbers or
    parameters, each optional from the right, and only after a window)."""

    signals: int = 1
    options: tuple[str, ...] = ()

    def counts(self) -> list[int]:
        """The argument counts it accepts."""
        return [self.signals] + [self.signals + 2 + k for k in range(len(self.options) + 1)]


#: The reductions that take an optional window, by name.
WINDOWED: dict[str, Windowed] = {
    "first_time": Windowed(),
    "mean": Windowed(),
    "rms": Windowed(),
    "integral": Windowed(),
    "rise_time": Windowed(options=("low", "high")),
    "settling_time": Windowed(options=("band",)),
    "overshoot": Windowed(),
    "undershoot": Windowed(),
    "peak": Windowed(),
    "peak_time": Windowed(),
    "steady_state_error": Windowed(signals=2),
    "iae": Windowed(),
    "ise": Windowed(),
    "itae": Windowed(),
}
#: The metric functions for the parser: name -> argument count (negative: at least that many).
ARITIES = {"max": -1, "min": -1, "final": 1} | {
    name: -spec.signals for name, spec in WINDOWED.items()
}
#: The name of the rows' time in a metric.
TIME = "t"
_REDUCING = "max(...), min(...), final(...), mean(...), rms(...), integral(...) or first_time(...)"


def parse_metric(text: str) -> Expression:
    """The metric ``text`` parsed (signal references as names); ExpressionError if it is not one.

    Besides the parser's own checks: each function has its argument count, and
    every signal (and ``t``) is inside a reduction over time.
    """
    expression = parse_expression(text, functions=ARITIES, signals=True)
    mistakes = metric_mistakes(expression)
    if mistakes:
        raise ExpressionError(mistakes[0], text=expression.text)
    return expression


def metric_mistakes(expression: Expression) -> list[str]:
    """What makes a parsed expression no metric: argument counts, signals left unreduced."""
    found: list[str] = []
    _walk(expression.tree, False, expression.text, found)
    return found


def _walk(node: Node, reduced: bool, text: str, found: list[str]) -> None:
    if isinstance(node, Var):
        if not reduced and _varies(node.name):
            what = "the time t" if node.name == TIME else f"signal {node.name}"
            found.append(
                f"{what} changes over the run: a metric reduces it to one number per member "
                f"with {_REDUCING} (in {text!r})"
            )
        return
    if isinstance(node, Call) and node.function in ARITIES:
        args = node.args
        spec = WINDOWED.get(node.function)
        if spec is not None and len(args) not in spec.counts():
            found.append(f"{_usage(node.function, spec)}, got {len(args)} (in {text!r})")
            return
        reduces = node.function not in ("max", "min") or len(args) == 1
        leading = args[: spec.signals] if spec is not None else args
        numbers: dict[str, float] = {}
        for k, fixed in enumerate(args[spec.signals :] if spec is not None else ()):
            varying = sorted(n for n in _names(fixed) if _varies(n))
            if varying and k < 2:
                found.append(
                    f"the window of {node.function}() is two times in s (numbers or "
                    f"parameters), not {', '.join(varying)} (in {text!r})"
                )
            elif varying:
                found.append(
                    f"the option {spec.options[k - 2]!r} of {node.function}() is a number or "
                    f"a parameter, not {', '.join(varying)} (in {text!r})"
                )
            elif k >= 2 and isinstance(fixed, Num):
                numbers[spec.options[k - 2]] = fixed.value
        problem = _options_problem(node.function, numbers) if numbers else None
        if problem:
            found.append(f"{problem} (in {text!r})")
        for arg in leading:
            _walk(arg, reduced or reduces, text, found)
        return
    for child in children(node):
        _walk(child, reduced, text, found)


def _usage(name: str, spec: Windowed) -> str:
    """How ``name`` is called, in words."""
    lead = "a signal" if spec.signals == 1 else "a signal and a reference"
    counts = spec.counts()
    options = f", then {', '.join(spec.options)}" if spec.options else ""
    return (
        f"{name}() takes {lead}, or {lead} and a window t0, t1 (s){options}: "
        f"{', '.join(map(str, counts[:-1]))} or {counts[-1]} arguments"
    )


def _options_problem(function: str, options: dict[str, float]) -> str | None:
    """Why the numeric options of a time-domain specification are out of range (None: they are
    not), as the function itself says on a response of two rows."""
    try:
        TIME_SPECS[function]([0.0, 1.0], [0.0, 1.0], None, **options)
    except ParameterError as exc:
        return f"{function}(): {exc}"
    return None


def _varies(name: str) -> bool:
    return name == TIME or "." in name


def _names(node: Node) -> set[str]:
    if isinstance(node, Var):
        return {node.name}
    return set().union(*(_names(c) for c in children(node))) if children(node) else set()


def signal_references(expression: Expression) -> dict[str, tuple[str, int | None]]:
    """Each signal reference of a metric: its text -> (``block.port``, component or None)."""
    found = {}
    for name in expression.names:
        if "." not in name:
            continue
        signal, _, rest = name.partition("[")
        found[name] = (signal, int(rest.rstrip("]")) if rest else None)
    return found


def signal_names(expression: Expression) -> set[str]:
    """The output ports ``block.port`` a metric reads."""
    return {signal for signal, _ in signal_references(expression).values()}


def parameter_names(expression: Expression) -> set[str]:
    """The parameter names a metric uses (neither signals nor ``t``)."""
    return {n for n in expression.names if not _varies(n)}


def evaluate_metric(
    expression: Expression,
    signals: Mapping[str, np.ndarray],
    t: np.ndarray,
    parameters: Mapping[str, Any],
    members: int,
) -> np.ndarray:
    """One value per member (shape ``(members,)``) of a parsed metric.

    ``signals`` maps ``block.port`` to its rows, members x rows x width (a
    single run's rows x width is member 0 of 1); ``t`` (s) is the rows' time;
    ``parameters`` gives numbers, or per-member values (``Members`` or an array
    of ``members`` numbers). ExpressionError for a name that is not there.
    """
    t = np.asarray(t, dtype=float)
    env: dict[str, Any] = {TIME: t[None, :]}
    for name in parameter_names(expression):
        if name in parameters:
            env[name] = per_member(parameters[name], members)
    for text, (signal, component) in signal_references(expression).items():
        if signal not in signals:
            continue  # evaluate names it as undefined, with the close names
        rows = np.asarray(signals[signal], dtype=float)
        rows = rows[None] if rows.ndim == 2 else rows
        if rows.shape[:2] != (members, len(t)):
            raise ExpressionError(
                f"signal {signal} has {rows.shape[1]} rows of {rows.shape[0]} members; the "
                f"metric's time has {len(t)} rows of {members} members",
                text=expression.text,
            )
        if component is None and rows.shape[2] != 1:
            raise ExpressionError(
                f"{signal} has width {rows.shape[2]}: write one component, {signal}[i]",
                text=expression.text,
            )
        index = component or 0
        if index >= rows.shape[2]:
            raise ExpressionError(
                f"{signal} has width {rows.shape[2]}: component [{index}] does not exist",
                text=expression.text,
            )
        env[text] = rows[:, :, index]
    functions = _reductions(t, members)
    value = expression.evaluate(env, functions=functions, numpy_errors="ignore")
    return one_per_member(value, expression, members)


def one_per_member(value: Any, expression: Expression, members: int) -> np.ndarray:
    """A metric's value as one number per member (shape ``(members,)``): from a number, or a
    column of one value per member (or one for all); ExpressionError for anything else."""
    value = np.asarray(value, dtype=float)
    if value.ndim == 0:
        return np.full(members, float(value))
    if value.ndim == 2 and value.shape[1] == 1 and value.shape[0] in (1, members):
        return np.broadcast_to(value, (members, 1))[:, 0].copy()
    raise ExpressionError(
        f"{expression.text!r} does not reduce to one number per member (shape {value.shape})",
        text=expression.text,
    )


def per_member(value: Any, members: int) -> Any:
    """A parameter as a metric sees it: a float, or a column of one value per member."""
    values = getattr(value, "values", value)  # Members
    array = np.asarray(values, dtype=float)
    if array.ndim == 0:
        return float(array)
    if array.shape != (members,):
        raise ExpressionError(f"a parameter of a metric is a number, got shape {array.shape}")
    return array[:, None]


def _pairwise(function: Any) -> Any:
    def fn(*args: Any) -> Any:
        result = args[0]
        for a in args[1:]:
            result = function(result, a)
        return result

    return fn


#: ``max`` and ``min`` of two or more arguments in a metric: elementwise, NaN where any is
#: (numpy's maximum and minimum, whatever the arguments: Python's max(nan, 1) is nan, but
#: max(1, nan) is 1).
ELEMENTWISE = {"max": _pairwise(np.maximum), "min": _pairwise(np.minimum)}


def _reductions(t: np.ndarray, members: int) -> dict[str, Any]:
    """The metric functions over rows at times ``t`` of ``members`` members."""
    rows = len(t)

    def full(x: Any) -> np.ndarray:
        return np.broadcast_to(np.asarray(x, dtype=float), (members, rows))

    def window(lo: Any = None, hi: Any = None) -> np.ndarray:
        if lo is None:
            return np.ones((1, rows), dtype=bool)
        return (t[None, :] >= np.asarray(lo)) & (t[None, :] <= np.asarray(hi))

    def extreme(reduce: Any, name: str) -> Any:
        def fn(*args: Any) -> Any:
            if len(args) > 1:
                return ELEMENTWISE[name](*args)
            if rows == 0:
                return np.full((members, 1), np.nan)
            return reduce(full(args[0]), axis=1, keepdims=True)

        return fn

    def final(x: Any) -> np.ndarray:
        if rows == 0:
            return np.full((members, 1), np.nan)
        return full(x)[:, -1:].copy()

    def mean(x: Any, lo: Any = None, hi: Any = None) -> np.ndarray:
        inside = np.broadcast_to(window(lo, hi), (members, rows))
        count = inside.sum(axis=1, keepdims=True)
        total = np.where(inside, full(x), 0.0).sum(axis=1, keepdims=True)
        return np.where(count > 0, total / np.maximum(count, 1), np.nan)

    def rms(x: Any, lo: Any = None, hi: Any = None) -> np.ndarray:
        return np.sqrt(mean(full(x) ** 2, lo, hi))

    def integral(x: Any, lo: Any = None, hi: Any = None) -> np.ndarray:
        inside = np.broadcast_to(window(lo, hi), (members, rows))
        both = inside[:, :-1] & inside[:, 1:]
        values = full(x)
        areas = 0.5 * (values[:, :-1] + values[:, 1:]) * np.diff(t)[None, :]
        total = np.where(both, areas, 0.0).sum(axis=1, keepdims=True)
        return np.where(inside.any(axis=1, keepdims=True), total, np.nan)

    def first_time(condition: Any, lo: Any = None, hi: Any = None) -> np.ndarray:
        holds = (full(condition) != 0) & window(lo, hi)
        first = np.argmax(holds, axis=1)[:, None]
        times = t[first] if rows else np.zeros((members, 1))
        return np.where(holds.any(axis=1, keepdims=True), times, np.nan)

    return {
        "max": extreme(np.max, "max"),
        "min": extreme(np.min, "min"),
        "final": final,
        "mean": mean,
        "rms": rms,
        "integral": integral,
        "first_time": first_time,
    } | {name: _specification(name, t, full) for name in TIME_SPECS}


#: The time-domain specifications, by metric name (see :mod:`blocks.expressions.time_specs`).
TIME_SPECS = {
    "rise_time": time_specs.rise_time,
    "settling_time": time_specs.settling_time,
    "overshoot": time_specs.overshoot,
    "undershoot": time_specs.undershoot,
    "peak": time_specs.peak,
    "peak_time": time_specs.peak_time,
    "steady_state_error": time_specs.steady_state_error,
    "iae": time_specs.iae,
    "ise": time_specs.ise,
    "itae": time_specs.itae,
}


def _specification(name: str, t: np.ndarray, full: Any) -> Any:
    """The metric function ``name``: its signals as rows per member, its window and options as
    one number per member, its value as a column (members x 1)."""
    spec, function = WINDOWED[name], TIME_SPECS[name]

    def fn(*args: Any) -> np.ndarray:
        signals = [full(a) for a in args[: spec.signals]]
        rest = [_per_member_value(a) for a in args[spec.signals :]]
        window = (rest[0], rest[1]) if rest else None
        try:
            value = function(t, *signals, window, *rest[2:])
        except ParameterError as exc:
            raise ExpressionError(f"{name}(): {exc}") from None
        return np.asarray(value, dtype=float)[:, None]

    return fn


def _per_member_value(value: Any) -> Any:
    """A number, or a column of one number per member as a flat array."""
    array = np.asarray(value, dtype=float)
    return array.reshape(-1) if array.ndim else float(array)


def default_metrics(components: Iterable[tuple[str, int, int]]) -> tuple[tuple[str, str], ...]:
    """The metrics of a sweep that names none: for each of ``components`` (``(block.port,
    index, the signal's width)``), its final value and its largest magnitude over the run.

    Named after their expressions: ``final(arm.x[0])`` is ``final_arm_x_0``,
    ``max(abs(arm.x[0]))`` is ``max_abs_arm_x_0`` (a width-1 signal has no index).
    """
    found: dict[str, str] = {}
    for signal, index, width in dict.fromkeys(components):
        stem = re.sub(r"\W", "_", signal.replace(".", "_"))
        suffix = f"_{index}" if width > 1 else ""
        for prefix, template in (("final", "final({})"), ("max_abs", "max(abs({}))")):
            name = f"{prefix}_{stem}{suffix}"
            while name in found:  # block a_b port c and block a port b_c
                name += "_"
            found[name] = template.format(f"{signal}[{index}]")
    return tuple(found.items())


def evaluate_metrics(
    metrics: Mapping[str, str | Expression],
    signals: Mapping[str, np.ndarray],
    t: np.ndarray,
    parameters: Mapping[str, Any],
    members: int,
) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """Each metric's values per member, and the message of each metric that could not be had.

    A metric that fails (a name not there) is NaN for every member; its
    message is returned under its name rather than raised, so that the others
    are kept.
    """
    values: dict[str, np.ndarray] = {}
    failed: dict[str, str] = {}
    for name, metric in metrics.items():
        try:
            expression = metric if isinstance(metric, Expression) else parse_metric(metric)
            values[name] = evaluate_metric(expression, signals, t, parameters, members)
        except ExpressionError as exc:
            values[name] = np.full(members, np.nan)
            failed[name] = exc.message
    return values, failed

"""The ``connections`` and ``record`` sections, and the checks of the wired diagram.

Each connection entry ``a.y -> b.u, c.u`` is checked where it is written:
blocks and ports exist (else the closest names and the block's ports), widths
agree (both are given), no input is driven twice. Then every input must be
driven, and the compiled schedule must exist: no algebraic loop (each block of
the cycle is reported at its line) and every sample time a whole multiple of
the base step.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Collection, Mapping
from dataclasses import dataclass
from typing import Any

from blocks.diagram_file.locate import Mark
from blocks.diagram_file.problems import Problems
from blocks.engine.backend import SCALAR
from blocks.engine.diagram import Diagram, Endpoint
from blocks.engine.schedule import compile_plan
from blocks.engine.scoped_names import owner_and_member, split_last
from blocks.engine.subsystem import Subsystem, find_block
from blocks.errors import AlgebraicLoopError, DiagramError, SampleTimeError


def parse_connection(text: str) -> tuple[str, list[str]]:
    """``"a.y -> b.u, c.u"`` as ``("a.y", ["b.u", "c.u"])`` (the schema checked the shape)."""
    source, _, targets = text.partition("->")
    return source.strip(), [t.strip() for t in targets.split(",")]


def connect_all(
    entries: list[str], diagram: Diagram, declared: set[str], problems: Problems
) -> None:
    """Make every connection; ``declared`` are all block names (built or not)."""
    source_of_file = problems.source
    for i, entry in enumerate(entries):
        path = ("connections", i)
        source, targets = parse_connection(entry)
        where = source_of_file.within(path, entry.index(source))
        if not endpoint_ok(source, diagram, declared, problems, where, output=True):
            continue
        search_from = entry.index("->")
        for target in targets:
            at = entry.index(target, search_from)
            search_from = at + len(target)
            where = source_of_file.within(path, at)
            if not endpoint_ok(target, diagram, declared, problems, where, output=False):
                continue
            try:
                diagram.connect(source, target)
            except DiagramError as exc:
                problems.add(exc.message, where, block=exc.block, port=exc.port)


def endpoint_ok(
    text: str,
    diagram: Diagram,
    declared: set[str],
    problems: Problems,
    path: tuple | Mark,
    *,
    output: bool,
) -> bool:
    """Whether ``block.port`` names an existing port; records the mistake otherwise.

    The block may be scoped (``controller.impedance.xa``, a signal inside a subsystem);
    its first name is one of ``declared`` (all block names of this body, built or not).
    """
    block_name, port = owner_and_member(text)
    head = block_name.partition(".")[0]
    if head not in declared:
        close = problems.hints.close(head, declared, n=3)
        hint = f"; did you mean {', '.join(close)}?" if close else ""
        problems.add(f"{text}: no block called {head!r}{hint}", path, block=head)
        return False
    if head not in diagram.blocks:  # declared but not built: its own error is reported already
        return False
    block = find_block(diagram, block_name)
    if block is None:
        problems.add(f"{text}: {_missing_inside(diagram, block_name)}", path, block=block_name)
        return False
    ports = block.output_ports if output else block.input_ports
    if any(p.name == port for p in ports):
        return True
    kind = "output" if output else "input"
    close = difflib.get_close_matches(port, [p.name for p in ports], n=1)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    listing = ", ".join(f"{p.name} ({p.width})" for p in ports) or "(none)"
    other = block.input_ports if output else block.output_ports
    if any(p.name == port for p in other):
        hint = f"; {port!r} is an {'input' if output else 'output'} port"
    problems.add(
        f"{text}: block {block_name!r} has no {kind} port {port!r}{hint} (its {kind}s: {listing})",
        path,
        block=block_name,
        port=port,
    )
    return False


def _missing_inside(diagram: Diagram, name: str) -> str:
    """Why the scoped ``name`` names no block: the first subsystem on the way that lacks
    the next name (or the block on the way that is no subsystem)."""
    parts = name.split(".")
    level, walked = diagram, []
    for part in parts[:-1]:
        walked.append(part)
        block = level.blocks.get(part)
        if not isinstance(block, Subsystem):
            inner = parts[len(walked)]
            return f"block {'.'.join(walked)!r} is not a subsystem: it has no block {inner!r}"
        level = block.diagram
    inside = ".".join(parts[:-1])
    close = difflib.get_close_matches(parts[-1], list(level.blocks), n=3)
    hint = f"; did you mean {', '.join(close)}?" if close else ""
    return f"subsystem {inside!r} has no block {parts[-1]!r}{hint}"


def record_all(
    signals: list[tuple[str, tuple]],
    period: float | None,
    diagram: Diagram,
    declared: set[str],
    problems: Problems,
) -> list[str]:
    """Record ``(signal, path)`` pairs; returns the signals recorded."""
    recorded: dict[str, None] = {}  # in order, and found in constant time
    for signal, path in signals:
        if signal.strip() in recorded:
            continue
        where = problems.source.within(path, len(signal) - len(signal.lstrip()))
        if endpoint_ok(signal.strip(), diagram, declared, problems, where, output=True):
            recorded[signal.strip()] = None
    if recorded:
        if "recorder" in diagram.blocks:
            problems.add(
                "a block is called 'recorder', the name of the recorder of the record section",
                ("blocks", "recorder"),
                key=True,
            )
            return []
        diagram.record(*recorded, period=period)
    return list(recorded)


def check_unconnected(
    diagram: Diagram, problems: Problems, driven: Collection[Endpoint] = frozenset()
) -> None:
    """Every input that no connection drives, each at its block's line; ``driven`` are the
    inputs of a subsystem's body that its interface inputs drive."""
    for end in diagram.unconnected_inputs():
        if end in driven:
            continue
        problems.add(
            diagram.unconnected_message(end),
            ("blocks", end.block),
            key=True,
            block=end.block,
            port=end.port,
        )


@dataclass(frozen=True)
class Place:
    """Where a block of the flat diagram is written: the problems of the body it is in
    (its file, or its part of one, and the chain of subsystems that include it), its name
    there and its entry (to point at its ``dt`` when it gives one)."""

    problems: Problems
    name: str
    spec: Any

    def add(
        self,
        message: str,
        key: str | None = None,
        *,
        block: str | None = None,
        port: str | None = None,
        cls: type[DiagramError] = DiagramError,
    ) -> None:
        """Report ``message`` at the block's ``key`` if it is written, else at its name."""
        given = key is not None and isinstance(self.spec, dict) and key in self.spec
        path = ("blocks", self.name, key) if given else ("blocks", self.name)
        self.problems.add(message, path, key=not given, block=block, port=port, cls=cls)


def check_schedule(
    diagram: Diagram, base_step: float | None, problems: Problems, places: Mapping[str, Place]
) -> float | None:
    """Compile the schedule of the flat diagram; report loops and sample-time faults, each
    at the block's place (``places``: by flat name). Returns the base step."""
    if not _sample_times_finite(diagram, places):
        return None
    try:
        plan = compile_plan(diagram, SCALAR, base_step)
    except AlgebraicLoopError as exc:
        _report_loop(exc, problems, places)
        return None
    except SampleTimeError as exc:
        if exc.block and exc.block in places:
            places[exc.block].add(exc.message, "dt", block=exc.block)
        elif exc.block == "recorder" and ("record", "dt") in problems.source.values:
            message = exc.message.removeprefix("block 'recorder': ")
            problems.add(f"record: {message}", ("record", "dt"))
        else:
            problems.add(exc.message, ("base_step",) if base_step else (), key=True)
        return None
    except DiagramError as exc:
        if exc.block in places:
            places[exc.block].add(exc.message, block=exc.block, port=exc.port)
        else:
            problems.add(exc.message, (), key=True, block=exc.block, port=exc.port)
        return None
    except (ArithmeticError, ValueError) as exc:  # sample times the arithmetic cannot take
        message = f"the sample times cannot be scheduled: {exc}"
        shortest = None if base_step else _shortest_period(diagram)
        if shortest in places:
            places[shortest].add(message, "dt")
        elif shortest == "recorder" and ("record", "dt") in problems.source.values:
            problems.add(message, ("record", "dt"))
        else:
            problems.add(message, ("base_step",) if base_step else (), key=True)
        return None
    return plan.base_step


def _shortest_period(diagram: Diagram) -> str | None:
    """The block of the shortest sample period (the likely culprit when scheduling fails)."""
    timed = [(b.sample_time.period, n) for n, b in diagram.blocks.items() if b.sample_time]
    return min(timed)[1] if timed else None


def _sample_times_finite(diagram: Diagram, places: Mapping[str, Place]) -> bool:
    """Whether every block's sample period and offset is finite; reports those that are not."""
    ok = True
    for name, block in diagram.blocks.items():
        sample = block.sample_time
        if sample is None or (math.isfinite(sample.period) and math.isfinite(sample.offset)):
            continue
        ok = False
        message = f"block {name!r}: the sample period must be finite, got {sample.period!r} s"
        if name in places:
            places[name].add(message, "dt", block=name)
    return ok


def _report_loop(exc: AlgebraicLoopError, problems: Problems, places: Mapping[str, Place]) -> None:
    names: list[str] = []
    for end in exc.cycle:
        name = split_last(end)[0]
        if name not in names:
            names.append(name)
    first = places.get(names[0])
    if first is not None:
        first.add(exc.message, block=names[0], cls=AlgebraicLoopError.__mro__[1])
    else:
        problems.add(exc.message, (), block=names[0], cls=AlgebraicLoopError.__mro__[1])
    for name in names[1:]:
        ports = [e for e in exc.cycle if split_last(e)[0] == name]
        if name in places:
            places[name].add(
                f"block {name!r} is in the algebraic loop too ({' -> '.join(ports)})", block=name
            )

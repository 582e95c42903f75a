"""Loading time grows linearly with the number of blocks (it used to grow quadratically).

Measured as a ratio, not an absolute time: four times the blocks must take
well under the sixteen times a quadratic loader would (linear is four).
"""

from __future__ import annotations

import contextlib
import gc
import time

from blocks.diagram_file import DiagramFileError, load_text


def pairs(n: int, source: str = "c") -> str:
    """``n`` constants each wired to a gain: 2n trivial blocks, n connections."""
    lines = ["base_step: 0.01", "duration: 1", "blocks:"]
    lines += [f"  c{i}: {{type: constant, value: 1}}\n  g{i}: {{type: gain}}" for i in range(n)]
    lines += ["connections:"] + [f"  - {source}{i}.y -> g{i}.u" for i in range(n)]
    return "\n".join([*lines, "record: [g0.y]", ""])


def cpu_seconds(fn, *args, repeat: int = 2) -> float:
    """The least CPU seconds of this process spent in ``fn(*args)`` over ``repeat`` calls
    (other processes do not count; the least, since a loaded machine only adds: caches
    shared with other processes, page faults).

    The garbage collector is paused while it measures: its full collections grow with
    the heap, which makes any linear code look superlinear late in a run of the suite.
    """
    times = []
    for _ in range(repeat):
        gc.collect()
        gc.disable()
        try:
            start = time.process_time()
            fn(*args)
            times.append(time.process_time() - start)
        finally:
            gc.enable()
    return min(times)


def _load(text: str) -> None:
    with contextlib.suppress(DiagramFileError):  # the mistakes are part of the work
        load_text(text, "many.yaml")


def seconds_to_load(text: str) -> float:
    """CPU seconds to load ``text``, mistakes and all."""
    return cpu_seconds(_load, text)


def test_checking_grows_linearly_with_the_blocks():
    load_text(pairs(10), "warm.yaml")  # the library and the schema, loaded once
    small = seconds_to_load(pairs(1000))  # 2,000 blocks
    large = seconds_to_load(pairs(4000))  # 8,000 blocks
    assert large / small < 8, f"2,000 blocks: {small:.2f} s, 8,000 blocks: {large:.2f} s"


def test_reporting_thousands_of_mistakes_grows_linearly():
    """Each misspelt block name looks for close names: within a budget, not n times n."""
    small = seconds_to_load(pairs(500, source="x"))
    large = seconds_to_load(pairs(2000, source="x"))
    assert large / small < 8, f"500 mistakes: {small:.2f} s, 2,000 mistakes: {large:.2f} s"


def test_drawing_grows_linearly_with_the_blocks():
    from blocks.diagram_file.drawing import diagram_svg

    small_diagram = load_text(pairs(500), "small.yaml").diagram
    large_diagram = load_text(pairs(2000), "large.yaml").diagram
    small, large = (cpu_seconds(diagram_svg, d) for d in (small_diagram, large_diagram))
    # Linear is 4x, quadratic 16x (see the module doc); the bound sits between, with room
    # for a loaded machine, where the larger drawing pays more for shared caches.
    assert large / max(small, 1e-3) < 12, f"1,000 blocks: {small:.2f} s, 4,000: {large:.2f} s"


def chain(n: int) -> str:
    """A constant feeding ``n`` gains in a row: the execution order is ``n`` deep."""
    lines = ["base_step: 0.01", "duration: 1", "blocks:", "  c: {type: constant, value: 1}"]
    lines += [f"  g{i}: {{type: gain}}" for i in range(n)]
    lines += ["connections:", "  - c.y -> g0.u"]
    lines += [f"  - g{i}.y -> g{i + 1}.u" for i in range(n - 1)]
    return "\n".join([*lines, ""])


def test_checking_a_deep_chain_grows_linearly():
    small = seconds_to_load(chain(1000))
    large = seconds_to_load(chain(4000))
    assert large / small < 8, f"1,000 deep: {small:.2f} s, 4,000 deep: {large:.2f} s"

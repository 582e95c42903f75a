"""Compiled expressions against the same formulas written by hand, in the same process.

Run: ``python benchmarks/bench_expressions.py [--tiny]``. For each formula (the Figure 1
trajectory xd(t) and its two symbolic derivatives, and a multi-variable
expression), the report gives nanoseconds per call of
``parse_expression(...).compile(...)``'s closure, of a hand-written Python
``lambda`` with ``math``, and their ratio; also the cost of the tree-walking
``evaluate`` (the load-time path). Both are called the same way (one Python
call with float arguments), so the ratio is what a block pays per call.
"""

from __future__ import annotations

import argparse
import math
import timeit

from blocks.expressions import parse_expression

XD = "0.5 + 0.15*(1 - cos(pi*t/10))"
W = math.pi / 10  # the hand-written derivatives fold their constants, as the compiled ones do
A1, A2 = 0.15 * W, 0.15 * W * W
CASES = [
    ("xd(t)", XD, ["t"], lambda t: 0.5 + 0.15 * (1 - math.cos(math.pi * t / 10))),
    ("dxd/dt", None, ["t"], lambda t: A1 * math.sin(math.pi * t / 10)),
    ("d2xd/dt2", None, ["t"], lambda t: A2 * math.cos(math.pi * t / 10)),
    ("k*x + y**2 - sqrt(x*y)", "k*x + y**2 - sqrt(x*y)", ["x", "y"],
     lambda x, y: 2.0 * x + y * y - math.sqrt(x * y)),
]  # fmt: skip


def per_call(fn, args, number: int) -> float:
    """Best of five, seconds per call."""
    return min(timeit.repeat(lambda: fn(*args), number=number, repeat=5)) / number


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--calls", type=int, default=200_000)
    parser.add_argument("--tiny", action="store_true", help="100 calls (a smoke test)")
    args = parser.parse_args(argv)
    n = 100 if args.tiny else args.calls
    xd = parse_expression(XD)
    texts = {"dxd/dt": xd.derivative("t"), "d2xd/dt2": xd.derivative("t").derivative("t")}
    print(f"{'expression':<26} {'compiled ns':>12} {'by hand ns':>11} {'ratio':>6}")
    for name, text, variables, hand in CASES:
        expression = parse_expression(text) if text else texts[name]
        compiled = expression.compile(variables, {"k": 2.0})
        args = (3.0,) * len(variables)
        ours = per_call(compiled, args, n)
        theirs = per_call(hand, args, n)
        print(f"{name:<26} {ours * 1e9:>12.0f} {theirs * 1e9:>11.0f} {ours / theirs:>6.2f}")
    env = {"t": 3.0}
    walk = per_call(xd.evaluate, (env,), n // 20)
    print(f"evaluate() of xd(t), the load-time tree walk: {walk * 1e6:.1f} µs per call")


if __name__ == "__main__":
    main()

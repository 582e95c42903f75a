"""The arm's generated functions as programs: inputs, output expressions, common subexpressions.

Shared by the Python and the C emitters, so that both print the same
temporaries in the same order. Needs sympy (code generation only).
"""

from __future__ import annotations

from collections.abc import Sequence

import sympy as sp

from blocks.library.arm import symbolic as S

PLANT_PARAMS = ("l1", "l2", "m1", "m2", "g", "x1e", "ke", "be", "wall")
REGRESSOR_PARAMS = ("l1", "l2", "g")

c1, s1, c2, s2, c12, s12 = sp.symbols("c1 s1 c2 s2 c12 s12", real=True)
TRIG = (
    (sp.cos(S.q1), c1),
    (sp.sin(S.q1), s1),
    (sp.cos(S.q2), c2),
    (sp.sin(S.q2), s2),
    (sp.cos(S.q1 + S.q2), c12),
    (sp.sin(S.q1 + S.q2), s12),
)


def _inverse_times(A: sp.Matrix, b: sp.Matrix) -> sp.Matrix:
    """A⁻¹ b for a 2×2 A by its adjugate (no sympy simplification of the quotient)."""
    det = A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]
    return sp.Matrix([A[1, 1] * b[0] - A[0, 1] * b[1], A[0, 0] * b[1] - A[1, 0] * b[0]]) / det


def programs(model: S.ArmModel) -> dict[str, tuple[tuple[sp.Symbol, ...], list[sp.Expr]]]:
    """Each generated function: its inputs and its output expressions (trig as c1, s1, ...)."""
    qs = (S.q1, S.q2)
    qqd = (S.q1, S.q2, S.qd1, S.qd2)
    x = model.position
    J = model.jacobian
    xdot = J * S.qd
    F = S.wall_force(x[0], xdot[0])
    tau = J.T * (sp.Matrix([S.Fa1, S.Fa2]) + F) - model.coriolis_matrix * S.qd
    tau = tau - model.gravity_vector
    qdd = _inverse_times(model.mass_matrix, tau)
    # The same dynamics driven by a total end-effector force (Fa + F, the wall's force
    # computed outside, by the continuous arm from its contact mode).
    F1, F2 = sp.symbols("F1 F2", real=True)
    tau_free = J.T * sp.Matrix([F1, F2]) - model.coriolis_matrix * S.qd - model.gravity_vector
    qdd_free = _inverse_times(model.mass_matrix, tau_free)
    x1_, x1_dot_ = sp.symbols("x1 x1_dot", real=True)
    ax1, ax2, r1, r2 = sp.symbols("ax1 ax2 r1 r2", real=True)
    beta = _inverse_times(J, sp.Matrix([r1, r2]))
    alpha = _inverse_times(J, sp.Matrix([ax1, ax2]) - model.jacobian_dot * beta)
    Y = model.regressor.subs({S.a1: alpha[0], S.a2: alpha[1], S.b1: beta[0], S.b2: beta[1]})
    JT = J.T
    phi = sp.Matrix.hstack(*(_inverse_times(JT, Y[:, i]) for i in range(2)))
    det_j = sp.factor(sp.trigsimp(J.det()))

    def flat(m: sp.Matrix) -> list[sp.Expr]:
        return [m[i, j] for i in range(m.rows) for j in range(m.cols)]

    return {
        "position": (qs, flat(x)),
        "jacobian": (qs, flat(J)),
        "jacobian_dot": (qqd, flat(model.jacobian_dot)),
        "det_jacobian": (qs, [det_j]),
        "mass_matrix": (qs, flat(model.mass_matrix)),
        "coriolis_matrix": (qqd, flat(model.coriolis_matrix)),
        "gravity_vector": (qs, flat(model.gravity_vector)),
        "wall_force": (
            sp.symbols("x1 x1_dot", real=True),
            flat(S.wall_force(*sp.symbols("x1 x1_dot", real=True))),
        ),
        "outputs": (qqd, [*flat(x), *flat(xdot), *flat(F)]),
        "derivatives": ((*qqd, S.Fa1, S.Fa2), [S.qd1, S.qd2, *flat(qdd)]),
        "regressor": ((*qqd, S.a1, S.a2, S.b1, S.b2), flat(model.regressor)),
        "cartesian_regressor": ((*qqd, ax1, ax2, r1, r2), flat(phi)),
        # last, so that the shared constants of the functions above keep their names
        "contact_force": ((x1_, x1_dot_), flat(S.contact_force(x1_, x1_dot_))),
        "dynamics": ((*qqd, F1, F2), [S.qd1, S.qd2, *flat(qdd_free)]),
    }


class Straight:
    """One function as straight-line code: trig lines, common subexpressions, outputs."""

    def __init__(self, inputs: Sequence[sp.Symbol], outputs: list[sp.Expr], params: Sequence[str]):
        self.inputs = tuple(inputs)
        self.params = {sp.Symbol(p, real=True) for p in params} | {
            sp.Symbol(p, positive=True) for p in params
        }
        exprs = [sp.sympify(e).subs(dict(TRIG)) for e in outputs]
        used = set().union(*(e.free_symbols for e in exprs))
        self.trig = [(sym, fn) for fn, sym in TRIG if sym in used]
        temps, reduced = sp.cse(exprs, symbols=sp.numbered_symbols("t"), optimizations="basic")
        self.constants: list[tuple[sp.Symbol, sp.Expr]] = []
        self.temps: list[tuple[sp.Symbol, sp.Expr]] = []
        constant = set(self.params)
        for sym, expr in temps:
            if expr.free_symbols <= constant:
                self.constants.append((sym, expr))
                constant.add(sym)
            else:
                self.temps.append((sym, expr))
        self.outputs = reduced


def shared_constants(fns: list[Straight]) -> list[tuple[sp.Symbol, sp.Expr]]:
    """Parameter-only subexpressions, hoisted to the factory; renamed apart per function."""
    result: list[tuple[sp.Symbol, sp.Expr]] = []
    seen: dict[sp.Expr, sp.Symbol] = {}
    counter = iter(sp.numbered_symbols("k"))
    for fn in fns:
        mapping: dict[sp.Symbol, sp.Symbol] = {}
        for sym, expr in fn.constants:
            expr = expr.xreplace(mapping)
            if expr in seen:
                mapping[sym] = seen[expr]
                continue
            new = next(counter)
            seen[expr] = new
            mapping[sym] = new
            result.append((new, expr))
        fn.temps = [(s, e.xreplace(mapping)) for s, e in fn.temps]
        fn.outputs = [e.xreplace(mapping) for e in fn.outputs]
        fn.constants = []
    return result


class ArithmeticPrinting:
    """How the emitter prints powers: squares as products, reciprocals as divisions.

    A mixin for sympy printers (listed before the printer class), so that the
    generated Python computes plain floating-point operations that every
    generated engine (numba, C) reproduces bit for bit.
    """

    def _print_Pow(self, expr: sp.Pow) -> str:
        base = self.parenthesize(expr.base, 100)
        if expr.exp == 2:
            return f"{base}*{base}"
        if expr.exp == -1:
            return f"1.0/{base}"
        if expr.exp == -2:
            return f"1.0/({base}*{base})"
        return super()._print_Pow(expr)

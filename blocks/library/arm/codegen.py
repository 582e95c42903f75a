"""Generate the arm's run-time code from its symbolic model.

``python -m blocks.library.arm.codegen`` writes

* ``generated.py``: straight-line Python in two factories, ``plant_functions``
  and ``regressor_functions``, that take the backend's ``cos``/``sin`` (so the
  same text serves Python floats and numpy member arrays) and bind the physical
  parameters as constants;
* ``c/arm_model.h`` and ``c/arm_model.c``: the C API of the FMU wrapper.

Both come from :mod:`blocks.library.arm.symbolic` through the same common
subexpressions, so the Python block and the C code compute the same numbers
in the same order. ``--check`` compares instead of writing (exit 1 on a
difference). sympy is needed here only, never at run time.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

import sympy as sp
from sympy.printing.c import C99CodePrinter
from sympy.printing.str import StrPrinter

from blocks.library.arm import symbolic as S

HERE = Path(__file__).parent
PY_PATH = HERE / "generated.py"
H_PATH = HERE / "c" / "arm_model.h"
C_PATH = HERE / "c" / "arm_model.c"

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


# -- the programs: named outputs as expressions of inputs ------------------------------------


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


# -- Python --------------------------------------------------------------------------------


class PyPrinter(StrPrinter):
    """Plain arithmetic that works on floats and numpy arrays alike."""

    def _print_Pow(self, expr: sp.Pow) -> str:
        base = self.parenthesize(expr.base, 100)
        if expr.exp == 2:
            return f"{base}*{base}"
        if expr.exp == -1:
            return f"1.0/{base}"
        if expr.exp == -2:
            return f"1.0/({base}*{base})"
        return super()._print_Pow(expr)

    def _print_Piecewise(self, expr: sp.Piecewise) -> str:
        # The wall's indicator, Piecewise((1, cond), (0, True)): a boolean that multiplies.
        (one, cond), (zero, _) = expr.args
        if one != 1 or zero != 0:
            raise ValueError(f"unsupported piecewise {expr}")
        return f"({self._print(cond)})"

    def _print_Rational(self, expr: sp.Rational) -> str:
        return f"({expr.p}/{expr.q})"

    def _print_Integer(self, expr: sp.Integer) -> str:
        return f"{int(expr)}.0" if abs(int(expr)) > 0 else "0.0"


def _py_lines(fn: Straight, printer: PyPrinter, rename: dict | None = None) -> list[str]:
    rename = rename or {}

    def p(e: sp.Expr) -> str:
        return printer.doprint(sp.sympify(e).xreplace(rename))

    lines = []
    for sym, fname in fn.trig:
        lines.append(f"{rename.get(sym, sym)} = {fname.func.__name__}({p(fname.args[0])})")
    for sym, expr in fn.temps:
        lines.append(f"{rename.get(sym, sym)} = {p(expr)}")
    return lines


DOCS = {
    "position": "End-effector position (x1, x2), m.",
    "jacobian": "J(q) row-major (J11, J12, J21, J22), m/rad.",
    "jacobian_dot": "J̇(q, q̇) row-major, m/(rad·s).",
    "det_jacobian": "det J(q), m².",
    "mass_matrix": "M(q) row-major, kg·m².",
    "coriolis_matrix": "C(q, q̇) row-major (Christoffel form), kg·m²/s.",
    "gravity_vector": "G(q), N·m.",
    "wall_force": "Force of the wall on the end effector (F1, F2), N.",
    "outputs": "(x1, x2, ẋ1, ẋ2, F1, F2): position (m), velocity (m/s), contact force (N).",
    "derivatives": "(q̇1, q̇2, q̈1, q̈2) with τ = Jᵀ Fa, the wall acting: M q̈ + C q̇ + G = Jᵀ(Fa + F).",
    "regressor": "Y(q, q̇, α, β) row-major, Y θ = M α + C β + G, θ = (m1, m2).",
    "cartesian_regressor": (
        "Φ row-major for a Cartesian a and r = ẋ − v: Φ θ = J⁻ᵀ(M α + C β + G), "
        "β = J⁻¹ r, α = J⁻¹(a − J̇ β); that is Φ θ = H a + Cx r + gx."
    ),
}


def _py_function(name: str, fn: Straight, printer: PyPrinter) -> list[str]:
    args = ", ".join(str(s) for s in fn.inputs)
    body = _py_lines(fn, printer)
    outs = ", ".join(printer.doprint(e) for e in fn.outputs)
    comma = "," if len(fn.outputs) == 1 else ""
    return [
        f"    def {name}({args}):",
        f'        """{DOCS[name]}"""',
        *(f"        {line}" for line in body),
        f"        return ({outs}{comma})",
        "",
    ]


def _py_advance(fn: Straight, printer: PyPrinter) -> list[str]:
    """RK4 over ``substeps`` equal steps with Fa held, the derivatives inlined four times."""
    state = fn.inputs[:4]
    lines = [
        "    def advance(q1, q2, qd1, qd2, Fa1, Fa2, h, substeps, min_det):",
        '        """The state after h seconds with Fa held: ``substeps`` classical RK4 steps.',
        "",
        "        Returns None when |det J| fell below ``min_det`` after some substep, or",
        "        changed sign (the arm passed through a singular configuration within one).",
        '        """',
        "        det0 = det_scale * sin(q2)",
        "        step = h / substeps",
        "        half = 0.5 * step",
        "        sixth = step / 6.0",
        "        for _ in range(substeps):",
    ]
    stage_inputs = [
        ("q1", "q2", "qd1", "qd2"),
        ("y1", "y2", "y3", "y4"),
        ("y1", "y2", "y3", "y4"),
        ("y1", "y2", "y3", "y4"),
    ]
    steps = ["half", "half", "step"]
    for k in range(4):
        ins = stage_inputs[k]
        rename = {sym: sp.Symbol(n) for sym, n in zip(state, ins, strict=True)}
        body = _py_lines(fn, printer, rename)
        lines += [f"            {line}" for line in body]
        outs = [printer.doprint(e.xreplace(rename)) for e in fn.outputs]
        lines += [f"            k{k + 1}_{i + 1} = {o}" for i, o in enumerate(outs)]
        if k < 3:
            frac = steps[k]
            lines += [
                f"            y{i + 1} = {base} + {frac} * k{k + 1}_{i + 1}"
                for i, base in enumerate(("q1", "q2", "qd1", "qd2"))
            ]
    for i, base in enumerate(("q1", "q2", "qd1", "qd2")):
        lines.append(
            f"            {base} = {base} + sixth * "
            f"(k1_{i + 1} + 2.0 * (k2_{i + 1} + k3_{i + 1}) + k4_{i + 1})"
        )
    lines += [
        "            det = det_scale * sin(q2)",
        "            if any_true((fabs(det) < min_det) | (det * det0 <= 0.0)):",
        "                return None",
        "        return (q1, q2, qd1, qd2)",
        "",
    ]
    return lines


def python_module(model: S.ArmModel) -> str:
    progs = programs(model)
    printer = PyPrinter({"full_prec": False})
    plant = [n for n in progs if n not in ("regressor", "cartesian_regressor")]
    out = [
        '"""The two-link arm in straight-line code: GENERATED, do not edit.',
        "",
        "Written by ``python -m blocks.library.arm.codegen`` from",
        ":mod:`blocks.library.arm.symbolic`. Each factory takes the backend's ``cos``",
        "and ``sin`` (``math`` for Python floats, numpy for member arrays) and the",
        "physical parameters, and returns closures of plain arithmetic; every result",
        "is a tuple. Joint angles in rad, lengths in m, masses in kg, forces in N.",
        '"""',
        "",
        "# ruff: noqa",
        "# fmt: off",
        "from types import SimpleNamespace",
        "",
        "",
        "def plant_functions(cos, sin, fabs, any_true, " + ", ".join(PLANT_PARAMS) + "):",
        '    """The arm with its wall: kinematics, dynamics, outputs and the RK4 advance."""',
    ]
    built = {n: Straight(*progs[n], PLANT_PARAMS) for n in plant}
    consts = _shared_constants([built[n] for n in plant])
    out += [f"    {s} = {printer.doprint(e)}" for s, e in consts]
    det_scale = sp.simplify(progs["det_jacobian"][1][0] / sp.sin(S.q2))
    out += [f"    det_scale = {printer.doprint(det_scale)}", ""]
    for name in plant:
        out += _py_function(name, built[name], printer)
    out += _py_advance(built["derivatives"], printer)
    out += [f"    return SimpleNamespace({', '.join(f'{n}={n}' for n in [*plant, 'advance'])})"]
    out += [
        "",
        "",
        "def regressor_functions(cos, sin, " + ", ".join(REGRESSOR_PARAMS) + "):",
        '    """The regressor of the dynamics in θ = (m1, m2), joint and Cartesian."""',
    ]
    reg = {n: Straight(*progs[n], REGRESSOR_PARAMS) for n in ("regressor", "cartesian_regressor")}
    out += [f"    {s} = {printer.doprint(e)}" for s, e in _shared_constants(list(reg.values()))]
    out.append("")
    for name, fn in reg.items():
        out += _py_function(name, fn, printer)
    out.append(
        "    return SimpleNamespace(regressor=regressor, cartesian_regressor=cartesian_regressor)"
    )
    return "\n".join(out) + "\n"


def _shared_constants(fns: list[Straight]) -> list[tuple[sp.Symbol, sp.Expr]]:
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


# -- C -------------------------------------------------------------------------------------

C_HEADER = """\
/* The two-link arm of Figure 1: GENERATED by python -m blocks.library.arm.codegen
   from blocks/library/arm/symbolic.py; do not edit.
   Angles rad, lengths m, masses kg, forces N, time s. */
#ifndef BLOCKS_ARM_MODEL_H
#define BLOCKS_ARM_MODEL_H

typedef struct { double l1, l2, m1, m2, g, x1e, ke, be; int wall; } arm_params;

/* state x = [q1, q2, qd1, qd2]; input Fa = Cartesian actuator force (N) */
void arm_derivatives(const arm_params *p, const double x[4], const double Fa[2], double dx[4]);
/* outputs at a state: q, qd, position, velocity, contact force F on the end effector */
void arm_outputs(const arm_params *p, const double x[4], double q[2], double qd[2],
                 double pos[2], double vel[2], double F[2]);
double arm_det_jacobian(const arm_params *p, const double x[4]);
/* advance x over h seconds with Fa held, `substeps` RK4 steps; returns 0, or 1 when
   |det J| fell below min_det on the way */
int arm_advance(const arm_params *p, double x[4], const double Fa[2], double h,
                int substeps, double min_det);

#endif
"""


class CPrinter(C99CodePrinter):
    def _print_Symbol(self, expr: sp.Symbol) -> str:
        return str(expr)

    def _print_Pow(self, expr: sp.Pow) -> str:
        base = self.parenthesize(expr.base, 100)
        if expr.exp == 2:
            return f"{base}*{base}"
        if expr.exp == -1:
            return f"1.0/{base}"
        if expr.exp == -2:
            return f"1.0/({base}*{base})"
        return super()._print_Pow(expr)

    def _print_Piecewise(self, expr: sp.Piecewise) -> str:
        (one, cond), (zero, _) = expr.args
        if one != 1 or zero != 0:
            raise ValueError(f"unsupported piecewise {expr}")
        return f"(({self._print(cond)}) ? 1.0 : 0.0)"


def _c_body(
    fn: Straight, printer: CPrinter, inputs: Sequence[str], consts: list[tuple[sp.Symbol, sp.Expr]]
) -> list[str]:
    lines = [f"    const double {s} = {v};" for s, v in zip(fn.inputs, inputs, strict=True)]
    lines += [f"    const double {p} = p->{p};" for p in PLANT_PARAMS if p != "wall"] + [
        "    const double wall = p->wall ? 1.0 : 0.0;"
    ]
    lines += [
        f"    const double {sym} = {fname.func.__name__}({printer.doprint(fname.args[0])});"
        for sym, fname in fn.trig
    ]
    lines += [f"    const double {s} = {printer.doprint(e)};" for s, e in consts]
    lines += [f"    const double {s} = {printer.doprint(e)};" for s, e in fn.temps]
    unused = [*(str(s) for s in fn.inputs), *PLANT_PARAMS, *(str(s) for s, _ in consts)]
    lines.append("    " + " ".join(f"(void){name};" for name in unused))
    return lines


def c_source(model: S.ArmModel) -> str:
    progs = programs(model)
    printer = CPrinter()
    plant = [n for n in progs if n not in ("regressor", "cartesian_regressor")]
    built = {n: Straight(*progs[n], PLANT_PARAMS) for n in plant}
    consts = _shared_constants([built[n] for n in plant])  # the names the Python module uses
    deriv, outs, detj = built["derivatives"], built["outputs"], built["det_jacobian"]
    xin = ["x[0]", "x[1]", "x[2]", "x[3]"]
    text = [
        "/* The two-link arm of Figure 1: GENERATED by python -m blocks.library.arm.codegen",
        "   from blocks/library/arm/symbolic.py; do not edit. */",
        "#include <math.h>",
        '#include "arm_model.h"',
        "",
        "void arm_derivatives(const arm_params *p, const double x[4], const double Fa[2],"
        " double dx[4])",
        "{",
        *_c_body(deriv, printer, [*xin, "Fa[0]", "Fa[1]"], consts),
        *(f"    dx[{i}] = {printer.doprint(e)};" for i, e in enumerate(deriv.outputs)),
        "}",
        "",
        "void arm_outputs(const arm_params *p, const double x[4], double q[2], double qd[2],",
        "                 double pos[2], double vel[2], double F[2])",
        "{",
        *_c_body(outs, printer, xin, consts),
        "    q[0] = x[0]; q[1] = x[1]; qd[0] = x[2]; qd[1] = x[3];",
        *(
            f"    {dst} = {printer.doprint(e)};"
            for dst, e in zip(
                ["pos[0]", "pos[1]", "vel[0]", "vel[1]", "F[0]", "F[1]"], outs.outputs, strict=True
            )
        ),
        "}",
        "",
        "double arm_det_jacobian(const arm_params *p, const double x[4])",
        "{",
        *_c_body(detj, printer, xin[:2], consts),
        f"    return {printer.doprint(detj.outputs[0])};",
        "}",
        "",
        "int arm_advance(const arm_params *p, double x[4], const double Fa[2], double h,",
        "                int substeps, double min_det)",
        "{",
        "    const double step = h / substeps;",
        "    const double half = 0.5 * step;",
        "    const double sixth = step / 6.0;",
        "    double k1[4], k2[4], k3[4], k4[4], y[4];",
        "    const double det0 = arm_det_jacobian(p, x);",
        "    double det;",
        "    int i, n;",
        "    for (n = 0; n < substeps; ++n) {",
        "        arm_derivatives(p, x, Fa, k1);",
        "        for (i = 0; i < 4; ++i) y[i] = x[i] + half * k1[i];",
        "        arm_derivatives(p, y, Fa, k2);",
        "        for (i = 0; i < 4; ++i) y[i] = x[i] + half * k2[i];",
        "        arm_derivatives(p, y, Fa, k3);",
        "        for (i = 0; i < 4; ++i) y[i] = x[i] + step * k3[i];",
        "        arm_derivatives(p, y, Fa, k4);",
        "        for (i = 0; i < 4; ++i)",
        "            x[i] = x[i] + sixth * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);",
        "        det = arm_det_jacobian(p, x);",
        "        /* below min_det, or passed through zero within the substep */",
        "        if (fabs(det) < min_det || det * det0 <= 0.0) return 1;",
        "    }",
        "    return 0;",
        "}",
    ]
    return "\n".join(text) + "\n"


def generate() -> dict[Path, str]:
    """The text of every generated file, by path."""
    model = S.build_model()
    return {PY_PATH: python_module(model), H_PATH: C_HEADER, C_PATH: c_source(model)}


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

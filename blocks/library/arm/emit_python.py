"""Print the arm's programs as the straight-line Python module ``generated.py``."""

from __future__ import annotations

import sympy as sp
from sympy.printing.str import StrPrinter

from blocks.library.arm import symbolic as S
from blocks.library.arm.programs import (
    PLANT_PARAMS,
    REGRESSOR_PARAMS,
    ArithmeticPrinting,
    Straight,
    programs,
    shared_constants,
)


class PyPrinter(ArithmeticPrinting, StrPrinter):
    """Plain arithmetic that works on floats and numpy arrays alike."""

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
    "contact_force": "The wall's force law in contact (F1, F2), N, without the switch at x1 = x1e.",
    "dynamics": "(q̇1, q̇2, q̈1, q̈2) driven by the total end-effector force F: M q̈ + C q̇ + G = Jᵀ F.",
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
    consts = shared_constants([built[n] for n in plant])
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
    out += [f"    {s} = {printer.doprint(e)}" for s, e in shared_constants(list(reg.values()))]
    out.append("")
    for name, fn in reg.items():
        out += _py_function(name, fn, printer)
    out.append(
        "    return SimpleNamespace(regressor=regressor, cartesian_regressor=cartesian_regressor)"
    )
    return "\n".join(out) + "\n"

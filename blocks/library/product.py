"""Product and quotient: y = u1 × u2 ÷ u3 ..., component-wise, or a matrix product U1·U2·...

``divide`` is the quotient y = u1/u2 under its own name (Simulink's Divide block).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from blocks.engine import ops
from blocks.engine.block import Block
from blocks.engine.ops import any_true
from blocks.errors import ParameterError
from blocks.library.integrator import check_width
from blocks.library.registry import register

MULTIPLICATIONS = ("element", "matrix")


@register("product")
class Product(Block):
    """An element-wise product and quotient of equally wide inputs, y = u1^s1 · u2^s2 · ...

    with s_i = +1 for ``*`` and −1 for ``/``, computed left to right with multiplications
    and divisions only (a leading ``/`` starts from 1/u1). A divisor component that is 0
    stops the run with a ZeroDivisionError naming the input (in every engine).

    With ``multiplication: matrix`` the inputs are matrices, each of the shape given in
    ``shapes`` (rows × cols, its components row-major: u[i·cols + j] is entry (i, j)),
    and y = U1·U2·...·Un is their matrix product, computed left to right ((U1·U2)·U3),
    each entry Σ_k A_ik B_kj summed in order of k; y has rows of U1 × cols of Un
    components, row-major. Every op is then ``*`` (a matrix inverse is not offered), and
    the columns of each matrix must match the rows of the next. The units of y are the
    products of the inputs' units.

    Parameters
    ----------
    ops
        One ``*`` or ``/`` per input, in order; the inputs are named u1, u2, ...
        (``"**/"`` gives y = u1·u2/u3).
    width
        Width of every input and of the output (element-wise multiplication).
    multiplication
        ``element`` (default): component by component; ``matrix``: the matrix product of
        the inputs, of the shapes ``shapes``.
    shapes
        For ``matrix``: one [rows, cols] per input (u_i has rows·cols components); not
        given for ``element``.

    Example: a power from a voltage and a current is ``Product("**")`` with the voltage on
    u1 and the current on u2; a normalized error e/|r| is ``Product("*/")``. A 2×3 matrix
    times a vector of 3 is ``Product("**", multiplication="matrix", shapes=[[2, 3], [3, 1]])``
    (u1 of width 6, u2 of width 3, y of width 2).
    """

    def __init__(
        self,
        ops: str = "**",
        width: int = 1,
        multiplication: str = "element",
        shapes: Sequence[Sequence[int]] | None = None,
    ) -> None:
        name = self.type_name or "product"
        if not isinstance(ops, str) or not ops or any(c not in "*/" for c in ops):
            raise ParameterError(f"{name}: ops must be a string of * and /, got {ops!r}")
        check_width(name, width)
        if multiplication not in MULTIPLICATIONS:
            raise ParameterError(
                f"{name}: multiplication must be element or matrix, got {multiplication!r}"
            )
        self.ops = ops
        self.width = width
        self.multiplication = multiplication
        self.shapes = shapes
        if multiplication == "element":
            if shapes is not None:
                raise ParameterError(
                    f"{name}: shapes are for multiplication: matrix (element-wise inputs all "
                    "have the width `width`)"
                )
            inputs = {f"u{i + 1}": width for i in range(len(ops))}
            out = width
        else:
            self._shapes = _matrix_shapes(name, ops, width, shapes)
            inputs = {f"u{i + 1}": r * c for i, (r, c) in enumerate(self._shapes)}
            out = self._shapes[0][0] * self._shapes[-1][1]
        super().__init__(inputs=inputs, outputs={"y": out})

    def output(self, t, state, inputs):
        if self.multiplication == "matrix":
            return (self._matrix_product(inputs),)
        for i, (op, u) in enumerate(zip(self.ops, inputs, strict=True)):
            if op == "/":
                for j, x in enumerate(u):
                    if any_true(x == 0.0):
                        raise ZeroDivisionError(
                            f"{self.type_name}: input u{i + 1}[{j}] is 0 and divides "
                            f"(ops {self.ops!r})"
                        )
        return (tuple(self._component(inputs, j) for j in range(self.width)),)

    def _component(self, inputs, j):
        """u1[j] ·/÷ u2[j] ·/÷ ..., left to right."""
        (op, first), *rest = zip(self.ops, inputs, strict=True)
        total = first[j] if op == "*" else 1.0 / first[j]
        for op, u in rest:
            total = total * u[j] if op == "*" else total / u[j]
        return total

    def _matrix_product(self, inputs) -> tuple:
        """U1·U2·...·Un, row-major, left to right."""
        product = ops.array(inputs[0], self._shapes[0])
        for shape, u in zip(self._shapes[1:], inputs[1:], strict=True):
            product = product @ ops.array(u, shape)
        return tuple(product.reshape(product.size))


def _matrix_shapes(name: str, ops: str, width: int, shapes: Any) -> list[tuple[int, int]]:
    """The (rows, cols) of each input of a matrix product; ParameterError naming ``name``."""
    if "/" in ops:
        raise ParameterError(
            f"{name}: a matrix product multiplies only (ops all *), got ops {ops!r}"
        )
    if width != 1:
        raise ParameterError(f"{name}: a matrix product takes shapes, not width (got {width!r})")
    if shapes is None:
        raise ParameterError(f"{name}: multiplication: matrix needs shapes, one [rows, cols] each")
    try:
        found = [tuple(s) for s in shapes]
    except TypeError:
        found = []
    if len(found) != len(ops) or not all(
        len(s) == 2
        and all(isinstance(n, (int, np.integer)) and not isinstance(n, bool) and n >= 1 for n in s)
        for s in found
    ):
        raise ParameterError(
            f"{name}: shapes must be one [rows, cols] of positive whole numbers per input "
            f"({len(ops)}), got {shapes!r}"
        )
    for i in range(len(found) - 1):
        if found[i][1] != found[i + 1][0]:
            raise ParameterError(
                f"{name}: u{i + 1} is {found[i][0]}x{found[i][1]} and u{i + 2} is "
                f"{found[i + 1][0]}x{found[i + 1][1]}: the columns of one must be the rows "
                "of the next"
            )
    return [(int(r), int(c)) for r, c in found]


@register("divide")
class Divide(Product):
    """The quotient y = u1/u2 of equally wide inputs, component by component.

    Simulink's Divide block: ``product`` with ops ``*/`` under a name of its own. A
    component of u2 that is 0 stops the run with a ZeroDivisionError naming it (in every
    engine). The unit of y is u1's over u2's.

    Parameters
    ----------
    width
        Width of u1, u2 and y.

    Example: a speed from a distance (u1, m) and a time (u2, s) is ``Divide()``; 3.0/1.5
    gives 2.0 m/s.
    """

    def __init__(self, width: int = 1) -> None:
        super().__init__("*/", width)

"""Array nodes as lines of source: loops for numba and C, numpy for the generated Python.

An array value is referred to as an :class:`ArrayRef`: a base (a buffer of
the program, a state array, a constant table) and the affine map from the
node's flat element index e to the base's, ``offset + stride·e``; a ``view``
(a slice, a row, a column, a reshape) is a new reference, no line at all.
A computed array gets a buffer of its own: ``np.empty`` in the generated
Python and numba, a part of the scratch array ``S`` in C.

Every loop computes each element with the scalar operation of the IR, in the
scalar code's order (a product or a sum adds left to right from the first
element), so the loops compute exactly what the element-by-element scalar
program computes. The generated Python uses numpy where numpy's operation is
the IEEE one (``+ - * /``, comparisons, selects) and Python's own functions
element by element elsewhere (``math``, ``**``, ``%``), with Python's errors.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from blocks.engine.trace.ir import Node
from blocks.engine.trace.ir import row_major_strides as _strides

#: Element-wise ops the generated Python computes with numpy (the same IEEE operation).
_NUMPY_OPS = {
    "add": "{0} + {1}",
    "sub": "{0} - {1}",
    "mul": "{0} * {1}",
    "div": "{0} / {1}",
    "lt": "{0} < {1}",
    "le": "{0} <= {1}",
    "gt": "{0} > {1}",
    "ge": "{0} >= {1}",
    "eq": "{0} == {1}",
    "ne": "{0} != {1}",
    "and": "_np.logical_and({0}, {1})",
    "or": "_np.logical_or({0}, {1})",
    "not": "_np.logical_not({0})",
    "neg": "-{0}",
    "select": "_np.where({0}, {1}, {2})",
    "b2f": "_np.asarray({0}, dtype=_np.float64)",
}


@dataclass(frozen=True)
class ArrayRef:
    """Where the elements of an array are: element e is ``base[offset + stride·e]``."""

    base: str
    offset: int
    stride: int
    size: int
    dtype: str
    #: The size of the base (the reference covers it whole when offset 0, stride 1, equal).
    base_size: int

    def index(self, e: str | int) -> str:
        """The base index of element ``e`` (an int or the text of an int expression)."""
        if isinstance(e, int):
            return str(self.offset + self.stride * e)
        term = e if self.stride == 1 else f"{self.stride} * ({e})"
        return term if self.offset == 0 else f"{self.offset} + {term}"

    def element(self, e: str | int) -> str:
        """The text of element ``e``."""
        return f"{self.base}[{self.index(e)}]"

    def view(self, offset: int, stride: int, size: int) -> ArrayRef:
        """Elements offset + stride·e of this array, e < size."""
        return ArrayRef(self.base, self.offset + self.stride * offset, self.stride * stride,
                        size, self.dtype, self.base_size)  # fmt: skip

    @property
    def whole(self) -> bool:
        """Whether the reference is its base, element for element."""
        return self.offset == 0 and self.stride == 1 and self.size == self.base_size

    def numpy(self) -> str:
        """A numpy expression of the elements (the base, or a slice of it)."""
        if self.whole:
            return self.base
        stop = self.offset + self.stride * self.size
        end = "" if stop < 0 else str(stop)
        step = "" if self.stride == 1 else f":{self.stride}"
        return f"{self.base}[{self.offset}:{end}{step}]"


#: A scalar argument's text, or an array's reference.
Operand = str | ArrayRef


class ArrayLines:
    """Writes the lines of array nodes for one program (see the module doc).

    ``expression(node, args)`` is the scalar expression of an element-wise op on the
    texts ``args``; ``assign(name, dtype, text)`` the line that gives a scalar node its
    value.
    """

    def __init__(self, expression: Callable[[Node, list[str]], str],
                 assign: Callable[[str, str, str], str]) -> None:  # fmt: skip
        self.expression = expression
        self.assign = assign

    # leaves: how each language names a state array and a constant array
    def state(self, offset: int, size: int) -> ArrayRef:
        raise NotImplementedError

    def constant(self, name: str, offset: int, size: int, dtype: str = "f") -> ArrayRef:
        raise NotImplementedError

    #: Scratch elements the program's buffers need (C only).
    scratch = 0
    #: The shapes of the arguments of the node being written.
    _shapes: list[tuple[int, ...]] = []  # noqa: RUF012 (set per node)

    def node(
        self, node: Node, name: str, args: list[Operand], shapes: list[tuple[int, ...]]
    ) -> tuple[list[str], Operand]:
        """The lines of one array node (or scalar node of array arguments) and its result.

        ``args`` are the arguments' texts (scalars) or references (arrays), ``shapes``
        their shapes.
        """
        self._shapes = shapes
        op = node.op
        if op == "view":
            offset, stride = node.attr
            return [], _ref(args[0]).view(offset, stride, node.size)
        if op == "item":
            return [self.assign(name, node.dtype, self.item(_ref(args[0]), node.attr))], name
        method = getattr(self, f"_{op}", None)
        if method is not None:
            return method(node, name, args)
        return self.elementwise(node, name, args)

    def item(self, ref: ArrayRef, index: int) -> str:
        return ref.element(index)

    def elementwise(self, node: Node, name: str, args: list[Operand]) -> tuple[list[str], Operand]:
        raise NotImplementedError


def _ref(value: Operand) -> ArrayRef:
    if not isinstance(value, ArrayRef):
        raise ValueError(f"{value!r} is not an array")
    return value


def _take_index(node: Node, indices: list[str], shape: tuple[int, ...]) -> str:
    """The flat index text of take's element: Σ (index + offset)·stride."""
    terms = []
    for i, o, s in zip(indices, node.attr, _strides(shape), strict=True):
        term = i if o == 0 else f"({i} + {o})"
        terms.append(term if s == 1 else f"{term} * {s}")
    return " + ".join(terms)


def _matmul_dims(a: tuple[int, ...], b: tuple[int, ...]) -> tuple[int, int, int]:
    """(rows, inner, cols) of a @ b, a vector counting as one row or one column."""
    rows = a[0] if len(a) == 2 else 1
    cols = b[1] if len(b) == 2 else 1
    return rows, a[-1], cols


# -- loops: numba and C ----------------------------------------------------------------------


class LoopLines(ArrayLines):
    """Array nodes as explicit loops (numba and C share the logic, not the syntax)."""

    #: The statement that opens a loop of ``var`` over range(n) (indented body follows).
    def open_loop(self, var: str, n: int | str, start: int = 0) -> list[str]:
        raise NotImplementedError

    def close_loop(self) -> list[str]:
        return []

    def buffer(self, name: str, size: int, dtype: str) -> tuple[list[str], ArrayRef]:
        """The lines that give node ``name`` a buffer of ``size`` elements, and its reference."""
        raise NotImplementedError

    def scalar(self, name: str, dtype: str, text: str) -> str:
        """A scalar variable that later lines assign again (an accumulator)."""
        raise NotImplementedError

    def set(self, target: str, text: str) -> str:
        """Assign a variable (or element) already declared."""
        raise NotImplementedError

    def loop(self, var: str, n: int | str, body: list[str], start: int = 0) -> list[str]:
        return [*self.open_loop(var, n, start), *("    " + b for b in body), *self.close_loop()]

    def elementwise(self, node: Node, name: str, args: list[Operand]) -> tuple[list[str], Operand]:
        lines, out = self.buffer(name, node.size, node.dtype)
        texts = [a.element("_e") if isinstance(a, ArrayRef) else a for a in args]
        body = [self.set(out.element("_e"), self.expression(node, texts))]
        return lines + self.loop("_e", node.size, body), out

    def _concat(self, node: Node, name: str, args: list[Operand]) -> tuple[list[str], Operand]:
        lines, out = self.buffer(name, node.size, node.dtype)
        at = 0
        for a in args:
            if isinstance(a, ArrayRef):
                body = [self.set(out.view(at, 1, a.size).element("_e"), a.element("_e"))]
                lines += self.loop("_e", a.size, body)
                at += a.size
            else:
                lines.append(self.set(out.element(at), a))
                at += 1
        return lines, out

    def _transpose(self, node: Node, name: str, args: list[Operand]) -> tuple[list[str], Operand]:
        cols, rows = node.shape  # the argument is rows × cols
        a = _ref(args[0])
        lines, out = self.buffer(name, node.size, node.dtype)
        inner = self.loop("_j", cols, [self.set(out.element(f"_j * {rows} + _i"),
                                                a.element(f"_i * {cols} + _j"))])  # fmt: skip
        return lines + self.loop("_i", rows, inner), out

    def _matmul(self, node: Node, name: str, args: list[Operand]) -> tuple[list[str], Operand]:
        a, b = _ref(args[0]), _ref(args[1])
        rows, inner, cols = _matmul_dims(self._shapes[0], self._shapes[1])
        acc = f"{name}_acc"
        first = f"{a.element(f'_i * {inner}')} * {b.element('_j')}"
        step = f"{acc} + {a.element(f'_i * {inner} + _l')} * {b.element(f'_l * {cols} + _j')}"
        body = [self.scalar(acc, "f", first), *self.loop("_l", inner, [self.set(acc, step)], 1)]
        if not node.shape:  # a vector times a vector: one entry, the node itself
            step = f"{name} + {a.element('_l')} * {b.element('_l')}"
            first = f"{a.element(0)} * {b.element(0)}"
            return [
                self.scalar(name, "f", first),
                *self.loop("_l", inner, [self.set(name, step)], 1),
            ], name
        lines, out = self.buffer(name, node.size, "f")
        body.append(self.set(out.element(f"_i * {cols} + _j"), acc))
        return lines + self.loop("_i", rows, self.loop("_j", cols, body)), out

    def _sum(self, node: Node, name: str, args: list[Operand]) -> tuple[list[str], Operand]:
        if len(args) == 2:
            start, a = args[0], _ref(args[1])
            first, lo = f"{start} + {a.element(0)}", 1
        else:
            a = _ref(args[0])
            first, lo = a.element(0), 1
        lines = [self.scalar(name, "f", first)]
        lines += self.loop("_e", a.size, [self.set(name, f"{name} + {a.element('_e')}")], lo)
        return lines, name

    def _any(self, node: Node, name: str, args: list[Operand]) -> tuple[list[str], Operand]:
        a = _ref(args[0])
        lines = [self.scalar(name, "b", self.false)]
        lines += self.loop("_e", a.size, [self.set(name, self.either(name, a.element("_e")))])
        return lines, name

    false = "False"

    def either(self, a: str, b: str) -> str:
        return f"{a} or {b}"

    def _take(self, node: Node, name: str, args: list[Operand]) -> tuple[list[str], Operand]:
        a = _ref(args[0])
        index = _take_index(node, [str(i) for i in args[1:]], self._shapes[0])
        return [self.assign(name, node.dtype, self.item_at(a, index))], name

    def item_at(self, a: ArrayRef, index: str) -> str:
        return a.element(index)


class NumbaLines(LoopLines):
    """numba: buffers are ``np.empty`` arrays, loops ``for ... in range``."""

    def state(self, offset: int, size: int) -> ArrayRef:
        return ArrayRef(f"xa{offset}", 0, 1, size, "f", size)

    def constant(self, name: str, offset: int, size: int, dtype: str = "f") -> ArrayRef:
        return ArrayRef(name, 0, 1, size, dtype, size)

    def open_loop(self, var: str, n: int | str, start: int = 0) -> list[str]:
        bounds = f"{n}" if start == 0 else f"{start}, {n}"
        return [f"for {var} in range({bounds}):"]

    def buffer(self, name: str, size: int, dtype: str) -> tuple[list[str], ArrayRef]:
        kind = "np.bool_" if dtype == "b" else "np.float64"
        return [f"{name} = np.empty({size}, {kind})"], ArrayRef(name, 0, 1, size, dtype, size)

    def scalar(self, name: str, dtype: str, text: str) -> str:
        return f"{name} = {text}"

    def set(self, target: str, text: str) -> str:
        return f"{target} = {text}"

    def _search(self, node: Node, name: str, args: list[Operand]) -> tuple[list[str], Operand]:
        b, x = _ref(args[0]), args[1]
        lo, hi, mid = f"{name}_lo", f"{name}_hi", f"{name}_mid"
        return [
            f"{lo} = 1",
            f"{hi} = {b.size}",
            f"while {lo} < {hi}:",
            f"    {mid} = ({lo} + {hi}) // 2",
            f"    if {x} < {b.element(mid)}:",
            f"        {hi} = {mid}",
            "    else:",
            f"        {lo} = {mid} + 1",
            f"{name} = {lo} - 1",
        ], name


def numba_finite_lines(ref: ArrayRef, acc: str = "acc") -> list[str]:
    """Lines that make ``acc`` NaN when an element of ``ref`` is not finite.

    x − x is 0 for every finite x and NaN for ±inf and NaN; or-ing the tests (not adding
    the elements, which no compiler may reorder) lets the loop run vectorized.
    """
    return [
        "bad = False",
        f"for _e in range({ref.size}):",
        f"    bad |= ({ref.element('_e')} - {ref.element('_e')}) != 0.0",
        "if bad:",
        f"    {acc} = np.nan",
    ]


class CLines(LoopLines):
    """C: buffers are parts of the scratch array ``S``, states and constants parts of X and C."""

    def __init__(self, *args: Any) -> None:
        super().__init__(*args)
        self.scratch = 0

    def state(self, offset: int, size: int) -> ArrayRef:
        return ArrayRef("X", offset, 1, size, "f", -1)

    def constant(self, name: str, offset: int, size: int, dtype: str = "f") -> ArrayRef:
        return ArrayRef("C", offset, 1, size, dtype, -1)

    def open_loop(self, var: str, n: int | str, start: int = 0) -> list[str]:
        return [f"for (long {var} = {start}; {var} < {n}; ++{var}) {{"]

    def close_loop(self) -> list[str]:
        return ["}"]

    def buffer(self, name: str, size: int, dtype: str) -> tuple[list[str], ArrayRef]:
        line = f"double *const {name} = S + {self.scratch};"
        self.scratch += size
        return [line], ArrayRef(name, 0, 1, size, dtype, size)

    def scalar(self, name: str, dtype: str, text: str) -> str:
        kind = {"b": "int", "i": "long"}.get(dtype, "double")
        return f"{kind} {name} = {text};"

    def set(self, target: str, text: str) -> str:
        return f"{target} = {text};"

    false = "0"

    def either(self, a: str, b: str) -> str:
        return f"{a} || ({b} != 0.0)"

    def item(self, ref: ArrayRef, index: int) -> str:
        return _c_element(ref, ref.element(index))

    def item_at(self, a: ArrayRef, index: str) -> str:
        return _c_element(a, a.element(index))

    def _search(self, node: Node, name: str, args: list[Operand]) -> tuple[list[str], Operand]:
        b, x = _ref(args[0]), args[1]
        return [
            f"long {name};",
            "{",
            f"    long lo = 1, hi = {b.size};",
            "    while (lo < hi) {",
            "        long mid = lo + (hi - lo) / 2;",
            f"        if ({x} < {b.element('mid')}) hi = mid; else lo = mid + 1;",
            "    }",
            f"    {name} = lo - 1;",
            "}",
        ], name


def _c_element(ref: ArrayRef, text: str) -> str:
    """A C element read: bool arrays are stored as doubles 0.0/1.0, read back as ints."""
    return f"({text} != 0.0)" if ref.dtype == "b" else text


# -- numpy: the generated Python --------------------------------------------------------------


class PythonLines(ArrayLines):
    """The generated Python: numpy arrays, numpy's IEEE ops, Python's functions elsewhere."""

    def state(self, offset: int, size: int) -> ArrayRef:
        return ArrayRef(f"xa{offset}", 0, 1, size, "f", size)

    def constant(self, name: str, offset: int, size: int, dtype: str = "f") -> ArrayRef:
        return ArrayRef(name, 0, 1, size, dtype, size)

    def item(self, ref: ArrayRef, index: int) -> str:
        return f"{'bool' if ref.dtype == 'b' else 'float'}({ref.element(index)})"

    def _out(self, node: Node, name: str) -> ArrayRef:
        return ArrayRef(name, 0, 1, node.size, node.dtype, node.size)

    def elementwise(self, node: Node, name: str, args: list[Operand]) -> tuple[list[str], Operand]:
        texts = [a.numpy() if isinstance(a, ArrayRef) else a for a in args]
        op = node.op
        lines = [f"_nonzero({texts[1]})"] if op == "div" else []  # Python raises; numpy would not
        if op in _NUMPY_OPS:
            text = _NUMPY_OPS[op].format(*texts)
            if node.dtype == "f" and op != "b2f":
                text = f"_np.asarray({text}, dtype=_np.float64)"
            lines.append(f"{name} = _np.broadcast_to({text}, ({node.size},)).copy()")
        else:
            arrays = [isinstance(a, ArrayRef) for a in args]
            scalar = self.expression(node, [f"_a{k}" for k in range(len(args))])
            params = "".join(f"_a{k}, " for k in range(len(args)))
            values = ", ".join(  # Python floats, so that Python's operators and errors apply
                f"{t}.tolist()" if is_array else f"_repeat({t}, {node.size})"
                for t, is_array in zip(texts, arrays, strict=True)
            )
            kind = "bool" if node.dtype == "b" else "float"
            lines.append(f"{name} = _np.array([{scalar} for {params}in zip({values})], {kind})")
        return lines, self._out(node, name)

    def _concat(self, node: Node, name: str, args: list[Operand]) -> tuple[list[str], Operand]:
        lines = [f"{name} = _np.empty({node.size})"]
        at = 0
        for a in args:
            if isinstance(a, ArrayRef):
                lines.append(f"{name}[{at}:{at + a.size}] = {a.numpy()}")
                at += a.size
            else:
                lines.append(f"{name}[{at}] = {a}")
                at += 1
        return lines, self._out(node, name)

    def _transpose(self, node: Node, name: str, args: list[Operand]) -> tuple[list[str], Operand]:
        cols, rows = node.shape
        a = _ref(args[0]).numpy()
        text = f"_np.ascontiguousarray(_np.reshape({a}, ({rows}, {cols})).T).reshape({node.size})"
        return [f"{name} = {text}"], self._out(node, name)

    def _matmul(self, node: Node, name: str, args: list[Operand]) -> tuple[list[str], Operand]:
        a, b = (_ref(x).numpy() for x in args)
        rows, inner, cols = _matmul_dims(*self._shapes)
        lines = [f"{name} = _matmul({a}, {b}, {rows}, {inner}, {cols})"]
        if not node.shape:
            return [f"{name} = float(_matmul({a}, {b}, 1, {inner}, 1)[0])"], name
        return lines, self._out(node, name)

    def _sum(self, node: Node, name: str, args: list[Operand]) -> tuple[list[str], Operand]:
        if len(args) == 2:
            return [f"{name} = _total({_ref(args[1]).numpy()}, {args[0]})"], name
        return [f"{name} = _total({_ref(args[0]).numpy()}, None)"], name

    def _any(self, node: Node, name: str, args: list[Operand]) -> tuple[list[str], Operand]:
        return [f"{name} = bool(_np.any({_ref(args[0]).numpy()}))"], name

    def _search(self, node: Node, name: str, args: list[Operand]) -> tuple[list[str], Operand]:
        b = _ref(args[0])
        return [f"{name} = _bisect({b.numpy()}, {args[1]}, 1, {b.size}) - 1"], name

    def _take(self, node: Node, name: str, args: list[Operand]) -> tuple[list[str], Operand]:
        a = _ref(args[0])
        index = _take_index(node, [str(i) for i in args[1:]], self._shapes[0])
        kind = "bool" if a.dtype == "b" else "float"
        return [f"{name} = {kind}({a.element(index)})"], name


def python_array_namespace() -> dict[str, Any]:
    """The helpers the generated Python's array lines call."""
    import bisect

    import numpy as np

    def _nonzero(divisor: Any) -> None:
        if np.any(np.asarray(divisor) == 0.0):
            raise ZeroDivisionError("float division by zero")

    def _repeat(value: Any, n: int) -> Any:
        return (value,) * n

    def _matmul(a: Any, b: Any, rows: int, inner: int, cols: int) -> Any:
        """Each entry a[i, 0]·b[0, j] + a[i, 1]·b[1, j] + ..., added in that order."""
        A = np.reshape(a, (rows, inner))
        B = np.reshape(b, (inner, cols))
        acc = A[:, 0:1] * B[0:1, :]
        for k in range(1, inner):
            acc = acc + A[:, k : k + 1] * B[k : k + 1, :]
        return acc.reshape(rows * cols)

    def _total(a: Any, start: Any) -> float:
        """start + a[0] + a[1] + ...: numpy's accumulate adds in order (its sum would not)."""
        values = np.asarray(a, dtype=np.float64)
        if start is not None:
            values = np.concatenate(([start], values))
        return float(np.add.accumulate(values)[-1])

    return {
        "_np": np,
        "_nonzero": _nonzero,
        "_repeat": _repeat,
        "_matmul": _matmul,
        "_total": _total,
        "_bisect": bisect.bisect_right,
        "_math": math,
    }

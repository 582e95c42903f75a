"""Traced values: what a block's components are while the program of a tick is recorded.

A :class:`Traced` stands for one float64 (or bool) component. Arithmetic on it,
and the functions of :mod:`blocks.engine.ops`, append a :class:`~.ir.Node` to
the :class:`Recording` in progress and return a new traced value; Python floats
and members arrays met on the way become constants. Operations on constants
alone never reach a tracer: Python computes them first, which is how constants
fold. Equal operations on equal arguments are recorded once.

A traced value has no truth value (``if x > 0`` cannot be recorded): a block
branches with ``ops.where``; using it as a bool, an index or a float raises
:class:`TracingError`, and the block is then run as an opaque call instead.

A traced value carries the shape of its node: ``()`` for a scalar, or that of
an array (a long state, a table, a matrix product), which is one node however
many elements it has. Arithmetic combines a scalar with an array, or two
arrays of one shape, element by element; the array functions at the end of
this module record the ops only arrays have. Blocks reach them through
:class:`blocks.engine.arrays.Array`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from blocks.engine.trace.ir import Guard, Node, Program


class TracingError(TypeError):
    """A block did something with a traced value that cannot be recorded."""


class Recording:
    """The program being recorded, and which block and stage are recording now."""

    def __init__(self, merge_constants: bool = True) -> None:
        self.program = Program()
        self._seen: dict[tuple, int] = {}
        self.block = -1
        self.stage = "output"
        #: Whether equal constants share one node. An exporter that binds parameters to
        #: constants turns this off, so that two parameters of equal value stay apart.
        self.merge_constants = merge_constants

    def add(
        self,
        op: str,
        args: tuple[int, ...],
        attr: Any,
        dtype: str,
        shape: tuple[int, ...] = (),
        *,
        unique: bool = False,
    ) -> int:
        """The index of the node ``op(args)``, recorded now unless it was already.

        A ``unique`` constant is a node of its own whatever its value (a parameter's, whose
        value may later differ from an equal one's).
        """
        if op == "const" and (unique or not self.merge_constants):
            key: tuple = (op, len(self.program.nodes))
        else:
            key = (op, args, _const_key(attr) if op == "const" else attr, shape)
        index = self._seen.get(key)
        if index is None:
            program = self.program
            index = len(program.nodes)
            program.nodes.append(Node(op, args, attr, dtype, shape))
            program.block_of.append(self.block)
            program.stage_of.append(self.stage)
            self._seen[key] = index
        return index

    def leaf(self, op: str, attr: Any, dtype: str = "f", shape: tuple[int, ...] = ()) -> Traced:
        """A traced leaf value: ``time``, ``state`` (flat index), ``held`` (flat index), ...

        With a ``shape``, a ``state`` leaf is an array: the components from flat index
        ``attr`` on, row-major.
        """
        return Traced(self, self.add(op, (), attr, dtype, shape))

    def constant(self, value: Any) -> int:
        """The node of a constant: a float, or an array with one value per member."""
        if isinstance(value, np.ndarray):
            if value.ndim != 1:
                raise TracingError(f"a constant of shape {value.shape} is not one value per member")
            if value.dtype == bool:
                return self.add("const", (), value.astype(float), "f")
            return self.add("const", (), np.ascontiguousarray(value, dtype=float), "f")
        if isinstance(value, (bool, np.bool_)):
            return self.add("const", (), float(value), "f")
        if isinstance(value, (int, float, np.integer, np.floating)):
            return self.add("const", (), float(value), "f")
        raise TracingError(f"cannot record {type(value).__name__} {value!r} as a number")

    def array_constant(self, value: np.ndarray, per_member: bool = False) -> int:
        """The node of an array constant: shared, or with a leading member axis."""
        data = np.ascontiguousarray(value, dtype=float)
        shape = data.shape[1:] if per_member else data.shape
        if not shape:
            return self.constant(data if per_member else float(data))
        return self.add("const", (), data, "f", shape)

    def guard(self, condition: Traced, kind: str = "block") -> None:
        """Record that the run stops where ``condition`` holds (anywhere, for an array)."""
        node = _any(_bool(condition)).index
        self.program.guards.append(Guard(node, self.block, self.stage, kind))


def _const_key(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return ("array", id(value))
    return ("float", float(value).hex())


def _node_of(recording: Recording, value: Any) -> int:
    if isinstance(value, Traced):
        if value.recording is not recording:
            raise TracingError("a traced value of another recording was used")
        return value.index
    return recording.constant(value)


def _recording_of(*values: Any) -> Recording:
    for v in values:
        if isinstance(v, Traced):
            return v.recording
    raise TracingError("no traced value among the arguments")


def _float(value: Traced) -> Traced:
    """A bool traced value as 0.0/1.0 (Python's ``True * x`` is ``1 * x``)."""
    if value.dtype == "f":
        return value
    if value.dtype == "i":
        raise TracingError(
            "an index (from ops.search) was used as a number; it can only index an array"
        )
    rec = value.recording
    return Traced(rec, rec.add("b2f", (value.index,), None, "f", value.shape))


def _bool(value: Any) -> Traced:
    if isinstance(value, Traced) and value.dtype == "b":
        return value
    if isinstance(value, Traced):  # a float used as a condition: non-zero is true
        rec = value.recording
        zero = rec.constant(0.0)
        return Traced(rec, rec.add("ne", (_float(value).index, zero), None, "b", value.shape))
    raise TracingError(f"{value!r} is not a traced condition")


def _any(condition: Traced) -> Traced:
    """A scalar condition: ``condition`` itself, or whether any element of an array holds."""
    if not condition.shape:
        return condition
    rec = condition.recording
    return Traced(rec, rec.add("any", (condition.index,), None, "b"))


def _operand(rec: Recording, value: Any) -> int:
    if isinstance(value, Traced):
        return _float(value).index
    return _node_of(rec, value)


def _shape(rec: Recording, *indices: int) -> tuple[int, ...]:
    """The shape of an element-wise op on these nodes: scalars go with an array of any shape."""
    shapes = {rec.program.nodes[i].shape for i in indices} - {()}
    if len(shapes) > 1:
        raise TracingError(
            f"arrays of shapes {' and '.join(map(str, sorted(shapes)))} cannot be combined "
            "element by element"
        )
    return shapes.pop() if shapes else ()


def _arith(op: str, a: Any, b: Any) -> Traced:
    rec = _recording_of(a, b)
    ia, ib = _operand(rec, a), _operand(rec, b)
    shape = _shape(rec, ia, ib)
    if op in ("div", "mod", "floordiv") and (isinstance(b, Traced) or not np.all(b != 0)):
        # Python raises on a zero divisor where compiled code would give inf or NaN.
        zero = rec.constant(0.0)
        divisor = rec.program.nodes[ib].shape
        zeros = Traced(rec, rec.add("eq", (ib, zero), None, "b", divisor))
        rec.program.guards.append(Guard(_any(zeros).index, rec.block, rec.stage, "divide"))
    return Traced(rec, rec.add(op, (ia, ib), None, "f", shape))


def _compare(op: str, a: Any, b: Any) -> Traced:
    rec = _recording_of(a, b)
    ia, ib = _operand(rec, a), _operand(rec, b)
    return Traced(rec, rec.add(op, (ia, ib), None, "b", _shape(rec, ia, ib)))


def _logic(op: str, a: Any, b: Any) -> Traced:
    rec = _recording_of(a, b)
    ia, ib = (_condition(rec, v) for v in (a, b))
    return Traced(rec, rec.add(op, (ia, ib), None, "b", _shape(rec, ia, ib)))


def _condition(rec: Recording, value: Any) -> int:
    """The node of ``value`` as a bool: a traced condition, or a constant compared with 0."""
    if isinstance(value, Traced):
        return _bool(value).index
    return rec.add("ne", (rec.constant(value), rec.constant(0.0)), None, "b")


class Traced:
    """One recorded float64, bool or index value, a scalar or an array (see the module doc)."""

    __slots__ = ("dtype", "index", "recording", "shape")
    __array_ufunc__ = None  # numpy arrays defer to our reflected operators
    __hash__ = None  # == records a comparison: not usable as a key

    def __init__(self, recording: Recording, index: int) -> None:
        self.recording = recording
        self.index = index
        node = recording.program.nodes[index]
        self.dtype = node.dtype
        self.shape = node.shape

    def __repr__(self) -> str:
        node = self.recording.program.nodes[self.index]
        shape = f" {node.shape}" if node.shape else ""
        return f"<traced {node.op}{shape} #{self.index}>"

    # arithmetic
    def __add__(self, other: Any) -> Traced:
        if isinstance(other, int) and not isinstance(other, bool) and other == 0:
            return _float(self)  # sum() starts at int 0; 0 + x is x
        return _arith("add", self, other)

    def __radd__(self, other: Any) -> Traced:
        if isinstance(other, int) and not isinstance(other, bool) and other == 0:
            return _float(self)
        return _arith("add", other, self)

    def __sub__(self, other: Any) -> Traced:
        return _arith("sub", self, other)

    def __rsub__(self, other: Any) -> Traced:
        return _arith("sub", other, self)

    def __mul__(self, other: Any) -> Traced:
        return _arith("mul", self, other)

    def __rmul__(self, other: Any) -> Traced:
        return _arith("mul", other, self)

    def __truediv__(self, other: Any) -> Traced:
        return _arith("div", self, other)

    def __rtruediv__(self, other: Any) -> Traced:
        return _arith("div", other, self)

    def __mod__(self, other: Any) -> Traced:
        return _arith("mod", self, other)

    def __rmod__(self, other: Any) -> Traced:
        return _arith("mod", other, self)

    def __floordiv__(self, other: Any) -> Traced:
        return _arith("floordiv", self, other)

    def __rfloordiv__(self, other: Any) -> Traced:
        return _arith("floordiv", other, self)

    def __pow__(self, other: Any) -> Traced:
        return _arith("pow", self, other)

    def __rpow__(self, other: Any) -> Traced:
        return _arith("pow", other, self)

    def __neg__(self) -> Traced:
        rec = self.recording
        return Traced(rec, rec.add("neg", (_float(self).index,), None, "f", self.shape))

    def __pos__(self) -> Traced:
        return _float(self)

    def __abs__(self) -> Traced:
        return trace_call("fabs", self)

    # comparisons
    def __lt__(self, other: Any) -> Traced:
        return _compare("lt", self, other)

    def __le__(self, other: Any) -> Traced:
        return _compare("le", self, other)

    def __gt__(self, other: Any) -> Traced:
        return _compare("gt", self, other)

    def __ge__(self, other: Any) -> Traced:
        return _compare("ge", self, other)

    def __eq__(self, other: Any) -> Traced:  # type: ignore[override]
        return _compare("eq", self, other)

    def __ne__(self, other: Any) -> Traced:  # type: ignore[override]
        return _compare("ne", self, other)

    # logic on conditions (as numpy's bool arrays: & | ~)
    def __and__(self, other: Any) -> Traced:
        return _logic("and", self, other)

    def __rand__(self, other: Any) -> Traced:
        return _logic("and", other, self)

    def __or__(self, other: Any) -> Traced:
        return _logic("or", self, other)

    def __ror__(self, other: Any) -> Traced:
        return _logic("or", other, self)

    def __invert__(self) -> Traced:
        rec = self.recording
        return Traced(rec, rec.add("not", (_bool(self).index,), None, "b", self.shape))

    # what cannot be recorded
    def __bool__(self) -> bool:
        raise TracingError(
            "a signal was used in an if or a while (it has no value while the tick is "
            "traced); write the branch with blocks.engine.ops.where"
        )

    def __float__(self) -> float:
        raise TracingError("a signal was converted with float() while the tick is traced")

    def __index__(self) -> int:
        raise TracingError("a signal was used as an index while the tick is traced")

    __int__ = __index__


def trace_call(name: str, *args: Any) -> Traced:
    """Record the :mod:`blocks.engine.ops` function ``name`` applied to ``args``."""
    rec = _recording_of(*args)
    indices = tuple(_operand(rec, a) for a in args)
    return Traced(rec, rec.add("call", indices, name, "f", _shape(rec, *indices)))


def trace_select(condition: Any, if_true: Any, if_false: Any) -> Traced:
    """Record ``where(condition, if_true, if_false)``."""
    rec = _recording_of(condition, if_true, if_false)
    both_bool = all(isinstance(v, Traced) and v.dtype == "b" for v in (if_true, if_false))
    cond = _condition(rec, condition)
    if both_bool:
        args = (cond, if_true.index, if_false.index)
        return Traced(rec, rec.add("select", args, None, "b", _shape(rec, *args)))
    args = (cond, _operand(rec, if_true), _operand(rec, if_false))
    return Traced(rec, rec.add("select", args, None, "f", _shape(rec, *args)))


def trace_guard(condition: Traced) -> None:
    """Record a block's fault condition (see :func:`blocks.engine.ops.any_true`)."""
    condition.recording.guard(condition)


# -- the ops only arrays have (see :data:`blocks.engine.trace.ir.ARRAY_OPS`) ------------------


def _array_node(rec: Recording, value: Any) -> int:
    """The node of an array argument: a traced array, or a numpy array (a shared constant)."""
    if isinstance(value, Traced):
        if value.recording is not rec:
            raise TracingError("a traced value of another recording was used")
        return value.index
    if isinstance(value, np.ndarray) and value.ndim >= 1:
        return rec.array_constant(value)
    raise TracingError(f"{value!r} is not an array")


def trace_item(a: Traced, index: int) -> Traced:
    """Element ``index`` (flat, row-major) of the array ``a``, a scalar."""
    rec = a.recording
    return Traced(rec, rec.add("item", (a.index,), int(index), a.dtype))


def trace_view(a: Traced, offset: int, stride: int, shape: tuple[int, ...]) -> Traced:
    """The elements a[offset + stride·e], e = 0 .. size − 1, as an array of ``shape``."""
    rec = a.recording
    if offset == 0 and stride == 1 and shape == a.shape:
        return a
    return Traced(rec, rec.add("view", (a.index,), (int(offset), int(stride)), a.dtype, shape))


def trace_concat(parts: list[Any]) -> Traced:
    """The elements of ``parts`` end to end: traced scalars and arrays, and scalar constants
    (a float, or one value per member)."""
    rec = _recording_of(*parts)
    indices = tuple(_operand(rec, p) for p in parts)
    size = sum(rec.program.nodes[i].size for i in indices)
    return Traced(rec, rec.add("concat", indices, None, "f", (size,)))


def trace_transpose(a: Traced) -> Traced:
    """The transpose of the matrix ``a``."""
    rec = a.recording
    rows, cols = a.shape
    return Traced(rec, rec.add("transpose", (a.index,), None, a.dtype, (cols, rows)))


def matmul_shape(a: tuple[int, ...], b: tuple[int, ...]) -> tuple[int, ...]:
    """The shape of a @ b (numpy's rules for vectors and matrices); ValueError if they differ."""
    if not a or not b or len(a) > 2 or len(b) > 2:
        raise ValueError(f"@ multiplies vectors and matrices, not shapes {a} and {b}")
    inner_a = a[-1]
    inner_b = b[0]
    if inner_a != inner_b:
        raise ValueError(f"shapes {a} and {b} do not match for @ ({inner_a} ≠ {inner_b})")
    return a[:-1] + b[1:]


def trace_matmul(a: Any, b: Any) -> Traced:
    """a @ b: each entry summed left to right over the inner index."""
    rec = _recording_of(a, b)
    ia, ib = _array_node(rec, a), _array_node(rec, b)
    ia, ib = (_float(Traced(rec, i)).index for i in (ia, ib))
    nodes = rec.program.nodes
    try:
        shape = matmul_shape(nodes[ia].shape, nodes[ib].shape)
    except ValueError as exc:
        raise TracingError(str(exc)) from None
    return Traced(rec, rec.add("matmul", (ia, ib), None, "f", shape))


def trace_sum(a: Any, start: Any = None) -> Traced:
    """start + a[0] + a[1] + ... (a[0] + a[1] + ... without a start), left to right."""
    rec = _recording_of(a, start)
    ia = _float(Traced(rec, _array_node(rec, a))).index
    args = (ia,) if start is None else (_operand(rec, start), ia)
    return Traced(rec, rec.add("sum", args, None, "f"))


def trace_search(breakpoints: Any, x: Any) -> Traced:
    """The segment of x among increasing ``breakpoints`` (see ``search`` in ir.ARRAY_OPS)."""
    rec = _recording_of(breakpoints, x)
    ib = _array_node(rec, breakpoints)
    if len(rec.program.nodes[ib].shape) != 1:
        raise TracingError("ops.search takes a vector of breakpoints")
    ix = _operand(rec, x)
    if rec.program.nodes[ix].shape:
        raise TracingError("ops.search looks up one scalar at a time")
    return Traced(rec, rec.add("search", (ib, ix), None, "i"))


def trace_take(a: Any, indices: tuple[Any, ...], offsets: tuple[int, ...]) -> Traced:
    """a[i + offsets[0](, j + offsets[1])] for index values i (, j)."""
    rec = _recording_of(a, *indices)
    ia = _array_node(rec, a)
    node = rec.program.nodes[ia]
    if len(indices) != len(node.shape) or len(offsets) != len(indices):
        raise TracingError(f"ops.take needs one index per axis of shape {node.shape}")
    ids = []
    for i in indices:
        if not (isinstance(i, Traced) and i.dtype == "i"):
            raise TracingError("ops.take indexes with the index values of ops.search")
        ids.append(i.index)
    attr = tuple(int(o) for o in offsets)
    return Traced(rec, rec.add("take", (ia, *ids), attr, node.dtype))


def trace_any(condition: Traced) -> Traced:
    """Whether any element of a traced condition holds (a scalar condition)."""
    return _any(_bool(condition))

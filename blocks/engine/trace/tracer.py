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

    def add(self, op: str, args: tuple[int, ...], attr: Any, dtype: str) -> int:
        """The index of the node ``op(args)``, recorded now unless it was already."""
        if op == "const" and not self.merge_constants:
            key: tuple = (op, len(self.program.nodes))
        else:
            key = (op, args, _const_key(attr) if op == "const" else attr)
        index = self._seen.get(key)
        if index is None:
            program = self.program
            index = len(program.nodes)
            program.nodes.append(Node(op, args, attr, dtype))
            program.block_of.append(self.block)
            program.stage_of.append(self.stage)
            self._seen[key] = index
        return index

    def leaf(self, op: str, attr: Any, dtype: str = "f") -> Traced:
        """A traced leaf value: ``time``, ``state`` (block, i), ``held`` (slot component), ..."""
        return Traced(self, self.add(op, (), attr, dtype))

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

    def guard(self, condition: Traced, kind: str = "block") -> None:
        """Record that the run stops where ``condition`` holds."""
        self.program.guards.append(Guard(_bool(condition).index, self.block, self.stage, kind))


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
    rec = value.recording
    return Traced(rec, rec.add("b2f", (value.index,), None, "f"))


def _bool(value: Any) -> Traced:
    if isinstance(value, Traced) and value.dtype == "b":
        return value
    if isinstance(value, Traced):  # a float used as a condition: non-zero is true
        rec = value.recording
        zero = rec.constant(0.0)
        return Traced(rec, rec.add("ne", (value.index, zero), None, "b"))
    raise TracingError(f"{value!r} is not a traced condition")


def _operand(rec: Recording, value: Any) -> int:
    if isinstance(value, Traced):
        return _float(value).index
    return _node_of(rec, value)


def _arith(op: str, a: Any, b: Any) -> Traced:
    rec = _recording_of(a, b)
    ia, ib = _operand(rec, a), _operand(rec, b)
    if op in ("div", "mod", "floordiv") and (isinstance(b, Traced) or not np.all(b != 0)):
        # Python raises on a zero divisor where compiled code would give inf or NaN.
        zero = rec.constant(0.0)
        rec.program.guards.append(
            Guard(rec.add("eq", (ib, zero), None, "b"), rec.block, rec.stage, "divide")
        )
    return Traced(rec, rec.add(op, (ia, ib), None, "f"))


def _compare(op: str, a: Any, b: Any) -> Traced:
    rec = _recording_of(a, b)
    return Traced(rec, rec.add(op, (_operand(rec, a), _operand(rec, b)), None, "b"))


def _logic(op: str, a: Any, b: Any) -> Traced:
    rec = _recording_of(a, b)
    ia, ib = (_condition(rec, v) for v in (a, b))
    return Traced(rec, rec.add(op, (ia, ib), None, "b"))


def _condition(rec: Recording, value: Any) -> int:
    """The node of ``value`` as a bool: a traced condition, or a constant compared with 0."""
    if isinstance(value, Traced):
        return _bool(value).index
    return rec.add("ne", (rec.constant(value), rec.constant(0.0)), None, "b")


class Traced:
    """One recorded float64 or bool component (see the module doc)."""

    __slots__ = ("dtype", "index", "recording")
    __array_ufunc__ = None  # numpy arrays defer to our reflected operators
    __hash__ = None  # == records a comparison: not usable as a key

    def __init__(self, recording: Recording, index: int) -> None:
        self.recording = recording
        self.index = index
        self.dtype = recording.program.nodes[index].dtype

    def __repr__(self) -> str:
        node = self.recording.program.nodes[self.index]
        return f"<traced {node.op} #{self.index}>"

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
        return Traced(rec, rec.add("neg", (_float(self).index,), None, "f"))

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
        return Traced(rec, rec.add("not", (_bool(self).index,), None, "b"))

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
    return Traced(rec, rec.add("call", tuple(_operand(rec, a) for a in args), name, "f"))


def trace_select(condition: Traced, if_true: Any, if_false: Any) -> Traced:
    """Record ``where(condition, if_true, if_false)``."""
    rec = condition.recording
    both_bool = all(isinstance(v, Traced) and v.dtype == "b" for v in (if_true, if_false))
    if both_bool:
        args = (_bool(condition).index, if_true.index, if_false.index)
        return Traced(rec, rec.add("select", args, None, "b"))
    args = (_bool(condition).index, _operand(rec, if_true), _operand(rec, if_false))
    return Traced(rec, rec.add("select", args, None, "f"))


def trace_guard(condition: Traced) -> None:
    """Record a block's fault condition (see :func:`blocks.engine.ops.any_true`)."""
    condition.recording.guard(condition)

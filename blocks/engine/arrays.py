"""Vectors and matrices of a block's math: :class:`Array`, and the functions that take them.

A block that computes with a matrix, a table or a long state writes it with an
:class:`Array` (``ops.array(state)``, ``ops.array(self.A)``) and these
functions, as it writes scalars with arithmetic and :mod:`blocks.engine.ops`:

    x = ops.array(state)
    z = ops.concat(x, *inputs)
    return self.AB @ z                      # x[k+1] = [A B] [x; u]

The same code runs in every kind of run, and computes the same bits:

* in a run (single or members) an array is its elements, a tuple of
  components (floats, or one numpy array per element in a members run), and
  every operation is the scalar code it stands for, element by element: an
  element-wise op applies the scalar op to each element, ``a @ b`` sums each
  entry's products left to right from the first (``a0*b0 + a1*b1 + ...``),
  :func:`total` likewise; nothing is fused or reassociated;
* while the tick is traced, a small array (at most :data:`SMALL` elements) is
  its elements too, each a traced scalar, so a 2×2 filter traces to the
  arithmetic one would unroll by hand; a larger one (a delay line, a table of
  100,000 breakpoints, a long window) is one node of the program
  (:mod:`blocks.engine.trace.ir`), which the generators emit as a loop, so the
  generated code does not grow with the data.

An array is a sequence of its elements (a matrix, of its rows), so a block may
return one as a port value or as its state. Arrays combine element by element
with scalars and with arrays of their shape; ``@`` is the matrix product of
vectors and matrices (numpy's rules). :func:`search` and :func:`take` look an
input up in a sorted table (one binary search, not a chain of comparisons).
"""

from __future__ import annotations

import bisect
import math
import operator
import sys
from collections.abc import Callable, Sequence
from functools import reduce
from typing import Any

import numpy as np

from blocks.engine.members import Members
from blocks.engine.trace.ir import row_major_strides as _strides
from blocks.engine.trace.tracer import (
    Traced,
    TracingError,
    matmul_shape,
    trace_any,
    trace_concat,
    trace_item,
    trace_matmul,
    trace_search,
    trace_select,
    trace_sum,
    trace_take,
    trace_transpose,
    trace_view,
)

#: The most elements of an array that is traced element by element (a scalar node each);
#: a larger one is one node. Small arrays then compile to the arithmetic one would unroll
#: by hand (no loop, no allocation), and the generated code stays bounded: at most this
#: many nodes for an element-wise op, and this many multiply-adds per entry of a product.
SMALL = 64


class Array:
    """A vector or matrix: its shape, and its elements (row-major) or one traced node.

    Build one with :func:`array`. ``shape`` is ``(n,)`` or ``(rows, cols)``.
    """

    __slots__ = ("_cache", "_constant", "_elements", "_node", "_per_member", "_traced", "shape")
    __array_ufunc__ = None  # numpy arrays defer to our reflected operators
    __hash__ = None  # == compares element by element

    def __init__(
        self,
        shape: tuple[int, ...],
        elements: tuple | None = None,
        node: Traced | None = None,
        constant: np.ndarray | None = None,
        per_member: bool = False,
        traced: bool | None = None,
    ) -> None:
        self.shape = tuple(int(n) for n in shape)
        #: Whether an element is traced (None: not looked at yet; see :attr:`traced`).
        self._traced = True if node is not None else (False if constant is not None else traced)
        self._elements = elements
        self._node = node
        self._constant = constant
        self._per_member = per_member
        self._cache: np.ndarray | None = None  # the elements as numbers (see _numbers)

    # -- what it is ---------------------------------------------------------------------------

    @property
    def size(self) -> int:
        """The number of elements."""
        return math.prod(self.shape)

    @property
    def ndim(self) -> int:
        """1 for a vector, 2 for a matrix."""
        return len(self.shape)

    @property
    def traced(self) -> bool:
        """Whether the array is traced: one node, or elements of which one is traced."""
        if self._traced is None:
            self._traced = Traced in map(type, self._elements)
        return self._traced

    @property
    def is_node(self) -> bool:
        """Whether the array is one traced node (a large array while the tick is traced)."""
        return self._node is not None

    @property
    def node(self) -> Traced:
        """The traced node of the array (see :attr:`is_node`)."""
        if self._node is None:
            raise TracingError("this array is not one traced node")
        return self._node

    @property
    def elements(self) -> tuple:
        """The elements, row-major: floats, members arrays or traced scalars."""
        if self._elements is None:
            if self._node is not None:
                self._elements = tuple(trace_item(self._node, e) for e in range(self.size))
            elif self._per_member:
                flat = self._constant.reshape(self._constant.shape[0], -1)
                self._elements = tuple(np.ascontiguousarray(flat[:, e]) for e in range(self.size))
            else:
                self._elements = tuple(self._constant.reshape(-1).tolist())
        return self._elements

    def __repr__(self) -> str:
        if self._node is not None:
            return f"Array({self.shape}, {self._node!r})"
        if self._constant is not None and not self._per_member:
            return f"Array({self._constant.tolist()!r})"
        return f"Array({self.shape}, {self.elements!r})"

    # -- a sequence of elements (of rows, for a matrix) ---------------------------------------

    def __len__(self) -> int:
        return self.shape[0]

    def __iter__(self):
        if self.ndim == 1:
            return iter(self.elements)
        return (self[i] for i in range(self.shape[0]))

    def __getitem__(self, key: Any) -> Any:
        if not isinstance(key, tuple):
            key = (key,)
        if len(key) > self.ndim:
            raise IndexError(f"{len(key)} indices for an array of shape {self.shape}")
        key = key + (slice(None),) * (self.ndim - len(key))
        offset, strides, shape = 0, _strides(self.shape), []
        kept = []
        for k, n, stride in zip(key, self.shape, strides, strict=True):
            if isinstance(k, slice):
                start, stop, step = k.indices(n)
                count = len(range(start, stop, step))
                offset += start * stride
                shape.append(count)
                kept.append(step * stride)
            else:
                i = operator.index(k)
                if not -n <= i < n:
                    raise IndexError(f"index {i} is outside an axis of {n}")
                offset += (i % n) * stride
        if not shape:
            return self._item(offset)
        return self._view(offset, kept, tuple(shape))

    def _item(self, offset: int) -> Any:
        if self._elements is None and self._node is not None:
            return trace_item(self._node, offset)
        return self.elements[offset]

    def _view(self, offset: int, strides: list[int], shape: tuple[int, ...]) -> Array:
        """The elements at offset + Σ index·stride, as an array of ``shape``."""
        flat = _affine(strides, shape)
        if self._node is not None:
            if flat is None:
                return _gather(self, offset, strides, shape)
            return Array(shape, node=_view_node(self._node, offset, flat, shape))
        elements = self.elements
        if flat is not None:  # a slice of the flat elements (C speed, however long)
            count = math.prod(shape)
            stop = offset + flat * count
            part = elements[offset : stop if stop >= 0 else None : flat]
            return Array(shape, part, traced=self._traced and None)
        index = _indices(offset, strides, shape)
        return Array(shape, tuple(elements[i] for i in index), traced=self._traced and None)

    def reshape(self, *shape: Any) -> Array:
        """The same elements (row-major) in another shape."""
        if len(shape) == 1 and isinstance(shape[0], (tuple, list)):
            shape = tuple(shape[0])
        shape = tuple(int(n) for n in shape)
        if math.prod(shape) != self.size or not 1 <= len(shape) <= 2:
            raise ValueError(f"cannot reshape an array of shape {self.shape} into {shape}")
        if self._node is not None:
            return Array(shape, node=_view_node(self._node, 0, 1, shape))
        if self._constant is not None:
            lead = self._constant.shape[:1] if self._per_member else ()
            return Array(shape, constant=self._constant.reshape(lead + shape),
                         per_member=self._per_member)  # fmt: skip
        return Array(shape, self.elements, traced=self._traced)

    @property
    def T(self) -> Array:
        """The transpose of a matrix (a vector is its own)."""
        if self.ndim == 1:
            return self
        rows, cols = self.shape
        if self._node is not None:
            return Array((cols, rows), node=trace_transpose(self._node))
        e = self.elements
        flipped = tuple(e[i * cols + j] for j in range(cols) for i in range(rows))
        return Array((cols, rows), flipped, traced=self._traced)

    def __array__(self, dtype: Any = None, copy: Any = None) -> np.ndarray:
        if self._node is not None or any(isinstance(e, Traced) for e in self.elements):
            raise TracingError("an array was converted with numpy while the tick is traced")
        if self._constant is not None and not self._per_member:
            return np.asarray(self._constant, dtype=dtype)
        return np.asarray(self.elements, dtype=dtype).reshape(self.shape + _member_axis(self))

    def __bool__(self) -> bool:
        raise TypeError("an array has no truth value (compare its elements, or use ops.where)")

    # -- arithmetic, element by element -------------------------------------------------------

    def __add__(self, other: Any) -> Array:
        return elementwise(operator.add, self, other)

    def __radd__(self, other: Any) -> Array:
        return elementwise(operator.add, other, self)

    def __sub__(self, other: Any) -> Array:
        return elementwise(operator.sub, self, other)

    def __rsub__(self, other: Any) -> Array:
        return elementwise(operator.sub, other, self)

    def __mul__(self, other: Any) -> Array:
        return elementwise(operator.mul, self, other)

    def __rmul__(self, other: Any) -> Array:
        return elementwise(operator.mul, other, self)

    def __truediv__(self, other: Any) -> Array:
        return elementwise(operator.truediv, self, other)

    def __rtruediv__(self, other: Any) -> Array:
        return elementwise(operator.truediv, other, self)

    def __mod__(self, other: Any) -> Array:
        return elementwise(operator.mod, self, other)

    def __rmod__(self, other: Any) -> Array:
        return elementwise(operator.mod, other, self)

    def __floordiv__(self, other: Any) -> Array:
        return elementwise(operator.floordiv, self, other)

    def __rfloordiv__(self, other: Any) -> Array:
        return elementwise(operator.floordiv, other, self)

    def __pow__(self, other: Any) -> Array:
        return elementwise(operator.pow, self, other)

    def __rpow__(self, other: Any) -> Array:
        return elementwise(operator.pow, other, self)

    def __neg__(self) -> Array:
        return elementwise(operator.neg, self)

    def __pos__(self) -> Array:
        return self

    def __abs__(self) -> Array:
        from blocks.engine import ops

        return elementwise(ops.fabs, self)

    def __lt__(self, other: Any) -> Array:
        return elementwise(operator.lt, self, other)

    def __le__(self, other: Any) -> Array:
        return elementwise(operator.le, self, other)

    def __gt__(self, other: Any) -> Array:
        return elementwise(operator.gt, self, other)

    def __ge__(self, other: Any) -> Array:
        return elementwise(operator.ge, self, other)

    def __eq__(self, other: Any) -> Array:  # type: ignore[override]
        return elementwise(operator.eq, self, other)

    def __ne__(self, other: Any) -> Array:  # type: ignore[override]
        return elementwise(operator.ne, self, other)

    def __and__(self, other: Any) -> Array:
        return elementwise(operator.and_, self, other)

    def __rand__(self, other: Any) -> Array:
        return elementwise(operator.and_, other, self)

    def __or__(self, other: Any) -> Array:
        return elementwise(operator.or_, self, other)

    def __ror__(self, other: Any) -> Array:
        return elementwise(operator.or_, other, self)

    def __invert__(self) -> Array:
        return elementwise(_invert, self)

    def __matmul__(self, other: Any) -> Any:
        return matmul(self, other)

    def __rmatmul__(self, other: Any) -> Any:
        return matmul(other, self)


# -- making arrays ----------------------------------------------------------------------------


def array(value: Any, shape: Sequence[int] | None = None, members: bool = False) -> Array:
    """``value`` as an :class:`Array`, of ``shape`` if given (the elements row-major).

    ``value`` is an Array, a sequence of components (a port's or a state's: floats,
    members arrays or traced scalars), a numpy array or nested lists of numbers (a
    constant), or ``Members`` of such constants (one per member). With ``members``, a
    numpy array's leading axis is the members' (one constant array per member).
    """
    if members:
        data = np.ascontiguousarray(np.asarray(value, dtype=float))
        result = Array(data.shape[1:], constant=data, per_member=True)
    elif isinstance(value, Array):
        result = value
    elif isinstance(value, Members):
        data = np.asarray(value.array(), dtype=float)
        if data.ndim < 2:
            raise ValueError("Members of arrays are needed for an array with one per member")
        result = Array(data.shape[1:], constant=np.ascontiguousarray(data), per_member=True)
    elif isinstance(value, np.ndarray) or (
        isinstance(value, (list, tuple)) and value and isinstance(value[0], (list, tuple))
    ):
        data = np.ascontiguousarray(np.asarray(value, dtype=float))
        if data.ndim not in (1, 2) or data.size == 0:
            raise ValueError(f"an array is a vector or a matrix, got shape {data.shape}")
        result = Array(data.shape, constant=data)
    else:
        elements = tuple(value)
        if not elements:
            raise ValueError("an array has at least one element")
        result = Array((len(elements),), elements)
    if shape is not None:
        result = result.reshape(tuple(shape))
    return result


def concat(*parts: Any) -> Array:
    """A vector of the elements of ``parts`` end to end: scalars, arrays, sequences."""
    items: list[Any] = []
    for p in parts:
        if isinstance(p, Array):
            items.append(p)
        elif isinstance(p, (tuple, list)):
            items.extend(p)
        else:
            items.append(p)
    size = sum(p.size if isinstance(p, Array) else 1 for p in items)
    traced = _traced_any(items)
    if not (traced and _as_node(items, size)):
        out: list[Any] = []
        for p in items:
            out.extend(p.elements if isinstance(p, Array) else (p,))
        return Array((size,), tuple(out), traced=traced)
    rec_of = _recording(*items)
    parts_traced = [_node_of(p, rec_of) if isinstance(p, Array) else p for p in items]
    return Array((size,), node=trace_concat(parts_traced))


def shift(buffer: Any, newest: Any) -> Array:
    """A shift register: the components ``newest`` in front, as many of the oldest out.

    For w newest components and a buffer of n: (newest_0, ..., newest_{w−1}, buffer_0, ...,
    buffer_{n−w−1}), a vector of n (newest first: buffer_i is i hits old).
    """
    buf = array(buffer)
    width = len(newest)
    if not 0 < width < len(buf):
        raise ValueError(f"ops.shift moves {width} components into a buffer of {len(buf)}")
    return concat(newest, buf[: len(buf) - width])


# -- element-wise -----------------------------------------------------------------------------


def elementwise(fn: Callable[..., Any], *operands: Any) -> Array:
    """``fn`` applied element by element: to arrays of one shape and scalars (which repeat)."""
    shapes = {o.shape for o in operands if isinstance(o, Array)}
    if len(shapes) != 1:
        raise ValueError(
            f"arrays of shapes {' and '.join(map(str, sorted(shapes)))} do not combine "
            "element by element"
        )
    shape = shapes.pop()
    size = math.prod(shape)
    traced = _traced_any(operands)
    if traced and _as_node(operands, size):
        rec = _recording(*operands)
        traced = [_node_of(o, rec) if isinstance(o, Array) else o for o in operands]
        return Array(shape, node=_node_result(fn(*traced), shape))
    columns = [o.elements if isinstance(o, Array) else (o,) * size for o in operands]
    return Array(shape, tuple(fn(*row) for row in zip(*columns, strict=True)), traced=traced)


def _node_result(value: Any, shape: tuple[int, ...]) -> Traced:
    if not isinstance(value, Traced) or value.shape != shape:
        raise TracingError("an element-wise function did not give an array of its shape")
    return value


def _invert(x: Any) -> Any:
    """``~x`` of a condition: numpy's for members, ``not`` for a Python bool."""
    if isinstance(x, (bool, np.bool_)):
        return not x
    return ~x


def where(condition: Array | Any, if_true: Any, if_false: Any) -> Array:
    """``if_true`` where ``condition`` holds, else ``if_false``, element by element."""
    from blocks.engine import ops

    operands = (condition, if_true, if_false)
    if _as_node(operands, _size_of(*operands)):
        return elementwise(trace_select, *operands)
    return elementwise(ops.where, *operands)


def any_of(condition: Array) -> Any:
    """Whether any element holds: a traced scalar condition, a bool, or per member."""
    if condition.is_node:
        return trace_any(condition.node)
    return reduce(operator.or_, condition.elements)


# -- products and sums ------------------------------------------------------------------------


def matmul(a: Any, b: Any) -> Any:
    """a @ b of vectors and matrices (numpy's shape rules); each entry summed left to right.

    Entry (i, j) is a[i, 0]·b[0, j] + a[i, 1]·b[1, j] + ..., in that order, as the scalar
    code would sum it. A vector times a vector is a scalar.
    """
    a, b = array(a), array(b)
    shape = matmul_shape(a.shape, b.shape)
    size = math.prod(shape) if shape else 1
    inner = a.shape[-1]
    if _as_node((a, b), max(a.size, b.size, size)):
        rec = _recording(a, b)
        node = trace_matmul(_node_of(a, rec), _node_of(b, rec))
        return Array(shape, node=node) if shape else node
    ea, eb = a.elements, b.elements
    rows = a.shape[0] if a.ndim == 2 else 1
    cols = b.shape[1] if b.ndim == 2 else 1
    out = []
    for i in range(rows):
        for j in range(cols):
            total = ea[i * inner] * eb[j]
            for k in range(1, inner):
                total = total + ea[i * inner + k] * eb[k * cols + j]
            out.append(total)
    return Array(shape, tuple(out), traced=a.traced or b.traced) if shape else out[0]


def dot(a: Any, b: Any) -> Any:
    """a · b of two vectors: a[0]·b[0] + a[1]·b[1] + ..., left to right."""
    return matmul(a, b)


def total(a: Any, start: Any = None) -> Any:
    """start + a[0] + a[1] + ..., left to right (a[0] + a[1] + ... without a start).

    Not numpy's or Python 3.12's ``sum`` (pairwise or compensated): the plain running sum
    the scalar code ``s = s + x`` gives, in every engine.
    """
    a = array(a)
    if _as_node((a, start), a.size):
        rec = _recording(a, start)
        return trace_sum(_node_of(a, rec), start)
    elements = a.elements
    if start is not None:
        return _running_sum(start, elements)
    return _running_sum(elements[0], elements[1:])


def _running_sum(start: Any, elements: Sequence[Any]) -> Any:
    if type(start) is float and sys.version_info < (3, 12):
        # CPython before 3.12 adds floats in order, in C (3.12 compensates: not the same bits).
        return sum(elements, start)
    return reduce(operator.add, elements, start)


# -- sorted tables ----------------------------------------------------------------------------


def search(breakpoints: Any, x: Any) -> Any:
    """The segment of x among increasing ``breakpoints`` b_0 < ... < b_{n−1}: an index.

    The first j in 1 .. n−1 with x < b_j, less one: i with b_i ≤ x < b_{i+1}, 0 below
    b_1, and n − 1 at or above b_{n−1} (and for NaN) — the segment a chain of
    ``x < b_{i+1}`` comparisons from the top down would pick. One binary search. The
    index serves :func:`take` only (it is no number to compute with).
    """
    b = array(breakpoints)
    if b.ndim != 1 or b.size < 1:
        raise ValueError("ops.search takes a vector of breakpoints")
    if isinstance(x, Traced) or b.is_node or _has_traced(b):
        rec = _recording(b, x)
        return trace_search(_node_of(b, rec), x)
    n = b.size
    table = _numbers(b)
    if table.ndim == 1 and not isinstance(x, np.ndarray):
        if b._elements is None:  # a constant: numpy's search (it finds the same index)
            return int(np.searchsorted(table[1:], x, side="right"))
        return bisect.bisect_right(b.elements, x, 1, n) - 1
    if table.ndim == 1:  # one x per member, one table
        return np.searchsorted(table[1:], x, side="right").astype(np.int64)
    xs = np.broadcast_to(np.asarray(x, dtype=float), (table.shape[0],))
    return np.array(
        [np.searchsorted(row[1:], xs[m], side="right") for m, row in enumerate(table)],
        dtype=np.int64,
    )


def _numbers(a: Array) -> np.ndarray:
    """The elements of a run's array as numbers: (size,), or (members, size) per member."""
    if a._constant is not None:
        return a._constant.reshape(a._constant.shape[0], -1) if a._per_member else a._constant
    if a._cache is None:
        elements = a.elements
        if any(isinstance(e, np.ndarray) for e in elements):
            members = _member_axis(a)[0]
            a._cache = np.stack(
                [np.broadcast_to(np.asarray(e, dtype=float), (members,)) for e in elements], axis=1
            )
        else:
            a._cache = np.asarray(elements, dtype=float)
    return a._cache


def take(a: Any, *indices: Any, offset: Sequence[int] | None = None) -> Any:
    """a[i + offset[0]] of a vector, a[i + offset[0], j + offset[1]] of a matrix.

    The indices are those of :func:`search`; ``offset`` (default zeros) shifts them by
    whole numbers (the next breakpoint is ``take(b, i, offset=(1,))``).
    """
    a = array(a)
    offsets = tuple(offset) if offset is not None else (0,) * len(indices)
    if len(indices) != a.ndim or len(offsets) != a.ndim:
        raise ValueError(f"ops.take needs one index per axis of shape {a.shape}")
    if any(isinstance(i, Traced) for i in indices) or a.is_node:
        rec = _recording(a, *indices)
        return trace_take(_node_of(a, rec), tuple(indices), offsets)
    strides = _strides(a.shape)
    flat = sum((np.asarray(i) + o) * s for i, o, s in zip(indices, offsets, strides, strict=True))
    if np.ndim(flat) == 0:  # one index for all
        if not 0 <= int(flat) < a.size:
            raise IndexError(f"ops.take: index {int(flat)} is outside an array of {a.size}")
        if a._elements is None and a._constant is not None:
            if a._per_member:
                return np.ascontiguousarray(a._constant.reshape(a._constant.shape[0], -1)[:, flat])
            return float(a._constant.reshape(-1)[int(flat)])
        return a.elements[int(flat)]
    if a._constant is not None and not a._per_member:  # one index per member
        return a._constant.reshape(-1)[flat]
    if a._constant is not None:  # one index and one table per member
        rows = a._constant.reshape(a._constant.shape[0], -1)
        return rows[np.arange(rows.shape[0]), flat]
    elements = a.elements
    return np.array([np.broadcast_to(elements[f], flat.shape)[m] for m, f in enumerate(flat)])


# -- helpers ----------------------------------------------------------------------------------


def _affine(strides: list[int], shape: tuple[int, ...]) -> int | None:
    """The one stride of the flat order of a view, or None when it is not affine."""
    axes = [(s, n) for s, n in zip(strides, shape, strict=True) if n > 1]
    if not axes:
        return 1
    flat = axes[-1][0]
    expected = flat
    for s, n in reversed(axes):
        if s != expected:
            return None
        expected = s * n
    return flat


def _indices(offset: int, strides: list[int], shape: tuple[int, ...]) -> list[int]:
    index = [offset]
    for s, n in zip(strides, shape, strict=True):
        index = [i + s * k for i in index for k in range(n)]
    return index


def _view_node(node: Traced, offset: int, stride: int, shape: tuple[int, ...]) -> Traced:
    """A view of a traced array, composed with the view the node already is (if it is one)."""
    base = node.recording.program.nodes[node.index]
    if base.op == "view":
        inner_offset, inner_stride = base.attr
        parent = Traced(node.recording, base.args[0])
        return trace_view(parent, inner_offset + inner_stride * offset, inner_stride * stride,
                          shape)  # fmt: skip
    return trace_view(node, offset, stride, shape)


def _gather(a: Array, offset: int, strides: list[int], shape: tuple[int, ...]) -> Array:
    """A view that is not affine in the flat order (a sub-matrix): rows of views, joined."""
    rows = [a._view(offset + r * strides[0], [strides[1]], (shape[1],)) for r in range(shape[0])]
    return concat(*rows).reshape(shape)


def _member_axis(a: Array) -> tuple[int, ...]:
    sizes = {np.size(e) for e in a.elements if isinstance(e, np.ndarray)}
    return (sizes.pop(),) if sizes else ()


def _size_of(*operands: Any) -> int:
    return max((o.size for o in operands if isinstance(o, Array)), default=1)


def _has_traced(a: Array) -> bool:
    return a.traced


def _traced_any(values: Sequence[Any]) -> bool:
    for v in values:
        if isinstance(v, Traced):
            return True
        if isinstance(v, Array) and v.traced:
            return True
    return False


def _as_node(operands: Sequence[Any], size: int) -> bool:
    """Whether an op on ``operands`` is recorded as one array node (not element by element):
    while traced, when an operand is a node already or an array is larger than SMALL."""
    if not _traced_any(operands):
        return False
    if any(isinstance(o, Array) and o.is_node for o in operands):
        return True
    return size > SMALL or any(isinstance(o, Array) and o.size > SMALL for o in operands)


def _recording(*values: Any) -> Any:
    for v in values:
        if isinstance(v, Traced):
            return v.recording
        if isinstance(v, Array):
            if v._node is not None:
                return v._node.recording
            for e in v._elements or ():
                if isinstance(e, Traced):
                    return e.recording
    raise TracingError("no traced value among the arguments")


def _node_of(a: Array, rec: Any) -> Traced:
    """The array as one traced node of ``rec``: its node, a constant, or its elements joined."""
    if a._node is not None:
        if a._node.recording is not rec:
            raise TracingError("a traced value of another recording was used")
        return a._node
    if a._constant is not None:
        return Traced(rec, rec.array_constant(a._constant, a._per_member))
    elements = a.elements
    if not any(isinstance(e, Traced) for e in elements):
        if any(isinstance(e, np.ndarray) for e in elements):
            members = _member_axis(a)[0]
            data = np.stack([np.broadcast_to(np.asarray(e, dtype=float), (members,))
                             for e in elements], axis=1)  # fmt: skip
            return Traced(rec, rec.array_constant(data.reshape((members, *a.shape)), True))
        return Traced(rec, rec.array_constant(np.asarray(elements, float).reshape(a.shape)))
    joined = trace_concat(list(elements))
    return joined if a.ndim == 1 else trace_view(joined, 0, 1, a.shape)

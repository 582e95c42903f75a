"""A layered (Sugiyama) layout of a diagram's blocks, in pure Python.

The drawing of ``blocks show --svg`` puts blocks in columns that follow the signal
flow. This module decides which column (layer) each block is in, the order of
the blocks down each column, and their vertical positions; :mod:`routing` then
draws the wires between them.

Why pure Python rather than graphviz's ``dot``: the drawing must work wherever
``blocks`` is installed (CI machines, a Jupyter kernel, a fresh clone), and the
``dot`` program is a system package that is often missing (it is not on the
machine this was written on); the ``graphviz`` Python package is only a wrapper
that runs ``dot``. The diagrams are small (tens of blocks) and the three classic
Sugiyama steps are short, so writing them here costs less than a dependency that
may be absent, and keeps the drawing the same on every machine.

The steps:

1. **Layers.** Wires that go forward in the execution order are the signal flow;
   the others (feedback through a state) are *reversed* for layering, so a
   feedback wire's source lies in a later layer than its target and the loop
   stays short. Every edge then goes forward in the execution order, which is a
   topological order, and longest-path layering is one pass over it.
2. **Dummies.** A forward wire spanning several layers gets a dummy node in each
   layer it crosses: a slot kept free of boxes that the wire runs through.
3. **Crossing reduction.** Barycentre sweeps, down and up, a fixed number of
   times, each followed by swaps of neighbours that lower the crossings (the
   "transpose" step of Gansner et al.); the order with the fewest crossings
   between adjacent layers is kept.
4. **Vertical positions.** Down each layer in order, a node is placed where the
   ports feeding it are (so wires run straight when they can), but never above
   the node before it.

Everything is linear or ``n log n`` in the number of blocks and wires, so the
drawing of a diagram with thousands of blocks stays fast.
"""

from __future__ import annotations

import itertools
from bisect import bisect_right
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

BOX_GAP = 30.0  # vertical space between two boxes in a layer
DUMMY_H = 12.0  # the height of the slot a wire running through a layer keeps free
SWEEPS = 6  # barycentre sweeps (each one down and one up)
TRANSPOSE_LIMIT = 40  # layers with more nodes skip the neighbour swaps

Node = str | tuple[int, int]  # a block, or a dummy: (edge index, layer)
Near = dict[Node, list[tuple[Node, float, float]]]  # node -> (neighbour, its port dy, own dy)
Heights = Callable[[Node], float]


@dataclass(frozen=True)
class Edge:
    """A wire for the layout: between two nodes, at given heights below their tops.

    ``source_dy`` and ``target_dy`` are the ports' offsets from the top of their box;
    the layout uses them to line ports up.
    """

    source: str
    target: str
    source_dy: float
    target_dy: float


@dataclass
class Layout:
    """Where the layered layout put everything.

    ``layer_of`` and ``top`` give each block's layer and the y of its top edge;
    ``layers`` lists each layer's nodes from top to bottom (dummies are
    ``(edge index, layer)`` pairs); ``forward`` maps the index of each forward edge
    to the y of its dummies, one per layer crossed; ``feedback`` lists the indices
    of the edges that go back (to a layer not after the source's).
    """

    layer_of: dict[str, int]
    top: dict[str, float]
    layers: list[list[str | tuple[int, int]]]
    forward: dict[int, list[float]] = field(default_factory=dict)
    feedback: list[int] = field(default_factory=list)
    bottom: float = 0.0


def layered_layout(
    names: Sequence[str],
    heights: dict[str, float],
    edges: Sequence[Edge],
    *,
    margin: float = 30.0,
    order: Sequence[str] | None = None,
) -> Layout:
    """Lay out the nodes ``names`` (in the order written) joined by ``edges``.

    With ``order`` (all the names, e.g. the execution order), the feedback edges
    are those that go against it. Without, they are those that close a cycle in a
    depth-first search from the nodes nothing feeds (then the others, in the order
    written): the signal flows from the sources, and what comes back to a block
    already on the path is feedback. Either way they are reversed for the layering.
    """
    if order is None:
        order, feedback = _flow_order(names, edges)
    else:
        at = {n: i for i, n in enumerate(order)}
        feedback = [i for i, e in enumerate(edges) if at[e.source] >= at[e.target]]
    preds: dict[str, list[str]] = {n: [] for n in order}
    feedback_set = set(feedback)
    for i, e in enumerate(edges):
        if i not in feedback_set:
            preds[e.target].append(e.source)
        elif e.source != e.target:
            preds[e.source].append(e.target)  # reversed: the loop stays short
    layer_of: dict[str, int] = {}
    for n in order:  # topological: every predecessor's layer is known already
        layer_of[n] = max((layer_of[p] + 1 for p in preds[n]), default=0)
    n_layers = max(layer_of.values(), default=-1) + 1
    layers: list[list[Node]] = [[] for _ in range(n_layers)]
    for n in order:
        layers[layer_of[n]].append(n)

    # each forward edge as a chain of hops between adjacent layers, dummies inside
    up: Near = {}  # node -> (predecessor, its port's dy, own port's dy)
    down: Near = {}
    for i, e in enumerate(edges):
        if i in feedback_set:
            continue
        chain: list[Node] = [e.source]
        chain += [(i, k) for k in range(layer_of[e.source] + 1, layer_of[e.target])]
        chain.append(e.target)
        for k in range(layer_of[e.source] + 1, layer_of[e.target]):
            layers[k].append((i, k))
        for a, b in itertools.pairwise(chain):
            a_dy = e.source_dy if a == e.source else DUMMY_H / 2
            b_dy = e.target_dy if b == e.target else DUMMY_H / 2
            up.setdefault(b, []).append((a, a_dy, b_dy))
            down.setdefault(a, []).append((b, b_dy, a_dy))

    def height(node: Node) -> float:
        return heights[node] if isinstance(node, str) else DUMMY_H

    _reduce_crossings(layers, up, down, height)
    top = _place(layers, up, height, margin)
    forward = {
        i: [top[(i, k)] + DUMMY_H / 2 for k in range(layer_of[e.source] + 1, layer_of[e.target])]
        for i, e in enumerate(edges)
        if i not in feedback_set
    }
    bottom = max((top[n] + height(n) for layer in layers for n in layer), default=margin)
    return Layout(
        layer_of=layer_of,
        top={n: top[n] for n in order},
        layers=layers,
        forward=forward,
        feedback=feedback,
        bottom=bottom,
    )


def _flow_order(names: Sequence[str], edges: Sequence[Edge]) -> tuple[list[str], list[int]]:
    """A topological order of the nodes without the feedback edges, and those edges' indices.

    An iterative depth-first search (no recursion limit), linear in nodes and edges.
    """
    out: dict[str, list[int]] = {n: [] for n in names}
    fed: set[str] = set()
    for i, e in enumerate(edges):
        out[e.source].append(i)
        if e.source != e.target:
            fed.add(e.target)
    roots = [n for n in names if n not in fed] + [n for n in names if n in fed]
    state: dict[str, int] = {}  # 1 on the path, 2 finished
    finished: list[str] = []
    feedback: list[int] = []
    for root in roots:
        if root in state:
            continue
        state[root] = 1
        stack = [(root, iter(out[root]))]
        while stack:
            node, todo = stack[-1]
            for i in todo:
                target = edges[i].target
                seen = state.get(target)
                if seen == 1:
                    feedback.append(i)
                elif seen is None:
                    state[target] = 1
                    stack.append((target, iter(out[target])))
                    break
            else:
                state[node] = 2
                finished.append(node)
                stack.pop()
    finished.reverse()
    return finished, sorted(feedback)


def _reduce_crossings(layers: list[list[Node]], up: Near, down: Near, height: Heights) -> None:
    """Barycentre sweeps on ``layers`` (reordered in place); the best order found is kept."""
    best = [list(layer) for layer in layers]
    best_count = _all_crossings(layers, up, height)
    for _ in range(SWEEPS):
        if best_count == 0:
            break
        for k in range(1, len(layers)):
            _sort_by_barycentre(layers, k, k - 1, up, height)
        for k in range(len(layers) - 2, -1, -1):
            _sort_by_barycentre(layers, k, k + 1, down, height)
        _transpose(layers, up, height)
        count = _all_crossings(layers, up, height)
        if count < best_count:
            best, best_count = [list(layer) for layer in layers], count
    layers[:] = best


def _slot_positions(
    layer: list[Node], height: Heights
) -> tuple[dict[Node, float], dict[Node, float]]:
    """Each node's rank down its layer, and its height (ports are fractions of a rank)."""
    return {n: float(i) for i, n in enumerate(layer)}, {n: height(n) for n in layer}


def _sort_by_barycentre(
    layers: list[list[Node]], k: int, fixed: int, neighbours: Near, height: Heights
) -> None:
    """Reorder layer ``k`` by the mean rank of each node's neighbours in layer ``fixed``."""
    rank, h = _slot_positions(layers[fixed], height)
    keyed = []
    for i, n in enumerate(layers[k]):
        near = neighbours.get(n, ())
        if near:
            key = sum(rank[m] + dy / (h[m] + 1.0) for m, dy, _own in near) / len(near)
        else:
            key = float(i)
        keyed.append((key, i, n))
    keyed.sort(key=lambda t: (t[0], t[1]))
    layers[k] = [n for _k, _i, n in keyed]


def _all_crossings(layers: list[list[Node]], up: Near, height: Heights) -> int:
    """Crossings between adjacent layers (by ranks and ports), summed over the layers."""
    return sum(_pair_crossings(layers, k, up, height) for k in range(1, len(layers)))


def _pair_crossings(layers: list[list[Node]], k: int, up: Near, height: Heights) -> int:
    """Crossings of the wires between layers ``k - 1`` and ``k`` (none outside the layers)."""
    if k <= 0 or k >= len(layers):
        return 0
    rank, h = _slot_positions(layers[k - 1], height)
    own, own_h = _slot_positions(layers[k], height)
    pairs = []
    for n in layers[k]:
        for m, dy, own_dy in up.get(n, ()):
            pairs.append((own[n] + own_dy / (own_h[n] + 1.0), rank[m] + dy / (h[m] + 1.0)))
    return _inversions([b for _a, b in sorted(pairs)])


def _transpose(layers: list[list[Node]], up: Near, height: Heights) -> None:
    """Swap neighbours in a layer while that lowers the crossings on both its sides.

    Only in layers of at most ``TRANSPOSE_LIMIT`` nodes, so big diagrams stay linear.
    """
    for _ in range(len(layers) + 2):
        improved = False
        for k, layer in enumerate(layers):
            if len(layer) > TRANSPOSE_LIMIT:
                continue
            for i in range(len(layer) - 1):
                here = _pair_crossings(layers, k, up, height)
                here += _pair_crossings(layers, k + 1, up, height)
                layer[i], layer[i + 1] = layer[i + 1], layer[i]
                there = _pair_crossings(layers, k, up, height)
                there += _pair_crossings(layers, k + 1, up, height)
                if there < here:
                    improved = True
                else:
                    layer[i], layer[i + 1] = layer[i + 1], layer[i]
        if not improved:
            break


def _inversions(values: list[float]) -> int:
    """Pairs ``i < j`` with ``values[i] > values[j]``: the crossings of a two-layer drawing."""
    seen: list[float] = []
    count = 0
    for v in values:
        at = bisect_right(seen, v)
        count += len(seen) - at
        seen.insert(at, v)
    return count


def _place(layers: list[list[Node]], up: Near, height: Heights, margin: float) -> dict[Node, float]:
    """The y of each node's top: in line with the ports feeding it, below the one above."""
    top: dict[object, float] = {}
    for layer in layers:
        cursor = margin
        previous_dummy: bool | None = None  # None: the first node of the layer
        for n in layer:
            is_dummy = not isinstance(n, str)
            if previous_dummy is not None:  # a gap to the node above, narrow between dummies
                cursor += DUMMY_H / 2 if is_dummy and previous_dummy else BOX_GAP
            wanted = [top[m] + dy - own for m, dy, own in up.get(n, ()) if m in top]
            # whole numbers: a wire whose two ends are level is exactly level
            y = max(cursor, float(round(sum(wanted) / len(wanted)))) if wanted else cursor
            top[n] = y
            cursor = y + height(n)
            previous_dummy = is_dummy
    return top

"""A layered (Sugiyama) layout of a diagram's blocks, in pure Python.

The drawing of ``blocks show --svg`` puts blocks in columns that follow the signal
flow. This module decides which column (layer) each block is in, the order of
the blocks down each column, and their vertical positions; :mod:`routing` then
draws the wires between them.

Why pure Python rather than graphviz's ``dot``: the drawing must work wherever
``blocks`` is installed (CI machines, a Jupyter kernel, a fresh clone), and the
``dot`` program is a system package that is often missing (it is not on the
machine this was written on); the ``graphviz`` Python package is only a wrapper
that runs ``dot``. ``dot`` also knows nothing of our wires' rules (the wires of
one output port drawn as one tree, ports at fixed places down a box's sides,
orthogonal wires on tracks between the columns), and those rules are what the
crossings are counted against. The diagrams are small (tens of blocks) and the
Sugiyama steps are short, so writing them here costs less than a dependency
that may be absent, and keeps the drawing the same on every machine.

The steps:

1. **Layers.** The wires that go back against an order of the blocks (feedback,
   through a state) are *reversed* for layering, so a feedback wire's source lies
   in a later layer than its target and the loop stays short; the drawing tries
   three orders (the execution order, a depth-first search from the sources, and
   :func:`greedy_order`'s small feedback set). Longest-path layering is then one
   pass. With ``late_sources`` a block that nothing feeds moves right, next to
   the first block it feeds (a shorter wire, but all of its wires then start on
   one side of the blocks in its new layer: which is better depends on the
   diagram, so the drawing tries both).
2. **Dummies, one per net and layer.** The wires from one output port (a *net*)
   are one tree: where the net crosses a layer towards targets further right it
   keeps *one* slot free of boxes (a dummy node), shared by all of its wires, like
   a bus; a target branches off the bus in the gap before it. A wire crossing a
   bus is one crossing, not one per wire on it. (With ``buses=False`` each wire
   keeps its own slots after its port, which can cross less when a net's targets
   lie far apart; the drawing tries both.)
3. **Crossing reduction.** Barycentre sweeps, down and up, on port positions (a
   port is at its box's rank plus its offset down the box, so the order of a
   box's ports counts), a fixed number of times; then *sifting*: each node in
   turn moves to the place in its layer with the fewest crossings on both sides
   (from pairwise crossing numbers, so a pass costs the square of a layer's
   size), until no move helps. Orders are compared by the crossings of the nets
   drawn as trees between adjacent layers (:func:`_gap_tree_crossings`, which
   counts a feedback wire's way down to its lane too): on Figure 1 that count is
   the routed drawing's exactly. With a ``seed`` the layers start in a random
   order and ``search`` rounds of iterated local search follow (a few nodes move
   or a stretch of a layer is reversed, the sifting runs again, the result is
   kept if it crosses no more); :func:`blocks.diagram_file.drawing.draw` routes a
   few such restarts and keeps the drawing whose routed wires cross least.
4. **Vertical positions.** Down each layer in order, a node is placed in line
   with the port feeding it that is nearest the mean of those ports (so that wire
   runs straight), but never above the node before it.

On Figure 1 this takes the crossings from 24 (a dummy per wire, barycentres and
neighbour swaps) to 15; under these rules no drawing of it has fewer than 13
(``tests/yaml/test_drawing_layout.py`` gives the argument and checks it).

Everything but the sifting is linear or ``n log n`` in the number of blocks and
wires; the sifting is skipped in layers of more than ``SIFT_LIMIT`` nodes, and
the restarts in diagrams of many blocks, so the drawing of a diagram with
thousands of blocks stays fast.
"""

from __future__ import annotations

import heapq
import itertools
import math
import operator
import random
from bisect import bisect_right, insort
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

BOX_GAP = 30.0  # vertical space between two boxes in a layer
DUMMY_H = 12.0  # the height of the slot a wire running through a layer keeps free
SWEEPS = 6  # barycentre sweeps (each one down and one up)
SIFT_LIMIT = 40  # layers with more nodes skip the sifting
SIFT_ROUNDS = 8  # at most this many sifting passes over all layers

Node = str | tuple[int, int]  # a block, or a dummy: (chain index, layer)
Near = dict[Node, list[tuple[Node, float, float]]]  # node -> (neighbour, its port dy, own dy)
Heights = Callable[[Node], float]
# the feedback wires' stubs: leaving a node's right side, arriving at its left side,
# each as (its port's fraction of the node's rank, its lane)
Stubs = tuple[dict[Node, list[tuple[float, int]]], dict[Node, list[tuple[float, int]]]]


@dataclass(frozen=True)
class Edge:
    """A wire for the layout: between two nodes, at given heights below their tops.

    ``source_dy`` and ``target_dy`` are the ports' offsets from the top of their box;
    the layout uses them to line ports up. Edges with the same source and
    ``source_dy`` leave the same output port: they are one net.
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
    ``(chain index, layer)`` pairs); ``nets`` lists each net's forward edges (edge
    indices, the same output port); ``net_of`` maps every edge, forward or not, to
    its net, and ``chain_of`` every forward edge to the chain of dummies it runs
    through (its net's bus, or its own); ``dummy_y`` gives the y of each dummy's
    slot (where the chain runs level through the layer); ``feedback`` lists the
    indices of the edges that go back (to a layer not after the source's), and
    ``lane_of`` their lanes.
    """

    layer_of: dict[str, int]
    top: dict[str, float]
    layers: list[list[Node]]
    nets: list[list[int]] = field(default_factory=list)
    net_of: dict[int, int] = field(default_factory=dict)
    chain_of: dict[int, int] = field(default_factory=dict)
    dummy_y: dict[tuple[int, int], float] = field(default_factory=dict)
    feedback: list[int] = field(default_factory=list)
    lane_of: dict[int, int] = field(default_factory=dict)  # feedback edge -> its lane, 0 the top
    bottom: float = 0.0
    estimate: int = 0  # crossings between adjacent layers, as the ordering counted them


def layered_layout(
    names: Sequence[str],
    heights: dict[str, float],
    edges: Sequence[Edge],
    *,
    margin: float = 30.0,
    order: Sequence[str] | None = None,
    seed: int | None = None,
    late_sources: bool = False,
    search: int = 0,
    buses: bool = True,
) -> Layout:
    """Lay out the nodes ``names`` (in the order written) joined by ``edges``.

    With ``order`` (all the names, e.g. the execution order), the feedback edges
    are those that go against it. Without, they are those that close a cycle in a
    depth-first search from the nodes nothing feeds (then the others, in the order
    written): the signal flows from the sources, and what comes back to a block
    already on the path is feedback. Either way they are reversed for the layering.
    ``seed`` shuffles the layers before the crossing reduction (None: as written),
    and ``search`` rounds of local search follow it; ``late_sources`` moves the
    blocks nothing feeds next to what they feed; ``buses=False`` gives each wire its
    own dummies (a net's wires still leave their port together).
    """
    order, feedback, layer_of = layering(names, edges, order, late_sources=late_sources)
    feedback_set = set(feedback)
    n_layers = max(layer_of.values(), default=-1) + 1
    layers: list[list[Node]] = [[] for _ in range(n_layers)]
    for n in order:
        layers[layer_of[n]].append(n)

    # the nets: forward edges grouped by their output port, in the order written
    net_index: dict[tuple[str, float], int] = {}
    net_of: dict[int, int] = {}
    nets: list[list[int]] = []
    for i, e in enumerate(edges):
        key = (e.source, e.source_dy)
        if key not in net_index:
            net_index[key] = len(nets)
            nets.append([])
        net_of[i] = net_index[key]
        if i not in feedback_set:
            nets[net_index[key]].append(i)

    # each net as a bus through the layers it crosses, its targets branching off it; or
    # without buses, each wire through its own slots (one net still leaves its port once)
    chains = [m for m in nets if m] if buses else [[i] for m in nets for i in m]
    chain_of = {i: c for c, members in enumerate(chains) for i in members}
    up: Near = {}  # node -> (predecessor, its port's dy, own port's dy)
    down: Near = {}
    half = DUMMY_H / 2
    for c, members in enumerate(chains):
        source = edges[members[0]].source
        source_dy = edges[members[0]].source_dy
        a = layer_of[source]
        last = max(layer_of[edges[i].target] for i in members)
        for k in range(a + 1, last):
            layers[k].append((c, k))
        for k in range(a, last):
            here: Node = source if k == a else (c, k)
            here_dy = source_dy if k == a else half
            ends: list[tuple[Node, float]] = [((c, k + 1), half)] if k + 1 < last else []
            ends += [
                (edges[i].target, edges[i].target_dy)
                for i in members
                if layer_of[edges[i].target] == k + 1
            ]
            for node, dy in ends:
                up.setdefault(node, []).append((here, here_dy, dy))
                down.setdefault(here, []).append((node, dy, here_dy))

    def height(node: Node) -> float:
        return heights[node] if isinstance(node, str) else DUMMY_H

    rng = random.Random(seed or 0)
    if seed is not None:
        for layer in layers:
            rng.shuffle(layer)
    # feedback wires: their lanes below the boxes, shorter loops above (nested ones do not
    # cross), and for the ordering, their stubs down to the lanes at both ends
    lane_of = {
        i: rank
        for rank, i in enumerate(
            sorted(
                feedback,
                key=lambda i: (
                    edges[i].source != edges[i].target,
                    layer_of[edges[i].source] - layer_of[edges[i].target],
                    i,
                ),
            )
        )
    }
    stubs: Stubs = ({}, {})
    for i, lane in lane_of.items():
        e = edges[i]
        stubs[0].setdefault(e.source, []).append((e.source_dy / (heights[e.source] + 1.0), lane))
        stubs[1].setdefault(e.target, []).append((e.target_dy / (heights[e.target] + 1.0), lane))

    # for the ordering, a port is at its node's rank plus this fraction of a rank
    up_f = {
        n: [(m, dy / (height(m) + 1.0), own / (height(n) + 1.0)) for m, dy, own in near]
        for n, near in up.items()
    }
    down_f = {
        n: [(m, dy / (height(m) + 1.0), own / (height(n) + 1.0)) for m, dy, own in near]
        for n, near in down.items()
    }
    estimate = _reduce_crossings(layers, up_f, down_f, stubs, rng, search)
    top = _place(layers, up, height, margin)
    dummy_y = {n: top[n] + half for layer in layers for n in layer if not isinstance(n, str)}
    bottom = max((top[n] + height(n) for layer in layers for n in layer), default=margin)
    return Layout(
        layer_of=layer_of,
        top={n: top[n] for n in order},
        layers=layers,
        nets=nets,
        net_of=net_of,
        chain_of=chain_of,
        dummy_y=dummy_y,
        feedback=feedback,
        lane_of=lane_of,
        bottom=bottom,
        estimate=estimate,
    )


def layering(
    names: Sequence[str],
    edges: Sequence[Edge],
    order: Sequence[str] | None = None,
    *,
    late_sources: bool = False,
) -> tuple[list[str], list[int], dict[str, int]]:
    """The order followed, the feedback edges and each node's layer (see :func:`layered_layout`).

    Linear in nodes and edges: what a layout would be made of, before any ordering.
    """
    if order is None:
        order, feedback = _flow_order(names, edges)
    else:
        order = list(order)
        at = {n: i for i, n in enumerate(order)}
        feedback = [i for i, e in enumerate(edges) if at[e.source] >= at[e.target]]
    return order, feedback, _layers(order, edges, set(feedback), late_sources)


def _layers(
    order: Sequence[str], edges: Sequence[Edge], feedback: set[int], late_sources: bool
) -> dict[str, int]:
    """Longest-path layers along ``order`` (feedback edges reversed); sources late if asked."""
    preds: dict[str, list[str]] = {n: [] for n in order}
    succs: dict[str, list[str]] = {n: [] for n in order}
    for i, e in enumerate(edges):
        if i not in feedback:
            a, b = e.source, e.target
        elif e.source != e.target:
            a, b = e.target, e.source  # reversed: the loop stays short
        else:
            continue
        preds[b].append(a)
        succs[a].append(b)
    layer_of: dict[str, int] = {}
    for n in order:  # topological: every predecessor's layer is known already
        layer_of[n] = max((layer_of[p] + 1 for p in preds[n]), default=0)
    if late_sources:
        for n in order:
            if not preds[n] and succs[n]:
                layer_of[n] = min(layer_of[s] for s in succs[n]) - 1
    return layer_of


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


def greedy_order(names: Sequence[str], edges: Sequence[Edge]) -> list[str]:
    """An order of the nodes with few edges going back against it (Eades, Lin and Smyth).

    Sinks go to the end and sources to the front while there are any; otherwise the
    node with the most wires out less wires in goes to the front. The edges it
    leaves going back are a small feedback set, which the layering reverses: a
    loop through several states is then cut at one wire, not at every state.
    ``O((n + m) log n)`` (a heap of the differences, stale entries skipped).
    """
    out: dict[str, list[str]] = {n: [] for n in names}
    into: dict[str, list[str]] = {n: [] for n in names}
    for e in edges:
        if e.source != e.target:
            out[e.source].append(e.target)
            into[e.target].append(e.source)
    at = {n: i for i, n in enumerate(names)}
    n_out = {n: len(out[n]) for n in names}
    n_in = {n: len(into[n]) for n in names}
    left = set(names)
    front: list[str] = []
    back: list[str] = []
    heap = [(n_in[n] - n_out[n], at[n], n) for n in names]
    heapq.heapify(heap)
    sinks = [n for n in names if n_out[n] == 0]
    sources = [n for n in names if n_in[n] == 0 and n_out[n] > 0]

    def remove(n: str) -> None:
        left.discard(n)
        for m in out[n]:
            if m in left:
                n_in[m] -= 1
                heapq.heappush(heap, (n_in[m] - n_out[m], at[m], m))
                if n_in[m] == 0:
                    sources.append(m)
        for m in into[n]:
            if m in left:
                n_out[m] -= 1
                heapq.heappush(heap, (n_in[m] - n_out[m], at[m], m))
                if n_out[m] == 0:
                    sinks.append(m)

    while left:
        if sinks:
            n = sinks.pop()
            if n in left:
                back.append(n)
                remove(n)
        elif sources:
            n = sources.pop()
            if n in left:
                front.append(n)
                remove(n)
        else:
            d, _i, n = heapq.heappop(heap)
            if n in left and d == n_in[n] - n_out[n]:
                front.append(n)
                remove(n)
    return front + back[::-1]


def _reduce_crossings(
    layers: list[list[Node]],
    up: Near,
    down: Near,
    stubs: Stubs,
    rng: random.Random | None = None,
    rounds: int = 0,
) -> int:
    """Barycentre sweeps, then sifting, on ``layers`` (reordered in place).

    ``up`` and ``down`` give each node's neighbours with the ports as fractions of a
    rank, ``stubs`` the feedback wires at their two ends. With ``rng``, ``rounds``
    times more: a few nodes of the best order found move (or a stretch of a layer is
    reversed) and the sifting runs again; the result is kept if it crosses no more
    (an iterated local search). Returns the crossings between adjacent layers: each
    net a tree if no layer has more than ``SIFT_LIMIT`` nodes, else straight wires.
    """
    small = all(len(layer) <= SIFT_LIMIT for layer in layers)
    gaps: dict[tuple[int, tuple[Node, ...], tuple[Node, ...]], int] = {}

    def count(trial: list[list[Node]]) -> int:
        if not small:
            return _all_crossings(trial, up)
        total = 0
        for k in range(1, len(trial)):
            key = (k, tuple(trial[k - 1]), tuple(trial[k]))
            if key not in gaps:
                gaps[key] = _gap_tree_crossings(trial[k - 1], trial[k], up, stubs)
            total += gaps[key]
        return total

    best = [list(layer) for layer in layers]
    best_count = count(layers)
    for _ in range(SWEEPS):
        if best_count == 0:
            break
        for k in range(1, len(layers)):
            _sort_by_barycentre(layers, k, k - 1, up)
        for k in range(len(layers) - 2, -1, -1):
            _sort_by_barycentre(layers, k, k + 1, down)
        now = count(layers)
        if now < best_count:
            best, best_count = [list(layer) for layer in layers], now
    layers[:] = best
    cache: Matrices = {}
    if best_count:
        _sift(layers, up, down, stubs, cache)
        now = count(layers)
        if now <= best_count:
            best, best_count = [list(layer) for layer in layers], now
    movable = [k for k, layer in enumerate(best) if 2 <= len(layer) <= SIFT_LIMIT]
    for _ in range(rounds if rng is not None and movable else 0):
        if best_count == 0:
            break
        trial = [list(layer) for layer in best]
        moved = set()
        for _move in range(rng.randint(1, 2)):
            k = rng.choice(movable)
            layer = trial[k]
            if rng.random() < 0.5:  # a stretch of the layer reversed
                i, j = sorted(rng.sample(range(len(layer) + 1), 2))
                layer[i:j] = layer[i:j][::-1]
            else:  # a node moved
                layer.insert(rng.randrange(len(layer)), layer.pop(rng.randrange(len(layer))))
            moved.update(m for m in (k - 1, k, k + 1) if 0 <= m < len(trial))
        _sift(trial, up, down, stubs, cache, moved)
        now = count(trial)
        if now <= best_count:
            best, best_count = trial, now
    layers[:] = best
    return best_count


def _ranks(layer: list[Node]) -> dict[Node, int]:
    return {n: i for i, n in enumerate(layer)}


def _sort_by_barycentre(layers: list[list[Node]], k: int, fixed: int, neighbours: Near) -> None:
    """Reorder layer ``k`` by the mean position of each node's neighbours' ports in ``fixed``."""
    at = _ranks(layers[fixed])
    keyed = []
    for i, n in enumerate(layers[k]):
        near = neighbours.get(n, ())
        key = sum(at[m] + f for m, f, _own in near) / len(near) if near else float(i)
        keyed.append((key, i, n))
    keyed.sort(key=lambda t: (t[0], t[1]))
    layers[k] = [n for _k, _i, n in keyed]


def _all_crossings(layers: list[list[Node]], up: Near) -> int:
    """Crossings of straight wires between adjacent layers, summed over the layers."""
    return sum(_pair_crossings(layers[k - 1], layers[k], up) for k in range(1, len(layers)))


def _pair_crossings(left: list[Node], right: list[Node], up: Near) -> int:
    """Crossings of the straight wires between two adjacent layers (by ranks and ports).

    Two wires of one net leave the same point, so they never count against each other.
    """
    at, own = _ranks(left), _ranks(right)
    pairs = [(own[n] + f_own, at[m] + f) for n in right for m, f, f_own in up.get(n, ())]
    return _inversions([b for _a, b in sorted(pairs)])


def _inversions(values: list[float]) -> int:
    """Pairs ``i < j`` with ``values[i] > values[j]``: the crossings of a two-layer drawing."""
    seen: list[float] = []
    count = 0
    for v in values:
        at = bisect_right(seen, v)
        count += len(seen) - at
        insort(seen, v)
    return count


def _gap_tree_crossings(left: list[Node], right: list[Node], up: Near, stubs: Stubs) -> int:
    """The fewest crossings of the nets between two adjacent layers, each net a tree.

    Two trees in the strip between two layers, with ends on its boundary, cross at
    least (the number of runs of one tree's ends around the boundary) minus one times,
    and the router's buses meet that bound. It is below the count of straight wires
    when a wire passes several ends of one net: once, not once per end. A feedback
    wire's lane is an end below all the others, on the left side in its source's gap
    (the lane heads back left) and on the right in its target's.
    """
    at, own = _ranks(left), _ranks(right)
    bottom_left, bottom_right = len(left) + 1.0, len(right) + 1.0
    nets: dict[object, tuple[list[float], list[float]]] = {}  # -> (left ends, right ends)
    for n in right:
        rank = own[n]
        for m, f, f_own in up.get(n, ()):
            s = at[m] + f
            nets.setdefault(s, ([s], []))[1].append(rank + f_own)
        for f, lane in stubs[1].get(n, ()):
            nets[("in", lane)] = ([], [rank + f, bottom_right + lane])
    for m in left:
        for f, lane in stubs[0].get(m, ()):
            s = at[m] + f
            nets.setdefault(s, ([s], []))[0].append(bottom_left + lane)
    # each net's ends once around the boundary: down the left side, up the right side
    rounds = [
        (sorted(ins), sorted(outs, reverse=True))
        for ins, outs in sorted(nets.values(), key=lambda t: t[0][:1] or [math.inf])
    ]
    total = 0
    for i, (ins_a, outs_a) in enumerate(rounds):
        for ins_b, outs_b in rounds[i + 1 :]:
            if len(ins_a) == len(ins_b) == 1 and outs_a and outs_b:
                if outs_a[0] < outs_b[-1]:
                    continue  # a's ends all above b's, as its source is: no crossing
                if len(outs_a) == len(outs_b) == 1:
                    total += 1  # two wires, in the wrong order on the right
                    continue
            ends = sorted([(y, True) for y in ins_a] + [(y, False) for y in ins_b])
            ends += sorted([(y, True) for y in outs_a] + [(y, False) for y in outs_b], reverse=True)
            labels = [is_a for _y, is_a in ends]
            runs = sum(1 for j, is_a in enumerate(labels) if is_a and not labels[j - 1])
            total += max(runs - 1, 0)
    return total


def _tree_crossings(layers: list[list[Node]], up: Near, stubs: Stubs) -> int:
    """Crossings between adjacent layers, each net a tree (see :func:`_gap_tree_crossings`)."""
    return sum(
        _gap_tree_crossings(layers[k - 1], layers[k], up, stubs) for k in range(1, len(layers))
    )


Matrix = tuple[dict[Node, int], list[list[int]]]
Matrices = dict[tuple[str, int, tuple[Node, ...], tuple[Node, ...]], Matrix]


def _pair_matrix(layer: list[Node], fixed: list[Node], neighbours: Near) -> list[list[int]]:
    """``c[i][j]``: crossings of the wires of ``layer[i]`` and of ``layer[j]`` to ``fixed``.

    With ``layer[i]`` above ``layer[j]``.
    """
    at = _ranks(fixed)
    ends = [sorted(at[m] + f for m, f, _own in neighbours.get(n, ())) for n in layer]
    size = len(layer)
    c = [[0] * size for _ in range(size)]
    for i, eu in enumerate(ends):
        if not eu:
            continue
        row, lu = c[i], len(eu)
        for j, ev in enumerate(ends):
            if j == i or not ev:
                continue
            if len(ev) == 1:
                row[j] = lu - bisect_right(eu, ev[0])
            else:  # i's wires end above j's: each pair where i's end is lower crosses
                row[j] = sum(lu - bisect_right(eu, b) for b in ev)
    return c


def _sift(
    layers: list[list[Node]],
    up: Near,
    down: Near,
    stubs: Stubs,
    cache: Matrices,
    todo: set[int] | None = None,
) -> None:
    """Move each node to its best place in its layer (both sides counted) while that helps.

    Layers ``todo`` (all if None) are sifted; a layer that changed puts its neighbours
    on the list again. ``cache`` keeps each layer's pairwise crossing numbers for the
    orders of its neighbour layers it was computed for (they depend on nothing else).
    """
    pending = set(range(len(layers))) if todo is None else set(todo)
    budget = SIFT_ROUNDS * len(layers)
    while pending and budget > 0:
        k = min(pending)
        pending.discard(k)
        budget -= 1
        layer = layers[k]
        if len(layer) < 2 or len(layer) > SIFT_LIMIT:
            continue
        above = tuple(layers[k - 1]) if k > 0 else ()
        below = tuple(layers[k + 1]) if k + 1 < len(layers) else ()
        key = ("both", k, above, below)
        if key not in cache:
            index = _ranks(layer)
            size = len(layer)
            step = [[0] * size for _ in range(size)]
            for tag, side, near, ends in (
                ("up", above, up, stubs[1]),
                ("down", below, down, stubs[0]),
            ):
                if not side:
                    continue
                one = (tag, k, side, ())
                if one not in cache:  # the matrix of one side, kept for its nodes' order
                    m = _pair_matrix(layer, list(side), near)
                    # a feedback wire's stub runs down to below everything: it crosses the
                    # wires on its side of every node below its own
                    many = [len(near.get(n, ())) + len(ends.get(n, ())) for n in layer]
                    for i, n in enumerate(layer):
                        if n in ends:
                            row = m[i]
                            for j in range(size):
                                if j != i:
                                    row[j] += len(ends[n]) * many[j]
                    # moving node i down past node j changes the crossings by m[j][i] - m[i][j]
                    d = [[m[j][i] - m[i][j] for j in range(size)] for i in range(size)]
                    cache[one] = (index, d)
                at, d = cache[one]
                order = [at[n] for n in layer]
                for i, a in enumerate(order):
                    step[i] = list(map(operator.add, step[i], map(d[a].__getitem__, order)))
            cache[key] = (index, step)
        index, step = cache[key]
        ids = [index[n] for n in layer]
        changed = False
        for u in list(ids):
            now = ids.index(u)
            rest = ids[:now] + ids[now + 1 :]
            costs = list(itertools.accumulate(map(step[u].__getitem__, rest), initial=0))
            best = min(costs)
            if best < costs[now]:
                rest.insert(costs.index(best), u)
                ids = rest
                changed = True
        if changed:
            nodes = {i: n for n, i in index.items()}
            layer[:] = [nodes[i] for i in ids]
            pending.update(j for j in (k - 1, k + 1) if 0 <= j < len(layers))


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
            wanted = sorted(top[m] + dy - own for m, dy, own in up.get(n, ()) if m in top)
            # in line with the feeding port nearest their mean: that wire runs straight
            if wanted:
                mean = sum(wanted) / len(wanted)
                y = max(cursor, min(wanted, key=lambda w: (abs(w - mean), w)))
            else:
                y = cursor
            top[n] = y
            cursor = y + height(n)
            previous_dummy = is_dummy
    return top

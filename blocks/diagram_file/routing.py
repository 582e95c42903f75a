"""Orthogonal wires between the boxes of a layered layout (:mod:`layout`).

The rules, chosen so a reader can follow every wire:

* a wire leaves its output port rightwards and enters its input port from the left;
* it runs vertically only in the gaps between layers (columns), never across a box:
  where it crosses a layer it runs level through the slot the layout kept free
  (a dummy node);
* in a gap every vertical run has its own track (x), so no two wires share a
  vertical segment; tracks are ordered so that a wire leaving at height y runs
  left of a wire arriving at the same y (else their level runs would overlap);
  when two wires ask for each other on both sides (they swap), one of them takes
  a dog-leg over two tracks, the outermost ones; within those rules the order
  puts a wire going down left of ones starting higher, and neighbouring tracks
  are swapped while that removes crossings;
* feedback wires (to a layer not after the source's) go down in the gap right of
  the source, along their own lane below all boxes, and up in the gap left of the
  target; shorter loops get the upper lanes, so nested loops do not cross.

Wires from one output port share their first level run (from the port to their
tracks): that is where the branch point is. Nothing else is shared.

:func:`crossings` counts the places where two wires cross, from the routed
polylines alone.
"""

from __future__ import annotations

import heapq
import itertools
from bisect import bisect_left, bisect_right, insort
from collections.abc import Sequence
from dataclasses import dataclass

TRACK = 10.0  # the distance between two tracks in a gap
MIN_GAP = 50.0  # the narrowest gap between two layers
LANE = 16.0  # the distance between two feedback lanes below the boxes
LOCAL_SEARCH_LIMIT = 200  # gaps with more bent wires keep the rules' order (time stays linear)

Point = tuple[float, float]


@dataclass(frozen=True)
class Hop:
    """A wire's passage through one gap: in at ``y_left`` (or from its lane, None),
    out at ``y_right`` (or down to its lane, None)."""

    wire: int
    y_left: float | None
    y_right: float | None


def assign_tracks(
    hops: Sequence[Hop], lanes: dict[int, float] | None = None
) -> tuple[dict[int, list[int]], int]:
    """Each hop's track numbers in one gap (one, or two for a dog-leg), and how many.

    Hops that run level (``y_left == y_right``) need no track. The order comes from
    the rules in the module's docstring, then adjacent tracks are swapped while that
    removes crossings (``lanes``, the feedback wires' lane y, lets it count theirs).
    """
    bent = [h for h in hops if h.y_left is None or h.y_right is None or h.y_left != h.y_right]
    leaving: dict[float, list[int]] = {}
    for i, h in enumerate(bent):
        if h.y_left is not None:
            leaving.setdefault(h.y_left, []).append(i)
    before: dict[int, set[int]] = {i: set() for i in range(len(bent))}  # i must be left of these
    need = [0] * len(bent)
    for j, h in enumerate(bent):
        for i in leaving.get(h.y_right, ()) if h.y_right is not None else ():
            if i != j:
                before[i].add(j)
                need[j] += 1

    def key(i: int) -> tuple[int, float, int]:
        h = bent[i]
        if h.y_left is not None and (h.y_right is None or h.y_right > h.y_left):
            return (0, -h.y_left, i)  # going down: the higher start runs further right
        start = h.y_left if h.y_left is not None else float("inf")
        return (1, start, i)  # going up: the lower start runs further right

    ready = [key(i) for i in range(len(bent)) if need[i] == 0]
    heapq.heapify(ready)
    placed: list[int] = []
    done: set[int] = set()
    doglegs: list[int] = []
    while len(done) < len(bent):
        if not ready:  # a cycle: the first remaining wire takes a dog-leg
            i = min(key(i) for i in range(len(bent)) if i not in done)[2]
            doglegs.append(i)
            done.add(i)
            for j in before[i]:
                need[j] -= 1
                if need[j] == 0 and j not in done:
                    heapq.heappush(ready, key(j))
            continue
        i = heapq.heappop(ready)[2]
        if i in done:
            continue
        done.add(i)
        placed.append(i)
        for j in before[i]:
            need[j] -= 1
            if need[j] == 0 and j not in done:
                heapq.heappush(ready, key(j))
    if lanes is not None and len(placed) <= LOCAL_SEARCH_LIMIT:
        _untangle(placed, bent, before, lanes)
    tracks: dict[int, list[int]] = {}
    n = len(doglegs)
    for t, i in enumerate(doglegs):
        tracks[bent[i].wire] = [t, n + len(placed) + (n - 1 - t)]
    for t, i in enumerate(placed):
        tracks[bent[i].wire] = [n + t]
    return tracks, len(placed) + 2 * n


def _runs(h: Hop, lanes: dict[int, float]) -> tuple[float, float, list[float], list[float]]:
    """A hop's vertical extent and the y of its level runs to the left and to the right.

    A feedback wire's lane is a run to the left in its source's gap (it heads back
    left) and a run to the right in its target's gap.
    """
    lane = lanes.get(h.wire)
    left = [h.y_left] if h.y_left is not None else []
    right = [h.y_right] if h.y_right is not None else []
    if h.y_right is None and lane is not None:
        left.append(lane)
    if h.y_left is None and lane is not None:
        right.append(lane)
    ys = left + right
    return min(ys), max(ys), left, right


def _pair_cost(a: tuple, b: tuple) -> int:
    """Crossings between two hops of a gap when ``a``'s track is left of ``b``'s."""
    a_lo, a_hi, _a_left, a_right = a
    b_lo, b_hi, b_left, _b_right = b
    return sum(a_lo < y < a_hi for y in b_left) + sum(b_lo < y < b_hi for y in a_right)


def _untangle(placed: list[int], bent: Sequence[Hop], before: dict[int, set[int]], lanes) -> None:
    """Swap adjacent tracks (in place) while a swap removes crossings and keeps the rules."""
    runs = {i: _runs(bent[i], lanes) for i in placed}
    for _ in range(len(placed)):
        changed = False
        for k in range(len(placed) - 1):
            a, b = placed[k], placed[k + 1]
            if b in before[a]:
                continue  # a wire leaving at y stays left of a wire arriving at y
            if _pair_cost(runs[b], runs[a]) < _pair_cost(runs[a], runs[b]):
                placed[k], placed[k + 1] = b, a
                changed = True
        if not changed:
            break


def route(
    wires: Sequence[tuple[Point, Point]],
    hops: dict[int, list[Hop]],
    gap_start: dict[int, float],
    lanes: dict[int, float],
) -> list[list[Point]]:
    """The polyline of each wire (from its output port to its input port).

    ``wires`` gives each wire's two ports; ``hops`` each gap's hops; ``gap_start``
    the x where each gap begins; ``lanes`` the lane y of each feedback wire.
    """
    bends: dict[int, list[Point]] = {i: [] for i in range(len(wires))}
    order: dict[int, list[tuple[int, list[Point]]]] = {i: [] for i in range(len(wires))}
    for gap, gap_hops in hops.items():
        tracks, _n = assign_tracks(gap_hops, lanes)
        used = {y for h in gap_hops for y in (h.y_left, h.y_right) if y is not None}
        for h in gap_hops:
            if h.wire not in tracks:
                continue
            xs = [gap_start[gap] + TRACK * (t + 1) for t in tracks[h.wire]]
            y_left = h.y_left if h.y_left is not None else lanes[h.wire]
            y_right = h.y_right if h.y_right is not None else lanes[h.wire]
            if len(xs) == 1:
                points = [(xs[0], y_left), (xs[0], y_right)]
            else:
                y_mid = (y_left + y_right) / 2
                while y_mid in used:
                    y_mid += 0.5
                used.add(y_mid)
                points = [(xs[0], y_left), (xs[0], y_mid), (xs[1], y_mid), (xs[1], y_right)]
            order[h.wire].append((gap, points))
    for i in bends:
        # a wire's hops in the order it runs: forward by gap, a feedback wire's source gap first
        steps = order[i]
        if i in lanes:
            steps.sort(key=lambda s: -s[0])
        else:
            steps.sort(key=lambda s: s[0])
        for _gap, points in steps:
            bends[i].extend(points)
    return [_simplify([a, *bends[i], b]) for i, (a, b) in enumerate(wires)]


def _simplify(points: list[Point]) -> list[Point]:
    """Without repeated points and without the middle point of three in a line."""
    out: list[Point] = []
    for p in points:
        if out and out[-1] == p:
            continue
        if len(out) >= 2:
            (x0, y0), (x1, y1) = out[-2], out[-1]
            if (x0 == x1 == p[0]) or (y0 == y1 == p[1]):
                out[-1] = p
                continue
        out.append(p)
    return out


def crossings(polylines: Sequence[Sequence[Point]], nets: Sequence[object] | None = None) -> int:
    """How many times two wires cross (a level run through a vertical one, strictly inside both).

    Wires with the same ``nets`` entry (the same output port) branch from each other
    and are not counted against each other. Orthogonal polylines only; a sweep
    over x, so ``n log n`` in the number of segments.
    """
    nets = list(nets) if nets is not None else list(range(len(polylines)))
    level: list[tuple[float, float, float, int]] = []  # y, x from, x to, wire
    upright: list[tuple[float, float, float, int]] = []  # x, y from, y to, wire
    for w, line in enumerate(polylines):
        for (x0, y0), (x1, y1) in itertools.pairwise(line):
            if y0 == y1 and x0 != x1:
                level.append((y0, min(x0, x1), max(x0, x1), w))
            elif x0 == x1 and y0 != y1:
                upright.append((x0, min(y0, y1), max(y0, y1), w))
    events = []  # (x, kind, ...): at one x, level runs ending go first, then queries, then starts
    for y, xa, xb, _w in level:
        events.append((xb, 0, y))
        events.append((xa, 2, y))
    for x, ya, yb, _w in upright:
        events.append((x, 1, ya, yb))
    events.sort(key=lambda e: (e[0], e[1]))
    active: list[float] = []
    total = 0
    for e in events:
        if e[1] == 0:
            del active[bisect_left(active, e[2])]
        elif e[1] == 2:
            insort(active, e[2])
        else:
            total += bisect_left(active, e[3]) - bisect_right(active, e[2])
    # the crossings of a wire with itself or with a wire of its own net are not crossings
    by_net: dict[object, list[int]] = {}
    for w, net in enumerate(nets):
        by_net.setdefault(net, []).append(w)
    level_of: dict[int, list[tuple[float, float, float, int]]] = {}
    upright_of: dict[int, list[tuple[float, float, float, int]]] = {}
    for seg in level:
        level_of.setdefault(seg[3], []).append(seg)
    for seg in upright:
        upright_of.setdefault(seg[3], []).append(seg)
    for members in by_net.values():
        for x, ya, yb, _w in (s for w in members for s in upright_of.get(w, ())):
            for y, xa, xb, _m in (s for m in members for s in level_of.get(m, ())):
                if xa < x < xb and ya < y < yb:
                    total -= 1
    return total

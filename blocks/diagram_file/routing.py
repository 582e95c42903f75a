"""Orthogonal wires between the boxes of a layered layout (:mod:`layout`).

The rules, chosen so a reader can follow every wire:

* a wire leaves its output port rightwards and enters its input port from the left;
* it runs vertically only in the gaps between layers (columns), never across a box:
  where it crosses a layer it runs level through the slot the layout kept free
  (a dummy node);
* the wires of one output port (a *net*) are one tree: in each gap the net has one
  vertical run, a bus on its own track (x), that the level runs in from the left
  (from the port, or from the net's slot in the layer before) and out to the right
  (to the targets in the next layer, or to the net's slot in it) join; so a net is
  drawn once, and a wire crossing it is one crossing. Wires of different nets
  never share a segment;
* in a gap, a net that leaves at height y runs left of a net arriving at the same y
  (else their level runs would overlap); when nets ask for each other round a
  cycle, one of them takes a dog-leg over two tracks, the outermost ones, joined at
  the height where its level run crosses fewest buses (each net of the cycle is
  tried, and the gap's tracks that cross least, :func:`gap_crossings`, are kept).
  Within those rules the tracks are ordered for the fewest crossings: a first order
  from the wires' directions, then each track in turn moves to its best place
  (*sifting*, the crossings of every pair of tracks counted once) while that removes
  crossings. Without ties that meets the layout's count of trees between two
  layers (:func:`layout._gap_tree_crossings`);
* feedback wires (to a layer not after the source's) go down in the gap right of
  the source (on their net's bus, if it has one there), along their own lane below
  all boxes, and up in the gap left of the target; shorter loops get the upper
  lanes, so nested loops do not cross.

:func:`crossings` counts the places where two nets cross, from the routed polylines
alone: a point where a wire crosses a bus several wires share counts once.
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
SIFT_LIMIT = 60  # gaps with more bent nets keep the first order (time stays linear)

Point = tuple[float, float]


@dataclass(frozen=True)
class Hop:
    """A net's (or a feedback wire's) passage through one gap.

    ``left`` are the heights of its level runs that reach the gap from the left (from
    a port or a slot, or a feedback lane heading back left), ``right`` those that
    leave it to the right; the hop's vertical run joins them.
    """

    key: int
    left: tuple[float, ...]
    right: tuple[float, ...]

    @property
    def level(self) -> bool:
        """Whether the hop is one level run straight through (it needs no track)."""
        return len(self.left) == len(self.right) == 1 and self.left == self.right

    @property
    def span(self) -> tuple[float, float]:
        ys = self.left + self.right
        return min(ys), max(ys)


@dataclass(frozen=True)
class Tracks:
    """The tracks of one gap: each bent hop's track (two for a dog-leg) and how many."""

    of: dict[int, tuple[int, ...]]
    count: int
    mid: dict[int, float]  # a dog-leg's height between its two tracks


def assign_tracks(hops: Sequence[Hop]) -> Tracks:
    """Each bent hop's track numbers in one gap (one, or two for a dog-leg), and how many.

    Where the rules leave a cycle, each hop on it in turn takes the dog-leg (in a gap
    of at most ``SIFT_LIMIT`` bent hops) and the tracks that cross least are kept.
    """
    bent = [h for h in hops if not h.level]
    leaving: dict[float, list[int]] = {}
    for i, h in enumerate(bent):
        for y in h.left:
            leaving.setdefault(y, []).append(i)
    before: dict[int, set[int]] = {i: set() for i in range(len(bent))}  # i left of these
    after: dict[int, set[int]] = {i: set() for i in range(len(bent))}
    for j, h in enumerate(bent):
        for y in h.right:
            for i in leaving.get(y, ()):
                if i != j:
                    before[i].add(j)
                    after[j].add(i)
    placed, doglegs, cycle = _first_order(bent, before, after, None)
    best = _tracks(hops, bent, before, after, placed, doglegs)
    if cycle and len(bent) <= SIFT_LIMIT:
        best_cost = gap_crossings(hops, best)
        for i in cycle[1:]:
            placed, doglegs, _cycle = _first_order(bent, before, after, i)
            tracks = _tracks(hops, bent, before, after, placed, doglegs)
            cost = gap_crossings(hops, tracks)
            if cost < best_cost:
                best, best_cost = tracks, cost
    return best


def _first_order(
    bent: Sequence[Hop], before: dict[int, set[int]], after: dict[int, set[int]], dogleg: int | None
) -> tuple[list[int], list[int], list[int]]:
    """The tracks in the rules' order, the dog-legs, and the hops left at the first cycle.

    ``dogleg`` takes the first dog-leg if given; else (and for the later ones) the first
    remaining hop by the direction rule does.
    """
    need = {i: len(after[i]) for i in range(len(bent))}

    def key(i: int) -> tuple[int, float, int]:
        h = bent[i]
        if h.left and h.right and sum(h.right) / len(h.right) > sum(h.left) / len(h.left):
            return (0, -min(h.left), i)  # going down: the higher start runs further right
        return (1, min(h.left) if h.left else float("inf"), i)  # up: lower start further right

    ready = [key(i) for i in range(len(bent)) if need[i] == 0]
    heapq.heapify(ready)
    placed: list[int] = []
    done: set[int] = set()
    doglegs: list[int] = []
    cycle: list[int] = []
    while len(done) < len(bent):
        if ready:
            i = heapq.heappop(ready)[2]
            if i in done:
                continue
            placed.append(i)
        else:  # a cycle: a remaining hop takes a dog-leg
            left = sorted(key(i) for i in range(len(bent)) if i not in done)
            if not cycle:
                cycle = [k[2] for k in left]
            i = dogleg if dogleg is not None and not doglegs else left[0][2]
            doglegs.append(i)
        done.add(i)
        for j in before[i]:
            need[j] -= 1
            if need[j] == 0 and j not in done:
                heapq.heappush(ready, key(j))
    return placed, doglegs, cycle


def _tracks(
    hops: Sequence[Hop],
    bent: Sequence[Hop],
    before: dict[int, set[int]],
    after: dict[int, set[int]],
    placed: list[int],
    doglegs: list[int],
) -> Tracks:
    """The tracks of ``placed`` (sifted) between the dog-legs' two tracks each."""
    if 1 < len(placed) <= SIFT_LIMIT:
        _sift(placed, bent, before, after)
    of: dict[int, tuple[int, ...]] = {}
    n = len(doglegs)
    for t, i in enumerate(doglegs):
        of[bent[i].key] = (t, n + len(placed) + (n - 1 - t))
    for t, i in enumerate(placed):
        of[bent[i].key] = (n + t,)
    mid = _dogleg_heights([bent[i] for i in doglegs], hops)
    return Tracks(of, len(placed) + 2 * n, mid)


def gap_crossings(hops: Sequence[Hop], tracks: Tracks) -> int:
    """How many times the hops of one gap cross there, with these tracks (track t at x = t)."""
    width = tracks.count + 1.0
    level: list[tuple[int, float, float, float]] = []  # hop, y, x from, x to
    upright: list[tuple[int, float, float, float]] = []  # hop, x, y from, y to
    for h in hops:
        xs = tracks.of.get(h.key, ())
        if not xs:
            level.append((h.key, h.left[0], 0.0, width))
            continue
        x_in, x_out = xs[0] + 1.0, xs[-1] + 1.0
        level += [(h.key, y, 0.0, x_in) for y in h.left]
        level += [(h.key, y, x_out, width) for y in h.right]
        if len(xs) == 1:
            upright.append((h.key, x_in, *h.span))
        else:
            y_mid = tracks.mid[h.key]
            ins, outs = [*h.left, y_mid], [*h.right, y_mid]
            upright.append((h.key, x_in, min(ins), max(ins)))
            upright.append((h.key, x_out, min(outs), max(outs)))
            level.append((h.key, y_mid, x_in, x_out))
    return sum(
        a != b and xa < x < xb and ya < y < yb for a, y, xa, xb in level for b, x, ya, yb in upright
    )


def _pair_cost(a: Hop, b: Hop) -> int:
    """Crossings between two hops of a gap when ``a``'s track is left of ``b``'s."""
    a_lo, a_hi = a.span
    b_lo, b_hi = b.span
    return sum(a_lo < y < a_hi for y in b.left) + sum(b_lo < y < b_hi for y in a.right)


def _sift(
    placed: list[int],
    bent: Sequence[Hop],
    before: dict[int, set[int]],
    after: dict[int, set[int]],
) -> None:
    """Move each track (in place) to its best place while that removes crossings.

    A move keeps the rules: a net leaving at y stays left of a net arriving at y.
    """
    cost = {i: {j: _pair_cost(bent[i], bent[j]) for j in placed if j != i} for i in placed}
    for _ in range(len(placed)):
        improved = False
        for i in list(placed):
            now = placed.index(i)
            rest = placed[:now] + placed[now + 1 :]
            lo = max((p + 1 for p, j in enumerate(rest) if j in after[i]), default=0)
            hi = min((p for p, j in enumerate(rest) if j in before[i]), default=len(rest))
            total = sum(cost[j][i] for j in rest[:lo]) + sum(cost[i][j] for j in rest[lo:])
            best, best_at, here = total, lo, None
            for p in range(lo, hi + 1):
                if p > lo:
                    j = rest[p - 1]
                    total += cost[j][i] - cost[i][j]
                if p == now:
                    here = total
                if total < best:
                    best, best_at = total, p
            if here is not None and best < here:
                rest.insert(best_at, i)
                placed[:] = rest
                improved = True
        if not improved:
            break


def _dogleg_heights(doglegs: Sequence[Hop], hops: Sequence[Hop]) -> dict[int, float]:
    """Where each dog-leg's level run between its two tracks goes: across fewest buses.

    It is never at the height of another run in the gap (their runs would overlap).
    """
    used = sorted({y for h in hops for y in h.left + h.right})
    spans = [h.span for h in hops if not h.level]
    mid: dict[int, float] = {}
    for h in doglegs:
        lo, hi = h.span
        candidates = [(a + b) / 2 for a, b in itertools.pairwise(used) if lo <= a and b <= hi]
        if not candidates:
            y = (lo + hi) / 2
            while y in used:
                y += 0.5
            candidates = [y]
        y = min(
            candidates, key=lambda y: (sum(a < y < b for a, b in spans), abs(y - (lo + hi) / 2))
        )
        mid[h.key] = y
        insort(used, y)
    return mid


@dataclass(frozen=True)
class Step:
    """A wire's way through one gap: on hop ``key``, from ``y_from`` to ``y_to``.

    ``from_left`` and ``to_left`` say on which side of the gap the two level runs are
    (a forward wire comes in from the left and goes out to the right; a feedback
    wire goes down to its lane, which heads back left, in its source's gap, and
    comes from its lane, from the right, in its target's gap).
    """

    gap: int
    key: int
    y_from: float
    y_to: float
    from_left: bool = True
    to_left: bool = False


def route(
    wires: Sequence[tuple[Point, Point]],
    steps: Sequence[Sequence[Step]],
    tracks: dict[int, Tracks],
    gap_start: dict[int, float],
) -> list[list[Point]]:
    """The polyline of each wire (from its output port to its input port).

    ``wires`` gives each wire's two ports; ``steps`` its way, gap by gap, in the order
    it runs; ``tracks`` each gap's tracks; ``gap_start`` the x where each gap begins.
    """
    out = []
    for (a, b), way in zip(wires, steps, strict=True):
        points = [a]
        for s in way:
            gap = tracks[s.gap]
            xs = [gap_start[s.gap] + TRACK * (t + 1) for t in gap.of.get(s.key, ())]
            if not xs:  # a level run straight through
                continue
            if len(xs) == 1:
                points += [(xs[0], s.y_from), (xs[0], s.y_to)]
                continue
            x_from = xs[0] if s.from_left else xs[1]
            x_to = xs[0] if s.to_left else xs[1]
            if x_from == x_to:
                points += [(x_from, s.y_from), (x_to, s.y_to)]
            else:
                y_mid = gap.mid[s.key]
                points += [(x_from, s.y_from), (x_from, y_mid), (x_to, y_mid), (x_to, s.y_to)]
        points.append(b)
        out.append(_simplify(points))
    return out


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


def _merged(segments: list[tuple[float, float, float]]) -> list[tuple[float, float, float]]:
    """Collinear segments ``(line, from, to)`` of one net joined where they overlap or touch."""
    out: list[tuple[float, float, float]] = []
    for line, lo, hi in sorted(segments):
        if out and out[-1][0] == line and lo <= out[-1][2]:
            out[-1] = (line, out[-1][1], max(out[-1][2], hi))
        else:
            out.append((line, lo, hi))
    return out


def crossings(polylines: Sequence[Sequence[Point]], nets: Sequence[object] | None = None) -> int:
    """How many points where two nets cross (a level run through a vertical one, inside both).

    Wires with the same ``nets`` entry (the same output port) are one tree: its
    segments are joined first, so a wire crossing a stretch several wires of one
    net share is one crossing, and a net does not cross itself. Orthogonal
    polylines only; a sweep over x, so ``n log n`` in the number of segments.
    """
    nets = list(nets) if nets is not None else list(range(len(polylines)))
    by_net: dict[object, tuple[list, list]] = {}
    for line, net in zip(polylines, nets, strict=True):
        level, upright = by_net.setdefault(net, ([], []))
        for (x0, y0), (x1, y1) in itertools.pairwise(line):
            if y0 == y1 and x0 != x1:
                level.append((y0, min(x0, x1), max(x0, x1)))
            elif x0 == x1 and y0 != y1:
                upright.append((x0, min(y0, y1), max(y0, y1)))
    events = []  # (x, kind, ...): at one x, level runs ending go first, then queries, then starts
    total = 0
    for level, upright in by_net.values():
        level[:], upright[:] = _merged(level), _merged(upright)
        for y, xa, xb in level:
            events.append((xb, 0, y))
            events.append((xa, 2, y))
        for x, ya, yb in upright:
            events.append((x, 1, ya, yb))
        # a net's own level runs across its own vertical ones are not crossings
        total -= sum(xa < x < xb and ya < y < yb for y, xa, xb in level for x, ya, yb in upright)
    events.sort(key=lambda e: (e[0], e[1]))
    active: list[float] = []
    for e in events:
        if e[1] == 0:
            del active[bisect_left(active, e[2])]
        elif e[1] == 2:
            insort(active, e[2])
        else:
            total += bisect_left(active, e[3]) - bisect_right(active, e[2])
    return total

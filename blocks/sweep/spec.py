"""What a sweep varies, what it measures and keeps: the ``sweep:`` section and ``--set`` values.

A sweep is the product of its **grid** dimensions (each a parameter taking a
list of values) and at most one **sample** dimension (every ``uniform`` and
``normal`` parameter drawn together, ``samples.n`` times)::

    sweep:
      parameters:
        ke: {logspace: [2, 5, 16]}     # 10**2 .. 10**5 N/m, 16 values (log10 exponents)
        m2: {linspace: [0.5, 3, 6]}    # 0.5 .. 3 kg, 6 values
        arm.be: [5, 10, 20]            # a plain list: these values ({values: [...]} too)
        theta_guess: {uniform: [0, 2]} # drawn, one value per sample
        noise_sd: {normal: [0.01, 0.002]}
      samples: {n: 64, method: sobol, seed: 1}   # random (default), lhs or sobol
      metrics:
        F_max: max(abs(arm.F[0]))
        xi_10: final(xi.y[0])
      keep: [arm.x]                    # signals kept in full (every decimate-th row)
      decimate: 10
      chunk: 256                       # members per chunk (one members run each)

Parameter names are the diagram's ``parameters:`` names or ``block.param``, as
``--set`` takes them. On the command line ``--set ke='{linspace: [500, 2000, 8]}'``
(a mapping with one of the keys of :data:`DIMENSION_KEYS`, in the file's value
syntax) is a dimension; it replaces the file's dimension of that name, and a
plain ``--set ke=1500`` removes it (ke is then fixed).

This module is plain data and numbers (numpy; scipy's qmc is imported when a
quasi-random sample is drawn): the diagram file's loader reads the section with
it (:mod:`blocks.diagram_file.sweep_section`), the planner expands it.
"""

from __future__ import annotations

import functools
import math
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

#: The keys of a swept parameter's mapping: grids, then distributions.
GRID_KEYS = ("linspace", "logspace", "values")
DISTRIBUTION_KEYS = ("uniform", "normal")
DIMENSION_KEYS = GRID_KEYS + DISTRIBUTION_KEYS
#: How the sample dimension is drawn: numpy's generator, or scipy.stats.qmc.
METHODS = ("random", "lhs", "sobol")
#: Members per chunk when neither the file nor the caller says.
DEFAULT_CHUNK = 256
#: Most members a sweep may have (and values a dimension), so that a typo cannot ask for 10^12.
MAX_MEMBERS = 100_000_000
#: Most points of a Latin hypercube (drawn whole: 8 MB per sampled parameter).
MAX_LHS = 1 << 20
#: The seed of the sample dimension when ``samples`` gives none (a sweep is reproducible).
DEFAULT_SEED = 0
#: The name of the sample dimension in the results.
SAMPLE = "sample"
#: The names the results' Dataset gives its own variables and dimensions (no metric takes one).
RESERVED = {
    "member": "dimension",
    "done": "variable",
    "error": "variable",
    "t": "time coordinate",
    SAMPLE: "dimension",
}

Path = tuple[Any, ...]
#: ``number(raw, path)``: a YAML value read as one finite number; SpecProblem otherwise.
ReadNumber = Callable[[Any, Path], float]


class SpecProblem(Exception):
    """A mistake in a sweep value at ``path`` (relative to the value read)."""

    def __init__(self, message: str, path: Path = ()) -> None:
        super().__init__(message)
        self.message = message
        self.path = path


@dataclass(frozen=True)
class Grid:
    """A grid dimension: parameter ``name`` takes each of its values in turn.

    The values are ``listed`` (a list, ``{values: [...]}``) or ``spaced``:
    ``(kind, start, stop, count)`` with kind ``linspace`` or ``logspace``,
    computed one at a time by :meth:`at` exactly as numpy's ``linspace`` /
    ``logspace`` give them, so that a grid of 10^8 values takes no memory.
    ``written`` is how the file or the command line gave it (``{linspace: [500,
    2000, 8]}``); ``where`` is its location (``FILE:LINE:COLUMN`` or ``--set ...``).
    """

    name: str
    listed: tuple[float, ...] = ()
    written: str = ""
    where: str = field(default="", compare=False)
    spaced: tuple[str, float, float, int] | None = None

    @property
    def size(self) -> int:
        return self.spaced[3] if self.spaced else len(self.listed)

    @property
    def values(self) -> tuple[float, ...]:
        """Every value (made here: for grids of a size to hold; the planner uses :meth:`at`)."""
        return tuple(float(v) for v in self.at(np.arange(self.size)))

    def at(self, index: np.ndarray) -> np.ndarray:
        """The values at ``index`` (integers from 0 to size - 1), as floats."""
        index = np.asarray(index)
        if self.spaced is None:
            return np.asarray(self.listed, dtype=float)[index]
        kind, start, stop, count = self.spaced
        spots = index.astype(float)
        if count == 1:
            exponents = np.full(spots.shape, start)
        else:  # numpy's linspace, term by term: start + i * step, the last one stop exactly
            div = count - 1
            step = (stop - start) / div
            exponents = (spots / div * (stop - start) if step == 0 else spots * step) + start
            exponents = np.where(spots == div, stop, exponents)
        return 10.0**exponents if kind == "logspace" else exponents

    def describe(self) -> dict[str, Any]:
        """The grid as JSON-ready data: its listed values, or how they are spaced."""
        if self.spaced is None:
            return {"name": self.name, "values": list(self.listed)}
        kind, start, stop, count = self.spaced
        return {"name": self.name, kind: [start, stop, count]}


@dataclass(frozen=True)
class Distribution:
    """A parameter drawn in the sample dimension: ``uniform`` on [a, b) or ``normal`` (a, sd b)."""

    name: str
    kind: str
    a: float
    b: float
    where: str = field(default="", compare=False)

    def from_unit(self, u: np.ndarray) -> np.ndarray:
        """The values for uniform numbers ``u`` in [0, 1) (the inverse CDF)."""
        if self.kind == "uniform":
            return self.a + u * (self.b - self.a)
        from scipy.special import ndtri

        tiny = np.finfo(float).tiny  # a quasi-random 0 would be -inf
        return self.a + self.b * ndtri(np.clip(u, tiny, 1.0 - np.finfo(float).epsneg))


@dataclass(frozen=True)
class Samples:
    """How the sample dimension is drawn: ``n`` points by ``method`` from ``seed``."""

    n: int
    method: str = "random"
    seed: int = DEFAULT_SEED


@dataclass(frozen=True)
class SweepSpec:
    """A sweep: its dimensions, metrics (name -> expression text), kept signals, chunking.

    ``keep`` lists whole output ports ``block.port``; ``decimate`` keeps every
    n-th row of them (t = 0 is always kept); ``chunk`` is members per chunk.
    """

    grids: tuple[Grid, ...] = ()
    distributions: tuple[Distribution, ...] = ()
    samples: Samples | None = None
    metrics: tuple[tuple[str, str], ...] = ()
    keep: tuple[str, ...] = ()
    decimate: int = 1
    chunk: int = DEFAULT_CHUNK

    @property
    def names(self) -> list[str]:
        """The swept parameters: grid dimensions in order, then the sampled ones."""
        return [g.name for g in self.grids] + [d.name for d in self.distributions]

    @property
    def sample_count(self) -> int | None:
        """Points of the sample dimension (None: there is none)."""
        return self.samples.n if self.distributions and self.samples else None

    @property
    def members(self) -> int:
        """Members of the sweep: the product of every dimension's size (1 with none)."""
        sizes = [g.size for g in self.grids] + [self.sample_count or 1]
        return math.prod(sizes)

    def with_dimensions(self, dimensions: Sequence[Grid | Distribution]) -> SweepSpec:
        """This sweep with ``dimensions`` added, each replacing the one of its name."""
        given = {d.name for d in dimensions}
        grids = [g for g in self.grids if g.name not in given]
        dists = [d for d in self.distributions if d.name not in given]
        grids += [d for d in dimensions if isinstance(d, Grid)]
        dists += [d for d in dimensions if isinstance(d, Distribution)]
        return replace(self, grids=tuple(grids), distributions=tuple(dists))

    def without(self, names: Sequence[str]) -> SweepSpec:
        """This sweep with the dimensions of ``names`` removed (they are fixed by an override)."""
        grids = tuple(g for g in self.grids if g.name not in names)
        dists = tuple(d for d in self.distributions if d.name not in names)
        return replace(self, grids=grids, distributions=dists)

    def draw(self) -> dict[str, np.ndarray]:
        """The sample dimension's values of each sampled parameter (``samples.n`` each)."""
        return self.draw_rows(0, (self.samples or Samples(1)).n if self.distributions else 0)

    def draw_rows(self, first: int, count: int) -> dict[str, np.ndarray]:
        """Points ``first`` .. ``first + count - 1`` of the sample dimension, per sampled
        parameter: the same numbers as those rows of :meth:`draw`, made alone."""
        if not self.distributions:
            return {}
        u = unit_rows(self.samples or Samples(1), len(self.distributions), first, count)
        return {d.name: d.from_unit(u[:, j]) for j, d in enumerate(self.distributions)}

    def problems(self) -> list[tuple[str, Grid | Distribution | None]]:
        """What is wrong with the sweep as a whole: ``(message, the dimension concerned)``."""
        found: list[tuple[str, Grid | Distribution | None]] = []
        if self.distributions and self.samples is None:
            d = self.distributions[0]
            found.append(
                (f"sweep {d.name}: a {d.kind} parameter is drawn: give samples: {{n: ...}}", d)
            )
        if self.members > MAX_MEMBERS:
            first = (self.grids or self.distributions or (None,))[0]
            found.append((f"the sweep has {self.members} members, more than {MAX_MEMBERS}", first))
        lhs = self.samples is not None and self.samples.method == "lhs"
        if self.distributions and lhs and self.samples.n > MAX_LHS:
            found.append(
                (
                    f"samples: a Latin hypercube is drawn whole: at most {MAX_LHS} points, "
                    f"got {self.samples.n} (sobol or random draw any number a chunk at a time)",
                    self.distributions[0],
                )
            )
        return found

    def describe(self) -> dict[str, Any]:
        """The sweep as JSON-ready data (for a plan's fingerprint and the results' attributes)."""
        return {
            "grids": [g.describe() for g in self.grids],
            "distributions": [
                {"name": d.name, "kind": d.kind, "a": d.a, "b": d.b} for d in self.distributions
            ],
            "samples": None if self.samples is None else vars(self.samples).copy(),
            "metrics": dict(self.metrics),
            "keep": list(self.keep),
            "decimate": self.decimate,
            "chunk": self.chunk,
        }


def unit_sample(samples: Samples, d: int) -> np.ndarray:
    """``samples.n`` points in [0, 1)^d: numpy's generator, or Latin hypercube / Sobol.

    The same ``samples`` give the same points. Sobol points are balanced when
    ``n`` is a power of 2 (scipy warns otherwise; the points are still Sobol's).
    """
    return unit_rows(samples, d, 0, samples.n)


def unit_rows(samples: Samples, d: int, first: int, count: int) -> np.ndarray:
    """Rows ``first`` .. ``first + count - 1`` of :func:`unit_sample`, in memory of
    ``count`` rows: numpy's generator advanced past ``first * d`` numbers at once, Sobol's
    sequence stepped on from the rows drawn last (consecutive chunks cost their own rows);
    a Latin hypercube is drawn whole (at most :data:`MAX_LHS` points, kept for the next
    chunk)."""
    if samples.method == "random":
        generator = np.random.PCG64(samples.seed)  # what np.random.default_rng(seed) uses
        generator.advance(first * d)  # one 64-bit number per float64
        return np.random.Generator(generator).random((count, d))
    if samples.method == "lhs":
        return _latin_hypercube(samples, d)[first : first + count]
    return _sobol_rows(samples, d, first, count)


#: The Sobol engine of the last rows drawn, and where it stands: the rows of consecutive
#: chunks are drawn on from there (scipy's fast-forward steps through every skipped point).
_sobol_cursor: dict[tuple[Samples, int], tuple[Any, int]] = {}


def _sobol_rows(samples: Samples, d: int, first: int, count: int) -> np.ndarray:
    from scipy.stats import qmc

    engine, position = _sobol_cursor.pop((samples, d), (None, 0))
    with warnings.catch_warnings():  # "the balance properties of Sobol' points require n = 2^m"
        warnings.simplefilter("ignore", UserWarning)
        if engine is None or first < position:
            engine = qmc.Sobol(d, scramble=True, rng=np.random.default_rng(samples.seed))
            position = 0
        if first > position:
            engine.fast_forward(first - position)
        rows = engine.random(count)
    _sobol_cursor.clear()  # one sweep's engine at a time
    _sobol_cursor[(samples, d)] = (engine, first + count)
    return rows


@functools.lru_cache(maxsize=2)
def _latin_hypercube(samples: Samples, d: int) -> np.ndarray:
    from scipy.stats import qmc

    points = qmc.LatinHypercube(d, rng=np.random.default_rng(samples.seed)).random(samples.n)
    points.flags.writeable = False
    return points


def read_dimension(name: str, raw: Any, number: ReadNumber, where: str = "") -> Grid | Distribution:
    """The dimension of parameter ``name`` written as ``raw`` (a list, or a one-key mapping).

    ``number(value, path)`` reads one number (an expression of the diagram's
    parameters, in the file). SpecProblem with the path of the mistake.
    """
    if isinstance(raw, list):
        return _values(name, raw, number, (), where, _text(raw))
    if not isinstance(raw, Mapping):
        raise SpecProblem(
            "a swept parameter is a list of values or one of {linspace: [a, b, n]}, "
            "{logspace: [a, b, n]}, {values: [...]}, {uniform: [lo, hi]}, {normal: [mean, sd]}"
        )
    keys = [k for k in raw if k in DIMENSION_KEYS]
    if len(raw) != 1 or len(keys) != 1:
        given = ", ".join(map(str, raw)) or "nothing"
        raise SpecProblem(f"give one of {', '.join(DIMENSION_KEYS)} (got {given})")
    key = keys[0]
    args = raw[key]
    written = f"{{{key}: {_text(args)}}}"
    if key == "values":
        if not isinstance(args, list):
            raise SpecProblem("values: give a list of numbers", (key,))
        return _values(name, args, number, (key,), where, written)
    wanted = {"linspace": 3, "logspace": 3, "uniform": 2, "normal": 2}[key]
    shape = {
        "linspace": "[start, stop, count]",
        "logspace": "[start, stop, count] (log10 exponents: 10**start .. 10**stop)",
        "uniform": "[low, high]",
        "normal": "[mean, standard deviation]",
    }[key]
    if not isinstance(args, list) or len(args) != wanted:
        raise SpecProblem(f"{key} is {shape}", (key,))
    if key in DISTRIBUTION_KEYS:
        a, b = (number(v, (key, i)) for i, v in enumerate(args))
        if key == "uniform" and not a < b:
            raise SpecProblem(f"uniform: the low end must be below the high end, got {a:g}, {b:g}")
        if key == "normal" and not b > 0:
            raise SpecProblem(f"normal: the standard deviation must be positive, got {b:g}")
        return Distribution(name, key, a, b, where)
    start, stop = number(args[0], (key, 0)), number(args[1], (key, 1))
    count = _count(args[2], (key, 2))
    if key == "logspace" and max(abs(start), abs(stop)) > 300:
        raise SpecProblem(
            f"logspace takes log10 exponents (10**start .. 10**stop), got {start:g} and "
            f"{stop:g}; for 100 .. 100000 write {{logspace: [2, 5, n]}}",
            (key,),
        )
    return Grid(name, (), written, where, spaced=(key, start, stop, count))


def _values(name: str, raw: list, number: ReadNumber, base: Path, where: str, written: str) -> Grid:
    if not raw:
        raise SpecProblem("give at least one value", base)
    if len(raw) > MAX_MEMBERS:
        raise SpecProblem(f"more than {MAX_MEMBERS} values", base)
    values = []
    for i, v in enumerate(raw):
        if isinstance(v, list | Mapping):
            raise SpecProblem("a swept value is one number", (*base, i))
        values.append(number(v, (*base, i)))
    return Grid(name, tuple(values), written, where)


def _count(raw: Any, path: Path) -> int:
    whole = isinstance(raw, int) or (isinstance(raw, float) and raw.is_integer())
    if isinstance(raw, bool) or not whole or not 1 <= raw <= MAX_MEMBERS:
        raise SpecProblem(f"the count is a whole number from 1 to {MAX_MEMBERS}, got {raw!r}", path)
    return int(raw)


def plain_number(raw: Any, path: Path) -> float:
    """A number written as one (no expressions): the default ``number`` of read_dimension."""
    if isinstance(raw, bool) or not isinstance(raw, int | float) or not math.isfinite(raw):
        raise SpecProblem(f"give a finite number, got {raw!r}", path)
    return float(raw)


def is_dimension(data: Any) -> bool:
    """Whether a ``--set`` value (as YAML data) is a swept dimension rather than a value."""
    return isinstance(data, Mapping) and any(k in DIMENSION_KEYS for k in data)


def _text(data: Any) -> str:
    """YAML data as the file would write it, short: ``[500, 2000, 8]``."""
    if isinstance(data, list):
        return "[" + ", ".join(_text(v) for v in data) + "]"
    if isinstance(data, Mapping):
        return "{" + ", ".join(f"{k}: {_text(v)}" for k, v in data.items()) + "}"
    return f"{data:g}" if isinstance(data, float) else str(data)

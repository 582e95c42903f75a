"""What a chunk's members run keeps of its recorded rows, taken block by block as it runs.

:class:`ChunkRows` is the consumer of the chunk's recorder
(:meth:`Simulator.run(consumers=...) <blocks.engine.simulator.Simulator.run>`):
the run hands it each block of rows (a chunk of ticks, all members) and keeps
none itself. Each metric takes one of two paths (:func:`metric_paths`):

* **online** (:class:`~blocks.sweep.reducers.OnlineMetric`): its reductions
  update a few numbers per member with each block, and the block is dropped;
* **stored**: the signals it reads are kept, every row, and
  :func:`~blocks.sweep.metrics.evaluate_metric` reduces them at the end, as a
  whole run's signals (``rise_time``, ``settling_time``, a reduction of a
  reduction: :func:`~blocks.sweep.reducers.stored_reason`).

Kept signals (``keep``) keep every ``decimate``-th row as the rows come. So a
chunk whose metrics are all online holds one block of rows at a time, whatever
the duration.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from blocks.expressions import Expression, ExpressionError
from blocks.sweep.metrics import (
    evaluate_metric,
    parameter_names,
    per_member,
    signal_names,
    signal_references,
)
from blocks.sweep.reducers import OnlineMetric, stored_reason

#: A metric's path (see the module's docstring).
ONLINE, STORED = "online", "stored"


def metric_paths(metrics: Mapping[str, Expression]) -> dict[str, str]:
    """Each metric's path: ``"online"``, or ``"stored: "`` and why it cannot be online."""
    paths = {}
    for name, expression in metrics.items():
        reason = stored_reason(expression)
        paths[name] = ONLINE if reason is None else f"{STORED}: {reason}"
    return paths


class ChunkRows:
    """The metrics and kept rows of a members run, from its rows as they come.

    ``signals`` lists the recorder's signals (``block.port``) with their widths, in
    the order of its columns; ``parameters`` are the diagram's (numbers, or
    ``Members``), ``members`` the run's count (1 for a single run). Call it with
    each block of rows (times in s, rows (T, n) or members x T x n), then read
    :meth:`metrics` and :meth:`kept`.
    """

    def __init__(
        self,
        signals: Sequence[tuple[str, int]],
        metrics: Mapping[str, Expression],
        parameters: Mapping[str, Any],
        members: int,
        keep: Sequence[str] = (),
        decimate: int = 1,
    ) -> None:
        self.members = members
        self.metric_names = list(metrics)
        self.parameters = parameters
        self.columns: dict[str, tuple[int, int]] = {}
        start = 0
        for name, width in signals:
            self.columns[name] = (start, width)
            start += width
        self.failed: dict[str, str] = {}
        self.online: dict[str, OnlineMetric] = {}
        self.stored: dict[str, Expression] = {}
        for name, expression in metrics.items():
            if stored_reason(expression) is not None:
                self.stored[name] = expression
                continue
            problem = self._problem(expression)
            if problem is not None:
                self.failed[name] = problem
                continue
            self.online[name] = OnlineMetric(
                expression, self._columns_of(expression), self._parameters_of(expression), members
            )
        whole = set().union(*(signal_names(e) for e in self.stored.values()))
        self._whole = {name: [] for name in self.columns if name in whole}
        self._times: list[np.ndarray] = []
        self.keep = tuple(keep)
        self.decimate = decimate
        self._kept: dict[str, list[np.ndarray]] = {name: [] for name in self.keep}
        self.rows = 0

    def _problem(self, expression: Expression) -> str | None:
        """The message of the stored path's evaluation for rows of these widths, if it fails
        (an undefined name, a component that does not exist, ...): the same for any rows."""
        rows = {name: np.zeros((self.members, 1, w)) for name, (_lo, w) in self.columns.items()}
        try:
            evaluate_metric(expression, rows, np.zeros(1), self.parameters, self.members)
        except ExpressionError as exc:
            return exc.message
        return None

    def _columns_of(self, expression: Expression) -> dict[str, int]:
        return {
            text: self.columns[signal][0] + (component or 0)
            for text, (signal, component) in signal_references(expression).items()
        }

    def _parameters_of(self, expression: Expression) -> dict[str, Any]:
        return {
            name: per_member(self.parameters[name], self.members)
            for name in parameter_names(expression)
            if name in self.parameters
        }

    def __call__(self, t: np.ndarray, rows: np.ndarray) -> None:
        """Take the rows at times ``t`` (s)."""
        rows = rows[None] if rows.ndim == 2 else rows
        for name, metric in list(self.online.items()):
            try:
                metric.update(t, rows)
            except ExpressionError as exc:
                self.failed[name] = exc.message
                del self.online[name]
        if self._whole:
            self._times.append(np.array(t))
            for name, blocks in self._whole.items():
                lo, width = self.columns[name]
                blocks.append(rows[:, :, lo : lo + width].copy())
        if self.keep:
            first = -self.rows % self.decimate
            for name in self.keep:
                lo, width = self.columns[name]
                self._kept[name].append(rows[:, first :: self.decimate, lo : lo + width].copy())
        self.rows += len(t)

    def metrics(self) -> tuple[dict[str, np.ndarray], dict[str, str]]:
        """Each metric's value per member, and the message of each that could not be had
        (NaN for every member), as :func:`~blocks.sweep.metrics.evaluate_metrics` gives them."""
        values: dict[str, np.ndarray] = {}
        failed = dict(self.failed)
        whole = {name: self._joined(name, blocks) for name, blocks in self._whole.items()}
        t = np.concatenate(self._times) if self._times else np.zeros(0)
        for name in self.metric_names:
            values[name] = np.full(self.members, np.nan)
            if name in failed:
                continue
            try:
                if name in self.online:
                    values[name] = self.online[name].value()
                else:
                    values[name] = evaluate_metric(
                        self.stored[name], whole, t, self.parameters, self.members
                    )
            except ExpressionError as exc:
                failed[name] = exc.message
        return values, failed

    def kept(self) -> dict[str, np.ndarray]:
        """Each kept signal's rows (every ``decimate``-th), members x rows x width."""
        return {name: self._joined(name, blocks) for name, blocks in self._kept.items()}

    def _joined(self, name: str, blocks: list[np.ndarray]) -> np.ndarray:
        if not blocks:
            return np.zeros((self.members, 0, self.columns[name][1]))
        return np.concatenate(blocks, axis=1)

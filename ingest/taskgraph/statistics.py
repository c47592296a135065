"""What a task's learning keeps between two learns, so that one more demonstration costs its own
share and not the whole task's again (paper section III.B, learned incrementally).

:func:`~ingest.taskgraph.model.learn` is a function of all the demonstrations of a task, but most of
it is a sum or a map over them: every demonstration's steps (its occurrences named, paired and told
apart), their harmonised ids, and its share of the pairwise counts (``before[i, j]``: demonstrations
in which node i starts before node j; ``both[i, j]``: demonstrations with both). A
:class:`TaskStatistics` passed to ``learn(..., statistics=s)`` keeps those per demonstration and the
count matrices as running sums: a demonstration added or dropped since the last learn adds or
subtracts its O(n_d^2) share; the others are looked up. What depends on the whole task (primitive
names, which primitives have context ids, which ids repeat) is recomputed each time from the per-
demonstration pieces; when it changes, the pieces that depend on it are recomputed, so the result
is always exactly that of a learn from scratch (``tests/ingest/taskgraph/test_statistics.py``
checks it on random sequences of uploads, replaces and deletes).

Entries are keyed by the identity of the inputs they were made from (the occurrence and pair lists
the ingestor keeps per demonstration version), holding a reference to them, so an entry can never
be taken for another demonstration's.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Hashable
from typing import Any

import numpy as np

from ingest.semantic.skill_library import LibrarySums
from ingest.taskgraph.temporal import TemporalSums

__all__ = ["TaskStatistics", "demo_counts"]


def demo_counts(times: list[float]) -> tuple[np.ndarray, np.ndarray]:
    """One demonstration's share of the pairwise counts of its own nodes (in sequence order).

    Parameters
    ----------
    times : list of float
        The start time (or position) of each of its nodes.

    Returns
    -------
    before : numpy.ndarray
        int64 (k, k): 1 where the row's node starts strictly before the column's.
    both : numpy.ndarray
        int64 (k, k): all ones (both nodes are in this demonstration).

    Notes
    -----
    O(k^2) for k nodes; summed over the demonstrations these are
    :func:`~ingest.taskgraph.precedence.before_counts` of the position array.

    Examples
    --------
    >>> before, both = demo_counts([0.0, 2.0, 1.0])
    >>> before.tolist()
    [[0, 1, 1], [0, 0, 0], [0, 1, 0]]
    """
    t = np.asarray(times, dtype=float)
    before = (t[:, None] < t[None, :]).astype(np.int64)
    return before, np.ones_like(before)


class TaskStatistics:
    """The per-demonstration pieces and running count sums of one task's learning.

    Give the same instance to every :func:`~ingest.taskgraph.model.learn` of the task (the
    ingestor keeps one per task); a learn with a fresh instance, or with none, is the full re-learn.

    Attributes
    ----------
    learns : int
        Learns served.
    recomputed : int
        Per-demonstration pieces computed (not found from an earlier learn), over all learns.

    Examples
    --------
    >>> s = TaskStatistics()
    >>> ids, times = ["a", "b"], [0.0, 1.0]
    >>> before, both = s.counts([(ids, times)], ["b", "a"])
    >>> before.tolist(), both.tolist()
    ([[0, 0], [1, 0]], [[1, 1], [1, 1]])
    """

    def __init__(self) -> None:
        self.learns = 0
        self.recomputed = 0
        self._memo: dict[tuple[str, Hashable], tuple[tuple[Any, ...], Any]] = {}
        self._used: set[tuple[str, Hashable]] = set()
        self._shared: dict[str, Any] = {}
        self._variants: dict[str, TaskStatistics] = {}
        self._library: LibrarySums | None = None
        self._temporal: TemporalSums | None = None
        self._col: dict[str, int] = {}  # node id -> row/column of the running sums
        self._before = np.zeros((0, 0), dtype=np.int64)
        self._both = np.zeros((0, 0), dtype=np.int64)
        self._counted: Counter[tuple[tuple[str, ...], tuple[float, ...]]] = Counter()  # contribution -> multiplicity

    def library(self) -> LibrarySums:
        """The running sums of the task's skill library (:class:`~ingest.semantic.skill_library.LibrarySums`),
        kept apart from the task model's.

        Returns
        -------
        LibrarySums
            Made on first use, then the same object.
        """
        if self._library is None:
            self._library = LibrarySums()
        return self._library

    def temporal(self) -> TemporalSums:
        """The running sums of the task's temporal model (:class:`~ingest.taskgraph.temporal.TemporalSums`).

        Returns
        -------
        TemporalSums
            Made on first use, then the same object.
        """
        if self._temporal is None:
            self._temporal = TemporalSums()
        return self._temporal

    def variant(self, key: str) -> TaskStatistics:
        """The statistics of one variant of the task (its own demonstrations, pieces and sums).

        Parameters
        ----------
        key : str
            The variant id (:func:`~ingest.taskgraph.variants.learn_variants`).

        Returns
        -------
        TaskStatistics
            Made on first use, then the same object.
        """
        return self._variants.setdefault(key, TaskStatistics())

    # -- per-demonstration pieces ---------------------------------------------------------------

    def shared(self, kind: str, value: Any) -> Any:
        """``value``, or the equal value of that kind an earlier learn gave, as the same object (so
        the pieces made from it are found by identity).

        Parameters
        ----------
        kind : str
            What the value is (``"names"``, ``"contextual"``, ...).
        value : Any
            A task-level value, compared by equality once per learn.

        Returns
        -------
        Any
            The kept object when equal, else ``value`` (kept from now on).
        """
        old = self._shared.get(kind)
        if old is not None and old == value:
            return old
        self._shared[kind] = value
        return value

    def piece(self, kind: str, inputs: tuple[Any, ...], make: Callable[[], Any],
              valid: Callable[[Any], bool] | None = None) -> Any:
        """``make()``, or what it gave in an earlier learn for the very same ``inputs``.

        Parameters
        ----------
        kind : str
            What the piece is (``"steps"``, ``"harmonised"``, ...).
        inputs : tuple
            The objects the piece is a function of, compared by identity and kept (so an id cannot
            be reused by another object); task-level values go through :meth:`shared` first.
        make : callable
            Computes the piece from ``inputs``.
        valid : callable, optional
            Whether a kept piece still holds (for what it depends on that is compared by value,
            not identity: a demonstration's node ids); a kept piece it refuses is made again.

        Returns
        -------
        Any
            The piece.
        """
        key = (kind, id(inputs[0]))
        self._used.add(key)
        hit = self._memo.get(key)
        # ``==`` of the tuples takes identical items as equal without looking into them (C-level);
        # items equal but not identical also give the same piece: ``make`` is a function of them
        if hit is not None and hit[0] == inputs and (valid is None or valid(hit[1])):
            return hit[1]
        self.recomputed += 1
        value = make()
        self._memo[key] = (inputs, value)
        return value

    def finish(self) -> None:
        """End a learn: forget the pieces it did not use (demonstrations gone or renamed)."""
        self.learns += 1
        for key in self._memo.keys() - self._used:  # the set difference in C, the loop over the stale only
            del self._memo[key]
        self._used = set()

    # -- running sums -----------------------------------------------------------------------------

    def counts(self, demos: list[tuple[list[str], list[float]]], nodes: list[str]) -> tuple[np.ndarray, np.ndarray]:
        """``before`` and ``both`` over ``nodes`` for the demonstrations ``demos``: the running sums,
        updated by the shares of the demonstrations added and dropped since the last call.

        Parameters
        ----------
        demos : list of (list of str, list of float)
            Each demonstration's node ids (no repeats) and their start times.
        nodes : list of str
            The row and column order wanted; must contain every id of ``demos``.

        Returns
        -------
        before, both : numpy.ndarray
            int64 (n, n), equal to :func:`~ingest.taskgraph.precedence.before_counts` of the
            positions of ``demos`` over ``nodes``.

        Notes
        -----
        O(n^2 + sum of n_d^2 over the demonstrations added or dropped) plus O(total length) to
        tell which those are (hashing, counting and set operations in C, no Python loop per
        demonstration).
        """
        want = Counter((tuple(ids), tuple(times)) for ids, times in demos)
        # what changed, as set operations on the items (C-level): the loop runs over the changes only
        for key in {key for key, _ in want.items() ^ self._counted.items()}:
            self._add(key, want.get(key, 0) - self._counted.get(key, 0))
        self._counted = want
        idx = np.fromiter((self._col[v] for v in nodes), dtype=np.int64, count=len(nodes))
        sub = np.ix_(idx, idx)
        return self._before[sub].copy(), self._both[sub].copy()

    def _add(self, key: tuple[tuple[str, ...], tuple[float, ...]], times: int) -> None:
        ids, t = key
        for v in ids:
            if v not in self._col:
                self._col[v] = len(self._col)
        n = len(self._col)
        if n > self._before.shape[0]:
            size = max(n, 2 * self._before.shape[0])
            for name in ("_before", "_both"):
                grown = np.zeros((size, size), dtype=np.int64)
                old = getattr(self, name)
                grown[:old.shape[0], :old.shape[1]] = old
                setattr(self, name, grown)
        before, both = demo_counts(list(t))
        idx = np.fromiter((self._col[v] for v in ids), dtype=np.int64, count=len(ids))
        sub = np.ix_(idx, idx)
        self._before[sub] += times * before
        self._both[sub] += times * both

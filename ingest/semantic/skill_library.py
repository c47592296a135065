"""The semantic model of a task: its skill library (paper section III.C).

Input: per demonstration its occurrences (``ingest.semantic.occurrences``), cooperative pairs with Allen
relation and prior/meantime constraint (``ingest.semantic.pairs``) and resampled wrist paths
(``ingest.semantic.trajectories``). Output, aggregated over every demonstration of the task:

- one **primitive** per (role, motion, object), named by ``ingest.semantic.names.primitive_names``, with
  its occurrences, count, mean/min/max duration and representative trajectory (mean and std of the
  occurrences' resampled paths);
- one **cooperative pair** per (main primitive, assistive primitive sequence), with the majority
  constraint, the most common Allen relation and its support: in how many demonstrations the
  constraint held (``prior_support`` / ``meantime_support`` for each).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from ingest.formats import ObjectInfo
from ingest.semantic.names import Key, primitive_names
from ingest.semantic.occurrences import Occurrence
from ingest.semantic.pairs import Pair
from ingest.semantic.running_stats import ExactMoments, Extremes

__all__ = ["ACTION_TYPES", "DemoFacts", "LibrarySums", "Primitive", "PairStats", "SkillLibrary", "skill_library"]

#: Action type per role: the paper's main and assistive actions (section III.C.1), and the joint
#: actions of both agents (handovers) that its semantic model mentions (section III.C.2).
ACTION_TYPES = {"main": "main action", "assistant": "assistive action", "joint": "joint action"}


@dataclass
class DemoFacts:
    """What one demonstration contributes to its task's skill library.

    Attributes
    ----------
    demo_id, task : str
        Ids.
    occurrences : list of Occurrence
        :func:`~ingest.semantic.occurrences.extract_occurrences`.
    pairs : list of Pair
        :func:`~ingest.semantic.pairs.find_pairs`.
    objects : dict of str to ObjectInfo
        The demonstration's object catalogue.
    paths : dict of str to numpy.ndarray
        Occurrence id -> resampled (n, 3) wrist path (:func:`~ingest.semantic.trajectories.resample`);
        empty for a ``segments/1`` upload.
    """

    demo_id: str
    task: str
    occurrences: list[Occurrence]
    pairs: list[Pair]
    objects: dict[str, ObjectInfo]
    paths: dict[str, np.ndarray] = field(default_factory=dict)  # occurrence id -> resampled (n, 3)


@dataclass
class Primitive:
    """One action primitive of a task: a (role, motion, object) over all its demonstrations.

    Attributes
    ----------
    name : str
        :func:`~ingest.semantic.names.primitive_names`.
    role, motion, object : str
        Its key.
    action_type : str
        :data:`ACTION_TYPES` of the role.
    occurrences : frozenset of (str, str)
        (demo id, occurrence id) of every occurrence.
    mean_duration, min_duration, max_duration : float
        Seconds over the occurrences; the mean correctly rounded from an exact sum
        (:class:`~ingest.semantic.running_stats.ExactMoments`).
    mean_path, std_path : numpy.ndarray or None
        The representative trajectory (:func:`~ingest.semantic.trajectories.mean_and_std`).
    paths : int
        How many occurrences had a trajectory.
    """

    name: str
    role: str
    motion: str
    object: str
    action_type: str
    occurrences: frozenset[tuple[str, str]]  # (demo id, occurrence id)
    mean_duration: float
    min_duration: float
    max_duration: float
    mean_path: np.ndarray | None = None
    std_path: np.ndarray | None = None
    paths: int = 0  # occurrences with a trajectory

    @property
    def count(self) -> int:
        """Number of occurrences over all demonstrations."""
        return len(self.occurrences)


@dataclass
class PairStats:
    """One cooperative pair of a task, aggregated over the demonstrations where it was observed.

    Keyed by the main primitive and the assistive primitive sequence.

    Attributes
    ----------
    main : str
        Main primitive name.
    assistive : tuple of str
        Assistive primitive names, in time order.
    constraint : str or None
        ``prior`` or ``meantime``, whichever held in more demonstrations (meantime on a tie);
        None when neither ever held.
    allen : str
        The most common Allen relation over the observations (alphabetically first on a tie).
    support : int
        Demonstrations in which ``constraint`` held.
    prior_support, meantime_support : int
        Demonstrations in which each held.
    demonstrations : list of str
        Where the pair was observed, sorted.
    relations : dict of str to int
        Observations per Allen relation.
    """

    main: str
    assistive: tuple[str, ...]  # in time order
    constraint: str | None  # the one that held in most demonstrations; meantime wins a tie
    allen: str  # most common relation over observations
    support: int  # demonstrations in which ``constraint`` held
    prior_support: int
    meantime_support: int
    demonstrations: list[str]  # where the pair was observed
    relations: dict[str, int] = field(default_factory=dict)


@dataclass
class SkillLibrary:
    """The semantic model of a task (paper section III.C.2): its primitives, cooperative pairs and
    objects, the robot's skill library.

    Attributes
    ----------
    task : str
        The task id.
    demo_ids : list of str
        Sorted.
    names : dict
        Primitive name per (role, motion, object) key.
    primitives : dict of str to Primitive
        By name, sorted.
    pairs : list of PairStats
        Sorted by (main, assistive).
    objects : dict of str to ObjectInfo
        Every object of the demonstrations (first description by demo id wins).
    """

    task: str
    demo_ids: list[str]
    names: dict[Key, str]
    primitives: dict[str, Primitive]
    pairs: list[PairStats]
    objects: dict[str, ObjectInfo]


def skill_library(task: str, demos: list[DemoFacts], statistics: LibrarySums | None = None) -> SkillLibrary:
    """The skill library of one task, aggregated over its demonstrations.

    Parameters
    ----------
    task : str
        The task id.
    demos : list of DemoFacts
        Every demonstration of the task (distinct demo ids).
    statistics : LibrarySums, optional
        The running sums an earlier call for the task kept
        (``ingest.taskgraph.statistics.TaskStatistics.library()``): only the demonstrations added,
        dropped or changed since are counted in or out; the same library either way (the full
        computation is the same sums from nothing).

    Returns
    -------
    SkillLibrary

    Raises
    ------
    KeyError
        If an occurrence has a role outside :data:`ACTION_TYPES`.
    ValueError
        Two demonstrations with one demo id.

    Notes
    -----
    From scratch: O(n + P + k s) for n occurrences, P observed pairs and k paths of s samples.
    With ``statistics``: O(m) identity checks for m demonstrations, plus the shares of the
    demonstrations that changed, plus O(primitives + pairs) (and a copy of the link sets of the
    primitives and pairs that changed). The paper's semantic model stores the primitives'
    properties, the objects and the constraints between demonstrators (section III.C);
    aggregating observations into supports and a majority constraint is ours.

    Examples
    --------
    Two demonstrations in which the top is held while leg 1 is screwed:

    >>> from ingest.semantic.occurrences import Occurrence
    >>> from ingest.semantic.pairs import find_pairs
    >>> def facts(demo_id, shift):
    ...     occ = [Occurrence("o0", "assistant", "hold", "table_top", shift, shift + 3.0),
    ...            Occurrence("o1", "main", "screw", "table_leg1", shift + 0.5, shift + 2.5, target="table_top")]
    ...     return DemoFacts(demo_id, "lack", occ, find_pairs(occ), {})
    >>> lib = skill_library("lack", [facts("d1", 0.0), facts("d2", 1.0)])
    >>> [(p.name, p.action_type, p.count) for p in lib.primitives.values()]
    [('hold_table_top', 'assistive action', 2), ('screw_table_leg1', 'main action', 2)]
    >>> pair = lib.pairs[0]
    >>> pair.main, pair.assistive, pair.constraint, pair.allen, pair.support
    ('screw_table_leg1', ('hold_table_top',), 'meantime', 'contains', 2)
    """
    sums = statistics if statistics is not None else LibrarySums()
    sums.update(demos)
    return sums.library(task)


#: One demonstration's share of its library: per primitive name (key, occurrence ids, durations,
#: stacked paths or None), its pairs as (pair key, Allen relation, constraint), its keys, its objects.
_Share = tuple[dict[str, tuple[Key, tuple[str, ...], np.ndarray, np.ndarray | None]],
               list[tuple[tuple[str, tuple[str, ...]], str, str | None]], frozenset[Key], dict[str, ObjectInfo]]


def _share(d: DemoFacts, names: dict[Key, str]) -> _Share:
    """One demonstration's share of the library (see :data:`_Share`), in occurrence order."""
    grouped: dict[str, tuple[Key, list[str], list[float], list[np.ndarray]]] = {}
    for o in d.occurrences:
        ACTION_TYPES[o.role]  # noqa: B018 - an unknown role is refused before anything is counted
        name = names[o.key]
        entry = grouped.get(name)
        if entry is None:
            entry = grouped[name] = (o.key, [], [], [])
        entry[1].append(o.id)
        entry[2].append(o.duration)
        if o.id in d.paths:
            entry[3].append(d.paths[o.id])
    by_name = {name: (key, tuple(ids), np.asarray(durations, dtype=float), np.stack(paths) if paths else None)
               for name, (key, ids, durations, paths) in grouped.items()}
    pairs = [((names[pr.main.key], tuple(names[a.key] for a in pr.assistive)), pr.relation, pr.constraint)
             for pr in d.pairs]
    return by_name, pairs, frozenset(o.key for o in d.occurrences), dict(d.objects)


class _PrimitiveSums:
    """One primitive's running statistics (see :class:`LibrarySums`)."""

    __slots__ = ("key", "links", "durations", "extremes", "paths", "made")

    def __init__(self, key: Key) -> None:
        self.key = key
        self.links: set[tuple[str, str]] = set()
        self.durations = ExactMoments()
        self.extremes = Extremes()
        self.paths: ExactMoments | None = None
        self.made: Primitive | None = None  # the Primitive last made, while nothing changed

    def primitive(self, name: str) -> Primitive:
        if self.made is None:
            role, motion, obj = self.key
            mean_path = std_path = None
            if self.paths is not None and self.paths.count > 0:
                mean_path, std_path = self.paths.mean(), self.paths.std()
            self.made = Primitive(name, role, motion, obj, ACTION_TYPES[role], frozenset(self.links),
                                  float(self.durations.mean()), self.extremes.min(), self.extremes.max(),
                                  mean_path, std_path, self.paths.count if self.paths is not None else 0)
        return self.made


class _PairSums:
    """One cooperative pair's running counts (see :class:`LibrarySums`)."""

    __slots__ = ("observed", "relations", "held", "made")

    def __init__(self) -> None:
        self.observed: Counter[str] = Counter()  # demo id -> observations
        self.relations: Counter[str] = Counter()
        self.held: dict[str, Counter[str]] = {"prior": Counter(), "meantime": Counter()}  # demo id -> times held
        self.made: PairStats | None = None

    def stats(self, main: str, assist: tuple[str, ...]) -> PairStats:
        if self.made is None:
            n_prior, n_meantime = len(self.held["prior"]), len(self.held["meantime"])
            constraint = None
            if n_prior or n_meantime:
                constraint = "meantime" if n_meantime >= n_prior else "prior"
            allen = min(self.relations, key=lambda r: (-self.relations[r], r))
            self.made = PairStats(main, assist, constraint, allen, max(n_prior, n_meantime), n_prior, n_meantime,
                                  sorted(self.observed), dict(sorted(self.relations.items())))
        return self.made


def _count(counter: Counter[str], key: str, sign: int) -> None:
    """``counter[key] += sign``, dropping it at zero."""
    n = counter[key] + sign
    if n:
        counter[key] = n
    else:
        del counter[key]


class LibrarySums:
    """A task's skill library as running sums over its demonstrations, so that a build after one
    upload, replace or delete counts only that demonstration in or out (paper section III.C.2,
    learned incrementally).

    Kept per demonstration: its share (:func:`_share`, made with the task's primitive names).
    Kept per primitive: its occurrence links, the exact sum of its durations and of its paths
    (:class:`~ingest.semantic.running_stats.ExactMoments`) and its min / max duration
    (:class:`~ingest.semantic.running_stats.Extremes`); per cooperative pair: observations per
    demonstration, per Allen relation and the demonstrations in which each constraint held; per
    object: its description in each demonstration. Every one of them is exact (integers, sets,
    counts), so the sums after any sequence of changes equal the sums from nothing of the
    demonstrations left: :func:`skill_library` without statistics is this class from empty.
    When the task's primitive names change (a demonstration brings a new role for a motion and
    object), every share is made again.

    Attributes
    ----------
    builds : int
        Updates served.
    recomputed : int
        Demonstration shares made, over all updates.
    """

    def __init__(self) -> None:
        self.builds = 0
        self.recomputed = 0
        self._clear()

    def _clear(self) -> None:
        self._names: dict[Key, str] = {}
        self._keys: Counter[Key] = Counter()  # key -> demonstrations with it
        self._demos: dict[str, tuple[DemoFacts, _Share]] = {}
        self._prims: dict[str, _PrimitiveSums] = {}
        self._pairs: dict[tuple[str, tuple[str, ...]], _PairSums] = {}
        self._objects: dict[str, dict[str, ObjectInfo]] = {}  # object id -> demo id -> description
        self._first: dict[str, str] = {}  # object id -> the smallest demo id describing it

    def update(self, demos: list[DemoFacts]) -> None:
        """Count in the demonstrations of ``demos`` not counted yet (by identity of their facts) and
        count out those counted that are no longer in it.

        Parameters
        ----------
        demos : list of DemoFacts
            Every demonstration of the task, distinct demo ids.

        Raises
        ------
        ValueError
            Two demonstrations with one demo id (nothing kept changes).
        KeyError
            An occurrence's role is not in :data:`ACTION_TYPES` (the sums are dropped: the next
            update counts from nothing).
        """
        wanted = {d.demo_id: d for d in demos}
        if len(wanted) != len(demos):
            raise ValueError("demonstrations with the same demo id")
        try:
            self._update(demos, wanted)
        except BaseException:
            self._clear()
            raise
        self.builds += 1

    def _update(self, demos: list[DemoFacts], wanted: dict[str, DemoFacts]) -> None:
        for did in [did for did, (f, _) in self._demos.items() if wanted.get(did) is not f]:
            _, share = self._demos.pop(did)
            self._apply(did, share, -1)
            for key in share[2]:
                _count(self._keys, key, -1)  # type: ignore[arg-type]
        new = [d for d in demos if d.demo_id not in self._demos]
        for d in new:
            for key in {o.key for o in d.occurrences}:
                self._keys[key] += 1
        names = primitive_names(self._keys) if (set(self._keys) != set(self._names)) else self._names
        if names != self._names:  # shares are made with the names: all of them again
            self._clear()
            for d in demos:
                for key in {o.key for o in d.occurrences}:
                    self._keys[key] += 1
            self._names, new = names, list(demos)
        for d in new:
            share = _share(d, self._names)
            self.recomputed += 1
            self._demos[d.demo_id] = (d, share)
            self._apply(d.demo_id, share, 1)

    def _apply(self, did: str, share: _Share, sign: int) -> None:
        """Count one demonstration's share in (``sign`` 1) or out (-1)."""
        by_name, pairs, _, objects = share
        for name, (key, occ_ids, durations, paths) in by_name.items():
            p = self._prims.get(name)
            if p is None:
                p = self._prims[name] = _PrimitiveSums(key)
            p.made = None
            links = {(did, oid) for oid in occ_ids}
            if sign > 0:
                p.links |= links
                for v in durations.tolist():
                    p.extremes.add(v)
            else:
                p.links -= links
                for v in durations.tolist():
                    p.extremes.remove(v)
            p.durations.add(durations, sign)
            if paths is not None:
                if p.paths is None:
                    p.paths = ExactMoments(paths.shape[1:])
                p.paths.add(paths, sign)
            if not p.durations.count:
                del self._prims[name]
        for key, relation, constraint in pairs:
            q = self._pairs.get(key)
            if q is None:
                q = self._pairs[key] = _PairSums()
            q.made = None
            _count(q.observed, did, sign)
            _count(q.relations, relation, sign)
            if constraint in q.held:
                _count(q.held[constraint], did, sign)
            if not q.observed:
                del self._pairs[key]
        for oid, info in objects.items():
            described = self._objects.setdefault(oid, {})
            if sign > 0:
                described[did] = info
                if oid not in self._first or did < self._first[oid]:
                    self._first[oid] = did
            else:
                del described[did]
                if not described:
                    del self._objects[oid], self._first[oid]
                elif self._first[oid] == did:
                    self._first[oid] = min(described)

    def library(self, task: str) -> SkillLibrary:
        """The library of the demonstrations counted.

        Parameters
        ----------
        task : str
            The task id.

        Returns
        -------
        SkillLibrary
            Primitives by name, pairs by (main, assistive), objects by id (each as the
            demonstration with the smallest id describes it).

        Notes
        -----
        O(m log m) for the sorted demo ids, plus O(primitives + pairs), plus the primitives and
        pairs that changed since the last call.
        """
        prims = {name: self._prims[name].primitive(name) for name in sorted(self._prims)}
        pairs = [self._pairs[key].stats(*key) for key in sorted(self._pairs)]
        objects = {oid: self._objects[oid][self._first[oid]] for oid in sorted(self._objects)}
        return SkillLibrary(task, sorted(self._demos), dict(self._names), prims, pairs, objects)

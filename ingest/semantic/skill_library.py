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

from collections import Counter, defaultdict
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ingest.formats import ObjectInfo
from ingest.semantic.names import Key, primitive_names
from ingest.semantic.occurrences import Occurrence
from ingest.semantic.pairs import Pair
from ingest.semantic.trajectories import mean_and_std

__all__ = ["ACTION_TYPES", "DemoFacts", "Primitive", "PairStats", "SkillLibrary", "skill_library"]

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
    occurrences : list of (str, str)
        (demo id, occurrence id), by demo id.
    durations : list of float
        Seconds, one per occurrence.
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
    occurrences: list[tuple[str, str]]  # (demo id, occurrence id)
    durations: list[float]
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


def skill_library(task: str, demos: list[DemoFacts], statistics: Any = None) -> SkillLibrary:
    """The skill library of one task, aggregated over its demonstrations.

    Parameters
    ----------
    task : str
        The task id.
    demos : list of DemoFacts
        Every demonstration of the task.
    statistics : TaskStatistics, optional
        Keeps each demonstration's share (its occurrences grouped by primitive, its pairs keyed)
        between calls, found again while its facts and the task's names are the same objects
        (``ingest.taskgraph.statistics.TaskStatistics.library()``); the same library either way.

    Returns
    -------
    SkillLibrary

    Raises
    ------
    KeyError
        If an occurrence has a role outside :data:`ACTION_TYPES`.

    Notes
    -----
    O(n log n + P + k s) for n occurrences, P observed pairs and k paths of s samples. The
    paper's semantic model stores the primitives' properties, the objects and the constraints
    between demonstrators (section III.C); aggregating observations into supports and a majority
    constraint is ours.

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
    if statistics is None:
        names = primitive_names(o.key for d in demos for o in d.occurrences)
        shares = [_share(d, names) for d in demos]
    else:
        keys = [statistics.piece("keys", (d,), lambda d=d: frozenset(o.key for o in d.occurrences)) for d in demos]
        names = statistics.shared("names", primitive_names(frozenset().union(*keys)))  # a set's names
        shares = [statistics.piece("share", (d, names), lambda d=d: _share(d, names)) for d in demos]
        statistics.finish()
    prims: dict[str, Primitive] = {}
    paths: dict[str, list[np.ndarray]] = defaultdict(list)
    for d, (by_name, _) in sorted(zip(demos, shares, strict=True), key=lambda ds: ds[0].demo_id):
        for name, (first, occ_ids, durations, own_paths) in by_name.items():
            p = prims.get(name)
            if p is None:
                p = prims[name] = Primitive(name, first.role, first.motion, first.object, ACTION_TYPES[first.role], [], [])
            p.occurrences.extend((d.demo_id, oid) for oid in occ_ids)
            p.durations.extend(durations)
            paths[name].extend(own_paths)
    for name, ps in paths.items():
        ms = mean_and_std(ps)
        if ms is not None:
            prims[name].mean_path, prims[name].std_path = ms
            prims[name].paths = len(ps)

    obs: dict[tuple[str, tuple[str, ...]], list[tuple[str, Pair]]] = defaultdict(list)
    for d, (_, keyed_pairs) in zip(demos, shares, strict=True):
        for key, pr in keyed_pairs:
            obs[key].append((d.demo_id, pr))
    pairs = [_aggregate(main, assist, items) for (main, assist), items in sorted(obs.items())]

    objects: dict[str, ObjectInfo] = {}
    for d in sorted(demos, key=lambda d: d.demo_id):
        for oid, info in d.objects.items():
            objects.setdefault(oid, info)
    return SkillLibrary(task, sorted(d.demo_id for d in demos), names, dict(sorted(prims.items())), pairs, objects)


def _share(d: DemoFacts, names: dict[Key, str]) -> tuple[dict[str, tuple[Occurrence, list[str], list[float], list[np.ndarray]]],
                                                         list[tuple[tuple[str, tuple[str, ...]], Pair]]]:
    """One demonstration's share of the library: per primitive (first occurrence, occurrence ids,
    durations, paths) in occurrence order, and its pairs keyed by primitive names."""
    by_name: dict[str, tuple[Occurrence, list[str], list[float], list[np.ndarray]]] = {}
    for o in d.occurrences:
        name = names[o.key]
        entry = by_name.get(name)
        if entry is None:
            entry = by_name[name] = (o, [], [], [])
        entry[1].append(o.id)
        entry[2].append(o.duration)
        if o.id in d.paths:
            entry[3].append(d.paths[o.id])
    pairs = [((names[pr.main.key], tuple(names[a.key] for a in pr.assistive)), pr) for pr in d.pairs]
    return by_name, pairs


def _aggregate(main: str, assist: tuple[str, ...], items: list[tuple[str, Pair]]) -> PairStats:
    """One pair's statistics from its observations (demo id, Pair)."""
    held: dict[str, set[str]] = {"prior": set(), "meantime": set()}
    relations: Counter[str] = Counter()
    for demo_id, pr in items:
        relations[pr.relation] += 1
        if pr.constraint in held:
            held[pr.constraint].add(demo_id)
    n_prior, n_meantime = len(held["prior"]), len(held["meantime"])
    constraint = None
    if n_prior or n_meantime:
        constraint = "meantime" if n_meantime >= n_prior else "prior"
    allen = min(relations, key=lambda r: (-relations[r], r))
    return PairStats(
        main, assist, constraint, allen, max(n_prior, n_meantime), n_prior, n_meantime,
        sorted({d for d, _ in items}), dict(sorted(relations.items())),
    )

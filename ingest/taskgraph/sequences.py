"""Demonstrations -> sequences of task-graph nodes, the input of ``ingest.taskgraph`` (section III.B).

A node is a primitive *in context*. Where a primitive occurs more than once in one demonstration
(the assistant holds the table top once per leg), its occurrences are told apart by the action they
are paired with (``hold_table_top@screw_table_leg1``), and only where there is no pair, by
occurrence order (``hold_table_top#2``).
"""

from __future__ import annotations

import itertools
from collections import Counter
from operator import attrgetter
from typing import TYPE_CHECKING

import msgspec
import numpy as np

from ingest.formats import Segments
from ingest.semantic.names import Key, primitive_names
from ingest.semantic.occurrences import ROLES, Occurrence, occurrence_columns, occurrences_of
from ingest.semantic.pairs import Pair, find_pairs

if TYPE_CHECKING:
    from ingest.taskgraph.statistics import TaskStatistics

__all__ = ["Step", "demo_steps", "sequences", "sequences_and_pairs"]


# One per occurrence, made and read 100k times for 1000 demonstrations: a compiled struct, made in
# one C-level pass where no primitive repeats (mutable, compared by value, like a dataclass).
class Step(msgspec.Struct, gc=False):
    """One node occurrence in one demonstration: an element of a sequence xi of section III.B.

    Attributes
    ----------
    node : str
        The task-graph node id: the primitive name, with ``@<partner primitive>`` and/or ``#k``
        where the primitive repeats in the demonstration.
    primitive : str
        The primitive name (``motion_object``, see :func:`~ingest.semantic.names.primitive_names`).
    role, motion, object : str
        Of the occurrence (role ``main``, ``assistant`` or ``joint``).
    paired_with : str or None
        The node id of the occurrence it is paired with, if any.
    start, end : float
        Seconds.
    occurrence : str
        The occurrence's id in its demonstration (links the step to its cooperative pairs).
    """

    node: str
    primitive: str
    role: str
    motion: str
    object: str
    paired_with: str | None
    start: float
    end: float
    occurrence: str = ""


def _partners(occurrences: list[Occurrence], pairs: list[Pair]) -> dict[str, Occurrence | None]:
    """The occurrence each occurrence is paired with: meantime partners first, then the earliest
    (the first such in pair order on a tie). O(n + P a) for P pairs of at most a actions."""
    cands: dict[str, list[tuple[int, float, Occurrence]]] = {o.id: [] for o in occurrences}
    for p in pairs:
        rank = 0 if p.constraint == "meantime" else 1
        cands.setdefault(p.main.id, []).extend((rank, a.start, a) for a in p.assistive)
        for aid in dict.fromkeys(a.id for a in p.assistive):
            if aid != p.main.id:
                cands.setdefault(aid, []).append((rank, p.main.start, p.main))
    return {o.id: min(cands[o.id], key=lambda c: (c[0], c[1]))[2] if cands[o.id] else None for o in occurrences}


def demo_steps(occurrences: list[Occurrence], pairs: list[Pair], names: dict[Key, str]) -> list[Step]:
    """The steps of one demonstration, with their task-graph node ids, ordered by start time.

    A primitive that occurs once in the demonstration is its own node id. One that occurs more
    than once is told apart by the primitive of the occurrence it is paired with
    (``prim@partner``; meantime partners first, then the earliest), and only where that still
    repeats, or there is no partner, by occurrence order (``#1``, ``#2``, ...).

    Parameters
    ----------
    occurrences : list of Occurrence
        The demonstration's occurrences (:func:`~ingest.semantic.occurrences.extract_occurrences`).
    pairs : list of Pair
        Its cooperative pairs (:func:`~ingest.semantic.pairs.find_pairs`).
    names : dict
        Primitive name per (role, motion, object) key; must cover every occurrence.

    Returns
    -------
    list of Step
        One per occurrence, sorted by (start, end, node).

    Raises
    ------
    KeyError
        If an occurrence's key is not in ``names``.

    Notes
    -----
    O(n log n + P a) for n occurrences and P pairs of at most a actions. The paper takes an action
    unit to be one (motion, object) and does not say what happens when it repeats; telling
    repetitions apart by their partner is ours (see the module docstring).

    Examples
    --------
    The assistant holds the table top once per screw:

    >>> from ingest.semantic.names import primitive_names
    >>> from ingest.semantic.occurrences import Occurrence
    >>> from ingest.semantic.pairs import find_pairs
    >>> occ = [Occurrence("o0", "assistant", "hold", "table_top", 0.0, 3.0),
    ...        Occurrence("o1", "main", "screw", "table_leg1", 0.5, 2.5, target="table_top"),
    ...        Occurrence("o2", "assistant", "hold", "table_top", 4.0, 7.0),
    ...        Occurrence("o3", "main", "screw", "table_leg2", 4.5, 6.5, target="table_top")]
    >>> names = primitive_names(o.key for o in occ)
    >>> [s.node for s in demo_steps(occ, find_pairs(occ), names)]
    ['hold_table_top@screw_table_leg1', 'screw_table_leg1', 'hold_table_top@screw_table_leg2', 'screw_table_leg2']
    >>> [s.node for s in demo_steps(occ, [], names)]
    ['hold_table_top#1', 'screw_table_leg1', 'hold_table_top#2', 'screw_table_leg2']
    """
    prims = list(map(names.__getitem__, map(_KEY, occurrences)))
    partner = _partners(occurrences, pairs) if pairs else dict.fromkeys(map(_ID, occurrences))
    if len(set(prims)) == len(prims):  # no primitive repeats (most demonstrations): each its own node id
        node_of = dict(zip(map(_ID, occurrences), prims, strict=True))
        paired = [None if p is None else node_of[p.id] for p in partner.values()] if pairs else [None] * len(prims)
        steps = list(map(Step, prims, prims, map(_ROLE, occurrences), map(_MOTION, occurrences),
                         map(_OBJECT, occurrences), paired, map(_START, occurrences), map(_END, occurrences),
                         map(_ID, occurrences)))
        steps.sort(key=_ORDER)
        return steps
    prim = dict(zip(map(_ID, occurrences), prims, strict=True))
    counts = Counter(prims)

    base_id: dict[str, str] = {}
    seen: Counter[str] = Counter()
    repeated = False
    for o in sorted(occurrences, key=attrgetter("start", "end")):
        name = prim[o.id]
        if counts[name] == 1:
            base_id[o.id] = name
            continue
        repeated = True
        p = partner[o.id]
        node = f"{name}@{names[p.key]}" if p is not None else name
        seen[node] += 1
        base_id[o.id] = node if seen[node] == 1 else f"{node}#{seen[node]}"
    if repeated:  # a context that still repeats (paired with the same action twice) is numbered from the first
        totals = Counter(v.split("#")[0] for v in base_id.values())
        for oid, v in base_id.items():
            if totals[v] > 1 and "#" not in v:
                base_id[oid] = f"{v}#1"
    steps = []
    for o in occurrences:
        p = partner[o.id]
        steps.append(Step(base_id[o.id], prim[o.id], o.role, o.motion, o.object,
                          base_id[p.id] if p is not None else None, o.start, o.end, o.id))
    return sorted(steps, key=_ORDER)


_KEY = attrgetter("role", "motion", "object")
_ID, _ROLE, _MOTION, _OBJECT = attrgetter("id"), attrgetter("role"), attrgetter("motion"), attrgetter("object")
_START, _END = attrgetter("start"), attrgetter("end")
_ORDER = attrgetter("start", "end", "node")


def sequences(
    demos: list[Segments], facts: list[tuple[list[Occurrence], list[Pair]]] | None = None,
    statistics: TaskStatistics | None = None,
) -> tuple[list[list[Step]], dict[Key, str]]:
    """The step sequence of every demonstration of one task, with the task's primitive names.

    Parameters
    ----------
    demos : list of Segments
        ``segments/1`` demonstrations of one task.
    facts : list of (occurrences, pairs), optional
        Each demonstration's occurrences and pairs when the caller has them already (the ingestor
        caches them), instead of extracting them again; same order as ``demos``.
    statistics : TaskStatistics, optional
        Keeps each demonstration's steps between calls (found again while its occurrences, pairs
        and the task's names are the same objects); see :mod:`ingest.taskgraph.statistics`.

    Returns
    -------
    steps : list of list of Step
        Per demonstration, :func:`demo_steps`.
    names : dict
        The primitive name of every (role, motion, object) key of the task.

    Notes
    -----
    O(s log s) per demonstration of s segments (extraction and pairing dominate). These are the
    paper's sequences Xi (section III.B) with idle removed; node ids are made consistent across
    demonstrations later, by :func:`~ingest.taskgraph.model.learn`.

    Examples
    --------
    The assistant fetches a leg and hands it over; the main operator moves and screws it while the
    assistant holds the table top:

    >>> from ingest.formats import parse_document
    >>> rows = [("a", "a_r", "grasp", "table_leg1", 0, 1), ("a", "a_r", "move", "table_leg1", 1, 2),
    ...         ("a", "a_r", "handover", "table_leg1", 2, 3), ("m", "m_r", "handover", "table_leg1", 2, 3),
    ...         ("m", "m_r", "move", "table_leg1", 3, 4), ("m", "m_r", "screw", "table_leg1", 4, 6),
    ...         ("a", "a_l", "hold", "table_top", 3.5, 6.5)]
    >>> demo = parse_document({"format": "segments/1", "demo_id": "d1", "task": "lack",
    ...     "agents": {"m": {"role": "main"}, "a": {"role": "assistant"}},
    ...     "segments": [dict(zip(("agent", "hand", "motion", "object", "start", "end"), r)) for r in rows]})
    >>> steps, names = sequences([demo])
    >>> [(s.node, s.paired_with) for s in steps[0]]  # doctest: +NORMALIZE_WHITESPACE
    [('grasp_table_leg1', 'move_table_leg1'), ('move_table_leg1_by_assistant', 'move_table_leg1'),
     ('handover_table_leg1', 'move_table_leg1'), ('move_table_leg1', 'grasp_table_leg1'),
     ('hold_table_top', 'screw_table_leg1'), ('screw_table_leg1', 'hold_table_top')]
    """
    if facts is None and statistics is None:
        steps, _, names = sequences_and_pairs(demos)
        return steps, names
    if facts is None:
        facts = [(os, find_pairs(os)) for os in occurrences_of(demos)]
    if statistics is None:
        names = primitive_names(set().union(*(map(_KEY, os) for os, _ in facts)))
        return [demo_steps(os, prs, names) for os, prs in facts], names
    # Names depend on the set of keys only: each demonstration's key set is kept, their union taken in C.
    keys = [statistics.piece("keys", (os,), lambda os=os: frozenset(map(_KEY, os))) for os, _ in facts]
    names = statistics.shared("names", primitive_names(frozenset().union(*keys)))
    return [statistics.piece("steps", (os, prs, names), lambda os=os, prs=prs: demo_steps(os, prs, names))
            for os, prs in facts], names


def sequences_and_pairs(demos: list[Segments]) -> tuple[list[list[Step]], list[list[Pair]], dict[Key, str]]:
    """:func:`sequences` of demonstrations and each one's cooperative pairs, from their occurrences
    as arrays (:func:`~ingest.semantic.occurrences.occurrence_columns`).

    A demonstration whose occurrences are all the main role's (nobody to pair with: no pairs) and
    whose primitives each occur once has its steps made straight from the arrays: each its own
    node, sorted by (start, end, node), without an ``Occurrence`` object. The others are made as
    :func:`sequences` makes them (their occurrences, :func:`~ingest.semantic.pairs.find_pairs`,
    :func:`demo_steps`).

    Parameters
    ----------
    demos : list of Segments
        ``segments/1`` demonstrations of one task.

    Returns
    -------
    steps : list of list of Step
        Per demonstration, as :func:`sequences` gives.
    pairs : list of list of Pair
        Per demonstration, :func:`~ingest.semantic.pairs.find_pairs` of its occurrences.
    names : dict
        The primitive name of every (role, motion, object) key of the task.

    Notes
    -----
    O(S log S) for S segments: a constant number of numpy calls and one C-level pass making the
    steps of the plain demonstrations; the others cost what :func:`sequences` costs.

    Examples
    --------
    >>> from ingest.formats import parse_document
    >>> demo = parse_document({"format": "segments/1", "demo_id": "d", "task": "t", "agents": {"m": {"role": "main"}},
    ...     "segments": [{"agent": "m", "hand": "m_r", "motion": "move", "object": "x", "start": 1, "end": 2},
    ...                  {"agent": "m", "hand": "m_r", "motion": "move", "object": "y", "start": 0, "end": 1}]})
    >>> steps, pairs, names = sequences_and_pairs([demo])
    >>> [(s.node, s.occurrence) for s in steps[0]], pairs
    ([('move_y', 'o0'), ('move_x', 'o1')], [[]])
    """
    cols = occurrence_columns(demos)
    strings, n_demos, n = cols.strings, len(demos), len(cols.strings)
    key = (cols.role * n + cols.motion) * n + cols.object
    unique, inverse = np.unique(key, return_inverse=True)
    keys = [(ROLES[k // (n * n)], strings[k // n % n], strings[k % n]) for k in unique.tolist()]
    names = primitive_names(keys)
    key_name = list(map(names.__getitem__, keys))
    distinct = sorted(set(key_name))
    name_rank = np.array(list(map(dict(zip(distinct, itertools.count())).__getitem__, key_name)),
                         dtype=np.int64).reshape(-1)[inverse]  # per occurrence, its name's place in sorted order
    # plain: only the main role (find_pairs has nobody to pair with) and no name twice in the demonstration
    by_name = np.lexsort((name_rank, cols.demo))
    d, r = cols.demo[by_name], name_rank[by_name]
    plain = np.ones(n_demos, dtype=bool)
    plain[d[1:][(d[1:] == d[:-1]) & (r[1:] == r[:-1])]] = False
    plain[cols.demo[cols.role != 0]] = False
    steps: list[list[Step]] = [[] for _ in demos]
    pairs: list[list[Pair]] = [[] for _ in demos]
    for k, os in enumerate(cols.objects(~plain)):
        if not plain[k]:
            pairs[k] = find_pairs(os)
            steps[k] = demo_steps(os, pairs[k], names)
    runs = np.flatnonzero(plain[cols.demo])
    if runs.size:
        runs = runs[np.lexsort((name_rank[runs], cols.end[runs], cols.start[runs], cols.demo[runs]))]
        prims = list(map(key_name.__getitem__, inverse.reshape(-1)[runs].tolist()))
        ids = [f"o{i}" for i in range(int(cols.number[runs].max()) + 1)]
        made = list(map(Step, prims, prims, map(ROLES.__getitem__, cols.role[runs].tolist()),
                        map(strings.__getitem__, cols.motion[runs].tolist()),
                        map(strings.__getitem__, cols.object[runs].tolist()), itertools.repeat(None),
                        cols.start[runs].tolist(), cols.end[runs].tolist(),
                        map(ids.__getitem__, cols.number[runs].tolist())))
        counts = np.bincount(cols.demo[runs], minlength=n_demos).tolist()
        at = 0
        for k in np.flatnonzero(plain).tolist():
            steps[k] = made[at:at + counts[k]]
            at += counts[k]
    return steps, pairs, names

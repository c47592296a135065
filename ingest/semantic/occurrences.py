"""Per-hand segments -> per-agent action occurrences (paper section III.C, "action primitives").

Rules:
- idle is dropped (the paper removes it before building task graphs);
- two hands of one agent doing the same motion on the same object at overlapping (or touching, within
  ``join_gap``) times are one occurrence: a two-handed hold is one hold;
- consecutive segments of one hand with the same motion and object separated by less than
  ``join_gap`` are one occurrence (a tracker flicker does not make two actions);
- a handover is one *joint* occurrence of both agents: the giver's and the taker's handover segments
  on the same object that overlap in time are merged, role ``joint``.

Role is the agent's role (``main`` / ``assistant``), ``joint`` for handovers.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from operator import attrgetter

import msgspec
import numpy as np

from ingest.formats import Segments, infer_object

__all__ = ["JOINT", "ROLES", "Occurrence", "OccurrenceColumns", "extract_occurrences", "occurrences_of",
           "occurrence_columns"]

#: The role of a handover, an occurrence of both agents at once.
JOINT = "joint"


# One per segment, made 100k times for 1000 demonstrations: a compiled struct (made from columns in
# one C-level pass; mutable, compared by value, unhashable, like the slotted dataclass it replaces).
class Occurrence(msgspec.Struct, gc=False):
    """One action occurrence: an interval in which a role performs a motion on an object.

    An instance of an action primitive (paper section III.C): the action unit ``[motion,
    object]`` of section III.B, with its role and time interval ``[t^l, t^r]``.

    Attributes
    ----------
    id : str
        Unique within the demonstration, ``o0``, ``o1``, ... in start order.
    role : str
        ``main``, ``assistant`` or ``joint`` (:data:`JOINT`, a handover).
    motion, object : str
        What is done, to which object.
    start, end : float
        Seconds.
    agents, hands : list of str
        Who took part, sorted.
    target : str or None
        For a screw: the base it goes into.
    touching : list of str
        Objects the parser measured in touch with ``object`` during the occurrence (the union of its
        segments' ``touching``), sorted.

    Examples
    --------
    >>> o = Occurrence("o0", "main", "screw", "table_leg1", 4.0, 6.5, target="table_top")
    >>> o.key, o.duration
    (('main', 'screw', 'table_leg1'), 2.5)
    """

    id: str  # unique within the demonstration, e.g. "o3"
    role: str  # main | assistant | joint
    motion: str
    object: str
    start: float
    end: float
    agents: list[str] = msgspec.field(default_factory=list)
    hands: list[str] = msgspec.field(default_factory=list)
    target: str | None = None  # for a screw: the base it goes into
    touching: list[str] = msgspec.field(default_factory=list)  # measured in touch with `object` (intouch)

    @property
    def key(self) -> tuple[str, str, str]:
        """The primitive this occurrence instantiates: (role, motion, object)."""
        return (self.role, self.motion, self.object)

    @property
    def duration(self) -> float:
        """Seconds from start to end."""
        return self.end - self.start


#: Role codes of the columns below; their names sort as ("assistant", "joint", "main").
ROLES = ("main", "assistant", JOINT)
_ROLES = ROLES
_ROLE_RANK = np.array([2, 0, 1])
#: ``o0``, ``o1``, ...: the ids, made once and shared by every demonstration.
_IDS: list[str] = []


def _ids(n: int) -> list[str]:
    if len(_IDS) < n:
        _IDS.extend(f"o{i}" for i in range(len(_IDS), 2 * n))
    return _IDS[:n]


def _merge_runs(key: np.ndarray, start: np.ndarray, end: np.ndarray, join_gap: float
                ) -> tuple[np.ndarray, np.ndarray, list[list[int]]]:
    """Union of same-key intervals that overlap or nearly touch, on arrays. O(k log k).

    Within a key, by start (equal starts in the given order), a run goes on while the next start
    is within ``join_gap`` of the run's end so far. Keys seen once (most) are runs of one, found
    without a Python step; only the keys seen more than once are walked.

    Returns
    -------
    first : numpy.ndarray
        Per run, the index of its first item.
    last_end : numpy.ndarray
        Per run, its end (the latest end of its items).
    members : list of list of int
        Per run of more than one item, its items (first included), in run order; the runs of
        ``first`` are the single ones first, then these, in the same order.
    """
    order = np.lexsort((start, key))  # stable: equal (key, start) keep the segments' order
    ks = key[order]
    new = np.ones(ks.size, dtype=bool)
    new[1:] = ks[1:] != ks[:-1]
    group = np.cumsum(new) - 1
    single = np.bincount(group)[group] == 1
    first = order[single]
    ends = end[first]
    members: list[list[int]] = []
    if single.all():
        return first, ends, members
    multi = order[~single].tolist()
    mkeys = ks[~single].tolist()
    starts, stops = start.tolist(), end.tolist()
    runs, run_ends = [], []
    prev_key, run_end = None, 0.0
    for i, k in zip(multi, mkeys, strict=True):
        if k != prev_key or starts[i] > run_end + join_gap:
            prev_key, run_end = k, stops[i]
            members.append([i])
            runs.append(i)
            run_ends.append(run_end)
            continue
        members[-1].append(i)
        if stops[i] > run_end:
            run_end = run_ends[-1] = stops[i]
    return (np.concatenate((first, np.array(runs, dtype=np.int64))),
            np.concatenate((ends, np.array(run_ends, dtype=float))), members)


def extract_occurrences(demo: Segments, join_gap: float = 0.1) -> list[Occurrence]:
    """The action occurrences of one demonstration, from its per-hand segments.

    Idle is dropped; same-key segments (role, motion, object) that overlap or are at most
    ``join_gap`` apart become one occurrence, whichever hand and agent; a handover is one
    ``joint`` occurrence of both agents (see the module docstring for the rules).

    Parameters
    ----------
    demo : Segments
        A ``segments/1`` demonstration.
    join_gap : float, default 0.1
        Seconds: same-key segments closer than this are joined (a tracker flicker does not make
        two actions).

    Returns
    -------
    list of Occurrence
        Sorted by (start, end, role, motion, object), with ids ``o0, o1, ...`` in that order,
        so the ids depend on the demonstration alone.

    Notes
    -----
    O(s log s) for s segments, one Python step per segment: for one demonstration this is
    faster than the column code of :func:`occurrences_of` (a fixed cost of some 60 numpy calls),
    which gives the same for many at once (``tests/ingest/semantic/test_occurrences_columns.py``).
    Screws without an explicit ``target`` get the demonstration's base object when there is
    exactly one (Table II: a screw has intouch(l, b)). The paper removes idle before building task
    graphs (section IV.B); the merging rules are ours.

    Examples
    --------
    A two-handed hold, a handover seen on both agents' hands, and a screw split by a flicker:

    >>> from ingest.formats import parse_document
    >>> rows = [("a", "a_l", "hold", "table_top", 0, 3), ("a", "a_r", "hold", "table_top", 0.05, 3.2),
    ...         ("a", "a_r", "handover", "table_leg1", 4, 5), ("m", "m_r", "handover", "table_leg1", 4.1, 5),
    ...         ("m", "m_r", "screw", "table_leg1", 6, 7), ("m", "m_r", "screw", "table_leg1", 7.05, 8),
    ...         ("m", "m_l", "idle", None, 0, 8)]
    >>> demo = parse_document({"format": "segments/1", "demo_id": "d1", "task": "lack",
    ...     "agents": {"m": {"role": "main"}, "a": {"role": "assistant"}},
    ...     "segments": [dict(zip(("agent", "hand", "motion", "object", "start", "end"), r)) for r in rows]})
    >>> for o in extract_occurrences(demo):
    ...     print(o.id, o.role, o.motion, o.object, o.start, o.end, o.hands, o.target)
    o0 assistant hold table_top 0.0 3.2 ['a_l', 'a_r'] None
    o1 joint handover table_leg1 4.0 5.0 ['a_r', 'm_r'] None
    o2 main screw table_leg1 6.0 8.0 ['m_r'] table_top
    """
    catalogue = demo.object_catalogue()
    bases = [oid for oid, info in catalogue.items() if info.role == "base"]
    base = bases[0] if len(bases) == 1 else None
    roles = {agent: info.role for agent, info in demo.agents.items()}
    raw: list[Occurrence] = []
    for s in demo.segments:
        motion, obj = s.motion, s.object
        if motion == "idle" or obj is None:
            continue
        role = JOINT if motion == "handover" else roles[s.agent]
        target = s.target
        if target is None and motion == "screw" and base is not None and base != obj:
            target = base
        raw.append(Occurrence("", role, motion, obj, s.start, s.end, [s.agent], [s.hand], target,
                              sorted(set(s.touching) - {obj}) if s.touching else []))
    merged = _merge(raw, join_gap)
    merged.sort(key=attrgetter("start", "end", "role", "motion", "object"))
    for i, o in enumerate(merged):
        o.id = f"o{i}"
    return merged


def _merge(items: list[Occurrence], join_gap: float) -> list[Occurrence]:
    """Union of same-key intervals that overlap or nearly touch. O(k log k).

    The items grouped by key; in a group of more than one, by start, a run goes on while the next
    start is within ``join_gap`` of the run's end. The first item of each run is extended in place
    and returned (the items are the caller's own, made for this call), groups in order of first
    appearance (the caller sorts: two runs of one key never share a start).
    """
    groups: dict[tuple[str, str, str], list[Occurrence]] = {}
    for o in items:
        groups.setdefault((o.role, o.motion, o.object), []).append(o)
    out: list[Occurrence] = []
    for group in groups.values():
        if len(group) == 1:
            out.append(group[0])
            continue
        group.sort(key=attrgetter("start"))  # stable: equal starts keep the segments' order
        last = group[0]
        out.append(last)
        for o in group[1:]:
            if o.start > last.end + join_gap:
                last = o
                out.append(o)
                continue
            if o.end > last.end:
                last.end = o.end
            if o.agents != last.agents:
                last.agents = sorted(set(last.agents) | set(o.agents))
            if o.hands != last.hands:
                last.hands = sorted(set(last.hands) | set(o.hands))
            last.target = last.target or o.target
            if o.touching and o.touching != last.touching:
                last.touching = sorted(set(last.touching) | set(o.touching))
    return out


def _bases(demos: list[Segments], index: dict[str | None, int], demo_row: np.ndarray, obj: np.ndarray,
           target: np.ndarray, strings: list[str | None]) -> np.ndarray:
    """Per demonstration, the code of its one base object (role ``base`` in its object catalogue),
    -1 when it has none or several. A catalogue given with the document is read as it is; an
    inferred one (``Segments.object_catalogue``: every object or target a segment mentions, typed
    by its id) is found on the code columns, one type inference per distinct string."""
    base = np.full(len(demos), -1, dtype=np.int64)
    n = len(strings)
    inferred = np.array([v is not None and infer_object(v).role == "base" for v in strings], dtype=bool)
    in_obj, in_target = inferred[obj], inferred[target]
    pairs = np.unique(np.concatenate((demo_row[in_obj], demo_row[in_target])) * n
                      + np.concatenate((obj[in_obj], target[in_target])))
    owner = pairs // n
    once = np.bincount(owner, minlength=len(demos)) == 1
    given = np.array([d.objects is not None for d in demos], dtype=bool)
    pick = once[owner] & ~given[owner]
    base[owner[pick]] = (pairs % n)[pick]
    for k in np.flatnonzero(given).tolist():  # a catalogue given with the document
        found = [oid for oid, info in demos[k].objects.items() if info.role == "base"]
        if len(found) == 1:
            if found[0] not in index:
                index[found[0]] = len(strings)
                strings.append(found[0])
            base[k] = index[found[0]]
    return base


def occurrences_of(demos: list[Segments], join_gap: float = 0.1) -> list[list[Occurrence]]:
    """:func:`extract_occurrences` of several demonstrations at once, on their columns together.

    All the demonstrations' segment columns (``Segments.columns``) go into one set of arrays over
    one string table; idle is dropped, roles, handovers and a screw's inferred target are array
    operations, and the runs of same-key segments are found by one sort over (demonstration,
    role, motion, object, start). Only keys seen more than once in a demonstration are walked in
    Python; the occurrences are made in one C-level pass.

    Parameters
    ----------
    demos : list of Segments
        ``segments/1`` demonstrations.
    join_gap : float, default 0.1
        See :func:`extract_occurrences`.

    Returns
    -------
    list of list of Occurrence
        Per demonstration, what :func:`extract_occurrences` gives.

    Notes
    -----
    O(S log S) for S segments in all, with a constant number of numpy calls plus O(1) Python
    steps per demonstration and per segment of a repeated key.

    Examples
    --------
    >>> from ingest.formats import parse_document
    >>> def demo(rows):
    ...     return parse_document({"format": "segments/1", "demo_id": "d", "task": "t",
    ...         "agents": {"m": {"role": "main"}},
    ...         "segments": [dict(zip(("agent", "hand", "motion", "object", "start", "end"), r)) for r in rows]})
    >>> a = demo([("m", "m_r", "screw", "table_leg1", 0, 1), ("m", "m_r", "screw", "table_leg1", 1.05, 2)])
    >>> b = demo([("m", "m_l", "idle", None, 0, 1), ("m", "m_r", "move", "table_leg2", 0, 1)])
    >>> [[(o.id, o.motion, o.object, o.end) for o in os] for os in occurrences_of([a, b])]
    [[('o0', 'screw', 'table_leg1', 2.0)], [('o0', 'move', 'table_leg2', 1.0)]]
    """
    return occurrence_columns(demos, join_gap).objects()


@dataclass(frozen=True, eq=False)
class OccurrenceColumns:
    """The occurrences of several demonstrations as arrays, in :func:`occurrences_of`'s order
    (demonstration, then start, end, role, motion, object): what the occurrences are made from,
    and what the task-graph sequences read where no object is needed
    (:func:`ingest.taskgraph.sequences.sequences`).

    Attributes
    ----------
    strings : list
        Code -> string (code 0 is None) of ``motion``, ``object`` and the row columns.
    demo, number : numpy.ndarray
        int64 (k,): each occurrence's demonstration and its index there (its id is ``o<number>``).
    role : numpy.ndarray
        int64 (k,) codes into ``ROLES`` (``main``, ``assistant``, ``joint``).
    motion, object : numpy.ndarray
        int64 (k,) codes into ``strings``.
    start, end : numpy.ndarray
        float64 (k,), seconds.
    bounds : list of int
        Demonstration d's occurrences are ``bounds[d]:bounds[d + 1]``.
    """

    strings: list[str | None]
    demo: np.ndarray
    number: np.ndarray
    role: np.ndarray
    motion: np.ndarray
    object: np.ndarray
    start: np.ndarray
    end: np.ndarray
    bounds: list[int]
    # per occurrence its first segment row; per segment row its agent, hand and target codes, the
    # touching lists of the rows with one, and the runs of several rows (see _merge_runs)
    _first: np.ndarray
    _agent: np.ndarray
    _hand: np.ndarray
    _target: np.ndarray
    _touching: dict[int, list[str]]
    _members: list[list[int]]

    def objects(self, select: np.ndarray | None = None) -> list[list[Occurrence]]:
        """The occurrences, per demonstration (only those where ``select``, bool per
        demonstration, is True; the others get an empty list). One C-level pass for the
        occurrences plus a Python step per segment of a run of several."""
        n_demos = len(self.bounds) - 1
        if select is None:
            runs = np.arange(self.demo.size)
        else:
            runs = np.flatnonzero(np.asarray(select, dtype=bool)[self.demo])
        pick = self._first[runs]
        name = self.strings.__getitem__
        agents = list(map(list, zip(map(name, self._agent[pick].tolist()))))
        hands = list(map(list, zip(map(name, self._hand[pick].tolist()))))
        targets = list(map(name, self._target[pick].tolist()))
        touching: list[list[str]] = list(map(list, itertools.repeat((), pick.size)))
        if self._touching or self._members:
            at = dict(zip(pick.tolist(), itertools.count()))
            for i, t in self._touching.items():
                j = at.get(i)
                if j is not None:
                    touching[j] = list(t)
            for items in self._members:  # a run of several segments: the union of theirs
                j = at.get(items[0])
                if j is None:
                    continue
                agents[j] = sorted({name(int(self._agent[i])) for i in items})
                hands[j] = sorted({name(int(self._hand[i])) for i in items})
                targets[j] = next((t for i in items if (t := name(int(self._target[i])))), None)
                if any(self._touching.get(i) for i in items):
                    touching[j] = sorted({t for i in items for t in self._touching.get(i, ())})
        ids = _ids(int(self.number.max()) + 1 if self.number.size else 0)
        made = list(map(Occurrence, map(ids.__getitem__, self.number[runs].tolist()),
                        map(_ROLES.__getitem__, self.role[runs].tolist()), map(name, self.motion[runs].tolist()),
                        map(name, self.object[runs].tolist()), self.start[runs].tolist(), self.end[runs].tolist(),
                        agents, hands, targets, touching))
        counts = np.bincount(self.demo[runs], minlength=n_demos)
        bounds = np.concatenate(([0], np.cumsum(counts))).tolist()
        return [made[a:b] for a, b in itertools.pairwise(bounds)]


def occurrence_columns(demos: list[Segments], join_gap: float = 0.1) -> OccurrenceColumns:
    """The occurrences of :func:`occurrences_of` as arrays (:class:`OccurrenceColumns`).

    Parameters
    ----------
    demos : list of Segments
        ``segments/1`` demonstrations.
    join_gap : float, default 0.1
        See :func:`extract_occurrences`.

    Returns
    -------
    OccurrenceColumns

    Notes
    -----
    O(S log S) for S segments in all, a constant number of numpy calls plus O(1) Python steps
    per demonstration and per segment of a repeated key.

    Examples
    --------
    >>> from ingest.formats import parse_document
    >>> demo = parse_document({"format": "segments/1", "demo_id": "d", "task": "t", "agents": {"m": {"role": "main"}},
    ...     "segments": [{"agent": "m", "hand": "m_r", "motion": "move", "object": "x", "start": 1, "end": 2},
    ...                  {"agent": "m", "hand": "m_r", "motion": "move", "object": "y", "start": 0, "end": 1}]})
    >>> c = occurrence_columns([demo])
    >>> [c.strings[k] for k in c.object], c.number.tolist(), c.bounds
    (['y', 'x'], [0, 1], [0, 2])
    """
    empty = np.zeros(0, dtype=np.int64)
    if not demos:
        return OccurrenceColumns([None], empty, empty, empty, empty, empty, np.zeros(0), np.zeros(0), [0],
                                 empty, empty, empty, empty, {}, [])
    cols = [d.columns for d in demos]
    strings: list[str | None] = list(dict.fromkeys(itertools.chain.from_iterable(c.strings for c in cols)))
    index = dict(zip(strings, itertools.count()))
    width = [len(c.strings) for c in cols]
    remap = np.fromiter(map(index.__getitem__, itertools.chain.from_iterable(c.strings for c in cols)),
                        dtype=np.int64, count=sum(width))
    lengths = np.array([len(c) for c in cols], dtype=np.int64)
    demo_row = np.repeat(np.arange(len(demos)), lengths)
    shift = np.repeat(np.cumsum(width) - width, lengths)

    def column(name: str) -> np.ndarray:
        return remap[np.concatenate([getattr(c, name) for c in cols]) + shift]

    agent, hand, motion, obj, target = (column(n) for n in ("agent", "hand", "motion", "object", "target"))
    start = np.concatenate([c.start for c in cols])
    end = np.concatenate([c.end for c in cols])
    idle, handover, screw = (index.get(m, -1) for m in ("idle", "handover", "screw"))
    base = _bases(demos, index, demo_row, obj, target, strings)
    n_codes = len(strings)
    # each row's role: its agent's in its demonstration (a sorted (demonstration, agent) lookup)
    lookup = sorted((k * n_codes + index[a], _ROLES.index(info.role)) for k, d in enumerate(demos)
                    for a, info in d.agents.items() if a in index)
    keys = np.array([k for k, _ in lookup], dtype=np.int64)
    agent_role = np.array([r for _, r in lookup], dtype=np.int64)
    rows = np.flatnonzero((motion != idle) & (obj != 0))
    if rows.size == 0:
        return OccurrenceColumns(strings, empty, empty, empty, empty, empty, np.zeros(0), np.zeros(0),
                                 [0] * (len(demos) + 1), empty, empty, empty, empty, {}, [])
    d_row = demo_row[rows]
    motion, obj, target, start, end = motion[rows], obj[rows], target[rows], start[rows], end[rows]
    role = np.where(motion == handover, 2, agent_role[np.searchsorted(keys, d_row * n_codes + agent[rows])])
    row_base = base[d_row]
    target = np.where((target == 0) & (motion == screw) & (row_base >= 0) & (obj != row_base), row_base, target)
    first, run_end, members = _merge_runs(((d_row * 3 + role) * n_codes + motion) * n_codes + obj, start, end, join_gap)
    # (demonstration, start, end, role, motion, object) order: strings by their rank in sorted order
    rank = np.zeros(n_codes, dtype=np.int64)
    rank[sorted(range(1, n_codes), key=strings.__getitem__)] = np.arange(1, n_codes)
    run_start, run_demo = start[first], d_row[first]
    order = np.lexsort((rank[obj[first]], rank[motion[first]], _ROLE_RANK[role[first]], run_end, run_start, run_demo))
    first, run_start, run_end, run_demo = first[order], run_start[order], run_end[order], run_demo[order]
    touching: dict[int, list[str]] = {}
    if any(c.touching for c in cols):
        at = np.full(demo_row.size, -1, dtype=np.int64)
        at[rows] = np.arange(rows.size)
        offset = np.cumsum(lengths) - lengths
        for k, c in enumerate(cols):
            for i, t in c.touching.items():
                j = int(at[offset[k] + i])
                if j >= 0 and t:
                    touching[j] = sorted(set(t) - {strings[int(obj[j])]})
    counts = np.bincount(run_demo, minlength=len(demos))
    bounds = np.concatenate(([0], np.cumsum(counts))).tolist()
    number = np.arange(first.size) - np.repeat(np.asarray(bounds[:-1], dtype=np.int64), counts)
    return OccurrenceColumns(strings, run_demo, number, role[first], motion[first], obj[first], run_start, run_end,
                             bounds, first, agent[rows], hand[rows], target, touching, members)

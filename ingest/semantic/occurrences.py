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

from dataclasses import dataclass, field
from operator import attrgetter

from ingest.formats import Segments

__all__ = ["JOINT", "Occurrence", "extract_occurrences"]

#: The role of a handover, an occurrence of both agents at once.
JOINT = "joint"


@dataclass(slots=True)  # one per segment: made and read 100k times for 1000 demonstrations
class Occurrence:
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
    agents: list[str] = field(default_factory=list)
    hands: list[str] = field(default_factory=list)
    target: str | None = None  # for a screw: the base it goes into
    touching: list[str] = field(default_factory=list)  # measured in touch with `object` (intouch)

    @property
    def key(self) -> tuple[str, str, str]:
        """The primitive this occurrence instantiates: (role, motion, object)."""
        return (self.role, self.motion, self.object)

    @property
    def duration(self) -> float:
        """Seconds from start to end."""
        return self.end - self.start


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
    O(s log s) for s segments. Screws without an explicit ``target`` get the demonstration's base
    object when there is exactly one (Table II: a screw has intouch(l, b)). The paper removes idle
    before building task graphs (section IV.B); the merging rules are ours.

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

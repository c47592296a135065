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

from ingest.formats import Segments

JOINT = "joint"


@dataclass
class Occurrence:
    """One action occurrence: an interval in which a role performs a motion on an object."""

    id: str  # unique within the demonstration, e.g. "o3"
    role: str  # main | assistant | joint
    motion: str
    object: str
    start: float
    end: float
    agents: list[str] = field(default_factory=list)
    hands: list[str] = field(default_factory=list)
    target: str | None = None  # for a screw: the base it goes into

    @property
    def key(self) -> tuple[str, str, str]:
        """The primitive this occurrence instantiates: (role, motion, object)."""
        return (self.role, self.motion, self.object)

    @property
    def duration(self) -> float:
        return self.end - self.start


def _merge(items: list[Occurrence], join_gap: float) -> list[Occurrence]:
    """Union of same-key intervals that overlap or nearly touch. O(k log k)."""
    items = sorted(items, key=lambda o: (o.key, o.start))
    out: list[Occurrence] = []
    for o in items:
        last = out[-1] if out else None
        if last is not None and last.key == o.key and o.start <= last.end + join_gap:
            last.end = max(last.end, o.end)
            last.agents = sorted(set(last.agents) | set(o.agents))
            last.hands = sorted(set(last.hands) | set(o.hands))
            last.target = last.target or o.target
        else:
            out.append(Occurrence(**{**o.__dict__, "agents": list(o.agents), "hands": list(o.hands)}))
    return out


def extract_occurrences(demo: Segments, join_gap: float = 0.1) -> list[Occurrence]:
    """The occurrences of one demonstration, sorted by (start, end, role, motion, object).

    Complexity O(s log s) for s segments. Screws without an explicit ``target`` get the
    demonstration's base object when there is exactly one (Table II: a screw has intouch(l, b)).
    """
    catalogue = demo.object_catalogue()
    bases = [oid for oid, info in catalogue.items() if info.role == "base"]
    raw: list[Occurrence] = []
    for s in demo.segments:
        if s.motion == "idle" or s.object is None:
            continue
        role = JOINT if s.motion == "handover" else demo.agents[s.agent].role
        target = s.target
        if s.motion == "screw" and target is None and len(bases) == 1 and bases[0] != s.object:
            target = bases[0]
        raw.append(Occurrence("", role, s.motion, s.object, s.start, s.end, [s.agent], [s.hand], target))
    merged = _merge(raw, join_gap)
    merged.sort(key=lambda o: (o.start, o.end, o.role, o.motion, o.object))
    for i, o in enumerate(merged):
        o.id = f"o{i}"
    return merged

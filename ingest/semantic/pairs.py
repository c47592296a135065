"""Cooperative action pairs and their temporal constraints (paper section III.C.1).

A pair ``p = [a_m, a_a]`` joins a main action with the assistive action(s) that work on an object
physically interactively with it: the same object, or an object in touch with it during the main
action (the leg being screwed touches the table top the assistant holds). The assistive side may be
a sequence: the assistant's grasp, move and the joint handover of a leg before the main operator
moves and screws it.

The paper's printed constraint formulas are garbled (its *meantime* reads ``t_am^r < t_am^r``). We
implement the meanings the text gives, with a tolerance ``tol`` (default 0.25 s, about 8 frames at
30 fps, the size of a segmentation boundary error):

- **prior**: the assistive action is done before the main action starts: ``a.end <= m.start + tol``;
- **meantime**: the assistive action spans the main action: ``a.start <= m.start + tol`` and
  ``a.end >= m.end - tol``.

Each pair also records the Allen interval relation (13 relations, endpoints equal within ``tol``).
"""

from __future__ import annotations

from dataclasses import dataclass

from ingest.semantic.occurrences import Occurrence

DEFAULT_TOL = 0.25
DEFAULT_EPISODE_GAP = 1.0

ALLEN = (
    "before", "meets", "overlaps", "finished_by", "contains", "starts", "equals",
    "started_by", "during", "finishes", "overlapped_by", "met_by", "after",
)


def _cmp(x: float, y: float, tol: float) -> int:
    return 0 if abs(x - y) <= tol else (-1 if x < y else 1)


def allen_relation(a: tuple[float, float], b: tuple[float, float], tol: float = DEFAULT_TOL) -> str:
    """Allen's relation of interval ``a`` to interval ``b`` ("a before b", ...), endpoints equal within tol. O(1)."""
    (a1, a2), (b1, b2) = a, b
    end_vs_start = _cmp(a2, b1, tol)
    if end_vs_start < 0:
        return "before"
    if end_vs_start == 0 and _cmp(a1, b1, tol) < 0:
        return "meets"
    start_vs_end = _cmp(a1, b2, tol)
    if start_vs_end > 0:
        return "after"
    if start_vs_end == 0 and _cmp(a2, b2, tol) > 0:
        return "met_by"
    table = {
        (-1, -1): "overlaps", (-1, 0): "finished_by", (-1, 1): "contains",
        (0, -1): "starts", (0, 0): "equals", (0, 1): "started_by",
        (1, -1): "during", (1, 0): "finishes", (1, 1): "overlapped_by",
    }
    return table[(_cmp(a1, b1, tol), _cmp(a2, b2, tol))]


def temporal_constraint(assistive: tuple[float, float], main: tuple[float, float], tol: float = DEFAULT_TOL) -> str | None:
    """``prior``, ``meantime`` or None (the corrected formulas of section III.C.1). O(1)."""
    (a1, a2), (m1, m2) = assistive, main
    if a2 <= m1 + tol:
        return "prior"
    if a1 <= m1 + tol and a2 >= m2 - tol:
        return "meantime"
    return None


@dataclass
class Pair:
    """One observed cooperative pair in one demonstration."""

    main: Occurrence
    assistive: list[Occurrence]  # time-ordered; a single action or a sequence
    relation: str  # Allen relation of the assistive span to the main interval
    constraint: str | None  # prior | meantime | None

    @property
    def span(self) -> tuple[float, float]:
        return (self.assistive[0].start, max(a.end for a in self.assistive))


def _episodes(items: list[Occurrence], gap: float) -> list[list[Occurrence]]:
    items = sorted(items, key=lambda o: (o.start, o.end))
    out: list[list[Occurrence]] = []
    for o in items:
        if out and o.start <= max(x.end for x in out[-1]) + gap:
            out[-1].append(o)
        else:
            out.append([o])
    return out


def find_pairs(
    occurrences: list[Occurrence],
    touching: dict[str, set[str]] | None = None,
    tol: float = DEFAULT_TOL,
    episode_gap: float = DEFAULT_EPISODE_GAP,
) -> list[Pair]:
    """The cooperative pairs of one demonstration.

    ``touching`` maps a main occurrence id to the objects in touch with its object during it; by
    default that is the screw's ``target`` (Table II: a screw has intouch(l, b)). For each main
    occurrence and each object it touches, the assistive occurrences (role assistant or joint) on
    that object are grouped into episodes (runs with gaps < ``episode_gap``); the latest episode
    that starts before the main action ends gives two kinds of partner: its actions that overlap
    the main action by more than ``tol`` (each its own pair, usually *meantime*), and the sequence
    of its actions that end before the main action starts (one pair, usually *prior*). An action
    already a meantime partner of an earlier main action is not reused as a prior partner of a
    later one (the table top held for leg 1 is not "prior" to screwing leg 2).

    Complexity O(M * A) for M main and A assistive occurrences.
    """
    mains = sorted((o for o in occurrences if o.role == "main"), key=lambda o: o.start)
    assist = [o for o in occurrences if o.role != "main"]
    by_object: dict[str, list[list[Occurrence]]] = {}
    for obj in {o.object for o in assist}:
        by_object[obj] = _episodes([o for o in assist if o.object == obj], episode_gap)
    used_meantime: set[str] = set()
    pairs: list[Pair] = []
    for m in mains:
        objs = {m.object} | ({m.target} if m.target else set())
        if touching and m.id in touching:
            objs |= touching[m.id]
        for obj in sorted(objs):
            starters = [e for e in by_object.get(obj, []) if e[0].start < m.end - tol]
            if not starters:
                continue
            episode = max(starters, key=lambda e: max(x.end for x in e))
            overlap = [a for a in episode if min(a.end, m.end) - max(a.start, m.start) > tol]
            before = [a for a in episode if a.end <= m.start + tol and a.id not in used_meantime]
            if before:
                span = (before[0].start, max(a.end for a in before))
                pairs.append(Pair(m, before, allen_relation(span, (m.start, m.end), tol),
                                  temporal_constraint(span, (m.start, m.end), tol)))
            for a in overlap:
                if a in before:
                    continue
                iv = (a.start, a.end)
                c = temporal_constraint(iv, (m.start, m.end), tol)
                pairs.append(Pair(m, [a], allen_relation(iv, (m.start, m.end), tol), c))
                if c == "meantime":
                    used_meantime.add(a.id)
    return pairs

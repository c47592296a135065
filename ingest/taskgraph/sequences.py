"""Demonstrations -> sequences of task-graph nodes, the input of ``ingest.taskgraph`` (section III.B).

A node is a primitive *in context*. Where a primitive occurs more than once in one demonstration
(the assistant holds the table top once per leg), its occurrences are told apart by the action they
are paired with (``hold_table_top@screw_table_leg1``), and only where there is no pair, by
occurrence order (``hold_table_top#2``).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

from ingest.formats import Segments
from ingest.semantic.names import Key, primitive_names
from ingest.semantic.occurrences import Occurrence, extract_occurrences
from ingest.semantic.pairs import Pair, find_pairs


@dataclass
class Step:
    """One node occurrence in one demonstration."""

    node: str
    primitive: str
    role: str
    motion: str
    object: str
    paired_with: str | None
    start: float
    end: float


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
    """Steps of one demonstration, ordered by start time. O(n log n + P) for n occurrences, P pairs."""
    counts = Counter(names[o.key] for o in occurrences)
    partner = _partners(occurrences, pairs)

    base_id: dict[str, str] = {}
    seen: Counter[str] = Counter()
    for o in sorted(occurrences, key=lambda o: (o.start, o.end)):
        prim = names[o.key]
        if counts[prim] == 1:
            base_id[o.id] = prim
            continue
        p = partner[o.id]
        node = f"{prim}@{names[p.key]}" if p is not None else prim
        seen[node] += 1
        base_id[o.id] = node if seen[node] == 1 else f"{node}#{seen[node]}"
    # A context that still repeats (paired with the same action twice) is numbered from the first.
    totals = Counter(v.split("#")[0] for v in base_id.values())
    for oid, v in base_id.items():
        if totals[v] > 1 and "#" not in v:
            base_id[oid] = f"{v}#1"
    steps = [
        Step(base_id[o.id], names[o.key], o.role, o.motion, o.object,
             base_id[partner[o.id].id] if partner[o.id] is not None else None, o.start, o.end)
        for o in occurrences
    ]
    return sorted(steps, key=lambda s: (s.start, s.end, s.node))


def sequences(
    demos: list[Segments], facts: list[tuple[list[Occurrence], list[Pair]]] | None = None,
) -> tuple[list[list[Step]], dict[Key, str]]:
    """The step sequence of every demonstration of one task, with the task's primitive names.

    ``facts``: each demonstration's occurrences and pairs when the caller has them already (the
    ingestor caches them), instead of extracting them again."""
    if facts is None:
        facts = [(os, find_pairs(os)) for os in (extract_occurrences(d) for d in demos)]
    names = primitive_names(o.key for os, _ in facts for o in os)
    return [demo_steps(os, prs, names) for os, prs in facts], names
